"""quadcart.px4 against independent readings of the logs and against physics.

- The reference logs (``../shared/reference/px4_sitl.ulg``, a simulated
  flight, and ``px4_real_quad.ulg``, a real one) are read with pyulog
  directly and converted here with independent formulas (rotation matrices,
  a plain loop for the hold, PX4's mixer tables), so the Rust reader is
  checked against the file, not against itself.
- Synthetic logs written with ``quadcart.px4.write_ulog`` (itself checked
  against pyulog) cover every parameter scheme and topic set: each test
  computes the normalised commands it expects from the values it wrote.
- Identification is checked against the hover balance computed here from
  the specific force and the commands, against PX4's own hover thrust
  estimate, and, on synthetic flights, against the thrust the log was
  generated with.
"""

from __future__ import annotations

import errno
import math
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import quadcart

import quadcart.px4 as px4

from hostile import DEEP

pyulog = pytest.importorskip("pyulog")

G = 9.81
FRD_TO_FLU = np.diag([1.0, -1.0, -1.0])
NED_TO_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
QUAD_X = (2, 0, 3, 1)  # PX4 Motor3, Motor1, Motor4, Motor2 -> front left, front right, rear right, rear left
PX4_ORDER = (0, 1, 2, 3)  # quadcart rotor i is PX4's Motor(i+1)
IN_FLIGHT = (18.8, 21.0)  # s: airborne, before EKF2 realigns the heading at 21.1-21.6 s
# What commands logged at 10 Hz cannot support (docs/px4.md): everything but the hover balance.
NOT_FROM_10_HZ = (
    "max_thrust_over_ixx",
    "max_thrust_over_iyy",
    "max_torque_over_izz",
    "cog_offset_x",
    "cog_offset_y",
    "motor_time_constant",
    "max_thrust_over_izz",
)

# PX4's mixer tables (src/lib/mixer/MultirotorMixer/geometries, generated
# mixer_multirotor_normalized.generated.h): per Motor1-4 the (roll, pitch, yaw)
# scales. PX4 1.13+'s control allocation of a square quad X (pseudo-inverse,
# roll and pitch normalised together, yaw by its largest entry) gives the
# same numbers; on px4_real_quad.ulg its actuator_motors equal this mix of
# its setpoints to 4e-4 (test_setpoints_of_the_real_log_mix_into_its_actuator_motors).
H = math.sqrt(0.5)
MIXER = {
    "quad_x": np.array([[-H, H, 1.0], [H, -H, 1.0], [H, H, -1.0], [-H, -H, -1.0]]),
    "quad_+": np.array([[-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, -1.0], [0.0, -1.0, -1.0]]),
}
# PX4's standard layouts, Motor1-4: bearing about body z in FLU (deg, from x
# towards y = left) and quadcart's direction (+1 clockwise seen from above,
# -1 counter-clockwise: PX4's CA_ROTORn_KM > 0).
LAYOUTS = {
    4001: ([-45.0, 135.0, 45.0, -135.0], [-1.0, -1.0, 1.0, 1.0]),  # quad X: FR, RL, FL, RR
    5001: ([-90.0, 90.0, 0.0, 180.0], [-1.0, -1.0, 1.0, 1.0]),  # quad +: right, left, front, rear
}


@pytest.fixture(scope="module")
def log(sitl_log_path: Path) -> Any:
    return px4.load_ulog(sitl_log_path)


@pytest.fixture(scope="module")
def raw(sitl_log_path: Path) -> Any:
    return pyulog.ULog(str(sitl_log_path))


def topic(ulog: Any, name: str, multi_id: int = 0) -> dict[str, np.ndarray]:
    data: dict[str, np.ndarray] = ulog.get_dataset(name, multi_id).data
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


def signal_of_thrust(thrust: np.ndarray, factor: float) -> np.ndarray:
    """The motor signal x with f x² + (1 - f) x = thrust (PX4's THR_MDL_FAC = f), by bisection."""
    lo, hi = np.zeros_like(thrust), np.ones_like(thrust)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        below = factor * mid**2 + (1.0 - factor) * mid < thrust
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return 0.5 * (lo + hi)


def px4_release(ulog: Any) -> str:
    """PX4's ver_sw_release 0xAABBCCTT as major.minor.patch and the type (< 64 dev, 255 release)."""
    release = int(ulog.msg_info_dict["ver_sw_release"])
    major, minor, patch, kind = (release >> 24) & 0xFF, (release >> 16) & 0xFF, (release >> 8) & 0xFF, release & 0xFF
    suffix = "-dev" if kind < 64 else "-alpha" if kind < 128 else "-beta" if kind < 192 else "-rc" if kind < 255 else ""
    return f"{major}.{minor}.{patch}{suffix}"


@pytest.fixture
def rewrite(sitl_log_path: Path, tmp_path: Path) -> Callable[..., Path]:
    """Writes a copy of the reference log without some topics and with some
    parameters changed (pyulog's writer), to reach the other code paths."""

    def write(
        drop: tuple[str, ...] = (),
        parameters: dict[str, float] | None = None,
        source: Path | None = None,
        edit: Callable[[Any], None] | None = None,
    ) -> Path:
        ulog = pyulog.ULog(str(source or sitl_log_path))
        ulog.data_list[:] = [d for d in ulog.data_list if d.name not in drop]
        ulog.initial_parameters.update(parameters or {})
        if edit is not None:
            edit(ulog)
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


def test_command_delay_moves_every_change_one_sample_later(sitl_log_path: Path, log: Any) -> None:
    late = px4.load_ulog(sitl_log_path, command_delay=0.004)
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


def test_explicit_motor_order_permutes_the_columns(sitl_log_path: Path, log: Any) -> None:
    px4_order = px4.load_ulog(sitl_log_path, motor_order=[0, 1, 2, 3])
    np.testing.assert_array_equal(px4_order["u_in"][:, [2, 0, 3, 1]], log["u_in"])
    with pytest.raises(quadcart.QuadcartError, match="motor_order"):
        px4.load_ulog(sitl_log_path, motor_order=[0, 0, 1, 2])
    with pytest.raises(quadcart.QuadcartError, match="motor_order"):
        px4.load_ulog(sitl_log_path, motor_order=[0, 1, 2])


def test_actuator_outputs_through_the_pwm_limits_agree_with_actuator_motors(
    sitl_log_path: Path, log: Any, raw: Any
) -> None:
    outputs = px4.load_ulog(sitl_log_path, source="actuator_outputs")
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


def test_explicit_pwm_limits_rescale_the_outputs(sitl_log_path: Path, raw: Any) -> None:
    scaled = px4.load_ulog(sitl_log_path, source="actuator_outputs", pwm_limits=(1100.0, 1900.0))
    pwm = columns(topic(raw, "actuator_outputs"), "output", QUAD_X)
    np.testing.assert_allclose(scaled["command"], np.clip((pwm - 1100.0) / 800.0, 0.0, 1.0))
    with pytest.raises(quadcart.QuadcartError, match="pwm_limits"):
        px4.load_ulog(sitl_log_path, source="actuator_outputs", pwm_limits=(2000.0, 1000.0))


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


# ---- airborne window and identification with a vehicle -----------------------------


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
    sitl_log_path: Path, log: Any, prometheus: quadcart.Vehicle
) -> None:
    result = px4.identify(sitl_log_path, vehicle=prometheus)
    t_start, t_end = result.window
    assert (t_start, t_end) == px4.airborne_window(log)
    rows = (log["t"] >= t_start) & (log["t"] <= t_end)
    np.testing.assert_array_equal(result.t, log["t"][rows])
    n, p = result.parameters.shape
    assert n == rows.sum() and p == len(result.names) == result.std.shape[1]
    assert result.motor_order == QUAD_X and result.source == "actuator_motors"
    assert np.all(np.isfinite(result.parameters)) and np.all(np.isfinite(result.std))
    for name, (value, std) in result.final.items():
        assert math.isfinite(value) and math.isfinite(std) and std > 0.0, name
        if not name.startswith("cog_offset"):
            assert value > 0.0, name
    # Hover balance: β_m Σ u² ≈ the measured body-z specific force (10.3 m/s²
    # here); the filter moved there from the Prometheus' 9 N / 1.65 kg = 5.45.
    u_squared = (log["u_in"][rows] ** 2).sum(axis=1)
    balance = log["accel"][rows, 2].mean() / u_squared.mean()
    estimate = result.final["max_thrust_over_mass"][0]
    assert estimate == pytest.approx(balance, rel=0.1)
    prior = prometheus.rotors[0].max_thrust / prometheus.mass
    assert abs(estimate - balance) < 0.1 * abs(prior - balance)


def test_identify_windows(sitl_log_path: Path, prometheus: quadcart.Vehicle) -> None:
    part = px4.identify(sitl_log_path, vehicle=prometheus, window=(19.0, 21.0))
    assert part.t[0] >= 19.0 and part.t[-1] <= 21.0 and len(part.t) == 501
    whole = px4.identify(sitl_log_path, vehicle=prometheus, window=None, motor_order=QUAD_X)
    assert len(whole.t) == 7783
    with pytest.raises(quadcart.QuadcartError, match="window"):
        px4.identify(sitl_log_path, vehicle=prometheus, window=(40.0, 50.0))
    with pytest.raises(quadcart.QuadcartError, match="window"):
        px4.identify(sitl_log_path, vehicle=prometheus, window="flying")  # type: ignore[arg-type]


def test_identify_refuses_a_vehicle_whose_rotors_turn_the_other_way(
    sitl_log_path: Path, prometheus: quadcart.Vehicle
) -> None:
    spec = prometheus.to_dict()
    for rotor in spec["rotor"]:
        rotor["direction"] = -rotor["direction"]
    mirrored = quadcart.Vehicle.from_dict(spec)
    with pytest.raises(quadcart.QuadcartError, match="other way"):
        px4.identify(sitl_log_path, vehicle=mirrored)
    # An explicit order is the caller's decision.
    assert px4.identify(sitl_log_path, vehicle=mirrored, motor_order=QUAD_X).motor_order == QUAD_X


# ---- the reference logs identified without a vehicle ----------------------------------


@pytest.fixture(scope="module", params=["px4_real_quad.ulg", "px4_sitl.ulg"])
def identified(request: pytest.FixtureRequest, reference: Callable[[str], Path]) -> tuple[Path, Any, Any]:
    """(path, pyulog's reading, quadcart.px4.identify(path) with no vehicle)."""
    path = reference(str(request.param))
    return path, pyulog.ULog(str(path)), px4.identify(path)


def held_commands(raw: Any, t: np.ndarray) -> np.ndarray:
    """actuator_motors (PX4's order; THR_MDL_FAC is 0 in both reference logs)
    held onto the times t (s): the last command at or before each, by a loop."""
    assert float(raw.initial_parameters.get("THR_MDL_FAC", 0.0)) == 0.0
    motors = topic(raw, "actuator_motors")
    c_t = seconds(raw, motors["timestamp"])
    order = np.argsort(c_t, kind="stable")
    c_t = c_t[order]
    c = np.nan_to_num(np.clip(columns(motors, "control", range(4)), 0.0, 1.0), nan=0.0)[order]
    out = np.empty((len(t), 4))
    j = 0
    for k, tk in enumerate(t):
        while j + 1 < len(c_t) and c_t[j + 1] <= tk:
            j += 1
        out[k] = c[j]
    return out


def hover_balance(raw: Any, window: tuple[float, float]) -> float:
    """mean(specific force along body z) / mean(Σ u²) over the window: thrust
    per rotor over mass, as quadcart's max_thrust_over_mass counts it."""
    imu = topic(raw, "sensor_combined")
    t = seconds(raw, imu["timestamp"])
    rows = (t >= window[0]) & (t <= window[1])
    accel_z = -imu["accelerometer_m_s2[2]"][rows].astype(np.float64)  # FRD z is down
    u = held_commands(raw, t[rows])
    return float(accel_z.mean() / (u**2).sum(axis=1).mean())


def px4_hover_figure(raw: Any, window: tuple[float, float]) -> tuple[float, float]:
    """PX4's hover_thrust_estimate over the window (median of the valid samples)
    and the max_thrust_over_mass it implies: with every motor at the signal x
    of that thrust, 4 β x² = g, β = g / (4 x²)."""
    h = topic(raw, "hover_thrust_estimate")
    t = seconds(raw, h["timestamp"])
    value = h["hover_thrust"].astype(np.float64)
    keep = (t >= window[0]) & (t <= window[1]) & (h["valid"] != 0) & np.isfinite(value) & (value > 0) & (value < 1)
    hover = float(np.median(value[keep]))
    x = float(signal_of_thrust(np.array([hover]), float(raw.initial_parameters.get("THR_MDL_FAC", 0.0)))[0])
    return hover, G / (4 * x * x)


def test_the_hover_balance_is_identified_and_agrees_with_the_log_and_with_px4(
    identified: tuple[Path, Any, Any],
) -> None:
    path, raw, result = identified
    window = result.window
    balance = hover_balance(raw, window)
    hover, px4_figure = px4_hover_figure(raw, window)
    estimate, std = result.final["max_thrust_over_mass"]
    assert result.identifiable["max_thrust_over_mass"], result.reasons["max_thrust_over_mass"]
    assert "max_thrust_over_mass" not in result.frozen
    assert estimate == pytest.approx(balance, rel=0.10), (estimate, balance)
    assert estimate == pytest.approx(px4_figure, rel=0.15), (estimate, px4_figure)
    assert 0.0 < std < 0.1 * estimate
    # The figures the result reports are those computed here.
    assert result.hover_balance == pytest.approx(balance, rel=1e-3)
    assert result.px4["hover_thrust"] == pytest.approx(hover, rel=1e-6)
    assert result.px4["max_thrust_over_mass"] == pytest.approx(px4_figure, rel=1e-3)


def test_what_10_hz_commands_cannot_support_keeps_its_guess_and_prior(identified: tuple[Path, Any, Any]) -> None:
    path, raw, result = identified
    motors_t = seconds(raw, topic(raw, "actuator_motors")["timestamp"])
    command_rate = 1.0 / float(np.median(np.diff(np.sort(motors_t))))
    assert 9.0 < command_rate < 11.0
    assessment = result.assessment
    assert assessment["command_rate_hz"] == pytest.approx(command_rate, rel=1e-6)
    assert assessment["commands_resolve"] is False
    # The prior: the filter's own estimate before any update, from the guesses.
    guess = result.guess
    prior = quadcart.ParameterEkf(result.vehicle, initial=guess).estimate()
    names = result.names
    for name in NOT_FROM_10_HZ:
        assert result.identifiable[name] is False, name
        assert name in result.frozen, name
        assert "Hz" in result.reasons[name], result.reasons[name]
        value, std = result.final[name]
        assert value == pytest.approx(guess[name], rel=1e-12, abs=1e-15), name
        assert std == pytest.approx(prior[name][1], rel=1e-9), name
        column = names.index(name)
        np.testing.assert_allclose(result.parameters[:, column], guess[name], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(result.std[:, column], prior[name][1], rtol=1e-9)


def test_no_identifiable_estimate_is_implausible(identified: tuple[Path, Any, Any]) -> None:
    _, _, result = identified
    assert set(result.plausible) == set(result.names) == set(result.identifiable)
    for name, ok in result.identifiable.items():
        if ok:
            assert result.plausible[name], (name, result.plausibility[name])
        assert result.plausibility[name]  # a rule or a reason, always


def test_a_vehicle_built_from_the_log_has_its_ca_rotor_geometry(identified: tuple[Path, Any, Any]) -> None:
    _, raw, result = identified
    params = raw.initial_parameters
    assert result.motor_order == PX4_ORDER  # the vehicle is in PX4's motor order
    assert "CA_ROTOR" in result.geometry_source
    assert result.px4_version == px4_release(raw) == "1.15.0-dev"
    for j, rotor in enumerate(result.vehicle.rotors):
        frd = np.array([params[f"CA_ROTOR{j}_P{axis}"] for axis in "XYZ"], dtype=np.float64)
        np.testing.assert_allclose(rotor.position, FRD_TO_FLU @ frd, atol=1e-12)
        assert rotor.direction == -math.copysign(1.0, params[f"CA_ROTOR{j}_KM"])
    # The guess of the hover balance is the log's (the filter starts where the data is).
    assert result.guess["max_thrust_over_mass"] == pytest.approx(result.hover_balance, rel=1e-9)


def test_the_real_log_is_a_px4_1_15_flight_of_a_quad_x_airborne_inside_its_known_flight(real_log_path: Path) -> None:
    raw = pyulog.ULog(str(real_log_path), ["sensor_combined"])
    assert raw.initial_parameters["SYS_AUTOSTART"] == 4001
    result = px4.identify(real_log_path)
    t_start, t_end = result.window
    assert 1.7 <= t_start < t_end <= 29.9  # armed and airborne from about 1.7 s to 29.9 s
    assert result.source == "actuator_motors"
    assert result.px4["esc_rpm_correlation"] is None and result.px4["esc_matches"] is None


def test_esc_rpm_follows_the_commands_in_the_simulated_flight(sitl_log_path: Path, raw: Any) -> None:
    result = px4.identify(sitl_log_path)
    esc = topic(raw, "esc_status")
    t = seconds(raw, esc["timestamp"])
    rows = (t >= result.window[0]) & (t <= result.window[1])
    commands = held_commands(raw, t[rows])
    functions = [int(esc[f"esc[{i}].actuator_function"][0]) for i in range(4)]
    assert functions == [101, 102, 103, 104]  # ESC i drives Motor(i+1)
    expected = [np.corrcoef(commands[:, j], esc[f"esc[{j}].esc_rpm"][rows].astype(float))[0, 1] for j in range(4)]
    np.testing.assert_allclose(result.px4["esc_rpm_correlation"], expected, rtol=1e-9)
    assert min(expected) > 0.9 and result.px4["esc_matches"] is True


def test_esc_rpm_that_does_not_follow_its_motor_is_flagged(
    rewrite: Callable[..., Path], sitl_log_path: Path, raw: Any
) -> None:
    # ESC 0 now reports Motor2 and ESC 1 Motor1 (actuator_function), and ESC 0's
    # RPM is replaced by a sawtooth that follows no command.
    sawtooth = None

    def edit(ulog: Any) -> None:
        nonlocal sawtooth
        for data in ulog.data_list:
            if data.name == "esc_status":
                n = len(data.data["timestamp"])
                sawtooth = (3000 + 40 * (np.arange(n) % 7)).astype(data.data["esc[0].esc_rpm"].dtype)
                data.data["esc[0].esc_rpm"] = sawtooth
                data.data["esc[0].actuator_function"][:] = 102
                data.data["esc[1].actuator_function"][:] = 101

    path = rewrite(edit=edit)
    result = px4.identify(path)
    esc = topic(raw, "esc_status")
    t = seconds(raw, esc["timestamp"])
    rows = (t >= result.window[0]) & (t <= result.window[1])
    commands = held_commands(raw, t[rows])
    assert sawtooth is not None
    rpm_of_motor = [esc["esc[1].esc_rpm"], sawtooth, esc["esc[2].esc_rpm"], esc["esc[3].esc_rpm"]]
    expected = [np.corrcoef(commands[:, j], rpm_of_motor[j][rows].astype(float))[0, 1] for j in range(4)]
    np.testing.assert_allclose(result.px4["esc_rpm_correlation"], expected, rtol=1e-9)
    assert abs(expected[1]) < 0.5 and result.px4["esc_matches"] is False


def test_initial_amends_the_guesses_of_the_vehicle_built_from_the_log(sitl_log_path: Path) -> None:
    plain = px4.identify(sitl_log_path)
    slow = px4.identify(sitl_log_path, initial={"motor_time_constant": 0.08})
    assert slow.guess["motor_time_constant"] == 0.08
    assert slow.assessment["time_constant"] == 0.08
    for name, value in plain.guess.items():
        if name != "motor_time_constant":
            assert slow.guess[name] == pytest.approx(value, rel=1e-12), name
    assert slow.final["motor_time_constant"][0] == pytest.approx(0.08, rel=1e-12)  # still frozen


def test_frozen_adds_to_what_the_log_cannot_support(sitl_log_path: Path) -> None:
    result = px4.identify(sitl_log_path, filter={"frozen": ["max_thrust_over_mass"]})
    assert set(result.frozen) == {"max_thrust_over_mass", *NOT_FROM_10_HZ}
    assert result.identifiable["max_thrust_over_mass"] is True  # what the log supports
    assert result.final["max_thrust_over_mass"][0] == pytest.approx(result.guess["max_thrust_over_mass"])
    everything = px4.identify(sitl_log_path, estimate_all=True)
    assert everything.frozen == []
    assert everything.identifiable["motor_time_constant"] is False  # estimated anyway, still flagged


# ---- the report -------------------------------------------------------------------


def test_the_report_says_what_was_found_and_why(real_log_path: Path) -> None:
    raw = pyulog.ULog(str(real_log_path))
    report = px4.report(real_log_path)
    text, result = report["text"], report["result"]
    assert result.final == px4.identify(real_log_path).final
    assert f"PX4 {px4_release(raw)}" in text and raw.msg_info_dict["ver_hw"] in text
    assert "SYS_AUTOSTART 4001" in text and "CA_ROTOR" in text
    imu_t = np.sort(seconds(raw, topic(raw, "sensor_combined")["timestamp"]))
    motors_t = np.sort(seconds(raw, topic(raw, "actuator_motors")["timestamp"]))
    for name, times in (("sensor_combined", imu_t), ("actuator_motors", motors_t)):
        steps = np.diff(times)
        rate = 1.0 / float(np.median(steps[steps > 0]))
        assert name in text and f"{rate:.1f} Hz" in text, (name, rate)
    assert "hover_thrust_estimate" in text
    t_start, t_end = result.window
    assert f"{t_start:.3f} to {t_end:.3f} s" in text
    for name, (value, std) in result.final.items():
        line = next(line for line in text.splitlines() if line.startswith(name + " "))
        shown_value, shown_std = (float(word) for word in line.split()[1:3])
        assert shown_value == pytest.approx(value, abs=6e-6) and shown_std == pytest.approx(std, rel=6e-3), line
        assert line.split()[3] == ("yes" if result.identifiable[name] else "no"), line
    why = text.split("\nwhy:\n")[1].split("\n\n")[0].splitlines()
    for name in NOT_FROM_10_HZ:  # each with its reason (parameters of one reason on one line)
        assert any(
            name in line.split(": not identifiable: ")[0] and line.endswith(f": not identifiable: {result.reasons[name]}")
            for line in why
        ), name
    _, px4_figure = px4_hover_figure(raw, result.window)
    assert f"max_thrust_over_mass {px4_figure:.3f}" in text
    assert "esc_status" in text


def test_the_report_has_a_figure_with_matplotlib_and_none_without(real_log_path: Path) -> None:
    pytest.importorskip("matplotlib")
    figure = px4.report(real_log_path)["figure"]
    from matplotlib.figure import Figure

    assert isinstance(figure, Figure)
    assert {ax.get_label() for ax in figure.axes} >= {"omega_x", "max_thrust_over_mass", "motor_time_constant"}
    code = (
        "import sys; sys.modules['matplotlib'] = None\n"
        "import quadcart.px4 as px4\n"
        f"report = px4.report({str(real_log_path)!r})\n"
        "print(report['figure'] is None, 'max_thrust_over_mass' in report['text'])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["True", "True"]


# ---- synthetic logs: every parameter scheme and topic set ------------------------------

START_US = 7_000_000  # the header's timestamp: logging started 7 s after boot
IMU_T = np.arange(0.0, 4.0, 0.004)  # s, 250 Hz
COMMAND_T = np.arange(0.0, 4.0, 0.02)  # s, 50 Hz


def us(t: Any) -> np.ndarray:
    """s from the log start as PX4's µs since boot (uint64)."""
    return (START_US + np.round(np.asarray(t, dtype=np.float64) * 1e6)).astype(np.uint64)


def since_start(timestamp: np.ndarray) -> np.ndarray:
    """What the log's times should be: µs from the header's timestamp, in s."""
    return (timestamp.astype(np.int64) - START_US) * 1e-6


def imu(t: np.ndarray, accel_z: Any = G, gyro: Any = None) -> tuple[str, int, dict[str, Any]]:
    """sensor_combined in PX4's body FRD: hovering, the specific force points along -z."""
    n = len(t)
    accel = np.zeros((n, 3), np.float32)
    accel[:, 2] = -np.broadcast_to(np.asarray(accel_z, dtype=np.float64), (n,))
    fields = {
        "timestamp": us(t),
        "gyro_rad": np.zeros((n, 3), np.float32) if gyro is None else np.asarray(gyro, np.float32),
        "gyro_integral_dt": np.full(n, 4000, np.uint32),
        "accelerometer_timestamp_relative": np.zeros(n, np.int32),
        "accelerometer_m_s2": accel,
    }
    return ("sensor_combined", 0, fields)


def outputs(values: np.ndarray, multi_id: int = 0) -> tuple[str, int, dict[str, Any]]:
    """actuator_outputs with ``values`` (M, k) on its first k of 16 channels."""
    full = np.zeros((len(COMMAND_T), 16), np.float32)
    full[:, : values.shape[1]] = values
    count = np.full(len(COMMAND_T), values.shape[1], np.uint32)
    fields = {"timestamp": us(COMMAND_T), "noutputs": count, "output": full}
    return ("actuator_outputs", multi_id, fields)


def motors_topic(thrust: np.ndarray, t: np.ndarray = COMMAND_T) -> tuple[str, int, dict[str, Any]]:
    """actuator_motors with normalised thrust (M, 4) and the other 8 controls NaN (no motor)."""
    control = np.full((len(t), 12), np.nan, np.float32)
    control[:, : thrust.shape[1]] = thrust
    flags = np.zeros(len(t), np.uint16)
    fields = {"timestamp": us(t), "timestamp_sample": us(t), "control": control, "reversible_flags": flags}
    return ("actuator_motors", 0, fields)


def hovering() -> tuple[str, int, dict[str, Any]]:
    """actuator_motors at 0.5 throughout."""
    return motors_topic(np.full((len(COMMAND_T), 4), 0.5, np.float32))


def controls_topic(controls: np.ndarray) -> tuple[str, int, dict[str, Any]]:
    """actuator_controls_0: (M, 8) roll, pitch, yaw, thrust, ..."""
    stamps = us(COMMAND_T)
    return ("actuator_controls_0", 0, {"timestamp": stamps, "timestamp_sample": stamps, "control": controls})


def pwm(rng: np.random.Generator, channels: int) -> np.ndarray:
    """(M, channels) PWM values in whole µs, disarmed (900) at first and once above every max."""
    values = np.round(1050.0 + 900.0 * rng.random((len(COMMAND_T), channels)))
    values[:3] = 900.0
    values[10] = 2050.0
    return values.astype(np.float32)


def normalised(values: np.ndarray, low: float, high: float) -> np.ndarray:
    return np.clip((values.astype(np.float64) - low) / (high - low), 0.0, 1.0)


def write(tmp_path: Path, topics: list[Any], parameters: dict[str, Any], info: dict[str, Any] | None = None) -> Path:
    path = tmp_path / "synthetic.ulg"
    px4.write_ulog(path, topics, parameters=parameters, info=info, start_timestamp_us=START_US)
    return path


def test_pwm_main_functions_choose_the_channels_and_their_own_limits(tmp_path: Path, rng: np.random.Generator) -> None:
    functions = [103, 101, 0, 104, 102, 0, 0, 0]  # PWM_MAIN_FUNC1..8: Motor1 on channel 2, Motor2 on 5, ...
    low = {n: 1080 + 10 * n for n in range(1, 9)}
    high = {n: 1960 - 5 * n for n in range(1, 9)}
    parameters: dict[str, Any] = {"SYS_AUTOSTART": 4001}
    for n in range(1, 9):
        parameters[f"PWM_MAIN_FUNC{n}"] = functions[n - 1]
        parameters.update({f"PWM_MAIN_MIN{n}": low[n], f"PWM_MAIN_MAX{n}": high[n]})
    values = pwm(rng, 8)
    path = write(tmp_path, [imu(IMU_T), outputs(values)], parameters)
    log = px4.load_ulog(path, motor_order=PX4_ORDER)
    channel = [functions.index(101 + j) + 1 for j in range(4)]  # 1-based, per PX4 motor
    assert channel == [2, 5, 1, 4]
    expected = np.column_stack([normalised(values[:, n - 1], low[n], high[n]) for n in channel])
    assert log["source"] == "actuator_outputs"
    np.testing.assert_allclose(log["command"], expected, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(log["output_limits"], [[low[n], high[n]] for n in channel])
    np.testing.assert_array_equal(log["command_t"], since_start(us(COMMAND_T)))
    assert log["parameters"]["PWM_MAIN_FUNC2"] == 101
    np.testing.assert_array_equal(px4.load_ulog(path)["command"], log["command"][:, QUAD_X])


def test_pwm_aux_functions_with_the_outputs_only_at_instance_1(tmp_path: Path, rng: np.random.Generator) -> None:
    # The real log's scheme: the main outputs unused, the motors on the AUX (FMU) outputs, instance 1.
    parameters: dict[str, Any] = {"SYS_AUTOSTART": 4001}
    for n in range(1, 9):
        parameters.update({f"PWM_MAIN_FUNC{n}": 0, f"PWM_MAIN_MIN{n}": 1000, f"PWM_MAIN_MAX{n}": 2000})
    for n in range(1, 7):
        parameters[f"PWM_AUX_FUNC{n}"] = 100 + n if n <= 4 else 0
        parameters.update({f"PWM_AUX_MIN{n}": 1100, f"PWM_AUX_MAX{n}": 1900})
    values = pwm(rng, 6)
    path = write(tmp_path, [imu(IMU_T), outputs(values, multi_id=1)], parameters)
    log = px4.load_ulog(path, motor_order=PX4_ORDER)
    assert log["source"] == "actuator_outputs"
    np.testing.assert_allclose(log["command"], normalised(values[:, :4], 1100.0, 1900.0), rtol=0, atol=1e-12)


def test_the_real_log_drives_its_motors_through_pwm_aux_at_instance_1(real_log_path: Path) -> None:
    raw = pyulog.ULog(str(real_log_path), ["actuator_outputs", "actuator_motors"])
    p = raw.initial_parameters
    assert all(p[f"PWM_MAIN_FUNC{n}"] == 0 for n in range(1, 9))
    assert [p[f"PWM_AUX_FUNC{n}"] for n in range(1, 5)] == [101, 102, 103, 104]
    log = px4.load_ulog(real_log_path, source="actuator_outputs", motor_order=PX4_ORDER)
    data = topic(raw, "actuator_outputs", 1)
    order = np.argsort(data["timestamp"], kind="stable")
    expected = np.column_stack(
        [normalised(data[f"output[{n - 1}]"][order], p[f"PWM_AUX_MIN{n}"], p[f"PWM_AUX_MAX{n}"]) for n in range(1, 5)]
    )
    np.testing.assert_allclose(log["command"], expected, rtol=0, atol=1e-12)
    # PX4 computed these outputs from actuator_motors: whole µs of an 800 µs range.
    motors = px4.load_ulog(real_log_path, motor_order=PX4_ORDER)
    common, a, b = np.intersect1d(log["t"], motors["t"], return_indices=True)
    powered = motors["u_in"][b].mean(axis=1) > 0.1
    assert powered.sum() > 3000
    assert np.median(np.abs(log["u_in"][a] - motors["u_in"][b])[powered]) < 2.0 / 800.0


def test_unset_channel_limits_fall_back_to_the_group_limits(tmp_path: Path, rng: np.random.Generator) -> None:
    parameters: dict[str, Any] = {"SYS_AUTOSTART": 4001, "PWM_MAIN_MIN": 1230, "PWM_MAIN_MAX": 1950}
    for n in range(1, 5):
        parameters.update({f"PWM_MAIN_FUNC{n}": 100 + n, f"PWM_MAIN_MIN{n}": -1, f"PWM_MAIN_MAX{n}": -1})
    values = pwm(rng, 4)
    log = px4.load_ulog(write(tmp_path, [imu(IMU_T), outputs(values)], parameters), motor_order=PX4_ORDER)
    np.testing.assert_allclose(log["command"], normalised(values, 1230.0, 1950.0), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(log["output_limits"], np.tile([1230.0, 1950.0], (4, 1)))


def test_legacy_px4_maps_the_first_main_outputs_through_pwm_min_and_max(
    tmp_path: Path, rng: np.random.Generator
) -> None:
    # PX4 1.11/1.12: mixer files, no output functions, the global PWM_MIN/PWM_MAX.
    parameters = {"SYS_AUTOSTART": 4001, "PWM_MIN": 1075, "PWM_MAX": 1925, "PWM_DISARMED": 900, "MC_ROLLRATE_P": 0.15}
    info = {"ver_sw_release": 0x010C03FF, "ver_hw": "PX4_FMU_V5", "sys_name": "PX4"}  # 1.12.3, a release
    values = pwm(rng, 8)
    controls = np.zeros((len(COMMAND_T), 8), np.float32)
    controls[:, 3] = 0.5
    legacy = controls_topic(controls)
    path = write(tmp_path, [imu(IMU_T), outputs(values), legacy], parameters, info)
    log = px4.load_ulog(path, motor_order=PX4_ORDER)
    assert log["source"] == "actuator_outputs"  # per-motor outputs before mixing here
    assert log["px4_version"] == "1.12.3"
    assert "SYS_AUTOSTART 4001" in log["geometry_source"]
    assert log["parameters"]["PWM_MIN"] == 1075 and log["parameters"]["MC_ROLLRATE_P"] == pytest.approx(0.15)
    np.testing.assert_allclose(log["command"], normalised(values[:, :4], 1075.0, 1925.0), rtol=0, atol=1e-12)
    mixed = px4.load_ulog(path, source="actuator_controls_0", motor_order=PX4_ORDER)
    np.testing.assert_allclose(mixed["command"], 0.5, atol=1e-12)


@pytest.mark.parametrize(("autostart", "mixer"), [(4001, "quad_x"), (5001, "quad_+")])
def test_actuator_controls_are_mixed_by_px4s_mixer_table(
    tmp_path: Path, rng: np.random.Generator, autostart: int, mixer: str
) -> None:
    factor = 0.3
    m = len(COMMAND_T)
    controls = np.zeros((m, 8), np.float32)
    controls[:, :3] = 0.08 * (2.0 * rng.random((m, 3)) - 1.0)  # roll, pitch, yaw
    controls[:, 3] = 0.35 + 0.2 * rng.random(m)  # thrust
    path = write(tmp_path, [imu(IMU_T), controls_topic(controls)], {"SYS_AUTOSTART": autostart, "THR_MDL_FAC": factor})
    log = px4.load_ulog(path, motor_order=PX4_ORDER)
    assert log["source"] == "actuator_controls_0" and log["px4_version"] is None
    c = controls.astype(np.float64)
    thrust = c[:, 3:4] + c[:, :3] @ MIXER[mixer].T
    assert 0.0 < thrust.min() and thrust.max() < 1.0  # unsaturated: no desaturation to model
    x = log["command"]
    f = float(np.float32(factor))
    np.testing.assert_allclose(f * x**2 + (1.0 - f) * x, thrust, rtol=0, atol=1e-9)


def square_x(arm: float = 0.2) -> dict[str, Any]:
    """CA_ROTOR* of a square quad X in PX4's motor order (FRD positions, KM > 0 counter-clockwise)."""
    rotors = [(arm, arm, 0.05), (-arm, -arm, 0.05), (arm, -arm, -0.05), (-arm, arm, -0.05)]
    return ca_rotors(rotors)


def ca_rotors(rotors: list[tuple[float, float, float]], pz: float = 0.0) -> dict[str, Any]:
    parameters: dict[str, Any] = {"CA_ROTOR_COUNT": len(rotors)}
    for j, (px, py, km) in enumerate(rotors):
        parameters.update(
            {
                f"CA_ROTOR{j}_PX": px, f"CA_ROTOR{j}_PY": py, f"CA_ROTOR{j}_PZ": pz, f"CA_ROTOR{j}_KM": km,
                f"CA_ROTOR{j}_AX": 0.0, f"CA_ROTOR{j}_AY": 0.0, f"CA_ROTOR{j}_AZ": -1.0, f"CA_ROTOR{j}_CT": 6.5,
            }
        )
    return parameters


def test_thrust_and_torque_setpoints_are_allocated_as_px4_allocates_a_square_x(
    tmp_path: Path, rng: np.random.Generator
) -> None:
    m = len(COMMAND_T)
    torque = (0.08 * (2.0 * rng.random((m, 3)) - 1.0)).astype(np.float32)  # FRD roll, pitch, yaw
    collective = (0.35 + 0.2 * rng.random(m)).astype(np.float32)
    xyz = np.zeros((m, 3), np.float32)
    xyz[:, 2] = -collective  # FRD: up is -z
    sample = us(COMMAND_T - 0.0003)
    # PX4's rate controller publishes both for one gyro sample (one timestamp_sample),
    # the torque 2 µs after the thrust, as in px4_real_quad.ulg.
    topics = [
        imu(IMU_T),
        ("vehicle_thrust_setpoint", 0, {"timestamp": us(COMMAND_T), "timestamp_sample": sample, "xyz": xyz}),
        ("vehicle_torque_setpoint", 0, {"timestamp": us(COMMAND_T) + 2, "timestamp_sample": sample, "xyz": torque}),
    ]
    log = px4.load_ulog(write(tmp_path, topics, {"SYS_AUTOSTART": 4001, **square_x()}), motor_order=PX4_ORDER)
    assert log["source"] == "vehicle_thrust_setpoint"
    np.testing.assert_array_equal(log["command_t"], since_start(us(COMMAND_T)))  # every thrust setpoint
    expected = collective.astype(np.float64)[:, None] + torque.astype(np.float64) @ MIXER["quad_x"].T
    np.testing.assert_allclose(log["command"], expected, rtol=0, atol=1e-6)


def test_setpoints_of_the_real_log_mix_into_its_actuator_motors(rewrite: Callable[..., Path], real_log_path: Path) -> None:
    path = rewrite(drop=("actuator_motors", "actuator_outputs"), source=real_log_path)
    log = px4.load_ulog(path, motor_order=PX4_ORDER)
    assert log["source"] == "vehicle_thrust_setpoint"
    raw = pyulog.ULog(str(real_log_path), ["actuator_motors", "vehicle_thrust_setpoint"])
    motors, thrust = topic(raw, "actuator_motors"), topic(raw, "vehicle_thrust_setpoint")
    # Each actuator_motors sample was allocated from the setpoints of its gyro sample.
    of_sample = {int(s): k for k, s in enumerate(thrust["timestamp_sample"])}
    pairs = [(k, of_sample[int(s)]) for k, s in enumerate(motors["timestamp_sample"]) if int(s) in of_sample]
    assert len(pairs) > 300
    thrust_t = seconds(raw, thrust["timestamp"])
    # (A thrust setpoint the log's commands leave out is left out here too.)
    pairs = [(k, j) for k, j in pairs if thrust_t[j] in set(log["command_t"])]
    assert len(pairs) > 300
    rows = np.searchsorted(log["command_t"], [thrust_t[j] for _, j in pairs])
    np.testing.assert_array_equal(log["command_t"][rows], [thrust_t[j] for _, j in pairs])
    px4_motors = columns(motors, "control", range(4))[[k for k, _ in pairs]]
    unsaturated = ((px4_motors > 0.05) & (px4_motors < 0.95)).all(axis=1)
    assert unsaturated.sum() > 250
    difference = np.abs(log["command"][rows] - px4_motors)[unsaturated]
    assert difference.max() < 1e-3, difference.max()


def test_actuator_motors_thrust_becomes_the_signal_through_thr_mdl_fac(
    tmp_path: Path, rng: np.random.Generator
) -> None:
    m = len(COMMAND_T)
    thrust = (0.2 + 0.6 * rng.random((m, 4))).astype(np.float32)
    thrust[5, 1] = np.nan  # stopped
    thrust[6, 2] = -0.1
    thrust[7, 3] = 1.2
    topics = [imu(IMU_T), motors_topic(thrust), outputs(pwm(rng, 4))]
    parameters = {"SYS_AUTOSTART": 4001, "THR_MDL_FAC": 0.45, **{f"PWM_MAIN_FUNC{n}": 100 + n for n in range(1, 5)}}
    log = px4.load_ulog(write(tmp_path, topics, parameters), motor_order=PX4_ORDER)
    assert log["source"] == "actuator_motors"  # preferred to actuator_outputs
    f = float(np.float32(0.45))
    assert log["thrust_model_factor"] == f
    x = log["command"]
    target = np.clip(np.nan_to_num(thrust.astype(np.float64), nan=0.0), 0.0, 1.0)
    np.testing.assert_allclose(f * x**2 + (1.0 - f) * x, target, rtol=0, atol=1e-12)
    assert (x[5, 1], x[6, 2], x[7, 3]) == (0.0, 0.0, 1.0)


# ---- synthetic logs: rotor geometry ----------------------------------------------------

IRIS = [(0.1515, 0.245, 0.05), (-0.1515, -0.1875, 0.05), (0.1515, -0.245, -0.05), (-0.1515, 0.1875, -0.05)]


def test_ca_rotor_geometry_is_turned_to_body_flu(tmp_path: Path) -> None:
    # CA_ROTOR* wins over the airframe (5001 is a quad +).
    parameters = {"SYS_AUTOSTART": 5001, **ca_rotors(IRIS, pz=-0.03)}
    path = write(tmp_path, [imu(IMU_T), hovering()], parameters)
    log = px4.load_ulog(path, motor_order=PX4_ORDER)
    assert "CA_ROTOR" in log["geometry_source"]
    for j, (px, py, km) in enumerate(IRIS):
        frd = np.array([px, py, -0.03], dtype=np.float32).astype(np.float64)
        np.testing.assert_array_equal(log["rotor_position"][j], FRD_TO_FLU @ frd)
        assert log["rotor_direction"][j] == -math.copysign(1.0, km)
    quad_x = px4.load_ulog(path)
    np.testing.assert_array_equal(quad_x["rotor_position"], log["rotor_position"][list(QUAD_X)])


def check_layout(position: np.ndarray, direction: Any, autostart: int) -> None:
    bearings, directions = LAYOUTS[autostart]
    angle = np.degrees(np.arctan2(position[:, 1], position[:, 0]))
    np.testing.assert_allclose((angle - np.array(bearings) + 180.0) % 360.0 - 180.0, 0.0, atol=1e-9)
    radius = np.hypot(position[:, 0], position[:, 1])
    assert radius.min() > 0.0 and np.ptp(radius) < 1e-12
    np.testing.assert_array_equal(position[:, 2], 0.0)
    np.testing.assert_array_equal(direction, directions)


@pytest.mark.parametrize("autostart", [4001, 5001])
def test_without_ca_rotor_the_airframe_gives_px4s_standard_layout(tmp_path: Path, autostart: int) -> None:
    path = write(tmp_path, [imu(IMU_T), hovering()], {"SYS_AUTOSTART": autostart})
    log = px4.load_ulog(path, motor_order=PX4_ORDER)
    check_layout(log["rotor_position"], log["rotor_direction"], autostart)
    assert f"SYS_AUTOSTART {autostart}" in log["geometry_source"] and "assumed" in log["geometry_source"]


def test_an_airframe_that_is_no_standard_quadrotor_needs_a_frame(tmp_path: Path) -> None:
    path = write(tmp_path, [imu(IMU_T), hovering()], {"SYS_AUTOSTART": 13000})
    with pytest.raises(quadcart.Px4Error, match="frame"):
        px4.load_ulog(path)
    log = px4.load_ulog(path, frame="+", motor_order=PX4_ORDER)
    check_layout(log["rotor_position"], log["rotor_direction"], 5001)
    # PX4's own spellings of the frame are read too.
    for spelling in ("plus", "Quad +"):
        same = px4.load_ulog(path, frame=spelling, motor_order=PX4_ORDER)
        np.testing.assert_array_equal(same["rotor_position"], log["rotor_position"])


def test_a_vehicle_with_six_rotors_is_refused(tmp_path: Path) -> None:
    hexa = IRIS + [(0.0, 0.3, 0.05), (0.0, -0.3, -0.05)]
    path = write(tmp_path, [imu(IMU_T), hovering()], ca_rotors(hexa))
    with pytest.raises(quadcart.Px4Error, match="CA_ROTOR_COUNT"):
        px4.load_ulog(path)


def hover_flight(tmp_path: Path, rng: np.random.Generator, parameters: dict[str, Any], beta: float, tau: float) -> Path:
    """10 s at 250 Hz: on the ground, a ramp to hover, 6 s of hover with a slow
    collective wave, a ramp down. The four motors follow the commands with the
    lag tau (each command held over the IMU interval that ends at its sample);
    airborne, the body-z specific force is beta Σ u² (thrust per rotor over
    mass times the motors' squared signals), on the ground g."""
    dt = 0.004
    t = np.arange(0.0, 10.0, dt)
    hover = math.sqrt(G / (4.0 * beta))
    level = np.interp(t, [0.0, 1.0, 2.0, 8.5, 9.5, 10.0], [0.0, 0.0, hover, hover, 0.0, 0.0])
    level = level + np.where((t > 2.0) & (t < 8.5), 0.03 * np.sin(2 * math.pi * 0.4 * (t - 2.0)), 0.0)
    command = np.repeat(level[:, None], 4, axis=1)
    speed = np.zeros_like(command)
    for k in range(1, len(t)):
        speed[k] = speed[k - 1] + (command[k] - speed[k - 1]) * (1.0 - math.exp(-dt / tau))
    thrust = beta * (speed**2).sum(axis=1)
    airborne = (np.cumsum(thrust > G) > 0) & (t < 9.3)
    accel_z = np.where(airborne, thrust, G) + 0.05 * rng.standard_normal(len(t))
    gyro = 0.003 * rng.standard_normal((len(t), 3))
    return write(tmp_path, [imu(t, accel_z, gyro), motors_topic(command.astype(np.float32), t)], parameters)


@pytest.mark.parametrize("autostart", [4001, 5001])
def test_a_log_without_ca_rotor_is_identified_without_a_vehicle(
    tmp_path: Path, rng: np.random.Generator, autostart: int
) -> None:
    beta = 9.0
    path = hover_flight(tmp_path, rng, {"SYS_AUTOSTART": autostart}, beta=beta, tau=0.04)
    result = px4.identify(path)
    assert result.final["max_thrust_over_mass"][0] == pytest.approx(beta, rel=0.01)
    assert result.identifiable["max_thrust_over_mass"] and result.plausible["max_thrust_over_mass"]
    assert result.assessment["commands_resolve"] is True  # per motor, at the IMU's rate
    for name in ("max_thrust_over_ixx", "max_thrust_over_iyy", "cog_offset_x", "cog_offset_y"):
        assert result.identifiable[name] is False and "assumed" in result.reasons[name], name
    for name, ok in result.identifiable.items():
        assert ok or name in result.frozen, name
    vehicle = result.vehicle
    check_layout(np.array([r.position for r in vehicle.rotors]), [r.direction for r in vehicle.rotors], autostart)
    assert f"SYS_AUTOSTART {autostart}" in result.geometry_source


# ---- write_ulog ------------------------------------------------------------------------


def test_write_ulog_writes_what_pyulog_reads(tmp_path: Path, rng: np.random.Generator) -> None:
    n = 7
    stamps = np.arange(n, dtype=np.uint64) * 1000 + 123_456
    fields: dict[str, Any] = {"timestamp": stamps}
    types = {
        "f32": (np.float32, "float"), "f64": (np.float64, "double"), "i8": (np.int8, "int8_t"),
        "u8": (np.uint8, "uint8_t"), "i16": (np.int16, "int16_t"), "u16": (np.uint16, "uint16_t"),
        "i32": (np.int32, "int32_t"), "u32": (np.uint32, "uint32_t"), "i64": (np.int64, "int64_t"),
        "u64": (np.uint64, "uint64_t"),
    }
    for name, (dtype, _) in types.items():
        info = np.iinfo(dtype) if np.issubdtype(dtype, np.integer) else None
        if info is None:
            fields[name] = (1e3 * rng.standard_normal(n)).astype(dtype)
        else:
            fields[name] = np.linspace(max(info.min, -(2**40)), min(info.max, 2**40), n).astype(dtype)
    fields["flag"] = np.array([True, False] * 3 + [True])
    fields["vec"] = rng.standard_normal((n, 3)).astype(np.float32)
    fields["counts"] = np.arange(2 * n, dtype=np.uint16).reshape(n, 2)
    second = {key: value[::-1].copy() if key != "timestamp" else value for key, value in fields.items()}
    path = tmp_path / "written.ulg"
    px4.write_ulog(
        path,
        [("test_topic", 0, fields), ("test_topic", 1, second), ("other", 0, {"timestamp": stamps, "x": [1.5] * n})],
        parameters={"SYS_AUTOSTART": 4001, "THR_MDL_FAC": 0.3, "NEGATIVE": -7, "NUMPY_INT": np.int16(12)},
        info={"ver_hw": "TEST_BOARD", "ver_sw_release": 0x010F00FF},
        start_timestamp_us=100_000,
    )
    ulog = pyulog.ULog(str(path))
    assert ulog.start_timestamp == 100_000
    formats = {name: (kind, size) for kind, size, name in ulog.message_formats["test_topic"].fields}
    for name, (_, kind) in types.items():
        assert formats[name] == (kind, 0), name
    assert formats["flag"] == ("bool", 0) and formats["vec"] == ("float", 3) and formats["counts"] == ("uint16_t", 2)
    assert formats["timestamp"] == ("uint64_t", 0)
    for multi_id, written in ((0, fields), (1, second)):
        data = topic(ulog, "test_topic", multi_id)
        np.testing.assert_array_equal(data["timestamp"], stamps)
        for name in types:
            np.testing.assert_array_equal(data[name], written[name])
            assert data[name].dtype == written[name].dtype, name
        np.testing.assert_array_equal(data["flag"].astype(bool), written["flag"])
        for i in range(3):
            np.testing.assert_array_equal(data[f"vec[{i}]"], written["vec"][:, i])
        np.testing.assert_array_equal(data["counts[1]"], written["counts"][:, 1])
    assert ulog.message_formats["other"].fields[1] == ("double", 0, "x")  # a list of floats is float64
    p = ulog.initial_parameters
    assert p["SYS_AUTOSTART"] == 4001 and isinstance(p["SYS_AUTOSTART"], int)
    assert p["THR_MDL_FAC"] == pytest.approx(np.float32(0.3)) and isinstance(p["THR_MDL_FAC"], float)
    assert p["NEGATIVE"] == -7 and p["NUMPY_INT"] == 12
    assert ulog.msg_info_dict["ver_hw"] == "TEST_BOARD" and ulog.msg_info_dict["ver_sw_release"] == 0x010F00FF


@pytest.mark.parametrize(
    ("topics", "parameters", "match"),
    [
        ([("t", 0, {"x": np.zeros(3, np.float32)})], None, "timestamp"),
        ([("t", 0, {"timestamp": np.zeros(3)})], None, "timestamp"),  # float µs
        ([("t", 0, {"timestamp": np.array([-1, 0, 1])})], None, "negative"),
        ([("t", 0, {"timestamp": np.arange(3, dtype=np.uint64), "x": np.zeros(4)})], None, '"x"'),
        ([("t", 0, {"timestamp": np.arange(3, dtype=np.uint64), "x": np.zeros(3, complex)})], None, "dtype"),
        ([("t", 0, {"timestamp": np.arange(3, dtype=np.uint64), "x": np.full(3, 2**60, np.uint64)})], None, "2\\^53"),
        ([("bad name", 0, {"timestamp": np.arange(3, dtype=np.uint64)})], None, "bad name"),
        ([("t", 0, {"timestamp": np.arange(3, dtype=np.uint64), "bad-field": np.zeros(3)})], None, "bad-field"),
        ([("t", 0, {"timestamp": np.arange(3, dtype=np.uint64)})] * 2, None, "twice"),
        ([("t", 300, {"timestamp": np.arange(3, dtype=np.uint64)})], None, "multi_id"),
        ([], {"TOO_BIG": 2**31}, "int32"),
        ([], {"TEXT": "x"}, "TEXT"),
        ([], {"bad name": 1}, "bad name"),
    ],
)
def test_write_ulog_refuses_what_it_cannot_write(
    tmp_path: Path, topics: list[Any], parameters: dict[str, Any] | None, match: str
) -> None:
    with pytest.raises(quadcart.Px4Error, match=match):
        px4.write_ulog(tmp_path / "bad.ulg", topics, parameters=parameters)


# ---- errors ------------------------------------------------------------------------


def test_missing_file_is_file_not_found_with_its_errno_and_name(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere.ulg"
    for call in (px4.load_ulog, px4.identify, px4.report):
        with pytest.raises(FileNotFoundError, match="nowhere.ulg") as err:
            call(missing)
        assert err.value.errno == errno.ENOENT and err.value.filename == str(missing)
    with pytest.raises(FileNotFoundError):
        px4.write_ulog(tmp_path / "no" / "such" / "dir.ulg", [])


def test_a_directory_is_an_os_error(tmp_path: Path) -> None:
    with pytest.raises(IsADirectoryError) as err:
        px4.load_ulog(tmp_path)
    assert err.value.errno == errno.EISDIR


@pytest.mark.parametrize("content", [b"", b"not a log\n" * 10, b"ULog\x01\x12\x35"])
def test_a_file_that_is_not_ulog_is_a_quadcart_error(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "flight.ulg"
    path.write_bytes(content)
    with pytest.raises(quadcart.QuadcartError, match="not a readable ULog file") as err:
        px4.load_ulog(path)
    assert str(path) in str(err.value)
    assert isinstance(err.value, quadcart.Px4Error)


def test_a_log_without_imu_samples_is_a_quadcart_error(rewrite: Callable[..., Path]) -> None:
    with pytest.raises(quadcart.Px4Error, match="sensor_combined"):
        px4.load_ulog(rewrite(drop=("sensor_combined",)))


def test_a_log_without_motor_commands_is_a_quadcart_error(rewrite: Callable[..., Path]) -> None:
    drop = ("actuator_motors", "actuator_outputs", "vehicle_thrust_setpoint", "vehicle_torque_setpoint")
    with pytest.raises(quadcart.Px4Error, match="actuator_motors"):
        px4.load_ulog(rewrite(drop=drop))


@pytest.mark.parametrize(
    ("arguments", "match"),
    [
        ({"source": "esc_status"}, "source"),
        ({"motor_order": [0, 0, 1, 2]}, "motor_order"),
        ({"motor_order": [0, 1, 2]}, "motor_order"),
        ({"motor_order": [0, 1, 2, -1]}, "motor_order"),
        ({"motor_order": [0, 1, 2, 4]}, "motor_order"),
        ({"motor_order": "0123"}, "motor_order"),
        ({"source": "actuator_outputs", "pwm_limits": (2000.0, 1000.0)}, "pwm_limits"),
        ({"source": "actuator_outputs", "pwm_limits": (1000.0, math.inf)}, "pwm_limits"),
        ({"pwm_limits": "1000-2000"}, "pwm_limits"),
        ({"command_delay": math.nan}, "command_delay"),
        ({"frame": "y"}, "frame"),
    ],
)
def test_bad_arguments_of_load_ulog_name_the_argument(sitl_log_path: Path, arguments: dict[str, Any], match: str) -> None:
    with pytest.raises(quadcart.QuadcartError, match=match):
        px4.load_ulog(sitl_log_path, **arguments)


@pytest.mark.parametrize(
    ("arguments", "match"),
    [
        ({"window": "flying"}, "window"),
        ({"window": (40.0, 50.0)}, "window"),
        ({"window": (19.0, math.nan)}, "window"),
        ({"min_command": 0.9}, "min_command"),
        ({"hover_fraction": 0.0}, "hover_fraction"),
        ({"commands": "later"}, "commands"),
        ({"filter": {"motor_model": "linear"}}, "filter.motor_model"),
        ({"mass": -1.0}, "mass"),
        ({"time_constant": 0.0}, "time_constant"),
        ({"cart_angle": math.nan}, "cart_angle"),
        ({"filter": {"process_noise": {"omega_": 0.1}}}, "filter.process_noise.omega_"),
        ({"initial": {"mass": 1.5}}, "initial"),
        ({"filter": {"frozen": ["max_thrust_over_mas"]}}, r"filter.frozen\[0\]"),
        ({"source": "actuator_controls_0"}, "actuator_controls_0"),
    ],
)
def test_bad_arguments_of_identify_name_the_argument(sitl_log_path: Path, arguments: dict[str, Any], match: str) -> None:
    with pytest.raises(quadcart.QuadcartError, match=match):
        px4.identify(sitl_log_path, **arguments)


def test_reading_needs_no_pyulog(sitl_log_path: Path) -> None:
    code = (
        "import sys; sys.modules['pyulog'] = None\n"
        "import quadcart.px4 as px4\n"
        f"log = px4.load_ulog({str(sitl_log_path)!r})\n"
        "print(len(log['t']), log['source'])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["7783", "actuator_motors"]


# ---- bad input: a QuadcartError naming the argument (issue #15) ---------------------------




@pytest.mark.parametrize(
    ("log", "got"),
    [
        (1, "int"),
        ("log.ulg", "str"),
        (None, "NoneType"),
        ({}, "dict without t"),
        ({"t": [0.0, 1.0]}, "dict without u_in"),
    ],
    ids=["int", "str", "None", "empty dict", "no u_in"],
)
def test_airborne_window_refuses_what_is_not_a_log(log: Any, got: str) -> None:
    with pytest.raises(quadcart.Px4Error, match=r"^`log`: expected the dict returned by quadcart.px4.load_ulog") as err:
        px4.airborne_window(log)
    assert str(err.value).endswith(f"got {got}")


@pytest.mark.parametrize(
    ("key", "change", "match"),
    [
        ("t", lambda a: a > 10.0, r"^`log\['t'\]`: expected an array of real numbers, got booleans"),
        ("t", lambda a: np.where(np.arange(len(a)) == 4, np.nan, a), r"^`log\['t'\]`: must be finite"),
        ("t", lambda a: a[::-1].copy(), r"^`log\['t'\]`: must be strictly increasing"),
        ("t", lambda a: DEEP, r"^`log\['t'\]`: expected an array of numbers"),
        ("u_in", lambda a: a.astype(str), r"^`log\['u_in'\]`: expected an array of real numbers, got strings"),
        ("u_in", lambda a: a[:, :3], r"^`log\['u_in'\]`: expected shape \(7783, 4\)"),
        ("u_in", lambda a: a * np.nan, r"^`log\['u_in'\]`: must be finite"),
    ],
)
def test_airborne_window_refuses_samples_that_are_not_finite_real_numbers(
    log: Any, key: str, change: Any, match: str
) -> None:
    with pytest.raises(quadcart.QuadcartError, match=match):
        px4.airborne_window({**log, key: change(log[key])})


def test_airborne_window_needs_no_path(log: Any) -> None:
    assert px4.airborne_window({"t": log["t"], "u_in": log["u_in"]}) == px4.airborne_window(log)


@pytest.mark.parametrize(
    ("arguments", "match"),
    [
        ({"parameters": DEEP}, r"^`parameters`: expected a mapping of name → an int or a float, got list$"),
        ({"parameters": [("SYS_AUTOSTART", 4001)]}, r"^`parameters`: expected a mapping .* got list$"),
        ({"parameters": 4001}, r"^`parameters`: expected a mapping .* got int$"),
        ({"parameters": {"THR_MDL_FAC": DEEP}}, r"^`parameters`: THR_MDL_FAC: expected an int or a float, got list$"),
        ({"parameters": {"COM_ARMED": True}}, r"^`parameters`: COM_ARMED: expected an int or a float, got bool$"),
        ({"parameters": {"THR_MDL_FAC": math.nan}}, r"^`parameters`: THR_MDL_FAC: must be finite, got nan$"),
        ({"parameters": {4001: 1}}, r"^`parameters`: names must be strings, got int$"),
        ({"info": DEEP}, r"^`info`: expected a mapping of name → a str or an int, got list$"),
        ({"info": ["ver_hw"]}, r"^`info`: expected a mapping .* got list$"),
        ({"info": 1}, r"^`info`: expected a mapping .* got int$"),
        ({"info": {"ver_hw": DEEP}}, r"^`info`: ver_hw: expected a str or an int, got list$"),
        ({"info": {"ver_sw_release": True}}, r"^`info`: ver_sw_release: expected a str or an int, got bool$"),
        ({"info": {"ver_hw": b"FMU"}}, r"^`info`: ver_hw: expected a str or an int, got bytes$"),
    ],
)
def test_write_ulog_refuses_parameters_and_info_that_are_not_mappings_of_values(
    tmp_path: Path, arguments: dict[str, Any], match: str
) -> None:
    with pytest.raises(quadcart.Px4Error, match=match):
        px4.write_ulog(tmp_path / "bad.ulg", [imu(IMU_T)], **arguments)


@pytest.mark.parametrize(
    ("topics", "match"),
    [
        (None, r"^`topics`: expected a list of \(name, multi_id, \{field: array\}\), got NoneType$"),
        (3, r"^`topics`: expected a list .* got int$"),
        ("sensor_combined", r"^`topics`: expected a list .* got str$"),
        ([DEEP], r"^`topics`: entry 0: expected \(name, multi_id, \{field: array\}\) .* got list of list$"),
        ([("sensor_combined", True, {})], r"^`topics`: entry 0: .* got tuple of bool, dict, str$"),
        ([imu(IMU_T), ("sensor_combined", 1, None)], r"^`topics`: entry 1: .* got tuple of NoneType, int, str$"),
    ],
    ids=["None", "int", "str", "deep", "bool multi_id", "no fields"],
)
def test_write_ulog_refuses_topics_that_are_not_a_list_of_triples(tmp_path: Path, topics: Any, match: str) -> None:
    with pytest.raises(quadcart.Px4Error, match=match):
        px4.write_ulog(tmp_path / "bad.ulg", topics)


@pytest.mark.parametrize("path", [None, 1, DEEP], ids=["None", "int", "deep"])
def test_every_function_refuses_a_path_that_is_not_a_file_name(tmp_path: Path, path: Any) -> None:
    match = r"^`path`: expected a file name \(str or os.PathLike\), got "
    for call in (px4.load_ulog, px4.identify, px4.report):
        with pytest.raises(quadcart.Px4Error, match=match):
            call(path)
    with pytest.raises(quadcart.Px4Error, match=match):
        px4.write_ulog(path, [])


# The arguments of identify are checked before the log is read: a missing file
# shows that (it would be a FileNotFoundError otherwise).


@pytest.mark.parametrize("argument", ["mass", "time_constant"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, 0.0, -0.0, -1.5], ids=str)
def test_identify_refuses_guesses_that_are_not_finite_and_positive(
    tmp_path: Path, prometheus: quadcart.Vehicle, argument: str, value: float
) -> None:
    for vehicle in (None, prometheus):  # with a vehicle too, where they are not used
        with pytest.raises(quadcart.Px4Error, match=rf"^`{argument}`: must be finite and positive, got "):
            px4.identify(tmp_path / "nowhere.ulg", vehicle=vehicle, **{argument: value})


@pytest.mark.parametrize("argument", ["mass", "time_constant"])
@pytest.mark.parametrize("value", [True, "1.5", DEEP, 1.5j], ids=["bool", "str", "deep", "complex"])
def test_identify_refuses_guesses_that_are_not_numbers(tmp_path: Path, argument: str, value: Any) -> None:
    with pytest.raises(quadcart.Px4Error, match=rf"^`{argument}`: expected a number \((kg|s)\) or None, got "):
        px4.identify(tmp_path / "nowhere.ulg", **{argument: value})


@pytest.mark.parametrize(
    ("window", "match"),
    [
        (True, r'^`window`: expected "airborne", None or \(t_start, t_end\), got bool$'),
        (False, r"^`window`: expected .* got bool$"),
        (20.0, r"^`window`: expected .* got float$"),
        (DEEP, r"^`window`: expected .* got list$"),
        ((19.0, 20.0, 21.0), r"^`window`: expected .* got tuple$"),
        ((True, 21.0), r"^`window`: expected .* \(numbers\), got a bool$"),
        (("19", "21"), r"^`window`: expected .* \(numbers\), got a str$"),
        ((math.nan, 21.0), r"^`window`: .* must be finite, got \(nan, 21\)$"),
        ((19.0, math.inf), r"^`window`: .* must be finite, got \(19, inf\)$"),
        ((21.0, 19.0), r"^`window`: t_start must be before t_end, got \(21, 19\)$"),
        ((19.0, 19.0), r"^`window`: t_start must be before t_end, got \(19, 19\)$"),
        ("flying", r'^`window`: expected .* got "flying"$'),
    ],
    ids=["True", "False", "float", "deep", "three", "bool start", "str", "nan", "inf", "reversed", "empty", "name"],
)
def test_identify_refuses_windows_that_are_not_airborne_none_or_an_interval(
    tmp_path: Path, window: Any, match: str
) -> None:
    with pytest.raises(quadcart.Px4Error, match=match):
        px4.identify(tmp_path / "nowhere.ulg", window=window)


def test_identify_takes_a_window_as_a_list_or_an_array(sitl_log_path: Path, prometheus: quadcart.Vehicle) -> None:
    expected = px4.identify(sitl_log_path, vehicle=prometheus, window=(19.0, 21.0)).window
    assert px4.identify(sitl_log_path, vehicle=prometheus, window=[19.0, 21.0]).window == expected
    assert px4.identify(sitl_log_path, vehicle=prometheus, window=np.array([19, 21])).window == expected


@pytest.mark.parametrize(
    ("arguments", "match"),
    [
        ({"vehicle": "prometheus"}, r"^`vehicle`: expected a quadcart.Vehicle or None, got str$"),
        ({"source": 1}, r'^`source`: expected one of "auto", .* got int$'),
        ({"frame": True}, r'^`frame`: expected a string or None, got bool$'),
        ({"commands": None}, r'^`commands`: expected one of "held", "issued", got NoneType$'),
        ({"filter": {"motor_model": b"exact"}}, r"^`filter.motor_model`: "),
        ({"filter": {"lever_arm": DEEP}}, r"^`filter`: nested deeper than 32 levels at `lever_arm\.0"),
        ({"estimate_all": 1}, r"^`estimate_all`: expected True or False, got int$"),
        ({"filter": {"cart_aware": "yes"}}, r"^`filter.cart_aware`: expected True or False, got str$"),
        ({"filter": {"frozen": 3}}, r"^`filter.frozen`: unexpected type: 'int' object is not an instance of 'Sequence'$"),
        ({"filter": {"frozen": "motor_time_constant"}}, r"^`filter.frozen`: expected a list of parameter names, got a string$"),
        ({"filter": {"frozen": DEEP}}, r"^`filter`: nested deeper than 32 levels at `frozen\.0"),
        ({"filter": "exact"}, r"^`filter`: expected a dict, got str$"),
        ({"motor_order": [True, False, 2, 3]}, r"^`motor_order`: expected 4 PX4 motor indices .* got 4 of bool, int$"),
        ({"motor_order": DEEP}, r"^`motor_order`: expected 4 PX4 motor indices .* got 1 of list$"),
        ({"pwm_limits": (math.nan, 2000.0)}, r"^`pwm_limits`: .* must be finite, got \(nan, 2000\)$"),
        ({"pwm_limits": (False, True)}, r"^`pwm_limits`: expected .* got a bool$"),
    ],
)
def test_identify_refuses_arguments_of_the_wrong_type_by_name(
    tmp_path: Path, arguments: dict[str, Any], match: str
) -> None:
    with pytest.raises(quadcart.QuadcartError, match=match):
        px4.identify(tmp_path / "nowhere.ulg", **arguments)
    if "vehicle" not in arguments:
        with pytest.raises(quadcart.QuadcartError, match=match):
            px4.report(tmp_path / "nowhere.ulg", **arguments)


@pytest.mark.parametrize(
    "arguments",
    [{"source": 1}, {"frame": 1}, {"motor_order": [True, 1, 2, 3]}, {"pwm_limits": (1000.0, math.nan)}],
    ids=["source", "frame", "motor_order", "pwm_limits"],
)
def test_load_ulog_refuses_arguments_of_the_wrong_type_by_name(tmp_path: Path, arguments: dict[str, Any]) -> None:
    (name,) = arguments
    with pytest.raises(quadcart.Px4Error, match=rf"^`{name}`: "):
        px4.load_ulog(tmp_path / "nowhere.ulg", **arguments)
