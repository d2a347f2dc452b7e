"""quadcart.identify on flights of an independent simulator
(``shared/reference/identification_rotorpy.json``: rotorpy 3.0.0, its own SE(3)
controller, 222 Hz), from the guesses stored with them, as a user with their
own flight log would call it: commands logged as issued, the accelerometer at
the centre of mass."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import quadcart

# The bounds: relative for the positive parameters, m for the offsets.
BOUNDS = {
    "max_thrust_over_mass": 0.01,
    "max_thrust_over_ixx": 0.03,
    "max_thrust_over_iyy": 0.03,
    "max_torque_over_izz": 0.05,
    "cog_offset_x": 0.002,
    "cog_offset_y": 0.002,
    "motor_time_constant": 0.05,
}


@pytest.fixture(scope="module")
def flights(shared: Path) -> dict[str, Any]:
    with open(shared / "reference" / "identification_rotorpy.json") as f:
        data: dict[str, Any] = json.load(f)["flights"]
    return data


def error(name: str, value: float, truth: float) -> float:
    return value - truth if name.startswith("cog_offset") else value / truth - 1.0


@pytest.mark.parametrize("name", ["takeoff_circle", "heavy_hover", "cog_offset"])
def test_each_shared_flight_from_its_guesses(flights: dict[str, Any], name: str) -> None:
    f = flights[name]
    vehicle = quadcart.Vehicle.from_dict(f["vehicle_guess"])
    result = quadcart.identify(
        vehicle, np.array(f["t"]), np.array(f["gyro"]), np.array(f["accel"]), np.array(f["u_in"]),
        commands="issued", filter={"lever_arm": "none"},
    )
    assert result.names == quadcart.PARAMETER_NAMES
    for parameter, truth in f["truth"].items():
        value, std = result.final[parameter]
        e = error(parameter, value, truth)
        print(f"{name}: {parameter} {value:.6g} ± {std:.2g} (truth {truth:.6g}, error {e:+.2e})")
        assert abs(value - truth) <= 3.0 * std, (parameter, value, truth, std)
        if name != "heavy_hover":  # no excitation there: σ covers the error (above)
            assert abs(e) <= BOUNDS[parameter], (parameter, e)
    assert result.downweighted is not None and result.downweighted < 0.05 * len(f["t"])
    assert result.bounded == 0 and result.warm_up is not None and result.warm_up > 0
