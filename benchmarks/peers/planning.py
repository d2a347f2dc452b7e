"""1. Unconstrained minimum-snap planning against rotorpy, minsnap-trajectories
and spline-trajectory.

The problem of the planner benches: `m` random unit steps, 1 s segments,
degree 7, minimum snap, velocity, acceleration and jerk zero at both ends.
Every peer is configured to the same optimum:

- rotorpy `MinSnap(points, v_avg=1)`: its time allocation is distance / v_avg,
  so unit steps give 1 s segments; continuity up to snap and zero end
  velocity, acceleration and jerk are built in. Its velocity bound at each
  segment's midpoint is made inactive (`v_max=1e6`), and it also plans yaw
  (all zero here), a fourth QP solved by cvxopt like the three axes.
- minsnap-trajectories `generate_trajectory(..., degree=7,
  idx_minimized_orders=4, num_continuous_orders=4)`: continuity up to jerk,
  with velocity, acceleration and jerk given as zero at the end waypoints;
  Bry & Roy's closed form (dense).
- spline-trajectory `SepticSpline3D(times, waypoints, BoundaryConditions3D())`:
  the septic MINCO spline, zero end velocity, acceleration and jerk.

Each output is sampled on 100 points a segment and compared with quadcart's
(largest position difference); only answers within 1e-6 m count.
"""

from __future__ import annotations

from typing import Any

import numpy as np

import quadcart
from common import Config, Section, optional_import
from harness import Candidate, Timing, fmt_ratio, fmt_timing, interleaved
from problems import dense_times, evaluate, unit_steps

SIZES = (4, 19, 99, 999)
TOLERANCE = 1e-6  # m
DENSE = ("rotorpy MinSnap", "minsnap-trajectories")  # O(m³) dense solves


def _rotorpy() -> tuple[Any, str | None]:
    mod, err = optional_import("rotorpy.trajectories.minsnap")
    return (mod.MinSnap if mod else None), err


def candidates(m: int) -> tuple[list[Candidate], dict[str, Any], dict[str, str]]:
    """The contenders for `m` segments, where each stores its last answer as
    `(coefficients (m, 3, 8) ascending, durations)` or a sampler, and the peers
    that are unavailable with why."""
    waypoints = unit_steps(m)
    durations = np.ones(m)
    last: dict[str, Any] = {}
    missing: dict[str, str] = {}
    out: list[Candidate] = []

    def quadcart_plan() -> None:
        last["quadcart"] = quadcart.plan(waypoints, durations)

    out.append(Candidate("quadcart", quadcart_plan))

    min_snap, err = _rotorpy()
    if min_snap is not None:

        def rotorpy_plan() -> None:
            last["rotorpy MinSnap"] = min_snap(waypoints, v_max=1e6, v_avg=1.0, verbose=False)

        out.append(Candidate("rotorpy MinSnap", rotorpy_plan))
    else:
        missing["rotorpy MinSnap"] = err or ""

    ms, err = optional_import("minsnap_trajectories")
    if ms is not None:
        zero = np.zeros(3)
        refs = [ms.Waypoint(time=float(i), position=waypoints[i]) for i in range(m + 1)]
        for i in (0, m):
            refs[i] = ms.Waypoint(
                time=float(i), position=waypoints[i], velocity=zero, acceleration=zero, jerk=zero
            )

        def minsnap_plan() -> None:
            last["minsnap-trajectories"] = ms.generate_trajectory(
                refs, 7, idx_minimized_orders=4, num_continuous_orders=4, algorithm="closed-form"
            )

        out.append(Candidate("minsnap-trajectories", minsnap_plan))
    else:
        missing["minsnap-trajectories"] = err or ""

    st, err = optional_import("spline_trajectory")
    if st is not None:
        times = [float(i) for i in range(m + 1)]
        bc = st.BoundaryConditions3D()

        def spline_plan() -> None:
            last["spline-trajectory"] = st.SepticSpline3D(times, waypoints, bc)

        out.append(Candidate("spline-trajectory", spline_plan))
        last["_deriv"] = st.Deriv.Pos
    else:
        missing["spline-trajectory"] = err or ""
    return out, last, missing


def positions(name: str, answer: Any, last: dict[str, Any], t: np.ndarray, m: int) -> np.ndarray:
    """Samples `(N, 3)` of a candidate's answer at `t`."""
    if name == "quadcart":
        return answer.sample(t)
    if name == "rotorpy MinSnap":
        # x_poly: (m, 3, 8) in descending powers of the local time.
        return evaluate(answer.x_poly[:, :, ::-1], np.asarray(answer.delta_t), t)
    if name == "minsnap-trajectories":
        # coefficients: (m, 8, 3) ascending, local time.
        return evaluate(np.transpose(answer.coefficients, (0, 2, 1)), answer.durations, t)
    if name == "spline-trajectory":
        return np.asarray(answer.evaluate_batch(t, last["_deriv"]))
    raise KeyError(name)


def run(cfg: Config) -> Section:
    sizes = SIZES[:1] if cfg.quick else SIZES
    settings = cfg.timing()
    rows: list[list[str]] = []
    failures: list[str] = []
    unavailable: dict[str, str] = {}
    previous: dict[str, tuple[int, float]] = {}
    values: dict[str, float] = {}
    for m in sizes:
        cands, last, missing = candidates(m)
        unavailable.update(missing)
        for c in cands:
            if c.name in DENSE and c.name in previous:
                m0, t0 = previous[c.name]
                c.estimate = t0 * (m / m0) ** 3
        timings = interleaved(cands, **settings)  # type: ignore[arg-type]
        t = dense_times(np.ones(m), 100)
        ours = timings["quadcart"]
        reference = positions("quadcart", last["quadcart"], last, t, m) if "quadcart" in last else None
        for c in cands:
            tm: Timing = timings[c.name]
            if tm.ok:
                previous[c.name] = (m, tm.median)
                values[f"time {m} {c.name}"] = tm.median
            elif tm.estimated is not None:
                values[f"estimate {m} {c.name}"] = tm.estimated
            diff = "–"
            if c.name != "quadcart" and c.name in last and reference is not None:
                try:
                    d = float(np.max(np.abs(positions(c.name, last[c.name], last, t, m) - reference)))
                except Exception as err:  # noqa: BLE001 - an unexpected API is reported
                    tm.error = f"{type(err).__name__}: {err}"
                    d = float("nan")
                diff = f"{d:.1e} m"
                if not d <= TOLERANCE:
                    failures.append(f"planning, {m} segments: {c.name} differs by {d:.2e} m")
                    diff += " ✗"
            if tm.error:
                failures.append(f"planning, {m} segments: {c.name} failed: {tm.error}")
            ratio = "1" if c.name == "quadcart" else fmt_ratio(tm, ours)
            rows.append([str(m), c.name, fmt_timing(tm), ratio, diff])
        for name in missing:
            rows.append([str(m), name, "not installed", "–", "–"])
    section = Section.compared(
        "Minimum-snap planning (unconstrained)",
        ["segments", "implementation", "time per plan", "peer / quadcart", "max ‖Δp‖ vs quadcart"],
        rows, failures, [f"{k}: {v}" for k, v in unavailable.items()], values
    )
    section.notes.append(
        "Random unit steps, 1 s segments, degree 7, zero end velocity, acceleration and jerk; "
        "one plan of all three axes from numpy arrays to a trajectory object (for quadcart the Python "
        "binding adds about 1 µs to the Rust bench's figures). "
        "Positions compared on 100 samples a segment. rotorpy's `MinSnap` solves four dense QPs "
        "with cvxopt (x, y, z and yaw); minsnap-trajectories' closed form and rotorpy are dense "
        "(`O(m³)`): a size whose single call is estimated (time at the previous size × (m/m₀)³) "
        f"above {settings['cap']:.0f} s is not run, and its ratio is marked `~`."
    )
    return section
