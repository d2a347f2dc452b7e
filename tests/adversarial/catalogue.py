"""Every case of the campaign, by area (the modules ``cases_*`` and ``cli``)."""

from __future__ import annotations

import quadcart

from . import cases_core, cases_files, cases_flight, cases_sweep, cli
from .files import Files
from .harness import Case

AREAS = ("quaternion", "vehicle", "open_loop", "planner", "trajectory", "estimator", "controller", "scenario",
         "simulate", "interrupt", "logs", "px4", "plot", "sweep", "cli")


def build(files: Files) -> list[Case]:
    """All cases; ids are unique (a duplicate is a mistake in the table)."""
    vehicle = quadcart.Vehicle.prometheus()
    cases = [*cases_core.cases(vehicle), *cases_flight.cases(vehicle, files), *cases_files.cases(vehicle, files)]
    cases += cases_sweep.cases(files)
    cases += cli.cases(files, files.path("valid.mcap"))
    seen: set[str] = set()
    for case in cases:
        if case.id in seen:
            raise ValueError(f"duplicate case id {case.id}")
        if case.area not in AREAS:
            raise ValueError(f"case {case.id}: unknown area {case.area}")
        seen.add(case.id)
    return cases
