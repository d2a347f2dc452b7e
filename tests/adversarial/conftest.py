"""Fixtures of the campaign: its results, run once per session, and the counts
in pytest's terminal summary (and ``$ADVERSARIAL_JSON`` when set).

Rule 9: ``pytest tests/`` (``scripts/test``) runs the campaign too; the
counts table is printed whether or not every case passed, followed by the
counts of the property-based examples (``test_hypothesis.py``) when they ran.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from typing import Any

import pytest

from .harness import PROPERTY_RESULTS, Result, counts
from .run import campaign, summary

_RESULTS: list[Result] = []
_SECONDS: list[float] = []


def _report(results: Sequence[Result], seconds: float) -> dict[str, Any]:
    """What ``$ADVERSARIAL_JSON`` holds: the counts, and every failing case."""
    report: dict[str, Any] = {
        "counts": counts(results),
        "seconds": seconds,
        "failures": [{"id": r.case.id, "area": r.case.area, "outcome": r.outcome, "detail": r.detail}
                     for r in results if r.failed],
    }
    if PROPERTY_RESULTS:
        report["property_based"] = {
            "counts": counts(PROPERTY_RESULTS),
            "failures": [{"id": r.case.id, "outcome": r.outcome, "detail": r.detail}
                         for r in PROPERTY_RESULTS if r.failed],
        }
    return report


def _write_json() -> None:
    path = os.environ.get("ADVERSARIAL_JSON")
    if path and _RESULTS:
        with open(path, "w") as stream:
            json.dump(_report(_RESULTS, _SECONDS[0]), stream, indent=2)


@pytest.fixture(scope="session")
def adversarial_results() -> list[Result]:
    if not _RESULTS:
        results, seconds = campaign()
        _RESULTS.extend(results)
        _SECONDS.append(seconds)
        _write_json()
    return _RESULTS


def pytest_terminal_summary(terminalreporter: Any) -> None:
    if not _RESULTS and not PROPERTY_RESULTS:
        return
    terminalreporter.section("adversarial campaign (issue #15)")
    if _RESULTS:
        _write_json()  # again, now with the property-based examples
        text = summary(_RESULTS, _SECONDS[0])
        terminalreporter.write_line(text.split("\n\n")[0])
    if PROPERTY_RESULTS:
        tried = counts(PROPERTY_RESULTS)
        failed = sum(1 for r in PROPERTY_RESULTS if r.failed)
        outcomes = ", ".join(f"{k} {v}" for k, v in tried.items() if v and k not in ("inputs_tried", "passed"))
        terminalreporter.write_line(f"property-based (hypothesis): {tried['inputs_tried']} inputs tried "
                                    f"(shrinking included), {failed} failed ({outcomes})")
