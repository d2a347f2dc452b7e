"""quadcart.px4.identify and report take the filter= of quadcart.identify and
return its Identification; the vehicle is keyword-only (issue #16)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import quadcart
import quadcart.px4 as px4


def test_old_spellings_give_the_filter_results_bit_for_bit_with_a_warning(real_log_path: Path) -> None:
    vehicle = quadcart.Vehicle.prometheus()
    new = px4.identify(real_log_path, vehicle=vehicle, filter={"process_noise": {"omega": 0.1}, "lever_arm": "none"})
    assert isinstance(new, quadcart.Identification) and new.identifiable is not None
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        old = px4.identify(real_log_path, vehicle, process_noise={"omega": 0.1}, lever_arm="none")  # type: ignore[misc]
    assert [str(w.message) for w in record] == [
        "px4.identify(path, vehicle) is deprecated and will be removed in quadcart 0.2: "
        "use px4.identify(path, vehicle=vehicle)",
        "px4.identify(process_noise=...) is deprecated and will be removed in quadcart 0.2: "
        'use px4.identify(filter={"process_noise": ...})',
        "px4.identify(lever_arm=...) is deprecated and will be removed in quadcart 0.2: "
        'use px4.identify(filter={"lever_arm": ...})',
    ]
    assert {w.filename for w in record} == {__file__}
    for field in ("parameters", "std", "omega", "nis", "t", "gyro"):
        np.testing.assert_array_equal(getattr(old, field), getattr(new, field), err_msg=field)
    assert old.final == new.final and old.frozen == new.frozen and old.plausible == new.plausible
    with pytest.raises(quadcart.Px4Error, match=r'`filter\["lever_arm"\]` and `lever_arm=`') as e:
        px4.identify(real_log_path, filter={"lever_arm": "none"}, lever_arm="full")
    assert e.value.field == "filter.lever_arm"
    with pytest.raises(TypeError, match="multiple values for argument 'vehicle'"):
        px4.identify(real_log_path, vehicle, vehicle=vehicle)  # type: ignore[misc]


def test_the_report_forwards_filter_and_returns_the_identification(real_log_path: Path) -> None:
    pytest.importorskip("matplotlib")
    config: quadcart.FilterConfig = {"frozen": ["max_thrust_over_mass"]}
    report = px4.report(real_log_path, filter=config)
    result = px4.identify(real_log_path, filter=config)
    assert isinstance(report["result"], quadcart.Identification)
    np.testing.assert_array_equal(report["result"].parameters, result.parameters)
    assert "max_thrust_over_mass" in report["result"].frozen
    with pytest.warns(FutureWarning, match=r"px4.report\(frozen=\.\.\.\)"):
        px4.report(real_log_path, frozen=["max_thrust_over_mass"])
    with pytest.warns(FutureWarning, match=r"quadcart.px4.Px4Identification is deprecated"):
        assert px4.Px4Identification is quadcart.Identification  # type: ignore[attr-defined]
