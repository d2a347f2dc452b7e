"""hover_command and simulate_open_loop: closed forms and conservation laws.

The four reference flights of ``../shared/reference/dynamics_cases.json`` are
reproduced by the Rust tests of quadcart-core; here the Python interface is
checked against physics that needs no reference file.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any

import numpy as np
import pytest
from reference_math import G

import quadcart

KEYS = {"t", "position", "com", "velocity", "attitude", "omega", "motor", "cart_angle", "saturated"}
OFF = {"motor": [0.0, 0.0, 0.0, 0.0]}


def no_cart(vehicle: quadcart.Vehicle) -> quadcart.Vehicle:
    d = vehicle.to_dict()
    del d["cart"]
    return quadcart.Vehicle.from_dict(d)


@pytest.mark.parametrize("angle", [0.0, 0.5, math.pi / 2, -2.0])
def test_hover_command_balances_weight_and_torque(prometheus: quadcart.Vehicle, angle: float) -> None:
    u = quadcart.hover_command(prometheus, cart_angle=angle)
    assert u.shape == (4,)
    assert np.all((u > 0) & (u < 1))
    rotors = prometheus.rotors
    thrust = np.array([r.max_thrust for r in rotors]) * u**2
    assert thrust.sum() == pytest.approx(prometheus.mass * G, rel=1e-12)
    _, com, _ = prometheus.mass_properties(angle)
    torque = sum(
        np.cross(r.position - com, t * r.axis) + r.direction * r.max_torque * ui**2 * r.axis
        for r, t, ui in zip(rotors, thrust, u)
    )
    np.testing.assert_allclose(torque, 0.0, atol=1e-12)


def test_hover_command_is_symmetric_without_a_cart(prometheus: quadcart.Vehicle) -> None:
    v = no_cart(prometheus)
    u = quadcart.hover_command(v)
    np.testing.assert_allclose(u, math.sqrt(v.mass * G / 4 / 9.0), rtol=1e-14)
    with pytest.raises(quadcart.QuadcartError, match="`cart_angle`: must be finite, got nan"):
        quadcart.hover_command(prometheus, cart_angle=math.nan)


def test_hover_command_reports_an_infeasible_hover(prometheus: quadcart.Vehicle) -> None:
    d = prometheus.to_dict()
    d["body"]["mass"] = 10.0
    with pytest.raises(quadcart.QuadcartError, match="cannot hover: rotor"):
        quadcart.hover_command(quadcart.Vehicle.from_dict(d))


@pytest.mark.parametrize("angle", [0.0, 1.0, math.pi / 2, 3.0])
def test_hover_keeps_the_vehicle_still_for_two_seconds(prometheus: quadcart.Vehicle, angle: float) -> None:
    cart = {"profile": "fixed", "angle": angle}
    u = quadcart.hover_command(prometheus, cart_angle=angle)
    out = quadcart.simulate_open_loop(prometheus, u, 2.0, cart=cart)  # type: ignore[arg-type]
    assert np.abs(out["position"]).max() < 1e-9
    assert np.abs(out["velocity"]).max() < 1e-9
    assert np.abs(out["omega"]).max() < 1e-9
    np.testing.assert_allclose(out["attitude"], np.tile([1.0, 0, 0, 0], (2001, 1)), atol=1e-9)
    np.testing.assert_allclose(out["motor"], np.tile(u, (2001, 1)), atol=1e-12)
    np.testing.assert_array_equal(out["cart_angle"], angle)
    assert not out["saturated"].any()


def test_output_shapes_and_time(prometheus: quadcart.Vehicle) -> None:
    out = quadcart.simulate_open_loop(prometheus, [0.5, 0.5, 0.5, 0.5], 0.3, dt=0.01)
    assert set(out) == KEYS
    n = 31
    shapes = {k: v.shape for k, v in out.items()}
    assert shapes == {
        "t": (n,),
        "position": (n, 3),
        "com": (n, 3),
        "velocity": (n, 3),
        "attitude": (n, 4),
        "omega": (n, 3),
        "motor": (n, 4),
        "cart_angle": (n,),
        "saturated": (n - 1, 4),
    }
    assert out["saturated"].dtype == np.bool_
    np.testing.assert_allclose(out["t"], 0.01 * np.arange(n), rtol=0, atol=1e-15)
    # Default start: at rest at the origin, level, motors at the hover command.
    np.testing.assert_array_equal(out["position"][0], 0.0)
    np.testing.assert_array_equal(out["attitude"][0], [1.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(out["motor"][0], quadcart.hover_command(prometheus))


def test_free_fall_with_motors_off(prometheus: quadcart.Vehicle) -> None:
    out = quadcart.simulate_open_loop(prometheus, np.zeros(4), 1.0, initial_state=OFF)
    t = out["t"]
    np.testing.assert_allclose(out["position"][:, 2], -0.5 * G * t**2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out["velocity"][:, 2], -G * t, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(out["position"][:, :2], 0.0)
    np.testing.assert_array_equal(out["motor"], 0.0)
    assert out["position"][-1, 2] == pytest.approx(-G / 2, abs=1e-12)


def test_initial_velocity_carries_the_hovering_vehicle(prometheus: quadcart.Vehicle) -> None:
    out = quadcart.simulate_open_loop(
        prometheus,
        quadcart.hover_command(prometheus),
        1.0,
        initial_state={"position": [1.0, 2.0, 3.0], "velocity": [0.5, -0.25, 0.0]},
    )
    t = out["t"]
    expected = np.array([1.0, 2.0, 3.0]) + np.outer(t, [0.5, -0.25, 0.0])
    np.testing.assert_allclose(out["position"], expected, rtol=0, atol=1e-9)


def test_motor_lag_is_first_order(prometheus: quadcart.Vehicle) -> None:
    command = 0.8
    out = quadcart.simulate_open_loop(prometheus, np.full(4, command), 0.2, initial_state=OFF)
    tau = prometheus.rotors[0].time_constant
    expected = command * (1.0 - np.exp(-out["t"] / tau))
    np.testing.assert_allclose(out["motor"], np.tile(expected[:, None], (1, 4)), rtol=0, atol=1e-9)


def test_one_command_row_per_step_equals_a_held_command(prometheus: quadcart.Vehicle) -> None:
    v = no_cart(prometheus)
    u = quadcart.hover_command(v) + [0.01, -0.01, 0.01, -0.01]
    held = quadcart.simulate_open_loop(v, u, 0.1)
    rows = quadcart.simulate_open_loop(v, np.tile(u, (100, 1)), 0.1)
    for key in KEYS:
        np.testing.assert_array_equal(held[key], rows[key])
    # Without the cart all four rotors hover at the same speed, so this
    # differential command is a pure yaw torque: the vehicle turns about z only.
    assert abs(held["omega"][-1, 2]) > 1e-3
    np.testing.assert_allclose(held["omega"][-1, :2], 0.0, atol=1e-9)


def test_saturated_commands_are_reported_and_clipped(prometheus: quadcart.Vehicle) -> None:
    steps = 50
    u = np.full((steps, 4), 0.5)
    u[:10, 0] = 1.3
    u[20:, 3] = -0.2
    out = quadcart.simulate_open_loop(prometheus, u, steps * 1e-3, initial_state=OFF)
    sat = out["saturated"]
    expected = np.zeros((steps, 4), dtype=bool)
    expected[:10, 0] = True
    expected[20:, 3] = True
    np.testing.assert_array_equal(sat, expected)
    assert out["motor"].max() <= 1.0
    assert out["motor"].min() >= 0.0
    clipped = quadcart.simulate_open_loop(prometheus, np.clip(u, 0, 1), steps * 1e-3, initial_state=OFF)
    np.testing.assert_array_equal(out["position"], clipped["position"])


def test_cart_profiles(prometheus: quadcart.Vehicle) -> None:
    hover = quadcart.hover_command(prometheus)
    out = quadcart.simulate_open_loop(
        prometheus, hover, 0.5, cart={"profile": "constant_rate", "initial_angle": 0.2, "rate": 1.5}
    )
    np.testing.assert_allclose(out["cart_angle"], 0.2 + 1.5 * out["t"], atol=1e-14)
    out = quadcart.simulate_open_loop(
        prometheus, hover, 2.0, cart={"profile": "sweep", "from": -0.5, "to": 1.0, "rate": 2.0}
    )
    angle = out["cart_angle"]
    assert angle[0] == pytest.approx(-0.5, abs=1e-15)
    assert angle.min() >= -0.5 - 1e-12
    assert angle.max() <= 1.0 + 1e-12
    assert angle.max() > 0.99
    peak_rate = np.abs(np.diff(angle) / np.diff(out["t"])).max()
    assert peak_rate == pytest.approx(2.0, rel=1e-3)


def test_centre_of_mass_output_is_the_rotated_combined_centre_of_mass(prometheus: quadcart.Vehicle) -> None:
    u = quadcart.hover_command(prometheus) + [0.02, 0.0, -0.01, 0.0]
    out = quadcart.simulate_open_loop(
        prometheus, u, 0.5, cart={"profile": "constant_rate", "initial_angle": 0.0, "rate": 3.0}
    )
    r = quadcart.quat_to_rotation_matrix(out["attitude"])
    c = np.array([prometheus.mass_properties(a)[1] for a in out["cart_angle"]])
    expected = out["position"] + np.einsum("nij,nj->ni", r, c)
    np.testing.assert_allclose(out["com"], expected, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(out["attitude"], axis=1), 1.0, atol=1e-14)


def test_moving_cart_with_rotors_off_leaves_the_centre_of_mass_on_its_parabola(
    prometheus: quadcart.Vehicle,
) -> None:
    # The sweep starts at rest, so the total momentum starts at zero: with only
    # gravity acting, the combined centre of mass falls straight down while the
    # cart swings the body around it (full cart coupling, the default).
    out = quadcart.simulate_open_loop(
        prometheus,
        np.zeros(4),
        1.0,
        initial_state=OFF,
        cart={"profile": "sweep", "from": 0.0, "to": 2.0, "rate": 3.0},
    )
    com0 = out["com"][0]
    t = out["t"]
    np.testing.assert_allclose(out["com"][:, :2], np.tile(com0[:2], (len(t), 1)), atol=1e-9)
    np.testing.assert_allclose(out["com"][:, 2], com0[2] - 0.5 * G * t**2, atol=1e-9)
    # The body does move: the cart pushes it around.
    assert np.abs(out["position"][:, 0] - out["position"][0, 0]).max() > 1e-3
    assert np.abs(out["omega"]).max() > 1e-2


def test_quasi_static_coupling_ignores_the_cart_s_push(prometheus: quadcart.Vehicle) -> None:
    # The thesis' model: the moving cart only shifts the centre of mass, it does
    # not push the body. Starting at rest with the rotors off, the body origin
    # then just falls, and the combined centre of mass moves sideways with the cart.
    sweep = {"profile": "sweep", "from": 0.0, "to": 2.0, "rate": 3.0}
    out = quadcart.simulate_open_loop(
        prometheus, np.zeros(4), 1.0, initial_state=OFF, cart=sweep, coupling="quasi_static"  # type: ignore[arg-type]
    )
    np.testing.assert_allclose(out["position"][:, :2], 0.0, atol=1e-12)
    np.testing.assert_allclose(out["omega"], 0.0, atol=1e-12)
    com_x = np.array([prometheus.mass_properties(a)[1][0] for a in out["cart_angle"]])
    np.testing.assert_allclose(out["com"][:, 0], com_x, atol=1e-12)
    assert np.ptp(out["com"][:, 0]) > 0.01
    with pytest.raises(quadcart.QuadcartError, match="`coupling`: expected 'full' or 'quasi_static', got 'loose'"):
        quadcart.simulate_open_loop(prometheus, np.zeros(4), 0.01, coupling="loose")  # type: ignore[arg-type]


def test_simulation_releases_the_gil(prometheus: quadcart.Vehicle) -> None:
    window: dict[str, float] = {}

    def fly() -> None:
        window["start"] = time.perf_counter()
        quadcart.simulate_open_loop(prometheus, quadcart.hover_command(prometheus), 40.0, dt=1e-4)
        window["end"] = time.perf_counter()

    worker = threading.Thread(target=fly)
    ticks = []
    worker.start()
    while worker.is_alive():
        ticks.append(time.perf_counter())
        time.sleep(0.001)
    worker.join()
    inside = [t for t in ticks if window["start"] + 0.02 < t < window["end"] - 0.02]
    assert window["end"] - window["start"] > 0.1, "the flight is too short to tell"
    assert len(inside) > 10


BAD_CALLS: list[tuple[dict[str, Any], str]] = [
    ({"duration": 0.0015}, "`duration`: must be a whole number of steps `dt`"),
    ({"duration": -1.0}, "`duration`: must be finite and positive, got -1.0"),
    ({"duration": math.inf}, "`duration`: must be finite and positive, got inf"),
    ({"dt": 0.0}, "`dt`: must be finite and positive, got 0.0"),
    ({"dt": math.nan}, "`dt`: must be finite and positive, got nan"),
    ({"u_in": [0.5, 0.5, 0.5]}, "`u_in`: expected shape (4,) or (N, 4), got (3,)"),
    ({"u_in": np.full((7, 4), 0.5)}, "`u_in`: expected shape (4,) or one row per step (10, 4), got (7, 4)"),
    ({"u_in": [0.5, math.nan, 0.5, 0.5]}, "`u_in`: values must be finite"),
    ({"initial_state": {"positon": [0, 0, 0]}}, "`initial_state`: unknown key 'positon'"),
    ({"initial_state": {"position": [0, 0]}}, "`initial_state['position']`: expected shape (3,), got (2,)"),
    ({"initial_state": {"attitude": [0, 0, 0, 0]}}, "`initial_state['attitude']`: quaternion has zero norm"),
    ({"initial_state": {"omega": [0, math.inf, 0]}}, "`initial_state['omega']`: values must be finite"),
    ({"initial_state": {"motor": [0.5, 0.5, 1.5, 0.5]}}, "motor states must be in [0, 1]"),
    ({"initial_state": [1, 2, 3]}, "`initial_state`: expected a dict or None"),
    ({"cart": {"profile": "fixed"}}, "`cart`: missing key 'angle'"),
    ({"cart": {"profile": "fixed", "angle": 0.0, "rate": 1.0}}, "`cart`: unknown key 'rate'"),
    ({"cart": {"profile": "spin", "rate": 1.0}}, "unknown profile 'spin'"),
    ({"cart": {"angle": 1.0}}, "`cart`: missing key 'profile'"),
    ({"cart": {"profile": "sweep", "from": 1.0, "to": 1.0, "rate": 1.0}}, "a sweep needs `to` different from `from`"),
    ({"cart": {"profile": "sweep", "from": 0.0, "to": 1.0, "rate": -1.0}}, "a sweep needs a positive rate"),
    ({"cart": {"profile": "fixed", "angle": math.nan}}, "`cart['angle']`: must be finite, got nan"),
    ({"cart": {"profile": "sweep", "from": 0.0, "to": 1.0, "rate": 1e300}}, "the rate must be within ±100 rad/s"),
]


@pytest.mark.parametrize(("change", "message"), BAD_CALLS)
def test_bad_arguments_raise_quadcart_error(
    prometheus: quadcart.Vehicle, change: dict[str, Any], message: str
) -> None:
    kwargs: dict[str, Any] = {"u_in": np.full(4, 0.5), "duration": 0.01, "dt": 0.001} | change
    with pytest.raises(quadcart.QuadcartError) as info:
        quadcart.simulate_open_loop(prometheus, **kwargs)
    assert isinstance(info.value, ValueError)
    assert message in str(info.value)


def test_a_cart_profile_needs_a_cart(prometheus: quadcart.Vehicle) -> None:
    v = no_cart(prometheus)
    quadcart.simulate_open_loop(v, quadcart.hover_command(v), 0.01)
    with pytest.raises(quadcart.QuadcartError, match="`cart`: the vehicle has no cart"):
        quadcart.simulate_open_loop(v, quadcart.hover_command(v), 0.01, cart={"profile": "fixed", "angle": 0.0})


def test_a_diverging_flight_reports_the_step(prometheus: quadcart.Vehicle) -> None:
    # An enormous initial spin with a coarse step blows RK4 up.
    with pytest.raises(quadcart.QuadcartError, match=r"step \d+ \(t = .* s\): the state became non-finite"):
        quadcart.simulate_open_loop(
            prometheus, np.zeros(4), 10.0, dt=0.5, initial_state={"omega": [1e150, 1e150, 0.0], **OFF}
        )
