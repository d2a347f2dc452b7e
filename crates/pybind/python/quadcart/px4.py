"""PX4 flight logs (ULog): read, identify, report, and write synthetic ones.

A thin layer over the Rust crate ``quadcart-px4`` (through ``quadcart._core``):
the ULog reader, every PX4 parameter scheme and topic set, the airborne
window, what a log can identify, the identification, its checks and the
report are all Rust; this module gives them Python names, dicts and numpy
arrays. It needs no ULog package (pyulog is not used).

- :func:`load_ulog`: a log as a quadcart recording on the IMU clock (gyro and
  specific force in body FLU, motor commands in quadcart's rotor order,
  attitude body FLU to world ENU), with the geometry and parameters.
- :func:`airborne_window`: when the vehicle flew, from the commands alone.
- :func:`identify`: what the log supports, estimated with the EKF of
  :func:`quadcart.identify` (the same ``filter=`` settings, the same
  :class:`quadcart.Identification` result); the rest flagged and held at its
  guess; every estimate checked for plausibility and compared with PX4's own
  figures. The vehicle is optional (``vehicle=``): by default it is built from
  the log's rotor geometry.
- :func:`report`: the same as text (what ``quadcart identify flight.ulg``
  prints) and as a figure (:func:`quadcart.plot.identification`).
- :func:`write_ulog`: a ULog file from numpy arrays, for tests and for
  flights simulated by quadcart.

``docs/px4.md`` describes the conversions, the parameter schemes and the
identifiability rules.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal, TypedDict, Union, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._core import Px4Error
from ._checks import _array, _is_integer, _is_real, _is_sequence, _times, _type_name

from ._deprecation import renamed
from ._identification import _DEPRECATED_FILTER_KEYWORDS, Identification, _merged_filter

if TYPE_CHECKING:
    from typing_extensions import Unpack

    from ._identification import FilterConfig, _DeprecatedFilterKeywords, _InitialParameters

    _Source = Literal[
        "auto", "actuator_motors", "actuator_outputs", "actuator_controls_0", "vehicle_thrust_setpoint"
    ]
    _Frame = Literal["x", "h", "+"]
    _Window = Union[tuple[float, float], Literal["airborne"], None]

# The values of the Literal types of the arguments, for the checks at run time.
_SOURCES = ("auto", "actuator_motors", "actuator_outputs", "actuator_controls_0", "vehicle_thrust_setpoint")
_COMMANDS = ("held", "issued")

__all__ = [
    "PX4_QUAD_X",
    "Px4Assessment",
    "Px4Figures",
    "Px4Log",
    "Px4Report",
    "airborne_window",
    "identify",
    "load_ulog",
    "report",
    "write_ulog",
]

PX4_QUAD_X: tuple[int, int, int, int] = (2, 0, 3, 1)
"""Default ``motor_order`` of :func:`load_ulog`: PX4's quadrotor X numbering
(``Motor1`` front right, ``Motor2`` rear left, ``Motor3`` front left,
``Motor4`` rear right, 0-based here) into quadcart's order front left, front
right, rear right, rear left (that of ``Vehicle.prometheus()``)."""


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
    geometry_source: str
    px4_version: str | None
    parameters: dict[str, float]


class Px4Figures(TypedDict):
    """PX4's own figures over the window (see :func:`identify`)."""

    hover_thrust: float | None
    max_thrust_over_mass: float | None
    esc_rpm_correlation: list[float] | None
    esc_matches: bool | None


class Px4Assessment(TypedDict):
    """What the log supports, measured before the filter ran (see :func:`identify`)."""

    imu_rate_hz: float
    command_rate_hz: float
    time_constant: float
    commands_resolve: bool
    excitation: NDArray[np.float64]
    excitation_noise: NDArray[np.float64]
    airborne: float


class Px4Report(TypedDict):
    """:func:`report`'s text, result and figure."""

    text: str
    result: Identification
    figure: Any  # matplotlib.figure.Figure, or None without matplotlib


# ---- input checking ----------------------------------------------------------------------
#
# What pyo3 would refuse with a TypeError, and what the Rust side would accept
# (True as 1, a NaN PWM limit), is refused here first with a QuadcartError
# that names the argument (the helpers of quadcart.plot, and these). A
# message shows the type of what was passed, never its repr.


def _path(name: str, value: object) -> str:
    """A file name: a ``str``, ``bytes`` or ``os.PathLike``."""
    try:
        return os.fsdecode(cast(Any, value))
    except TypeError:
        raise Px4Error(f"`{name}`: expected a file name (str or os.PathLike), got {_type_name(value)}") from None


def _choice(name: str, value: object, allowed: tuple[str | None, ...]) -> Any:
    """``value`` if it is one of ``allowed`` (the strings of a Literal type, perhaps None)."""
    if (value is None and None in allowed) or (isinstance(value, str) and value in allowed):
        return value
    listed = ", ".join("None" if option is None else f'"{option}"' for option in allowed)
    got = f'"{value[:40]}"' if isinstance(value, str) else _type_name(value)
    raise Px4Error(f"`{name}`: expected one of {listed}, got {got}")


def _flag(name: str, value: object) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise Px4Error(f"`{name}`: expected True or False, got {_type_name(value)}")
    return bool(value)


def _positive(name: str, value: object, unit: str) -> float | None:
    """None, or a finite positive number."""
    if value is None:
        return None
    if not _is_real(value):
        raise Px4Error(f"`{name}`: expected a number ({unit}) or None, got {_type_name(value)}")
    number = float(cast(float, value))
    if not (math.isfinite(number) and number > 0.0):
        raise Px4Error(f"`{name}`: must be finite and positive, got {number:.6g}")
    return number


def _pair(name: str, value: object, what: str) -> tuple[float, float]:
    """Two finite numbers ``what`` (a tuple, list or array of two)."""
    if not _is_sequence(value) or len(cast(Sequence[Any], value)) != 2:
        raise Px4Error(f"`{name}`: expected {what}, got {_type_name(value)}")
    for entry in cast(Sequence[Any], value):
        if not _is_real(entry):
            raise Px4Error(f"`{name}`: expected {what} (numbers), got a {_type_name(entry)}")
    first, second = (float(entry) for entry in cast(Sequence[Any], value))
    if not (math.isfinite(first) and math.isfinite(second)):
        raise Px4Error(f"`{name}`: {what} must be finite, got ({first:.6g}, {second:.6g})")
    return first, second


def _window(window: object) -> _Window:
    """``"airborne"``, None or ``(t_start, t_end)`` with t_start < t_end."""
    if window is None or (isinstance(window, str) and window == "airborne"):
        return cast("_Window", window)
    what = '"airborne", None or (t_start, t_end)'
    if isinstance(window, str):
        raise Px4Error(f'`window`: expected {what}, got "{window[:40]}"')
    start, end = _pair("window", window, what)
    if not start < end:
        raise Px4Error(f"`window`: t_start must be before t_end, got ({start:.6g}, {end:.6g})")
    return start, end


def _motor_order(value: object) -> list[int] | None:
    """None, or four PX4 motor indices (which and how many: the Rust side checks)."""
    if value is None:
        return None
    expected = "4 PX4 motor indices (0 = Motor1)"
    if not _is_sequence(value):
        raise Px4Error(f"`motor_order`: expected {expected}, got {_type_name(value)}")
    order = list(cast(Sequence[Any], value))
    if len(order) != 4 or not all(_is_integer(entry) for entry in order):
        raise Px4Error(f"`motor_order`: expected {expected}, got {len(order)} of {_element_types(order)}")
    return [int(entry) for entry in order]


def _element_types(values: list[Any]) -> str:
    return ", ".join(sorted({_type_name(value) for value in values})) or "nothing"


def _mapping(name: str, value: object, kinds: tuple[type, ...], entries: str) -> dict[str, Any] | None:
    """None, or ``{str: value}`` whose every value is one of ``kinds`` (described by
    ``entries``), never a bool, and finite if a number."""
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise Px4Error(f"`{name}`: expected a mapping of name → {entries}, got {_type_name(value)}")
    for key, entry in value.items():
        if not isinstance(key, str):
            raise Px4Error(f"`{name}`: names must be strings, got {_type_name(key)}")
        if isinstance(entry, bool) or not isinstance(entry, kinds):
            raise Px4Error(f"`{name}`: {key}: expected {entries}, got {_type_name(entry)}")
        if _is_real(entry) and not math.isfinite(number := float(cast(float, entry))):
            raise Px4Error(f"`{name}`: {key}: must be finite, got {number:.6g}")
    return dict(value)


def _load_options(options: dict[str, Any]) -> dict[str, Any]:
    """The checked arguments that :func:`load_ulog` and :func:`identify` share (those given)."""
    options = dict(options)
    if "source" in options:
        options["source"] = _choice("source", options["source"], _SOURCES)
    # PX4's own spellings ("X", "quad x", "plus") are the Rust reader's to accept.
    if options.get("frame") is not None and not isinstance(options["frame"], str):
        raise Px4Error(f"`frame`: expected a string or None, got {_type_name(options['frame'])}")
    if "motor_order" in options:
        options["motor_order"] = _motor_order(options["motor_order"])
    if options.get("pwm_limits") is not None:
        options["pwm_limits"] = _pair("pwm_limits", options["pwm_limits"], "(min, max) output values")
    return options


def load_ulog(
    path: str | os.PathLike[str],
    *,
    source: _Source = "auto",
    motor_order: Sequence[int] | None = None,
    pwm_limits: tuple[float, float] | None = None,
    command_delay: float = 0.0,
    frame: _Frame | None = None,
) -> Px4Log:
    """Reads a PX4 flight log (ULog) as a quadcart recording on the IMU clock.

    Parameters
    ----------
    path
        The ``.ulg`` file.
    source
        Where the motor commands come from: ``"actuator_motors"`` (PX4 1.13
        and later: normalised thrust, ``THR_MDL_FAC`` inverted),
        ``"actuator_outputs"`` (the output signal of whichever instance
        carries the motors, mapped through the output limits),
        ``"actuator_controls_0"`` (PX4 up to 1.12) or
        ``"vehicle_thrust_setpoint"`` (with ``vehicle_torque_setpoint``):
        torque and thrust through the standard mixer, an approximation used
        only when a log has no per-motor commands. ``"auto"``: the first of
        these the log has.
    motor_order
        For each of quadcart's four rotors, the PX4 motor that drives it
        (0-based: 0 is PX4's ``Motor1``). The default, :data:`PX4_QUAD_X`
        ``(2, 0, 3, 1)``, orders PX4's quadrotor X as front left, front right,
        rear right, rear left, the rotor order of ``Vehicle.prometheus()``.
        ``rotor_position``/``rotor_direction`` show what it picked.
    pwm_limits
        ``(min, max)``: the ``actuator_outputs`` values of zero and full
        signal for every motor, overriding the log's parameters. By default,
        per motor channel: ``<group>_MINn``/``<group>_MAXn`` of the output
        group whose ``<group>_FUNCn`` assigns the motors (``PWM_MAIN``,
        ``PWM_AUX``, ``HIL_ACT``, ...; PX4 1.13+), unless absent or -1, then
        ``<group>_MIN``/``<group>_MAX``, then ``PWM_MIN``/``PWM_MAX`` (PX4
        1.11/1.12), then the driver's default (1000/2000 µs for PWM).
    command_delay
        Seconds added to the command timestamps before they are held (rounded
        to 1 µs), e.g. one IMU period to attribute a command to the interval
        after the gyro sample it was computed from (see Notes).
    frame
        ``"x"``, ``"h"`` or ``"+"``: assume PX4's standard quadrotor layout
        instead of the log's geometry (``CA_ROTOR*``, else the airframe of
        ``SYS_AUTOSTART``).

    Returns
    -------
    Px4Log
        ``t`` (N,)
            IMU (``sensor_combined``) sample times, s from the log start (the
            ULog header's timestamp), strictly increasing.
        ``gyro`` (N, 3), ``accel`` (N, 3)
            Body rates (rad/s) and specific force (m/s²) in body FLU.
        ``u_in`` (N, 4)
            Motor signals in ``[0, 1]``, quadcart's rotor order; row ``k`` is
            the last command at or before ``t[k]`` (held over
            ``(t[k-1], t[k]]``).
        ``attitude`` (N, 4)
            ``vehicle_attitude`` as Hamilton ``[w, x, y, z]`` body FLU to world
            ENU, slerped onto ``t``; NaN outside its samples.
        ``rate_hz``, ``command_rate_hz``
            Median sample rate of the IMU and of the logged commands.
        ``command_t`` (M,), ``command`` (M, 4)
            The logged commands that were held (times include
            ``command_delay``), normalised and in quadcart's order.
        ``source``
            The topic used, as ``source`` spells it.
        ``motor_order``
            The PX4 motor of each quadcart rotor.
        ``rotor_position`` (4, 3), ``rotor_direction`` (4,)
            The rotor geometry in body FLU (m) and quadcart's ``direction``
            (``-sign(CA_ROTORn_KM)``), per quadcart rotor.
        ``geometry_source``
            Where the geometry came from: ``CA_ROTOR*``, or a standard layout
            (of ``SYS_AUTOSTART``) with an assumed arm length.
        ``thrust_model_factor``
            ``THR_MDL_FAC`` (0 if absent).
        ``output_limits`` (4, 2) or None
            The ``(min, max)`` used per rotor for ``actuator_outputs``.
        ``start_timestamp_us``, ``path``
            The log's start on PX4's clock (µs) and the file read.
        ``px4_version``
            The PX4 release that wrote the log (``"1.15.0-dev"``), or None.
        ``parameters``
            Every parameter as logging started, ``{name: value}``.

    Raises
    ------
    FileNotFoundError, OSError
        ``path`` cannot be opened (with its ``errno``).
    quadcart.Px4Error
        The file is not ULog, lacks ``sensor_combined``, motor commands or a
        rotor geometry, a parameter is unusable, or an argument is invalid
        (the message names it). A subclass of :class:`quadcart.QuadcartError`.

    Notes
    -----
    IMU samples before the first command are dropped (nothing was held over
    them); samples with a repeated timestamp keep the first. PX4 publishes a
    command after the gyro sample it was computed from, so "at or before"
    holds it from the next interval on; in a lockstep simulation both carry
    the same timestamp, and ``command_delay`` shifts it. Logs usually record
    commands far below the controller's rate (10 Hz in the reference logs),
    so the hold is a coarse picture of what the motors received: see
    ``command_rate_hz`` and :func:`identify`.

    Examples
    --------
    >>> log = quadcart.px4.load_ulog("px4_sitl.ulg")        # doctest: +SKIP
    >>> log["t"].shape, log["u_in"].shape, log["source"]    # doctest: +SKIP
    ((7783,), (7783, 4), 'actuator_motors')
    """
    options = _load_options(
        {"source": source, "motor_order": motor_order, "pwm_limits": pwm_limits, "frame": frame}
    )
    if options["motor_order"] is None:
        options["motor_order"] = PX4_QUAD_X
    log: Px4Log = _core._px4_load_ulog(_path("path", path), command_delay=command_delay, **options)
    return log


def airborne_window(log: Px4Log, *, min_command: float = 0.25, hover_fraction: float = 0.95) -> tuple[float, float]:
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
        A recording from :func:`load_ulog` (its ``t``, ``u_in`` and, for
        messages, ``path`` are read).
    min_command
        In ``(0, 1)``: above ground idle, below hover.
    hover_fraction
        In ``(0, 1]``.

    Returns
    -------
    tuple of float
        ``(t_start, t_end)``, s from the log start: two IMU sample times.

    Raises
    ------
    quadcart.Px4Error
        ``log`` is not a dict with ``t`` (finite, strictly increasing) and
        ``u_in`` (N, 4) (finite), a threshold is out of range or
        ``min_command`` is never reached.
    """
    if not isinstance(log, Mapping) or "t" not in log or "u_in" not in log:
        missing = "" if not isinstance(log, Mapping) else f" without {'t' if 't' not in log else 'u_in'}"
        raise Px4Error(
            f"`log`: expected the dict returned by quadcart.px4.load_ulog (with t and u_in), "
            f"got {_type_name(log)}{missing}"
        )
    t = _times("log['t']", log["t"])
    u_in = _array("log['u_in']", log["u_in"], (len(t), 4), finite=True)
    path = log.get("path")
    return _core._px4_airborne_window(
        t, u_in, path if isinstance(path, str) else "the log", min_command=min_command, hover_fraction=hover_fraction
    )


def identify(
    path: str | os.PathLike[str],
    *positional: _core.Vehicle | None,
    vehicle: _core.Vehicle | None = None,
    window: _Window = "airborne",
    min_command: float = 0.25,
    hover_fraction: float = 0.95,
    source: _Source = "auto",
    motor_order: Sequence[int] | None = None,
    pwm_limits: tuple[float, float] | None = None,
    command_delay: float = 0.0,
    commands: Literal["held", "issued"] = "held",
    cart_angle: float | None = None,
    mass: float | None = None,
    time_constant: float | None = None,
    frame: _Frame | None = None,
    estimate_all: bool = False,
    filter: FilterConfig | None = None,
    initial: _InitialParameters | None = None,
    **deprecated: Unpack[_DeprecatedFilterKeywords],
) -> Identification:
    """Identifies what a PX4 log supports, and says what it does not.

    1. The log is read (:func:`load_ulog`) and the window selected.
    2. The vehicle whose parameters are the guesses: ``vehicle``, its rotors
       matched to PX4's by bearing, or (``None``) one built from the log's
       rotor geometry (``CA_ROTOR*``, or the standard layout of
       ``SYS_AUTOSTART``) with ``max_thrust_over_mass`` from the hover
       balance, the ``mass`` and ``time_constant`` guesses and inertia from
       typical radii of gyration.
    3. What the log can support is measured (``assessment``): the command
       rate against the IMU's and the motor time constant, the excitation of
       each axis against the gyro noise, whether the rotor positions are the
       log's own, the time in the air. Whatever it cannot support is not
       estimated (``frozen``): it keeps its guess and its prior σ, and
       ``reasons`` says why. ``max_thrust_over_mass`` needs only 2 s in the
       air: the hover balance is unbiased at any command rate.
    4. The EKF of :func:`quadcart.identify` runs over the window.
    5. Every final estimate is checked for physical plausibility, and set
       beside PX4's ``hover_thrust_estimate`` and ``esc_status`` RPM.

    Parameters
    ----------
    path
        The ``.ulg`` file.
    vehicle
        The vehicle whose parameters are the guesses and whose rotor order
        the commands follow (``motor_order`` matched to it); ``None`` builds
        one from the log (in PX4's motor order). Keyword-only, unlike
        :func:`quadcart.identify`, where the vehicle comes first: here it is
        optional, and ``path`` is what every call names. Passing it second,
        ``identify(path, vehicle)``, is deprecated (a :class:`FutureWarning`;
        removed in 0.2).
    window
        ``"airborne"`` (default, :func:`airborne_window` with
        ``min_command`` and ``hover_fraction``), ``(t_start, t_end)`` s from
        the log start (inclusive, finite, ``t_start < t_end``), or ``None``
        for the whole log.
    source, pwm_limits, command_delay, frame
        As in :func:`load_ulog`.
    motor_order
        As in :func:`load_ulog`; by default matched to ``vehicle`` (each rotor
        takes the PX4 rotor at the closest bearing, which must spin the same
        way), or PX4's own order for a vehicle built from the log.
    commands
        How the held commands are timed for the filter: ``"held"`` row ``k``
        held over ``(t[k-1], t[k]]``, ``"issued"`` from ``t[k]`` to ``t[k+1]``.
    cart_angle
        The cart's angle (rad), held for every sample (PX4 logs no cart).
    mass, time_constant
        Guesses (kg, s; finite and positive) for a vehicle built from the log
        (default 1.5 kg and 0.04 s); only ratios are identified, so the mass
        sets nothing else. Ignored when ``vehicle`` is given.
    estimate_all
        Estimate every parameter whatever the assessment says (for studies of
        the filter; ``identifiable`` still says what the log supports).
    filter
        The filter's settings (:class:`quadcart.FilterConfig`), as for
        :func:`quadcart.identify`. Its ``imu_position`` (3,) in body FLU, m, is
        by default PX4's ``EKF2_IMU_POS_X/Y/Z`` from the log (turned from
        FRD), else the origin; its ``frozen`` names parameters to hold at
        their guesses besides those the log cannot support. Its keys as
        keywords (``process_noise=...``) are deprecated (a
        :class:`FutureWarning`; removed in 0.2).
    initial
        As in :func:`quadcart.identify`: amends the guesses of the vehicle
        (built from the log or given).

    Returns
    -------
    quadcart.Identification
        :func:`quadcart.identify`'s attributes (``names``, per-sample
        ``parameters`` and ``std`` (N, P), ``omega`` (N, 3), ``nis`` (N,),
        ``final`` ``{name: (value, std)}``, ``downweighted``, ``bounded``,
        ``warm_up``), the samples used (``t`` (N,), ``gyro`` (N, 3)),
        ``window`` ``(t_start, t_end)``, ``source`` and ``motor_order``, and:

        ``identifiable``, ``reasons``
            Per parameter: whether the log supports it, and why (not).
        ``frozen``
            The parameters held at their guesses.
        ``plausible``, ``plausibility``
            Per parameter: whether the final value is physically possible,
            and the rule (or why it fails).
        ``hover_balance``
            ``mean(accel_z) / mean(Σu²)`` over the window, m/s²: thrust per
            rotor over mass, as ``max_thrust_over_mass``.
        ``px4``
            ``hover_thrust`` (PX4's ``hover_thrust_estimate``, median over the
            window) and its ``max_thrust_over_mass`` ``g / (4 x²)`` with ``x``
            the signal of that thrust through ``THR_MDL_FAC``;
            ``esc_rpm_correlation`` (per PX4 motor, command against
            ``esc_status`` RPM) and ``esc_matches``. None where not logged.
        ``assessment``
            ``imu_rate_hz``, ``command_rate_hz``, ``time_constant`` (the
            guess the rules used), ``commands_resolve``, ``excitation`` and
            ``excitation_noise`` (3,) rad/s² (RMS angular acceleration per
            axis and its gyro-noise level), ``airborne`` (s).
        ``vehicle``, ``guess``
            The :class:`quadcart.Vehicle` used and its parameters.
        ``geometry_source``, ``px4_version``
            As in :func:`load_ulog`.

    Raises
    ------
    FileNotFoundError, OSError, quadcart.Px4Error
        As :func:`load_ulog`, for an empty window and for bad arguments.
    quadcart.EstimatorError
        From the filter.

    Examples
    --------
    >>> result = quadcart.px4.identify("flight.ulg")                    # doctest: +SKIP
    >>> result.final["max_thrust_over_mass"], result.identifiable        # doctest: +SKIP
    """
    result, _ = _identify(
        "px4.identify",
        path,
        positional,
        vehicle=vehicle,
        window=window,
        min_command=min_command,
        hover_fraction=hover_fraction,
        source=source,
        motor_order=motor_order,
        pwm_limits=pwm_limits,
        command_delay=command_delay,
        commands=commands,
        cart_angle=cart_angle,
        mass=mass,
        time_constant=time_constant,
        frame=frame,
        estimate_all=estimate_all,
        filter=filter,
        initial=initial,
        **deprecated,
    )
    return result


def _identify(
    function: str, path: str | os.PathLike[str], positional: tuple[Any, ...], **options: Any
) -> tuple[Identification, str]:
    """The result and the report text of one identification (by ``function``), the
    arguments checked. The warnings of deprecated spellings point at the caller of
    ``function``."""
    if positional:
        if len(positional) > 1:
            raise TypeError(f"{function}() takes 1 positional argument (path) but {1 + len(positional)} were given")
        if options.get("vehicle") is not None:
            raise TypeError(f"{function}() got multiple values for argument 'vehicle'")
        renamed(f"{function}(path, vehicle)", f"{function}(path, vehicle=vehicle)", stacklevel=4)
        options["vehicle"] = positional[0]
    vehicle = options.get("vehicle")
    if vehicle is not None and not isinstance(vehicle, _core.Vehicle):
        raise Px4Error(f"`vehicle`: expected a quadcart.Vehicle or None, got {_type_name(vehicle)}")
    deprecated = {key: options.pop(key) for key in list(options) if key in _DEPRECATED_FILTER_KEYWORDS}
    options["filter"] = _merged_filter(function, options.get("filter"), deprecated, 5, Px4Error)
    options = _load_options(options)
    options["window"] = _window(options.get("window", "airborne"))
    if "commands" in options:
        options["commands"] = _choice("commands", options["commands"], _COMMANDS)
    for name, unit in (("mass", "kg"), ("time_constant", "s")):
        if name in options:
            options[name] = _positive(name, options[name], unit)
    if "estimate_all" in options:
        options["estimate_all"] = _flag("estimate_all", options["estimate_all"])
    result, text = _core._px4_identify(_path("path", path), **options)
    return Identification(**result), text


def report(
    path: str | os.PathLike[str], *positional: _core.Vehicle | None, **options: Any
) -> Px4Report:
    """:func:`identify`, as a report a person reads.

    Takes the arguments of :func:`identify`. ``print(report(path).text)``
    shows what ``quadcart identify flight.ulg`` prints: the PX4 version and
    hardware, the vehicle (rotors, where the geometry came from,
    ``SYS_AUTOSTART``), the command source and the topics with their rates,
    the airborne window, the excitation, every parameter's estimate with σ,
    whether it is identifiable and plausible, why (not), and PX4's own
    figures beside them (the hover balance, ``hover_thrust_estimate``,
    ``esc_status`` RPM).

    Returns
    -------
    Px4Report
        ``text`` (str), ``result`` (:func:`identify`'s
        :class:`quadcart.Identification`) and ``figure``:
        :func:`quadcart.plot.identification` of the result, or None when
        matplotlib is not installed.

    Raises
    ------
    As :func:`identify`.
    """
    result, text = _identify("px4.report", path, positional, **options)
    from . import plot

    try:
        figure = plot.identification(result)
    except ImportError:
        figure = None
    return {"text": text, "result": result, "figure": figure}


def write_ulog(
    path: str | os.PathLike[str],
    topics: Sequence[tuple[str, int, Mapping[str, ArrayLike]]],
    *,
    parameters: Mapping[str, int | float] | None = None,
    info: Mapping[str, str | int] | None = None,
    start_timestamp_us: int = 0,
) -> None:
    """Writes a ULog file: topics from numpy arrays, parameters and info.

    For logs whose every value is known beforehand (tests), and for flights
    simulated by quadcart, to open in PX4's tools (Flight Review,
    PlotJuggler, pyulog) or read back with :func:`load_ulog`.

    Parameters
    ----------
    path
        The file to write (replaced if it exists).
    topics
        One ``(name, multi_id, fields)`` per topic instance, e.g.
        ``("actuator_outputs", 1, {"timestamp": t_us, "output": pwm})``.
        ``fields`` maps each field name to its samples: ``"timestamp"``
        (required, 1-D, an integer dtype: µs on PX4's boot clock, written
        as ``uint64_t``), and any others with the same number of rows. A 1-D
        ``(N,)`` array is a scalar field; a 2-D ``(N, k)`` array is the array
        field ``name[k]``, which readers show as ``name[0]`` ... ``name[k-1]``.
        The dtype sets the ULog type: ``float64`` is ``double``, the other
        floats ``float`` (PX4 logs ``float``: pass ``float32`` arrays to
        reproduce its formats), each integer dtype its own (``int8`` is
        ``int8_t``, ..., ``uint64`` is ``uint64_t``), ``bool`` is ``bool``.
        Lists are converted with ``numpy.asarray``. Integer values beyond
        2^53 are refused (they would not be written exactly). Instances of
        one topic must have the same fields. Nested types (PX4's
        ``esc_status.esc[8]``) cannot be written.
    parameters
        ``{name: value}`` as logging started: a Python ``int`` (or numpy
        integer) is an ``int32_t`` parameter, a ``float`` a ``float`` one
        (float32, as PX4 stores them).
    info
        ``{key: value}`` info messages: a ``str`` is ``char[len]``, an
        ``int`` ``uint32_t`` (e.g. ``"ver_sw_release": 0x010F00FF`` is PX4
        1.15.0, which :func:`load_ulog` reports as ``px4_version``).
    start_timestamp_us
        The header's timestamp: when logging started, µs since boot; the
        times of :func:`load_ulog` count from it.

    Raises
    ------
    quadcart.Px4Error
        A name that is not an identifier, a field without a ULog type or of
        the wrong length, a value that does not fit its type, a missing
        ``"timestamp"``, an instance added twice, ``topics`` not a list of
        ``(str, int, dict)``, ``parameters`` or ``info`` not a mapping of
        names to the types above (booleans refused, parameters finite); the
        message names it.
    OSError
        The file cannot be written.

    Examples
    --------
    >>> t = np.arange(0, 1_000_000, 4000, dtype=np.uint64)         # doctest: +SKIP
    >>> quadcart.px4.write_ulog("imu.ulg", [("sensor_combined", 0, {   # doctest: +SKIP
    ...     "timestamp": t,
    ...     "gyro_rad": np.zeros((len(t), 3), np.float32),
    ...     "accelerometer_m_s2": np.tile(np.float32([0, 0, -9.81]), (len(t), 1)),
    ... })], parameters={"SYS_AUTOSTART": 4001, "THR_MDL_FAC": 0.3})
    """
    if not _is_sequence(topics):
        raise Px4Error(
            f"`topics`: expected a list of (name, multi_id, {{field: array}}), got {_type_name(topics)}"
        )
    for n, topic in enumerate(topics):
        if not (
            isinstance(topic, (tuple, list))
            and len(topic) == 3
            and isinstance(topic[0], str)
            and _is_integer(topic[1])
            and isinstance(topic[2], Mapping)
        ):
            raise Px4Error(
                f"`topics`: entry {n}: expected (name, multi_id, {{field: array}}) with a str name and an int "
                f"multi_id, got {_type_name(topic)}"
                + (f" of {_element_types(list(topic))}" if isinstance(topic, (tuple, list)) else "")
            )
    _core._px4_write_ulog(
        _path("path", path),
        list(topics),
        parameters=_mapping(
            "parameters", parameters, (int, float, np.integer, np.floating), "an int or a float"
        ),
        info=_mapping("info", info, (str, int, np.integer), "a str or an int"),
        start_timestamp_us=start_timestamp_us,
    )


if not TYPE_CHECKING:

    def __getattr__(name: str) -> Any:
        """``Px4Identification``, the TypedDict of quadcart 0.1: deprecated, :class:`quadcart.Identification`."""
        if name == "Px4Identification":
            renamed("quadcart.px4.Px4Identification", "quadcart.Identification", stacklevel=3)
            return Identification
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
