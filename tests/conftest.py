"""Shared fixtures of the Python tests (run against the installed wheel)."""

from __future__ import annotations

from collections.abc import Callable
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


def reference_file(shared: Path, name: str) -> Path:
    """``../shared/reference/<name>``; the test is skipped (saying which file) where it is absent."""
    path = shared / "reference" / name
    if not path.is_file():
        pytest.skip(f"reference log {path} not found")
    return path


@pytest.fixture(scope="session")
def reference(shared: Path) -> Callable[[str], Path]:
    """``reference(name)``: :func:`reference_file` of ``name``."""
    return lambda name: reference_file(shared, name)


@pytest.fixture(scope="session")
def sitl_log_path(shared: Path) -> Path:
    """The simulated PX4 flight, ``px4_sitl.ulg``."""
    return reference_file(shared, "px4_sitl.ulg")


@pytest.fixture(scope="session")
def real_log_path(shared: Path) -> Path:
    """The real PX4 flight, ``px4_real_quad.ulg``."""
    return reference_file(shared, "px4_real_quad.ulg")
