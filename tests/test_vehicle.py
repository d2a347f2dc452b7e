"""quadcart.Vehicle: the preset, loading from dicts and TOML, mass properties."""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from reference_math import G, shift

import quadcart

ARM = 0.177


def test_prometheus_parameters(prometheus: quadcart.Vehicle) -> None:
    assert prometheus.mass == pytest.approx(1.65, abs=1e-15)
    assert prometheus.body_mass == 1.45
    np.testing.assert_array_equal(prometheus.body_inertia, np.diag([0.021, 0.021, 0.037]))
    np.testing.assert_array_equal(prometheus.body_centre_of_mass, np.zeros(3))
    rotors = prometheus.rotors
    assert len(rotors) == 4
    positions = np.array([r.position for r in rotors])
    np.testing.assert_array_equal(np.abs(positions[:, :2]), ARM)
    assert sorted(r.direction for r in rotors) == [-1.0, -1.0, 1.0, 1.0]
    for rotor in rotors:
        np.testing.assert_array_equal(rotor.axis, [0.0, 0.0, 1.0])
        assert (rotor.max_thrust, rotor.max_torque, rotor.time_constant) == (9.0, 0.14, 0.04)
        assert rotor.position.dtype == np.float64
    cart = prometheus.cart
    assert cart is not None
    assert (cart.mass, cart.radius) == (0.2, 0.35)
    assert cart.ring_axes.shape == (2, 3)
    np.testing.assert_allclose(cart.ring_axes @ cart.ring_axes.T, np.eye(2), atol=1e-15)
    assert "Vehicle(mass=1.65 kg" in repr(prometheus)
    assert "Rotor(position=" in repr(rotors[0])


def test_four_rotors_can_lift_the_vehicle(prometheus: quadcart.Vehicle) -> None:
    assert sum(r.max_thrust for r in prometheus.rotors) > prometheus.mass * G


def cart_position(cart: quadcart.Cart, angle: float) -> np.ndarray:
    a1, a2 = cart.ring_axes
    return cart.ring_centre + cart.radius * (math.cos(angle) * a1 + math.sin(angle) * a2)


@pytest.mark.parametrize("angle", [0.0, 0.6, math.pi / 2, 2.5, -1.0])
def test_mass_properties_follow_the_centre_of_mass_and_parallel_axis_formulas(
    prometheus: quadcart.Vehicle, angle: float
) -> None:
    cart = prometheus.cart
    assert cart is not None
    r = cart_position(cart, angle)
    np.testing.assert_allclose(cart.position(angle), r, atol=1e-15)
    mb, mc = prometheus.body_mass, cart.mass
    cb = prometheus.body_centre_of_mass
    com = (mb * cb + mc * r) / (mb + mc)  # thesis (2.32)
    # The preset cart's own inertia is isotropic, so turning it with the cart
    # leaves it unchanged.
    inertia = prometheus.body_inertia + shift(mb, cb - com) + cart.inertia + shift(mc, r - com)
    properties = prometheus.mass_properties(angle)
    assert isinstance(properties, quadcart.MassProperties)
    mass, centre, combined = properties  # still a tuple
    assert (properties.mass, properties.centre_of_mass, properties.inertia) == (mass, centre, combined)
    assert mass == pytest.approx(1.65, abs=1e-15)
    np.testing.assert_allclose(centre, com, atol=1e-15)
    np.testing.assert_allclose(combined, inertia, atol=1e-15)
    if angle == 0.0:
        np.testing.assert_allclose(prometheus.centre_of_mass, com, atol=1e-15)
        np.testing.assert_allclose(prometheus.inertia, inertia, atol=1e-15)


def test_dict_round_trip(prometheus: quadcart.Vehicle) -> None:
    d = prometheus.to_dict()
    assert set(d) == {"body", "rotor", "cart"}
    assert len(d["rotor"]) == 4
    assert d["body"]["mass"] == 1.45
    assert isinstance(d["body"]["inertia"], list)
    assert quadcart.Vehicle.from_dict(d) == prometheus


def test_from_dict_accepts_numpy_values_and_no_cart(prometheus: quadcart.Vehicle) -> None:
    d = prometheus.to_dict()
    del d["cart"]
    d["body"]["inertia"] = np.diag([0.03, 0.03, 0.05])
    d["body"]["mass"] = np.float64(1.2)
    d["rotor"][0]["position"] = np.array([ARM, ARM, 0.0])
    v = quadcart.Vehicle.from_dict(d)
    assert v.cart is None
    assert v.mass == v.body_mass == 1.2
    np.testing.assert_array_equal(v.inertia, np.diag([0.03, 0.03, 0.05]))
    assert "cart=None" in repr(v)


def test_from_dict_defaults(prometheus: quadcart.Vehicle) -> None:
    # `axis` defaults to +z and `centre_of_mass` to the origin, as in the TOML schema.
    d = prometheus.to_dict()
    for rotor in d["rotor"]:
        del rotor["axis"]
    del d["body"]["centre_of_mass"]
    assert quadcart.Vehicle.from_dict(d) == prometheus


def edited(base: dict[str, Any], path: tuple[Any, ...], value: Any) -> dict[str, Any]:
    d = copy.deepcopy(base)
    target = d
    for key in path[:-1]:
        target = target[key]
    if value is DELETE:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return d


DELETE = object()


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (("body", "mass"), DELETE, "`body`: missing field `mass`"),
        (("body", "mass"), -1.0, "`body.mass`: must be positive, got -1"),
        (("body", "mass"), math.nan, "`body.mass`: must be finite"),
        (("body", "colour"), "red", "`body.colour`: unknown field `colour`"),
        (("body", "inertia"), [[1, 0, 0], [0, 1, 0]], "`body.inertia`"),
        (("body", "inertia"), [[0.02, 0.01, 0], [0, 0.02, 0], [0, 0, 0.03]], "must be symmetric"),
        (("body", "inertia"), [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.05]], "positive definite"),
        (("rotor", 2, "max_thrust"), "lots", "`rotor[2].max_thrust`"),
        (("rotor", 1, "axis"), [0.0, 0.0, 0.0], "`rotor[1].axis`: must not be zero"),
        (("rotor", 1, "axis"), [0.0, 0.0, 2.0], "`rotor[1].axis`: must be a unit vector, got norm 2"),
        (("rotor", 3, "direction"), 0.5, "`rotor[3].direction`: must be 1 or -1, got 0.5"),
        (("rotor", 0, "time_constant"), 0.0, "`rotor[0].time_constant`: must be positive"),
        (("cart", "ring_axes"), [[1, 0, 0], [1, 0, 0]], "`cart.ring_axes`: must be two orthonormal vectors"),
        (("cart", "mass"), -0.2, "`cart.mass`"),
    ],
)
def test_from_dict_errors_name_the_field(
    prometheus: quadcart.Vehicle, path: tuple[Any, ...], value: Any, message: str
) -> None:
    with pytest.raises(quadcart.QuadcartError) as info:
        quadcart.Vehicle.from_dict(edited(prometheus.to_dict(), path, value))
    assert isinstance(info.value, ValueError)
    assert message in str(info.value)


def test_from_dict_rejects_wrong_rotor_counts_and_layouts(prometheus: quadcart.Vehicle) -> None:
    d = prometheus.to_dict()
    d["rotor"] = d["rotor"][:3]
    with pytest.raises(quadcart.QuadcartError, match="`rotor`: expected 4 rotors, got 3"):
        quadcart.Vehicle.from_dict(d)
    d = prometheus.to_dict()
    for rotor in d["rotor"]:
        rotor["position"] = [ARM, 0.0, 0.0]  # all on one spot: no roll or pitch torque
    with pytest.raises(quadcart.QuadcartError, match="cannot produce collective thrust"):
        quadcart.Vehicle.from_dict(d)
    with pytest.raises(quadcart.QuadcartError, match="`d`: expected a dict, got list"):
        quadcart.Vehicle.from_dict([])  # type: ignore[arg-type]


TOML = """
[body]
mass = 1.45
inertia = [[0.021, 0, 0], [0, 0.021, 0], [0, 0, 0.037]]
centre_of_mass = [0.0, 0.0, 0.0]

[[rotor]]
position = [0.177, 0.177, 0.0]
axis = [0.0, 0.0, 1.0]
direction = 1
max_thrust = 9.0
max_torque = 0.14
time_constant = 0.04

[[rotor]]
position = [0.177, -0.177, 0.0]
direction = -1
max_thrust = 9.0
max_torque = 0.14
time_constant = 0.04

[[rotor]]
position = [-0.177, -0.177, 0.0]
direction = 1
max_thrust = 9.0
max_torque = 0.14
time_constant = 0.04

[[rotor]]
position = [-0.177, 0.177, 0.0]
direction = -1
max_thrust = 9.0
max_torque = 0.14
time_constant = 0.04

[cart]
mass = 0.2
inertia = [[1.5e-4, 0, 0], [0, 1.5e-4, 0], [0, 0, 1.5e-4]]
ring_centre = [0.0, 0.0, 0.0]
ring_axes = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
radius = 0.35
"""


def test_from_toml_reads_the_issue_schema(tmp_path: Path, prometheus: quadcart.Vehicle) -> None:
    path = tmp_path / "prometheus.toml"
    path.write_text(TOML, encoding="utf-8")
    assert quadcart.Vehicle.from_toml(path) == prometheus
    assert quadcart.Vehicle.from_toml(str(path)) == prometheus


def test_shipped_preset_file_matches_the_preset(repo_root: Path, prometheus: quadcart.Vehicle) -> None:
    assert quadcart.Vehicle.from_toml(repo_root / "examples" / "prometheus.toml") == prometheus


def test_from_toml_errors(tmp_path: Path) -> None:
    missing = tmp_path / "missing.toml"
    with pytest.raises(FileNotFoundError, match="missing.toml") as err:
        quadcart.Vehicle.from_toml(missing)
    assert err.value.filename == str(missing)
    assert err.value.path == str(missing)
    bad = tmp_path / "bad.toml"
    bad.write_text(TOML.replace("mass = 1.45", "mass = -1.45"), encoding="utf-8")
    with pytest.raises(quadcart.QuadcartError, match=r"bad.toml: `body.mass`: must be positive, got -1.45"):
        quadcart.Vehicle.from_toml(bad)
    broken = tmp_path / "broken.toml"
    broken.write_text("[body\nmass = 1", encoding="utf-8")
    with pytest.raises(quadcart.QuadcartError, match="broken.toml"):
        quadcart.Vehicle.from_toml(broken)


def test_vehicle_is_immutable_and_unhashable(prometheus: quadcart.Vehicle) -> None:
    with pytest.raises(AttributeError):
        prometheus.mass = 2.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        hash(prometheus)
    inertia = prometheus.inertia
    inertia[0, 0] = 99.0  # a copy: the vehicle is unchanged
    assert prometheus.inertia[0, 0] != 99.0
    assert prometheus != "prometheus"


def _self_referential() -> dict[str, Any]:
    d: dict[str, Any] = quadcart.Vehicle.prometheus().to_dict()
    d["body"]["loop"] = d
    return d


def _deep(levels: int) -> dict[str, Any]:
    nested: Any = []
    for _ in range(levels):
        nested = [nested]
    d: dict[str, Any] = quadcart.Vehicle.prometheus().to_dict()
    d["body"]["inertia"] = nested
    return d


@pytest.mark.parametrize("make", [_self_referential, lambda: _deep(20_000)], ids=["self", "deep"])
def test_containers_that_contain_themselves_or_nest_deeply_are_errors(make: Any) -> None:
    # These used to overflow the native stack (SIGSEGV) in the dict conversion.
    with pytest.raises(quadcart.QuadcartError, match="nested deeper than 32 levels at `body"):
        quadcart.Vehicle.from_dict(make())
    scenario = quadcart.Scenario.default().to_dict()
    scenario["loop"] = scenario
    with pytest.raises(quadcart.QuadcartError, match="`d`: nested deeper than 32 levels"):
        quadcart.Scenario.from_dict(scenario)
    with pytest.raises(quadcart.QuadcartError, match="`scenario`: nested deeper than 32 levels"):
        quadcart.simulate(scenario)


@pytest.mark.parametrize(
    ("section", "key", "value", "field"),
    [
        ("cart", "radius", 1e300, "cart.radius"),
        ("cart", "ring_centre", [0.0, 0.0, 1e200], "cart.ring_centre"),
    ],
)
def test_from_dict_rejects_inputs_whose_derived_quantities_overflow(
    prometheus: quadcart.Vehicle, section: str, key: str, value: Any, field: str
) -> None:
    d = prometheus.to_dict()
    d[section][key] = value
    with pytest.raises(quadcart.QuadcartError) as info:
        quadcart.Vehicle.from_dict(d)
    assert f"`{field}`: out of range" in str(info.value)


def test_from_dict_rejects_a_rotor_torque_that_overflows(prometheus: quadcart.Vehicle) -> None:
    d = prometheus.to_dict()
    d["rotor"][2]["position"] = [1e250, 0.0, 0.0]
    d["rotor"][2]["max_thrust"] = 1e100
    with pytest.raises(quadcart.QuadcartError, match=r"`rotor\[2\].position`: out of range"):
        quadcart.Vehicle.from_dict(d)


def test_a_boolean_is_not_a_number_in_a_dict() -> None:
    # `True` was read as 1 kg.
    d = quadcart.Vehicle.prometheus().to_dict()
    d["body"]["mass"] = True
    with pytest.raises(quadcart.QuadcartError, match="vehicle dict: `body.mass`: expected a number, got a boolean"):
        quadcart.Vehicle.from_dict(d)
    d = quadcart.Vehicle.prometheus().to_dict()
    d["rotor"][1]["position"][0] = np.bool_(False)
    with pytest.raises(quadcart.QuadcartError, match="`rotor.1.position.0`: expected a number, got a boolean"):
        quadcart.Vehicle.from_dict(d)
    scenario = quadcart.Scenario.default().to_dict()
    assert isinstance(scenario["estimator"]["cart_aware"], bool)
    assert quadcart.Scenario.from_dict(scenario).to_dict() == scenario
