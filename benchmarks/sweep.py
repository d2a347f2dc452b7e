"""Campaign throughput and memory (issue #18): flights per minute of the
default mission (summaries only) with 1 and 2 local workers and with Dask on
2 worker processes, and the peak RSS of campaigns of 1 000 and 10 000 runs.

    python benchmarks/sweep.py [--runs 1000] [--repeats 2] [--memory-runs 1000 10000]

Needs quadcart's wheel and ``dask[distributed]`` installed in the running
Python. Each throughput figure is the best of ``--repeats`` campaigns (after a
warm-up campaign), so that a passing load spike does not count; the memory
figures come from fresh subprocesses (``VmHWM``, the peak resident set), one
per campaign size. It prints a Markdown table for ``docs/benchmarks.md``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from typing import Any

import quadcart

PERTURB: dict[str, Any] = {
    "controller.model_error.mass": {"uniform": [0.9, 1.1]},
    "controller.model_error.centre_of_mass": {"normal": [[0, 0, 0], [0.002, 0.002, 0.0]]},
    "imu.gyro_noise_density": {"uniform": [1e-4, 5e-4]},
    "estimator.initial_scale.motor_time_constant": {"log_uniform": [0.5, 2.0]},
}


def campaign(runs: int, **kwargs: Any) -> float:
    """Seconds for a campaign of ``runs`` default-mission flights."""
    start = time.perf_counter()
    result = quadcart.sweep(
        quadcart.Scenario.default(), runs=runs, seed=7, perturb=PERTURB, progress=False, **kwargs
    )
    elapsed = time.perf_counter() - start
    errors = result.failures()["error"]
    if len(errors):
        raise SystemExit(f"{len(errors)} runs failed, the first: {errors[0]}")
    return elapsed


def best(runs: int, repeats: int, **kwargs: Any) -> float:
    campaign(max(4, runs // 10), **kwargs)  # warm-up
    return min(campaign(runs, **kwargs) for _ in range(repeats))


def peak_rss_kib(runs: int) -> int:
    """The peak RSS of a fresh process that flies ``runs`` flights on 2 workers."""
    code = (
        "import quadcart, sys; sys.path.insert(0, %r); import sweep as b; "
        "b.campaign(%d, workers=2); "
        "print(next(l for l in open('/proc/self/status') if l.startswith('VmHWM')).split()[1])"
    ) % (os.path.dirname(os.path.abspath(__file__)), runs)
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return int(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1000, help="flights per throughput campaign")
    parser.add_argument("--repeats", type=int, default=2, help="campaigns per figure (best kept)")
    parser.add_argument("--memory-runs", type=int, nargs="*", default=[1000, 10000])
    args = parser.parse_args()

    from dask.distributed import Client, LocalCluster

    load = os.getloadavg()
    rates: dict[str, float] = {}
    for workers in (1, 2):
        rates[f"local, {workers} worker{'s' if workers > 1 else ''}"] = (
            args.runs / best(args.runs, args.repeats, workers=workers) * 60.0
        )
    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1) as cluster:
        with Client(cluster) as client:
            rates["Dask, 2 worker processes"] = (
                args.runs / best(args.runs, args.repeats, executor=client.get_executor()) * 60.0
            )
    one = rates["local, 1 worker"]
    two = rates["local, 2 workers"]
    dask = rates["Dask, 2 worker processes"]
    print(f"load average before: {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f}; "
          f"{args.runs} runs per campaign, best of {args.repeats}")
    print("| engine | flights per minute |")
    print("| --- | --- |")
    for name, rate in rates.items():
        print(f"| {name} | {rate:.0f} |")
    print(f"\nlocal parallel efficiency: {two / (2 * one):.1%} (target ≥ 90 %)")
    print(f"Dask against local 2 workers: {dask / two:.1%} (target ≥ 75 %)")
    if args.memory_runs:
        print("\n| runs | peak RSS |")
        print("| --- | --- |")
        for runs in args.memory_runs:
            print(f"| {runs} | {peak_rss_kib(runs) / 1024:.1f} MiB |")


if __name__ == "__main__":
    main()
