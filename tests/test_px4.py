"""quadcart.px4 on the reference PX4 SITL log, against the raw ULog and physics.

The raw topics are read with pyulog directly and converted here with
independent formulas (rotation matrices, a plain loop for the hold), so the
loader is checked against the file, not against itself.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import quadcart

import quadcart.px4 as px4

pyulog = pytest.importorskip("pyulog")

G = 9.81
FRD_TO_FLU = np.diag([1.0, -1.0, -1.0])
NED_TO_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
QUAD_X = (2, 0, 3, 1)  # PX4 Motor3, Motor1, Motor4, Motor2 -> front left, front right, rear right, rear left
IN_FLIGHT = (18.8, 21.0)  # s: airborne, before EKF2 realigns the heading at 21.1-21.6 s


@pytest.fixture(scope="module")
def log_path(shared: Path) -> Path:
    path = shared / "reference" / "px4_sitl.ulg"
    if not path.is_file():
        pytest.skip(f"reference log {path} not found")
    return path


@pytest.fixture(scope="module")
def log(log_path: Path) -> Any:
    return px4.load_ulog(log_path)


@pytest.fixture(scope="module")
def raw(log_path: Path) -> Any:
    return pyulog.ULog(str(log_path))


def topic(ulog: Any, name: str) -> dict[str, np.ndarray]:
    data: dict[str, np.ndarray] = ulog.get_dataset(name).data
    return data


def seconds(ulog: Any, timestamp: np.ndarray) -> np.ndarray:
    return (timestamp.astype(np.int64) - int(ulog.start_timestamp)) * 1e-6


def columns(data: dict[str, np.ndarray], field: str, indices: Any) -> np.ndarray:
    return np.column_stack([data[f"{field}[{i}]"].astype(np.float64) for i in indices])


def rotation_vector(r: np.ndarray) -> np.ndarray:
    """Log map of a rotation matrix (angle < π)."""
    angle = math.acos(min(1.0, max(-1.0, (np.trace(r) - 1.0) / 2.0)))
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]]) / 2.0
    return axis / np.sinc(angle / math.pi)


@pytest.fixture
def rewrite(log_path: Path, tmp_path: Path) -> Callable[..., Path]:
    """Writes a copy of the reference log without some topics and with some
    parameters changed (pyulog's writer), to reach the other code paths."""

    def write(drop: tuple[str, ...] = (), parameters: dict[str, float] | None = None) -> Path:
        ulog = pyulog.ULog(str(log_path))
        ulog.data_list[:] = [d for d in ulog.data_list if d.name not in drop]
        ulog.initial_parameters.update(parameters or {})
        out = tmp_path / "rewritten.ulg"
        ulog.write_ulog(str(out))
        return out

    return write


# ---- clock, shapes, units ----------------------------------------------------------


def test_shapes_and_a_strictly_increasing_imu_clock_at_250_hz(log: Any, raw: Any) -> None:
    n = len(log["t"])
    assert n == len(topic(raw, "sensor_combined")["timestamp"]) == 7783
    assert log["gyro"].shape == log["accel"].shape == (n, 3)
    assert log["u_in"].shape == (n, 4) and log["attitude"].shape == (n, 4)
    for key in ("t", "gyro", "accel", "u_in", "attitude"):
        assert log[key].dtype == np.float64
    dt = np.diff(log["t"])
    assert np.all(dt > 0.0)
    assert np.median(dt) == pytest.approx(0.004, abs=1e-9)
    assert log["rate_hz"] == pytest.approx(250.0, rel=1e-9)
    assert log["command_rate_hz"] == pytest.approx(10.0, rel=1e-6)
    # Seconds from the ULog header's timestamp; the log lasts about 31 s.
    assert 0.0 <= log["t"][0] < 0.1 and 30.0 < log["t"][-1] < 32.0
    assert log["start_timestamp_us"] == raw.start_timestamp
    assert log["source"] == "actuator_motors" and log["motor_order"] == QUAD_X


def test_imu_is_sensor_combined_rotated_from_frd_to_flu(log: Any, raw: Any) -> None:
    imu = topic(raw, "sensor_combined")
    np.testing.assert_array_equal(log["t"], seconds(raw, imu["timestamp"]))
    np.testing.assert_array_equal(log["gyro"], columns(imu, "gyro_rad", range(3)) @ FRD_TO_FLU)
    np.testing.assert_array_equal(log["accel"], columns(imu, "accelerometer_m_s2", range(3)) @ FRD_TO_FLU)


def test_at_rest_the_specific_force_points_up_with_the_magnitude_of_gravity(log: Any) -> None:
    rest = log["t"] < 14.0  # disarmed on the ground
    accel = log["accel"][rest]
    np.testing.assert_allclose(np.linalg.norm(accel, axis=1).mean(), G, atol=0.02)
    assert accel[:, 2].mean() == pytest.approx(G, abs=0.02)  # +z: FLU body, z up
    assert np.abs(accel[:, :2].mean(axis=0)).max() < 0.1
    assert np.abs(log["gyro"][rest]).max() < 0.05  # rad/s, not deg/s
    assert np.abs(log["gyro"]).max() < 0.1  # a gentle hover flight


def test_attitude_rotates_the_specific_force_to_gravity_in_the_world(log: Any) -> None:
    rest = (log["t"] > 1.0) & (log["t"] < 14.0)
    r = quadcart.quat_to_rotation_matrix(log["attitude"][rest])
    world = np.einsum("nij,nj->ni", r, log["accel"][rest])
    np.testing.assert_allclose(world.mean(axis=0), [0.0, 0.0, G], atol=0.02)


def test_vertical_specific_force_matches_the_estimated_acceleration_in_flight(log: Any, raw: Any) -> None:
    # f_world = a_world - g_world: during take-off the vehicle accelerates up by
    # about 1 m/s², which vehicle_local_position reports as a negative NED az.
    lp = topic(raw, "vehicle_local_position")
    t_lp = seconds(raw, lp["timestamp"])
    pick = (t_lp > 18.0) & (t_lp < 26.0)
    k = np.searchsorted(log["t"], t_lp[pick])
    r = quadcart.quat_to_rotation_matrix(log["attitude"][k])
    f_world = np.einsum("nij,nj->ni", r, log["accel"][k])
    up = -lp["az"][pick].astype(np.float64)
    assert up.max() > 0.8  # there is something to compare
    assert np.corrcoef(f_world[:, 2] - G, up)[0, 1] > 0.99
    assert np.sqrt(np.mean((f_world[:, 2] - G - up) ** 2)) < 0.05


# ---- attitude ----------------------------------------------------------------------


def test_attitude_is_vehicle_attitude_as_body_flu_to_world_enu(log: Any, raw: Any) -> None:
    att = topic(raw, "vehicle_attitude")
    t_att = seconds(raw, att["timestamp"])
    k = np.searchsorted(log["t"], t_att)
    assert np.all(log["t"][k] == t_att)  # attitude samples sit on the IMU clock here
    r_px4 = quadcart.quat_to_rotation_matrix(columns(att, "q", range(4)))  # FRD -> NED
    expected = NED_TO_ENU @ r_px4 @ FRD_TO_FLU
    np.testing.assert_allclose(quadcart.quat_to_rotation_matrix(log["attitude"][k]), expected, atol=1e-6)
    assert np.all(log["attitude"][k, 0] >= 0.0)
    # PX4 heads north (yaw ≈ 0 in NED), which is +90° about up in ENU.
    yaw = quadcart.quat_to_euler(log["attitude"][k])[:, 2]
    assert np.degrees(yaw).min() > 85.0 and np.degrees(yaw).max() < 95.0
    # NaN outside the attitude samples, unit norm inside.
    outside = (log["t"] < t_att[0]) | (log["t"] > t_att[-1])
    assert outside.any() and np.isnan(log["attitude"][outside]).all()
    np.testing.assert_allclose(np.linalg.norm(log["attitude"][~outside], axis=1), 1.0, atol=1e-12)


def test_integrated_gyro_matches_the_attitude_change_over_short_windows(log: Any, raw: Any) -> None:
    # Between consecutive vehicle_attitude samples in flight (50 ms apart), the
    # rotation integrated from the gyro (body frame) equals q_a* ⊗ q_b. A frame
    # error (say y and z left in FRD) flips the sign of the correlation.
    t = log["t"]
    t_att = seconds(raw, topic(raw, "vehicle_attitude")["timestamp"])
    idx = np.searchsorted(t, t_att[(t_att >= IN_FLIGHT[0]) & (t_att <= IN_FLIGHT[1])])
    r = quadcart.quat_to_rotation_matrix(log["attitude"][idx])
    from_attitude, from_gyro = [], []
    for i, (a, b) in enumerate(zip(idx[:-1], idx[1:])):
        from_attitude.append(rotation_vector(r[i].T @ r[i + 1]))
        rotation = np.eye(3)
        for k in range(a + 1, b + 1):  # row k covers (t[k-1], t[k]]
            half_angle = 0.5 * log["gyro"][k] * (t[k] - t[k - 1])
            rotation = rotation @ quadcart.quat_to_rotation_matrix(np.concatenate([[1.0], half_angle]))
        from_gyro.append(rotation_vector(rotation))
    att, gyro = np.array(from_attitude), np.array(from_gyro)
    assert len(att) > 40
    assert np.degrees(np.linalg.norm(att, axis=1)).max() > 0.05  # there is rotation to compare
    for axis in range(3):
        assert np.corrcoef(att[:, axis], gyro[:, axis])[0, 1] > 0.98, axis
    assert np.degrees(np.linalg.norm(att - gyro, axis=1)).max() < 0.01  # degrees per 50 ms
    assert np.sqrt(np.mean((att - gyro) ** 2)) < 0.1 * np.sqrt(np.mean(att**2))


# ---- motor commands ----------------------------------------------------------------


def test_commands_are_actuator_motors_reordered_and_held(log: Any, raw: Any) -> None:
    motors = topic(raw, "actuator_motors")
    c_t = seconds(raw, motors["timestamp"])
    c = columns(motors, "control", QUAD_X)
    np.testing.assert_array_equal(log["command_t"], c_t)
    np.testing.assert_array_equal(log["command"], np.clip(c, 0.0, 1.0))
    # The hold, written as a loop: the last command at or before each sample.
    j = 0
    for k, tk in enumerate(log["t"]):
        while j + 1 < len(c_t) and c_t[j + 1] <= tk:
            j += 1
        assert c_t[j] <= tk
        np.testing.assert_array_equal(log["u_in"][k], log["command"][j])
    assert log["u_in"].min() >= 0.0 and log["u_in"].max() <= 1.0
    assert 0.45 < np.median(log["u_in"][(log["t"] > 19) & (log["t"] < 26)]) < 0.55  # hover


def test_a_command_change_appears_at_the_first_imu_sample_at_or_after_it(log: Any) -> None:
    t, c_t = log["t"], log["command_t"]
    changes = 0
    for j in range(1, len(c_t)):
        if np.array_equal(log["command"][j], log["command"][j - 1]):
            continue
        k = int(np.searchsorted(t, c_t[j], side="left"))  # first t[k] >= c_t[j]
        if k >= len(t):
            continue
        np.testing.assert_array_equal(log["u_in"][k], log["command"][j])
        np.testing.assert_array_equal(log["u_in"][k - 1], log["command"][j - 1])
        changes += 1
    assert changes > 250


def test_command_delay_moves_every_change_one_sample_later(log_path: Path, log: Any) -> None:
    late = px4.load_ulog(log_path, command_delay=0.004)
    np.testing.assert_allclose(late["command_t"], log["command_t"] + 0.004)
    # The first IMU sample now precedes every command and is dropped.
    np.testing.assert_array_equal(late["t"], log["t"][1:])
    np.testing.assert_array_equal(late["u_in"], log["u_in"][:-1])


def test_motor_order_puts_px4_quad_x_into_the_prometheus_rotor_order(
    log: Any, prometheus: quadcart.Vehicle
) -> None:
    pos = log["rotor_position"]
    signs = np.sign(pos[:, :2])
    np.testing.assert_array_equal(signs, [[1, 1], [1, -1], [-1, -1], [-1, 1]])  # FL, FR, RR, RL in FLU
    np.testing.assert_array_equal(log["rotor_direction"], [r.direction for r in prometheus.rotors])
    for vehicle_rotor, px4_rotor in zip(prometheus.rotors, pos):
        assert np.array_equal(np.sign(vehicle_rotor.position[:2]), np.sign(px4_rotor[:2]))


def test_explicit_motor_order_permutes_the_columns(log_path: Path, log: Any) -> None:
    px4_order = px4.load_ulog(log_path, motor_order=[0, 1, 2, 3])
    np.testing.assert_array_equal(px4_order["u_in"][:, [2, 0, 3, 1]], log["u_in"])
    with pytest.raises(quadcart.QuadcartError, match="motor_order"):
        px4.load_ulog(log_path, motor_order=[0, 0, 1, 2])
    with pytest.raises(quadcart.QuadcartError, match="motor_order"):
        px4.load_ulog(log_path, motor_order=[0, 1, 2])


def test_actuator_outputs_through_the_pwm_limits_agree_with_actuator_motors(
    log_path: Path, log: Any, raw: Any
) -> None:
    outputs = px4.load_ulog(log_path, source="actuator_outputs")
    assert outputs["source"] == "actuator_outputs"
    # The reference log has no PWM_MAIN_MINn/MAXn: PX4's SITL range 1000-2000 µs.
    np.testing.assert_array_equal(outputs["output_limits"], np.tile([1000.0, 2000.0], (4, 1)))
    pwm = columns(topic(raw, "actuator_outputs"), "output", QUAD_X)  # PWM_MAIN_FUNCn = 101..104
    np.testing.assert_allclose(outputs["command"], np.clip((pwm - 1000.0) / 1000.0, 0.0, 1.0))
    np.testing.assert_array_equal(outputs["t"], log["t"])
    difference = np.abs(outputs["u_in"] - log["u_in"])
    powered = log["u_in"].mean(axis=1) > 0.05
    assert difference[powered].max() <= 0.0006  # 1 µs quantisation of the outputs
    assert difference.max() < 0.005  # disarmed: 900 µs -> 0 against ~0.002 of thrust
    both = log["u_in"][powered], outputs["u_in"][powered]
    assert np.corrcoef(both[0].ravel(), both[1].ravel())[0, 1] > 0.9999


def test_explicit_pwm_limits_rescale_the_outputs(log_path: Path, raw: Any) -> None:
    scaled = px4.load_ulog(log_path, source="actuator_outputs", pwm_limits=(1100.0, 1900.0))
    pwm = columns(topic(raw, "actuator_outputs"), "output", QUAD_X)
    np.testing.assert_allclose(scaled["command"], np.clip((pwm - 1100.0) / 800.0, 0.0, 1.0))
    with pytest.raises(quadcart.QuadcartError, match="pwm_limits"):
        px4.load_ulog(log_path, source="actuator_outputs", pwm_limits=(2000.0, 1000.0))


def test_without_actuator_motors_the_loader_falls_back_to_the_parameters_pwm_limits(
    rewrite: Callable[..., Path], raw: Any
) -> None:
    limits = {f"PWM_MAIN_MIN{n}": 1050.0 + n for n in range(1, 5)}
    limits.update({f"PWM_MAIN_MAX{n}": 1950.0 for n in range(1, 5)})
    path = rewrite(drop=("actuator_motors",), parameters=limits)
    fallback = px4.load_ulog(path)
    assert fallback["source"] == "actuator_outputs"
    channels = np.array(QUAD_X) + 1
    limits_used = fallback["output_limits"]
    assert limits_used is not None
    np.testing.assert_array_equal(limits_used[:, 0], 1050.0 + channels)
    pwm = columns(topic(raw, "actuator_outputs"), "output", QUAD_X)
    low = 1050.0 + channels
    np.testing.assert_allclose(fallback["command"], np.clip((pwm - low) / (1950.0 - low), 0.0, 1.0))
    with pytest.raises(quadcart.QuadcartError, match="actuator_motors"):
        px4.load_ulog(path, source="actuator_motors")


def test_thrust_model_factor_is_inverted_to_the_motor_signal(rewrite: Callable[..., Path], raw: Any) -> None:
    factor = 0.6
    curved = px4.load_ulog(rewrite(parameters={"THR_MDL_FAC": factor}))
    assert curved["thrust_model_factor"] == pytest.approx(factor)
    thrust = np.clip(columns(topic(raw, "actuator_motors"), "control", QUAD_X), 0.0, 1.0)
    x = curved["command"]
    np.testing.assert_allclose(factor * x**2 + (1.0 - factor) * x, thrust, atol=1e-12)
    assert np.all(x >= thrust - 1e-12)  # the signal exceeds the thrust fraction below full


# ---- airborne window and identification --------------------------------------------


def test_airborne_window_brackets_the_flight(log: Any) -> None:
    t_start, t_end = px4.airborne_window(log)
    # Lift-off at about 18.65 s: the specific force rises above g; touchdown by
    # about 26.2 s: it stays at g while the commands keep falling.
    assert 18.0 < t_start < 18.65 and 26.0 < t_end < 26.8
    t, accel_z = log["t"], log["accel"][:, 2]
    assert np.abs(accel_z[(t > t_start - 1.0) & (t < t_start)].mean() - G) < 0.05  # still on the ground
    assert accel_z[(t > 18.8) & (t < 19.4)].mean() > G + 0.5  # climbing
    with pytest.raises(quadcart.QuadcartError, match="min_command"):
        px4.airborne_window(log, min_command=0.9)
    with pytest.raises(quadcart.QuadcartError, match="hover_fraction"):
        px4.airborne_window(log, hover_fraction=0.0)


def test_identify_returns_finite_positive_estimates_consistent_with_hover(
    log_path: Path, log: Any, prometheus: quadcart.Vehicle
) -> None:
    result = px4.identify(log_path, prometheus)
    t_start, t_end = result["window"]
    assert (t_start, t_end) == px4.airborne_window(log)
    rows = (log["t"] >= t_start) & (log["t"] <= t_end)
    np.testing.assert_array_equal(result["t"], log["t"][rows])
    n, p = result["parameters"].shape
    assert n == rows.sum() and p == len(result["names"]) == result["std"].shape[1]
    assert result["motor_order"] == QUAD_X and result["source"] == "actuator_motors"
    assert np.all(np.isfinite(result["parameters"])) and np.all(np.isfinite(result["std"]))
    for name, (value, std) in result["final"].items():
        assert math.isfinite(value) and math.isfinite(std) and std > 0.0, name
        if not name.startswith("cog_offset"):
            assert value > 0.0, name
    # Hover balance: β_m Σ u² ≈ the measured body-z specific force (10.3 m/s²
    # here); the filter moved there from the Prometheus' 9 N / 1.65 kg = 5.45.
    u_squared = (log["u_in"][rows] ** 2).sum(axis=1)
    balance = log["accel"][rows, 2].mean() / u_squared.mean()
    estimate = result["final"]["max_thrust_over_mass"][0]
    assert estimate == pytest.approx(balance, rel=0.1)
    prior = prometheus.rotors[0].max_thrust / prometheus.mass
    assert abs(estimate - balance) < 0.1 * abs(prior - balance)


def test_identify_windows(log_path: Path, prometheus: quadcart.Vehicle) -> None:
    part = px4.identify(log_path, prometheus, window=(19.0, 21.0))
    assert part["t"][0] >= 19.0 and part["t"][-1] <= 21.0 and len(part["t"]) == 501
    whole = px4.identify(log_path, prometheus, window=None, motor_order=QUAD_X)
    assert len(whole["t"]) == 7783
    with pytest.raises(quadcart.QuadcartError, match="window"):
        px4.identify(log_path, prometheus, window=(40.0, 50.0))
    with pytest.raises(quadcart.QuadcartError, match="window"):
        px4.identify(log_path, prometheus, window="flying")  # type: ignore[arg-type]


def test_identify_refuses_a_vehicle_whose_rotors_turn_the_other_way(
    log_path: Path, prometheus: quadcart.Vehicle
) -> None:
    spec = prometheus.to_dict()
    for rotor in spec["rotor"]:
        rotor["direction"] = -rotor["direction"]
    mirrored = quadcart.Vehicle.from_dict(spec)
    with pytest.raises(quadcart.QuadcartError, match="other way"):
        px4.identify(log_path, mirrored)
    # An explicit order is the caller's decision.
    assert px4.identify(log_path, mirrored, motor_order=QUAD_X)["motor_order"] == QUAD_X


# ---- errors ------------------------------------------------------------------------


def test_missing_file_names_the_path(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere.ulg"
    with pytest.raises(FileNotFoundError, match="nowhere.ulg"):
        px4.load_ulog(missing)


@pytest.mark.parametrize("content", [b"", b"not a log\n" * 10, b"ULog\x01\x12\x35"])
def test_a_file_that_is_not_ulog_is_a_quadcart_error(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "flight.ulg"
    path.write_bytes(content)
    with pytest.raises(quadcart.QuadcartError, match="not a readable ULog file") as err:
        px4.load_ulog(path)
    assert str(path) in str(err.value)


def test_a_log_without_imu_samples_is_a_quadcart_error(rewrite: Callable[..., Path]) -> None:
    with pytest.raises(quadcart.QuadcartError, match="sensor_combined"):
        px4.load_ulog(rewrite(drop=("sensor_combined",)))


def test_bad_arguments(log_path: Path) -> None:
    with pytest.raises(quadcart.QuadcartError, match="source"):
        px4.load_ulog(log_path, source="esc_status")  # type: ignore[arg-type]
    with pytest.raises(quadcart.QuadcartError, match="command_delay"):
        px4.load_ulog(log_path, command_delay=math.nan)


def test_without_pyulog_the_import_error_says_how_to_install_it(
    log_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "pyulog", None)  # import pyulog now raises ImportError
    with pytest.raises(ImportError, match=r"pip install \"quadcart\[px4\]\""):
        px4.load_ulog(log_path)
