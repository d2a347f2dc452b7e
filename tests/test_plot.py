"""quadcart.plot: the figures hold the data they claim to show.

Every figure is built from real results (a simulated identification, planned
trajectories, a closed-loop flight) and then read back: the lines carry the
arrays they were given, the ±3σ bands are estimate ± 3 std, the corridors are
the planner's (4.25) regions, there is one saturated span per saturated
stretch, and the axis labels name their units.
"""

from __future__ import annotations

import math
import re
import struct
import subprocess
import sys
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, cast

import numpy as np
import pytest
from numpy.typing import NDArray
from test_estimator import excited_flight, truth

import quadcart
import quadcart.plot as qp  # imports without matplotlib; drawing needs it

pytest.importorskip("matplotlib")

from matplotlib.artist import Artist  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
from matplotlib.text import Text  # noqa: E402

from hostile import DEEP

# The README's corridor example, with a second constrained segment.
WAYPOINTS = np.array([[0, 0, 1], [2, 0, 1], [2, 2, 1.5], [4, 2, 1]], dtype=float)
DURATIONS = [2.0, 2.0, 2.5]
CORRIDOR = [np.inf, 0.1, 0.3]
PROJECTIONS = {"x-y": (0, 1), "x-z": (0, 2), "y-z": (1, 2)}


# ---- helpers ---------------------------------------------------------------------------------


def axes(fig: Figure, label: str) -> Axes:
    found = [ax for ax in fig.axes if ax.get_label() == label]
    assert len(found) == 1, (label, [ax.get_label() for ax in fig.axes])
    return found[0]


def line(ax: Axes, label: str) -> Line2D:
    found = [ln for ln in ax.get_lines() if ln.get_label() == label]
    assert len(found) == 1, (label, [ln.get_label() for ln in ax.get_lines()])
    return found[0]


def xy(ln: Line2D) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    return np.asarray(ln.get_xdata(), dtype=float), np.asarray(ln.get_ydata(), dtype=float)


def data3d(ln: Line2D) -> NDArray[np.float64]:
    """(n, 3) points of a 3D line."""
    return np.array(cast(Any, ln).get_data_3d(), dtype=float).T


def with_gid(artists: Any, gid: str) -> list[Artist]:
    return [a for a in artists if a.get_gid() == gid]


def vertices(patch: Artist) -> NDArray[np.float64]:
    """A patch's outline in data coordinates."""
    assert isinstance(patch, Patch)
    return np.asarray(patch.get_path().transformed(patch.get_patch_transform()).vertices, dtype=float)


def outline(band: PolyCollection) -> NDArray[np.float64]:
    """The vertices of a fill_between band (data coordinates)."""
    return np.asarray(band.get_paths()[0].vertices, dtype=float)


def inside_convex(polygon: NDArray[np.float64], points: NDArray[np.float64], tol: float) -> NDArray[np.bool_]:
    """Whether each point is inside the convex ``polygon`` or within ``tol`` of it."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    keep = np.linalg.norm(edges, axis=1) > 0
    start, edges = polygon[keep], edges[keep]
    orientation = np.sign(polygon_area_signed(polygon))
    rel = points[:, None, :] - start[None, :, :]
    cross = orientation * (edges[None, :, 0] * rel[..., 1] - edges[None, :, 1] * rel[..., 0])
    distance = cross / np.linalg.norm(edges, axis=1)[None, :]
    result: NDArray[np.bool_] = (distance >= -tol).all(axis=1)
    return result


def polygon_area_signed(v: NDArray[np.float64]) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def polygon_area(v: NDArray[np.float64]) -> float:
    return abs(polygon_area_signed(v))


def runs(flags: NDArray[np.float64]) -> list[tuple[int, int]]:
    """(first, last) of every stretch of non-zero flags, by a plain loop."""
    out: list[tuple[int, int]] = []
    start = None
    for k, flag in enumerate(flags):
        if flag and start is None:
            start = k
        if not flag and start is not None:
            out.append((start, k - 1))
            start = None
    if start is not None:
        out.append((start, len(flags) - 1))
    return out


# ---- data --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def vehicle() -> quadcart.Vehicle:
    return quadcart.Vehicle.prometheus()


@pytest.fixture(scope="module")
def recording(vehicle: quadcart.Vehicle) -> dict[str, Any]:
    """Open-loop doublets at 222 Hz with IMU noise (tests/test_estimator.py)."""
    return excited_flight(vehicle, 2.0, np.random.default_rng(7))


@pytest.fixture(scope="module")
def identified(vehicle: quadcart.Vehicle, recording: dict[str, Any]) -> quadcart.Identification:
    guesses: Any = {name: 0.6 * value for name, value in truth(vehicle).items()}
    r = recording
    return quadcart.identify(vehicle, r["t"], r["gyro"], r["accel_z"], r["u_in"], initial=guesses)


@pytest.fixture(scope="module")
def constrained() -> quadcart.Trajectory:
    return quadcart.plan(WAYPOINTS, DURATIONS, corridor=CORRIDOR, corridor_mode="guaranteed")


@pytest.fixture(scope="module")
def free() -> quadcart.Trajectory:
    return quadcart.plan(WAYPOINTS, DURATIONS)


@pytest.fixture(scope="module")
def flight() -> Any:
    """The default mission, flown fast enough to saturate the allocation now and then."""
    scenario = quadcart.Scenario.default().to_dict()
    scenario["trajectory"].update(max_speed=5.0, max_acceleration=12.0)
    scenario["duration"] = 8.0
    with pytest.warns(quadcart.InfeasibleWarning):
        return quadcart.simulate(scenario)


@dataclass
class StandInFlight:
    """The attributes of a quadcart.FlightResult that quadcart.plot reads."""

    t: NDArray[np.float64]
    centre_of_mass: NDArray[np.float64]
    reference_position: NDArray[np.float64]
    tracking_error: NDArray[np.float64]
    attitude_error: NDArray[np.float64]
    u_in: NDArray[np.float64]
    saturated: NDArray[np.bool_]
    cart_angle: NDArray[np.float64]
    trajectory: quadcart.Trajectory


@pytest.fixture(scope="module")
def stand_in(vehicle: quadcart.Vehicle, constrained: quadcart.Trajectory) -> StandInFlight:
    """An open-loop flight of the vehicle with the cart sweeping, flown along the
    planned trajectory's reference with commands that leave [0, 1] three times."""
    dt = 1.0 / 222.0
    steps = int(round(constrained.duration / dt))
    t = np.arange(steps + 1) * dt
    u = np.tile(quadcart.hover_command(vehicle), (steps + 1, 1))
    u[:, :] += 0.02 * np.sin(2 * math.pi * 0.7 * t)[:, None] * np.array([1.0, -1.0, 1.0, -1.0])
    u[200:230, 0] = 1.1
    u[600:603, 2] = -0.05
    u[steps - 4 :, 1] = 1.05  # saturated up to the last sample
    held = np.clip(u, 0.0, 1.0)
    flight = quadcart.simulate_open_loop(
        vehicle, held[:-1], steps * dt, dt=dt, cart={"profile": "sweep", "from": 0.0, "to": 1.0, "rate": 0.5}
    )
    reference = constrained.sample(t)
    com = reference + 0.1 * (flight["com"] - flight["com"][0])
    w = np.clip(np.abs(flight["attitude"][:, 0]), 0.0, 1.0)
    return StandInFlight(
        t=t,
        centre_of_mass=com,
        reference_position=reference,
        tracking_error=np.linalg.norm(com - reference, axis=1),
        attitude_error=2.0 * np.arccos(w),
        u_in=held,
        saturated=np.any(u != held, axis=1),
        cart_angle=flight["cart_angle"],
        trajectory=constrained,
    )


# ---- identification (Figs. 3.1, 3.2) -----------------------------------------------------------


def test_identification_draws_measured_and_estimated_rates_per_axis(
    identified: quadcart.Identification, recording: dict[str, Any]
) -> None:
    fig = qp.identification(identified, t=recording["t"], gyro=recording["gyro"])
    for axis, name in enumerate("xyz"):
        ax = axes(fig, f"omega_{name}")
        x, y = xy(line(ax, "measured"))
        np.testing.assert_array_equal(x, recording["t"])
        np.testing.assert_array_equal(y, recording["gyro"][:, axis])
        np.testing.assert_array_equal(xy(line(ax, "estimated"))[1], identified.omega[:, axis])
        assert "rad/s" in ax.get_ylabel()
    assert axes(fig, "omega_z").get_xlabel() == "t (s)"


def test_identification_draws_every_parameter_with_its_3_sigma_band_and_the_truth(
    vehicle: quadcart.Vehicle, identified: quadcart.Identification, recording: dict[str, Any]
) -> None:
    t = recording["t"]
    fig = qp.identification(identified, t=t, gyro=recording["gyro"], truth=vehicle)
    names = identified.names
    assert len(fig.axes) == 3 + len(names)
    independent = truth(vehicle)  # thrust / mass, thrust / inertia, from the vehicle's own numbers
    units = {"max_thrust_over_mass": "m/s²", "max_thrust_over_ixx": "1/(m·s²)", "max_torque_over_izz": "1/s²",
             "cog_offset_x": "(m)", "motor_time_constant": "(s)"}
    for p, name in enumerate(names):
        ax = axes(fig, name)
        assert len(ax.get_lines()) == 2  # estimate, truth
        x, y = xy(line(ax, "estimate"))
        np.testing.assert_array_equal(x, t)
        np.testing.assert_array_equal(y, identified.parameters[:, p])
        truth_y = xy(line(ax, "truth"))[1]
        assert np.ptp(truth_y) == 0.0  # horizontal
        if name in independent:
            assert truth_y[0] == pytest.approx(independent[name], rel=1e-12)
        bands = [c for c in ax.collections if isinstance(c, PolyCollection)]
        assert len(bands) == 1 and bands[0].get_label() == "±3σ"
        band = outline(bands[0])
        value, sigma = identified.parameters[:, p], identified.std[:, p]
        for k in (0, 1, len(t) // 2, len(t) - 1):
            at_k = band[band[:, 0] == t[k], 1]
            np.testing.assert_allclose(
                [at_k.min(), at_k.max()], [value[k] - 3 * sigma[k], value[k] + 3 * sigma[k]], rtol=1e-12
            )
        if name in units:
            assert units[name] in ax.get_ylabel(), ax.get_ylabel()
        # The converged estimate and the truth are in view.
        lo, hi = ax.get_ylim()
        assert lo <= min(value[-1], truth_y[0]) and max(value[-1], truth_y[0]) <= hi


def test_identification_draws_a_truth_line_only_where_the_truth_is_known(
    identified: quadcart.Identification, recording: dict[str, Any]
) -> None:
    fig = qp.identification(
        replace(identified, gyro=None), t=recording["t"], truth={"motor_time_constant": 0.04, "cog_offset_y": math.nan},
        names=["motor_time_constant", "cog_offset_y", "max_thrust_over_mass"],
    )
    assert [ax.get_label() for ax in fig.axes[3:]] == ["motor_time_constant", "cog_offset_y", "max_thrust_over_mass"]
    assert [len(ax.get_lines()) for ax in fig.axes[3:]] == [2, 1, 1]
    assert xy(line(fig.axes[3], "truth"))[1][0] == 0.04
    # Without the gyro the rate axes show the estimate only.
    assert [ln.get_label() for ln in axes(fig, "omega_y").get_lines()] == ["estimated"]


def test_identification_takes_times_and_gyro_from_the_result_when_it_has_them(
    identified: quadcart.Identification, recording: dict[str, Any]
) -> None:
    fig = qp.identification(identified)
    np.testing.assert_array_equal(xy(line(axes(fig, "omega_x"), "measured"))[0], recording["t"])
    np.testing.assert_array_equal(xy(line(axes(fig, "omega_x"), "measured"))[1], recording["gyro"][:, 0])


def test_identification_of_a_flight_draws_its_gyro_estimates_and_summary_truths(flight: Any) -> None:
    fig = qp.identification(flight)
    names = flight.parameter_names
    assert [ax.get_label() for ax in fig.axes] == ["omega_x", "omega_y", "omega_z", *names]
    for axis, name in enumerate("xyz"):
        ax = axes(fig, f"omega_{name}")
        np.testing.assert_array_equal(xy(line(ax, "measured"))[1], flight.imu_gyro[:, axis])
        np.testing.assert_array_equal(xy(line(ax, "true"))[1], flight.omega[:, axis])
    truths = flight.summary["parameters"]
    for p, name in enumerate(names):
        ax = axes(fig, name)
        assert len(ax.get_lines()) == 2
        np.testing.assert_array_equal(xy(line(ax, "estimate")), (flight.t, flight.estimate[:, p]))
        assert xy(line(ax, "truth"))[1][0] == truths[name]["truth"]
        (band,) = [c for c in ax.collections if isinstance(c, PolyCollection)]
        top = outline(band)[:, 1].max()
        assert top == pytest.approx(np.max(flight.estimate[:, p] + 3 * flight.estimate_std[:, p]), rel=1e-12)


def test_identification_rejects_what_it_cannot_draw(identified: quadcart.Identification, recording: dict[str, Any]) -> None:
    t = recording["t"]
    with pytest.raises(quadcart.QuadcartError, match="`t`"):
        qp.identification(identified, t=t[:-1])
    with pytest.raises(quadcart.QuadcartError, match="`gyro`"):
        qp.identification(identified, t=t, gyro=recording["gyro"][:, :2])
    with pytest.raises(quadcart.QuadcartError, match="`names`"):
        qp.identification(identified, t=t, names=["max_thrust_over_mas"])
    with pytest.raises(quadcart.QuadcartError, match="`truth`"):
        qp.identification(identified, t=t, truth={"mass": 1.65})


# ---- trajectory (Fig. 4.1) ----------------------------------------------------------------------


def test_trajectory_lines_are_the_samples_and_the_setpoints(constrained: quadcart.Trajectory) -> None:
    fig = qp.trajectory(constrained, samples=300)
    assert [ax.get_label() for ax in fig.axes] == ["3d", "x-y", "x-z", "y-z"]
    expected = constrained.sample(np.linspace(0.0, constrained.duration, 300))
    ax3 = axes(fig, "3d")
    np.testing.assert_allclose(data3d(line(ax3, "trajectory")), expected, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(data3d(line(ax3, "setpoints")), WAYPOINTS)
    assert (ax3.get_xlabel(), ax3.get_ylabel(), cast(Any, ax3).get_zlabel()) == ("x (m)", "y (m)", "z (m)")
    for label, (a, b) in PROJECTIONS.items():
        ax = axes(fig, label)
        x, y = xy(line(ax, "trajectory"))
        np.testing.assert_allclose(np.column_stack([x, y]), expected[:, [a, b]], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(np.column_stack(xy(line(ax, "setpoints"))), WAYPOINTS[:, [a, b]])
        assert (ax.get_xlabel(), ax.get_ylabel()) == (f"{'xyz'[a]} (m)", f"{'xyz'[b]} (m)")


def test_one_corridor_patch_per_constrained_segment_and_projection(
    constrained: quadcart.Trajectory, free: quadcart.Trajectory
) -> None:
    constrained_segments = sum(math.isfinite(w) for w in CORRIDOR)
    fig = qp.trajectory(constrained, unconstrained=free)  # the corridor comes with the trajectory
    assert len(fig.axes) == 8
    for prefix in ("", "unconstrained "):
        assert len(with_gid(axes(fig, prefix + "3d").collections, "corridor")) == constrained_segments
        for label in PROJECTIONS:
            patches = with_gid(axes(fig, prefix + label).patches, "corridor")
            assert len(patches) == constrained_segments
    # The same corridors around the unconstrained trajectory, and the same limits.
    for label in PROJECTIONS:
        left, right = axes(fig, label), axes(fig, "unconstrained " + label)
        for p, q in zip(with_gid(left.patches, "corridor"), with_gid(right.patches, "corridor")):
            np.testing.assert_array_equal(vertices(p), vertices(q))
        np.testing.assert_allclose(left.get_xlim(), right.get_xlim())
        np.testing.assert_allclose(left.get_ylim(), right.get_ylim())
    # Given explicitly: one width for all, or none.
    fig = qp.trajectory(free, corridor=0.2)
    assert all(len(with_gid(axes(fig, label).patches, "corridor")) == 3 for label in PROJECTIONS)
    fig = qp.trajectory(constrained, corridor=[None, math.inf, 0.3])
    assert all(len(with_gid(axes(fig, label).patches, "corridor")) == 1 for label in PROJECTIONS)
    fig = qp.trajectory(free)
    assert not with_gid(axes(fig, "x-y").patches, "corridor")
    assert not with_gid(axes(fig, "3d").collections, "corridor")


def test_corridor_patch_of_a_segment_in_the_y_z_plane_is_its_closed_form(free: quadcart.Trajectory) -> None:
    # Segment 1, (2, 0, 1) -> (2, 2, 1.5): u = (0, 4, 1)/√17. An offset d ⊥ u with
    # ‖d‖∞ <= δ has |d_x| <= δ, |d_z| <= δ and d_y = -d_z / 4; so in x-y the corridor
    # is the rectangle [2 - δ, 2 + δ] × [-δ/4, 2 + δ/4].
    delta = 0.1
    fig = qp.trajectory(free, corridor=[math.inf, delta, math.inf])
    (patch,) = with_gid(axes(fig, "x-y").patches, "corridor")
    v = vertices(patch)
    np.testing.assert_allclose(v.min(axis=0), [2 - delta, -delta / 4], atol=1e-12)
    np.testing.assert_allclose(v.max(axis=0), [2 + delta, 2 + delta / 4], atol=1e-12)
    assert polygon_area(v) == pytest.approx(2 * delta * (2 + delta / 2), rel=1e-12)
    # In y-z, d_z = -4 d_y with |d_z| <= δ: the offsets span δ√17/2 across u, and the
    # ends are the lines normal to u: a rectangle of √17/2 by δ√17/2.
    (patch,) = with_gid(axes(fig, "y-z").patches, "corridor")
    assert polygon_area(vertices(patch)) == pytest.approx(17 * delta / 4, rel=1e-12)


def test_corridor_patches_contain_the_trajectory_that_respects_them(
    constrained: quadcart.Trajectory, free: quadcart.Trajectory
) -> None:
    assert constrained.max_corridor_violation() < 1e-6
    fig = qp.trajectory(constrained, unconstrained=free)
    starts = constrained.start_times
    outside = 0
    for label, (a, b) in PROJECTIONS.items():
        shapes = [vertices(p) for p in with_gid(axes(fig, label).patches, "corridor")]
        for shape, segment in zip(shapes, [i for i, w in enumerate(CORRIDOR) if math.isfinite(w)]):
            t = np.linspace(starts[segment], starts[segment + 1], 200)
            assert inside_convex(shape, constrained.sample(t)[:, [a, b]], tol=1e-6).all()
            outside += int((~inside_convex(shape, free.sample(t)[:, [a, b]], tol=-1e-6)).sum())
    assert outside > 0  # without the constraints the trajectory leaves the corridor


def test_corridor_patches_contain_every_point_of_an_oblique_corridor() -> None:
    # Random points of the (4.25) region around a segment along (1, 1, 1): a hexagonal prism.
    waypoints = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [1.0, 2.0, 1.0]])
    traj = quadcart.plan(waypoints, [1.0, 1.0])
    delta = 0.2
    fig = qp.trajectory(traj, corridor=[delta, math.inf])
    rng = np.random.default_rng(5)
    u = np.ones(3) / math.sqrt(3.0)
    p = rng.uniform(-0.5, 1.5, size=(20000, 3))
    s = p @ u
    d = p - s[:, None] * u
    region = p[(np.abs(d).max(axis=1) <= delta) & (s >= 0) & (s <= math.sqrt(3.0))]
    assert len(region) > 500
    length = math.sqrt(3.0)
    for label, (a, b) in PROJECTIONS.items():
        (patch,) = with_gid(axes(fig, label).patches, "corridor")
        shape = vertices(patch)
        assert inside_convex(shape, region[:, [a, b]], tol=1e-12).all()
        # And no larger: above every vertex lies a point of the region. Along the
        # hidden axis c, p(c) = v + c e_c has s(c) = v·u + c u_c and the offset
        # d(c) = d(0) + c (e_c - u_c u), all linear in c: intersect the intervals.
        c_axis = 3 - a - b
        for v2 in shape:
            v = np.zeros(3)
            v[[a, b]] = v2
            e = np.eye(3)[c_axis]
            s0, d0, g = v @ u, v - (v @ u) * u, e - u[c_axis] * u
            # Each constraint as coeff · c <= bound: |d0_k + g_k c| <= δ, 0 <= s0 + u_c c <= L.
            constraints = [(g[k], delta - d0[k]) for k in range(3)] + [(-g[k], delta + d0[k]) for k in range(3)]
            constraints += [(-u[c_axis], s0), (u[c_axis], length - s0)]
            lo, hi = -math.inf, math.inf
            for coeff, bound in constraints:
                if abs(coeff) < 1e-15:
                    assert bound >= -1e-9
                elif coeff > 0:
                    hi = min(hi, bound / coeff)
                else:
                    lo = max(lo, bound / coeff)
            assert lo <= hi + 1e-9, (label, v2)


def test_trajectory_rejects_corridors_of_the_wrong_shape(free: quadcart.Trajectory) -> None:
    with pytest.raises(quadcart.QuadcartError, match="`corridor`"):
        qp.trajectory(free, corridor=[0.1, 0.1])
    with pytest.raises(quadcart.QuadcartError, match="`corridor`"):
        qp.trajectory(free, corridor=[0.1, -0.1, 0.1])
    with pytest.raises(quadcart.QuadcartError, match="`corridor`"):
        qp.trajectory(free, corridor=[0.1, math.nan, 0.1])
    with pytest.raises(quadcart.QuadcartError, match="`waypoints`"):
        qp.trajectory(free, waypoints=np.zeros((4, 2)))
    with pytest.raises(quadcart.QuadcartError, match="`samples`"):
        qp.trajectory(free, samples=1)


# ---- tracking -------------------------------------------------------------------------------------


def check_tracking(fig: Figure, flight: Any) -> None:
    assert {ax.get_label() for ax in fig.axes} == {"3d", "x-y", "position error", "attitude error", "motor", "cart"}
    t = flight.t
    reference, flown = flight.reference_position, flight.centre_of_mass
    ax3 = axes(fig, "3d")
    np.testing.assert_array_equal(data3d(line(ax3, "reference")), reference)
    np.testing.assert_array_equal(data3d(line(ax3, "flown")), flown)
    ax = axes(fig, "x-y")
    np.testing.assert_array_equal(np.column_stack(xy(line(ax, "reference"))), reference[:, :2])
    np.testing.assert_array_equal(np.column_stack(xy(line(ax, "flown"))), flown[:, :2])
    corridors = flight.trajectory.corridor
    expected = 0 if corridors is None else int(np.isfinite(corridors).sum())
    assert len(with_gid(ax.patches, "corridor")) == expected

    ax = axes(fig, "position error")
    (error,) = ax.get_lines()
    np.testing.assert_array_equal(xy(error)[1], flight.tracking_error)
    assert ax.get_ylabel() == "position error (m)"
    ax = axes(fig, "attitude error")
    (attitude,) = ax.get_lines()
    np.testing.assert_allclose(xy(attitude)[1], flight.attitude_error * 180 / math.pi, rtol=1e-12)
    assert ax.get_ylabel() == "attitude error (deg)"
    ax = axes(fig, "cart")
    np.testing.assert_array_equal(xy(ax.get_lines()[0])[1], flight.cart_angle)
    assert "(rad)" in ax.get_ylabel() and ax.get_xlabel() == "t (s)"

    ax = axes(fig, "motor")
    for rotor in range(4):
        x, y = xy(line(ax, f"rotor {rotor}"))
        np.testing.assert_array_equal(x, t)
        np.testing.assert_array_equal(y, flight.u_in[:, rotor])
    spans = with_gid(ax.patches, "saturated")
    stretches = runs(flight.saturated)
    assert len(spans) == len(stretches)
    period = t[1] - t[0]
    for span, (first, last) in zip(spans, stretches):
        x = vertices(span)[:, 0]
        end = t[last + 1] if last + 1 < len(t) else t[last] + period
        np.testing.assert_allclose([x.min(), x.max()], [t[first], end], rtol=0, atol=1e-12)


def test_tracking_shows_reference_flown_path_errors_and_each_saturated_stretch(flight: Any) -> None:
    # The fast mission saturates the allocation in several stretches (1.3 s in all).
    assert len(runs(flight.saturated)) >= 2 and flight.summary["saturation_s"] > 0
    fig = qp.tracking(flight)
    check_tracking(fig, flight)
    title = [text.get_text() for text in fig.findobj(Text) if str(flight.scenario["name"]) in text.get_text()]
    assert len(title) == 1 and "tracking rmse" in title[0]


def test_tracking_takes_any_object_with_the_flight_attributes(stand_in: StandInFlight) -> None:
    assert len(runs(stand_in.saturated)) == 3  # in the middle, a short one, and one to the end
    check_tracking(qp.tracking(stand_in), stand_in)


def test_tracking_takes_saturated_as_0_and_1_too(stand_in: StandInFlight) -> None:
    # A flag column of numbers (a log another program wrote) draws the same stretches.
    numbers = replace(stand_in, saturated=stand_in.saturated.astype(float))
    spans = with_gid(axes(qp.tracking(numbers), "motor").patches, "saturated")
    assert len(spans) == len(runs(stand_in.saturated)) == 3


def test_trajectory_options_passed_positionally_warn_and_still_draw(constrained: quadcart.Trajectory) -> None:
    with pytest.warns(FutureWarning, match=r"use trajectory\(traj, waypoints=\.\.\., corridor=\.\.\.\)$"):
        fig = qp.trajectory(constrained, constrained.waypoints, 0.25)
    assert len(with_gid(axes(fig, "x-y").patches, "corridor")) == len(constrained.durations)


def test_tracking_rejects_arrays_of_the_wrong_length(stand_in: StandInFlight) -> None:
    short = replace(stand_in, cart_angle=stand_in.cart_angle[:-1])
    with pytest.raises(quadcart.QuadcartError, match="`cart_angle`"):
        qp.tracking(short)


# ---- headless output ---------------------------------------------------------------------------------


def test_every_figure_saves_as_a_png_without_pyplot(
    tmp_path: Path, identified: quadcart.Identification, recording: dict[str, Any], constrained: quadcart.Trajectory,
    free: quadcart.Trajectory, flight: Any,
) -> None:
    figures = {
        "identification": qp.identification(identified, t=recording["t"], gyro=recording["gyro"]),
        "flight-identification": qp.identification(flight),
        "trajectory": qp.trajectory(constrained, unconstrained=free),
        "tracking": qp.tracking(flight),
    }
    for name, fig in figures.items():
        assert fig.canvas.manager is None  # not a pyplot figure: nothing to show or close
        path = tmp_path / f"{name}.png"
        fig.savefig(path, dpi=50)
        data = path.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
        width, height = struct.unpack(">II", data[16:24])
        assert (width, height) == tuple(round(50 * s) for s in fig.get_size_inches())
        assert len(data) > 10_000


def test_the_module_imports_without_matplotlib_and_says_how_to_install_it() -> None:
    code = (
        "import sys; sys.modules['matplotlib'] = None\n"
        "import numpy as np, quadcart, quadcart.plot as qp\n"
        "traj = quadcart.plan([[0, 0, 0], [1, 0, 0]], [1.0])\n"
        "try:\n"
        "    qp.trajectory(traj)\n"
        "except ImportError as err:\n"
        "    print(err)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "pip install 'quadcart[plot]'" in out


# ---- a PX4 log's identification ------------------------------------------------------------


@pytest.fixture(scope="module")
def px4_result(real_log_path: Path) -> quadcart.Identification:
    """quadcart.px4.identify on the real flight, no vehicle: only the hover balance is identifiable."""
    import quadcart.px4

    return quadcart.px4.identify(real_log_path)


def is_grey(artist_colour: Any) -> bool:
    from matplotlib.colors import to_rgba

    r, g, b, _ = to_rgba(artist_colour)
    return r == g == b


def test_identification_of_a_px4_log_greys_what_was_not_identifiable(px4_result: quadcart.Identification) -> None:
    result = px4_result
    fig = qp.identification(result)
    names = result.names
    assert [ax.get_label() for ax in fig.axes] == ["omega_x", "omega_y", "omega_z", *names]
    for axis, name in enumerate("xyz"):
        ax = axes(fig, f"omega_{name}")
        np.testing.assert_array_equal(xy(line(ax, "measured")), (result.t, result.gyro[:, axis]))
        np.testing.assert_array_equal(xy(line(ax, "estimated"))[1], result.omega[:, axis])
    assert result.identifiable is not None and result.guess is not None and result.px4 is not None
    assert not all(result.identifiable.values()) and any(result.identifiable.values())
    for p, name in enumerate(names):
        ax = axes(fig, name)
        estimate = line(ax, "estimate")
        np.testing.assert_array_equal(xy(estimate), (result.t, result.parameters[:, p]))
        guess = xy(line(ax, "guess"))[1]
        assert np.ptp(guess) == 0.0 and guess[0] == result.guess[name]
        (band,) = [c for c in ax.collections if isinstance(c, PolyCollection)]
        top = outline(band)[:, 1].max()
        assert top == pytest.approx(np.max(result.parameters[:, p] + 3 * result.std[:, p]), rel=1e-12)
        notes = [text for text in ax.texts if text.get_gid() == "not identifiable"]
        if result.identifiable[name]:
            assert notes == [] and not is_grey(estimate.get_color()), name
            assert ax.get_facecolor()[:3] == (1.0, 1.0, 1.0)
        else:
            assert [text.get_text() for text in notes] == ["not identifiable"], name
            assert is_grey(estimate.get_color()) and is_grey(band.get_facecolor()[0]), name
            assert is_grey(ax.get_facecolor()) and ax.get_facecolor()[0] < 1.0
            assert "not identifiable" in ax.get_title()
            # Held at the guess (through the filter's coordinates: to the last bit or so).
            np.testing.assert_allclose(xy(estimate)[1], result.guess[name], rtol=1e-12, atol=1e-15)
        px4_lines = [ln for ln in ax.get_lines() if ln.get_label() == "PX4 hover_thrust_estimate"]
        if name == "max_thrust_over_mass":
            (px4_line,) = px4_lines
            assert xy(px4_line)[1][0] == result.px4["max_thrust_over_mass"]
            lo, hi = ax.get_ylim()
            assert lo <= min(result.px4["max_thrust_over_mass"], result.guess[name])
            assert hi >= result.final[name][0]
        else:
            assert px4_lines == []


def test_identification_of_a_px4_log_marks_what_was_frozen_on_request(px4_result: quadcart.Identification) -> None:
    # As quadcart.px4.identify(..., frozen=["max_thrust_over_mass"]) reports it: supported, but held.
    result = replace(px4_result, frozen=["max_thrust_over_mass", *px4_result.frozen])
    fig = qp.identification(result, names=["max_thrust_over_mass", "motor_time_constant"])
    ax = axes(fig, "max_thrust_over_mass")
    assert [text.get_text() for text in ax.texts if text.get_gid() == "frozen"] == ["frozen"]
    assert [text.get_gid() for text in axes(fig, "motor_time_constant").texts] == ["not identifiable"]
    # Without PX4's figure (a log without hover_thrust_estimate) there is no line for it.
    assert px4_result.px4 is not None
    bare = replace(px4_result, px4={**px4_result.px4, "max_thrust_over_mass": None})
    fig = qp.identification(bare, names=["max_thrust_over_mass"])
    assert [ln.get_label() for ln in axes(fig, "max_thrust_over_mass").get_lines()] == ["estimate", "guess"]


# ---- bad input: a QuadcartError naming the argument (issue #15) ---------------------------


NOT_AN_OBJECT_WITH_ATTRIBUTES = [1, "trajectory", {"duration": 1.0}, None, DEEP]


@pytest.mark.parametrize("traj", NOT_AN_OBJECT_WITH_ATTRIBUTES, ids=["int", "str", "dict", "None", "deep"])
def test_trajectory_refuses_what_is_not_a_trajectory(traj: Any, free: quadcart.Trajectory) -> None:
    with pytest.raises(quadcart.QuadcartError, match=r"^`traj`: expected a quadcart.Trajectory, got "):
        qp.trajectory(traj)
    with pytest.raises(quadcart.QuadcartError, match=r"^`unconstrained`: expected a quadcart.Trajectory"):
        qp.trajectory(free, unconstrained=traj if traj is not None else True)


@pytest.mark.parametrize(
    ("waypoints", "held"),
    [
        (WAYPOINTS > 1, "booleans"),
        (WAYPOINTS.astype(str), "strings"),
        (WAYPOINTS.astype(bytes), "bytes"),
        (WAYPOINTS + 0j, "complex numbers"),
        ([[0.0, 0.0, None]] * 4, "objects"),
    ],
    ids=["bool", "str", "bytes", "complex", "object"],
)
def test_trajectory_refuses_setpoints_that_are_not_real_numbers(
    waypoints: Any, held: str, free: quadcart.Trajectory
) -> None:
    with pytest.raises(quadcart.QuadcartError, match=rf"^`waypoints`: expected an array of real numbers, got {held}"):
        qp.trajectory(free, waypoints=waypoints)


@pytest.mark.parametrize(
    "corridor",
    [True, False, "0.1", b"0.1", 0.1j, [0.1, True, 0.1], ["0.1", "0.1", "0.1"], np.array([True, True, True]), {}],
    ids=["True", "False", "str", "bytes", "complex", "bool entry", "str entries", "bool array", "dict"],
)
def test_trajectory_refuses_corridor_widths_that_are_not_numbers(corridor: Any, free: quadcart.Trajectory) -> None:
    with pytest.raises(quadcart.QuadcartError, match=r"^`corridor`.*expected a width in m, inf or None, got "):
        qp.trajectory(free, corridor=corridor)


@pytest.mark.parametrize("corridor", [0.0, -0.0, [0.1, 0.0, 0.1], -1.0, math.nan, -math.inf])
def test_trajectory_refuses_corridor_widths_quadcart_plan_refuses(corridor: Any, free: quadcart.Trajectory) -> None:
    # plan's rule: positive, or inf for none (a corridor of width 0 admits no trajectory).
    with pytest.raises(quadcart.QuadcartError, match=r"corridor"):
        quadcart.plan(WAYPOINTS, DURATIONS, corridor=corridor)
    with pytest.raises(quadcart.QuadcartError, match=r"^`corridor`.*width must be positive, inf or None, got "):
        qp.trajectory(free, corridor=corridor)


def test_trajectory_takes_an_infinite_width_as_no_corridor(free: quadcart.Trajectory) -> None:
    fig = qp.trajectory(free, corridor=math.inf)
    assert with_gid(axes(fig, "x-y").patches, "corridor") == []
    fig = qp.trajectory(free, corridor=[None, math.inf, np.float32(0.2)])
    assert len(with_gid(axes(fig, "x-y").patches, "corridor")) == 1


@pytest.mark.parametrize(
    "samples", [DEEP, [500], 500.0, True, "500", None, 1, qp.MAX_SAMPLES + 1],
    ids=["deep", "list", "float", "bool", "str", "None", "1", "max+1"],
)
def test_trajectory_refuses_sample_counts_naming_only_their_type(samples: Any, free: quadcart.Trajectory) -> None:
    with pytest.raises(quadcart.QuadcartError, match=r"^`samples`: expected an integer from 2 to 100000, got ") as err:
        qp.trajectory(free, samples=samples)
    assert len(str(err.value)) < 100


def test_trajectory_takes_a_numpy_integer_sample_count(free: quadcart.Trajectory) -> None:
    fig = qp.trajectory(free, samples=np.int64(50))
    assert len(xy(line(axes(fig, "x-y"), "trajectory"))[0]) == 50


@pytest.mark.parametrize("flight", NOT_AN_OBJECT_WITH_ATTRIBUTES, ids=["int", "str", "dict", "None", "deep"])
def test_tracking_refuses_what_has_not_the_attributes_of_a_flight(flight: Any) -> None:
    with pytest.raises(quadcart.QuadcartError, match=r"^`flight`: expected a quadcart.FlightResult .*centre_of_mass"):
        qp.tracking(flight)


def test_tracking_names_the_attribute_a_stand_in_lacks(stand_in: StandInFlight) -> None:
    class Partial:
        t = stand_in.t

    with pytest.raises(quadcart.QuadcartError, match=r"^`flight`: .* got .*Partial without centre_of_mass"):
        qp.tracking(Partial())


@pytest.mark.parametrize(
    ("field", "change", "match"),
    [
        ("t", lambda a: np.where(np.arange(len(a)) == 3, np.nan, a), r"^`t`: must be finite, got nan at \[3\]"),
        ("t", lambda a: a[::-1].copy(), r"^`t`: must be strictly increasing"),
        ("centre_of_mass", lambda a: a + np.inf, r"^`centre_of_mass`: must be finite"),
        ("u_in", lambda a: a > 0.5, r"^`u_in`: expected an array of real numbers, got booleans"),
        ("saturated", lambda a: a.astype(str), r"^`saturated`: expected an array of real numbers, got strings"),
        ("saturated", lambda a: 0.5 * a, r"^`saturated`: expected booleans \(or 0 and 1\), got 0.5 at \[200\]"),
        ("saturated", lambda a: a[:, None], r"^`saturated`: expected shape \(N,\), got \(\d+, 1\)"),
        ("cart_angle", lambda a: a + 0j, r"^`cart_angle`: expected an array of real numbers, got complex"),
    ],
)
def test_tracking_refuses_arrays_that_are_not_finite_real_numbers(
    stand_in: StandInFlight, field: str, change: Any, match: str
) -> None:
    with pytest.raises(quadcart.QuadcartError, match=match):
        qp.tracking(replace(stand_in, **{field: change(getattr(stand_in, field))}))


@pytest.mark.parametrize("result", [1, "result", None, [1.0], DEEP], ids=["int", "str", "None", "list", "deep"])
def test_identification_refuses_what_is_neither_a_result_nor_a_flight(result: Any) -> None:
    with pytest.raises(
        quadcart.QuadcartError, match=r"^`result`: expected a quadcart.Identification or a quadcart.FlightResult"
    ):
        qp.identification(result, t=[0.0, 1.0])


def test_identification_refuses_the_dicts_of_old_with_what_to_pass(identified: quadcart.Identification) -> None:
    old = {field.name: getattr(identified, field.name) for field in fields(identified)}
    with pytest.raises(quadcart.QuadcartError, match=r"got a dict \(quadcart.identify and quadcart.px4.identify"):
        qp.identification(old)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("key", "value", "name"),
    [
        ("names", 3, "result.names"),
        ("names", "max_thrust_over_mass", "result.names"),
        ("guess", [1.0], "result.guess"),
        ("frozen", 3, "result.frozen"),
        ("px4", [1.0], "result.px4"),
        ("identifiable", [True], "result.identifiable"),
    ],
)
def test_identification_refuses_a_result_with_entries_of_the_wrong_type(
    identified: quadcart.Identification, recording: dict[str, Any], key: str, value: Any, name: str
) -> None:
    result = replace(identified, **{"identifiable": {}, key: value})
    with pytest.raises(quadcart.QuadcartError, match="^" + re.escape(f"`{name}`: expected ")):
        qp.identification(result, t=recording["t"])


def nan_at(array: NDArray[np.float64], value: float = math.nan) -> NDArray[np.float64]:
    out = np.array(array, dtype=np.float64)
    out.flat[7] = value
    return out


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda t: nan_at(t), r"^`t`: must be finite, got nan at \[7\]"),
        (lambda t: nan_at(t, math.inf), r"^`t`: must be finite, got inf at \[7\]"),
        (lambda t: t[::-1].copy(), r"^`t`: must be strictly increasing"),
        (lambda t: np.r_[t[:1], t[:-1]], r"^`t`: must be strictly increasing, got 0 at \[1\] after 0"),
        (lambda t: t > 0.5, r"^`t`: expected an array of real numbers, got booleans"),
        (lambda t: t.astype(str), r"^`t`: expected an array of real numbers, got strings"),
        (lambda t: t + 0j, r"^`t`: expected an array of real numbers, got complex numbers"),
        (lambda t: DEEP, r"^`t`: expected an array of numbers"),
    ],
    ids=["nan", "inf", "decreasing", "repeated", "bool", "str", "complex", "deep"],
)
def test_identification_refuses_times_that_are_not_finite_and_increasing(
    identified: quadcart.Identification, recording: dict[str, Any], change: Any, match: str
) -> None:
    with pytest.raises(quadcart.QuadcartError, match=match):
        qp.identification(identified, t=change(recording["t"]))


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda g: nan_at(g), r"^`gyro`: must be finite, got nan at \[2, 1\]"),
        (lambda g: nan_at(g, -math.inf), r"^`gyro`: must be finite, got -inf at \[2, 1\]"),
        (lambda g: g > 0, r"^`gyro`: expected an array of real numbers, got booleans"),
        (lambda g: g.astype(str), r"^`gyro`: expected an array of real numbers, got strings"),
        (lambda g: g + 0j, r"^`gyro`: expected an array of real numbers, got complex numbers"),
    ],
    ids=["nan", "inf", "bool", "str", "complex"],
)
def test_identification_refuses_gyro_samples_that_are_not_finite_real_numbers(
    identified: quadcart.Identification, recording: dict[str, Any], change: Any, match: str
) -> None:
    with pytest.raises(quadcart.QuadcartError, match=match):
        qp.identification(identified, t=recording["t"], gyro=change(recording["gyro"]))


@pytest.mark.parametrize(
    ("truth", "match"),
    [
        (DEEP, r"^`truth`: expected a mapping of parameter name → number, or a quadcart.Vehicle, got list$"),
        ([1.0, 2.0], r"^`truth`: expected a mapping of parameter name → number, or a quadcart.Vehicle, got list$"),
        (1, r"^`truth`: expected a mapping of parameter name → number, or a quadcart.Vehicle, got int$"),
        ({"max_thrust_over_mass": DEEP}, r"^`truth`: max_thrust_over_mass: expected a number or None, got list$"),
        ({"max_thrust_over_mass": True}, r"^`truth`: max_thrust_over_mass: expected a number or None, got bool$"),
        ({"max_thrust_over_mass": "5"}, r"^`truth`: max_thrust_over_mass: expected a number or None, got str$"),
        ({1: 5.0}, r"^`truth`: parameter names must be strings, got int$"),
    ],
    ids=["deep", "list", "int", "deep value", "bool value", "str value", "int key"],
)
def test_identification_refuses_truths_that_are_not_numbers_by_name(
    identified: quadcart.Identification, recording: dict[str, Any], truth: Any, match: str
) -> None:
    with pytest.raises(quadcart.QuadcartError, match=match):
        qp.identification(identified, t=recording["t"], truth=truth)


@pytest.mark.parametrize("names", [3, "max_thrust_over_mass", [1], DEEP], ids=["int", "str", "int entry", "deep"])
def test_identification_refuses_names_that_are_not_a_list_of_names(
    identified: quadcart.Identification, recording: dict[str, Any], names: Any
) -> None:
    with pytest.raises(quadcart.QuadcartError, match=r"^`names`: expected "):
        qp.identification(identified, t=recording["t"], names=names)
