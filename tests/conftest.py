"""Shared fixtures of the Python tests (run against the installed wheel)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import quadcart

REPO_ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator, so every run draws the same numbers."""
    return np.random.default_rng(20240611)


@pytest.fixture
def prometheus() -> quadcart.Vehicle:
    """The preset vehicle."""
    return quadcart.Vehicle.prometheus()


@pytest.fixture
def repo_root() -> Path:
    """The root of the repository (``examples/``, ``docs/``)."""
    return REPO_ROOT


@pytest.fixture(scope="session")
def shared() -> Path:
    """``../shared`` beside the repository (the specification and reference data)."""
    return REPO_ROOT.parent / "shared"
