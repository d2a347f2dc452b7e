"""Cases of the Monte-Carlo campaigns (issue #18, ``docs/sweeps.md``).

``quadcart.sweep`` and its ``SweepResult`` (``describe``, ``failures``,
``to_pandas``), ``quadcart.Campaign`` (constructor, ``scenario``, ``fly``,
``run``, ``to_json``/``from_json``) and ``quadcart.plot.sweep``. Every
campaign is the default mission cut to 0.3 s, 2 to 5 runs, so that the
whole area adds a few seconds.

Bad distributions, paths, counts, executors and ``keep`` entries must be a
clear error before anything flies; a draw that makes a run invalid must be
that run's ``error`` (naming the field), never the campaign's. An
executor's or a progress callback's own exception is raised as it is
(:func:`_raises`).
"""

from __future__ import annotations

import importlib.util
import pickle
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

import quadcart as _quadcart
from quadcart import plot as _plot  # noqa: F401 - imports quadcart.plot

from .files import Files
from .harness import _LONG_NUMBER, Case, Expect
from .values import DEEP_DICT, SELF_LIST, Bad, Dict, Flag, Int, Kind, Target, mutate

# Called with deliberately wrong types, which the stubs would reject.
quadcart: Any = _quadcart

DURATION = 0.3
MASS = "controller.model_error.mass"
COM = "controller.model_error.centre_of_mass"
PERTURB: dict[str, Any] = {MASS: {"uniform": [0.8, 1.2]}, COM: {"normal": [[0, 0, 0], [0.005, 0.005, 0.0]]}}
TABLE = ("table",)
"""A SweepResult's table holds NaN where a run failed (documented)."""


def mission(**sweep: Any) -> dict[str, Any]:
    """The default mission cut to :data:`DURATION`, with ``sweep`` as its [sweep] section if given."""
    scenario: dict[str, Any] = quadcart.Scenario.default().to_dict()
    scenario["duration"] = DURATION
    if sweep:
        scenario["sweep"] = sweep
    return scenario


@dataclass(frozen=True)
class Listed:
    """A parameter whose bad values are listed by hand (a seed: 2^63 is valid, 2^64 not)."""

    values: tuple[Bad, ...]

    def bads(self) -> list[Bad]:
        return list(self.values)


def _raises(kind: type[BaseException], text: str, call: Callable[[], Any]) -> str:
    """``call`` must raise ``kind`` with ``text`` in its message (the caller's own
    exception, raised as it is); anything else is reported as a wrong outcome."""
    try:
        call()
    except kind as err:
        if text not in str(err):
            raise AssertionError(f"{kind.__name__} without {text!r}: {err}") from err
        return "raised as expected"
    raise AssertionError(f"did not raise {kind.__name__}")


def _short(text: str) -> None:
    if _LONG_NUMBER.search(text):
        raise AssertionError(f"a number printed in full: {text[:200]}")


# ---- quadcart.sweep ----------------------------------------------------------------------


_DISTRIBUTIONS: tuple[tuple[str, dict[Any, Any], str], ...] = (
    ("unknown_path", {"controler.model_error.mass": {"uniform": [0.8, 1.2]}}, "controler.model_error.mass"),
    ("typo_leaf", {"controller.model_error.masss": {"uniform": [0.8, 1.2]}}, "masss"),
    ("a_table", {"controller.model_error": {"uniform": [0.8, 1.2]}}, "controller.model_error"),
    ("string_field", {"name": {"uniform": [0.0, 1.0]}}, "name"),
    ("enum_field", {"controller.mode": {"choice": [1.0]}}, "controller.mode"),
    ("index_past_list", {"trajectory.waypoints[99]": {"uniform": [0.0, 1.0]}}, "trajectory.waypoints[99]"),
    ("index_past_vector", {"trajectory.waypoints[1][9]": {"uniform": [0.0, 1.0]}}, "trajectory.waypoints[1][9]"),
    ("negative_index", {"trajectory.waypoints[-1]": {"uniform": [0.0, 1.0]}}, "trajectory.waypoints[-1]"),
    ("unclosed_bracket", {"trajectory.waypoints[1": {"uniform": [0.0, 1.0]}}, "trajectory.waypoints[1"),
    ("empty_path", {"": {"uniform": [0.0, 1.0]}}, 'perturb.""'),
    ("empty_component", {"imu..gyro_noise_density": {"uniform": [0.0, 1.0]}}, "imu..gyro_noise_density"),
    ("path_not_str", {1: {"uniform": [0.0, 1.0]}}, "perturb"),
    ("unknown_kind", {MASS: {"gaussian": [1.0, 0.1]}}, MASS),
    ("two_kinds", {MASS: {"uniform": [0.8, 1.2], "normal": [1.0, 0.1]}}, MASS),
    ("no_kind", {MASS: {}}, MASS),
    ("number", {MASS: 1.0}, MASS),
    ("string_parameters", {MASS: {"uniform": ["a", "b"]}}, MASS),
    ("three_parameters", {MASS: {"uniform": [0.8, 1.0, 1.2]}}, MASS),
    ("one_parameter", {MASS: {"normal": [1.0]}}, MASS),
    ("uniform_nan", {MASS: {"uniform": [float("nan"), 1.2]}}, MASS),
    ("uniform_inf", {MASS: {"uniform": [0.8, float("inf")]}}, MASS),
    ("uniform_low_above_high", {MASS: {"uniform": [1.2, 0.8]}}, MASS),
    ("uniform_huge_low_above_high", {MASS: {"uniform": [1e300, 1.2]}}, MASS),
    ("normal_negative_std", {MASS: {"normal": [1.0, -0.1]}}, MASS),
    ("normal_huge_negative_std", {MASS: {"normal": [1.0, -1e300]}}, MASS),
    ("normal_nan_mean", {MASS: {"normal": [float("nan"), 0.1]}}, MASS),
    ("log_uniform_zero_low", {MASS: {"log_uniform": [0.0, 2.0]}}, MASS),
    ("log_uniform_negative", {MASS: {"log_uniform": [-1.0, 2.0]}}, MASS),
    ("log_uniform_low_above_high", {MASS: {"log_uniform": [2.0, 0.5]}}, MASS),
    ("choice_empty", {MASS: {"choice": []}}, MASS),
    ("choice_nan", {MASS: {"choice": [float("nan")]}}, MASS),
    ("choice_inf", {MASS: {"choice": [1.0, float("-inf")]}}, MASS),
    ("vector_parameter_for_scalar", {MASS: {"uniform": [[0.8, 0.9], [1.0, 1.1]]}}, MASS),
    ("vector_too_short", {COM: {"normal": [[0.0, 0.0], [0.01, 0.01]]}}, COM),
    ("vector_too_long", {COM: {"uniform": [[0.0] * 4, [0.01] * 4]}}, COM),
    ("vector_choice_wrong_length", {COM: {"choice": [[0.0, 0.0]]}}, COM),
    ("integer_field_uniform", {"trajectory.corridor_samples": {"uniform": [5, 10]}}, "trajectory.corridor_samples"),
    ("integer_field_fraction", {"trajectory.corridor_samples": {"choice": [1.5]}}, "trajectory.corridor_samples"),
    ("self_list_parameters", {MASS: {"uniform": SELF_LIST}}, MASS),
    ("deep_distribution", {MASS: DEEP_DICT}, MASS),
)
"""Bad ``perturb`` tables: (label, table, what the message must name)."""


_RUNS = Int(low=1, high=100_000_000)
_SEED = Listed((
    Bad("negative", -1),
    Bad("u64_overflow", 2**64),
    Bad("huge", 10**30),
    Bad("u64_max", 2**64 - 1, "finite"),
    Bad("fraction", 1.5, type_error_ok=True),
    Bad("float_nan", float("nan"), type_error_ok=True),
    Bad("true", True, type_error_ok=True),
    Bad("str", "7", type_error_ok=True),
    Bad("list", [7], type_error_ok=True),
))
_WORKERS = Listed((
    Bad("negative", -1),
    Bad("huge", 10**30),
    # More threads than runs: the campaign uses one per run.
    Bad("many", 10**6, "finite"),
    Bad("fraction", 1.5, type_error_ok=True),
    Bad("float_nan", float("nan"), type_error_ok=True),
    Bad("true", True, type_error_ok=True),
    Bad("str", "2", type_error_ok=True),
))
_KEEP = {"worst": 1, "metric": "tracking_rmse_m", "runs": [0]}


class _SubmitRaises:
    def submit(self, fn: Any, *args: Any) -> Any:
        raise RuntimeError("the executor is down")


class _MapRaises:
    def map(self, fn: Any, jobs: Any) -> Any:
        raise RuntimeError("the pool is down")


class _SubmitsNone:
    def submit(self, fn: Any, *args: Any) -> None:
        return None


class _MapsNone:
    def map(self, fn: Any, jobs: Any) -> list[None]:
        return [None for _ in jobs]


class _MapsAnInt:
    def map(self, fn: Any, jobs: Any) -> int:
        return 1


class _MapsEmptyDicts:
    def map(self, fn: Any, jobs: Any) -> list[dict[str, Any]]:
        return [{} for _ in jobs]


class _MapsNothing:
    def map(self, fn: Any, jobs: Any) -> list[Any]:
        return []


class _MapsTheFirstChunkOnly:
    """As many tables as chunks, each the first chunk's: the right count of rows, run 0 thrice."""

    def map(self, fn: Any, jobs: Any) -> list[Any]:
        jobs = list(jobs)
        return [fn(jobs[0]) for _ in jobs]


class _SubmitNotCallable:
    submit = 1


class _InlineMap:
    """A Pool that flies each chunk here, in order."""

    def map(self, fn: Any, jobs: Any) -> list[Any]:
        return [fn(job) for job in jobs]


class _ResultRaises:
    class _Future:
        def result(self) -> Any:
            raise ValueError("the chunk failed on its worker")

        def cancel(self) -> bool:
            return False

    def submit(self, fn: Any, *args: Any) -> Any:
        return self._Future()


def _thread_pool() -> Any:
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=2) as pool:
        return quadcart.sweep(mission(), runs=3, executor=pool, progress=False)


def sweep_targets(files: Files) -> Iterator[Target]:
    good = {"scenario": mission(), "runs": 3, "seed": 7, "perturb": PERTURB, "progress": False}
    kinds: dict[str, Kind] = {
        "runs": _RUNS,
        "seed": _SEED,
        "perturb": Dict(PERTURB, optional=True),
        "workers": _WORKERS,
        "keep": Dict(_KEEP, optional=True),
        "progress": Flag(),
    }
    yield Target("sweep", "sweep", quadcart.sweep, good, kinds, allow_nonfinite=TABLE)


_MISSION = object()
"""``scenario=`` of :func:`_sweep` left out: the short mission."""


def _sweep(scenario: Any = _MISSION, **options: Any) -> Any:
    """``quadcart.sweep`` of the short mission, 3 runs of :data:`PERTURB`, quietly, with ``options``."""
    args = {"runs": 3, "seed": 7, "perturb": PERTURB, "progress": False, **options}
    return quadcart.sweep(mission() if scenario is _MISSION else scenario, **args)


def _invalidating(perturb: Mapping[str, Any], runs: int, field: str, seed: int = 3) -> dict[str, Any]:
    """A campaign whose draws make some runs invalid: each failed run's error names
    ``field`` (in short), its metrics are NaN, the others flew; returns the counts."""
    result = quadcart.sweep(mission(), runs=runs, seed=seed, perturb=perturb, progress=False)
    table = result.table
    failed = table["error"] != ""
    if not failed.any():
        raise AssertionError("no run failed: the case tests nothing")
    for k in np.flatnonzero(failed):
        error = str(table["error"][k])
        if f"`{field}`" not in error:
            raise AssertionError(f"run {k}'s error does not name `{field}`: {error}")
        _short(error)
        if not np.isnan(table["tracking_rmse_m"][k]):
            raise AssertionError(f"failed run {k} has a tracking error")
    if not np.all(np.isfinite(table["tracking_rmse_m"][~failed])):
        raise AssertionError("a run that flew has a non-finite metric")
    description = result.describe()
    _short(description["text"])
    failures = result.failures()
    if len(failures["index"]) != int(failed.sum()):
        raise AssertionError("failures() does not list every failed run")
    return {"runs": runs, "failed": int(failed.sum()), "described_failed": description["failed"]}


def sweep_extra(files: Files) -> Iterator[Case]:
    for label, perturb, name in _DISTRIBUTIONS:
        yield Case(f"sweep/perturb={label}", "sweep", partial(_sweep, perturb=perturb), "error", names=(name,),
                   argument="perturb", type_error_ok=label in ("self_list_parameters", "deep_distribution"))
    # No [sweep] anywhere and no runs=; runs=10**8 + 1; replacing the section's values.
    yield Case("sweep/no_runs_anywhere", "sweep", lambda: quadcart.sweep(mission(), progress=False), "error",
               names=("runs",))
    yield Case("sweep/section_replaced", "sweep",
               lambda: quadcart.sweep(mission(runs=50, seed=1, perturb=PERTURB), runs=2, seed=2, perturb={},
                                      progress=False), "finite")
    yield Case("sweep/section_bad_runs", "sweep", lambda: quadcart.sweep(mission(runs=0), progress=False), "error",
               names=("sweep.runs",))
    yield Case("sweep/progress=True", "sweep", lambda: _sweep(progress=True), "finite", allow_nonfinite=TABLE)
    bad_scenarios: dict[str, Any] = {"None": None, "int": 1, "list": [mission()], "empty_dict": {},
                                     "missing_file": files.path("no-such-campaign.toml"), "directory": files.root,
                                     "bytes": b"duration = 1"}
    for label, value in bad_scenarios.items():
        yield Case(f"sweep/scenario={label}", "sweep", partial(_sweep, scenario=value), "error",
                   names=("scenario", "trajectory", str(value)), type_error_ok=True, os_error_ok=True)
    toml = files.write("sweep-campaign.toml",
                       (f"duration = {DURATION}\n" + quadcart.Scenario.default().to_toml()
                        + "\n[sweep]\nruns = 2\nseed = 7\n[sweep.perturb]\n"
                        + f'"{MASS}" = {{ uniform = [0.8, 1.2] }}\n').encode())
    yield Case("sweep/scenario=toml_file", "sweep", lambda: quadcart.sweep(toml, progress=False), "finite")
    yield Case("sweep/scenario=toml_str_path", "sweep", lambda: quadcart.sweep(str(toml), progress=False), "finite")
    # Draws that make runs invalid: each run's error, never the campaign's.
    yield Case("sweep/draw_invalidates_mass", "sweep",
               partial(_invalidating, {MASS: {"uniform": [-1.0, 1.5]}}, 5, MASS), "finite")
    yield Case("sweep/draw_invalidates_noise", "sweep",
               partial(_invalidating, {"imu.gyro_noise_density": {"normal": [1e-4, 1.0]}}, 5,
                       "imu.gyro_noise_density"), "finite")
    yield Case("sweep/draw_invalidates_every_run", "sweep",
               partial(_invalidating, {"duration": {"uniform": [1e300, 1e300]}}, 2, "duration"), "finite")
    yield from _executor_cases()
    yield from _keep_cases(files)


def _executor_cases() -> Iterator[Case]:
    def case(label: str, executor: Any, expect: Expect = "error") -> Case:
        return Case(f"sweep/executor={label}", "sweep", lambda: _sweep(executor=executor), expect,
                    names=("executor",), allow_nonfinite=TABLE)

    for label, value in {"object": object(), "int": 1, "str": "dask", "submit_not_callable": _SubmitNotCallable(),
                         "submits_none": _SubmitsNone(), "maps_none": _MapsNone(), "maps_an_int": _MapsAnInt(),
                         "maps_empty_dicts": _MapsEmptyDicts(), "maps_nothing": _MapsNothing(),
                         "maps_the_first_chunk_only": _MapsTheFirstChunkOnly()}.items():
        yield case(label, value)
    yield case("inline_map", _InlineMap(), "finite")
    yield Case("sweep/executor=thread_pool", "sweep", _thread_pool, "finite")
    # The executor's own failures are raised as they are.
    yield Case("sweep/executor=submit_raises", "sweep",
               partial(_raises, RuntimeError, "the executor is down", lambda: _sweep(executor=_SubmitRaises())),
               "finite")
    yield Case("sweep/executor=map_raises", "sweep",
               partial(_raises, RuntimeError, "the pool is down", lambda: _sweep(executor=_MapRaises())), "finite")
    yield Case("sweep/executor=result_raises", "sweep",
               partial(_raises, ValueError, "the chunk failed", lambda: _sweep(executor=_ResultRaises())), "finite")


def _keep_cases(files: Files) -> Iterator[Case]:
    a_file = files.write("sweep-keep-file", b"not a directory")
    bad: dict[str, tuple[Any, Expect]] = {
        "worst_negative": ({"worst": -1}, "error"),
        "worst_fraction": ({"worst": 1.5}, "error"),
        "worst_true": ({"worst": True}, "error"),
        "worst_str": ({"worst": "1"}, "error"),
        "worst_huge": ({"worst": 10**30}, "finite"),  # every run that flew
        "metric_unknown": ({"worst": 1, "metric": "tracking"}, "error"),
        "metric_index": ({"worst": 1, "metric": "index"}, "error"),
        "metric_error": ({"worst": 1, "metric": "error"}, "error"),
        "metric_int": ({"worst": 1, "metric": 1}, "error"),
        "metric_a_parameter": ({"worst": 1, "metric": "cog_offset_x.error_pct"}, "finite"),
        "runs_past": ({"runs": [3]}, "error"),
        "runs_negative": ({"runs": [-1]}, "error"),
        "runs_fraction": ({"runs": [1.5]}, "error"),
        "runs_str": ({"runs": "01"}, "error"),
        "runs_int": ({"runs": 1}, "error"),
        "runs_repeated": ({"runs": [1, 1]}, "finite"),
        "runs_numpy": ({"runs": np.array([0, 2])}, "finite"),
        "log_dir_a_file": ({"log_dir": a_file, "worst": 1}, "error"),
        "log_dir_a_file_nothing_kept": ({"log_dir": a_file}, "error"),
        "log_dir_int": ({"log_dir": 1, "worst": 1}, "error"),
        "log_dir_bytes": ({"log_dir": b"runs", "worst": 1}, "error"),
        "log_dir_proc": ({"log_dir": "/proc/adversarial-runs", "worst": 1}, "error"),
        "log_dir_valid": ({"log_dir": files.path("sweep-kept-runs"), "worst": 1, "runs": [2]}, "finite"),
    }
    for label, (keep, expect) in bad.items():
        path = keep.get("log_dir") if isinstance(keep.get("log_dir"), (str, Path)) else None
        names = ("keep", *((str(path),) if path is not None else ()))
        yield Case(f"sweep/keep={label}", "sweep", partial(_sweep, keep=keep), expect, names=names,
                   type_error_ok=True, os_error_ok=path is not None, allow_nonfinite=TABLE)


# ---- quadcart.Campaign -------------------------------------------------------------------


def campaign_targets(campaign: Any) -> Iterator[Target]:
    good = {"scenario": mission(), "runs": 3, "seed": 7, "perturb": PERTURB}
    kinds: dict[str, Kind] = {"runs": _RUNS, "seed": _SEED, "perturb": Dict(PERTURB, optional=True),
                              "sweep": Dict({"runs": 3, "seed": 7, "perturb": PERTURB}, optional=True)}
    yield Target("sweep", "Campaign", quadcart.Campaign, good, kinds, names={"sweep": ("sweep",)})
    index = Int(high=campaign.runs - 1)
    yield Target("sweep", "Campaign.scenario", campaign.scenario, {"index": 1}, {"index": index})
    yield Target("sweep", "Campaign.fly", campaign.fly, {"index": 1}, {"index": index})


def _run_indices(campaign: Any) -> Iterator[Case]:
    bad: dict[str, tuple[Any, Expect]] = {
        "past": ([0, campaign.runs], "error"), "repeated": ([1, 0, 1], "error"), "negative": ([-1], "error"),
        "fraction": ([1.5], "error"), "true": ([True], "error"), "huge": ([10**30], "error"),
        "str": ("01", "error"), "int": (1, "error"), "float_array": (np.array([0.0]), "error"),
        "nan": ([float("nan")], "error"), "self_list": (SELF_LIST, "error"),
        "empty": ([], "finite"), "reversed": ([2, 0], "finite"), "numpy": (np.array([1, 2]), "finite"),
        "tuple": ((0,), "finite"), "range": (range(3), "finite"),
    }
    for label, (indices, expect) in bad.items():
        yield Case(f"Campaign.run/indices={label}", "sweep", partial(campaign.run, indices, workers=1), expect,
                   names=("indices", "index"), type_error_ok=True)
    for label, workers in (("negative", -1), ("fraction", 1.5), ("huge", 10**30), ("true", True), ("str", "1")):
        yield Case(f"Campaign.run/workers={label}", "sweep", partial(campaign.run, [0], workers=workers), "error",
                   names=("workers",), type_error_ok=True)
    yield Case("Campaign.run/workers=many", "sweep", partial(campaign.run, [0, 1], workers=10**6), "finite")
    for label, callback in (("int", 1), ("str", "print")):
        yield Case(f"Campaign.run/progress_callback={label}", "sweep",
                   partial(campaign.run, progress_callback=callback), "error", names=("progress_callback",),
                   type_error_ok=True)

    def boom(done: int) -> None:
        raise ValueError("the callback failed")

    yield Case("Campaign.run/progress_callback=raises", "sweep",
               partial(_raises, ValueError, "the callback failed", partial(campaign.run, progress_callback=boom)),
               "finite")
    yield Case("Campaign.run/progress_callback=no_argument", "sweep",
               partial(_raises, TypeError, "positional argument", partial(campaign.run, progress_callback=lambda: 1)),
               "finite")
    yield Case("Campaign.run/progress_callback=returns_junk", "sweep",
               partial(campaign.run, progress_callback=lambda done: object()), "finite")


def campaign_extra(campaign: Any, files: Files) -> Iterator[Case]:
    yield from _run_indices(campaign)
    yield Case("Campaign.run/valid", "sweep", campaign.run, "finite")
    yield Case("Campaign.properties/valid", "sweep",
               lambda: (campaign.columns, campaign.drawn_columns, campaign.sweep, campaign.runs, campaign.seed,
                        repr(campaign)), "finite")
    yield Case("Campaign.to_json/round_trip", "sweep",
               lambda: quadcart.Campaign.from_json(campaign.to_json()).run([0]), "finite")
    yield Case("Campaign/pickle", "sweep", lambda: pickle.loads(pickle.dumps(campaign)).run([1]), "finite")
    logs: dict[str, Any] = {"directory": files.root, "proc": Path("/proc/adversarial.mcap"),
                            "missing_dir": files.root / "no" / "such" / "dir.mcap", "empty_str": ""}
    for label, path in logs.items():
        yield Case(f"Campaign.fly/log={label}", "sweep", partial(campaign.fly, 0, log=path), "error",
                   names=(str(path), "log"), os_error_ok=True)
    for label, value in (("int", 1), ("bytes", b"x.mcap"), ("list", ["x.mcap"])):
        yield Case(f"Campaign.fly/log={label}", "sweep", partial(campaign.fly, 0, log=value), "error",
                   names=("log",), type_error_ok=True)
    yield Case("Campaign.fly/log=valid", "sweep", partial(campaign.fly, 0, log=files.path("campaign-fly.mcap")),
               "finite")
    text = campaign.to_json()
    texts: dict[str, Any] = {
        "empty": "", "braces": "{}", "garbage": "not json", "scenario_int": '{"scenario": 1, "base_dir": null}',
        "unknown_key": text[:-1] + ', "bogus": 1}', "runs_zero": text.replace('"runs":3', '"runs":0'),
        "runs_negative": text.replace('"runs":3', '"runs":-1'), "deep_array": "[" * 20_000,
        "deep_object": '{"a":' * 20_000, "truncated": text[: len(text) // 2],
        "bad_distribution": text.replace('"uniform":[0.8,1.2]', '"uniform":[1.2,0.8]'),
        "None": None, "int": 1, "bytes": text.encode(),
    }
    if '"runs":3' not in text or '"uniform":[0.8,1.2]' not in text:
        raise ValueError("Campaign.to_json changed its spelling: update the from_json cases")
    for label, value in texts.items():
        names = ("text", "sweep.runs") if label.startswith("runs") else ("text", MASS)
        yield Case(f"Campaign.from_json/{label}", "sweep", partial(quadcart.Campaign.from_json, value), "error",
                   names=names, type_error_ok=True)


# ---- SweepResult and quadcart.plot.sweep --------------------------------------------------


def _limit_in_short(result: Any) -> Any:
    description = result.describe({"tracking_max_m": 1e300, "tracking_rmse_m": 1e-300})
    _short(description["text"])
    return description


def result_cases(result: Any, failed: Any) -> Iterator[Case]:
    limits: dict[str, tuple[Any, Expect]] = {
        "unknown_metric": ({"tracking": 0.1}, "error"), "nan": ({"tracking_max_m": float("nan")}, "error"),
        "np_nan": ({"tracking_max_m": np.float64("nan")}, "error"),
        "str_value": ({"tracking_max_m": "0.1"}, "error"), "true": ({"tracking_max_m": True}, "error"),
        "complex": ({"tracking_max_m": 1 + 1j}, "error"), "index": ({"index": 1.0}, "error"),
        "seed": ({"seed": 1.0}, "error"), "error_column": ({"error": 1.0}, "error"),
        "metric_int": ({1: 1.0}, "error"), "triple": ([("tracking_max_m", 0.1, 2)], "error"),
        "single": ([("tracking_max_m",)], "error"), "str": ("tracking_max_m", "error"), "int": (1, "error"),
        "self_list": (SELF_LIST, "error"), "deep": ({"tracking_max_m": DEEP_DICT}, "error"),
        "inf": ({"tracking_max_m": float("inf")}, "finite"), "negative": ({"tracking_max_m": -1.0}, "finite"),
        "pairs": ([("tracking_max_m", 0.05), ("cog_offset_x.error_pct", 5.0)], "finite"),
        "empty": ({}, "finite"), "None": (None, "finite"),
    }
    for label, (value, expect) in limits.items():
        # The limits are echoed in `past` as given (an inf limit: no run is past it).
        yield Case(f"SweepResult.describe/limits={label}", "sweep", partial(result.describe, value), expect,
                   names=("limits",), type_error_ok=True, allow_nonfinite=("past",))
    yield Case("SweepResult.describe/limits_in_short", "sweep", partial(_limit_in_short, result), "finite")
    # No run flew: the percentiles are NaN (documented), the shares count every run.
    yield Case("SweepResult.describe/every_run_failed", "sweep", failed.describe, "finite",
               allow_nonfinite=("metrics",))
    yield Case("SweepResult.failures/valid", "sweep", result.failures, "finite")
    yield Case("SweepResult.failures/every_run_failed", "sweep", failed.failures, "finite")
    yield Case("SweepResult.repr/valid", "sweep", lambda: (repr(result), repr(failed), len(result)), "finite")
    if importlib.util.find_spec("pandas") is None:
        yield Case("SweepResult.to_pandas/without_pandas", "sweep",
                   partial(_raises, ImportError, "pip install pandas", result.to_pandas), "finite")
    else:
        yield Case("SweepResult.to_pandas/valid", "sweep", lambda: result.to_pandas().shape, "finite")


class _Lookalike:
    """An object with a SweepResult's attributes, wrong inside."""

    def __init__(self, table: Any, drawn_columns: Any) -> None:
        self.table = table
        self.drawn_columns = drawn_columns


def plot_cases(result: Any, failed: Any) -> Iterator[Case]:
    figure = quadcart.plot.sweep
    for label, metric in (("unknown", "tracking"), ("index", "index"), ("seed", "seed"), ("error", "error"),
                          ("empty", ""), ("int", 1), ("None", None), ("bytes", b"tracking_rmse_m")):
        yield Case(f"plot.sweep/metric={label}", "plot", partial(figure, result, metric=metric), "error",
                   names=("metric",), type_error_ok=True)
    for metric in ("tracking_rmse_m", "cog_offset_x.error_pct", MASS):
        yield Case(f"plot.sweep/metric={metric}", "plot", partial(figure, result, metric=metric), "finite")
    yield Case("plot.sweep/every_run_failed", "plot", partial(figure, failed), "finite")
    table = result.table
    short = {**table, MASS: table[MASS][:1]}
    results: dict[str, Any] = {
        "None": None, "int": 1, "dict": {}, "table": table, "campaign": result.campaign,
        "table_not_dict": _Lookalike([1, 2], result.drawn_columns),
        "drawn_not_list": _Lookalike(table, 1), "drawn_unknown": _Lookalike(table, ["bogus"]),
        "drawn_not_str": _Lookalike(table, [1]), "column_short": _Lookalike(short, result.drawn_columns),
        "metric_str_column": _Lookalike({**table, "tracking_rmse_m": table["error"]}, result.drawn_columns),
    }
    for label, value in results.items():
        yield Case(f"plot.sweep/result={label}", "plot", partial(figure, value), "error",
                   names=("result", "drawn_columns", MASS, "tracking_rmse_m", "table"), type_error_ok=True)


# ---- the area ------------------------------------------------------------------------------------


def cases(files: Files) -> Iterator[Case]:
    """Every case of the campaigns (area ``sweep``; ``plot.sweep`` in area ``plot``)."""
    result = quadcart.sweep(mission(), runs=3, seed=7, perturb=PERTURB, progress=False)
    failed = quadcart.sweep(mission(), runs=2, perturb={"duration": {"uniform": [1e300, 1e300]}}, progress=False)
    for target in (*sweep_targets(files), *campaign_targets(result.campaign)):
        yield from mutate(target)
    yield from sweep_extra(files)
    yield from campaign_extra(result.campaign, files)
    yield from result_cases(result, failed)
    yield from plot_cases(result, failed)

