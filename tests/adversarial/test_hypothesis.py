"""Property-based adversarial inputs (hypothesis), each run in a forked child.

- ``Vehicle.from_dict`` / ``Scenario.from_dict``: the valid ``to_dict()``
  output with one field replaced by an arbitrary value (any float, including
  NaN, inf and subnormals; integers; bools; short strings; ``None``; lists).
- ``plan``: arbitrary waypoints, durations and limits.

Property: the child survives within the time limit and either returns finite
values or raises the documented error naming the field or argument (the
``"either"`` expectation of :mod:`.harness`). Reproducible (``derandomize``),
bounded (``max_examples``), no example database written into the repository.
"""

from __future__ import annotations

import copy
import tempfile
from pathlib import Path as FilePath
from typing import Any

import numpy as np
import pytest

pytest.importorskip("hypothesis", reason="skipped: hypothesis is not installed (pip install hypothesis)")

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis.configuration import set_hypothesis_home_dir
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import quadcart as _quadcart

from .fields import Path, field_names, field_parts, replaced, show, walk
from .harness import PROPERTY_RESULTS, Case, run_cases

# Called with deliberately wrong types, which the stubs would reject.
quadcart: Any = _quadcart

# hypothesis caches data in ./.hypothesis by default: keep the repository clean.
set_hypothesis_home_dir(str(FilePath(tempfile.gettempdir()) / "quadcart-adversarial-hypothesis"))

SETTINGS = settings(max_examples=60, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

VALUES = st.one_of(
    st.sampled_from([float("nan"), float("inf"), float("-inf"), 1e300, -1e300, 5e-324, 0.0, -1.0]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.booleans(),
    st.text(alphabet="ab01 .-_e\u00e9\x00", max_size=5),  # an explicit alphabet: no unicode cache written
    st.none(),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4),
)


def _leaves(good: Any) -> list[Path]:
    return [path for path, value in walk(good) if path and not isinstance(value, dict)]


def _check(case: Case) -> None:
    [result] = run_cases([case], parallel=1)
    PROPERTY_RESULTS.append(result)
    assert not result.failed, f"{case.id}: {result.outcome}: {result.detail}"


def _field_property(name: str, load: Any, good: dict[str, Any]) -> Any:
    leaves = _leaves(good)

    @SETTINGS
    @given(path=st.sampled_from(leaves), value=VALUES)
    def prop(path: Path, value: Any) -> None:
        data = replaced(good, path, value)
        _check(Case(f"{name}/{show(path)}={value!r}"[:200], "hypothesis", lambda: load(copy.deepcopy(data)), "either",
                    names=field_names(path), all_of=field_parts(path), argument=show(path), type_error_ok=True))

    return prop


test_vehicle_from_dict = _field_property("Vehicle.from_dict", quadcart.Vehicle.from_dict,
                                         quadcart.Vehicle.prometheus().to_dict())
test_scenario_from_dict = _field_property("Scenario.from_dict", quadcart.Scenario.from_dict,
                                          quadcart.Scenario.default().to_dict())

FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)
LIMIT = st.one_of(st.none(), FLOATS)


@SETTINGS
@given(
    waypoints=st.integers(min_value=1, max_value=5).flatmap(
        lambda n: hnp.arrays(np.float64, (n, 3), elements=FLOATS)),
    durations=st.one_of(st.none(), st.lists(FLOATS, min_size=0, max_size=5)),
    max_speed=LIMIT,
    max_acceleration=LIMIT,
    corridor=LIMIT,
    derivative=st.integers(min_value=-2, max_value=8),
)
def test_plan(waypoints: np.ndarray[Any, Any], durations: list[float] | None, max_speed: float | None,
              max_acceleration: float | None, corridor: float | None, derivative: int) -> None:
    args = {"waypoints": waypoints, "durations": durations, "max_speed": max_speed,
            "max_acceleration": max_acceleration, "corridor": corridor, "derivative": derivative}
    names = tuple(args) + ("degree", "corridor_samples", "segment")
    _check(Case("plan/hypothesis", "hypothesis", lambda: quadcart.plan(**args), "either", names=names))
