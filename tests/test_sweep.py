"""quadcart.sweep: Monte-Carlo campaigns from Python (issue #18).

The determinism rule first: run ``i`` depends on the campaign's seed and ``i``
alone, so one thread, two threads, every core, a Dask cluster, Ray, a process
pool and a ``multiprocessing`` pool give the same table bit for bit. Then bad
campaigns (refused, naming the path, before anything flies), a draw that
makes runs invalid (their rows' error, the others fly), the kept runs (flown
again: the files written, the worst by the metric, their summaries), the
description against numpy, the figure, the progress bar and Ctrl-C.

Every campaign is the default mission cut to half a second (about 2 ms a run).
"""

from __future__ import annotations

import _thread
import multiprocessing
import os
import pickle
import re
import subprocess
import sys
import threading
import time
import warnings
from collections.abc import Iterator, Mapping
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

import quadcart

DURATION = 0.5

PERTURB: dict[str, Any] = {
    "controller.model_error.mass": {"uniform": [0.8, 1.2]},
    "controller.model_error.centre_of_mass": {"normal": [[0, 0, 0], [0.005, 0.005, 0.0]]},
    "imu.gyro_noise_density": {"uniform": [1e-4, 5e-4]},
    "estimator.initial_scale.motor_time_constant": {"log_uniform": [0.5, 2.0]},
    "cart.rate": {"choice": [0.0, 1.57, 3.14]},
}

# Every varying drawn column (the centre of mass' z is drawn with a zero std).
VARYING = [
    "cart.rate",
    "controller.model_error.centre_of_mass[0]",
    "controller.model_error.centre_of_mass[1]",
    "controller.model_error.mass",
    "estimator.initial_scale.motor_time_constant",
    "imu.gyro_noise_density",
]


def mission(**sweep: Any) -> dict[str, Any]:
    """The default mission cut to :data:`DURATION`, with ``sweep`` as its [sweep] section if given."""
    scenario = quadcart.Scenario.default().to_dict()
    scenario["duration"] = DURATION
    if sweep:
        scenario["sweep"] = sweep
    return scenario


def campaign(**options: Any) -> quadcart.SweepResult:
    """The 200-run campaign of :data:`PERTURB` (seed 7), quietly."""
    options.setdefault("progress", False)
    return quadcart.sweep(mission(runs=200, seed=7, perturb=PERTURB), **options)


def assert_same_table(a: Mapping[str, NDArray[Any]], b: Mapping[str, NDArray[Any]]) -> None:
    """The same columns, in the same order, of the same dtypes, equal bit for bit."""
    assert list(a) == list(b)
    for name in a:
        x, y = a[name], b[name]
        assert x.dtype == y.dtype and x.shape == y.shape, name
        if x.dtype.kind == "f":
            assert np.array_equal(x.view(np.uint64), y.view(np.uint64)), name
        else:
            assert np.array_equal(x, y), name


@pytest.fixture(scope="module")
def one_thread() -> quadcart.SweepResult:
    """The reference table: every run on one thread."""
    return campaign(workers=1)


# ---- the determinism rule --------------------------------------------------------------------


def test_the_table_has_a_row_per_run_and_a_column_per_quantity(one_thread: quadcart.SweepResult) -> None:
    table = one_thread.table
    assert list(table) == one_thread.campaign.columns
    assert np.array_equal(table["index"], np.arange(200)) and table["index"].dtype == np.int64
    assert table["seed"].dtype == np.int64 and len(np.unique(table["seed"])) == 200
    assert all(len(column) == 200 for column in table.values())
    assert one_thread.drawn_columns == [*VARYING[:3], "controller.model_error.centre_of_mass[2]", *VARYING[3:]]
    for column in ["tracking_rmse_m", "saturation_s", "sim_s", "cog_offset_x.estimate", "motor_time_constant.error_pct"]:
        assert table[column].dtype == np.float64, column
    assert "wall_s" not in table and "real_time_factor" not in table
    assert one_thread.wall_s > 0.0
    # Every run flew, within its distributions.
    assert np.all(table["error"] == "")
    assert np.all(table["sim_s"] == DURATION)
    mass = table["controller.model_error.mass"]
    assert np.all((mass >= 0.8) & (mass < 1.2)) and len(np.unique(mass)) == 200
    assert set(np.unique(table["cart.rate"])) <= {0.0, 1.57, 3.14}
    assert np.all(table["controller.model_error.centre_of_mass[2]"] == 0.0)
    # A row's draws are its run's scenario's.
    run = one_thread.campaign.scenario(17)
    assert run["seed"] == table["seed"][17]
    assert run["controller"]["model_error"]["mass"] == mass[17]
    assert run["estimator"]["initial_scale"]["motor_time_constant"] == table["estimator.initial_scale.motor_time_constant"][17]


def test_two_threads_and_every_core_give_the_same_table(one_thread: quadcart.SweepResult) -> None:
    assert_same_table(campaign(workers=2).table, one_thread.table)
    assert_same_table(campaign().table, one_thread.table)


def test_any_subset_of_the_runs_in_any_order_gives_their_rows(one_thread: quadcart.SweepResult) -> None:
    c = one_thread.campaign
    picked = [150, 3, 77, 4]
    part = c.run(picked, workers=2)
    rows = np.sort(picked)
    assert_same_table(part, {name: column[rows] for name, column in one_thread.table.items()})
    # A campaign rebuilt from its pickle (as a worker rebuilds it) flies the same runs.
    again = pickle.loads(pickle.dumps(c))
    assert again.to_json() == c.to_json() and again.runs == 200
    assert_same_table(again.run(picked), part)


@pytest.fixture(scope="module")
def dask_client() -> Iterator[Any]:
    """A Dask cluster of two worker processes of one thread each."""
    distributed = pytest.importorskip("dask.distributed")
    with warnings.catch_warnings():
        # Dask's start-up may warn (a port in use, the memory limit); none is about the campaign.
        warnings.simplefilter("ignore")
        cluster = distributed.LocalCluster(
            n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None
        )
        client = distributed.Client(cluster)
    try:
        yield client
    finally:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            client.close()
            cluster.close()


def test_a_dask_cluster_gives_the_same_table(one_thread: quadcart.SweepResult, dask_client: Any) -> None:
    # Through its concurrent.futures executor, and through the client itself (Dask futures).
    assert_same_table(campaign(executor=dask_client.get_executor()).table, one_thread.table)
    assert_same_table(campaign(executor=dask_client).table, one_thread.table)


def test_ray_gives_the_same_table(one_thread: quadcart.SweepResult) -> None:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import ray
            from ray.util.multiprocessing import Pool
    except ImportError as err:
        # scripts/test says why the install failed, when it did.
        reason = os.environ.get("QUADCART_RAY_UNAVAILABLE") or f"{type(err).__name__}: {err}"
        pytest.skip(f"skipped: ray could not be installed: {reason}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            pool = Pool(processes=2)
        try:
            assert_same_table(campaign(executor=pool).table, one_thread.table)
        finally:
            pool.terminate()
    finally:
        ray.shutdown()


def test_a_process_pool_and_a_multiprocessing_pool_give_the_same_table(one_thread: quadcart.SweepResult) -> None:
    spawn = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=2, mp_context=spawn) as executor:
        assert_same_table(campaign(executor=executor).table, one_thread.table)
    with spawn.Pool(2) as pool:  # map (imap_unordered), as Ray's Pool
        assert_same_table(campaign(executor=pool).table, one_thread.table)


class _SubmitsNothing:
    """An executor whose submit returns no future."""

    def submit(self, fn: Any, *args: Any) -> None:
        return None


class _MapsNone:
    """A Pool whose map gives None for each chunk."""

    def map(self, fn: Any, jobs: Any) -> list[None]:
        return [None for _ in jobs]


class _MapsAColumnLess:
    """A Pool whose map gives dicts without the table's columns."""

    def map(self, fn: Any, jobs: Any) -> list[dict[str, Any]]:
        return [{} for _ in jobs]


class _MapsTheFirstChunkTwice:
    """A Pool whose map flies the first chunk twice and the second never."""

    def map(self, fn: Any, jobs: Any) -> list[Any]:
        first = list(jobs)[0]
        return [fn(first), fn(first)]


class _SubmitIsNotAFunction:
    submit = 1


@pytest.mark.parametrize(
    ("executor", "message"),
    [
        (_SubmitsNothing(), r"^`executor`: its submit returned NoneType, not a future"),
        (_MapsNone(), r"^`executor`: its map gave NoneType for a chunk, not the chunk's table"),
        (_MapsAColumnLess(), r"^`executor`: its map gave a chunk's table without the column 'index'"),
        (_MapsTheFirstChunkTwice(), r"^`executor`: the chunks it returned do not hold runs 0 to 1 once each \(row 1 is run 0\)"),
        (_SubmitIsNotAFunction(), r"^`executor`: expected a concurrent\.futures\.Executor"),
    ],
)
def test_an_executor_that_returns_something_else_is_named(executor: Any, message: str) -> None:
    # Before: AttributeError ('NoneType' has no 'cancel'), TypeError, KeyError 'index', a
    # table with run 0 twice, "'int' object is not callable".
    with pytest.raises(quadcart.QuadcartError, match=message):
        quadcart.sweep(mission(), runs=2, executor=executor, progress=False)


def test_an_executors_own_error_is_raised_as_it_is() -> None:
    class Broken:
        def submit(self, fn: Any, *args: Any) -> Any:
            raise RuntimeError("no workers")

    with pytest.raises(RuntimeError, match="^no workers$"):
        quadcart.sweep(mission(), runs=2, executor=Broken(), progress=False)


def test_a_scenario_file_with_its_sweep_section_and_a_relative_vehicle(tmp_path: Path, repo_root: Path) -> None:
    # The campaign's TOML beside its vehicle file (examples/prometheus.toml, the preset's numbers),
    # flown from another directory.
    (tmp_path / "campaign").mkdir()
    (tmp_path / "campaign" / "prometheus.toml").write_text((repo_root / "examples" / "prometheus.toml").read_text())
    text = quadcart.Scenario.default().to_toml()
    assert 'preset = "prometheus"' in text
    text = text.replace('preset = "prometheus"', 'path = "prometheus.toml"', 1)
    path = tmp_path / "campaign" / "campaign.toml"
    path.write_text(
        f"duration = {DURATION}\n{text}\n[sweep]\nruns = 6\nseed = 2\n"
        '[sweep.perturb]\n"controller.model_error.mass" = { uniform = [0.8, 1.2] }\n'
    )
    from_file = quadcart.sweep(path, progress=False)
    assert from_file.campaign.sweep["runs"] == 6 and np.all(from_file.table["error"] == "")
    # The same vehicle inline: the same table.
    inline = quadcart.Scenario.default().to_dict()
    inline["duration"] = DURATION
    same = quadcart.sweep(inline, runs=6, seed=2, perturb={"controller.model_error.mass": {"uniform": [0.8, 1.2]}}, progress=False)
    assert_same_table(from_file.table, same.table)
    # A worker process rebuilds it with the vehicle file's directory.
    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as executor:
        assert_same_table(quadcart.sweep(str(path), executor=executor, progress=False).table, same.table)


# ---- bad campaigns ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("perturb", "message"),
    [
        ({"controller.model_error.masss": {"uniform": [0.8, 1.2]}}, r'sweep\.perturb\."controller\.model_error\.masss"'),
        ({"controler.model_error.mass": {"uniform": [0.8, 1.2]}}, r'sweep\.perturb\."controler\.model_error\.mass".*not in the scenario'),
        ({"name": {"uniform": [0.8, 1.2]}}, r'sweep\.perturb\."name".*is a string'),
        ({"controller.model_error.mass": {"uniform": [1.2, 0.8]}}, r'sweep\.perturb\."controller\.model_error\.mass".*low ≤ high'),
        ({"controller.model_error.mass": {"normal": [1.0, -0.1]}}, r'sweep\.perturb\."controller\.model_error\.mass".*negative'),
        ({"controller.model_error.mass": {"gaussian": [1.0, 0.1]}}, r"perturb dict: `controller\.model_error\.mass`: unknown variant `gaussian`"),
        ({"trajectory.corridor_samples": {"uniform": [5, 10]}}, r'sweep\.perturb\."trajectory\.corridor_samples".*integer field'),
    ],
)
def test_a_bad_path_or_distribution_is_refused_before_anything_flies(
    tmp_path: Path, capfd: pytest.CaptureFixture[str], perturb: dict[str, Any], message: str
) -> None:
    with pytest.raises(quadcart.SimError, match=message):
        quadcart.sweep(mission(), runs=50, perturb=perturb, keep={"log_dir": tmp_path, "worst": 1})
    # No progress bar was drawn, no log written: nothing flew.
    assert capfd.readouterr().err == ""
    assert list(tmp_path.iterdir()) == []


def test_a_campaign_needs_runs() -> None:
    with pytest.raises(quadcart.SimError, match=r"^`runs`: the scenario has no \[sweep\] section") as caught:
        quadcart.sweep(mission(), perturb=PERTURB)
    assert caught.value.field == "sweep.runs"
    with pytest.raises(quadcart.SimError, match=r"sweep\.runs.*must be 1 to"):
        quadcart.sweep(mission(), runs=0)
    # runs, seed and perturb replace the scenario's own.
    result = quadcart.sweep(mission(runs=3, seed=7, perturb=PERTURB), runs=5, seed=8, perturb={}, progress=False)
    assert result.campaign.sweep == {"runs": 5, "seed": 8, "perturb": {}}
    assert result.drawn_columns == [] and result.runs == 5


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"keep": {"log_dir": "x", "worse": 3}}, r"^`keep`: unknown key 'worse' \(expected log_dir, worst, metric, runs\)"),
        ({"keep": {"worst": -1}}, r"^`keep\['worst'\]`: expected a number of runs, 0 or more, got -1"),
        ({"keep": {"worst": 2.0}}, r"^`keep\['worst'\]`: .* got float"),
        ({"keep": {"worst": 2, "metric": "tracking"}}, r"^`keep\['metric'\]`: 'tracking' is not a column"),
        ({"keep": {"runs": [3, 999]}}, r"^`keep\['runs'\]`: run 999 is past the campaign's 200 runs"),
        ({"keep": ["worst"]}, r"^`keep`: expected a dict"),
        ({"workers": 1.5}, r"^`workers`: expected a whole number of threads \(0: one per core\), got float"),
        ({"workers": -2}, r"^`workers`: .* got -2"),
        ({"executor": object()}, r"^`executor`: expected a concurrent\.futures\.Executor \(with submit.*got object"),
        ({"progress": "yes"}, r"^`progress`: expected True or False, got str"),
    ],
)
def test_bad_options_are_refused_before_anything_flies(
    capfd: pytest.CaptureFixture[str], options: dict[str, Any], message: str
) -> None:
    with pytest.raises(quadcart.QuadcartError, match=message):
        campaign(**{"progress": True, **options})
    assert capfd.readouterr().err == ""


def test_a_log_dir_that_is_a_file_is_refused_before_anything_flies(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    # Before: FileExistsError after the whole campaign flew, or nothing at all with no run kept.
    file = tmp_path / "runs"
    file.write_text("not a directory")
    for keep in ({"log_dir": file, "worst": 1}, {"log_dir": str(file)}):
        with pytest.raises(quadcart.QuadcartError, match=rf"^`keep\['log_dir'\]`: {re.escape(str(file))} is a file, not a directory$"):
            campaign(progress=True, keep=keep)
    assert capfd.readouterr().err == ""
    assert file.read_text() == "not a directory"


def test_campaign_scenario_and_fly_name_an_index_past_the_campaign(one_thread: quadcart.SweepResult) -> None:
    # Before: "`sweep.runs`: run 200 is past ...", naming the section rather than the argument.
    c = one_thread.campaign
    for call in (c.scenario, c.fly):
        with pytest.raises(quadcart.QuadcartError, match=r"^`index`: run 200 is past the campaign's 200 runs \(0 to 199\)$"):
            call(200)


def test_campaign_run_refuses_indices_past_the_campaign_or_given_twice(one_thread: quadcart.SweepResult) -> None:
    c = one_thread.campaign
    with pytest.raises(quadcart.QuadcartError, match=r"^`indices`: run 200 is past the campaign's 200 runs"):
        c.run([0, 200])
    with pytest.raises(quadcart.QuadcartError, match=r"^`indices`: run 4 is given twice"):
        c.run([4, 1, 4])
    with pytest.raises(quadcart.QuadcartError, match=r"^`index`: expected an integer, got float"):
        c.run([1.0])  # type: ignore[list-item]
    with pytest.raises(quadcart.QuadcartError, match=r"^`workers`: must be 0 to 2\^64 - 1"):
        c.run([1], workers=-1)


def test_a_draw_that_makes_the_model_invalid_is_that_runs_error() -> None:
    # Masses below the 0.001 factor the controller's model accepts.
    result = quadcart.sweep(
        mission(), runs=40, seed=3, perturb={"controller.model_error.mass": {"uniform": [-1.0, 1.5]}}, progress=False
    )
    table = result.table
    mass = table["controller.model_error.mass"]
    bad = mass < 0.001
    assert 0 < np.count_nonzero(bad) < 40
    for k in np.flatnonzero(bad):
        assert table["error"][k].startswith("`controller.model_error.mass`: must be a factor"), table["error"][k]
        assert np.isnan(table["tracking_rmse_m"][k]) and np.isnan(table["cog_offset_x.estimate"][k])
    assert np.all(table["error"][~bad] == "")
    assert np.all(np.isfinite(table["tracking_rmse_m"][~bad]))
    # failures(): those runs, with their draws and errors.
    failures = result.failures()
    assert list(failures) == ["index", "seed", "controller.model_error.mass", "error"]
    assert np.array_equal(failures["index"], np.flatnonzero(bad))
    assert np.array_equal(failures["controller.model_error.mass"], mass[bad])
    assert np.array_equal(failures["error"], table["error"][bad])
    # The description counts them against every limit.
    description = result.describe()
    assert description["runs"] == 40 and description["failed"] == np.count_nonzero(bad)
    assert all(past["share"] >= description["failed_share"] for past in description["past"])
    assert f"40 runs, {np.count_nonzero(bad)} failed" in description["text"]
    # A failed run named in keep is skipped: there is no flight to keep.
    kept = quadcart.sweep(
        mission(), runs=40, seed=3, perturb={"controller.model_error.mass": {"uniform": [-1.0, 1.5]}},
        keep={"runs": [int(np.flatnonzero(bad)[0]), int(np.flatnonzero(~bad)[0])]}, progress=False,
    )
    assert list(kept.flights) == [int(np.flatnonzero(~bad)[0])]


# ---- keeping chosen runs -----------------------------------------------------------------------


def test_keep_writes_the_logs_of_the_worst_runs(tmp_path: Path, one_thread: quadcart.SweepResult) -> None:
    log_dir = tmp_path / "runs"  # created
    result = campaign(keep={"log_dir": log_dir, "worst": 3})
    assert_same_table(result.table, one_thread.table)
    rmse = one_thread.table["tracking_rmse_m"]
    worst = sorted(int(i) for i in np.argsort(rmse)[-3:])
    assert sorted(result.logs) == worst
    assert sorted(p.name for p in log_dir.iterdir()) == [f"run-{i:06d}.mcap" for i in worst]
    assert result.flights == {}
    for index, path in result.logs.items():
        assert path == log_dir / f"run-{index:06d}.mcap"
        log = quadcart.read_log(path)
        error = log["/metrics"]["tracking_error"]
        # The logged flight is the run's: its tracking error's maximum is the row's.
        assert error.max() == pytest.approx(one_thread.table["tracking_max_m"][index], rel=1e-12)
    # By another metric, with named runs besides.
    other = campaign(keep={"log_dir": tmp_path / "other", "worst": 2, "metric": "attitude_error_max_deg", "runs": [5]})
    attitude = one_thread.table["attitude_error_max_deg"]
    assert sorted(other.logs) == sorted({5, *(int(i) for i in np.argsort(attitude)[-2:])})


def test_keep_without_a_log_dir_keeps_the_flights(one_thread: quadcart.SweepResult) -> None:
    result = campaign(keep={"worst": 1, "runs": [0, 9]})
    best = int(np.argmax(one_thread.table["tracking_rmse_m"]))
    assert sorted(result.flights) == sorted({0, 9, best}) and result.logs == {}
    for index, flight in result.flights.items():
        assert isinstance(flight, quadcart.FlightResult)
        assert flight.summary["tracking_rmse_m"] == one_thread.table["tracking_rmse_m"][index]
        assert flight.scenario["seed"] == one_thread.table["seed"][index]
        assert flight.t[-1] == pytest.approx(DURATION)
    # Campaign.fly: the same flight, outside a campaign too.
    again = one_thread.campaign.fly(9)
    np.testing.assert_array_equal(again.position, result.flights[9].position)
    # quadcart.simulate of the run's scenario flies it as the campaign did.
    assert quadcart.simulate(one_thread.campaign.scenario(9)).summary["tracking_rmse_m"] == result.flights[9].summary["tracking_rmse_m"]


# ---- the description, pandas, the figure ----------------------------------------------------------


def test_describe_gives_the_percentiles_and_shares_numpy_computes(one_thread: quadcart.SweepResult) -> None:
    table = one_thread.table
    description = one_thread.describe()
    assert description["runs"] == 200 and description["failed"] == 0
    # The documented default limits.
    assert [(p["metric"], p["above"]) for p in description["past"]] == [
        ("tracking_max_m", 0.1),
        ("attitude_error_max_deg", 10.0),
        ("corridor_violation_max_m", 0.05),
        ("saturation_s", 0.5),
    ]
    for past in description["past"]:
        assert past["share"] == np.count_nonzero(table[past["metric"]] > past["above"]) / 200
    metrics = {m["metric"]: m for m in description["metrics"]}
    assert list(metrics) == [
        "tracking_rmse_m", "tracking_max_m", "attitude_error_max_deg", "corridor_violation_max_m", "saturation_s", "sim_s",
    ]
    for name, summary in metrics.items():
        values = table[name]
        expected = np.percentile(values, [0, 5, 50, 95, 100])
        got = [summary[key] for key in ("min", "p5", "p50", "p95", "max")]
        np.testing.assert_allclose(got, expected, rtol=1e-12, err_msg=name)
        assert summary["mean"] == pytest.approx(values.mean(), rel=1e-12)
    # Limits as a dict or as pairs; a column that is not in the table is refused.
    tight = one_thread.describe({"tracking_rmse_m": 0.01, "cog_offset_x.error_pct": 5.0})
    assert tight["past"][0]["share"] == np.count_nonzero(table["tracking_rmse_m"] > 0.01) / 200
    assert one_thread.describe([("tracking_rmse_m", 0.01)])["past"] == tight["past"][:1]
    with pytest.raises(quadcart.QuadcartError, match=r"^`limits`: `tracking` is not a column of the table"):
        one_thread.describe({"tracking": 0.1})


def test_to_pandas_has_a_row_per_run(one_thread: quadcart.SweepResult) -> None:
    pytest.importorskip("pandas")
    frame = one_thread.to_pandas()
    assert frame.shape == (200, len(one_thread.table))
    assert list(frame.columns) == list(one_thread.table)
    assert frame["tracking_rmse_m"].to_numpy().tobytes() == one_thread.table["tracking_rmse_m"].tobytes()


def test_repr_says_how_many_runs_flew(one_thread: quadcart.SweepResult) -> None:
    text = repr(one_thread)
    assert text.startswith("SweepResult(runs=200, failed=0, wall_s=") and "tracking_rmse_m p50=" in text
    assert repr(one_thread.campaign).startswith("Campaign(runs=200, seed=7, perturb=[")


def test_plot_sweep_draws_the_histogram_and_each_varying_input(one_thread: quadcart.SweepResult) -> None:
    pytest.importorskip("matplotlib")
    import quadcart.plot
    from matplotlib.patches import Rectangle

    fig = quadcart.plot.sweep(one_thread)
    labels = [ax.get_label() for ax in fig.axes]
    assert labels == ["histogram", *VARYING]
    histogram = fig.axes[0]
    counts = sum(patch.get_height() for patch in histogram.patches if isinstance(patch, Rectangle))
    assert counts == 200
    mass = fig.axes[labels.index("controller.model_error.mass")]
    (dots,) = [c for c in mass.collections if c.get_gid() == "flew"]
    np.testing.assert_array_equal(
        np.asarray(dots.get_offsets()),
        np.column_stack([one_thread.table["controller.model_error.mass"], one_thread.table["tracking_rmse_m"]]),
    )
    assert "200 runs (0 failed)" in fig.get_suptitle()
    other = quadcart.plot.sweep(one_thread, metric="attitude_error_max_deg")
    assert other.axes[0].get_xlabel() == "attitude_error_max_deg (deg)"
    with pytest.raises(quadcart.QuadcartError, match=r"^`metric`: 'speed' is not a numeric column"):
        quadcart.plot.sweep(one_thread, metric="speed")


def test_plot_sweep_marks_the_failed_runs() -> None:
    pytest.importorskip("matplotlib")
    import quadcart.plot

    result = quadcart.sweep(
        mission(), runs=40, seed=3, perturb={"controller.model_error.mass": {"uniform": [-1.0, 1.5]}}, progress=False
    )
    (ax,) = quadcart.plot.sweep(result).axes[1:]
    (crosses,) = [c for c in ax.collections if c.get_gid() == "failed"]
    failed = result.failures()
    np.testing.assert_array_equal(np.asarray(crosses.get_offsets())[:, 0], failed["controller.model_error.mass"])


def test_the_example_writes_its_figure(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    example = Path(__file__).resolve().parent.parent / "examples" / "sweep.py"
    out = tmp_path / "sweep.png"
    done = subprocess.run(
        [sys.executable, str(example), "--runs", "20", "--duration", "0.5", "--out", str(out), "--dpi", "40"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300, check=False,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "20 runs, 0 failed" in done.stdout


# ---- progress and Ctrl-C ---------------------------------------------------------------------------


def test_progress_goes_to_stderr_and_only_when_asked(capfd: pytest.CaptureFixture[str]) -> None:
    quadcart.sweep(mission(), runs=50, progress=False)
    quiet = capfd.readouterr()
    assert quiet.err == "" and quiet.out == ""
    quadcart.sweep(mission(), runs=50)
    shown = capfd.readouterr()
    assert shown.out == ""
    # The count and the rate (tqdm's "run/s" where it is installed).
    assert "50/50" in shown.err and re.search(r"runs?/s", shown.err)


def test_the_progress_callback_counts_up_to_the_runs(one_thread: quadcart.SweepResult) -> None:
    counts: list[int] = []
    one_thread.campaign.run(range(120), workers=1, progress_callback=counts.append)
    assert counts and counts[-1] == 120 and counts == sorted(counts)


def test_ctrl_c_stops_the_campaign_soon_and_raises_keyboard_interrupt() -> None:
    # 20 000 runs would take some 35 s on one thread.
    long = quadcart.Campaign(mission(), runs=20_000, perturb=PERTURB)
    timer = threading.Timer(0.3, _thread.interrupt_main)
    started = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            long.run(workers=1)
    finally:
        timer.cancel()
    assert time.perf_counter() - started < 2.0
