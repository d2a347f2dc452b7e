"""Type stubs of the extension module ``quadcart._core`` (hand-written, checked by stubtest).

Conventions: Hamilton quaternions, scalar first ``[w, x, y, z]``, body to world;
world z up; SI units; radians.
"""

import os
from collections.abc import Callable, Mapping, Sequence
from typing import Any, ClassVar, Literal, TypedDict, final

import numpy as np
from numpy.typing import ArrayLike, NDArray
from typing_extensions import Unpack

from ._identification import FilterConfig, _DeprecatedFilterKeywords, _InitialParameters

from ._results import Extreme, MassProperties, RotorExtreme

__all__ = [
    "PARAMETER_NAMES",
    "Campaign",
    "Cart",
    "ControlError",
    "Controller",
    "EstimatorError",
    "FlightResult",
    "InfeasibleWarning",
    "LogError",
    "PlanError",
    "Px4Error",
    "QuadcartError",
    "ParameterEkf",
    "Rotor",
    "Scenario",
    "SimError",
    "Trajectory",
    "Vehicle",
    "__version__",
    "_campaign_from_json",
    "_describe_sweep",
    "_px4_airborne_window",
    "_identify",
    "_px4_identify",
    "_px4_load_ulog",
    "_px4_write_ulog",
    "euler_to_quat",
    "hover_command",
    "plan",
    "quat_multiply",
    "quat_to_euler",
    "quat_to_rotation_matrix",
    "read_log",
    "simulate",
    "simulate_open_loop",
]

__version__: str

class QuadcartError(ValueError):
    """Base class of every quadcart error; the message names the offending argument or field.

    A file that cannot be read or written raises the ``OSError`` subclass of its
    ``errno`` instead (``FileNotFoundError`` for a missing file), with ``path``."""

    field: str | None
    """The argument or field the message names (``"body.mass"``), if any."""
    path: str | None
    """The file the error is about, if any."""
    segments: list[int] | None
    """The trajectory segments (from 0) a plan failed on, if any."""

class EstimatorError(QuadcartError):
    """The estimator rejected an input or setting, or its covariance diverged."""

class PlanError(QuadcartError):
    """A trajectory could not be planned: invalid request, infeasible corridors or an inaccurate solve."""

class ControlError(QuadcartError):
    """The controller rejected its gains, model or inputs."""

class SimError(QuadcartError):
    """A scenario is invalid or a simulation failed; the message names the field."""

class Px4Error(QuadcartError):
    """A PX4 log (ULog) could not be read, lacks what was asked of it, or an
    argument is invalid; the message names the topic, parameter or argument."""

class LogError(QuadcartError):
    """An MCAP flight log is not a quadcart log, is damaged beyond its first
    chunk, or a message does not decode; ``path`` names the file."""

class InfeasibleWarning(UserWarning):
    """``simulate`` flies a plan the vehicle cannot fly (rotor thrust or body rate
    beyond its limits, as ``Trajectory.check_feasibility`` reports): the flight
    saturates. Turn it into an error with ``warnings.simplefilter("error", InfeasibleWarning)``."""

# ---- quaternion helpers --------------------------------------------------------

def quat_multiply(p: ArrayLike, q: ArrayLike) -> NDArray[np.float64]:
    """Hamilton product ``p ⊗ q`` row by row.

    ``p`` and ``q`` have shape ``(4,)`` or ``(N, 4)``; a single quaternion is
    broadcast against the rows of the other. Returns ``(N, 4)``, or ``(4,)``
    when both are single. Large components do not overflow unless the product
    itself exceeds the largest float, which raises ``QuadcartError``.
    """

def quat_to_rotation_matrix(q: ArrayLike) -> NDArray[np.float64]:
    """Body-to-world rotation matrices of ``q`` (``(4,)`` or ``(N, 4)``, normalised
    first, without overflow or underflow for any finite non-zero ``q``): ``(3, 3)``
    or ``(N, 3, 3)``, with ``v_world = R @ v_body``."""

def euler_to_quat(euler: ArrayLike) -> NDArray[np.float64]:
    """Quaternions ``(4,)`` or ``(N, 4)`` from ZYX Euler angles ``[roll, pitch, yaw]``
    (``(3,)`` or ``(N, 3)``, rad): ``q = q_z(yaw) ⊗ q_y(pitch) ⊗ q_x(roll)``."""

def quat_to_euler(q: ArrayLike) -> NDArray[np.float64]:
    """ZYX Euler angles ``[roll, pitch, yaw]`` (rad), ``(3,)`` or ``(N, 3)``, of
    quaternions ``(4,)`` or ``(N, 4)`` (normalised first)."""

# ---- vehicle ---------------------------------------------------------------------

@final
class Rotor:
    """One rotor: thrust ``max_thrust u²`` and reaction torque
    ``direction max_torque u²``, both along ``axis``; motor lag ``time_constant``."""

    @property
    def position(self) -> NDArray[np.float64]:
        """Hub position in the body frame, m, ``(3,)``."""
    @property
    def axis(self) -> NDArray[np.float64]:
        """Unit thrust direction in the body frame, ``(3,)``."""
    @property
    def direction(self) -> float:
        """``1.0`` or ``-1.0``: sign of the reaction torque along ``axis``."""
    @property
    def max_thrust(self) -> float:
        """Thrust at full speed, N."""
    @property
    def max_torque(self) -> float:
        """Reaction torque at full speed, N m."""
    @property
    def time_constant(self) -> float:
        """Motor time constant, s."""

@final
class Cart:
    """The cart on its ring; at angle ``γ`` its centre of mass is
    ``ring_centre + radius (cos γ a₁ + sin γ a₂)``, ``ring_axes = [a₁, a₂]``."""

    @property
    def mass(self) -> float:
        """Cart mass, kg."""
    @property
    def inertia(self) -> NDArray[np.float64]:
        """Inertia about the cart's own centre of mass at angle 0, kg m², ``(3, 3)``."""
    @property
    def ring_centre(self) -> NDArray[np.float64]:
        """Centre of the ring in the body frame, m, ``(3,)``."""
    @property
    def ring_axes(self) -> NDArray[np.float64]:
        """Orthonormal pair spanning the ring's plane, ``(2, 3)``."""
    @property
    def radius(self) -> float:
        """Ring radius, m."""
    def position(self, angle: float) -> NDArray[np.float64]:
        """Cart centre of mass at ``angle`` (rad), body frame, m, ``(3,)``."""

@final
class Vehicle:
    """A quadrotor with an optional cart on a ring, validated at construction; immutable."""

    __hash__: ClassVar[None]  # type: ignore[assignment]

    @staticmethod
    def prometheus() -> Vehicle:
        """The Prometheus preset (same values as ``examples/prometheus.toml``)."""
    @staticmethod
    def from_toml(path: str | os.PathLike[str]) -> Vehicle:
        """Loads and validates a vehicle TOML file (schema: ``docs/vehicle.md``)."""
    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> Vehicle:
        """Validates a vehicle given as a dict in the TOML schema:
        ``{"body": {...}, "rotor": [{...}, ...], "cart": {...}}``."""
    def to_dict(self) -> dict[str, Any]:
        """The vehicle as a dict in the TOML schema (arrays as nested lists)."""
    @property
    def mass(self) -> float:
        """Total mass, body plus cart, kg."""
    @property
    def centre_of_mass(self) -> NDArray[np.float64]:
        """Combined centre of mass with the cart at angle 0, body frame, m, ``(3,)``."""
    @property
    def inertia(self) -> NDArray[np.float64]:
        """Inertia about the combined centre of mass with the cart at angle 0, kg m², ``(3, 3)``."""
    @property
    def body_mass(self) -> float:
        """Mass of the body without the cart, kg."""
    @property
    def body_centre_of_mass(self) -> NDArray[np.float64]:
        """The body's own centre of mass, body frame, m, ``(3,)``."""
    @property
    def body_inertia(self) -> NDArray[np.float64]:
        """Inertia of the body alone about its own centre of mass, kg m², ``(3, 3)``."""
    @property
    def rotors(self) -> list[Rotor]:
        """The four rotors, in order."""
    @property
    def cart(self) -> Cart | None:
        """The cart, or ``None``."""
    def mass_properties(self, cart_angle: float = 0.0) -> MassProperties:
        """``MassProperties(mass, centre_of_mass, inertia)`` of the whole vehicle with the cart at
        ``cart_angle``: kg, ``(3,)`` body-frame m, ``(3, 3)`` kg m² about that centre of mass."""
    def __eq__(self, value: object, /) -> bool: ...

# ---- simulation ------------------------------------------------------------------

class _FixedCart(TypedDict):
    profile: Literal["fixed"]
    angle: float

class _ConstantRateCart(TypedDict):
    profile: Literal["constant_rate"]
    initial_angle: float
    rate: float

_SweepCart = TypedDict(
    "_SweepCart",
    {"profile": Literal["sweep"], "from": float, "to": float, "rate": float},
)

class _InitialState(TypedDict, total=False):
    position: ArrayLike
    velocity: ArrayLike
    attitude: ArrayLike
    omega: ArrayLike
    motor: ArrayLike

class _OpenLoopResult(TypedDict):
    t: NDArray[np.float64]
    position: NDArray[np.float64]
    com: NDArray[np.float64]
    velocity: NDArray[np.float64]
    attitude: NDArray[np.float64]
    omega: NDArray[np.float64]
    motor: NDArray[np.float64]
    cart_angle: NDArray[np.float64]
    saturated: NDArray[np.bool_]

def hover_command(vehicle: Vehicle, *, cart_angle: float = 0.0) -> NDArray[np.float64]:
    """Motor commands ``u_in`` ``(4,)`` in ``[0, 1]`` that hold ``vehicle`` still and
    level with the cart fixed at ``cart_angle`` (rad)."""

def simulate_open_loop(
    vehicle: Vehicle,
    u_in: ArrayLike,
    duration: float,
    *,
    dt: float = 0.001,
    initial_state: _InitialState | Mapping[str, ArrayLike] | None = None,
    cart: _FixedCart | _ConstantRateCart | _SweepCart | None = None,
    coupling: Literal["full", "quasi_static"] = "full",
) -> _OpenLoopResult:
    """Flies ``vehicle`` open loop for ``duration`` s in RK4 steps of ``dt`` s.

    ``u_in`` is ``(4,)`` (held) or ``(steps, 4)`` (one row per step), with
    ``steps = duration / dt`` a whole number. Returns ``N = steps + 1`` samples:
    ``t (N,)``, ``position (N, 3)`` (body-frame origin, world), ``com (N, 3)``
    (combined centre of mass, world), ``velocity (N, 3)``, ``attitude (N, 4)``,
    ``omega (N, 3)`` (body rates), ``motor (N, 4)``, ``cart_angle (N,)``, and
    ``saturated (steps, 4)`` (command of step k for rotor i was outside [0, 1]).

    ``initial_state`` may set ``position``, ``velocity``, ``attitude`` (normalised),
    ``omega`` and ``motor``; by default the vehicle starts at rest at the origin,
    level, with the motors at the hover command. ``cart`` is ``None`` (held at 0)
    or a profile dict. ``coupling="full"`` lets the cart's motion push the body
    (momentum is conserved); ``"quasi_static"`` is the thesis' model, where the
    cart only moves the centre of mass and changes the inertia.
    """

# ---- planner ---------------------------------------------------------------------

class _Violation(TypedDict):
    limit: str
    time: float
    value: float
    excess: float
    relative: float
    message: str

class _Feasibility(TypedDict):
    feasible: bool
    worst_violation: float
    worst: _Violation | None
    min_rotor_thrust: RotorExtreme
    max_rotor_thrust: RotorExtreme
    max_body_rate: Extreme
    rotor_thrust_min: NDArray[np.float64]
    rotor_thrust_max: NDArray[np.float64]
    violating_samples: int
    samples: int

@final
class Trajectory:
    """A planned trajectory: per segment and axis a polynomial in local seconds."""

    def sample(self, t: ArrayLike, *, derivative: int = 0) -> NDArray[np.float64]:
        """Derivative ``derivative`` (0..degree) of the position at times ``t`` (s):
        ``(N, 3)`` for an array of times, ``(3,)`` for a number."""
    def sample_yaw(self, t: ArrayLike, *, derivative: int = 0) -> NDArray[np.float64]:
        """Derivative ``derivative`` of yaw (rad/sʳ) at times ``t``: ``(N,)``; zeros without yaw."""
    @property
    def duration(self) -> float:
        """Total duration, s."""
    @property
    def durations(self) -> NDArray[np.float64]:
        """Segment durations ``(m,)``, s."""
    @property
    def start_times(self) -> NDArray[np.float64]:
        """Segment start times ``(m + 1,)``, s."""
    @property
    def waypoints(self) -> NDArray[np.float64]:
        """Waypoints ``(m + 1, 3)``, m."""
    @property
    def cost(self) -> float:
        """``Σ_axes ∫ ‖dᵏp/dtᵏ‖² dt`` (no ½)."""
    @property
    def degree(self) -> int:
        """Polynomial degree ``n``."""
    @property
    def derivative(self) -> int:
        """The minimised derivative ``k``."""
    @property
    def coefficients(self) -> NDArray[np.float64]:
        """``(m, 3, n + 1)``: ascending powers of local time in seconds."""
    @property
    def yaw_coefficients(self) -> NDArray[np.float64] | None:
        """``(m, d + 1)`` yaw coefficients (ascending, local seconds), or ``None``."""
    @property
    def corridor(self) -> NDArray[np.float64] | None:
        """Corridor widths ``(m,)`` (m, ``inf`` = none), or ``None``."""
    def max_corridor_violation(self, *, samples_per_segment: int = 1000) -> float:
        """How far the trajectory leaves its corridors on a dense grid, m (0 inside).

        ``samples_per_segment`` in ``2..=100000`` (``docs/limits.md``), else a
        ``PlanError``."""
    def check_feasibility(
        self,
        vehicle: Vehicle,
        *,
        cart: _FixedCart | _ConstantRateCart | _SweepCart | None = None,
        max_body_rate: float = 6.0,
        samples_per_segment: int = 100,
    ) -> _Feasibility:
        """Per-rotor thrust within ``[0, max_thrust]`` and ``|ω| <= max_body_rate``
        along the trajectory (as the path of the centre of mass), with the worst
        violation and when it happens. ``samples_per_segment`` in ``2..=100000``.
        The extremes are named tuples: ``min_rotor_thrust`` and ``max_rotor_thrust``
        ``RotorExtreme(value, t, rotor)`` (N, s, rotor index), ``max_body_rate``
        ``Extreme(value, t)`` (rad/s, s)."""

def plan(
    waypoints: ArrayLike,
    durations: ArrayLike | None = None,
    *,
    derivative: int = 4,
    degree: int = 7,
    start: ArrayLike | None = None,
    end: ArrayLike | None = None,
    corridor: float | ArrayLike | None = None,
    corridor_samples: int = 10,
    corridor_mode: Literal["sampled", "guaranteed"] = "sampled",
    yaw: ArrayLike | None = None,
    max_speed: float | None = None,
    max_acceleration: float | None = None,
    time_penalty: float | None = None,
) -> Trajectory:
    """Minimum-snap trajectory through ``waypoints`` ``(m + 1, 3)`` (thesis chapter 4).

    ``durations`` ``(m,)`` s, or ``None`` to allocate them from ``max_speed`` and
    ``max_acceleration`` (refined against ``time_penalty`` when given).
    ``start``/``end``: ``None`` (at rest) or ``(k - 1, 3)`` derivatives 1..k-1,
    NaN meaning free. ``corridor``: a width (m) for every segment or ``(m,)`` with
    ``inf`` for none. ``yaw``: ``(m + 1,)`` rad. Raises :class:`PlanError`.
    """

# ---- estimator -------------------------------------------------------------------

PARAMETER_NAMES: list[str]

@final
class ParameterEkf:
    """The online parameter-identification EKF (thesis 3.3): body rates, motor
    states, thrust and torque over mass and inertia, centre-of-mass offsets and
    the motor time constant, from gyro and body-z accelerometer samples.

    It starts with a warm start (an equation-error fit over the first seconds,
    ``filter["warm_start"]``): until :attr:`phase` is ``"tracking"`` the
    estimates are the guesses (the vehicle's, or ``initial``'s).

    ``filter``: the settings (:class:`quadcart.FilterConfig`), e.g.
    ``imu_position`` (3,) m, the accelerometer in the body frame;
    ``lever_arm`` ``"none"`` for an accelerometer at the centre of mass;
    ``frozen``, names from :data:`PARAMETER_NAMES` that are not estimated:
    each keeps its guess and exactly its initial standard deviation for the
    whole run (a Schmidt consider state, whose uncertainty still widens the
    others'), e.g. the motor time constant and the torque parameters from
    commands logged at 10 Hz. An invalid setting raises
    :class:`EstimatorError` naming it (``filter.frozen[0]``). The settings'
    keys as keywords (``process_noise=...``) are deprecated (a
    :class:`FutureWarning`; removed in 0.2)."""

    def __new__(
        cls,
        vehicle: Vehicle,
        *,
        filter: FilterConfig | None = None,
        initial: _InitialParameters | None = None,
        **deprecated: Unpack[_DeprecatedFilterKeywords],
    ) -> ParameterEkf: ...
    def update(
        self,
        gyro: ArrayLike,
        accel_z: float,
        u_in: ArrayLike,
        dt: float,
        cart_angle: float | None = None,
        cart_rate: float = 0.0,
        cart_acceleration: float = 0.0,
    ) -> bool:
        """Predict over the ``dt`` s that ended with ``u_in`` (4,) held, then correct
        with ``gyro`` (3,) rad/s and ``accel_z`` m/s², the cart at ``cart_angle`` rad
        moving at ``cart_rate`` rad/s and ``cart_acceleration`` rad/s²; False if the
        update was downweighted (its innovation exceeded the threshold)."""
    @property
    def phase(self) -> Literal["warm_up", "tracking"]:
        """``"warm_up"`` while the warm start collects data, then ``"tracking"``."""
    def estimate(self) -> dict[str, tuple[float, float]]:
        """``{name: (value, std)}`` in physical units."""
    @property
    def omega(self) -> NDArray[np.float64]:
        """Estimated body rates (3,), rad/s."""
    @property
    def covariance(self) -> NDArray[np.float64]:
        """State covariance (15, 15) in the filter's coordinates."""
    @property
    def nis(self) -> float | None:
        """Normalised innovation squared of the last update."""
    @property
    def innovation(self) -> NDArray[np.float64] | None:
        """Innovation (4,) of the last update."""
    @property
    def parameter_names(self) -> list[str]:
        """Names of the estimated parameters."""

_identify: Callable[..., dict[str, Any]]
"""The engine of :func:`quadcart.identify` (``_identify(vehicle, t, gyro, accel, u_in, *, commands,
cart_angle, cart_rate, cart_acceleration, filter, initial)``), whose signature that documents and
checks: the fields of its :class:`quadcart.Identification` as a dict."""

# ---- closed loop: controller, scenario, simulate --------------------------------

class _ControllerState(TypedDict, total=False):
    position: ArrayLike
    velocity: ArrayLike
    attitude: ArrayLike
    omega: ArrayLike

class _ReferencePosition(TypedDict):
    position: ArrayLike

class _Reference(_ReferencePosition, total=False):
    velocity: ArrayLike
    acceleration: ArrayLike
    jerk: ArrayLike
    snap: ArrayLike
    yaw: float
    yaw_rate: float
    yaw_acceleration: float

class _LastCommand(TypedDict):
    thrusts: NDArray[np.float64]
    wrench_desired: NDArray[np.float64]
    wrench: NDArray[np.float64]
    saturated: bool
    attitude_error: float
    position_error: NDArray[np.float64]

@final
class Controller:
    """The SE(3) geometric tracking controller with cart-aware, priority-saturating
    allocation (``docs/control.md``), stepped at ``rate`` Hz."""

    def __new__(
        cls,
        vehicle: Vehicle,
        *,
        gains: Mapping[str, Any] | None = None,
        cart_aware: bool = True,
        rate: float = 222.0,
        motor_lag_compensation: bool | None = None,
    ) -> Controller:
        """``gains`` in the scenario file's ``controller.gains`` schema; missing
        entries keep the defaults."""
    def command(
        self,
        state: _ControllerState,
        reference: _Reference,
        *,
        cart_angle: float = 0.0,
        cart_rate: float = 0.0,
        cart_acceleration: float = 0.0,
    ) -> NDArray[np.float64]:
        """One step: motor commands ``u_in`` ``(4,)`` in ``[0, 1]``. ``state``: the
        body-frame origin's ``position``, ``velocity``, ``attitude`` ``[w, x, y, z]``
        and body rates ``omega``; ``reference``: the centre of mass's flat outputs,
        ``position`` required, every other entry 0 when absent."""
    @property
    def last(self) -> _LastCommand | None:
        """What the last step decided, ``None`` before the first."""
    def reset(self) -> None:
        """Forgets the integrator and the lag-compensation memory."""

@final
class Scenario:
    """A simulation scenario in the schema of ``docs/scenario.md``."""

    @staticmethod
    def default() -> Scenario:
        """The embedded default mission (``quadcart scenario``)."""
    @staticmethod
    def from_toml(path: str | os.PathLike[str]) -> Scenario:
        """Reads a scenario TOML file."""
    @staticmethod
    def from_toml_str(text: str) -> Scenario:
        """Parses scenario TOML text."""
    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> Scenario:
        """A scenario from a dict in the file's schema."""
    def to_dict(self) -> dict[str, Any]:
        """The scenario as a dict in the file's schema."""
    def to_toml(self) -> str:
        """The scenario as TOML text."""

class _ParameterSummary(TypedDict):
    estimate: float
    std: float
    truth: float
    error_pct: float

class _Summary(TypedDict):
    tracking_rmse_m: float
    tracking_max_m: float
    attitude_error_max_deg: float
    corridor_violation_max_m: float
    saturation_s: float
    parameters: dict[str, _ParameterSummary]
    wall_s: float
    sim_s: float
    real_time_factor: float

@final
class FlightResult:
    """The recorded flight of :func:`simulate`, one row per controller step."""

    @property
    def t(self) -> NDArray[np.float64]:
        """Times ``(N,)``, s."""
    @property
    def position(self) -> NDArray[np.float64]:
        """Body-frame origin ``(N, 3)``, world, m."""
    @property
    def centre_of_mass(self) -> NDArray[np.float64]:
        """Combined centre of mass ``(N, 3)``, world, m."""
    @property
    def velocity(self) -> NDArray[np.float64]:
        """Body-frame origin velocity ``(N, 3)``, m/s."""
    @property
    def attitude(self) -> NDArray[np.float64]:
        """Attitude ``(N, 4)`` ``[w, x, y, z]``, body to world."""
    @property
    def omega(self) -> NDArray[np.float64]:
        """Body rates ``(N, 3)``, rad/s."""
    @property
    def motor(self) -> NDArray[np.float64]:
        """Motor states ``(N, 4)``."""
    @property
    def u_in(self) -> NDArray[np.float64]:
        """Motor commands ``(N, 4)`` in ``[0, 1]``."""
    @property
    def saturated(self) -> NDArray[np.bool_]:
        """Where the allocation saturated, ``(N,)`` bool (as ``simulate_open_loop``'s ``saturated``)."""
    @property
    def thrusts(self) -> NDArray[np.float64]:
        """Allocated rotor thrusts ``(N, 4)``, N."""
    @property
    def cart_angle(self) -> NDArray[np.float64]:
        """Cart angle ``(N,)``, rad."""
    @property
    def reference_position(self) -> NDArray[np.float64]:
        """Reference of the centre of mass ``(N, 3)``, m."""
    @property
    def reference_yaw(self) -> NDArray[np.float64]:
        """Reference yaw ``(N,)``, rad."""
    @property
    def tracking_error(self) -> NDArray[np.float64]:
        """Distance of the centre of mass from the reference ``(N,)``, m."""
    @property
    def attitude_error(self) -> NDArray[np.float64]:
        """Desired-to-actual attitude angle ``(N,)``, rad."""
    @property
    def imu_gyro(self) -> NDArray[np.float64]:
        """Gyro samples ``(N, 3)``, rad/s."""
    @property
    def imu_accel(self) -> NDArray[np.float64]:
        """Accelerometer samples ``(N, 3)``, m/s²."""
    @property
    def estimate(self) -> NDArray[np.float64]:
        """Parameter estimates ``(N, P)`` in the order of ``parameter_names``."""
    @property
    def estimate_std(self) -> NDArray[np.float64]:
        """Their standard deviations ``(N, P)``."""
    @property
    def nis(self) -> NDArray[np.float64]:
        """Normalised innovation squared ``(N,)`` (NaN before the first update)."""
    @property
    def parameter_names(self) -> list[str]:
        """Names of the estimated parameters."""
    @property
    def summary(self) -> _Summary:
        """Tracking, attitude, corridor, saturation, parameters and speed."""
    @property
    def scenario(self) -> dict[str, Any]:
        """The scenario that was flown, as a dict."""
    @property
    def trajectory(self) -> Trajectory:
        """The planned trajectory that was flown."""
    def __len__(self) -> int: ...

def simulate(
    scenario: Mapping[str, Any] | Scenario,
    *,
    log: str | os.PathLike[str] | None = None,
) -> FlightResult:
    """Flies ``scenario`` in closed loop (plan, physics, IMU, estimator,
    controller); with ``log``, also writes the MCAP flight log. The GIL is
    released during the run; Ctrl-C raises ``KeyboardInterrupt`` within
    milliseconds, with the log finished. A plan the vehicle cannot fly is
    flown after an :class:`InfeasibleWarning`. Raises :class:`SimError`."""

def read_log(path: str | os.PathLike[str]) -> dict[str, dict[str, NDArray[Any]]]:
    """Every topic of a quadcart MCAP log as arrays: ``{topic: {"t": (N,), field:
    (N,) or (N, k)}}``, float64, bool for flags (``saturated``); vectors ``(N, 3)``, quaternions ``(N, 4)`` ``[w, x, y, z]``,
    nested fields with dotted keys. A truncated log gives its intact prefix and a
    ``UserWarning``."""

# ---- Monte-Carlo campaigns (wrapped by quadcart.sweep) -------------------------

class _Uniform(TypedDict):
    uniform: Sequence[float | Sequence[float]]

class _Normal(TypedDict):
    normal: Sequence[float | Sequence[float]]

class _LogUniform(TypedDict):
    log_uniform: Sequence[float | Sequence[float]]

class _Choice(TypedDict):
    choice: Sequence[float | Sequence[float]]

_Perturbation = _Uniform | _Normal | _LogUniform | _Choice
"""A distribution: ``{"uniform": [low, high]}``, ``{"normal": [mean, std]}``,
``{"log_uniform": [low, high]}`` or ``{"choice": [a, b, ...]}``, each parameter a
number or one per element of a vector field."""

class _SweepSection(TypedDict, total=False):
    runs: int
    seed: int
    perturb: Mapping[str, _Perturbation]

@final
class Campaign:
    """A Monte-Carlo campaign (``docs/sweeps.md``): one scenario flown ``runs``
    times, each of its perturbed fields drawn for run ``i`` from ``(seed, i)``
    alone, so that any subset of the runs, flown anywhere in any order, gives
    the same rows. Pickles as its JSON (:meth:`to_json`)."""

    def __new__(
        cls,
        scenario: Mapping[str, Any] | Scenario | str | os.PathLike[str],
        sweep: _SweepSection | Mapping[str, Any] | None = None,
        *,
        runs: int | None = None,
        seed: int | None = None,
        perturb: Mapping[str, _Perturbation] | Mapping[str, Any] | None = None,
    ) -> Campaign:
        """The campaign of ``scenario`` (a dict, a :class:`Scenario`, or the path of a
        TOML file, whose directory a relative vehicle path resolves against) with
        ``sweep`` (the schema of the ``[sweep]`` section) or the scenario's own
        ``[sweep]``; ``runs``, ``seed`` and ``perturb`` replace its values
        (``perturb`` the whole table). Every path and distribution is checked
        here: a :class:`SimError` naming it."""
    @staticmethod
    def from_json(text: str) -> Campaign:
        """The campaign :meth:`to_json` wrote."""
    def to_json(self) -> str:
        """The scenario with its ``[sweep]`` section and the vehicle's base directory, as JSON."""
    def __reduce__(self) -> tuple[Callable[[str], Campaign], tuple[str]]: ...
    @property
    def runs(self) -> int:
        """Number of runs."""
    @property
    def seed(self) -> int:
        """The campaign's seed."""
    @property
    def sweep(self) -> dict[str, Any]:
        """The ``[sweep]`` section: ``runs``, ``seed``, ``perturb``."""
    @property
    def drawn_columns(self) -> list[str]:
        """The drawn values' columns: a scalar field's path, ``path[k]`` for a vector's elements."""
    @property
    def columns(self) -> list[str]:
        """Every column of :meth:`run`'s table: ``index``, ``seed``, the drawn values, the
        summary metrics, ``<parameter>.estimate``, ``.std``, ``.error_pct``, then ``error``."""
    def scenario(self, index: int) -> dict[str, Any]:
        """Run ``index``'s scenario as a dict (its seed and draws applied); a :class:`SimError`
        naming the field a draw made invalid."""
    def run(
        self,
        indices: Sequence[int] | NDArray[np.integer[Any]] | None = None,
        *,
        workers: int = 0,
        progress_callback: Callable[[int], object] | None = None,
    ) -> dict[str, NDArray[Any]]:
        """Flies runs ``indices`` (default all; each once) on ``workers`` threads (0: one
        per core), the GIL released, and returns their table in index order:
        ``index`` and ``seed`` int64, ``error`` str (empty for a run that flew), the
        rest float64 (NaN where a failed run has no value). ``progress_callback(done)``
        is called about every 0.1 s while the count changes. Ctrl-C (or an exception of
        the callback) lets the runs in flight finish, starts no more, and is raised."""
    def fly(self, index: int, *, log: str | os.PathLike[str] | None = None) -> FlightResult:
        """Flies run ``index`` again, the whole flight kept (its summary is the run's row);
        with ``log``, also writes its MCAP log."""

def _campaign_from_json(text: str) -> Campaign:
    """What a pickled :class:`Campaign` calls: :meth:`Campaign.from_json`."""

class _MetricSummary(TypedDict):
    metric: str
    min: float
    p5: float
    p50: float
    p95: float
    max: float
    mean: float

class _LimitShare(TypedDict):
    metric: str
    above: float
    share: float

class _Description(TypedDict):
    runs: int
    failed: int
    failed_share: float
    metrics: list[_MetricSummary]
    past: list[_LimitShare]
    text: str

def _describe_sweep(
    table: Mapping[str, ArrayLike | Sequence[str]],
    limits: Mapping[str, float] | Sequence[tuple[str, float]] | None = None,
) -> _Description:
    """The engine of ``SweepResult.describe`` (``quadcart sweep``'s numbers): percentiles
    of every metric over the runs that flew and the share of runs past each limit."""

# ---- PX4 logs (wrapped and documented by quadcart.px4) --------------------------

_px4_load_ulog: Callable[..., Any]
"""The engine of ``quadcart.px4.load_ulog`` (``_px4_load_ulog(path, *, source, motor_order, pwm_limits,
command_delay, frame)``), whose signature that documents and checks; ``motor_order=None`` is PX4's own
order here."""

def _px4_airborne_window(
    t: ArrayLike, u_in: ArrayLike, path: str, *, min_command: float = 0.25, hover_fraction: float = 0.95
) -> tuple[float, float]:
    """``quadcart.px4.airborne_window`` over a loaded log's ``t`` (N,) and ``u_in`` (N, 4)."""

_px4_identify: Callable[..., tuple[dict[str, Any], str]]
"""The engine of ``quadcart.px4.identify``, whose keywords that documents and checks (``window`` is
required here: ``None`` is the whole log): the fields of a :class:`quadcart.Identification` and the
report text."""

_px4_write_ulog: Callable[..., None]
"""The engine of ``quadcart.px4.write_ulog`` (``_px4_write_ulog(path, topics, *, parameters, info,
start_timestamp_us)``), whose signature that documents and checks."""
