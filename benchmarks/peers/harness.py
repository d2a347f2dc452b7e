"""Interleaved timing in one process, and the formatting of its results.

Every comparison is a group of candidates (quadcart and its peers) solving the
same problem. `interleaved` warms each candidate up, picks for each a batch
size so that one timed batch lasts at least `min_batch` seconds, and then runs
the repeats round-robin, rotating the order every round, so that a change of
the machine's load or clock affects every candidate alike. A repeat's time is
its batch time divided by the batch size; the result is the median over the
repeats with the interquartile range as the spread. The garbage collector is
off while a batch runs (as `timeit` does).

A candidate whose single call is slow gets fewer repeats (at least one) so
that it stays within `budget` seconds; one whose call is estimated, from a
smaller size, to exceed `cap` seconds is not run at all and is reported with
that estimate.
"""

from __future__ import annotations

import gc
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from statistics import median
from typing import Any


@dataclass
class Timing:
    """The measured time of one candidate, s per call."""

    times: list[float] = field(default_factory=list)
    batch: int = 1
    estimated: float | None = None  # not run; estimated from a smaller size
    error: str | None = None  # the candidate raised or is unavailable

    @property
    def ok(self) -> bool:
        return bool(self.times)

    @property
    def median(self) -> float:
        return median(self.times)

    @property
    def spread(self) -> float:
        """Half the interquartile range relative to the median (0 for fewer than 4 repeats)."""
        if len(self.times) < 4:
            return 0.0
        q = quantiles(self.times)
        return 0.5 * (q[1] - q[0]) / self.median


def quantiles(xs: list[float]) -> tuple[float, float]:
    """First and third quartiles (linear interpolation)."""
    s = sorted(xs)

    def at(p: float) -> float:
        k = p * (len(s) - 1)
        lo, hi = math.floor(k), math.ceil(k)
        return s[lo] + (s[hi] - s[lo]) * (k - lo)

    return at(0.25), at(0.75)


@dataclass
class Candidate:
    """One contender: `run()` does the whole timed work once."""

    name: str
    run: Callable[[], Any]
    estimate: float | None = None  # predicted seconds per call, if known before running


def _batch(run: Callable[[], Any], n: int) -> float:
    enabled = gc.isenabled()
    gc.disable()
    try:
        t0 = time.perf_counter()
        for _ in range(n):
            run()
        return (time.perf_counter() - t0) / n
    finally:
        if enabled:
            gc.enable()


def interleaved(
    candidates: list[Candidate],
    *,
    repeats: int,
    min_batch: float = 0.05,
    budget: float = 60.0,
    cap: float = 300.0,
    warmup: bool = True,
) -> dict[str, Timing]:
    """Times `candidates` round-robin; see the module docstring."""
    out: dict[str, Timing] = {c.name: Timing() for c in candidates}
    plan: dict[str, int] = {}  # repeats left per candidate
    for c in candidates:
        t = out[c.name]
        if c.estimate is not None and c.estimate > cap:
            t.estimated = c.estimate
            continue
        try:
            first = _batch(c.run, 1)
            if warmup and first < budget / 4:
                first = min(first, _batch(c.run, 1))
                if first < min_batch:
                    # A few more calls so that caches and branch predictors settle.
                    _batch(c.run, max(1, int(min_batch / max(first, 1e-9))))
        except Exception as err:  # noqa: BLE001 - a peer failing is reported, not fatal
            t.error = f"{type(err).__name__}: {err}"
            continue
        t.batch = max(1, math.ceil(min_batch / max(first, 1e-9)))
        per_repeat = first * t.batch
        n = repeats
        if per_repeat * n > budget:
            n = max(1, int(budget // per_repeat))
        if not warmup or first > budget:
            # Too slow to repeat: the first call is the measurement.
            t.times.append(first)
            n -= 1
        plan[c.name] = max(0, n)
    order = [c for c in candidates if c.name in plan]
    rounds = max(plan.values(), default=0)
    for r in range(rounds):
        k = r % len(order)
        for c in order[k:] + order[:k]:
            if plan[c.name] <= 0:
                continue
            plan[c.name] -= 1
            t = out[c.name]
            try:
                t.times.append(_batch(c.run, t.batch))
            except Exception as err:  # noqa: BLE001
                t.error = f"{type(err).__name__}: {err}"
                plan[c.name] = 0
    return out


def fmt_time(s: float | None) -> str:
    """`1.23 µs`, `45.6 ms`, `2.10 s`."""
    if s is None or not math.isfinite(s):
        return "–"
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6), ("ns", 1e-9)):
        if s >= scale or unit == "ns":
            v = s / scale
            return f"{v:.3g} {unit}" if v < 100 else f"{v:.0f} {unit}"
    return f"{s:g} s"


def fmt_timing(t: Timing) -> str:
    """The median with its spread and number of repeats, or why there is none."""
    if t.error:
        return "failed"
    if t.estimated is not None:
        return f"not run (est. {fmt_time(t.estimated)})"
    if not t.ok:
        return "–"
    s = fmt_time(t.median)
    if len(t.times) >= 4:
        spread = 100 * t.spread
        s += f" ±{spread:.1f} %" if spread < 10 else f" ±{spread:.0f} %"
    elif len(t.times) == 1:
        s += " (1 run)"
    else:
        s += f" ({len(t.times)} runs)"
    return s


def fmt_ratio(peer: Timing, ours: Timing) -> str:
    """`peer / quadcart`, marked `~` when the peer's time is an estimate."""
    if not ours.ok:
        return "–"
    if peer.ok:
        return fmt_factor(peer.median / ours.median)
    if peer.estimated is not None:
        return "~" + fmt_factor(peer.estimated / ours.median)
    return "–"


def fmt_factor(x: float) -> str:
    if x >= 1e4:
        e = math.floor(math.log10(x))
        return f"{x / 10**e:.1f}·10^{e}×"
    if x >= 100:
        return f"{x:.0f}×"
    if x >= 10:
        return f"{x:.1f}×"
    return f"{x:.2f}×"


def fmt_num(x: float | None, digits: int = 2) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    if x == 0:
        return "0"
    if abs(x) >= 1e4 or abs(x) < 1e-3:
        return f"{x:.{digits}e}"
    return f"{x:.{digits + 1}g}"


def table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)
