"""quadcart: a quadrotor carrying a moving cart, from Python.

The physics is quadcart-core's (Rust), exposed by the extension module
``quadcart._core``. Conventions, for every function here: quaternions are
Hamilton, scalar first ``[w, x, y, z]``, and map body to world; the world is
z up with gravity ``[0, 0, -9.81]``; SI units; angles in radians. Arrays are
float64 numpy arrays; every error is a :class:`QuadcartError`, a ``ValueError``
(with ``.field``, ``.path`` and ``.segments``), except that a file that cannot be
read or written raises its ``OSError`` (``FileNotFoundError``, ...).
"""

from . import _core
from ._core import (
    PARAMETER_NAMES,
    Campaign,
    Cart,
    ControlError,
    Controller,
    EstimatorError,
    FlightResult,
    InfeasibleWarning,
    LogError,
    ParameterEkf,
    PlanError,
    Px4Error,
    QuadcartError,
    Rotor,
    Scenario,
    SimError,
    Trajectory,
    Vehicle,
    __version__,
    euler_to_quat,
    plan,
    quat_multiply,
    quat_to_euler,
    quat_to_rotation_matrix,
    read_log,
    simulate,
)
from ._identification import FilterConfig, Identification, identify
from ._keywords import keyword_tail
from ._results import Extreme, MassProperties, RotorExtreme
from ._sweep import SweepResult, sweep

# Options are keyword-only; passing one positionally, as before 0.1, warns
# (FutureWarning) and is removed in 0.2.
hover_command = keyword_tail(_core.hover_command, "cart_angle")
simulate_open_loop = keyword_tail(_core.simulate_open_loop, "dt", "initial_state", "cart")
Trajectory.sample = keyword_tail(Trajectory.sample, "derivative")  # type: ignore[method-assign]
Trajectory.sample_yaw = keyword_tail(Trajectory.sample_yaw, "derivative")  # type: ignore[method-assign]
Trajectory.max_corridor_violation = keyword_tail(  # type: ignore[method-assign]
    Trajectory.max_corridor_violation, "samples_per_segment"
)
Trajectory.check_feasibility = keyword_tail(Trajectory.check_feasibility, "cart")  # type: ignore[method-assign]
Controller.command = keyword_tail(Controller.command, "cart_angle")  # type: ignore[method-assign]

__all__ = [
    "PARAMETER_NAMES",
    "Campaign",
    "Cart",
    "ControlError",
    "Controller",
    "EstimatorError",
    "Extreme",
    "FilterConfig",
    "FlightResult",
    "Identification",
    "InfeasibleWarning",
    "LogError",
    "MassProperties",
    "ParameterEkf",
    "PlanError",
    "Px4Error",
    "QuadcartError",
    "Rotor",
    "RotorExtreme",
    "Scenario",
    "SimError",
    "SweepResult",
    "Trajectory",
    "Vehicle",
    "__version__",
    "euler_to_quat",
    "hover_command",
    "identify",
    "plan",
    "quat_multiply",
    "quat_to_euler",
    "quat_to_rotation_matrix",
    "read_log",
    "simulate",
    "simulate_open_loop",
    "sweep",
]
