"""Plan a minimum-snap trajectory with and without corridors (thesis Fig. 4.1).

Six setpoints in 3D, a loop through two narrow passages: the planner
(``quadcart.plan``) solves the minimum-snap problem once freely and once with
corridors on the two passages, in ``"guaranteed"`` mode (the trajectory stays
inside the corridor everywhere, not only at samples). A corridor of width δ
holds the offset from the segment's line to ``‖d‖∞ ≤ δ`` (thesis 4.25). The
figure (``quadcart.plot.trajectory(..., unconstrained=...)``) shows both in 3D
and in the x-y, x-z and y-z projections, with the corridors, so you can see
where the free trajectory overshoots out of the passages and what the
constraint costs. The script prints the snap cost, the corridor violation and
whether the Prometheus can fly each trajectory.

Run it after ``pip install "quadcart[plot]"``::

    python examples/corridor.py                  # writes corridor.png
    python examples/corridor.py --duration 6     # the same path, flown faster
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

import quadcart
import quadcart.plot

WAYPOINTS = np.array(
    [
        [0.0, 0.0, 1.0],
        [2.0, 0.0, 1.0],
        [3.0, 1.5, 2.0],
        [2.0, 3.0, 2.0],
        [0.0, 3.0, 1.2],
        [-0.5, 1.5, 1.0],
    ]
)
# Corridor widths δ per segment, m: the two passages; inf is none.
CORRIDOR = [math.inf, 0.1, math.inf, 0.15, math.inf]


def leaves_corridors(traj: quadcart.Trajectory) -> float:
    """How far ``traj`` leaves the corridors of CORRIDOR, m: the largest ∞-norm of
    its offset from a segment's line beyond the width, on a grid of 1000 samples
    per segment. (``traj.max_corridor_violation()`` does this for a trajectory's
    own corridors; the free trajectory has none.)"""
    worst = 0.0
    t = np.linspace(0.0, 1.0, 1000)
    for segment, width in enumerate(CORRIDOR):
        if not math.isfinite(width):
            continue
        start, end = WAYPOINTS[segment], WAYPOINTS[segment + 1]
        axis = (end - start) / np.linalg.norm(end - start)
        times = traj.start_times[segment] + t * traj.durations[segment]
        offset = traj.sample(times) - start
        offset -= (offset @ axis)[:, None] * axis
        worst = max(worst, float(np.abs(offset).max()) - width)
    return max(worst, 0.0)


def main() -> None:
    parser = argparse.ArgumentParser(description="Plan with and without corridors (Fig. 4.1).")
    parser.add_argument("--duration", type=float, default=8.0, help="total time of the trajectory, s (default 8)")
    parser.add_argument("--out", type=Path, default=Path("corridor.png"), help="PNG to write")
    parser.add_argument("--dpi", type=float, default=100.0)
    args = parser.parse_args()

    # Segment durations in proportion to their lengths. Scaling them all keeps the path.
    lengths = np.linalg.norm(np.diff(WAYPOINTS, axis=0), axis=1)
    durations = args.duration * lengths / lengths.sum()
    constrained = quadcart.plan(WAYPOINTS, durations, corridor=CORRIDOR, corridor_mode="guaranteed")
    free = quadcart.plan(WAYPOINTS, durations)

    vehicle = quadcart.Vehicle.prometheus()
    print(f"{len(WAYPOINTS)} setpoints, {args.duration:g} s; corridors of {CORRIDOR} m")
    for name, traj in (("with corridors", constrained), ("without corridors", free)):
        report = traj.check_feasibility(vehicle)
        thrust, at, rotor = report["max_rotor_thrust"]
        print(
            f"  {name:<18} snap cost {traj.cost:9.4g}, leaves the corridors by {1e3 * leaves_corridors(traj):5.1f} mm,"
            f" peak rotor thrust {thrust:.2f} N (rotor {rotor} at {at:.2f} s), feasible: {report['feasible']}"
        )

    fig = quadcart.plot.trajectory(constrained, unconstrained=free)
    fig.suptitle("Minimum-snap trajectory with and without corridors (thesis Fig. 4.1)")
    fig.savefig(args.out, dpi=args.dpi, pil_kwargs={"optimize": True})
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
