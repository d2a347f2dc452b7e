"""Identification from Python: the one filter configuration and the one result type.

- :class:`FilterConfig`: the ``filter=`` dict that :class:`quadcart.ParameterEkf`,
  :func:`quadcart.identify` and :func:`quadcart.px4.identify` take, in the
  schema of the scenario file's ``[estimator]`` table (quadcart-estimator's
  ``EkfConfig``).
- :class:`Identification`: what :func:`quadcart.identify` and
  :func:`quadcart.px4.identify` return and :func:`quadcart.plot.identification`
  draws (:meth:`Identification.from_flight` makes one of a closed-loop flight).
- :func:`identify`: :func:`quadcart.identify`.

The keywords that spelled the filter's settings one by one before
(``process_noise=``, ``frozen=``, ...) are merged into ``filter`` by
:func:`_merged_filter` for one release, with a :class:`FutureWarning`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal, TypedDict, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._checks import _type_name
from ._core import EstimatorError, QuadcartError, Vehicle
from ._deprecation import renamed

if TYPE_CHECKING:
    from typing_extensions import Unpack

    from .px4 import Px4Assessment, Px4Figures

__all__ = ["FilterConfig", "Identification", "identify"]


class _ProcessNoise(TypedDict, total=False):
    omega: float
    motor: float
    max_thrust_over_mass: float
    max_thrust_over_inertia: float
    max_torque_over_izz: float
    cog_offset: float
    motor_time_constant: float


class _MeasurementNoise(TypedDict, total=False):
    gyro_std: float
    accel_std: float


class _Gating(TypedDict, total=False):
    nis_threshold: float


class _WarmStart(TypedDict, total=False):
    duration: float
    settle: float
    span: float
    inflation: float
    relative_floor: float
    offset_floor: float


class _Bounds(TypedDict, total=False):
    factor: float
    min_time_constant: float
    max_time_constant: float


class _InitialParameters(TypedDict, total=False):
    max_thrust_over_mass: float
    max_thrust_over_ixx: float
    max_thrust_over_iyy: float
    max_torque_over_izz: float
    cog_offset_x: float
    cog_offset_y: float
    motor_time_constant: float
    max_thrust_over_izz: float


class FilterConfig(TypedDict, total=False):
    """The identification EKF's settings (``filter=``), every key optional.

    The schema of the scenario file's ``[estimator]`` table (``docs/estimator.md``):
    ``motor_model`` ``"exact"`` or ``"squared"``; ``cart_aware`` (the cart
    angle is an input); the tables ``process_noise``, ``measurement_noise``,
    ``initial_std`` (the same keys as ``process_noise``), ``gating``
    (``nis_threshold``), ``warm_start`` and ``bounds``; ``frozen``, names from
    :data:`quadcart.PARAMETER_NAMES` held at their guesses; ``imu_position``
    ``[x, y, z]`` m in the body frame; ``lever_arm`` ``"full"``,
    ``"centripetal"`` or ``"none"``; ``covariance_floor``, ``gyroscopic`` and
    ``full_check_interval``. An unknown key, a value of the wrong type or out
    of range raises :class:`quadcart.EstimatorError` (``quadcart.Px4Error``
    from :func:`quadcart.px4.identify`) naming it as ``filter.<key>``, also in
    its ``.field``.
    """

    motor_model: Literal["exact", "squared"]
    cart_aware: bool
    process_noise: _ProcessNoise
    measurement_noise: _MeasurementNoise
    initial_std: _ProcessNoise
    gating: _Gating
    warm_start: _WarmStart
    bounds: _Bounds
    frozen: Union[list[str], tuple[str, ...]]
    covariance_floor: float
    gyroscopic: bool
    imu_position: Union[Sequence[float], NDArray[np.float64]]
    lever_arm: Literal["full", "centripetal", "none"]
    full_check_interval: int


class _DeprecatedFilterKeywords(TypedDict, total=False):
    """The keywords that spelled parts of :class:`FilterConfig` before 0.1: deprecated."""

    motor_model: Literal["exact", "squared"]
    cart_aware: bool
    process_noise: _ProcessNoise | None
    measurement_noise: _MeasurementNoise | None
    initial_std: _ProcessNoise | None
    warm_start: _WarmStart | None
    imu_position: ArrayLike | None
    lever_arm: Literal["full", "centripetal", "none"]
    frozen: Union[list[str], tuple[str, ...], None]


_DEPRECATED_FILTER_KEYWORDS = tuple(_DeprecatedFilterKeywords.__annotations__)


def _merged_filter(
    function: str,
    filter: object,
    deprecated: Mapping[str, object],
    stacklevel: int,
    error: type[QuadcartError] = QuadcartError,
) -> object:
    """``filter`` with the deprecated keywords of ``function`` merged in, each warned
    about through :func:`quadcart._deprecation.renamed` (``stacklevel`` as there);
    a setting given both ways is an ``error`` naming both."""
    unknown = [key for key in deprecated if key not in _DEPRECATED_FILTER_KEYWORDS]
    if unknown:
        raise TypeError(f"{function}() got an unexpected keyword argument '{unknown[0]}'")
    if not deprecated:
        return filter
    if filter is None:
        merged: dict[str, object] = {}
    elif isinstance(filter, Mapping):
        merged = dict(filter)
    else:
        problem = error(f"`filter`: expected a dict, got {_type_name(filter)}")
        problem.field = "filter"
        raise problem
    for key, value in deprecated.items():
        if key in merged:
            problem = error(
                f'`filter["{key}"]` and `{key}=`: the same setting given twice; '
                f'give it once, as filter={{"{key}": ...}}'
            )
            problem.field = f"filter.{key}"
            raise problem
        renamed(f"{function}({key}=...)", f'{function}(filter={{"{key}": ...}})', stacklevel=stacklevel)
        if value is not None:  # the old keywords' None was the default
            merged[key] = value
    return merged


_Array = NDArray[np.float64]


@dataclasses.dataclass(frozen=True, eq=False, repr=False)
class Identification:
    """An identification: what :func:`quadcart.identify` and
    :func:`quadcart.px4.identify` return and :func:`quadcart.plot.identification` draws.

    Every identification has the per-sample estimates and the final ones;
    one of a PX4 log (:func:`quadcart.px4.identify`) also what the log
    supported, the plausibility checks and PX4's own figures (``None`` for
    the others). :meth:`from_flight` makes one of a closed-loop
    :class:`quadcart.FlightResult`.

    ``result["final"]`` (the dicts of quadcart 0.1) still works until 0.2,
    with a :class:`FutureWarning`: use ``result.final``.
    """

    names: list[str]
    """The estimated parameters, the columns of ``parameters`` and ``std``
    (:data:`quadcart.PARAMETER_NAMES` order)."""
    t: _Array
    """Sample times (N,), s."""
    parameters: _Array
    """Estimates (N, P) after each sample, physical units."""
    std: _Array
    """Their first-order standard deviations (N, P)."""
    omega: _Array
    """Estimated body rates (N, 3), rad/s (the true ones for a flight, see ``omega_source``)."""
    nis: _Array
    """Normalised innovation squared (N,)."""
    final: dict[str, tuple[float, float]]
    """``{name: (value, std)}`` after the last sample."""
    frozen: list[str]
    """The parameters held at their guesses (not estimated), :data:`quadcart.PARAMETER_NAMES` order."""
    downweighted: int | None = None
    """Updates downweighted for a large innovation (None for a flight)."""
    bounded: int | None = None
    """Times a physical bound acted (None for a flight)."""
    warm_up: int | None = None
    """Samples of the warm start (None for a flight)."""
    gyro: _Array | None = None
    """The measured body rates (N, 3), rad/s, identified from."""
    vehicle: Vehicle | None = None
    """The vehicle whose parameters were the guesses."""
    omega_source: Literal["estimate", "truth"] = "estimate"
    """``"truth"`` when ``omega`` are the true body rates (a flight records no rate estimate)."""
    truth: dict[str, float] | None = None
    """The true parameter values, where known (a flight's ``summary``)."""
    # ---- PX4 logs (quadcart.px4.identify); None otherwise ----
    window: tuple[float, float] | None = None
    """PX4: ``(t_start, t_end)`` s from the log start."""
    source: str | None = None
    """PX4: the topic of the motor commands."""
    motor_order: tuple[int, ...] | None = None
    """PX4: the PX4 motor of each quadcart rotor."""
    identifiable: dict[str, bool] | None = None
    """PX4: per parameter, whether the log supports it."""
    reasons: dict[str, str] | None = None
    """PX4: per parameter, why (not)."""
    plausible: dict[str, bool] | None = None
    """PX4: per parameter, whether the final value is physically possible."""
    plausibility: dict[str, str] | None = None
    """PX4: per parameter, the rule (or why it fails)."""
    hover_balance: float | None = None
    """PX4: ``mean(accel_z) / mean(Σu²)`` over the window, m/s²."""
    px4: Px4Figures | None = None
    """PX4: PX4's own figures (:class:`quadcart.px4.Px4Figures`)."""
    assessment: Px4Assessment | None = None
    """PX4: what the log supports (:class:`quadcart.px4.Px4Assessment`)."""
    guess: dict[str, float] | None = None
    """PX4: the guesses, the vehicle's parameters."""
    geometry_source: str | None = None
    """PX4: where the rotor geometry came from."""
    px4_version: str | None = None
    """PX4: the PX4 release that wrote the log."""

    def __repr__(self) -> str:
        final = ", ".join(f"{name}={value:.6g}±{std:.2g}" for name, (value, std) in self.final.items())
        return f"Identification({len(self.t)} samples, {final})"

    @classmethod
    def from_flight(cls, flight: _core.FlightResult) -> Identification:
        """The estimator's run in a closed-loop flight (:func:`quadcart.simulate`):
        ``omega`` are the true body rates (``omega_source="truth"``, the flight
        records no rate estimate), ``gyro`` the IMU's, ``truth`` the summary's."""
        wanted = ("t", "imu_gyro", "omega", "estimate", "estimate_std", "nis", "parameter_names", "summary")
        missing = [attr for attr in wanted if not hasattr(flight, attr)]
        if missing:
            raise QuadcartError(
                f"`flight`: expected a quadcart.FlightResult (with {', '.join(wanted)}), "
                f"got {_type_name(flight)} without {', '.join(missing)}"
            )
        names = flight.parameter_names
        if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
            raise QuadcartError("`flight`: the flight has no estimator (no parameter_names)")
        estimate = np.asarray(flight.estimate, dtype=np.float64)
        std = np.asarray(flight.estimate_std, dtype=np.float64)
        final = (
            {name: (float(estimate[-1, j]), float(std[-1, j])) for j, name in enumerate(names)}
            if estimate.ndim == 2 and std.shape == estimate.shape and len(estimate) and estimate.shape[1] == len(names)
            else {}
        )
        return cls(
            names=list(names),
            t=flight.t,
            parameters=flight.estimate,
            std=flight.estimate_std,
            omega=flight.omega,
            nis=flight.nis,
            final=final,
            frozen=[],
            gyro=flight.imu_gyro,
            omega_source="truth",
            truth=_summary_truths(flight.summary),
        )

    # ---- the dicts of quadcart 0.1, for one release ----

    def __getitem__(self, key: str) -> Any:
        """``result[key]``: deprecated, ``result.<key>``."""
        renamed(f'result["{key}"]', f"result.{key}")
        if not isinstance(key, str) or key not in self._keys():
            raise KeyError(key)
        return getattr(self, key)

    def __contains__(self, key: object) -> bool:
        """``key in result``: deprecated, ``result.<key> is not None``."""
        renamed(f'"{key}" in result', f"result.{key} is not None")
        return isinstance(key, str) and key in self._keys()

    def keys(self) -> list[str]:
        """The keys of the dict this was: deprecated, use the attributes."""
        renamed("result.keys()", "the attributes of quadcart.Identification")
        return self._keys()

    def get(self, key: str, default: Any = None) -> Any:
        """``result.get(key)``: deprecated, ``result.<key>``."""
        renamed(f'result.get("{key}")', f"result.{key}")
        return getattr(self, key) if isinstance(key, str) and key in self._keys() else default

    def _keys(self) -> list[str]:
        """The fields this result has (the PX4 ones only for a PX4 log)."""
        px4 = self.identifiable is not None
        return [
            f.name
            for f in dataclasses.fields(self)
            if f.name not in ("omega_source", "truth") and (px4 or getattr(self, f.name) is not None)
        ]


def _summary_truths(summary: object) -> dict[str, float]:
    """A flight's truths: ``summary["parameters"][name]["truth"]`` (None is NaN, unknown)."""
    if not isinstance(summary, Mapping):
        raise QuadcartError(f"`result`: its summary must be a mapping, got {_type_name(summary)}")
    parameters = summary.get("parameters", {})
    if not isinstance(parameters, Mapping) or not all(isinstance(e, Mapping) for e in parameters.values()):
        raise QuadcartError("`result`: its summary['parameters'] must map each parameter name to a mapping")
    truths: dict[str, float] = {}
    for name, entry in parameters.items():
        value = entry.get("truth")
        if value is None:
            truths[str(name)] = float("nan")
        elif isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool):
            truths[str(name)] = float(value)
        else:
            raise QuadcartError(f"`result`: {name}: expected a number or None, got {_type_name(value)}")
    return truths


def identify(
    vehicle: Vehicle,
    t: ArrayLike,
    gyro: ArrayLike,
    accel: ArrayLike,
    u_in: ArrayLike,
    *,
    commands: Literal["held", "issued"] = "held",
    cart_angle: ArrayLike | None = None,
    cart_rate: ArrayLike | None = None,
    cart_acceleration: ArrayLike | None = None,
    filter: FilterConfig | None = None,
    initial: _InitialParameters | None = None,
    **deprecated: Unpack[_DeprecatedFilterKeywords],
) -> Identification:
    """Runs :class:`quadcart.ParameterEkf` over a recording.

    Parameters
    ----------
    vehicle
        The vehicle whose parameters are the guesses.
    t, gyro, accel, u_in
        ``t`` (N,) s, ``gyro`` (N, 3) rad/s, ``accel`` (N, 3) or (N,) body z
        m/s², ``u_in`` (N, 4): with ``commands="held"`` row k was held over
        ``(t[k-1], t[k]]``, with ``"issued"`` it was issued at ``t[k]`` and
        held until ``t[k+1]``.
    cart_angle, cart_rate, cart_acceleration
        The cart (N,) rad, rad/s, rad/s²; the rate and acceleration are the
        derivatives of the angle when not given. All three need
        ``filter={"cart_aware": True}`` (without it the vehicle is taken as
        rigid and giving them is an error).
    filter
        The filter's settings (:class:`quadcart.FilterConfig`), e.g.
        ``{"frozen": ["motor_time_constant"], "lever_arm": "none"}``.
    initial
        Guesses replacing the vehicle's, ``{name: value}``.
    **deprecated
        ``motor_model``, ``cart_aware``, ``process_noise``,
        ``measurement_noise``, ``initial_std``, ``warm_start``,
        ``imu_position``, ``lever_arm``, ``frozen``: the keys of ``filter``,
        deprecated as keywords (a :class:`FutureWarning`; removed in 0.2).
        The order ``identify(t, gyro, accel, u_in, vehicle)`` is deprecated too.

    Returns
    -------
    Identification
        Per-sample ``parameters`` and ``std`` (N, P) in the order of
        ``names``, ``omega`` (N, 3), ``nis`` (N,), ``final``, ``frozen`` and the
        counts ``downweighted``, ``bounded``, ``warm_up``; ``t``, ``gyro`` and
        ``vehicle`` as given.

    Raises
    ------
    quadcart.EstimatorError
        An invalid argument or setting (named in the message and ``.field``),
        or the filter diverged.
    """
    if not isinstance(vehicle, Vehicle) and isinstance(u_in, Vehicle):
        renamed("identify(t, gyro, accel, u_in, vehicle)", "identify(vehicle, t, gyro, accel, u_in)")
        vehicle, t, gyro, accel, u_in = u_in, vehicle, t, gyro, accel
    config = _merged_filter("identify", filter, deprecated, 4, EstimatorError)
    result = _core._identify(
        vehicle,
        t,
        gyro,
        accel,
        u_in,
        commands=commands,
        cart_angle=cart_angle,
        cart_rate=cart_rate,
        cart_acceleration=cart_acceleration,
        filter=config,
        initial=initial,
    )
    return Identification(vehicle=vehicle, **result)
