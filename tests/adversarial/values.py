"""Bad values by kind of parameter, with what the contract expects of each.

A parameter is described by a small *kind* (:class:`Float`, :class:`Int`,
:class:`Array`, :class:`Dict`, :class:`Choice`, :class:`Flag`,
:class:`Object`); ``kind.bads()`` lists :class:`Bad` values: NaN and inf,
huge and tiny, zero and negative, ``True`` where a number is expected,
strings, bytes, ``None``, complex, wrong shapes and dtypes, self-referential
and deeply nested containers, unknown and missing keys. Each says whether
the contract requires an error (``"error"``) or allows a finite result too
(``"either"``), and whether a ``TypeError`` is fine (the type is wrong).

:func:`mutate` turns a :class:`Target` (a callable and valid arguments) into
cases: the valid call (``"finite"``) and one case per bad value of each
parameter, the other arguments valid.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from .harness import DOCUMENTED_NONFINITE, Case, Expect

DEPTH = 20_000
"""Nesting of the deep containers."""


def deep_list(depth: int = DEPTH) -> list[Any]:
    """``[[[...[1.0]...]]]``, ``depth`` levels."""
    value: list[Any] = [1.0]
    for _ in range(depth):
        value = [value]
    return value


def deep_dict(key: str = "a", depth: int = DEPTH) -> dict[str, Any]:
    """``{key: {key: ... {key: 1.0}}}``, ``depth`` levels."""
    value: dict[str, Any] = {key: 1.0}
    for _ in range(depth):
        value = {key: value}
    return value


def self_list() -> list[Any]:
    """A list that contains itself."""
    value: list[Any] = [1.0, 2.0]
    value.append(value)
    return value


DEEP_LIST = deep_list()
DEEP_DICT = deep_dict("deep_key")
SELF_LIST = self_list()
# One of each, shared by every case: 20 000 levels cost megabytes, and every
# megabyte of the parent slows each fork.


@dataclass(frozen=True)
class Bad:
    """One bad value of a parameter."""

    label: str
    value: Any
    expect: Expect = "error"
    type_error_ok: bool = False
    absurd: bool = False
    """Finite but absurd (``1e300``, ``1e-300``): an estimator may diverge on it (rule 2)."""


class Kind(Protocol):
    """What a parameter takes; lists its bad values."""

    def bads(self) -> list[Bad]: ...


def _wrong_types(optional: bool, *extra: tuple[str, Any]) -> list[Bad]:
    """Values of a wrong type: a ``TypeError`` is fine for each."""
    values: list[tuple[str, Any]] = [
        ("str", "1.0"),
        ("bytes", b"1"),
        ("complex", 1 + 1j),
        ("object", object()),
        ("self_list", SELF_LIST),
        ("deep_list", DEEP_LIST),
        *extra,
    ]
    if not optional:
        values.append(("None", None))
    return [Bad(label, value, "error", type_error_ok=True) for label, value in values]


@dataclass(frozen=True)
class Float:
    """A float; ``domain`` is ``"any"``, ``"positive"``, ``"nonneg"`` or ``"unit"`` ([0, 1])."""

    domain: str = "any"
    optional: bool = False
    nan_ok: bool = False
    inf_ok: bool = False
    """``inf`` has a documented meaning (a corridor of ``inf``: none)."""
    array_ok: bool = False
    """One value per segment is documented too (``corridor``)."""

    def bads(self) -> list[Bad]:
        positive = self.domain == "positive"
        signed = self.domain == "any"
        bounded = self.domain == "unit"
        bads = [
            Bad("nan", float("nan"), "either" if self.nan_ok else "error"),
            Bad("inf", float("inf"), "either" if self.inf_ok else "error"),
            Bad("-inf", float("-inf")),
            Bad("huge", 1e300, "error" if bounded else "either", absurd=True),
            Bad("-huge", -1e300, "either" if signed else "error", absurd=True),
            Bad("tiny", 1e-300, "either", absurd=True),
            Bad("zero", 0.0, "error" if positive else "either"),
            Bad("negative", -1.0, "either" if signed else "error"),
            Bad("true", True, "error", type_error_ok=True),
            Bad("false", False, "error", type_error_ok=True),
            Bad("np_nan", np.float64("nan"), "either" if self.nan_ok else "error"),
        ]
        arrays = () if self.array_ok else (("list", [1.0]), ("array2", np.array([1.0, 2.0])))
        return bads + _wrong_types(self.optional, *arrays)


@dataclass(frozen=True)
class Int:
    """A count or index, at least ``low``, at most ``high`` when known."""

    low: int = 0
    high: int | None = None
    optional: bool = False

    def bads(self) -> list[Bad]:
        bads = [
            Bad("negative", self.low - 1 if self.low > 0 else -1),
            Bad("huge", 10**30),
            Bad("i64_overflow", 2**63),
            Bad("float_nan", float("nan"), type_error_ok=True),
            Bad("fraction", 1.5, type_error_ok=True),
            Bad("true", True, type_error_ok=True),
            Bad("false", False, type_error_ok=True),
        ]
        if self.high is not None:
            bads.append(Bad("above_max", self.high + 1))
        return bads + _wrong_types(self.optional)


@dataclass(frozen=True)
class Array:
    """A float array like ``good``; ``ndims`` the dimensions it may have."""

    good: Any
    ndims: tuple[int, ...] = (1,)
    optional: bool = False
    nan_ok: bool = False
    """NaN elements have a documented meaning (e.g. "free")."""
    finite_scale_ok: bool = True
    """Huge and tiny elements are in the domain (else an error is required)."""
    inf_ok: bool = False
    """inf elements have a documented meaning (e.g. "no corridor")."""
    free_length: bool = False
    """Any length is valid (e.g. the times of ``Trajectory.sample``)."""

    def bads(self) -> list[Bad]:
        good = np.asarray(self.good, dtype=float)
        scale: Expect = "either" if self.finite_scale_ok else "error"
        length: Expect = "either" if self.free_length else "error"
        bads = [
            Bad("nan_element", _with(good, float("nan")), "either" if self.nan_ok else "error"),
            Bad("inf_element", _with(good, float("inf")), "either" if self.inf_ok else "error"),
            Bad("huge", np.full_like(good, 1e300), scale, absurd=True),
            Bad("tiny", np.full_like(good, 1e-300), scale, absurd=True),
            Bad("empty", np.zeros((0,) * max(good.ndim, 1)), length),
            Bad("scalar", 1.0, "either" if 0 in self.ndims else "error", type_error_ok=True),
            Bad("last_axis_plus_one", np.ones(good.shape[:-1] + (good.shape[-1] + 1,)), length),
            Bad("last_axis_minus_one", np.ones(good.shape[:-1] + (good.shape[-1] - 1,)), length),
            Bad("bool_dtype", np.ones(good.shape, dtype=bool), type_error_ok=True),
            Bad("str_dtype", good.astype(str), type_error_ok=True),
            Bad("object_dtype", np.array([object()] * good.size, dtype=object).reshape(good.shape), type_error_ok=True),
            Bad("complex_dtype", good.astype(complex) + 1j, type_error_ok=True),
            Bad("ragged", [[1.0, 2.0], [1.0]], type_error_ok=True),
        ]
        too_deep = max(self.ndims) + 1
        bads.append(Bad(f"{too_deep}d", np.ones((2,) * (too_deep - good.ndim) + good.shape)))
        return bads + _wrong_types(self.optional)


def _with(good: np.ndarray[Any, Any], value: float) -> np.ndarray[Any, Any]:
    bad = good.copy()
    bad.reshape(-1)[-1] = value
    return bad


@dataclass(frozen=True)
class Dict:
    """A dict like ``good`` (keys as documented)."""

    good: Mapping[str, Any]
    optional: bool = False
    open_keys: bool = False
    """Any key is valid (PX4 parameter names), so an unknown one is no error."""

    def bads(self) -> list[Bad]:
        recursive = dict(self.good)
        first = next(iter(recursive), "x")
        recursive[first] = recursive
        bads = [
            Bad("unknown_key", {**self.good, "bogus_key": 1.0}, "either" if self.open_keys else "error"),
            Bad("self_referential", recursive, type_error_ok=True),
            Bad("deep", {first: DEEP_DICT}, type_error_ok=True),
            Bad("list", [1.0], type_error_ok=True),
            Bad("int", 1, type_error_ok=True),
        ]
        bads += [Bad(f"missing_{k}", {kk: v for kk, v in self.good.items() if kk != k}, "either") for k in self.good]
        return bads + ([] if self.optional else [Bad("None", None, type_error_ok=True)])


@dataclass(frozen=True)
class Choice:
    """One of a few strings."""

    choices: tuple[str, ...]
    optional: bool = False
    any_case: bool = False
    """Documented case-insensitive (``frame="X"``, rule 5): another case must work."""
    aliases: tuple[str, ...] = ()
    """Other documented spellings (PX4's ``"quad x"``, ``"plus"``, rule 5): each must work."""

    def bads(self) -> list[Bad]:
        bads = [
            Bad("unknown", "bogus"),
            Bad("empty", ""),
            Bad("case", self.choices[0].upper(), "finite" if self.any_case else "error"),
            Bad("int", 1, type_error_ok=True),
            Bad("bytes", self.choices[0].encode(), type_error_ok=True),
        ]
        bads += [Bad(f"alias_{alias.replace(' ', '_')}", alias, "finite") for alias in self.aliases]
        return bads + ([] if self.optional else [Bad("None", None, type_error_ok=True)])


@dataclass(frozen=True)
class Flag:
    """A bool."""

    optional: bool = False

    def bads(self) -> list[Bad]:
        bads = [Bad("str", "yes", type_error_ok=True), Bad("two", 2, type_error_ok=True)]
        bads.append(Bad("float", 1.5, type_error_ok=True))
        return bads + ([] if self.optional else [Bad("None", None, type_error_ok=True)])


@dataclass(frozen=True)
class Object:
    """An object of a given class (e.g. a Vehicle)."""

    optional: bool = False

    def bads(self) -> list[Bad]:
        bads = [
            Bad("int", 1, type_error_ok=True),
            Bad("str", "prometheus", type_error_ok=True),
            Bad("dict", {}, type_error_ok=True),
        ]
        return bads + ([] if self.optional else [Bad("None", None, type_error_ok=True)])


@dataclass(frozen=True)
class Target:
    """A callable, valid keyword arguments, and the kinds of those to mutate."""

    area: str
    name: str
    call: Callable[..., Any]
    good: Mapping[str, Any]
    kinds: Mapping[str, Kind]
    names: Mapping[str, Sequence[str]] = field(default_factory=dict)
    """Accepted names in messages per parameter (default: the parameter's)."""
    timeout: float = 10.0
    valid_expect: Expect = "finite"
    allow_nonfinite: tuple[str, ...] = DOCUMENTED_NONFINITE
    diverges: tuple[str, ...] = ()
    """Parameters (measurements, geometry, step) on whose absurd finite values
    the estimator may report that the filter diverged (rule 2)."""


def _call(target: Target, args: Mapping[str, Any]) -> Callable[[], Any]:
    def run() -> Any:
        return target.call(**args)

    return run


def default_names(param: str) -> tuple[str, ...]:
    """How a message may name ``param``: quoted when the name is short (``q``)."""
    return (f"`{param}`", f"'{param}'") if len(param) <= 3 else (param,)


def mutate(target: Target) -> Iterator[Case]:
    """The valid call of ``target``, then one case per bad value per parameter."""
    yield Case(f"{target.name}/valid", target.area, _call(target, target.good), target.valid_expect,
               timeout=target.timeout, allow_nonfinite=target.allow_nonfinite)
    for param, kind in target.kinds.items():
        names = tuple(target.names.get(param, default_names(param)))
        for bad in kind.bads():
            args = {**target.good, param: bad.value}
            yield Case(
                f"{target.name}/{param}={bad.label}",
                target.area,
                _call(target, args),
                bad.expect,
                names=names,
                argument=param,  # rule 1: `param`, `param[i]` name it too
                type_error_ok=bad.type_error_ok,
                timeout=target.timeout,
                allow_nonfinite=target.allow_nonfinite,
                divergence_ok=bad.absurd and param in target.diverges,
            )
