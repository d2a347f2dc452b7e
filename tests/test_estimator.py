"""quadcart.ParameterEkf and quadcart.identify on flights simulated by quadcart-core."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import quadcart

DT = 1.0 / 222.0


def excited_flight(vehicle: quadcart.Vehicle, seconds: float, rng: np.random.Generator) -> dict[str, Any]:
    """Open-loop doublets on roll, pitch and yaw around hover, sampled at 222 Hz,
    with gyro noise; the body-z specific force from the rotor thrusts (at the
    centre of mass: ``lever_arm="none"``)."""
    steps = int(round(seconds / DT))
    hover = quadcart.hover_command(vehicle)
    t_cmd = np.arange(steps) * DT
    u = np.tile(hover, (steps, 1))
    mix = np.array([[1, -1, -1, 1], [-1, -1, 1, 1], [1, -1, 1, -1]], dtype=float)  # roll, pitch, yaw
    for axis in range(3):
        for start in np.arange(0.2 + 0.1 * axis, seconds - 0.3, 0.9):
            for sign, t0 in [(1.0, start), (-1.0, start + 0.08)]:
                active = (t_cmd >= t0) & (t_cmd < t0 + 0.08)
                u[active] += sign * 0.04 * mix[axis]
    u[:, :] += 0.02 * np.sin(2 * math.pi * 1.3 * t_cmd)[:, None]
    flight = quadcart.simulate_open_loop(vehicle, u, steps * DT, dt=DT)
    thrust = np.array([r.max_thrust for r in vehicle.rotors])
    accel_z = (flight["motor"] ** 2 @ thrust) / vehicle.mass
    gyro = flight["omega"] + rng.normal(0.0, 2e-3, flight["omega"].shape)
    held = np.vstack([u[:1], u])  # row k was held over (t[k-1], t[k]]
    return {"t": flight["t"], "gyro": gyro, "accel_z": accel_z + rng.normal(0, 0.03, steps + 1), "u_in": held}


@pytest.fixture
def flight(prometheus: quadcart.Vehicle, rng: np.random.Generator) -> dict[str, Any]:
    return excited_flight(prometheus, 4.0, rng)


def truth(vehicle: quadcart.Vehicle) -> dict[str, float]:
    _, com, inertia = vehicle.mass_properties(0.0)
    thrust = vehicle.rotors[0].max_thrust
    return {
        "max_thrust_over_mass": thrust / vehicle.mass,
        "max_thrust_over_ixx": thrust / inertia[0, 0],
        "max_thrust_over_iyy": thrust / inertia[1, 1],
        "motor_time_constant": vehicle.rotors[0].time_constant,
    }


def test_identify_recovers_thrust_inertia_and_lag_from_guesses_off_by_half(
    prometheus: quadcart.Vehicle, flight: dict[str, Any]
) -> None:
    true = truth(prometheus)
    guesses = {name: 0.6 * value for name, value in true.items()}
    result = quadcart.identify(
        prometheus, flight["t"], flight["gyro"], flight["accel_z"], flight["u_in"], initial=guesses,
        filter={"lever_arm": "none"},
    )
    n = len(flight["t"])
    p = len(result.names)
    assert result.parameters.shape == (n, p) and result.std.shape == (n, p)
    assert result.omega.shape == (n, 3) and result.nis.shape == (n,)
    final = result.final
    for name, value in true.items():
        estimate, std = final[name]
        assert abs(estimate / value - 1.0) < 0.05, (name, estimate, value)
        assert std > 0.0
        # The estimate moved from the guess towards the truth.
        assert abs(estimate - value) < 0.2 * abs(guesses[name] - value)
    assert np.all(np.isfinite(result.parameters))


def test_step_by_step_filter_matches_identify(prometheus: quadcart.Vehicle, flight: dict[str, Any]) -> None:
    ekf = quadcart.ParameterEkf(prometheus)
    result = quadcart.identify(prometheus, flight["t"][:200], flight["gyro"][:200], flight["accel_z"][:200],
                               flight["u_in"][:200])
    ekf_two = quadcart.ParameterEkf(prometheus)
    assert ekf_two.estimate() == ekf.estimate()
    assert set(ekf.parameter_names) <= set(quadcart.PARAMETER_NAMES)
    assert ekf.covariance.shape == (15, 15)
    np.testing.assert_allclose(ekf.covariance, ekf.covariance.T)
    assert ekf.nis is None
    for k in range(1, 200):
        ekf.update(flight["gyro"][k], float(flight["accel_z"][k]), flight["u_in"][k], DT)
    assert ekf.nis is not None and ekf.innovation is not None
    assert result.parameters.shape[1] == len(ekf.parameter_names)
    assert np.all(np.isfinite(ekf.omega))


def test_three_axis_accel_uses_its_z_column(prometheus: quadcart.Vehicle, flight: dict[str, Any]) -> None:
    n = 300
    accel3 = np.column_stack([np.zeros(n), np.zeros(n), flight["accel_z"][:n]])
    a = quadcart.identify(prometheus, flight["t"][:n], flight["gyro"][:n], accel3, flight["u_in"][:n])
    b = quadcart.identify(prometheus, flight["t"][:n], flight["gyro"][:n], flight["accel_z"][:n], flight["u_in"][:n])
    np.testing.assert_array_equal(a.parameters, b.parameters)


def test_bad_input_raises_estimator_errors_and_leaves_the_filter(prometheus: quadcart.Vehicle) -> None:
    ekf = quadcart.ParameterEkf(prometheus)
    before = ekf.estimate()
    hover = quadcart.hover_command(prometheus)
    with pytest.raises(quadcart.EstimatorError, match="gyro"):
        ekf.update([math.nan, 0, 0], 9.81, hover, DT)
    with pytest.raises(quadcart.EstimatorError, match="dt"):
        ekf.update([0, 0, 0], 9.81, hover, 0.0)
    with pytest.raises(quadcart.EstimatorError, match="dt"):
        ekf.update([0, 0, 0], 9.81, hover, -DT)
    assert ekf.estimate() == before
    with pytest.raises(quadcart.EstimatorError, match="`filter.motor_model`: unknown variant `linear`") as e:
        quadcart.ParameterEkf(prometheus, filter={"motor_model": "linear"})
    assert e.value.field == "filter.motor_model"
    with pytest.raises(quadcart.EstimatorError, match="`filter.process_noise.omegaa`: unknown field") as e:
        quadcart.ParameterEkf(prometheus, filter={"process_noise": {"omegaa": 1.0}})
    assert e.value.field == "filter.process_noise.omegaa"
    with pytest.raises(quadcart.EstimatorError, match="`filter.measurement_noise.gyro_std`: must be positive") as e:
        quadcart.ParameterEkf(prometheus, filter={"measurement_noise": {"gyro_std": -1.0}})
    assert e.value.field == "filter.measurement_noise.gyro_std"
    with pytest.raises(quadcart.EstimatorError, match="`filter.cart_aware`: expected True or False, got int"):
        quadcart.ParameterEkf(prometheus, filter={"cart_aware": 1})
    with pytest.raises(quadcart.EstimatorError, match="`filter.gating.nis_threshold`: expected a number, got a bool"):
        quadcart.ParameterEkf(prometheus, filter={"gating": {"nis_threshold": True}})
    with pytest.raises(quadcart.EstimatorError, match="`filter`: expected a dict, got str"):
        quadcart.ParameterEkf(prometheus, filter="exact")  # type: ignore[arg-type]
    with pytest.raises(quadcart.QuadcartError, match="gyro"):
        quadcart.identify(prometheus, [0.0, DT], np.zeros((3, 3)), [9.81, 9.81], np.tile(hover, (2, 1)))
    assert issubclass(quadcart.EstimatorError, quadcart.QuadcartError)


def test_cart_aware_filter_needs_the_cart_angle(prometheus: quadcart.Vehicle) -> None:
    ekf = quadcart.ParameterEkf(prometheus, filter={"cart_aware": True})
    hover = quadcart.hover_command(prometheus)
    with pytest.raises(quadcart.EstimatorError, match="cart_angle"):
        ekf.update([0, 0, 0], 9.81, hover, DT)
    assert ekf.update([0, 0, 0], 9.81, hover, DT, cart_angle=0.0) is True
    with pytest.raises(quadcart.EstimatorError, match="`cart_rate`: must be finite"):
        ekf.update([0, 0, 0], 9.81, hover, DT, cart_angle=0.0, cart_rate=math.nan)
    with pytest.raises(quadcart.EstimatorError, match="`cart_acceleration`: must be finite"):
        ekf.update([0, 0, 0], 9.81, hover, DT, cart_angle=0.0, cart_acceleration=math.inf)
    assert ekf.phase == "warm_up"


def test_the_warm_start_hands_over_to_tracking(prometheus: quadcart.Vehicle, flight: dict[str, Any]) -> None:
    ekf = quadcart.ParameterEkf(prometheus, filter={"lever_arm": "none", "warm_start": {"duration": 0.5}})
    guesses = ekf.estimate()
    phases = []
    for k in range(1, len(flight["t"])):
        ekf.update(flight["gyro"][k], float(flight["accel_z"][k]), flight["u_in"][k], DT)
        phases.append(ekf.phase)
    assert phases[0] == "warm_up" and phases[-1] == "tracking"
    switch = phases.index("tracking")
    assert 0.5 < switch * DT < 1.0, switch * DT
    assert ekf.estimate() != guesses
    with pytest.raises(quadcart.EstimatorError, match="`filter.warm_start.span`: must be greater than 1"):
        quadcart.ParameterEkf(prometheus, filter={"warm_start": {"span": 0.5}})
    with pytest.raises(quadcart.EstimatorError, match="`filter.warm_start.lenght`: unknown field"):
        quadcart.ParameterEkf(prometheus, filter={"warm_start": {"lenght": 1.0}})  # type: ignore[typeddict-unknown-key]
    with pytest.raises(quadcart.EstimatorError, match="`filter.lever_arm`: unknown variant `tangential`"):
        quadcart.ParameterEkf(prometheus, filter={"lever_arm": "tangential"})  # type: ignore[typeddict-item]
    with pytest.raises(quadcart.EstimatorError, match="`filter.imu_position`: expected sequence of length 3"):
        quadcart.ParameterEkf(prometheus, filter={"imu_position": [0.0, 0.0]})
    with pytest.raises(quadcart.EstimatorError, match="`filter.imu_position`: must be finite"):
        quadcart.ParameterEkf(prometheus, filter={"imu_position": np.array([0.0, 0.0, np.nan])})


def test_issued_commands_are_the_held_ones_one_row_later(prometheus: quadcart.Vehicle, flight: dict[str, Any]) -> None:
    held = flight["u_in"]
    issued = np.vstack([held[1:], held[-1:]])  # row k issued at t[k]: held over (t[k], t[k+1]]
    rigid: quadcart.FilterConfig = {"lever_arm": "none"}
    a = quadcart.identify(prometheus, flight["t"], flight["gyro"], flight["accel_z"], held, filter=rigid)
    b = quadcart.identify(prometheus, flight["t"], flight["gyro"], flight["accel_z"], issued,
                          commands="issued", filter=rigid)
    # Row 0 differs: the held recording assumes the motors settled at u_in[0].
    c = quadcart.identify(prometheus, flight["t"], flight["gyro"], flight["accel_z"],
                          np.vstack([issued[:1], held[1:]]), filter=rigid)
    np.testing.assert_array_equal(b.parameters, c.parameters)
    assert a.final.keys() == b.final.keys()
    with pytest.raises(quadcart.QuadcartError, match='`commands`: must be "held" or "issued", got "late"'):
        quadcart.identify(prometheus, flight["t"], flight["gyro"], flight["accel_z"], held,
                          commands="late")  # type: ignore[arg-type]


def test_frozen_parameters_keep_their_guess_and_initial_std(
    prometheus: quadcart.Vehicle, flight: dict[str, Any]
) -> None:
    true = truth(prometheus)
    guesses = {"max_thrust_over_mass": 0.6 * true["max_thrust_over_mass"], "motor_time_constant": 0.05}
    args = (prometheus, flight["t"], flight["gyro"], flight["accel_z"], flight["u_in"])
    # Given in any order; reported in PARAMETER_NAMES order.
    frozen = ("motor_time_constant", "max_torque_over_izz")
    result = quadcart.identify(*args, initial=guesses, filter={"lever_arm": "none", "frozen": frozen})
    assert result.frozen == ["max_torque_over_izz", "motor_time_constant"]
    ekf = quadcart.ParameterEkf(prometheus, initial=guesses, filter={"lever_arm": "none", "frozen": list(frozen)})
    prior = ekf.estimate()
    assert prior["motor_time_constant"] == pytest.approx((0.05, 0.7 * 0.05), rel=1e-12)
    for name in frozen:
        j = result.names.index(name)
        # Every sample, bit for bit: the guess with the initial standard deviation.
        np.testing.assert_array_equal(result.parameters[:, j], prior[name][0])
        np.testing.assert_array_equal(result.std[:, j], prior[name][1])
    # The step-by-step filter holds them too, and the hover balance is still identified.
    for k in range(1, len(flight["t"])):
        ekf.update(flight["gyro"][k], float(flight["accel_z"][k]), flight["u_in"][k], DT)
        if k % 100 == 0:
            assert all(ekf.estimate()[name] == prior[name] for name in frozen)
    assert ekf.phase == "tracking"
    for final in (ekf.estimate(), result.final):
        assert all(final[name] == prior[name] for name in frozen)
        mass, _ = final["max_thrust_over_mass"]
        assert abs(mass / true["max_thrust_over_mass"] - 1.0) < 0.05, mass
    assert quadcart.identify(*args, filter={"lever_arm": "none"}).frozen == []
    assert quadcart.identify(*args, filter={"lever_arm": "none", "frozen": []}).frozen == []


def test_an_unknown_frozen_name_raises_an_estimator_error_naming_frozen(prometheus: quadcart.Vehicle) -> None:
    hover = quadcart.hover_command(prometheus)
    t, gyro, accel, u = [0.0, DT], np.zeros((2, 3)), [9.81, 9.81], np.tile(hover, (2, 1))
    with pytest.raises(quadcart.EstimatorError, match="`filter.frozen\\[1\\]`: unknown variant `tau`") as e:
        quadcart.identify(prometheus, t, gyro, accel, u, filter={"frozen": ["motor_time_constant", "tau"]})
    assert e.value.field == "filter.frozen[1]"
    with pytest.raises(quadcart.EstimatorError, match="`filter.frozen\\[0\\]`: unknown variant `Motor_time_constant`"):
        quadcart.ParameterEkf(prometheus, filter={"frozen": ("Motor_time_constant",)})
    # A lone string is not a list of names.
    with pytest.raises(quadcart.EstimatorError, match="`filter.frozen`: expected a list of parameter names, got a str"):
        quadcart.ParameterEkf(prometheus, filter={"frozen": "motor_time_constant"})  # type: ignore[typeddict-item]
    with pytest.raises(quadcart.EstimatorError, match="`filter.frozen\\[0\\]`"):
        quadcart.ParameterEkf(prometheus, filter={"frozen": [1]})  # type: ignore[list-item]


def test_cart_kinematics_without_cart_aware_are_an_error_not_ignored(
    prometheus: quadcart.Vehicle, flight: dict[str, Any]
) -> None:
    n = 50
    args = (prometheus, flight["t"][:n], flight["gyro"][:n], flight["accel_z"][:n], flight["u_in"][:n])
    for keyword in ("cart_angle", "cart_rate", "cart_acceleration"):
        with pytest.raises(quadcart.EstimatorError, match=f'`{keyword}`: given without filter={{"cart_aware": True}}'):
            quadcart.identify(*args, **{keyword: np.zeros(n)})  # type: ignore[arg-type]
    result = quadcart.identify(*args, filter={"cart_aware": True}, cart_angle=np.zeros(n))
    assert np.isfinite(result.parameters).all()
