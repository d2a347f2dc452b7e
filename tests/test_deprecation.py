"""The deprecation rule: an old spelling warns once per call, naming the new one."""

from __future__ import annotations

import warnings

import pytest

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
