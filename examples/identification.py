"""Identify the Prometheus' parameters from a simulated flight (thesis Figs. 3.1, 3.2).

A short open-loop flight around hover, excited by doublets on roll, pitch and
yaw in turn and a slow collective sine, is simulated by quadcart-core's model
(``quadcart.simulate_open_loop``, physics at 888 Hz). Its gyro and body-z
accelerometer are sampled at the thesis' 222 Hz with white noise, and the
parameter-identification EKF (``quadcart.identify``) runs over the recording
from initial guesses 30 % off. The figure shows:

- left (Fig. 3.1): the measured body rates against the filter's estimate ω̂;
- right (Fig. 3.2): every parameter converging, with its ±3σ band and the truth.

The cart is held at angle 0, so the truth is ``ParameterEkf(vehicle).estimate()``
(the filter's parameters of the nominal vehicle). Nothing holds the vehicle
open loop: over the default 10 s it stays within about 10° of level while it
drifts some metres, and much longer flights tip over.

Run it after ``pip install "quadcart[plot]"``::

    python examples/identification.py                      # writes identification.png
    python examples/identification.py --duration 5 --out id.png
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

import quadcart
import quadcart.plot

IMU_RATE = 222.0  # Hz: IMU samples, estimator updates and command updates
SUBSTEPS = 4  # physics steps per IMU sample
# Relative rotor-speed changes that roll, pitch and yaw a quad X (front left,
# front right, rear right, rear left; body x forward, y left).
MIX = np.array([[1.0, -1.0, -1.0, 1.0], [-1.0, -1.0, 1.0, 1.0], [1.0, -1.0, 1.0, -1.0]])


def excitation(vehicle: quadcart.Vehicle, duration: float, amplitude: float) -> NDArray[np.float64]:
    """Motor commands ``(n, 4)``, one per IMU period: the hover command scaled
    by doublet pairs (+, -, -, +, so that the attitude comes back) on roll,
    pitch and yaw (three times stronger) in turn, and by a 1.3 Hz collective
    sine of 2 % for the thrust and the motor lag. Scaling the hover command,
    rather than adding to it, keeps its torques balanced about the centre of mass."""
    n = int(round(duration * IMU_RATE))
    t = np.arange(n) / IMU_RATE
    scale = np.ones((n, 4))
    half = 0.08  # s, each step of a doublet
    strength = (1.0, 1.0, 3.0)  # yaw: the reaction torques are weak
    for axis in range(3):
        for start in np.arange(0.2 + 0.4 * axis, duration - 4 * half, 1.2):
            for k, sign in enumerate((1.0, -1.0, -1.0, 1.0)):
                active = (t >= start + k * half) & (t < start + (k + 1) * half)
                scale[active] *= 1.0 + sign * strength[axis] * amplitude * MIX[axis]
    scale *= 1.0 + 0.02 * np.sin(2.0 * math.pi * 1.3 * t)[:, None]
    u: NDArray[np.float64] = quadcart.hover_command(vehicle) * scale
    return u


def main() -> None:
    parser = argparse.ArgumentParser(description="Identify the parameters from a simulated flight (Figs. 3.1, 3.2).")
    parser.add_argument("--duration", type=float, default=10.0, help="seconds of flight (default 10)")
    parser.add_argument("--amplitude", type=float, default=0.04, help="doublet amplitude, fraction of rotor speed")
    parser.add_argument("--seed", type=int, default=1, help="seed of the IMU noise")
    parser.add_argument("--out", type=Path, default=Path("identification.png"), help="PNG to write")
    parser.add_argument("--dpi", type=float, default=100.0)
    args = parser.parse_args()

    vehicle = quadcart.Vehicle.prometheus()
    rng = np.random.default_rng(args.seed)

    # The flight: each command held over one IMU period, integrated in SUBSTEPS RK4 steps.
    u = excitation(vehicle, args.duration, args.amplitude)
    dt = 1.0 / (IMU_RATE * SUBSTEPS)
    flight = quadcart.simulate_open_loop(vehicle, np.repeat(u, SUBSTEPS, axis=0), len(u) * SUBSTEPS * dt, dt=dt)

    # The IMU at 222 Hz: body rates and the specific force along body z (the
    # rotor thrusts over the mass), with white noise.
    every = slice(None, None, SUBSTEPS)
    t = flight["t"][every]
    gyro = flight["omega"][every] + rng.normal(0.0, 2e-3, (len(t), 3))
    max_thrust = np.array([rotor.max_thrust for rotor in vehicle.rotors])
    accel_z = flight["motor"][every] ** 2 @ max_thrust / vehicle.mass + rng.normal(0.0, 0.03, len(t))
    u_in = np.vstack([u[:1], u])  # row k was held over (t[k-1], t[k]]

    # The filter, from guesses 30 % off (the offsets start at the geometric centre).
    truth = {name: value for name, (value, _) in quadcart.ParameterEkf(vehicle).estimate().items()}
    result = quadcart.identify(
        vehicle, t, gyro, accel_z, u_in,
        initial={
            "max_thrust_over_mass": 1.3 * truth["max_thrust_over_mass"],
            "max_thrust_over_ixx": 0.7 * truth["max_thrust_over_ixx"],
            "max_thrust_over_iyy": 1.3 * truth["max_thrust_over_iyy"],
            "max_torque_over_izz": 0.7 * truth["max_torque_over_izz"],
            "cog_offset_x": 0.0,
            "cog_offset_y": 0.0,
            "motor_time_constant": 1.3 * truth["motor_time_constant"],
        },
    )

    print(f"{len(t)} IMU samples over {t[-1]:.1f} s; final estimates:")
    print(f"  {'parameter':<22} {'estimate':>12} {'± std':>10} {'truth':>12}")
    for name, (value, std) in result.final.items():
        print(f"  {name:<22} {value:12.5g} {std:10.2g} {truth[name]:12.5g}")

    fig = quadcart.plot.identification(result, truth=vehicle)
    fig.suptitle(f"Identification from a simulated {t[-1]:.0f} s excitation flight (thesis Figs. 3.1, 3.2)")
    fig.savefig(args.out, dpi=args.dpi, pil_kwargs={"optimize": True})
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
