"""quadcart.plan and Trajectory against the independent reference solutions."""

from __future__ import annotations

import json
import math
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import quadcart


@pytest.fixture(scope="module")
def cases(shared: Path) -> dict[str, Any]:
    with open(shared / "reference" / "planner_cases.json", encoding="utf-8") as f:
        data: dict[str, Any] = json.load(f)["cases"]
    return data


def test_unconstrained_reference_case_is_reproduced(cases: dict[str, Any]) -> None:
    case = cases["wp5_nonuniform_T"]
    traj = quadcart.plan(np.array(case["waypoints"]), np.array(case["segment_durations"]))
    t = np.array(case["t_samples"])
    np.testing.assert_allclose(traj.sample(t), case["pos"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(traj.sample(t, derivative=1), case["vel"], rtol=0, atol=1e-8)
    np.testing.assert_allclose(traj.sample(t, derivative=2), case["acc"], rtol=0, atol=1e-7)
    assert traj.cost == pytest.approx(case["cost"], rel=1e-9)
    # (m, 3, n + 1) ascending in local seconds; the reference stores (m, n + 1, 3).
    np.testing.assert_allclose(
        traj.coefficients, np.transpose(np.array(case["coefficients_local_ascending"]), (0, 2, 1)), atol=1e-8
    )
    assert traj.coefficients.shape == (4, 3, 8)
    assert traj.duration == pytest.approx(5.0)


def test_short_durations_keep_the_huge_cost_exact(cases: dict[str, Any]) -> None:
    case = cases["wp5_short_T_x0.05"]
    traj = quadcart.plan(case["waypoints"], case["segment_durations"])
    assert traj.cost == pytest.approx(case["cost"], rel=1e-9)
    np.testing.assert_allclose(traj.sample(np.array(case["t_samples"])), case["pos"], atol=1e-9)


def test_corridor_reference_case_is_reproduced(cases: dict[str, Any]) -> None:
    case = cases["wp5_corridor_delta1_nc5"]
    traj = quadcart.plan(
        case["waypoints"],
        case["segment_durations"],
        corridor=case["corridor"]["delta"],
        corridor_samples=case["corridor"]["n_c"],
    )
    assert traj.cost == pytest.approx(case["cost"], rel=1e-6)
    np.testing.assert_allclose(traj.sample(np.array(case["t_samples"])), case["pos"], atol=1e-6)
    assert traj.cost > case["unconstrained_cost"]


def test_yaw_reference_case_is_reproduced(cases: dict[str, Any]) -> None:
    case = cases["yaw_min_acc_wp5"]
    yaw = np.array(case["waypoints"])[:, 0]
    m = len(yaw) - 1
    waypoints = np.column_stack([np.arange(m + 1.0), np.zeros(m + 1), np.zeros(m + 1)])
    traj = quadcart.plan(waypoints, case["segment_durations"], yaw=yaw)
    t = np.array(case["t_samples"])
    np.testing.assert_allclose(traj.sample_yaw(t), np.array(case["pos"])[:, 0], atol=1e-9)
    np.testing.assert_allclose(traj.sample_yaw(t, derivative=1), np.array(case["vel"])[:, 0], atol=1e-8)
    assert traj.yaw_coefficients is not None and traj.yaw_coefficients.shape == (m, 4)


def test_guaranteed_corridor_holds_on_a_dense_grid() -> None:
    waypoints = np.array([[0, 0, 0], [2, 0, 0], [2, 2, 0], [4, 2, 1.0]])
    durations = np.array([1.0, 1.0, 1.5])
    free = quadcart.plan(waypoints, durations)
    sampled = quadcart.plan(waypoints, durations, corridor=0.05, corridor_samples=1)
    guaranteed = quadcart.plan(waypoints, durations, corridor=0.05, corridor_mode="guaranteed")
    assert free.corridor is None and free.max_corridor_violation() == 0.0
    # One sample per segment: inside there, but far out between samples.
    assert sampled.max_corridor_violation(samples_per_segment=2000) > 0.05
    assert guaranteed.max_corridor_violation(samples_per_segment=2000) < 1e-6
    assert guaranteed.cost >= sampled.cost >= free.cost


def test_free_end_derivatives_are_nan_rows() -> None:
    waypoints = [[0, 0, 0], [1, 0, 0], [2, 1, 0]]
    end = np.full((3, 3), np.nan)
    traj = quadcart.plan(waypoints, [1.0, 1.0], end=end)
    rest = quadcart.plan(waypoints, [1.0, 1.0])
    assert traj.cost < rest.cost
    assert np.linalg.norm(traj.sample(2.0, derivative=1)) > 0.1


def test_allocated_durations_respect_the_speed_limit() -> None:
    waypoints = np.array([[0, 0, 0], [4, 0, 0], [4, 3, 0]])
    traj = quadcart.plan(waypoints, max_speed=2.0, max_acceleration=2.0)
    # Trapezoid per segment: T = L/v + v/a.
    np.testing.assert_allclose(traj.durations, [4 / 2 + 1, 3 / 2 + 1])


def test_feasibility_reports_the_worst_rotor(prometheus: quadcart.Vehicle) -> None:
    waypoints = np.array([[0, 0, 0], [0, 0, 3.0]])
    slow = quadcart.plan(waypoints, [6.0]).check_feasibility(prometheus)
    assert slow["feasible"] and slow["worst"] is None
    thrust = np.array([r.max_thrust for r in prometheus.rotors])
    assert np.all(slow["rotor_thrust_max"] < thrust)
    fast = quadcart.plan(waypoints, [1.6]).check_feasibility(prometheus)
    assert not fast["feasible"]
    worst = fast["worst"]
    # The cart at angle 0 sits forward: the front rotors (0, 1) saturate first, while accelerating.
    assert worst is not None and worst["limit"] in ("rotor 0 thrust above its maximum", "rotor 1 thrust above its maximum")
    assert 0.0 < worst["time"] < 0.8 and worst["excess"] > 0
    assert fast["max_rotor_thrust"][0] == pytest.approx(worst["value"])
    assert fast["max_rotor_thrust"][0] > thrust.max()
    # The extremes are named tuples: by name, and unpacked as the plain tuples they were.
    peak = fast["max_rotor_thrust"]
    assert isinstance(peak, quadcart.RotorExtreme) and peak._fields == ("value", "t", "rotor")
    value, t, rotor = peak
    assert (peak.value, peak.t, peak.rotor) == (value, t, rotor) and rotor in (0, 1)
    assert peak.t == pytest.approx(worst["time"])
    low = fast["min_rotor_thrust"]
    assert isinstance(low, quadcart.RotorExtreme) and low.value == pytest.approx(fast["rotor_thrust_min"].min())
    rate = fast["max_body_rate"]
    assert isinstance(rate, quadcart.Extreme) and rate._fields == ("value", "t")
    assert rate.value == pytest.approx(0.0, abs=1e-9) and 0.0 <= rate.t <= 1.6  # a vertical climb: no turn


def test_plan_errors_are_plan_errors_with_the_field() -> None:
    good = [[0, 0, 0], [1, 0, 0]]
    with pytest.raises(quadcart.PlanError, match="durations"):
        quadcart.plan(good, [-1.0])
    with pytest.raises(quadcart.PlanError, match="durations"):
        quadcart.plan(good, [1.0, 2.0])
    with pytest.raises(quadcart.QuadcartError, match="waypoints"):
        quadcart.plan([[0, 0, math.nan], [1, 0, 0]], [1.0])
    with pytest.raises(quadcart.QuadcartError, match="max_speed"):
        quadcart.plan(good)
    with pytest.raises(quadcart.QuadcartError, match="corridor_mode"):
        quadcart.plan(good, [1.0], corridor=0.1, corridor_mode="tight")
    with pytest.raises(quadcart.QuadcartError, match="start"):
        quadcart.plan(good, [1.0], start=np.zeros((2, 3)))
    traj = quadcart.plan(good, [1.0])
    with pytest.raises(quadcart.PlanError, match="outside"):
        traj.sample(1.5)
    assert issubclass(quadcart.PlanError, quadcart.QuadcartError)


def test_infeasible_corridor_raises() -> None:
    end = np.zeros((3, 3))
    end[0] = [0.0, 2.0, 0.0]  # leave sideways out of a 1 mm corridor
    with pytest.raises(quadcart.PlanError, match="infeasible") as err:
        quadcart.plan([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [1.0, 1.0], corridor=1e-3, end=end)
    # Both segments carry the 1 mm corridor; the error lists the constrained ones.
    assert err.value.segments is not None and 1 in err.value.segments
    assert err.value.field is None


def test_planning_from_several_threads_gives_identical_results() -> None:
    rng = np.random.default_rng(3)
    waypoints = np.cumsum(rng.uniform(-1, 1, size=(400, 3)), axis=0)
    durations = np.ones(399)
    results: list[quadcart.Trajectory] = []
    threads = [threading.Thread(target=lambda: results.append(quadcart.plan(waypoints, durations))) for _ in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert len(results) == 4 and all(r.cost == results[0].cost for r in results)


def test_counts_are_bounded_and_never_clamped_or_overflowed(prometheus: quadcart.Vehicle) -> None:
    # These ran unbounded (10**6 corridor samples took 5 GB, 10**11 samples ran
    # forever), clamped 0 to 2, or raised Python's OverflowError naming nothing.
    waypoints = np.array([[0.0, 0.0, 1.0], [2.0, 0.0, 1.0], [2.0, 2.0, 1.0]])
    with pytest.raises(quadcart.PlanError, match="`corridor_samples`: must be between 1 and 1000"):
        quadcart.plan(waypoints, [2.0, 2.0], corridor=[0.2, 0.2], corridor_samples=10**6)
    with pytest.raises(quadcart.PlanError, match="`corridor_samples`: must not be negative"):
        quadcart.plan(waypoints, [2.0, 2.0], corridor=[0.2, 0.2], corridor_samples=-1)
    with pytest.raises(quadcart.PlanError, match="`derivative`: must not be negative"):
        quadcart.plan(waypoints, [2.0, 2.0], derivative=-1)
    traj = quadcart.plan(waypoints, [2.0, 2.0], corridor=[0.2, 0.2])
    for n in (0, 1, 10**11):
        with pytest.raises(quadcart.PlanError, match="`samples_per_segment`: must be between 2 and 100000"):
            traj.max_corridor_violation(samples_per_segment=n)
        with pytest.raises(quadcart.PlanError, match="`samples_per_segment`: must be between 2 and 100000"):
            traj.check_feasibility(prometheus, samples_per_segment=n)
    with pytest.raises(quadcart.PlanError, match="`samples_per_segment`: must not be negative"):
        traj.max_corridor_violation(samples_per_segment=-5)
    for method in (traj.sample, traj.sample_yaw):
        with pytest.raises(quadcart.PlanError, match="`derivative`: must not be negative"):
            method(1.0, derivative=-1)
    assert traj.max_corridor_violation(samples_per_segment=2) >= 0.0


def test_ctrl_c_stops_a_long_plan_promptly() -> None:
    # The largest corridor plan allowed takes about 7 s; Ctrl-C used to wait for all of it.
    import _thread
    import time

    rng = np.random.default_rng(0)
    waypoints = np.cumsum(rng.normal(size=(51, 3)), axis=0)
    timer = threading.Timer(0.3, _thread.interrupt_main)
    started = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            quadcart.plan(waypoints, max_speed=2.0, max_acceleration=2.0, corridor=0.2, corridor_samples=1000)
    finally:
        timer.cancel()
    # Clarabel's setup (1 to 3 s, with the machine's load) cannot be
    # interrupted; its iterations can. An interrupt honoured only at the end
    # would take the whole plan's 7 s.
    assert time.perf_counter() - started < 5.0


def test_the_size_of_one_plan_is_bounded() -> None:
    line = np.column_stack([np.arange(10_002.0), np.zeros(10_002), np.zeros(10_002)])
    with pytest.raises(quadcart.PlanError, match=r"^`waypoints`: at most 10001 waypoints \(10000 segments\)"):
        quadcart.plan(line, np.ones(10_001))
    zigzag = np.column_stack([np.arange(52.0), np.arange(52) % 2, np.zeros(52)])
    with pytest.raises(quadcart.PlanError, match=r"^`corridor_samples`: 51 corridor segments × 1000 .* 50000"):
        quadcart.plan(zigzag, np.ones(51), corridor=0.3, corridor_samples=1000)
    traj = quadcart.plan(zigzag[:3], np.ones(2))
    with pytest.raises(quadcart.PlanError, match=r"^`samples_per_segment`: must be between 2 and 100000"):
        traj.max_corridor_violation(samples_per_segment=100_001)


def test_every_array_layout_and_dtype_plans_the_same_trajectory() -> None:
    # The contiguous float64 arrays are read straight from their buffer; views,
    # Fortran order, integers, float32 and lists go through numpy's conversion.
    # Both must give the same plan, bit for bit, and refuse what is not real.
    rng = np.random.default_rng(19)
    waypoints = np.round(np.cumsum(rng.uniform(-3, 3, size=(8, 3)), axis=0))
    durations = np.array([1.0, 2.0, 1.5, 1.0, 0.5, 2.0, 1.0])
    reference = quadcart.plan(waypoints, durations)
    wide = np.zeros((8, 6))
    wide[:, ::2] = waypoints
    layouts = {
        "fortran": (np.asfortranarray(waypoints), durations),
        "strided view": (wide[:, ::2], np.repeat(durations, 2)[::2]),
        "negative strides": (waypoints[::-1].copy()[::-1], durations[::-1].copy()[::-1]),
        "int64": (waypoints.astype(np.int64), durations),
        "float32": (waypoints.astype(np.float32), durations.astype(np.float32)),
        "lists": (waypoints.tolist(), durations.tolist()),
    }
    for name, (w, d) in layouts.items():
        traj = quadcart.plan(w, d)
        assert np.array_equal(traj.coefficients, reference.coefficients), name
        assert traj.cost == reference.cost, name
        np.testing.assert_array_equal(traj.waypoints, waypoints, err_msg=name)
    for bad, what in ((waypoints > 0, "booleans"), (waypoints + 1j, "complex numbers"), (waypoints.astype(str), "strings")):
        with pytest.raises(quadcart.QuadcartError, match=f"`waypoints`: expected real numbers .*got {what}"):
            quadcart.plan(bad, durations)
        with pytest.raises(quadcart.QuadcartError, match=f"`durations`: expected real numbers .*got {what}"):
            quadcart.plan(waypoints, bad[:, 0])
