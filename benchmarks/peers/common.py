"""What every comparison gets and gives back."""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from types import ModuleType

from harness import table


@dataclass
class Config:
    """The run's settings (from the command line)."""

    quick: bool = False
    repeats: int = 15
    min_batch: float = 0.05  # s per timed batch
    budget: float = 60.0  # s per candidate and problem
    cap: float = 300.0  # s: a single call estimated above this is not run

    def timing(self) -> dict[str, float | int | bool]:
        return {
            "repeats": 1 if self.quick else self.repeats,
            "min_batch": 0.002 if self.quick else self.min_batch,
            "budget": 2.0 if self.quick else self.budget,
            "cap": 30.0 if self.quick else self.cap,
            "warmup": True,
        }


@dataclass
class Section:
    """One comparison's results: a markdown table with notes, and the checks that failed."""

    title: str
    table: str
    notes: list[str] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)
    unavailable: list[str] = field(default_factory=list)
    values: dict[str, float] = field(default_factory=dict)  # for the targets

    @classmethod
    def compared(
        cls, title: str, header: list[str], rows: list[list[str]], failures: list[str], unavailable: list[str],
        values: dict[str, float],
    ) -> Section:
        """A comparison's section: the table of ``rows`` under ``header``, the checks that failed,
        the peers that could not be imported (with why) and the figures for the targets."""
        return cls(title, table(header, rows), failures=failures, unavailable=unavailable, values=values)

    def markdown(self, level: int = 3) -> str:
        out = ["#" * level + " " + self.title, "", self.table, ""]
        out += [n + "\n" for n in self.notes]
        return "\n".join(out).rstrip() + "\n"


def optional_import(name: str) -> tuple[ModuleType | None, str | None]:
    """The module, or `None` with why it cannot be imported."""
    try:
        return importlib.import_module(name), None
    except Exception as err:  # noqa: BLE001 - any failure means "not available"
        return None, f"{type(err).__name__}: {err}"


def version(dist: str) -> str:
    from importlib import metadata

    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "not installed"
