"""Named results: the small records quadcart functions return, as ``typing.NamedTuple``.

Each is a tuple, so positional use and unpacking (``value, t, rotor =
report["max_rotor_thrust"]``) work as when these were plain tuples, and each
field has a name (``report["max_rotor_thrust"].rotor``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["Extreme", "MassProperties", "RotorExtreme"]


class Extreme(NamedTuple):
    """The extreme of a quantity along a trajectory: its ``value`` and the time ``t`` (s) it occurs."""

    value: float
    t: float


class RotorExtreme(NamedTuple):
    """The extreme thrust of any rotor along a trajectory: ``value`` (N), time ``t`` (s), which ``rotor`` (0..3)."""

    value: float
    t: float
    rotor: int


class MassProperties(NamedTuple):
    """The whole vehicle's ``mass`` (kg), ``centre_of_mass`` ``(3,)`` (body frame, m) and
    ``inertia`` ``(3, 3)`` about that centre of mass (body axes, kg m²)."""

    mass: float
    centre_of_mass: NDArray[np.float64]
    inertia: NDArray[np.float64]
