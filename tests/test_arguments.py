"""Scalar arguments: booleans, strings, bytes and complex numbers are refused by name.

pyo3 used to read ``True`` as 1.0 (``plan(max_speed=True)`` planned at 1 m/s) and
named a wrong type only in an exception note.
"""

from __future__ import annotations

import contextlib
import re
from typing import Any, Callable, Iterator

import numpy as np
import pytest

import quadcart

VEHICLE = quadcart.Vehicle.prometheus()
LINE = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 1.0, 0.0]]
STATE = {"position": [0.0, 0.0, 0.0], "velocity": [0.0, 0.0, 0.0], "attitude": [1.0, 0.0, 0.0, 0.0], "omega": [0.0, 0.0, 0.0]}


@contextlib.contextmanager
def _nothing() -> Iterator[None]:
    yield


def _controller(**kw: Any) -> Any:
    return quadcart.Controller(VEHICLE, **kw)


def _command(**kw: Any) -> Any:
    return quadcart.Controller(VEHICLE).command(STATE, {"position": [0.0, 0.0, 0.0]}, **kw)


def _ekf_update(**kw: Any) -> Any:
    args = {"accel_z": 9.81, "dt": 0.005, **kw}
    return quadcart.ParameterEkf(VEHICLE).update([0.0, 0.0, 0.0], args.pop("accel_z"), [0.5] * 4, args.pop("dt"), **args)


def _plan(**kw: Any) -> Any:
    if "max_speed" in kw or "max_acceleration" in kw or "time_penalty" in kw:
        return quadcart.plan(LINE, **{"max_speed": 1.0, "max_acceleration": 1.0, **kw})
    return quadcart.plan(LINE, [1.0, 1.0], **kw)


# (argument, call taking it as a keyword, a valid value exact in float32)
CASES: list[tuple[str, Callable[..., Any], float]] = [
    ("rate", _controller, 222.0),
    ("cart_angle", _command, 0.25),
    ("cart_rate", _command, 0.25),
    ("cart_acceleration", _command, 0.25),
    ("accel_z", _ekf_update, 9.8125),
    ("dt", _ekf_update, 0.0078125),
    ("cart_rate", _ekf_update, 0.0),
    ("max_speed", _plan, 2.0),
    ("max_acceleration", _plan, 2.0),
    ("time_penalty", _plan, 1.0),
    ("derivative", _plan, 3),
    ("degree", _plan, 9),
    ("corridor_samples", _plan, 20),
    ("cart_angle", lambda **kw: quadcart.hover_command(VEHICLE, **kw), 0.25),
    ("cart_angle", lambda **kw: VEHICLE.mass_properties(**kw), 0.25),
    ("duration", lambda **kw: quadcart.simulate_open_loop(VEHICLE, [0.5] * 4, dt=0.001953125, **kw), 0.015625),
    ("dt", lambda **kw: quadcart.simulate_open_loop(VEHICLE, [0.5] * 4, 0.015625, **kw), 0.001953125),
    ("samples_per_segment", lambda **kw: quadcart.plan(LINE, [1.0, 1.0]).max_corridor_violation(**kw), 50),
    ("max_body_rate", lambda **kw: quadcart.plan(LINE, [1.0, 1.0]).check_feasibility(VEHICLE, **kw), 5.0),
]
IDS = [f"{call.__name__}-{name}" for name, call, _ in CASES]


@pytest.mark.parametrize(("name", "call", "valid"), CASES, ids=IDS)
@pytest.mark.parametrize("value", [True, False, "1", b"1", 1 + 0j, np.bool_(True), [1.0], None], ids=repr)
def test_a_number_of_the_wrong_type_is_refused_by_name(
    name: str, call: Callable[..., Any], valid: float, value: object
) -> None:
    if value is None and name in {"max_speed", "max_acceleration", "time_penalty"}:
        # None is the documented "not given": fine for the penalty, needed for the others.
        with pytest.raises(quadcart.PlanError, match=rf"^`{name}`: needed") if name != "time_penalty" else _nothing():
            call(**{name: value})
        return
    with pytest.raises(quadcart.QuadcartError, match=rf"^`{name}`: expected (a real number|an integer)"):
        call(**{name: value})


@pytest.mark.parametrize(("name", "call", "valid"), CASES, ids=IDS)
def test_numpy_scalars_are_numbers(name: str, call: Callable[..., Any], valid: float) -> None:
    scalar = np.int32(valid) if isinstance(valid, int) else np.float32(valid)
    given, plain = call(**{name: scalar}), call(**{name: valid})
    assert type(given) is type(plain)
    if isinstance(plain, quadcart.Trajectory):
        given, plain = given.coefficients, plain.coefficients
    if not isinstance(plain, quadcart.Controller):
        np.testing.assert_equal(given, plain)


# (call taking the argument as a keyword, argument, a value of the wrong type, what is expected)
WRONG_TYPES: list[tuple[Callable[..., Any], str, object, str]] = [
    (lambda **kw: quadcart.Controller(**kw), "vehicle", "prometheus", "a quadcart.Vehicle, got str"),
    (lambda **kw: quadcart.hover_command(**kw), "vehicle", None, "a quadcart.Vehicle, got NoneType"),
    (lambda **kw: quadcart.Controller(VEHICLE, **kw), "motor_lag_compensation", "yes", "True or False, got str"),
    (lambda **kw: quadcart.plan(LINE, [1.0, 1.0], **kw), "corridor_mode", None, "a string, got NoneType"),
    (lambda **kw: quadcart.simulate_open_loop(VEHICLE, [0.5] * 4, 0.01, **kw), "coupling", 0, "a string, got int"),
    (lambda **kw: quadcart.simulate(quadcart.Scenario.default(), **kw), "log", 3, "a path (str or os.PathLike), got int"),
    (lambda **kw: quadcart.read_log(**kw), "path", None, "a path (str or os.PathLike), got NoneType"),
    (lambda **kw: quadcart.Vehicle.from_toml(**kw), "path", ["a.toml"], "a path (str or os.PathLike), got list"),
    (lambda **kw: quadcart.Scenario.from_toml_str(**kw), "text", b"[trajectory]", "a string, got bytes"),
]


@pytest.mark.parametrize(("call", "name", "value", "expected"), WRONG_TYPES, ids=[w[1] for w in WRONG_TYPES])
def test_an_argument_of_the_wrong_type_is_named(call: Callable[..., Any], name: str, value: object, expected: str) -> None:
    with pytest.raises(quadcart.QuadcartError, match=rf"^`{name}`: expected {re.escape(expected)}\n"):
        call(**{name: value})


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (("imu", "gyro_noise_density"), -1.0, "imu.gyro_noise_density"),
        (("rates", "physics"), 0.0, "rates.physics"),
        (("controller", "model_error", "mass"), float("nan"), "controller.model_error.mass"),
        (("settle",), -1.0, "settle"),
    ],
)
def test_a_scenario_is_checked_where_it_is_made(path: tuple[str, ...], value: float, message: str) -> None:
    # A bad value used to be accepted by from_dict and only fail at simulate.
    d = quadcart.Scenario.default().to_dict()
    node = d
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    with pytest.raises(quadcart.QuadcartError, match=re.escape(message)):
        quadcart.Scenario.from_dict(d)


def test_a_scenario_text_is_checked_where_it_is_read() -> None:
    text = "[trajectory]\nwaypoints = [[0, 0, 1], [1, 0, 1]]\ndurations = [2.0]\n[imu]\ngyro_noise_density = -1.0\n"
    with pytest.raises(quadcart.QuadcartError, match=r"`imu.gyro_noise_density`"):
        quadcart.Scenario.from_toml_str(text)
    assert quadcart.Scenario.from_toml_str(text.replace("-1.0", "1e-4")).to_dict()["imu"]["gyro_noise_density"] == 1e-4


def test_read_log_refuses_empty_and_foreign_files(tmp_path: Any) -> None:
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(quadcart.QuadcartError, match="empty.mcap"):
        quadcart.read_log(empty)
    foreign = tmp_path / "foreign.mcap"
    from mcap.writer import Writer

    with open(foreign, "wb") as f:
        writer = Writer(f)
        writer.start(profile="", library="someone else")
        schema = writer.register_schema(name="x", encoding="jsonschema", data=b"{}")
        channel = writer.register_channel(topic="/imu", message_encoding="json", schema_id=schema)
        writer.add_message(channel_id=channel, log_time=0, data=b"{}", publish_time=0)
        writer.finish()
    with pytest.raises(quadcart.QuadcartError, match=r"foreign.mcap: not a quadcart log"):
        quadcart.read_log(foreign)


@pytest.mark.parametrize(("path", "value"), [(("estimator", "enabled"), "yes"), (("controller", "cart_aware"), 2)])
def test_a_flag_in_a_dict_must_be_true_or_false(path: tuple[str, str], value: object) -> None:
    # The dict reader took any truthy value for a flag.
    d = quadcart.Scenario.default().to_dict()
    d[path[0]][path[1]] = value
    with pytest.raises(quadcart.QuadcartError, match=rf"`{'.'.join(path)}`: expected True or False, got {type(value).__name__}"):
        quadcart.Scenario.from_dict(d)


@pytest.mark.parametrize("keyword", ["cart_angle", "cart_rate", "cart_acceleration"])
def test_controller_cart_inputs_are_bounded_by_their_python_names(keyword: str) -> None:
    # The bound is the controller's (MAX_MAGNITUDE); its `cart.rate` is spelt as the argument.
    controller = quadcart.Controller(VEHICLE)
    with pytest.raises(quadcart.ControlError, match=rf"^`{keyword}`: must be between -1e9 and 1e9 \(docs/limits.md\), got 1e300$") as caught:
        controller.command(STATE, {"position": [0.0, 0.0, 0.0]}, **{keyword: 1e300})
    assert caught.value.field == keyword


@pytest.mark.parametrize(("argument", "key"), [("state", "position"), ("reference", "jerk")])
def test_controller_state_and_reference_bounds_name_the_python_key(argument: str, key: str) -> None:
    controller = quadcart.Controller(VEHICLE)
    given = {"state": dict(STATE), "reference": {"position": [0.0, 0.0, 0.0]}}
    given[argument][key] = [2e9, 0.0, 0.0]
    with pytest.raises(quadcart.ControlError, match=rf"^`{argument}\['{key}'\]`: must be between -1e9 and 1e9") as caught:
        controller.command(given["state"], given["reference"])
    assert caught.value.field == f"{argument}['{key}']"
