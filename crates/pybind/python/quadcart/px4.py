"""PX4 flight logs (ULog) as quadcart recordings: IMU, motor commands, attitude.

``load_ulog`` reads a PX4 ``.ulg`` file into arrays in quadcart's conventions,
``identify`` runs :func:`quadcart.identify` on one. Reading ULog needs the
optional dependency ``pyulog`` (``pip install "quadcart[px4]"``); this module
imports it only when a log is read.

What is read, and how it is converted (``docs/px4.md`` has the details):

- ``sensor_combined``: ``gyro_rad`` (rad/s) and ``accelerometer_m_s2`` (m/s²,
  specific force), rotated from PX4's body frame FRD (x forward, y right,
  z down) to quadcart's FLU (x forward, y left, z up): ``v_FLU = (x, -y, -z)``.
  Hovering, the accelerometer reads about ``[0, 0, +9.81]``. Its samples are
  the clock of the recording.
- ``actuator_motors`` (normalised thrust per motor, ``[0, 1]``), or, when the
  log lacks it or ``source="actuator_outputs"``, ``actuator_outputs`` (output
  signal, e.g. PWM µs) mapped through the output limits. Both become the
  normalised motor *signal* ``u_in ∈ [0, 1]``: quadcart's motor command, whose
  thrust is ``max_thrust · u²`` (PX4's ``CA_ROTORn_CT`` is defined the same
  way). ``actuator_motors`` is converted with PX4's thrust curve ``THR_MDL_FAC``
  (the identity when it is 0, PX4's default).
- ``vehicle_attitude``: ``q`` (Hamilton, ``[w, x, y, z]``, body FRD to world
  NED), converted to body FLU to world **ENU** (x east, y north, z up).
- The parameters ``CA_ROTORn_*`` (rotor geometry), ``THR_MDL_FAC``,
  ``PWM_MAIN_FUNCn``, ``PWM_MAIN_MINn``/``PWM_MAIN_MAXn`` (or the older
  ``PWM_MAIN_MIN``/``PWM_MAIN_MAX``), at their values when logging started.

Motor commands are resampled onto the IMU clock by a zero-order hold: row
``k`` of ``u_in`` is the most recent command published at or before
``t[k]``, which is how :func:`quadcart.identify` reads it (row ``k`` was held
over ``(t[k-1], t[k]]``).
"""

from __future__ import annotations

import errno
import importlib
import itertools
import math
import os
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal, TypedDict

import numpy as np
from numpy.typing import NDArray

from . import _core

if TYPE_CHECKING:
    from ._core import _InitialParameters, _MeasurementNoise, _ProcessNoise

    _Source = Literal["auto", "actuator_motors", "actuator_outputs"]

__all__ = [
    "PX4_QUAD_X",
    "Px4Identification",
    "Px4Log",
    "airborne_window",
    "identify",
    "load_ulog",
]

PX4_QUAD_X: tuple[int, int, int, int] = (2, 0, 3, 1)
"""Default ``motor_order``: PX4's quadrotor X numbering (``Motor1`` front right,
``Motor2`` rear left, ``Motor3`` front left, ``Motor4`` rear right, 0-based
here) into quadcart's order front left, front right, rear right, rear left
(that of ``Vehicle.prometheus()``)."""

_TOPICS = ["sensor_combined", "actuator_motors", "actuator_outputs", "vehicle_attitude"]
_ROTORS = 4
_MOTOR1 = 101  # PX4's output function number of Motor1 (PWM_MAIN_FUNCn)
_DEFAULT_OUTPUT_LIMITS = (1000.0, 2000.0)  # PX4's PWM_MAIN_MINn/MAXn defaults, and SITL's fixed range
# Frame changes as quaternions: FLU <-> FRD is a half turn about x; NED -> ENU
# swaps x and y and flips z, a half turn about (1, 1, 0)/√2.
_Q_FRD_FLU = np.array([0.0, 1.0, 0.0, 0.0])
_Q_ENU_NED = np.array([0.0, math.sqrt(0.5), math.sqrt(0.5), 0.0])
_FRD_TO_FLU = np.array([1.0, -1.0, -1.0])


class Px4Log(TypedDict):
    """A PX4 log as a quadcart recording (see :func:`load_ulog`)."""

    t: NDArray[np.float64]
    gyro: NDArray[np.float64]
    accel: NDArray[np.float64]
    u_in: NDArray[np.float64]
    attitude: NDArray[np.float64]
    rate_hz: float
    command_t: NDArray[np.float64]
    command: NDArray[np.float64]
    command_rate_hz: float
    source: str
    motor_order: tuple[int, ...]
    rotor_position: NDArray[np.float64]
    rotor_direction: NDArray[np.float64]
    thrust_model_factor: float
    output_limits: NDArray[np.float64] | None
    start_timestamp_us: int
    path: str


class Px4Identification(TypedDict):
    """:func:`quadcart.identify`'s result on a PX4 log, with the samples it used
    (see :func:`identify`)."""

    names: list[str]
    parameters: NDArray[np.float64]
    std: NDArray[np.float64]
    omega: NDArray[np.float64]
    nis: NDArray[np.float64]
    final: dict[str, tuple[float, float]]
    downweighted: int
    t: NDArray[np.float64]
    window: tuple[float, float]
    source: str
    motor_order: tuple[int, ...]


# ---- reading ---------------------------------------------------------------------


def _pyulog() -> Any:
    """The ``pyulog`` module, or an ImportError that says how to install it."""
    try:
        return importlib.import_module("pyulog")
    except ImportError as err:
        raise ImportError(
            "quadcart.px4 reads ULog files with pyulog, which is not installed: "
            'pip install "quadcart[px4]" (or pip install pyulog)'
        ) from err


def _open(path: str | os.PathLike[str]) -> Any:
    """Parses the topics this module reads (and the parameters) from ``path``."""
    pyulog = _pyulog()
    name = os.fspath(path)
    if not os.path.isfile(name):
        raise FileNotFoundError(errno.ENOENT, "no such PX4 log (ULog) file", name)
    try:
        # An open file, not the name: pyulog leaves its own handle open when it raises.
        with open(name, "rb") as handle:
            return pyulog.ULog(handle, message_name_filter_list=_TOPICS)
    except pyulog.ULogException as err:
        raise _core.QuadcartError(f"`path`: {name} is not a readable ULog file ({err})") from err


def _dataset(ulog: Any, topic: str) -> dict[str, NDArray[Any]] | None:
    """The fields of the first instance of ``topic``, or ``None`` if not logged."""
    for data in ulog.data_list:
        if data.name == topic and data.multi_id == 0 and len(data.data["timestamp"]) > 0:
            fields: dict[str, NDArray[Any]] = data.data
            return fields
    return None


def _microseconds(timestamp_us: NDArray[Any], start_us: int) -> NDArray[np.int64]:
    """PX4 timestamps (µs, unsigned) as µs from the log start; some topics start
    before the header's timestamp, so the difference is signed."""
    return np.asarray(timestamp_us.astype(np.int64) - np.int64(start_us), dtype=np.int64)


def _seconds(microseconds: NDArray[np.int64]) -> NDArray[np.float64]:
    """µs from the log start as s."""
    return np.asarray(microseconds * 1e-6, dtype=np.float64)


def _columns(data: Mapping[str, NDArray[Any]], field: str, indices: Sequence[int]) -> NDArray[np.float64]:
    """``field[i]`` for the ``indices`` as columns of a float64 array."""
    return np.column_stack([np.asarray(data[f"{field}[{i}]"], dtype=np.float64) for i in indices])


def _parameter(parameters: Mapping[str, float], *names: str) -> float | None:
    """The first of ``names`` that the log has, as a float."""
    for name in names:
        if name in parameters:
            return float(parameters[name])
    return None


# ---- conversions -----------------------------------------------------------------


def _check_motor_order(motor_order: Sequence[int] | None) -> tuple[int, ...]:
    """``motor_order`` as a tuple of four distinct PX4 motor indices."""
    order = PX4_QUAD_X if motor_order is None else tuple(int(i) for i in motor_order)
    if len(order) != _ROTORS or len(set(order)) != _ROTORS or min(order) < 0:
        raise _core.QuadcartError(
            f"`motor_order`: expected {_ROTORS} distinct PX4 motor indices (0 = Motor1), got {motor_order!r}"
        )
    return order


def _thrust_to_signal(thrust: NDArray[np.float64], factor: float) -> NDArray[np.float64]:
    """Inverts PX4's thrust curve ``thrust = f x² + (1 - f) x`` (``THR_MDL_FAC = f``)
    for the motor signal ``x``, as PX4's output drivers do; NaN (motor stopped)
    and negative thrust become 0."""
    thrust = np.where(np.isfinite(thrust), np.clip(thrust, 0.0, 1.0), 0.0)
    if factor <= 0.0:
        return thrust
    b = 1.0 - factor
    return np.asarray((np.sqrt(b * b + 4.0 * factor * thrust) - b) / (2.0 * factor), dtype=np.float64)


def _output_channels(parameters: Mapping[str, float], motors: Sequence[int]) -> list[int]:
    """The ``actuator_outputs`` channel (0-based) driving each PX4 motor: the
    ``n`` with ``PWM_MAIN_FUNCn = 101 + motor``, or the motor's own index when
    the log has no output functions (PX4 before 1.13)."""
    functions = {
        int(parameters[f"PWM_MAIN_FUNC{n}"]): n - 1 for n in range(1, 17) if f"PWM_MAIN_FUNC{n}" in parameters
    }
    if not functions:
        return list(motors)
    channels = []
    for motor in motors:
        if _MOTOR1 + motor not in functions:
            raise _core.QuadcartError(
                f"`source`: no PWM_MAIN_FUNCn is Motor{motor + 1} ({_MOTOR1 + motor}) in this log's "
                "parameters; use source=\"actuator_motors\""
            )
        channels.append(functions[_MOTOR1 + motor])
    return channels


def _output_limits(
    parameters: Mapping[str, float], channels: Sequence[int], pwm_limits: tuple[float, float] | None
) -> NDArray[np.float64]:
    """``(4, 2)`` output value at zero and at full signal per channel: ``pwm_limits``,
    else ``PWM_MAIN_MINn``/``MAXn``, else ``PWM_MAIN_MIN``/``MAX``, else 1000/2000."""
    limits = np.empty((len(channels), 2))
    for row, channel in enumerate(channels):
        if pwm_limits is not None:
            low, high = float(pwm_limits[0]), float(pwm_limits[1])
        else:
            n = channel + 1
            found_low = _parameter(parameters, f"PWM_MAIN_MIN{n}", "PWM_MAIN_MIN")
            found_high = _parameter(parameters, f"PWM_MAIN_MAX{n}", "PWM_MAIN_MAX")
            low = _DEFAULT_OUTPUT_LIMITS[0] if found_low is None else found_low
            high = _DEFAULT_OUTPUT_LIMITS[1] if found_high is None else found_high
        if not (math.isfinite(low) and math.isfinite(high) and high > low):
            raise _core.QuadcartError(
                f"`pwm_limits`: output channel {channel + 1} needs finite limits with max > min, got ({low}, {high})"
            )
        limits[row] = (low, high)
    return limits


def _commands(
    ulog: Any,
    source: _Source,
    order: tuple[int, ...],
    pwm_limits: tuple[float, float] | None,
) -> tuple[NDArray[np.int64], NDArray[np.float64], str, float, NDArray[np.float64] | None]:
    """Motor commands in quadcart's rotor order: ``(time (M,) µs, u (M, 4),
    source, THR_MDL_FAC, output limits or None)``."""
    parameters: Mapping[str, float] = ulog.initial_parameters
    start = int(ulog.start_timestamp)
    factor = _parameter(parameters, "THR_MDL_FAC") or 0.0
    if source not in ("auto", "actuator_motors", "actuator_outputs"):
        raise _core.QuadcartError(
            f'`source`: must be "auto", "actuator_motors" or "actuator_outputs", got {source!r}'
        )
    motors = _dataset(ulog, "actuator_motors") if source != "actuator_outputs" else None
    if motors is not None:
        available = sum(1 for key in motors if key.startswith("control["))
        if max(order) >= available:
            raise _core.QuadcartError(f"`motor_order`: actuator_motors has {available} controls, got {order}")
        u = _thrust_to_signal(_columns(motors, "control", order), factor)
        return _microseconds(motors["timestamp"], start), u, "actuator_motors", factor, None
    if source == "actuator_motors":
        raise _core.QuadcartError("`source`: the log has no actuator_motors topic")
    outputs = _dataset(ulog, "actuator_outputs")
    if outputs is None:
        raise _core.QuadcartError("the log has neither actuator_motors nor actuator_outputs: no motor commands")
    channels = _output_channels(parameters, order)
    limits = _output_limits(parameters, channels, pwm_limits)
    raw = _columns(outputs, "output", channels)
    u = np.clip((raw - limits[:, 0]) / (limits[:, 1] - limits[:, 0]), 0.0, 1.0)
    return _microseconds(outputs["timestamp"], start), u, "actuator_outputs", factor, limits


def _rotor_geometry(parameters: Mapping[str, float]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """PX4's rotors in its own order, from ``CA_ROTORn_*``: positions ``(n, 3)``
    in body FLU (m) and quadcart's ``direction`` (``-sign(KM)``: PX4's positive
    ``KM`` is a counter-clockwise rotor, whose reaction torque on the body points
    down). Empty when the log has no control-allocation geometry."""
    count = int(_parameter(parameters, "CA_ROTOR_COUNT") or 0)
    positions = np.full((count, 3), math.nan)
    directions = np.full(count, math.nan)
    for j in range(count):
        frd = [_parameter(parameters, f"CA_ROTOR{j}_P{axis}") for axis in "XYZ"]
        km = _parameter(parameters, f"CA_ROTOR{j}_KM")
        if all(value is not None for value in frd):
            positions[j] = np.array(frd, dtype=np.float64) * _FRD_TO_FLU + 0.0  # no -0.0
        if km is not None and km != 0.0:
            directions[j] = -math.copysign(1.0, km)
    return positions, directions


def _match_motor_order(
    vehicle: _core.Vehicle, positions: NDArray[np.float64], directions: NDArray[np.float64]
) -> tuple[int, ...] | None:
    """The PX4 motor of each of ``vehicle``'s rotors, matching their bearings
    around the body z axis (best of all assignments); ``None`` without PX4
    geometry. Raises if a rotor has no PX4 rotor within 45° or spins the other way."""
    usable = np.isfinite(positions).all(axis=1) & (np.hypot(positions[:, 0], positions[:, 1]) > 0.0)
    if len(positions) < _ROTORS or not usable.all():
        return None
    bearing_px4 = np.arctan2(positions[:, 1], positions[:, 0])
    bearing_vehicle = np.array([math.atan2(r.position[1], r.position[0]) for r in vehicle.rotors])

    def gaps(order: tuple[int, ...]) -> NDArray[np.float64]:
        diff = bearing_px4[list(order)] - bearing_vehicle
        return np.asarray(np.abs(np.angle(np.exp(1j * diff))), dtype=np.float64)

    best = min(itertools.permutations(range(len(positions)), _ROTORS), key=lambda order: float(gaps(order).sum()))
    worst = int(np.argmax(gaps(best)))
    if gaps(best)[worst] > math.pi / 4:
        raise _core.QuadcartError(
            f"`motor_order`: the vehicle's rotor {worst} has no PX4 rotor (CA_ROTORn_PX/PY) within 45°; "
            "pass motor_order"
        )
    for i, j in enumerate(best):
        if math.isfinite(directions[j]) and directions[j] != vehicle.rotors[i].direction:
            raise _core.QuadcartError(
                f"`motor_order`: the vehicle's rotor {i} (direction {vehicle.rotors[i].direction:+.0f}) sits "
                f"where PX4's Motor{j + 1} turns the other way (CA_ROTOR{j}_KM); pass motor_order"
            )
    return best


def _hold(command_t: NDArray[np.int64], command: NDArray[np.float64], t: NDArray[np.int64]) -> NDArray[np.float64]:
    """Zero-order hold: for each ``t``, the row of the last command at or before
    it (``command_t`` sorted; the last of equal times wins); ``t`` must not
    precede the first command. Times in integer µs, so "at" is exact."""
    index = np.searchsorted(command_t, t, side="right") - 1
    return command[index]


def _slerp(sample_t: NDArray[np.float64], q: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Quaternions ``q`` (at sorted ``sample_t``) interpolated along the shorter
    arc at ``t``; NaN outside ``[sample_t[0], sample_t[-1]]``."""
    out = np.full((len(t), 4), math.nan)
    inside = (t >= sample_t[0]) & (t <= sample_t[-1])
    if len(sample_t) < 2:
        out[inside] = q[0]
        return out
    tt = t[inside]
    k = np.clip(np.searchsorted(sample_t, tt, side="right") - 1, 0, len(sample_t) - 2)
    q0, q1 = q[k], q[k + 1]
    span = sample_t[k + 1] - sample_t[k]
    a = np.where(span > 0.0, (tt - sample_t[k]) / np.where(span > 0.0, span, 1.0), 0.0)[:, None]
    dot = np.sum(q0 * q1, axis=1, keepdims=True)
    q1 = np.where(dot < 0.0, -q1, q1)
    dot = np.abs(dot)
    angle = np.arccos(np.clip(dot, -1.0, 1.0))
    small = angle < 1e-6
    sin = np.where(small, 1.0, np.sin(angle))
    w0 = np.where(small, 1.0 - a, np.sin((1.0 - a) * angle) / sin)
    w1 = np.where(small, a, np.sin(a * angle) / sin)
    blend = w0 * q0 + w1 * q1
    out[inside] = blend / np.linalg.norm(blend, axis=1, keepdims=True)
    return out


def _attitude_flu_enu(q_ned_frd: NDArray[np.float64]) -> NDArray[np.float64]:
    """PX4's body FRD -> NED quaternions as quadcart's body FLU -> ENU, with a
    non-negative scalar part: ``q_ENU_NED ⊗ q ⊗ q_FRD_FLU``."""
    q = _core.quat_multiply(_core.quat_multiply(_Q_ENU_NED, q_ned_frd), _Q_FRD_FLU)
    q = np.asarray(q, dtype=np.float64).reshape(-1, 4)
    return np.where(q[:, :1] < 0.0, -q, q)


# ---- public API ------------------------------------------------------------------


def load_ulog(
    path: str | os.PathLike[str],
    *,
    source: _Source = "auto",
    motor_order: Sequence[int] | None = None,
    pwm_limits: tuple[float, float] | None = None,
    command_delay: float = 0.0,
) -> Px4Log:
    """Reads a PX4 flight log (ULog) as a quadcart recording on the IMU clock.

    Parameters
    ----------
    path
        The ``.ulg`` file.
    source
        Where the motor commands come from: ``"actuator_motors"`` (PX4 1.13 and
        later), ``"actuator_outputs"`` (the output signal, mapped through the
        output limits), or ``"auto"``: ``actuator_motors`` when the log has it.
    motor_order
        For each of quadcart's four rotors, the PX4 motor that drives it
        (0-based: 0 is PX4's ``Motor1``). The default, :data:`PX4_QUAD_X`
        ``(2, 0, 3, 1)``, orders PX4's quadrotor X as front left, front right,
        rear right, rear left, the rotor order of ``Vehicle.prometheus()``.
        The returned ``rotor_position``/``rotor_direction`` show what it picked.
    pwm_limits
        ``(min, max)``: the ``actuator_outputs`` values of zero and full signal
        for every motor, overriding the log's parameters (e.g. for DShot or
        UAVCAN outputs). By default ``PWM_MAIN_MINn``/``PWM_MAIN_MAXn`` of each
        motor's channel, else ``PWM_MAIN_MIN``/``PWM_MAIN_MAX``, else 1000/2000.
    command_delay
        Seconds added to the command timestamps before they are held (rounded
        to PX4's clock tick, 1 µs), e.g. one IMU period to attribute a command
        to the interval after the gyro sample it was computed from (see Notes).

    Returns
    -------
    Px4Log
        ``t`` (N,)
            IMU sample times, s from the log start (the ULog header's
            timestamp), strictly increasing.
        ``gyro`` (N, 3), ``accel`` (N, 3)
            Body rates (rad/s) and specific force (m/s²) in body FLU.
        ``u_in`` (N, 4)
            Motor commands in ``[0, 1]``, quadcart's rotor order; row ``k`` is
            the last command at or before ``t[k]`` (held over
            ``(t[k-1], t[k]]``).
        ``attitude`` (N, 4)
            ``vehicle_attitude`` as Hamilton ``[w, x, y, z]`` body FLU to world
            ENU (x east, y north, z up), interpolated along the shorter arc;
            NaN before its first or after its last sample.
        ``rate_hz``, ``command_rate_hz``
            Median sample rate of the IMU and of the logged commands.
        ``command_t`` (M,), ``command`` (M, 4)
            The logged commands that were held (times include
            ``command_delay``), normalised and in quadcart's order.
        ``source``
            ``"actuator_motors"`` or ``"actuator_outputs"``.
        ``motor_order``
            The PX4 motor of each quadcart rotor.
        ``rotor_position`` (4, 3), ``rotor_direction`` (4,)
            The log's ``CA_ROTORn_P*`` in body FLU (m) and quadcart's
            ``direction`` from the sign of ``CA_ROTORn_KM``, per quadcart
            rotor; NaN where the log lacks them.
        ``thrust_model_factor``
            ``THR_MDL_FAC`` (0 if absent), inverted for ``actuator_motors``.
        ``output_limits`` (4, 2) or None
            The ``(min, max)`` used per motor for ``actuator_outputs``.
        ``start_timestamp_us``, ``path``
            The log's start on PX4's clock (µs) and the file read.

    Raises
    ------
    ImportError
        ``pyulog`` is not installed.
    FileNotFoundError
        ``path`` does not exist.
    quadcart.QuadcartError
        The file is not ULog, lacks ``sensor_combined`` or motor commands, or
        an argument is invalid.

    Notes
    -----
    IMU samples before the first command are dropped (nothing was held over
    them); samples with a repeated timestamp keep the first. PX4 publishes a
    command after the gyro sample it was computed from, so "at or before"
    holds it from the next interval on. In a lockstep simulation both carry
    the same timestamp, and the command is attributed one IMU period early;
    ``command_delay`` shifts it. Logs usually record commands far below the
    controller's rate (10 Hz in the reference log), so the hold is a coarse
    picture of what the motors received: see ``command_rate_hz``.

    Examples
    --------
    >>> log = quadcart.px4.load_ulog("px4_sitl.ulg")        # doctest: +SKIP
    >>> log["t"].shape, log["u_in"].shape, log["source"]    # doctest: +SKIP
    ((7783,), (7783, 4), 'actuator_motors')
    """
    if not math.isfinite(command_delay):
        raise _core.QuadcartError(f"`command_delay`: must be finite, got {command_delay}")
    order = _check_motor_order(motor_order)
    ulog = _open(path)
    return _load(ulog, os.fspath(path), source, order, pwm_limits, command_delay)


def _load(
    ulog: Any,
    path: str,
    source: _Source,
    order: tuple[int, ...],
    pwm_limits: tuple[float, float] | None,
    command_delay: float,
) -> Px4Log:
    """:func:`load_ulog` on a parsed log."""
    start = int(ulog.start_timestamp)
    imu = _dataset(ulog, "sensor_combined")
    if imu is None:
        raise _core.QuadcartError(f"`path`: {path} has no sensor_combined samples (IMU)")
    t_all = _microseconds(imu["timestamp"], start)
    rows = np.argsort(t_all, kind="stable")
    _, first = np.unique(t_all[rows], return_index=True)
    rows = rows[first]

    command_us, command, used, factor, limits = _commands(ulog, source, order, pwm_limits)
    sort = np.argsort(command_us, kind="stable")
    command_us, command = command_us[sort] + np.int64(round(command_delay * 1e6)), command[sort]
    rows = rows[t_all[rows] >= command_us[0]]
    if len(rows) < 2:
        raise _core.QuadcartError(f"`path`: {path} has fewer than 2 IMU samples after the first motor command")

    t_us = t_all[rows]
    t = _seconds(t_us)
    command_t = _seconds(command_us)
    gyro = _columns(imu, "gyro_rad", range(3))[rows] * _FRD_TO_FLU
    accel = _columns(imu, "accelerometer_m_s2", range(3))[rows] * _FRD_TO_FLU

    attitude_data = _dataset(ulog, "vehicle_attitude")
    if attitude_data is None:
        attitude = np.full((len(t), 4), math.nan)
    else:
        attitude_t = _seconds(_microseconds(attitude_data["timestamp"], start))
        q = _columns(attitude_data, "q", range(4))
        keep = np.flatnonzero(np.isfinite(q).all(axis=1) & (np.linalg.norm(q, axis=1) > 0.0))
        keep = keep[np.argsort(attitude_t[keep], kind="stable")]
        if len(keep) == 0:
            attitude = np.full((len(t), 4), math.nan)
        else:
            attitude = _slerp(attitude_t[keep], _attitude_flu_enu(q[keep]), t)

    positions, directions = _rotor_geometry(ulog.initial_parameters)
    rotor_position = np.full((_ROTORS, 3), math.nan)
    rotor_direction = np.full(_ROTORS, math.nan)
    for i, j in enumerate(order):
        if j < len(positions):
            rotor_position[i], rotor_direction[i] = positions[j], directions[j]

    return {
        "t": t,
        "gyro": gyro,
        "accel": accel,
        "u_in": _hold(command_us, command, t_us),
        "attitude": attitude,
        "rate_hz": _median_rate(t),
        "command_t": command_t,
        "command": command,
        "command_rate_hz": _median_rate(command_t),
        "source": used,
        "motor_order": order,
        "rotor_position": rotor_position,
        "rotor_direction": rotor_direction,
        "thrust_model_factor": factor,
        "output_limits": limits,
        "start_timestamp_us": start,
        "path": path,
    }


def _median_rate(t: NDArray[np.float64]) -> float:
    """``1 / median(diff(t))``, NaN with fewer than two distinct times."""
    steps = np.diff(t)
    steps = steps[steps > 0.0]
    return float(1.0 / np.median(steps)) if len(steps) else math.nan


def airborne_window(
    log: Px4Log, *, min_command: float = 0.25, hover_fraction: float = 0.95
) -> tuple[float, float]:
    """When the vehicle flew, from the motor commands alone (no land detector).

    First the longest stretch in which the mean of ``u_in``'s four columns is
    at least ``min_command`` (the motors are driven); its median mean command
    is taken as the hover command. The vehicle is airborne from the first to
    the last sample of that stretch at which the mean command reaches
    ``hover_fraction`` of the hover command: on the ground the command ramps
    up to hover before lift-off and falls after touchdown, while in flight it
    may dip below hover (descents) without ending the window.

    Parameters
    ----------
    log
        A recording from :func:`load_ulog`.
    min_command
        In ``(0, 1)``: above ground idle, below hover. Hover takes about
        0.3-0.6 on most multirotors, idle on the ground less than 0.15.
    hover_fraction
        In ``(0, 1]``.

    Returns
    -------
    tuple of float
        ``(t_start, t_end)``, s from the log start: two IMU sample times.

    Raises
    ------
    quadcart.QuadcartError
        A threshold is out of range or ``min_command`` is never reached.

    Notes
    -----
    On the reference log (hover at 0.48) this gives 18.41 to 26.40 s; the
    vehicle leaves the ground at about 18.65 s (the specific force rises above
    g) and is down by about 26.2 s (it stays at g while the commands fall).
    """
    if not 0.0 < min_command < 1.0:
        raise _core.QuadcartError(f"`min_command`: must be in (0, 1), got {min_command}")
    if not 0.0 < hover_fraction <= 1.0:
        raise _core.QuadcartError(f"`hover_fraction`: must be in (0, 1], got {hover_fraction}")
    mean = log["u_in"].mean(axis=1)
    above = np.concatenate([[False], mean >= min_command, [False]])
    edges = np.flatnonzero(np.diff(above.astype(np.int8)))
    if len(edges) == 0:
        raise _core.QuadcartError(
            f"`min_command`: the mean motor command never reaches {min_command} in {log['path']}"
        )
    starts, ends = edges[0::2], edges[1::2]
    longest = int(np.argmax(ends - starts))
    stretch = mean[starts[longest] : ends[longest]]
    flying = np.flatnonzero(stretch >= hover_fraction * float(np.median(stretch))) + starts[longest]
    t = log["t"]
    return float(t[flying[0]]), float(t[flying[-1]])


def identify(
    path: str | os.PathLike[str],
    vehicle: _core.Vehicle,
    *,
    window: tuple[float, float] | Literal["airborne"] | None = "airborne",
    min_command: float = 0.25,
    hover_fraction: float = 0.95,
    source: _Source = "auto",
    motor_order: Sequence[int] | None = None,
    pwm_limits: tuple[float, float] | None = None,
    command_delay: float = 0.0,
    commands: Literal["held", "issued"] = "held",
    cart_angle: float | None = None,
    motor_model: Literal["exact", "squared"] = "exact",
    cart_aware: bool = False,
    process_noise: _ProcessNoise | None = None,
    measurement_noise: _MeasurementNoise | None = None,
    initial_std: _ProcessNoise | None = None,
    initial: _InitialParameters | None = None,
) -> Px4Identification:
    """Identifies ``vehicle``'s parameters from a PX4 log with :func:`quadcart.identify`.

    Parameters
    ----------
    path
        The ``.ulg`` file, read by :func:`load_ulog`.
    vehicle
        The vehicle whose parameters are the filter's initial guesses and whose
        rotor geometry the commands are ordered for.
    window
        The part of the log to use: ``"airborne"`` (default) the longest
        stretch found by :func:`airborne_window`, ``(t_start, t_end)`` in s from
        the log start (inclusive), or ``None`` for all of it.
    min_command, hover_fraction
        The thresholds of ``"airborne"``.
    source, pwm_limits, command_delay
        As in :func:`load_ulog`.
    commands
        How :func:`quadcart.identify` reads the commands held onto the IMU
        samples: ``"held"`` (default) row ``k``, the last command at or before
        ``t[k]``, was held over ``(t[k-1], t[k]]``; ``"issued"`` it was issued at
        ``t[k]`` and held until ``t[k+1]`` (one sample later).
    motor_order
        As in :func:`load_ulog`; by default matched to ``vehicle``: each rotor
        takes the PX4 rotor (``CA_ROTORn_PX``/``PY``) at the closest bearing,
        which must turn the same way (``CA_ROTORn_KM``). Without that geometry
        in the log, :data:`PX4_QUAD_X`.
    cart_angle
        The cart's angle (rad) for every sample, if ``vehicle`` has a cart and
        ``cart_aware`` is set; PX4 does not log it.
    motor_model, cart_aware, process_noise, measurement_noise, initial_std, initial
        Passed to :func:`quadcart.identify`.

    Returns
    -------
    Px4Identification
        :func:`quadcart.identify`'s result (``names``, per-sample
        ``parameters`` and ``std`` (N, P), ``omega`` (N, 3), ``nis`` (N,),
        ``final`` ``{name: (value, std)}``, ``downweighted``) and ``t`` (N,), the
        times of its rows, ``window``, the ``(t_start, t_end)`` used,
        ``source`` and ``motor_order``.

    Raises
    ------
    ImportError, FileNotFoundError, quadcart.QuadcartError
        As :func:`load_ulog`, and for an empty window.
    quadcart.EstimatorError
        From the filter.

    Examples
    --------
    >>> result = quadcart.px4.identify("px4_sitl.ulg", quadcart.Vehicle.prometheus())  # doctest: +SKIP
    >>> result["window"], result["final"]["max_thrust_over_mass"]                      # doctest: +SKIP
    ((18.408, 26.404), (10.69..., 0.0299...))
    """
    if not math.isfinite(command_delay):
        raise _core.QuadcartError(f"`command_delay`: must be finite, got {command_delay}")
    name = os.fspath(path)
    ulog = _open(name)
    if motor_order is None:
        matched = _match_motor_order(vehicle, *_rotor_geometry(ulog.initial_parameters))
        order = PX4_QUAD_X if matched is None else matched
    else:
        order = _check_motor_order(motor_order)
    log = _load(ulog, name, source, order, pwm_limits, command_delay)

    t = log["t"]
    if window == "airborne":
        t_start, t_end = airborne_window(log, min_command=min_command, hover_fraction=hover_fraction)
    elif window is None:
        t_start, t_end = float(t[0]), float(t[-1])
    elif isinstance(window, str) or len(window) != 2:
        raise _core.QuadcartError(f'`window`: expected "airborne", None or (t_start, t_end), got {window!r}')
    else:
        t_start, t_end = float(window[0]), float(window[1])
    rows = (t >= t_start) & (t <= t_end)
    if np.count_nonzero(rows) < 2:
        raise _core.QuadcartError(
            f"`window`: ({t_start}, {t_end}) s holds fewer than 2 IMU samples of {name} "
            f"(which spans {t[0]:.3f} to {t[-1]:.3f} s)"
        )
    angles = None if cart_angle is None else np.full(np.count_nonzero(rows), float(cart_angle))
    result = _core.identify(
        t[rows],
        log["gyro"][rows],
        log["accel"][rows],
        log["u_in"][rows],
        vehicle,
        commands=commands,
        cart_angle=angles,
        motor_model=motor_model,
        cart_aware=cart_aware,
        process_noise=process_noise,
        measurement_noise=measurement_noise,
        initial_std=initial_std,
        initial=initial,
    )
    return {
        "names": result["names"],
        "parameters": result["parameters"],
        "std": result["std"],
        "omega": result["omega"],
        "nis": result["nis"],
        "final": result["final"],
        "downweighted": result["downweighted"],
        "t": t[rows],
        "window": (t_start, t_end),
        "source": log["source"],
        "motor_order": order,
    }
