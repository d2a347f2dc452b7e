"""quadcart: a quadrotor carrying a moving cart, from Python.

The physics is quadcart-core's (Rust), exposed by the extension module
``quadcart._core``. Conventions, for every function here: quaternions are
Hamilton, scalar first ``[w, x, y, z]``, and map body to world; the world is
z up with gravity ``[0, 0, -9.81]``; SI units; angles in radians. Arrays are
float64 numpy arrays; every error is a :class:`QuadcartError`, a ``ValueError``
(with ``.field``, ``.path`` and ``.segments``), except that a file that cannot be
read or written raises its ``OSError`` (``FileNotFoundError``, ...).
"""

from ._core import (
    PARAMETER_NAMES,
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
    hover_command,
    plan,
    quat_multiply,
    quat_to_euler,
    quat_to_rotation_matrix,
    read_log,
    simulate,
    simulate_open_loop,
)
from ._identification import FilterConfig, Identification, identify

__all__ = [
    "PARAMETER_NAMES",
    "Cart",
    "ControlError",
    "Controller",
    "EstimatorError",
    "FilterConfig",
    "FlightResult",
    "Identification",
    "InfeasibleWarning",
    "LogError",
    "ParameterEkf",
    "PlanError",
    "Px4Error",
    "QuadcartError",
    "Rotor",
    "Scenario",
    "SimError",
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
]
