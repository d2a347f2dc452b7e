"""pytest entry point of the campaign: one test per area.

The whole campaign runs once per session (a fixture); each area's test then
fails with the list of its failing cases. ``conftest.py`` prints the counts
in the terminal summary, and writes them as JSON when ``ADVERSARIAL_JSON``
names a file.
"""

from __future__ import annotations

import pytest

from . import cli
from .catalogue import AREAS
from .harness import Result, failure_lines


@pytest.mark.parametrize("area", AREAS)
def test_area(area: str, adversarial_results: list[Result]) -> None:
    if area == "cli" and not cli.available():
        pytest.skip(f"skipped: command-line cases ({cli.BIN} is missing; set QUADCART_BIN)")
    results = [r for r in adversarial_results if r.case.area == area]
    assert results, f"no cases for area {area}"
    failures = failure_lines(results)
    assert not failures, f"{len(failures)} of {len(results)} cases failed:\n" + "\n".join(failures)
