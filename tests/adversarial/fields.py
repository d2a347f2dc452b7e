"""Mutations of a valid schema dict (vehicle, scenario), field by field.

:func:`field_cases` walks a valid ``to_dict()`` output and, for every leaf
and every table, makes cases with one thing wrong: a bad number (by the
field's documented domain, :func:`domain`), a bad string, bool or count, a
bad vector or matrix, an unknown key, a missing key, a table that contains
itself or is nested 20 000 deep, a table replaced by a list. The message
must name the field by its path (``rotor[1].max_thrust``), or at least its
last two components (``body.mass`` inside ``vehicle.body.mass``), or quote a
parent of it (`` `rotor[1]` ``, `` `rotor` ``: rule 1 of ``README.md``).
"""

from __future__ import annotations

import copy
import dataclasses
import json
import os
import select
import signal
import time
from collections.abc import Callable, Iterator, Mapping
from typing import Any, Union

from .harness import Case
from .values import DEEP_DICT, DEEP_LIST, SELF_LIST, Bad

Path = tuple[Union[str, int], ...]

# Documented domains (docs/vehicle.md, docs/scenario.md), by path pattern:
# the first pattern that is a suffix (or, ending in ".", a prefix) wins.
_DOMAINS: tuple[tuple[str, str], ...] = (
    ("rates.", "positive"),
    ("logging.", "nonneg"),
    ("initial_scale.", "positive"),
    ("model_error.centre_of_mass", "any"),
    ("model_error.", "positive"),
    ("excitation", "unit"),
    # Rule 3: a warm start of duration 0 is documented: it disables the warm start.
    ("warm_start.duration", "off_at_zero"),
    # The filter's settings (EkfConfig, docs/scenario.md): process noise may be
    # zero, standard deviations may not; a NIS threshold of inf is documented
    # (every update applied in full).
    ("process_noise.", "nonneg"),
    ("measurement_noise.", "positive"),
    ("initial_std.", "positive"),
    ("covariance_floor", "nonneg"),
    ("gating.nis_threshold", "off_at_inf"),
    ("mass", "positive"),
    ("max_thrust", "positive"),
    ("max_torque", "positive"),
    ("time_constant", "positive"),
    ("radius", "positive"),
    ("duration", "positive"),
    ("excitation_period", "positive"),
    ("adapt_rate", "positive"),
    ("adapt_std", "positive"),
    ("max_speed", "positive"),
    ("max_acceleration", "positive"),
    ("natural_frequency", "positive"),
    ("damping", "positive"),
    ("width", "positive"),
    ("settle", "nonneg"),
    ("noise_density", "nonneg"),
    ("random_walk", "nonneg"),
    ("integral_limit", "nonneg"),
    ("position_integral", "nonneg"),
    ("max_tilt", "positive"),
)

_FREE_TEXT = ("name",)
"""String fields that take any text."""


def show(path: Path) -> str:
    """``("rotor", 1, "max_thrust")`` as ``rotor[1].max_thrust``."""
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else part)
    return text


def field_names(path: Path) -> tuple[str, ...]:
    """Accepted spellings of a field in a message: its path, or its last two parts."""
    full = show(path)
    keys = [i for i, p in enumerate(path) if isinstance(p, str)]
    short = show(path[keys[-2] :]) if len(keys) >= 2 else full
    return tuple(dict.fromkeys((full, short)))


def field_parts(path: Path) -> tuple[str, ...]:
    """The last two keys of ``path``: a message naming both names the field
    (``vehicle dict: `body`: missing field `mass```)."""
    return tuple(str(p) for p in path if isinstance(p, str))[-2:]


def domain(path: Path) -> str:
    """The documented domain of a numeric field: any, positive, nonneg, unit,
    off_at_zero (nonneg, and 0 is a documented setting that must work) or
    off_at_inf (positive, and inf is a documented setting that must work)."""
    text = show(path)
    for pattern, dom in _DOMAINS:
        if pattern.endswith(".") and f"{pattern}" in f".{text}" or text.endswith(pattern):
            return dom
    return "any"


def _number_bads(path: Path) -> list[Bad]:
    dom = domain(path)
    positive, signed = dom in ("positive", "off_at_inf"), dom == "any"
    return [
        Bad("nan", float("nan")),
        Bad("inf", float("inf"), "finite" if dom == "off_at_inf" else "error"),
        Bad("-inf", float("-inf")),
        Bad("huge", 1e300, "error" if dom == "unit" else "either"),
        Bad("tiny", 1e-300, "either"),
        Bad("zero", 0.0, "error" if positive else ("finite" if dom == "off_at_zero" else "either")),
        Bad("negative", -1.0, "either" if signed else "error"),
        Bad("true", True, type_error_ok=True),
        Bad("str", "1.0", type_error_ok=True),
        Bad("None", None, type_error_ok=True),
        Bad("deep_list", DEEP_LIST, type_error_ok=True),
    ]


def _int_bads() -> list[Bad]:
    return [
        Bad("negative", -1),
        Bad("huge", 10**30),
        Bad("fraction", 1.5, type_error_ok=True),
        Bad("nan", float("nan"), type_error_ok=True),
        Bad("true", True, type_error_ok=True),
        Bad("str", "3", type_error_ok=True),
    ]


def _str_bads(path: Path) -> list[Bad]:
    bads = [Bad("int", 1, type_error_ok=True), Bad("None", None, type_error_ok=True)]
    if path[-1] not in _FREE_TEXT:
        bads += [Bad("unknown", "bogus"), Bad("empty", "")]
    return bads


def _bool_bads() -> list[Bad]:
    return [Bad("str", "yes", type_error_ok=True), Bad("two", 2, type_error_ok=True)]


def _vector_bads(good: list[Any]) -> list[Bad]:
    flat_nan = copy.deepcopy(good)
    row = flat_nan[-1] if isinstance(flat_nan[-1], list) else flat_nan
    row[-1] = float("nan")
    return [
        Bad("nan_element", flat_nan),
        Bad("empty", []),
        Bad("one_more", [*copy.deepcopy(good), copy.deepcopy(good[-1])]),
        Bad("one_less", copy.deepcopy(good[:-1])),
        Bad("strings", [str(x) for x in good], type_error_ok=True),
        Bad("self_list", SELF_LIST, type_error_ok=True),
        Bad("scalar", 1.0, type_error_ok=True),
    ]


def _is_vector(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(x, (int, float, list)) for x in value)


def _leaf_bads(path: Path, value: Any, root: Path = ()) -> list[Bad]:
    if isinstance(value, bool):
        return _bool_bads()
    if isinstance(value, int) and path[-1] not in ("mass", "direction"):
        return _int_bads()
    if isinstance(value, (int, float)):
        return _number_bads((*root, *path))
    if isinstance(value, str):
        return _str_bads(path)
    if _is_vector(value):
        return _vector_bads(value)
    return []


def _table_bads(table: Mapping[str, Any]) -> list[tuple[str, Any, Bad]]:
    """(label, key, bad) for a table: unknown key, missing keys, self, deep, list."""
    recursive = dict(table)
    recursive["__self__"] = recursive
    out: list[tuple[str, Any, Bad]] = [
        ("unknown_key", "bogus_key", Bad("unknown_key", {**table, "bogus_key": 1.0})),
        ("self_referential", "__self__", Bad("self_referential", recursive, type_error_ok=True)),
        ("deep", "deep_key", Bad("deep", {**table, "deep_key": DEEP_DICT}, type_error_ok=True)),
        ("list", None, Bad("list", [1.0, 2.0], type_error_ok=True)),
    ]
    for key in table:
        missing = {k: v for k, v in table.items() if k != key}
        out.append((f"missing_{key}", key, Bad(f"missing_{key}", missing, "either")))
    return out


def walk(value: Any, path: Path = ()) -> Iterator[tuple[Path, Any]]:
    """Every (path, value) below ``value``, tables and leaves, parents first."""
    yield path, value
    if isinstance(value, dict):
        for key, child in value.items():
            yield from walk(child, (*path, key))
    elif isinstance(value, list) and value and all(isinstance(x, dict) for x in value):
        for i, child in enumerate(value):
            yield from walk(child, (*path, i))


def replaced(good: Mapping[str, Any], path: Path, new: Any) -> Any:
    if not path:
        return new
    root = copy.deepcopy(good)
    node: Any = root
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = new
    return root


def _without(good: Mapping[str, Any], path: Path) -> Any:
    root = copy.deepcopy(good)
    node: Any = root
    for part in path[:-1]:
        node = node[part]
    del node[path[-1]]
    return root


def _probe_optional(load: Callable[[Any], Any], good: Mapping[str, Any], write_fd: int) -> None:
    """In a forked child: the leaves whose key ``load`` accepts being absent."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    found = []
    for path, value in walk(good):
        if not path or isinstance(value, dict) or not isinstance(path[-1], str):
            continue
        try:
            load(_without(good, path))
        except Exception:  # noqa: BLE001 - a required field
            continue
        found.append(show(path))
    os.write(write_fd, json.dumps(found).encode())


def optional_fields(load: Callable[[Any], Any], good: Mapping[str, Any], timeout: float = 30.0) -> set[str]:
    """The fields of ``good`` that have a default: ``load`` accepts the dict
    without them. Asked of the current build in a forked child (a loader's
    side effects, such as a controller's integrators, stay there)."""
    read_fd, write_fd = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child never returns from here
        try:
            os.close(read_fd)
            _probe_optional(load, good, write_fd)
        finally:
            os._exit(0)
    os.close(write_fd)
    data, deadline = bytearray(), time.monotonic() + timeout
    while time.monotonic() < deadline:
        ready, _, _ = select.select([read_fd], [], [], 0.05)
        if ready:
            chunk = os.read(read_fd, 1 << 16)
            if not chunk:
                break
            data.extend(chunk)
    else:
        os.kill(pid, signal.SIGKILL)
    os.waitpid(pid, 0)
    os.close(read_fd)
    try:
        return set(json.loads(bytes(data)))
    except ValueError:
        return set()


def field_cases(name: str, area: str, load: Callable[[Any], Any], good: Mapping[str, Any],
                root: Path = ()) -> Iterator[Case]:
    """Cases of ``load(dict)`` with one field or table of ``good`` wrong.

    ``root`` is where the dict is passed (``("warm_start",)``), for the
    documented domains (:func:`domain`) only."""
    # Rule 4: None for a field with a default means "absent, use the default"
    # (documented): a finite result or a clear error. Only for fields the
    # schema makes optional, that is whose absence the current build accepts;
    # None for a required field stays an error.
    optional = optional_fields(load, good)

    def case(label: str, path: Path, bad: Bad, names: tuple[str, ...], named: Path) -> Case:
        data = replaced(good, path, bad.value)
        if label == "None" and bad.value is None and show(path) in optional:
            bad = dataclasses.replace(bad, expect="either")
        return Case(f"{name}/{show(path) or '<root>'}={label}", area, lambda: load(data), bad.expect,
                    names=names, all_of=field_parts(named), type_error_ok=bad.type_error_ok,
                    argument=show(named))  # rule 1: a parent or an indexed element names it too

    yield Case(f"{name}/valid", area, lambda: load(copy.deepcopy(good)), "finite")
    for path, value in walk(good):
        if isinstance(value, dict):
            for label, key, bad in _table_bads(value):
                named = (*path, key) if key is not None else path
                names = field_names(named) if named else ("dict", "mapping", "table")
                yield case(label, path, bad, names, named)
        else:
            for bad in _leaf_bads(path, value, root):
                yield case(bad.label, path, bad, field_names(path), path)
