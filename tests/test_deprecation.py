"""The deprecation rule: an old spelling warns once per call, naming the new one."""

from __future__ import annotations

import inspect
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import quadcart
import quadcart.plot
from quadcart._deprecation import REMOVED_IN, renamed


def _public() -> None:
    renamed("old(x)", "new(x)")


def test_renamed_warns_with_the_new_spelling_at_the_callers_line() -> None:
    with pytest.warns(FutureWarning, match=r"old\(x\) is deprecated .* use new\(x\)") as caught:
        _public()
    assert REMOVED_IN in str(caught[0].message)
    assert caught[0].filename == __file__


def test_a_future_warning_is_shown_by_default() -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.resetwarnings()
        _public()
    assert [w.category for w in caught] == [FutureWarning]


# ---- options that became keyword-only (#16): positional use warns, and still works ----------

VEHICLE = quadcart.Vehicle.prometheus()
TRAJ = quadcart.plan([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]], [1.0, 1.0], corridor=0.3)
HOVER = quadcart.hover_command(VEHICLE)
STATE = {"position": [0.0, 0.0, 0.0], "attitude": [1.0, 0.0, 0.0, 0.0]}
REFERENCE = {"position": [0.0, 0.0, 0.1]}
CART = {"profile": "fixed", "angle": 0.4}

# (spelling in the warning, old call, the same call with keywords)
OLD_CALLS: list[tuple[str, Callable[[], Any], Callable[[], Any]]] = [
    ("hover_command(vehicle, cart_angle=...)",
     lambda: quadcart.hover_command(VEHICLE, 0.4), lambda: quadcart.hover_command(VEHICLE, cart_angle=0.4)),
    ("simulate_open_loop(vehicle, u_in, duration, dt=..., initial_state=..., cart=...)",
     lambda: quadcart.simulate_open_loop(VEHICLE, HOVER, 0.02, 0.002, None, CART),
     lambda: quadcart.simulate_open_loop(VEHICLE, HOVER, 0.02, dt=0.002, initial_state=None, cart=CART)),
    ("Trajectory.sample(t, derivative=...)", lambda: TRAJ.sample(0.3, 2), lambda: TRAJ.sample(0.3, derivative=2)),
    ("Trajectory.sample_yaw(t, derivative=...)",
     lambda: TRAJ.sample_yaw([0.3], 1), lambda: TRAJ.sample_yaw([0.3], derivative=1)),
    ("Trajectory.max_corridor_violation(samples_per_segment=...)",
     lambda: TRAJ.max_corridor_violation(50), lambda: TRAJ.max_corridor_violation(samples_per_segment=50)),
    ("Trajectory.check_feasibility(vehicle, cart=...)",
     lambda: TRAJ.check_feasibility(VEHICLE, CART)["max_rotor_thrust"],
     lambda: TRAJ.check_feasibility(VEHICLE, cart=CART)["max_rotor_thrust"]),
    ("Controller.command(state, reference, cart_angle=...)",
     lambda: quadcart.Controller(VEHICLE).command(STATE, REFERENCE, 0.4),
     lambda: quadcart.Controller(VEHICLE).command(STATE, REFERENCE, cart_angle=0.4)),
]


def _same(a: Any, b: Any) -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    else:
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(("new", "old", "keywords"), OLD_CALLS, ids=[c[0].split("(")[0] for c in OLD_CALLS])
def test_an_option_passed_positionally_warns_naming_the_keyword_and_gives_the_same_result(
    new: str, old: Callable[[], Any], keywords: Callable[[], Any]
) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", FutureWarning)
        expected = keywords()  # the keyword spelling does not warn
    with pytest.warns(FutureWarning, match=r"positional is deprecated and will be removed in quadcart") as caught:
        got = old()
    assert len(caught) == 1 and str(caught[0].message).endswith(f"use {new}")
    assert caught[0].filename == __file__  # at the caller's line
    _same(got, expected)


def test_the_signatures_show_the_options_keyword_only() -> None:
    keyword_only = inspect.Parameter.KEYWORD_ONLY
    for function, options in [
        (quadcart.hover_command, ["cart_angle"]),
        (quadcart.simulate_open_loop, ["dt", "initial_state", "cart", "coupling"]),
        (quadcart.Trajectory.sample, ["derivative"]),
        (quadcart.Trajectory.check_feasibility, ["cart", "max_body_rate", "samples_per_segment"]),
        (quadcart.Controller.command, ["cart_angle", "cart_rate", "cart_acceleration"]),
        (quadcart.plot.trajectory, ["waypoints", "corridor", "unconstrained", "samples"]),
    ]:
        parameters = inspect.signature(function).parameters
        assert [name for name, p in parameters.items() if p.kind == keyword_only] == options, function


def test_an_option_passed_both_ways_or_too_many_positional_arguments_are_type_errors() -> None:
    with pytest.raises(TypeError, match=r"hover_command\(\) got multiple values for argument 'cart_angle'"):
        quadcart.hover_command(VEHICLE, 0.1, cart_angle=0.2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        with pytest.raises(TypeError):
            quadcart.hover_command(VEHICLE, 0.1, 0.2)
