"""The closed loop from Python: Scenario, simulate, FlightResult, Controller."""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np
import pytest

import quadcart

SUMMARY_KEYS = {
    "tracking_rmse_m",
    "tracking_max_m",
    "attitude_error_max_deg",
    "corridor_violation_max_m",
    "saturation_s",
    "parameters",
    "wall_s",
    "sim_s",
    "real_time_factor",
}


def short_default(duration: float = 3.0, seed: int = 1) -> dict[str, Any]:
    scenario = quadcart.Scenario.default().to_dict()
    scenario["duration"] = duration
    scenario["seed"] = seed
    return scenario


def test_default_scenario_round_trips() -> None:
    s = quadcart.Scenario.default()
    d = s.to_dict()
    assert len(d["trajectory"]["waypoints"]) == 10
    assert d["controller"]["mode"] == "adaptive"
    again = quadcart.Scenario.from_dict(d)
    assert again.to_dict() == d
    assert quadcart.Scenario.from_toml_str(s.to_toml()).to_dict() == d


def test_simulate_returns_aligned_arrays_and_the_summary() -> None:
    result = quadcart.simulate(short_default(3.0))
    n = len(result)
    assert n == 3 * 222 + 1
    np.testing.assert_allclose(result.t, np.arange(n) / 222.0, atol=1e-12)
    shapes = {
        "position": (n, 3),
        "velocity": (n, 3),
        "attitude": (n, 4),
        "omega": (n, 3),
        "motor": (n, 4),
        "u_in": (n, 4),
        "cart_angle": (n,),
        "reference_position": (n, 3),
        "imu_gyro": (n, 3),
        "imu_accel": (n, 3),
    }
    for name, shape in shapes.items():
        array = getattr(result, name)
        assert array.shape == shape, name
        assert np.all(np.isfinite(array)), name
    p = len(result.parameter_names)
    assert result.parameter_names == list(quadcart.PARAMETER_NAMES[:p])
    assert result.estimate.shape == (n, p) and result.estimate_std.shape == (n, p)
    assert np.all((result.u_in >= 0.0) & (result.u_in <= 1.0))
    # Unit quaternions; the cart turns at 90°/s.
    np.testing.assert_allclose(np.linalg.norm(result.attitude, axis=1), 1.0, atol=1e-9)
    np.testing.assert_allclose(result.cart_angle, np.pi / 2 * result.t, atol=1e-12)
    summary = result.summary
    assert set(summary) == SUMMARY_KEYS
    assert summary["sim_s"] == 3.0
    assert summary["tracking_rmse_m"] < 0.02
    # The summary's numbers agree with the arrays.
    err = np.linalg.norm(result.centre_of_mass - result.reference_position, axis=1)
    np.testing.assert_allclose(result.tracking_error, err, rtol=1e-12, atol=1e-15)
    assert summary["tracking_rmse_m"] == pytest.approx(np.sqrt(np.mean(err**2)), rel=1e-12)
    last = result.estimate[-1]
    for k, name in enumerate(result.parameter_names):
        entry = summary["parameters"][name]
        assert entry["estimate"] == last[k]
        assert set(entry) == {"estimate", "std", "truth", "error_pct"}


def test_same_seed_same_flight() -> None:
    a = quadcart.simulate(short_default(2.0, seed=4))
    b = quadcart.simulate(quadcart.Scenario.from_dict(short_default(2.0, seed=4)))
    c = quadcart.simulate(short_default(2.0, seed=5))
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.imu_gyro, b.imu_gyro)
    assert not np.array_equal(a.imu_gyro, c.imu_gyro)


def test_the_gil_is_released_while_flying() -> None:
    done = threading.Event()

    def fly() -> None:
        quadcart.simulate(short_default(40.0))
        done.set()

    worker = threading.Thread(target=fly)
    started = time.perf_counter()
    worker.start()
    ticks = 0
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    worker.join()
    elapsed = time.perf_counter() - started
    # The main thread kept running throughout the flight.
    assert ticks >= max(3, int(0.3 * elapsed / 0.001)), (ticks, elapsed)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda s: s.update(colour="red"), "colour"),
        (lambda s: s["controller"].update(mode="fast"), "controller.mode"),
        (lambda s: s["rates"].update(control=-1.0), "`rates.control`: must be positive"),
        (lambda s: s["trajectory"].update(waypoints=[[0, 0, 1]]), "trajectory.waypoints"),
        (
            lambda s: s["trajectory"]["waypoints"].__setitem__(1, [1.0, float("nan"), 1.0]),
            "`trajectory.waypoints[1]`: must be finite",
        ),
    ],
)
def test_bad_scenarios_name_the_field(change: Any, message: str) -> None:
    scenario = short_default()
    change(scenario)
    with pytest.raises(quadcart.SimError, match=message.replace("[", r"\[").replace("]", r"\]")):
        quadcart.simulate(scenario)


def test_simulate_rejects_what_is_not_a_scenario() -> None:
    with pytest.raises(quadcart.SimError, match="`scenario`: expected a dict"):
        quadcart.simulate([1, 2, 3])  # type: ignore[arg-type]


def hover_state(position: list[float]) -> dict[str, Any]:
    return {"position": position, "attitude": [1.0, 0.0, 0.0, 0.0]}


@pytest.mark.parametrize("cart_angle", [0.0, 0.7, np.pi / 2, np.pi])
def test_controller_hover_is_the_hover_command(
    prometheus: quadcart.Vehicle, cart_angle: float
) -> None:
    controller = quadcart.Controller(prometheus)
    c = prometheus.mass_properties(cart_angle).centre_of_mass
    # The reference is the centre of mass; the state is the body origin.
    u = controller.command(hover_state([1.0, 2.0, 3.0]), {"position": [1.0, 2.0, 3.0] + c}, cart_angle=cart_angle)
    np.testing.assert_allclose(u, quadcart.hover_command(prometheus, cart_angle=cart_angle), atol=1e-9)
    last = controller.last
    assert last is not None and not last["saturated"]
    np.testing.assert_allclose(last["wrench"][0], prometheus.mass * 9.81, rtol=1e-12)
    np.testing.assert_allclose(last["wrench"][1:], 0.0, atol=1e-9)


def test_controller_pushes_back_towards_the_reference(prometheus: quadcart.Vehicle) -> None:
    controller = quadcart.Controller(prometheus)
    c = prometheus.mass_properties(0.0)[1]
    # Below the reference: more collective than hover.
    controller.command(hover_state([0.0, 0.0, 0.9]), {"position": [0.0, 0.0, 1.0] + c})
    last = controller.last
    assert last is not None
    assert last["wrench_desired"][0] > prometheus.mass * 9.81
    # Behind it in x: pitch forward (positive torque about body y tilts the nose down).
    controller.reset()
    controller.command(hover_state([-0.2, 0.0, 1.0]), {"position": [0.0, 0.0, 1.0] + c})
    last = controller.last
    assert last is not None and last["wrench_desired"][2] > 0.0


def test_controller_errors(prometheus: quadcart.Vehicle) -> None:
    with pytest.raises(quadcart.ControlError, match="damping"):
        quadcart.Controller(prometheus, gains={"position": {"natural_frequency": 4.0, "damping": -1.0}})
    with pytest.raises(quadcart.ControlError, match="gains dict"):
        quadcart.Controller(prometheus, gains={"positon": {}})
    controller = quadcart.Controller(prometheus)
    with pytest.raises(quadcart.ControlError, match="unknown key 'speed'"):
        controller.command({**hover_state([0, 0, 1]), "speed": 1.0}, {"position": [0, 0, 1]})
    with pytest.raises(quadcart.ControlError, match=r"`state\['position'\]`: values must be finite"):
        controller.command(hover_state([0, float("nan"), 1]), {"position": [0, 0, 1]})
    with pytest.raises(quadcart.ControlError, match="missing key 'position'"):
        controller.command(hover_state([0, 0, 1]), {"yaw": 0.0})


@pytest.mark.parametrize("duration", [3601.0, 1e6, 1e12, 1e300])
def test_a_flight_longer_than_an_hour_is_an_error_before_anything_is_allocated(duration: float) -> None:
    # 1e6 s used to abort the process reserving 160 GB; 1e300 wrapped and ran forever.
    scenario = quadcart.Scenario.default().to_dict()
    scenario["duration"] = duration
    with pytest.raises(quadcart.SimError, match="`duration`.*more than the 3600 s"):
        quadcart.simulate(scenario)


def test_an_infeasible_plan_is_flown_after_a_warning() -> None:
    import warnings

    fast = {"trajectory": {"waypoints": [[0, 0, 1], [4, 0, 1], [0, 0, 1]], "durations": [0.5, 0.5]}}
    with pytest.warns(quadcart.InfeasibleWarning, match="cannot fly the planned trajectory: rotor"):
        flight = quadcart.simulate(fast)
    # The same dtype as simulate_open_loop's saturated: a bool mask.
    assert flight.saturated.dtype == np.bool_ and flight.saturated.shape == flight.t.shape
    assert flight.saturated.any() and not flight.saturated.all()
    with warnings.catch_warnings():
        warnings.simplefilter("error", quadcart.InfeasibleWarning)
        with pytest.raises(quadcart.InfeasibleWarning):
            quadcart.simulate(fast)
        quadcart.simulate(quadcart.Scenario.default())  # feasible: no warning
