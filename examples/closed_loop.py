"""Fly the default mission in closed loop and draw how it went.

``quadcart.simulate(quadcart.Scenario.default())`` flies the mission of
``cargo run --release -- simulate`` (``quadcart scenario`` prints it): the
Prometheus explores a cave-like space through ten waypoints and three narrow
corridors, the cart runs round the ring, the estimator identifies the vehicle
from guesses 30 % off and the controller adapts to its estimates. The script
prints the flight's summary (tracking, attitude, corridors, saturation, every
parameter against the truth, speed) and writes two figures:

- ``--out`` (``quadcart.plot.tracking``): the reference against the flown path
  with the corridors, the position and attitude errors, the motor commands
  with the saturated stretches and the cart angle;
- ``--identification-out`` (``quadcart.plot.identification``): the gyro
  against the true body rates and every parameter's convergence with its ±3σ
  band and the truth.

With ``--log`` it also writes the MCAP flight log, for Foxglove or
``examples/from_log.py``.

Run it after ``pip install "quadcart[plot]"``::

    python examples/closed_loop.py                    # closed_loop.png, closed_loop-identification.png
    python examples/closed_loop.py --log flight.mcap  # and the flight log
    python examples/closed_loop.py --scenario my.toml --duration 5
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import quadcart
import quadcart.plot


def print_summary(flight: quadcart.FlightResult) -> None:
    """The summary of ``flight`` as a table."""
    s = flight.summary
    print(
        f"{flight.scenario.get('name', 'scenario')}: {s['sim_s']:.1f} s simulated in {s['wall_s']:.2f} s"
        f" ({s['real_time_factor']:.0f}x real time), {len(flight)} controller steps"
    )
    print(f"  tracking error      rmse {1e3 * s['tracking_rmse_m']:.2f} mm, max {1e3 * s['tracking_max_m']:.2f} mm")
    print(f"  attitude error      max {s['attitude_error_max_deg']:.3f} deg")
    print(f"  corridor violation  max {1e3 * s['corridor_violation_max_m']:.2f} mm")
    print(f"  saturated           {s['saturation_s']:.3f} s")
    if s["parameters"]:
        print(f"  {'parameter':<22} {'estimate':>12} {'± std':>10} {'truth':>12} {'error':>9}")
        for name, p in s["parameters"].items():
            print(
                f"  {name:<22} {p['estimate']:12.5g} {p['std']:10.2g} {p['truth']:12.5g} {p['error_pct']:8.2f} %"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description="Fly the default mission in closed loop and draw it.")
    parser.add_argument("--scenario", type=Path, help="scenario TOML (docs/scenario.md); default: the default mission")
    parser.add_argument("--duration", type=float, help="simulated seconds (default: the trajectory and the settle)")
    parser.add_argument("--log", type=Path, help="also write the MCAP flight log here")
    parser.add_argument("--out", type=Path, default=Path("closed_loop.png"), help="tracking figure (PNG)")
    parser.add_argument(
        "--identification-out", type=Path,
        help="identification figure (PNG); default: the --out name with -identification",
    )
    parser.add_argument("--dpi", type=float, default=100.0)
    args = parser.parse_args()

    scenario = quadcart.Scenario.from_toml(args.scenario) if args.scenario else quadcart.Scenario.default()
    if args.duration is not None:
        changed: dict[str, Any] = scenario.to_dict()
        changed["duration"] = args.duration
        scenario = quadcart.Scenario.from_dict(changed)

    flight = quadcart.simulate(scenario, log=args.log)
    print_summary(flight)
    if args.log:
        print(f"wrote {args.log}")

    fig = quadcart.plot.tracking(flight)
    fig.savefig(args.out, dpi=args.dpi, pil_kwargs={"optimize": True})
    print(f"wrote {args.out}")
    if flight.parameter_names:  # the estimator ran
        out = args.identification_out or args.out.with_name(f"{args.out.stem}-identification{args.out.suffix}")
        fig = quadcart.plot.identification(flight)
        fig.suptitle("Online identification during the mission: estimates, ±3σ and the truth")
        fig.savefig(out, dpi=args.dpi, pil_kwargs={"optimize": True})
        print(f"wrote {out}")


if __name__ == "__main__":
    main()
