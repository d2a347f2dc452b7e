"""Checks of Python arguments shared by :mod:`quadcart.plot` and :mod:`quadcart.px4`.

Every error is a :class:`quadcart.QuadcartError` whose message starts with the
argument's name in backticks. A message never shows the repr of an object the
caller passed (it may be huge, or nested past the recursion limit): its type
name instead; numbers are shown with six significant digits.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from ._core import QuadcartError

_Array = NDArray[np.float64]

_KINDS = {
    "b": "booleans",
    "c": "complex numbers",
    "U": "strings",
    "S": "bytes",
    "O": "objects that are not all numbers",
}
"""What an array of each refused numpy dtype kind holds, for messages."""


def _type_name(value: object) -> str:
    """The type of ``value`` as Python prints it: ``int``, ``numpy.float32``, ``quadcart.Vehicle``."""
    kind = type(value)
    module = kind.__module__
    if module == "builtins":
        return kind.__qualname__
    if module == "quadcart._core":
        module = "quadcart"
    return f"{module}.{kind.__qualname__}"


def _is_real(value: object) -> bool:
    """Whether ``value`` is a real number: a Python or numpy int or float, not a bool."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def _is_sequence(value: object) -> bool:
    """Whether ``value`` is a sequence of entries: a list, tuple or 1-D array, not a str or bytes."""
    if isinstance(value, np.ndarray):
        return value.ndim == 1
    return isinstance(value, Sequence) and not isinstance(value, (str, bytes))


def _is_integer(value: object) -> bool:
    """Whether ``value`` is a Python or numpy integer, not a bool."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def _array(name: str, value: Any, shape: tuple[int | None, ...], *, finite: bool = False) -> _Array:
    """``value`` as a float64 array of ``shape`` (None: any length), or a QuadcartError.

    Only real numbers (integer or float dtypes): booleans, strings, bytes,
    complex numbers and other objects are refused; with ``finite``, NaN and inf too."""
    try:
        given = np.asarray(value)
    except (TypeError, ValueError, RecursionError) as err:
        raise QuadcartError(f"`{name}`: expected an array of numbers ({type(err).__name__}: {err})") from err
    if given.dtype.kind not in "iuf":
        held = _KINDS.get(given.dtype.kind, f"dtype {given.dtype}")
        raise QuadcartError(f"`{name}`: expected an array of real numbers, got {held}")
    array = given.astype(np.float64)
    expected = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
    if array.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, array.shape)):
        raise QuadcartError(f"`{name}`: expected shape {expected}, got {array.shape}")
    if finite and not np.all(np.isfinite(array)):
        index = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
        raise QuadcartError(f"`{name}`: must be finite, got {array[index]:.6g} at {list(index)}")
    return array


def _times(name: str, value: Any) -> _Array:
    """Sample times ``(N,)``: finite and strictly increasing (the time axes run from the first to the last)."""
    times = _array(name, value, (None,), finite=True)
    steps = np.diff(times)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0))
        raise QuadcartError(
            f"`{name}`: must be strictly increasing, got {times[k + 1]:.6g} at [{k + 1}] after {times[k]:.6g}"
        )
    return times


def _names(name: str, value: object) -> list[str]:
    """A sequence of parameter names (not a single string) as a list."""
    if not _is_sequence(value):
        raise QuadcartError(f"`{name}`: expected a list of parameter names, got {_type_name(value)}")
    names = list(cast(Sequence[Any], value))
    for entry in names:
        if not isinstance(entry, str):
            raise QuadcartError(f"`{name}`: expected parameter names (str), got {_type_name(entry)}")
    return cast(list[str], names)
