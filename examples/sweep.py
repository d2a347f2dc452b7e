"""A Monte-Carlo campaign of the default mission: how much do a wrong model and wrong guesses cost?

``quadcart.sweep`` flies the default mission ``--runs`` times (300 by default,
on every core), each run with the controller's model of the vehicle wrong in
its mass (±30 %) and its centre of mass (1 cm in x and y), and with the
estimator's initial guesses of the thrust-to-mass ratio and of the motor time
constant off by up to a factor of two either way. Each run's perturbations are
drawn from the campaign's seed and the run's index alone, so the campaign is
the same on any number of cores or machines.

The script prints ``SweepResult.describe()`` (the percentiles of every metric,
and the share of runs past the default limits, as ``quadcart sweep`` prints
them) and the worst run, and writes ``quadcart.plot.sweep``'s figure to
``--out``: the tracking error's histogram over the runs, and the tracking
error against each perturbed input.

Run it after ``pip install "quadcart[plot]"``::

    python examples/sweep.py                              # 300 runs, sweep.png
    python examples/sweep.py --runs 50 --duration 5 --out short.png
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

import quadcart
import quadcart.plot

PERTURB: dict[str, Any] = {
    "controller.model_error.mass": {"uniform": [0.7, 1.3]},
    "controller.model_error.centre_of_mass": {"normal": [[0.0, 0.0, 0.0], [0.01, 0.01, 0.0]]},
    "estimator.initial_scale.max_thrust_over_mass": {"log_uniform": [0.5, 2.0]},
    "estimator.initial_scale.motor_time_constant": {"log_uniform": [0.5, 2.0]},
}
"""The perturbed fields (dotted paths of the scenario, ``docs/scenario.md``) and their distributions."""


def main() -> None:
    parser = argparse.ArgumentParser(description="A Monte-Carlo campaign of the default mission, drawn.")
    parser.add_argument("--runs", type=int, default=300, help="number of runs (default 300)")
    parser.add_argument("--seed", type=int, default=18, help="the campaign's seed")
    parser.add_argument("--duration", type=float, help="simulated seconds per run (default: the whole mission)")
    parser.add_argument("--out", type=Path, default=Path("sweep.png"), help="figure (PNG)")
    parser.add_argument("--dpi", type=float, default=100.0)
    args = parser.parse_args()

    scenario = quadcart.Scenario.default().to_dict()
    if args.duration is not None:
        scenario["duration"] = args.duration
    result = quadcart.sweep(scenario, runs=args.runs, seed=args.seed, perturb=PERTURB, keep={"worst": 1})
    print(result.describe()["text"], end="")
    ((worst, flight),) = result.flights.items()
    row = int(np.flatnonzero(result.table["index"] == worst)[0])
    drawn = ", ".join(f"{c} = {result.table[c][row]:.4g}" for c in result.drawn_columns)
    print(f"worst run: {worst} (tracking rmse {1e3 * flight.summary['tracking_rmse_m']:.1f} mm) with {drawn}")
    print(f"{result.runs} runs in {result.wall_s:.1f} s")

    fig = quadcart.plot.sweep(result)
    fig.suptitle(
        f"The default mission flown {result.runs} times with the controller's model (mass, centre of mass) and the "
        "estimator's initial guesses perturbed: tracking RMSE",
        fontsize=10,
    )
    fig.savefig(args.out, dpi=args.dpi, pil_kwargs={"optimize": True})
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
