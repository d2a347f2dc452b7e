"""Cases of the physics and planning API: quaternions, vehicle, open loop, planner.

Each public function or method is a :class:`~.values.Target` (valid keyword
arguments and the kind of each), mutated one argument at a time; schema
dicts are mutated field by field (:func:`~.fields.field_cases`).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

import quadcart as _quadcart

from .fields import field_cases
from .harness import Case
from .values import Array, Choice, Dict, Float, Int, Object, Kind, Target, mutate

# Called with deliberately wrong types, which the stubs would reject.
quadcart: Any = _quadcart

Q = np.array([0.9, 0.1, -0.3, 0.2])
QS = np.tile(Q, (3, 1))
WAYPOINTS = np.array([[0.0, 0.0, 1.0], [1.0, 0.5, 1.2], [2.0, 0.0, 1.0]])


def quaternion_targets() -> Iterator[Target]:
    quat = Array(Q, ndims=(1, 2))
    yield Target("quaternion", "quat_multiply", quadcart.quat_multiply, {"p": Q, "q": QS}, {"p": quat, "q": quat})
    yield Target("quaternion", "quat_to_rotation_matrix", quadcart.quat_to_rotation_matrix, {"q": QS}, {"q": quat})
    yield Target("quaternion", "quat_to_euler", quadcart.quat_to_euler, {"q": Q}, {"q": quat})
    euler = Array([0.1, -0.2, 0.3], ndims=(1, 2))
    yield Target("quaternion", "euler_to_quat", quadcart.euler_to_quat, {"euler": [0.1, -0.2, 0.3]}, {"euler": euler})


def quaternion_extra() -> Iterator[Case]:
    """Zero and overflowing quaternions: a clear error or a finite answer."""
    zero = np.zeros(4)
    for name, run in {
        "quat_to_rotation_matrix/zero": lambda: quadcart.quat_to_rotation_matrix(zero),
        "quat_to_euler/zero": lambda: quadcart.quat_to_euler(zero),
        "quat_multiply/overflow": lambda: quadcart.quat_multiply(np.full(4, 1e300), np.full(4, 1e300)),
        "quat_to_rotation_matrix/subnormal": lambda: quadcart.quat_to_rotation_matrix(np.full(4, 5e-324)),
        "euler_to_quat/huge_angle": lambda: quadcart.euler_to_quat([1e300, 0.0, 0.0]),
    }.items():
        yield Case(name, "quaternion", run, "either", names=("`q`", "'q'", "`p`", "euler", "quaternion"))


def vehicle_targets(vehicle: quadcart.Vehicle) -> Iterator[Target]:
    angle = Float("any")
    yield Target("vehicle", "Vehicle.mass_properties", vehicle.mass_properties, {"cart_angle": 0.3}, {"cart_angle": angle})
    cart = vehicle.cart
    assert cart is not None
    yield Target("vehicle", "Cart.position", cart.position, {"angle": 0.3}, {"angle": angle})
    yield Target(
        "vehicle", "hover_command", quadcart.hover_command, {"vehicle": vehicle, "cart_angle": 0.3},
        {"vehicle": Object(), "cart_angle": angle},
    )


def vehicle_plain(vehicle: quadcart.Vehicle) -> Iterator[Case]:
    """The methods without arguments: must return finite values."""
    calls: dict[str, Any] = {
        "Vehicle.prometheus": quadcart.Vehicle.prometheus,
        "Vehicle.to_dict": vehicle.to_dict,
        "Vehicle.properties": lambda: vehicle,
        "Vehicle.rotors": lambda: vehicle.rotors,
        "Vehicle.cart": lambda: vehicle.cart,
        "Vehicle.__eq__(1)": lambda: vehicle == 1,
        "Vehicle.from_dict(to_dict)": lambda: quadcart.Vehicle.from_dict(vehicle.to_dict()) == vehicle or None,
    }
    for name, run in calls.items():
        yield Case(f"{name}/valid", "vehicle", run, "finite")
    yield Case("Vehicle.from_dict/not_a_dict", "vehicle", lambda: quadcart.Vehicle.from_dict([1, 2]), "error",
               names=("`d`", "'d'", "dict", "mapping"), type_error_ok=True)


def open_loop_targets(vehicle: quadcart.Vehicle) -> Iterator[Target]:
    hover = quadcart.hover_command(vehicle)
    good = {"vehicle": vehicle, "u_in": hover, "duration": 0.2, "dt": 0.001, "initial_state": None,
            "cart": None, "coupling": "full"}
    initial = {"position": [0.0, 0.0, 1.0], "velocity": [0.0, 0.0, 0.0], "attitude": [1.0, 0.0, 0.0, 0.0],
               "omega": [0.0, 0.0, 0.0], "motor": list(hover)}
    kinds: dict[str, Kind] = {
        "vehicle": Object(),
        "u_in": Array(hover, ndims=(1, 2)),
        "duration": Float("positive"),
        "dt": Float("positive"),
        "initial_state": Dict(initial, optional=True),
        "cart": Dict({"profile": "constant_rate", "initial_angle": 0.0, "rate": 1.0}, optional=True),
        "coupling": Choice(("full", "quasi_static")),
    }
    yield Target("open_loop", "simulate_open_loop", quadcart.simulate_open_loop, good, kinds, timeout=10.0)


def open_loop_fields(vehicle: quadcart.Vehicle) -> Iterator[Case]:
    hover = quadcart.hover_command(vehicle)
    initial = {"position": [0.0, 0.0, 1.0], "velocity": [0.0, 0.0, 0.0], "attitude": [1.0, 0.0, 0.0, 0.0],
               "omega": [0.0, 0.0, 0.0], "motor": list(hover)}
    yield from field_cases("simulate_open_loop(initial_state)", "open_loop",
                           lambda d: quadcart.simulate_open_loop(vehicle, hover, 0.1, initial_state=d), initial)
    for cart in ({"profile": "fixed", "angle": 0.5}, {"profile": "sweep", "from": -1.0, "to": 1.0, "rate": 2.0}):
        yield from field_cases(f"simulate_open_loop(cart={cart['profile']})", "open_loop",
                               lambda d: quadcart.simulate_open_loop(vehicle, hover, 0.1, cart=d), cart)
    yield Case("simulate_open_loop/u_in_rows_mismatch", "open_loop",
               lambda: quadcart.simulate_open_loop(vehicle, np.tile(hover, (7, 1)), 0.1), "error", names=("u_in",))
    yield Case("simulate_open_loop/duration_not_multiple", "open_loop",
               lambda: quadcart.simulate_open_loop(vehicle, hover, 0.1005), "either", names=("duration", "dt"))


def planner_targets() -> Iterator[Target]:
    fixed = {"waypoints": WAYPOINTS, "durations": [1.0, 1.0]}
    kinds: dict[str, Kind] = {
        "waypoints": Array(WAYPOINTS, ndims=(2,)),
        "durations": Array([1.0, 1.0], optional=True, finite_scale_ok=True),
        "derivative": Int(1, 10),
        "degree": Int(1, 30),
        "start": Array(np.zeros((3, 3)), ndims=(2,), optional=True, nan_ok=True),
        "end": Array(np.zeros((3, 3)), ndims=(2,), optional=True, nan_ok=True),
        "corridor": Float("positive", optional=True, inf_ok=True, array_ok=True),
        "corridor_samples": Int(1, 1000),
        "corridor_mode": Choice(("sampled", "guaranteed")),
        "yaw": Array([0.0, 0.5, 1.0], optional=True),
        "max_speed": Float("positive", optional=True),
        "max_acceleration": Float("positive", optional=True),
        "time_penalty": Float("positive", optional=True),
    }
    yield Target("planner", "plan", quadcart.plan, fixed, kinds)
    allocated = {"waypoints": WAYPOINTS, "max_speed": 2.0, "max_acceleration": 2.0, "time_penalty": 1.0}
    alloc_kinds: dict[str, Kind] = {k: kinds[k] for k in ("max_speed", "max_acceleration", "time_penalty")}
    yield Target("planner", "plan(allocated)", quadcart.plan, allocated, alloc_kinds)
    corridor = {"waypoints": WAYPOINTS, "durations": [1.0, 1.0], "corridor": [0.3, float("inf")]}
    yield Target("planner", "plan(corridor array)", quadcart.plan, corridor,
                 {"corridor": Array([0.3, float("inf")], ndims=(0, 1), optional=True, inf_ok=True)})


def planner_extra() -> Iterator[Case]:
    """Degenerate missions: repeated waypoints, a single one, zero durations."""
    same = np.zeros((3, 3))
    calls = {
        "plan/repeated_waypoints_allocated": lambda: quadcart.plan(same, max_speed=1.0, max_acceleration=1.0),
        "plan/single_waypoint": lambda: quadcart.plan(WAYPOINTS[:1], durations=[]),
        "plan/zero_duration": lambda: quadcart.plan(WAYPOINTS, durations=[1.0, 0.0]),
        "plan/degree_below_derivative": lambda: quadcart.plan(WAYPOINTS, durations=[1.0, 1.0], derivative=4, degree=3),
        "plan/no_durations_no_limits": lambda: quadcart.plan(WAYPOINTS),
        "plan/waypoints_huge_span": lambda: quadcart.plan([[0, 0, 0], [1e300, 0, 0]], max_speed=1.0, max_acceleration=1.0),
    }
    expect = {"plan/single_waypoint": "error", "plan/zero_duration": "error", "plan/no_durations_no_limits": "error",
              "plan/degree_below_derivative": "error"}
    for name, run in calls.items():
        yield Case(name, "planner", run, expect.get(name, "either"),  # type: ignore[arg-type]
                   names=("waypoints", "durations", "degree", "derivative", "max_speed"))


def trajectory_targets(vehicle: quadcart.Vehicle) -> Iterator[Target]:
    traj = quadcart.plan(WAYPOINTS, durations=[1.0, 1.0], corridor=0.5, yaw=[0.0, 0.5, 1.0])
    times = Array(np.linspace(0.0, 2.0, 5), ndims=(0, 1), free_length=True)
    derivative = Int(0, 7)
    for method in ("sample", "sample_yaw"):
        yield Target("trajectory", f"Trajectory.{method}", getattr(traj, method), {"t": np.linspace(0, 2, 5), "derivative": 1},
                     {"t": times, "derivative": derivative})
    yield Target("trajectory", "Trajectory.max_corridor_violation", traj.max_corridor_violation,
                 {"samples_per_segment": 100}, {"samples_per_segment": Int(2, 100_000)})
    cart = {"profile": "constant_rate", "initial_angle": 0.0, "rate": 1.0}
    yield Target(
        "trajectory", "Trajectory.check_feasibility", traj.check_feasibility,
        {"vehicle": vehicle, "cart": cart, "max_body_rate": 6.0, "samples_per_segment": 50},
        {"vehicle": Object(), "cart": Dict(cart, optional=True), "max_body_rate": Float("positive"),
         "samples_per_segment": Int(2, 100_000)},
    )


def trajectory_plain() -> Iterator[Case]:
    yield Case("Trajectory.properties/valid", "trajectory",
               lambda: quadcart.plan(WAYPOINTS, durations=[1.0, 1.0], yaw=[0.0, 0.5, 1.0]), "finite")


def positional_options(vehicle: quadcart.Vehicle) -> Iterator[Case]:
    """Options that became keyword-only (#16), passed positionally as before: they still
    reach the function (with a FutureWarning), so a bad value is still an error naming it."""
    traj = quadcart.plan(WAYPOINTS, durations=[1.0, 1.0], corridor=0.5)
    hover = quadcart.hover_command(vehicle)
    state = {"position": [0.0, 0.0, 0.0], "attitude": [1.0, 0.0, 0.0, 0.0]}
    calls: dict[str, tuple[Any, str]] = {
        "hover_command": (lambda: quadcart.hover_command(vehicle, "x"), "cart_angle"),
        "simulate_open_loop": (lambda: quadcart.simulate_open_loop(vehicle, hover, 0.1, -1.0), "dt"),
        "simulate_open_loop/cart": (lambda: quadcart.simulate_open_loop(vehicle, hover, 0.1, 0.01, None, 3), "cart"),
        "Trajectory.sample": (lambda: traj.sample(1.0, -1), "derivative"),
        "Trajectory.sample_yaw": (lambda: traj.sample_yaw(1.0, True), "derivative"),
        "Trajectory.max_corridor_violation": (lambda: traj.max_corridor_violation(10**11), "samples_per_segment"),
        "Trajectory.check_feasibility": (lambda: traj.check_feasibility(vehicle, {"profile": "spin"}), "cart"),
        "Controller.command": (lambda: quadcart.Controller(vehicle).command(state, {"position": [0, 0, 0]}, 1e300),
                               "cart_angle"),
    }
    areas = {"hover_command": "vehicle", "simulate_open_loop": "open_loop", "Trajectory": "trajectory",
             "Controller": "controller"}
    for name, (run, argument) in calls.items():
        area = areas[name.split("/")[0].split(".")[0]]
        yield Case(f"{name}/positional_option", area, run, "error", names=(argument,), type_error_ok=True)


def cases(vehicle: quadcart.Vehicle) -> Iterator[Case]:
    """Every case of this module."""
    for target in (*quaternion_targets(), *vehicle_targets(vehicle), *open_loop_targets(vehicle),
                   *planner_targets(), *trajectory_targets(vehicle)):
        yield from mutate(target)
    yield from quaternion_extra()
    yield from vehicle_plain(vehicle)
    yield from field_cases("Vehicle.from_dict", "vehicle", quadcart.Vehicle.from_dict, vehicle.to_dict())
    yield from open_loop_fields(vehicle)
    yield from planner_extra()
    yield from trajectory_plain()
    yield from positional_options(vehicle)
