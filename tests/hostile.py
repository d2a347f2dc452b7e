"""Inputs built to break argument checks, shared by the tests of bad input."""

from __future__ import annotations

from typing import Any


def deep_list(depth: int = 20_000) -> list[Any]:
    """``[[[...[1.0]...]]]``: its repr would exceed the recursion limit."""
    value: list[Any] = [1.0]
    for _ in range(depth):
        value = [value]
    return value


DEEP = deep_list()
"""A list nested 20 000 deep, for arguments that must be refused without recursing into it."""
