"""Every quadcart exception carries its typed parts as attributes (``field``,
``path``, ``segments``), and a file that cannot be read is an ``OSError``."""

from pathlib import Path
from typing import Any

import numpy as np
import pytest

import quadcart


def test_every_exception_class_has_the_attributes_none_by_default() -> None:
    for cls in (
        quadcart.QuadcartError,
        quadcart.EstimatorError,
        quadcart.PlanError,
        quadcart.ControlError,
        quadcart.SimError,
        quadcart.Px4Error,
        quadcart.LogError,
    ):
        assert issubclass(cls, quadcart.QuadcartError)
        error = cls("message")
        assert (error.field, error.path, error.segments) == (None, None, None)


def test_a_vehicle_field_is_named_by_field(prometheus: quadcart.Vehicle) -> None:
    d = prometheus.to_dict()
    d["body"]["mass"] = -1.0
    with pytest.raises(quadcart.QuadcartError, match=r"`body.mass`: must be positive") as err:
        quadcart.Vehicle.from_dict(d)
    assert err.value.field == "body.mass"
    assert err.value.path is None


def test_a_vehicle_file_names_its_path_and_field(tmp_path: Path, repo_root: Path) -> None:
    bad = tmp_path / "bad.toml"
    good = (repo_root / "examples" / "prometheus.toml").read_text(encoding="utf-8")
    text = good.replace("time_constant = 0.04", "time_constant = -0.04", 1)
    assert text != good
    bad.write_text(text, encoding="utf-8")
    with pytest.raises(quadcart.QuadcartError, match="bad.toml") as err:
        quadcart.Vehicle.from_toml(bad)
    assert err.value.path == str(bad)
    assert err.value.field == "rotor[0].time_constant"


def test_missing_files_are_file_not_found_errors(tmp_path: Path) -> None:
    for read in (quadcart.Scenario.from_toml, quadcart.Vehicle.from_toml, quadcart.read_log):
        missing = tmp_path / f"missing-{read.__name__}.toml"
        with pytest.raises(FileNotFoundError) as err:
            read(missing)
        assert err.value.filename == str(missing)
        assert err.value.path == str(missing)
    with pytest.raises(IsADirectoryError):
        quadcart.Scenario.from_toml(tmp_path)


def test_a_scenario_field_and_file_are_named(tmp_path: Path) -> None:
    d: dict[str, Any] = quadcart.Scenario.default().to_dict()
    d["controller"]["gains"]["position"]["damping"] = -1.0
    with pytest.raises(quadcart.SimError) as err:
        quadcart.Scenario.from_dict(d)
    assert err.value.field == "controller.gains.position.damping"
    broken = tmp_path / "broken.toml"
    broken.write_text("duration = 'long'\n", encoding="utf-8")
    with pytest.raises(quadcart.SimError, match="broken.toml") as parse:
        quadcart.Scenario.from_toml(broken)
    assert parse.value.path == str(broken)
    with pytest.raises(quadcart.SimError) as text:
        quadcart.Scenario.from_toml_str("duration = 'long'\n")
    assert text.value.path is None


def test_plan_estimator_and_controller_errors_name_their_argument(prometheus: quadcart.Vehicle) -> None:
    with pytest.raises(quadcart.PlanError) as plan:
        quadcart.plan([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], durations=[-1.0])
    assert plan.value.field == "durations[0]"
    with pytest.raises(quadcart.EstimatorError) as ekf:
        quadcart.ParameterEkf(prometheus).update(np.zeros(3), 9.81, np.full(4, 0.5), -1.0)
    assert ekf.value.field == "dt"
    with pytest.raises(quadcart.ControlError) as control:
        quadcart.Controller(prometheus, gains={"position": {"natural_frequency": 2.0, "damping": -1.0}})
    assert control.value.field == "gains.position.damping"


def test_dict_fields_are_named_by_field_also_after_narrowing(prometheus: quadcart.Vehicle) -> None:
    with pytest.raises(quadcart.ControlError, match="missing field `natural_frequency`") as gains:
        quadcart.Controller(prometheus, gains={"position": {"damping": 1.0}})
    assert gains.value.field == "position"
    d: dict[str, Any] = quadcart.Scenario.default().to_dict()
    d["imu"]["gyro_noise_density"] = True
    with pytest.raises(quadcart.QuadcartError, match="got a boolean") as flag:
        quadcart.Scenario.from_dict(d)
    assert flag.value.field == "imu.gyro_noise_density"
