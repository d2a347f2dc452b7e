"""Script mode: ``python -m tests.adversarial [--json out.json] [--area A] [--filter S]``.

Runs the campaign, prints the counts and every failing case (id, outcome,
message), and exits 1 if any case failed.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence

os.environ.setdefault("MPLBACKEND", "Agg")

from . import cli  # noqa: E402
from .catalogue import build  # noqa: E402
from .files import Files  # noqa: E402
from .harness import Result, counts, failure_lines, run_cases  # noqa: E402


def campaign(areas: Sequence[str] = (), contains: str = "") -> tuple[list[Result], float]:
    """Builds and runs the (selected) cases; returns the results and the seconds taken."""
    started = time.monotonic()
    files = Files()
    try:
        cases = [c for c in build(files) if (not areas or c.area in areas) and contains in c.id]
        results = run_cases(cases)
    finally:
        files.cleanup()
    return results, time.monotonic() - started


def summary(results: Sequence[Result], seconds: float) -> str:
    """The counts as a table, then the failures grouped by area."""
    lines = [f"{name:<24} {value:>6}" for name, value in counts(results).items()]
    lines.append(f"{'seconds':<24} {seconds:>6.1f}")
    if not cli.available():
        lines.append(f"skipped: command-line cases ({cli.BIN} is missing; set QUADCART_BIN)")
    failed = [r for r in results if r.failed]
    if failed:
        lines.append(f"\n{len(failed)} failing cases:")
        for area in dict.fromkeys(r.case.area for r in failed):
            lines.append(f"[{area}]")
            lines += [f"  {line}" for line in failure_lines(r for r in failed if r.case.area == area)]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tests.adversarial", description=__doc__)
    parser.add_argument("--json", help="write the counts and failures here")
    parser.add_argument("--area", action="append", default=[], help="only this area (repeatable)")
    parser.add_argument("--filter", default="", help="only case ids containing this")
    args = parser.parse_args(argv)
    results, seconds = campaign(args.area, args.filter)
    print(summary(results, seconds))
    if args.json:
        report = {"counts": counts(results), "seconds": seconds, "cli_skipped": not cli.available(),
                  "failures": [{"id": r.case.id, "area": r.case.area, "outcome": r.outcome, "detail": r.detail}
                               for r in results if r.failed]}
        with open(args.json, "w") as stream:
            json.dump(report, stream, indent=2)
    return 1 if any(r.failed for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
