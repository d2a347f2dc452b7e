"""Plot a quadcart flight log (MCAP) with numpy and matplotlib.

``quadcart.read_log(path)`` returns every topic of a log as numpy arrays,
``{topic: {"t": (N,), field: (N,) or (N, k)}}``; nested fields have dotted
keys. This script reads the topics a flight log always has and draws, with
plain matplotlib:

- the flown path of the centre of mass against the reference, from above
  (``/state`` ``centre_of_mass``, ``/pose/reference`` ``pose.position``);
- x, y and z over time, flown and reference;
- the tracking error and the corridor violation (``/metrics``, m, shown in
  mm) and the attitude error (rad, shown in degrees);
- every parameter estimate with its ±3σ band (``/estimator``
  ``parameters.<name>``, ``std.<name>``) and the filter's normalised
  innovation squared.

A topic the log does not have (its logging rate was 0) leaves its axes empty.

Make a log first, with the command line or with Python::

    cargo run --release -- simulate        # writes flight.mcap
    python examples/closed_loop.py --log flight.mcap

then, after ``pip install "quadcart[plot]"``::

    python examples/from_log.py                      # reads flight.mcap, writes from_log.png
    python examples/from_log.py other.mcap --out other.png
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
from numpy.typing import NDArray

import quadcart
from quadcart.plot import PARAMETER_LABELS

Topic = Mapping[str, NDArray[np.float64]]
HOW_TO_MAKE_ONE = """\
Make a flight log first, with either of:
    cargo run --release -- simulate      (writes flight.mcap)
    python examples/closed_loop.py --log flight.mcap"""


def missing(ax: Axes, topic: str) -> None:
    """Says on ``ax`` that the log has no ``topic``."""
    ax.text(0.5, 0.5, f"no {topic} in the log", transform=ax.transAxes, ha="center", va="center", color="0.5")


def draw_path(ax: Axes, state: Topic | None, reference: Topic | None) -> None:
    """The flown centre of mass against the reference, from above."""
    if state is not None:
        ax.plot(state["centre_of_mass"][:, 0], state["centre_of_mass"][:, 1], color="C3", linewidth=2, label="flown")
    if reference is not None:
        ax.plot(reference["pose.position"][:, 0], reference["pose.position"][:, 1], "--", color="C0", label="reference")
    if state is None and reference is None:
        missing(ax, "/state or /pose/reference")
    else:
        ax.legend(loc="best", fontsize=8)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("centre of mass, from above")


def draw_positions(ax: Axes, state: Topic | None, reference: Topic | None) -> None:
    """x, y, z of the centre of mass over time: flown solid, reference dashed."""
    for axis, name in enumerate("xyz"):
        if state is not None:
            ax.plot(state["t"], state["centre_of_mass"][:, axis], color=f"C{axis}", label=name)
        if reference is not None:
            ax.plot(reference["t"], reference["pose.position"][:, axis], "--", color=f"C{axis}", linewidth=0.8)
    if state is None:
        missing(ax, "/state")
    else:
        ax.legend(loc="upper left", fontsize=8, ncol=3, title="flown (reference dashed)", title_fontsize=8)
    ax.set_ylabel("position (m)")


def draw_errors(ax: Axes, metrics: Topic | None) -> None:
    """Tracking error and corridor violation in mm; the attitude error in degrees on a second axis."""
    ax.set_ylabel("error (mm)")
    if metrics is None:
        missing(ax, "/metrics")
        return
    t = metrics["t"]
    ax.plot(t, 1e3 * metrics["tracking_error"], color="C3", label="tracking error")
    ax.plot(t, 1e3 * metrics["corridor_violation"], color="C2", label="corridor violation")
    attitude = ax.twinx()
    attitude.plot(t, np.degrees(metrics["attitude_error"]), color="C4", linewidth=0.8, label="attitude error")
    attitude.set_ylabel("attitude error (deg)", color="C4")
    lines = ax.get_lines() + attitude.get_lines()
    ax.legend(lines, [str(line.get_label()) for line in lines], loc="upper right", fontsize=8)


def draw_parameter(ax: Axes, estimator: Topic, name: str) -> None:
    """One parameter's estimate with its ±3σ band, zoomed on the estimate."""
    t, value, std = estimator["t"], estimator[f"parameters.{name}"], estimator[f"std.{name}"]
    ax.fill_between(t, value - 3 * std, value + 3 * std, color="C0", alpha=0.2, linewidth=0, label="±3σ")
    ax.plot(t, value, color="C0", label="estimate")
    lo, hi = float(np.min(value)), float(np.max(value))
    pad = max(0.1 * (hi - lo), 4 * float(std[-1]), 1e-3 * max(abs(lo), abs(hi)), 1e-12)
    ax.set_ylim(lo - pad, hi + pad)  # the wide early band may leave the axes
    symbol, unit = PARAMETER_LABELS.get(name, (name, ""))
    ax.set_title(name, fontsize=9)
    ax.set_ylabel(f"{symbol} ({unit})" if unit else symbol)


def figure(log: Mapping[str, Topic], title: str) -> Figure:
    """The whole figure of a log read by ``quadcart.read_log``."""
    state, reference = log.get("/state"), log.get("/pose/reference")
    metrics, estimator = log.get("/metrics"), log.get("/estimator")
    prefix = "parameters."
    logged = [] if estimator is None else [key[len(prefix) :] for key in estimator if key.startswith(prefix)]
    order = quadcart.PARAMETER_NAMES
    names = sorted(logged, key=lambda name: order.index(name) if name in order else len(order))
    rows = max(1, math.ceil((len(names) + 1) / 4))  # the parameters and the NIS, four to a row

    fig = Figure(figsize=(15.0, 6.0 + 2.4 * rows), layout="constrained")
    grid = fig.add_gridspec(2 + rows, 4, height_ratios=[1.6, 1.6] + [1.0] * rows)
    draw_path(fig.add_subplot(grid[0:2, 0:2]), state, reference)
    ax_pos = fig.add_subplot(grid[0, 2:4])
    draw_positions(ax_pos, state, reference)
    ax_err = fig.add_subplot(grid[1, 2:4], sharex=ax_pos)
    draw_errors(ax_err, metrics)
    ax_err.set_xlabel("t (s)")

    cells = [fig.add_subplot(grid[2 + n // 4, n % 4], sharex=ax_pos) for n in range(len(names) + 1)]
    if estimator is None:
        missing(cells[0], "/estimator")
    else:
        for ax, name in zip(cells, names):
            draw_parameter(ax, estimator, name)
        nis = cells[len(names)]
        nis.semilogy(estimator["t"], estimator["nis"], color="C1", linewidth=0.8)
        nis.axhline(4.0, color="k", linestyle="--", linewidth=0.8, label="4: mean if consistent")
        nis.set_title("normalised innovation squared", fontsize=9)
        nis.legend(loc="lower right", fontsize=8)
        cells[0].legend(loc="upper right", fontsize=8)
    for ax in [ax_pos, ax_err, *cells]:
        ax.grid(True, alpha=0.3)
    ax_pos.xaxis.set_major_locator(MaxNLocator(6))  # shared by every time axis: readable in the small ones
    times = [topic["t"] for topic in (state, metrics, estimator) if topic is not None and len(topic["t"]) > 1]
    if times:
        ax_pos.set_xlim(min(float(t[0]) for t in times), max(float(t[-1]) for t in times))
    for ax in cells[-4:]:
        ax.set_xlabel("t (s)")
    fig.suptitle(title)
    return fig


def main() -> None:
    parser = argparse.ArgumentParser(description="Plot a quadcart flight log (MCAP).")
    parser.add_argument("log", type=Path, nargs="?", default=Path("flight.mcap"), help="the log (default flight.mcap)")
    parser.add_argument("--out", type=Path, default=Path("from_log.png"), help="PNG to write")
    parser.add_argument("--dpi", type=float, default=100.0)
    args = parser.parse_args()

    if not args.log.is_file():
        sys.exit(f"{args.log}: no such file.\n{HOW_TO_MAKE_ONE}")
    log = quadcart.read_log(args.log)
    print(f"{args.log}: {len(log)} topics")
    for topic, fields in log.items():
        if len(fields) <= 20:
            listed = ", ".join(f"{key} {value.shape}" for key, value in fields.items() if key != "t")
        else:  # the scene and path topics: one field per entity or pose
            listed = f"{len(fields) - 1} fields"
        print(f"  {topic:<16} {len(fields['t']):6d} messages: {listed}")

    title = str(args.log.name)
    metrics = log.get("/metrics")
    if metrics is not None and len(metrics["t"]):
        rmse = math.sqrt(float(np.mean(metrics["tracking_error"] ** 2)))
        title += f": {metrics['t'][-1]:.1f} s, tracking error rmse {1e3 * rmse:.2f} mm (from /metrics)"
    fig = figure(log, title)
    fig.savefig(args.out, dpi=args.dpi, pil_kwargs={"optimize": True})
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
