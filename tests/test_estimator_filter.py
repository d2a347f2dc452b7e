"""One filter configuration (``filter=``), the vehicle first, one ``Identification``
(issue #16): the old spellings still give the same results bit for bit, with a
FutureWarning naming the new one."""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any, cast

import numpy as np
import pytest

import quadcart

from test_estimator import excited_flight

# Every old keyword, with a value unlike its default.
OLD_KEYWORDS: dict[str, Any] = {
    "motor_model": "squared",
    "cart_aware": False,
    "process_noise": {"omega": 0.07, "motor_time_constant": 1e-3},
    "measurement_noise": {"gyro_std": 3e-3},
    "initial_std": {"motor": 0.2},
    "warm_start": {"duration": 1.5},
    "imu_position": np.array([0.0, 0.0, 0.01]),
    "lever_arm": "centripetal",
    "frozen": ("max_torque_over_izz",),
}
# The same settings as one filter= dict, spelled as JSON would (lists, not
# arrays or tuples).
FILTER = cast(
    quadcart.FilterConfig,
    {
        **OLD_KEYWORDS,
        "imu_position": OLD_KEYWORDS["imu_position"].tolist(),
        "frozen": list(OLD_KEYWORDS["frozen"]),
    },
)


@pytest.fixture(scope="module")
def recording() -> dict[str, Any]:
    return excited_flight(quadcart.Vehicle.prometheus(), 3.0, np.random.default_rng(7))


def deprecations(record: list[warnings.WarningMessage]) -> list[str]:
    return [str(w.message) for w in record if issubclass(w.category, FutureWarning)]


def assert_same(a: quadcart.Identification, b: quadcart.Identification) -> None:
    for field in ("parameters", "std", "omega", "nis", "t", "gyro"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    assert a.final == b.final and a.names == b.names and a.frozen == b.frozen
    assert (a.downweighted, a.bounded, a.warm_up) == (b.downweighted, b.bounded, b.warm_up)


def test_old_keywords_and_order_give_the_new_api_results_bit_for_bit(
    prometheus: quadcart.Vehicle, recording: dict[str, Any]
) -> None:
    data = (recording["t"], recording["gyro"], recording["accel_z"], recording["u_in"])
    new = quadcart.identify(prometheus, *data, filter=FILTER)
    assert isinstance(new, quadcart.Identification)
    assert new.frozen == ["max_torque_over_izz"] and new.vehicle is prometheus
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        old: Any = quadcart.identify(*data, prometheus, **OLD_KEYWORDS)  # type: ignore[arg-type, misc]
    messages = deprecations(record)
    assert messages[0] == (
        "identify(t, gyro, accel, u_in, vehicle) is deprecated and will be removed in quadcart 0.2: "
        "use identify(vehicle, t, gyro, accel, u_in)"
    )
    assert len(messages) == 1 + len(OLD_KEYWORDS)
    assert (
        'identify(process_noise=...) is deprecated and will be removed in quadcart 0.2: '
        'use identify(filter={"process_noise": ...})'
    ) in messages
    # Each warning points at this file, the caller.
    assert {w.filename for w in record} == {__file__}
    assert_same(old, new)
    # Old keywords alongside filter=, each setting given once, are merged.
    with pytest.warns(FutureWarning, match=r'identify\(lever_arm=\.\.\.\)'):
        mixed = quadcart.identify(
            prometheus, *data, filter={k: v for k, v in FILTER.items() if k != "lever_arm"},  # type: ignore[misc]
            lever_arm="centripetal",
        )
    assert_same(mixed, new)


def test_parameter_ekf_takes_the_same_filter_and_the_old_keywords(
    prometheus: quadcart.Vehicle, recording: dict[str, Any]
) -> None:
    new = quadcart.ParameterEkf(prometheus, filter=FILTER)
    with pytest.warns(FutureWarning) as record:
        old = quadcart.ParameterEkf(prometheus, **OLD_KEYWORDS)
    assert len(deprecations(list(record))) == len(OLD_KEYWORDS)
    assert {w.filename for w in record} == {__file__}
    assert str(record[0].message).startswith("ParameterEkf(motor_model=...) is deprecated")
    for k in range(1, 300):
        args = (recording["gyro"][k], float(recording["accel_z"][k]), recording["u_in"][k], 1.0 / 222.0)
        assert new.update(*args) == old.update(*args)
    assert new.estimate() == old.estimate()
    np.testing.assert_array_equal(new.covariance, old.covariance)
    with pytest.raises(TypeError, match="unexpected keyword argument 'procss_noise'"):
        quadcart.ParameterEkf(prometheus, procss_noise={})  # type: ignore[call-arg]


def test_a_setting_given_both_ways_is_an_error_naming_both(prometheus: quadcart.Vehicle) -> None:
    for make in (
        lambda: quadcart.ParameterEkf(prometheus, filter={"frozen": []}, frozen=["motor_time_constant"]),
        lambda: quadcart.identify(prometheus, [0.0], [[0.0] * 3], [9.81], [[0.5] * 4], filter={"frozen": []},
                                  frozen=["motor_time_constant"]),
    ):
        with pytest.raises(quadcart.EstimatorError, match=r'`filter\["frozen"\]` and `frozen=`') as e:
            make()
        assert e.value.field == "filter.frozen"


def test_every_key_of_filter_config_is_read(prometheus: quadcart.Vehicle) -> None:
    config: quadcart.FilterConfig = {
        **FILTER,
        "gating": {"nis_threshold": 40.0},
        "bounds": {"factor": 5.0, "min_time_constant": 1e-3, "max_time_constant": 1.0},
        "covariance_floor": 1e-10,
        "gyroscopic": False,
        "full_check_interval": 4,
    }
    ekf = quadcart.ParameterEkf(prometheus, filter=config)
    assert ekf.phase == "warm_up"
    for key, bad, message in (
        ("gating", {"nis_threshold": -1.0}, "`filter.gating.nis_threshold`: must be positive"),
        ("bounds", {"factor": 0.5}, "`filter.bounds.factor`: must be greater than 1"),
        ("covariance_floor", -1.0, "`filter.covariance_floor`: must not be negative"),
        ("gyroscopic", "yes", "`filter.gyroscopic`: expected True or False"),
        ("full_check_interval", -1, "`filter.full_check_interval`"),
        ("warm_up", 1, "`filter.warm_up`: unknown field"),
    ):
        with pytest.raises(quadcart.EstimatorError, match=message) as e:
            quadcart.ParameterEkf(prometheus, filter={**config, key: bad})  # type: ignore[misc]
        assert e.value.field is not None and e.value.field.startswith(f"filter.{key}")


def test_identification_is_one_typed_result_with_dict_access_deprecated(
    prometheus: quadcart.Vehicle, recording: dict[str, Any]
) -> None:
    data = (recording["t"][:200], recording["gyro"][:200], recording["accel_z"][:200], recording["u_in"][:200])
    result = quadcart.identify(prometheus, *data)
    n, p = len(data[0]), len(quadcart.PARAMETER_NAMES)
    assert result.parameters.shape == (n, p) and result.std.shape == (n, p)
    np.testing.assert_array_equal(result.t, data[0])
    assert result.gyro is not None
    np.testing.assert_array_equal(result.gyro, data[1])
    assert result.identifiable is None and result.px4 is None and result.omega_source == "estimate"
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.final = {}  # type: ignore[misc]
    with pytest.warns(FutureWarning, match=r'result\["final"\] is deprecated .*: use result.final'):
        assert result["final"] is result.final
    with pytest.warns(FutureWarning), pytest.raises(KeyError):
        result["plausible"]  # a PX4 field: not a key of quadcart.identify's dict
    with pytest.warns(FutureWarning):
        as_dict = dict(result)  # type: ignore[call-overload]
    assert set(as_dict) == {
        "names", "t", "parameters", "std", "omega", "nis", "final", "frozen", "downweighted", "bounded",
        "warm_up", "gyro", "vehicle",
    }
    assert repr(result).startswith(f"Identification({n} samples, max_thrust_over_mass=")
