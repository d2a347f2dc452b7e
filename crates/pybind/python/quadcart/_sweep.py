"""Monte-Carlo campaigns from Python: :func:`sweep` and its :class:`SweepResult`.

A campaign flies one scenario many times with perturbed fields (the
scenario's ``[sweep]`` section, ``docs/sweeps.md``). Run ``i`` is drawn from
the campaign's seed and ``i`` alone, so the table is the same bit for bit
whoever flies the runs: every core of this machine (the default, in Rust with
the GIL released), or the workers of an executor (Dask, Ray, a process pool),
which each rebuild the pickled :class:`quadcart.Campaign` and fly a chunk of
runs on one thread.

Only each run's summary is kept while the campaign flies; the runs ``keep=``
chooses are flown again afterwards, which gives the same flight (their summary
is checked against their row), and their logs or whole flights kept.
"""

from __future__ import annotations

import concurrent.futures
import importlib
import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, TextIO, TypedDict, Union, cast

import numpy as np
from numpy.typing import NDArray

from ._checks import _is_integer, _type_name
from ._core import Campaign, FlightResult, QuadcartError, Scenario, _describe_sweep

if TYPE_CHECKING:
    from ._core import _Description, _Perturbation

__all__ = ["SweepResult", "sweep"]

_Table = dict[str, NDArray[Any]]
_ScenarioArg = Union[Mapping[str, Any], Scenario, str, "os.PathLike[str]"]
_Limits = Union[Mapping[str, float], Sequence[tuple[str, float]], None]

_CHUNKS = 64
"""How many chunks an executor's campaign is cut into (fewer for fewer runs):
enough for every worker of a cluster to stay busy while the last chunks run."""

_MAX_CHUNK = 256
"""The most runs in one chunk, so that progress is reported often enough."""


class Keep(TypedDict, total=False):
    """What ``keep=`` of :func:`sweep` takes: ``log_dir`` (write the kept runs' MCAP logs
    there), ``worst`` (keep that many of the runs that flew, those with the largest
    ``metric``), ``metric`` (a numeric column of the table, default ``"tracking_rmse_m"``),
    ``runs`` (keep these runs too)."""

    log_dir: str | os.PathLike[str]
    worst: int
    metric: str
    runs: Sequence[int]


class _Submits(Protocol):
    """An executor of ``concurrent.futures`` (or Dask's ``Client``): ``submit`` returns a future."""

    def submit(self, fn: Callable[..., Any], /, *args: Any) -> Any: ...


class _Maps(Protocol):
    """A ``multiprocessing.Pool``-like object (Ray's): ``map`` over an iterable of jobs."""

    def map(self, fn: Callable[[Any], Any], iterable: Iterable[Any], /) -> Any: ...


_KEEP_KEYS = ("log_dir", "worst", "metric", "runs")


class SweepResult:
    """What :func:`sweep` returns.

    Attributes
    ----------
    table
        One row per run, in index order, as a dict of numpy columns: ``index`` and
        ``seed`` (int64), every drawn value (a vector field's elements as
        ``path[k]``), every summary metric (``tracking_rmse_m``, ``tracking_max_m``,
        ``attitude_error_max_deg``, ``corridor_violation_max_m``, ``saturation_s``,
        ``sim_s``), ``<parameter>.estimate``, ``.std`` and ``.error_pct`` for each
        estimated parameter (float64, NaN where a run failed), and ``error``
        (str: why the run failed, ``""`` for a run that flew). The wall-clock
        figures of the runs are not in it (they differ between two flights of the
        same campaign); :attr:`wall_s` is the campaign's.
    campaign
        The :class:`quadcart.Campaign` that was flown (``campaign.scenario(i)`` is
        run ``i``'s scenario, ``campaign.fly(i)`` flies it again).
    wall_s
        Wall-clock time of the campaign, s (the runs, not the kept runs' second flight).
    flights
        Without ``keep["log_dir"]``: the kept runs' :class:`quadcart.FlightResult`, by index.
    logs
        With ``keep["log_dir"]``: the kept runs' MCAP logs, by index.
    """

    def __init__(
        self,
        table: _Table,
        campaign: Campaign,
        wall_s: float,
        flights: dict[int, FlightResult],
        logs: dict[int, Path],
    ) -> None:
        self.table = table
        self.campaign = campaign
        self.wall_s = wall_s
        self.flights = flights
        self.logs = logs

    @property
    def runs(self) -> int:
        """Number of runs."""
        return len(self.table["index"])

    @property
    def drawn_columns(self) -> list[str]:
        """The drawn values' columns of :attr:`table`."""
        return self.campaign.drawn_columns

    def _failed(self) -> NDArray[np.bool_]:
        return cast(NDArray[np.bool_], self.table["error"] != "")

    def describe(self, limits: _Limits = None) -> _Description:
        """Percentiles of every metric over the runs that flew, and the share of all runs
        past each limit, as ``quadcart sweep`` reports them (the same Rust code).

        ``limits`` is a dict ``{metric: above}`` or a list of ``(metric, above)`` pairs,
        each metric a numeric column of :attr:`table`; a run counts against a limit when
        its value is above it, and a failed run counts against every limit. By default:
        ``tracking_max_m`` > 0.1 m, ``attitude_error_max_deg`` > 10°,
        ``corridor_violation_max_m`` > 0.05 m and ``saturation_s`` > 0.5 s.

        Returns a dict: ``runs``, ``failed``, ``failed_share``; ``metrics``, a list of
        ``{metric, min, p5, p50, p95, max, mean}`` (linear interpolation between order
        statistics, as numpy's default; NaN where no run flew); ``past``, a list of
        ``{metric, above, share}`` (share from 0 to 1); ``text``, all of it as the
        plain-text table the command prints."""
        return _describe_sweep(self.table, limits)

    def failures(self) -> _Table:
        """The runs that failed, as columns: ``index``, ``seed``, the drawn values, ``error``."""
        failed = self._failed()
        names = ["index", "seed", *self.drawn_columns, "error"]
        return {name: self.table[name][failed] for name in names}

    def to_pandas(self) -> Any:
        """:attr:`table` as a ``pandas.DataFrame`` (one row per run); needs pandas."""
        try:
            pandas = importlib.import_module("pandas")
        except ImportError as err:
            raise ImportError(
                "SweepResult.to_pandas needs pandas, which is not installed: pip install pandas"
            ) from err
        return pandas.DataFrame(self.table)

    def __len__(self) -> int:
        return self.runs

    def __repr__(self) -> str:
        failed = int(np.count_nonzero(self._failed()))
        parts = [f"runs={self.runs}", f"failed={failed}", f"wall_s={self.wall_s:.3g}"]
        flown = self.table["tracking_rmse_m"][~self._failed()]
        if len(flown):
            p50, p95 = np.percentile(flown, [50, 95])
            parts.append(f"tracking_rmse_m p50={p50:.3g} p95={p95:.3g}")
        if self.logs:
            parts.append(f"logs={len(self.logs)}")
        if self.flights:
            parts.append(f"flights={len(self.flights)}")
        return f"SweepResult({', '.join(parts)})"


# ---- progress ----------------------------------------------------------------------------


class _Bar:
    """A one-line progress bar on a stream: count, share, rate and time left,
    redrawn at most every 0.1 s on a terminal (every 10 s elsewhere, one line each)."""

    def __init__(self, total: int, stream: TextIO) -> None:
        self.total = total
        self.stream = stream
        self.started = time.perf_counter()
        self.drawn = -math.inf
        self.done = 0
        self.terminal = bool(getattr(stream, "isatty", lambda: False)())

    def update_to(self, done: int) -> None:
        self.done = done
        now = time.perf_counter()
        if now - self.drawn >= (0.1 if self.terminal else 10.0):
            self.drawn = now
            self._draw(now, end="\r" if self.terminal else "\n")

    def _draw(self, now: float, end: str) -> None:
        elapsed = now - self.started
        rate = self.done / elapsed if elapsed > 0 else 0.0
        share = self.done / self.total if self.total else 1.0
        filled = int(24 * share)
        left = f"{(self.total - self.done) / rate:.0f} s left" if rate > 0 else "? s left"
        if self.done == self.total:
            left = f"{elapsed:.1f} s"
        line = f"sweep |{'#' * filled}{'.' * (24 - filled)}| {self.done}/{self.total} {100 * share:3.0f}% [{rate:.1f} runs/s, {left}]"
        self.stream.write(line + end)
        self.stream.flush()

    def close(self) -> None:
        self._draw(time.perf_counter(), end="\n")


class _Tqdm:
    """The same with tqdm, where it is installed."""

    def __init__(self, bar: Any) -> None:
        self.bar = bar

    def update_to(self, done: int) -> None:
        self.bar.update(done - self.bar.n)

    def close(self) -> None:
        self.bar.close()


class _Silent:
    def update_to(self, done: int) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(total: int, shown: bool) -> _Bar | _Tqdm | _Silent:
    if not shown:
        return _Silent()
    try:
        tqdm = importlib.import_module("tqdm")
    except ImportError:
        return _Bar(total, sys.stderr)
    return _Tqdm(tqdm.tqdm(total=total, unit="run", desc="sweep", file=sys.stderr))


# ---- running the chunks ----------------------------------------------------------------------


def _fly_chunk(campaign: Campaign, indices: Sequence[int], workers: int = 1) -> _Table:
    """Flies ``indices`` of ``campaign`` (on ``workers`` threads): what an executor's worker runs.
    Module-level and free of state, so that it pickles by name."""
    return campaign.run(indices, workers=workers)


def _fly_packed(job: tuple[Campaign, Sequence[int], int]) -> _Table:
    """:func:`_fly_chunk` of one argument, for ``Pool.map``."""
    return _fly_chunk(*job)


def _chunks(runs: int) -> list[list[int]]:
    size = max(1, min(_MAX_CHUNK, math.ceil(runs / _CHUNKS)))
    return [list(range(start, min(start + size, runs))) for start in range(0, runs, size)]


def _chunk_table(part: object, columns: Sequence[str], source: str) -> _Table:
    """What the executor's ``source`` gave for a chunk, checked to be a chunk's table."""
    if not isinstance(part, Mapping):
        raise QuadcartError(f"`executor`: its {source} gave {_type_name(part)} for a chunk, not the chunk's table (a dict)")
    missing = [name for name in columns if name not in part]
    if missing:
        raise QuadcartError(f"`executor`: its {source} gave a chunk's table without the column {missing[0]!r}")
    return cast(_Table, part)


def _on_executor(executor: Any, campaign: Campaign, workers: int, advance: Callable[[int], None]) -> list[_Table]:
    """Flies every run of ``campaign`` in chunks on ``executor``; the chunks' tables as they come."""
    chunks = _chunks(campaign.runs)
    columns = campaign.columns
    parts: list[_Table] = []
    if callable(getattr(executor, "submit", None)):
        futures: list[Any] = []
        try:
            for chunk in chunks:
                future = executor.submit(_fly_chunk, campaign, chunk, workers)
                if not callable(getattr(future, "result", None)):
                    raise QuadcartError(f"`executor`: its submit returned {_type_name(future)}, not a future (with result())")
                futures.append(future)
            standard = all(isinstance(f, concurrent.futures.Future) for f in futures)
            ordered: Iterator[Any] = concurrent.futures.as_completed(futures) if standard else iter(futures)
            for future in ordered:
                part = _chunk_table(future.result(), columns, "submit")
                parts.append(part)
                advance(len(part["index"]))
        except BaseException:
            for future in futures:
                if callable(getattr(future, "cancel", None)):
                    future.cancel()
            raise
        return parts
    jobs = [(campaign, chunk, workers) for chunk in chunks]
    mapped = executor.imap_unordered(_fly_packed, jobs) if hasattr(executor, "imap_unordered") else executor.map(_fly_packed, jobs)
    try:
        parts_in = iter(mapped)
    except TypeError:
        raise QuadcartError(f"`executor`: its map returned {_type_name(mapped)}, not an iterable of the chunks' tables") from None
    for part in parts_in:
        checked = _chunk_table(part, columns, "map")
        parts.append(checked)
        advance(len(checked["index"]))
    return parts


def _merged(parts: list[_Table], columns: list[str]) -> _Table:
    """The chunks' tables as one, in index order."""
    if not parts:
        raise QuadcartError("internal error: the executor returned no chunks")
    table = {name: np.concatenate([part[name] for part in parts]) for name in columns}
    order = np.argsort(table["index"], kind="stable")
    return {name: column[order] for name, column in table.items()}


# ---- checking the arguments ------------------------------------------------------------------


def _check_executor(executor: object) -> None:
    if executor is not None and not (callable(getattr(executor, "submit", None)) or callable(getattr(executor, "map", None))):
        raise QuadcartError(
            f"`executor`: expected a concurrent.futures.Executor (with submit, such as "
            f"dask.distributed.Client(...).get_executor() or ProcessPoolExecutor) or a Pool "
            f"(with map, such as ray.util.multiprocessing.Pool), got {_type_name(executor)}"
        )


def _check_workers(workers: object) -> int | None:
    if workers is None:
        return None
    if not _is_integer(workers) or int(cast(int, workers)) < 0:
        shown = _type_name(workers) if not _is_integer(workers) else str(workers)
        raise QuadcartError(f"`workers`: expected a whole number of threads (0: one per core), got {shown}")
    return int(cast(int, workers))


class _Kept(TypedDict):
    log_dir: Path | None
    worst: int
    metric: str
    runs: list[int]


def _check_keep(keep: object) -> _Kept:
    kept: _Kept = {"log_dir": None, "worst": 0, "metric": "tracking_rmse_m", "runs": []}
    if keep is None:
        return kept
    if not isinstance(keep, Mapping):
        raise QuadcartError(f"`keep`: expected a dict (log_dir, worst, metric, runs), got {_type_name(keep)}")
    for key in keep:
        if key not in _KEEP_KEYS:
            raise QuadcartError(f"`keep`: unknown key {key!r} (expected {', '.join(_KEEP_KEYS)})")
    if "log_dir" in keep:
        log_dir = keep["log_dir"]
        if not isinstance(log_dir, (str, os.PathLike)):
            raise QuadcartError(f"`keep['log_dir']`: expected a path (str or os.PathLike), got {_type_name(log_dir)}")
        directory = Path(log_dir)
        if directory.exists() and not directory.is_dir():
            raise QuadcartError(f"`keep['log_dir']`: {os.fspath(log_dir)} is a file, not a directory")
        kept["log_dir"] = directory
    if "worst" in keep:
        worst = keep["worst"]
        if not _is_integer(worst) or int(worst) < 0:
            shown = _type_name(worst) if not _is_integer(worst) else str(worst)
            raise QuadcartError(f"`keep['worst']`: expected a number of runs, 0 or more, got {shown}")
        kept["worst"] = int(worst)
    if "metric" in keep:
        if not isinstance(keep["metric"], str):
            raise QuadcartError(f"`keep['metric']`: expected a column name (str), got {_type_name(keep['metric'])}")
        kept["metric"] = keep["metric"]
    if "runs" in keep:
        runs = keep["runs"]
        if isinstance(runs, (str, bytes)) or not isinstance(runs, (Sequence, np.ndarray)):
            raise QuadcartError(f"`keep['runs']`: expected a list of run indices, got {_type_name(runs)}")
        for index in runs:
            if not _is_integer(index) or int(index) < 0:
                shown = _type_name(index) if not _is_integer(index) else str(index)
                raise QuadcartError(f"`keep['runs']`: expected run indices (whole numbers), got {shown}")
        kept["runs"] = sorted({int(index) for index in runs})
    return kept


def _check_keep_against(kept: _Kept, campaign: Campaign) -> None:
    """What ``keep`` names exists in ``campaign``."""
    numeric = [c for c in campaign.columns if c not in ("index", "seed", "error")]
    if kept["metric"] not in numeric:
        raise QuadcartError(
            f"`keep['metric']`: {kept['metric']!r} is not a column of the table "
            "(a summary metric such as tracking_rmse_m, or a parameter's <name>.error_pct)"
        )
    past = [i for i in kept["runs"] if i >= campaign.runs]
    if past:
        raise QuadcartError(f"`keep['runs']`: run {past[0]} is past the campaign's {campaign.runs} runs")


# ---- keeping chosen runs ------------------------------------------------------------------------


def _chosen(table: _Table, kept: _Kept) -> list[int]:
    """The indices of the kept runs: the worst that flew by the metric, and those named."""
    chosen = set(kept["runs"])
    if kept["worst"]:
        values = table[kept["metric"]]
        flown = np.flatnonzero(~np.isnan(values))
        # Largest first; ties in index order.
        order = flown[np.argsort(-values[flown], kind="stable")]
        chosen.update(int(table["index"][k]) for k in order[: kept["worst"]])
    return sorted(chosen)


def _summary_value(summary: Mapping[str, Any], column: str) -> float:
    """The value of the table's ``column`` in a flight's summary."""
    if column in summary:
        return float(summary[column])
    name, _, what = column.rpartition(".")
    parameter = summary["parameters"].get(name)
    return math.nan if parameter is None else float(parameter[what])


def _check_same(flight: FlightResult, table: _Table, row: int, columns: Sequence[str]) -> None:
    """That a run flown again has the summary of its row, bit for bit."""
    summary = cast(Mapping[str, Any], flight.summary)
    for column in columns:
        again = np.float64(_summary_value(summary, column))
        first = np.float64(table[column][row])
        if again.view(np.uint64) != first.view(np.uint64) and not (np.isnan(again) and np.isnan(first)):
            index = int(table["index"][row])
            raise QuadcartError(
                f"internal error: run {index} flown again gave {column} = {again!r}, "
                f"its row {first!r}: the campaign is not deterministic"
            )


def _keep(campaign: Campaign, table: _Table, kept: _Kept) -> tuple[dict[int, FlightResult], dict[int, Path]]:
    chosen = _chosen(table, kept)
    metrics = [c for c in campaign.columns if c not in ("index", "seed", "error", *campaign.drawn_columns)]
    rows = {int(index): k for k, index in enumerate(table["index"])}
    flights: dict[int, FlightResult] = {}
    logs: dict[int, Path] = {}
    log_dir = kept["log_dir"]
    if log_dir is not None and chosen:
        log_dir.mkdir(parents=True, exist_ok=True)
    for index in chosen:
        row = rows[index]
        if table["error"][row]:
            continue  # a failed run: nothing to keep (its error is in the table)
        path = None if log_dir is None else log_dir / f"run-{index:06d}.mcap"
        flight = campaign.fly(index, log=path)
        _check_same(flight, table, row, metrics)
        if path is None:
            flights[index] = flight
        else:
            logs[index] = path
    return flights, logs


# ---- the campaign ------------------------------------------------------------------------------


def sweep(
    scenario: _ScenarioArg,
    *,
    runs: int | None = None,
    seed: int | None = None,
    perturb: Mapping[str, _Perturbation] | Mapping[str, Any] | None = None,
    executor: _Submits | _Maps | None = None,
    workers: int | None = None,
    keep: Keep | Mapping[str, Any] | None = None,
    progress: bool = True,
) -> SweepResult:
    """Flies a Monte-Carlo campaign of ``scenario`` and returns its table (``docs/sweeps.md``).

    Parameters
    ----------
    scenario
        A dict in the scenario file's schema, a :class:`quadcart.Scenario`, or the
        path of a scenario TOML file (a relative vehicle path resolves against its
        directory). Its ``[sweep]`` section (``sweep`` key) gives the campaign.
    runs, seed, perturb
        Replace the ``[sweep]`` section's values (``perturb`` the whole table: a dict
        dotted path → ``{"uniform": [low, high]}``, ``{"normal": [mean, std]}``,
        ``{"log_uniform": [low, high]}`` or ``{"choice": [a, b, ...]}``). Without a
        ``[sweep]`` section, ``runs`` is needed (seed 0, nothing perturbed by default).
    executor
        ``None``: every run here, on ``workers`` threads (default: one per core), in
        Rust with the GIL released. Else a ``concurrent.futures.Executor`` (with
        ``submit``: ``dask.distributed.Client(...).get_executor()``,
        ``ProcessPoolExecutor``) or a Pool (with ``map``:
        ``ray.util.multiprocessing.Pool``, ``multiprocessing.Pool``): the runs go in
        chunks of up to 256, each flown by one call of a module-level function that
        rebuilds the pickled campaign, on ``workers`` threads (default 1). The
        table is the local one, bit for bit.
    keep
        Runs to keep whole, flown again after the campaign (which gives the same
        flights: each one's summary is checked against its row):
        ``{"worst": n}`` the ``n`` runs that flew with the largest ``metric``
        (``"metric"``, default ``"tracking_rmse_m"``, any numeric column), and
        ``{"runs": [i, ...]}`` those runs (a failed one is skipped: its error is in the
        table). With ``"log_dir"``, the directory is created if needed and each kept
        run's MCAP log written to ``<log_dir>/run-<index:06d>.mcap`` (six digits, more
        past a million runs), an existing file of that name replaced; nothing else is
        written, and :attr:`SweepResult.logs` maps each index to its file. Without it,
        :attr:`SweepResult.flights` holds the kept runs' :class:`quadcart.FlightResult`.
    progress
        A progress bar on stderr (the count, the rate and the time left): tqdm's where
        tqdm is installed, else a one-line bar. Nothing is printed with ``False``.

    Returns a :class:`SweepResult`. A :class:`quadcart.QuadcartError` (a
    :class:`quadcart.SimError` for the scenario and the campaign) before anything
    flies for a bad argument: an unknown path or a bad distribution (naming the
    path), no ``runs`` anywhere, an unknown ``keep`` key, a negative ``worst``, a
    ``workers`` that is not a whole number, an ``executor`` with neither ``submit``
    nor ``map``. A draw that makes a run invalid (a negative mass) is that run's
    ``error``; the other runs fly. Ctrl-C stops the campaign (the runs in flight
    finish) and raises ``KeyboardInterrupt``.
    """
    _check_executor(executor)
    threads = _check_workers(workers)
    kept = _check_keep(keep)
    if not isinstance(progress, bool):
        raise QuadcartError(f"`progress`: expected True or False, got {_type_name(progress)}")
    campaign = Campaign(scenario, runs=runs, seed=seed, perturb=perturb)
    _check_keep_against(kept, campaign)

    bar = _progress(campaign.runs, progress)
    started = time.perf_counter()
    try:
        if executor is None:
            table = campaign.run(
                workers=0 if threads is None else threads, progress_callback=bar.update_to if progress else None
            )
        else:
            done = 0

            def advance(count: int) -> None:
                nonlocal done
                done += count
                bar.update_to(done)

            parts = _on_executor(executor, campaign, 1 if threads is None else threads, advance)
            table = _merged(parts, campaign.columns)
    finally:
        bar.close()
    wall_s = time.perf_counter() - started
    if len(table["index"]) != campaign.runs:
        raise QuadcartError(
            f"internal error: the executor returned {len(table['index'])} rows for {campaign.runs} runs"
        )
    wrong = np.flatnonzero(table["index"] != np.arange(campaign.runs))
    if len(wrong):
        row = int(wrong[0])
        raise QuadcartError(
            f"`executor`: the chunks it returned do not hold runs 0 to {campaign.runs - 1} once each "
            f"(row {row} is run {int(table['index'][row])})"
        )
    flights, logs = _keep(campaign, table, kept)
    return SweepResult(table, campaign, wall_s, flights, logs)
