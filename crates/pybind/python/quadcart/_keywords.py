"""Keyword-only options: the data arguments of a function stay positional, its options are keywords.

:func:`keyword_tail` wraps a function whose options became keyword-only so
that a call passing them positionally, as it could before, keeps working for
one release and warns through :func:`quadcart._deprecation.renamed`.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from typing import Any, TypeVar

from ._deprecation import renamed

_F = TypeVar("_F", bound=Callable[..., Any])

_POSITIONAL = (inspect.Parameter.POSITIONAL_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)


def keyword_tail(function: _F, *options: str) -> _F:
    """``function``, whose keyword-only ``options`` may still be passed positionally (in this
    order, after its positional arguments) with a ``FutureWarning`` naming the keyword spelling.

    Its signature (``inspect.signature``) is the function's own; an option passed both
    positionally and by keyword is a ``TypeError``, as in any Python call.
    """
    data = [p.name for p in inspect.signature(function).parameters.values() if p.kind in _POSITIONAL]
    name = function.__qualname__
    shown = [p for p in data if p != "self"]

    @functools.wraps(function)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        if len(args) > len(data):
            moved = options[: len(args) - len(data)]
            for option, value in zip(moved, args[len(data) :]):
                if option in kwargs:
                    raise TypeError(f"{name}() got multiple values for argument '{option}'")
                kwargs[option] = value
            renamed(
                f"{name}({', '.join([*shown, *moved])}) with `{'`, `'.join(moved)}` positional",
                f"{name}({', '.join([*shown, *(f'{o}=...' for o in moved)])})",
            )
            # More positional arguments than options: left for the function's own TypeError.
            args = args[: len(data)] + args[len(data) + len(moved) :]
        return function(*args, **kwargs)

    return wrapper  # type: ignore[return-value]


def keyword_options(*options: str) -> Callable[[_F], _F]:
    """:func:`keyword_tail` as a decorator of a Python function: ``@keyword_options("samples")``."""
    return lambda function: keyword_tail(function, *options)
