"""3. Closed-loop simulation against rotorpy's `Environment` with `SE3Control`.

Both fly the same vehicle, rotorpy's default quadrotor (the AscTec
Hummingbird of `rotorpy.vehicles.hummingbird_params`, which
`rotorpy.vehicles.multirotor` imports as its default), loaded as a quadcart
`Vehicle`: body mass and inertia, the four hubs and spin directions, thrust
`k_η ω²` and reaction torque `k_m ω²` at full speed `ω_max` (quadcart's
`max_thrust · u²` with `u = ω/ω_max`), motor lag `τ_m`. rotorpy's
aerodynamic extras (frame drag, rotor drag, translational lift), which quadcart
does not model, are off (`aero=False`), so that both integrate the same rigid
body with first-order motors. (rotorpy's Crazyflie preset cannot be loaded:
its inertia, `I_zz > I_xx + I_yy`, fails quadcart's triangle-inequality
check.)

The mission: one lap of a circle of radius 1 m at 1 m height in 10 s, as a
minimum-snap trajectory through 12 equally spaced waypoints from rest to rest
with zero yaw, planned by each simulator's own planner (quadcart's scenario
planner; rotorpy's `MinSnap` with `v_avg` = chord / segment time, the same
polynomial, part 1), and 10 s of simulated flight. Each call does everything:
building the simulation, planning, flying, returning the arrays. rotorpy:
`Environment(...).run(t_final=10, terminate=False)`, its adaptive RK45 over
each step, true-state feedback, at its default 100 Hz and at 222 Hz. quadcart:
`quadcart.simulate(scenario)`, fixed-step RK4 at 1 kHz, the controller at
100 Hz or 222 Hz on the true state (`mode = "nominal"`), with and without the
parameter EKF running on the simulated IMU.

Real-time factor = simulated time / wall time of the call (rotorpy stops one
step after 10 s: 10.01 s at 100 Hz). Tracking RMSE: the distance
of the centre of mass from the reference, root mean square over the
controller steps, for both.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

import quadcart
from common import Config, Section, optional_import
from harness import Candidate, Timing, fmt_factor, fmt_timing, interleaved

DURATION = 10.0
RADIUS = 1.0
SEGMENTS = 12


def circle() -> np.ndarray:
    angle = np.linspace(0.0, 2.0 * np.pi, SEGMENTS + 1)
    wp = np.column_stack([RADIUS * np.cos(angle), RADIUS * np.sin(angle), np.ones(SEGMENTS + 1)])
    wp[-1] = wp[0]
    return wp


def vehicle_dict(q: dict[str, Any]) -> dict[str, Any]:
    """A rotorpy parameter dict as a quadcart vehicle (schema of `docs/vehicle.md`)."""
    w_max = float(q["rotor_speed_max"])
    rotors = [
        {
            "position": [float(x) for x in q["rotor_pos"][key]],
            "axis": [0.0, 0.0, 1.0],
            "direction": int(direction),
            "max_thrust": float(q["k_eta"]) * w_max**2,
            "max_torque": float(q["k_m"]) * w_max**2,
            "time_constant": float(q["tau_m"]),
        }
        for key, direction in zip(q["rotor_pos"], q["rotor_directions"], strict=True)
    ]
    inertia = [
        [q["Ixx"], q["Ixy"], q["Ixz"]],
        [q["Ixy"], q["Iyy"], q["Iyz"]],
        [q["Ixz"], q["Iyz"], q["Izz"]],
    ]
    return {
        "body": {"mass": float(q["mass"]), "inertia": [[float(v) for v in r] for r in inertia]},
        "rotor": rotors,
    }


def scenario(q: dict[str, Any], rate: float, estimator: bool, physics: float = 1000.0) -> dict[str, Any]:
    wp = circle()
    return {
        "name": "rotorpy vehicle, circle",
        "seed": 0,
        "duration": DURATION,
        "vehicle": vehicle_dict(q),
        "trajectory": {
            "waypoints": wp.tolist(),
            "durations": [DURATION / SEGMENTS] * SEGMENTS,
            "yaw": "zero",
        },
        "estimator": {"enabled": estimator, "cart_aware": False},
        "controller": {"mode": "nominal", "cart_aware": False},
        "rates": {"physics": physics, "imu": rate, "control": rate},
    }


def simulate_function() -> Any:
    """`quadcart.simulate`, or from the extension module before the package exports it."""
    f = getattr(quadcart, "simulate", None)
    if f is None:
        f = getattr(getattr(quadcart, "_core", None), "simulate", None)
    return f


def run(cfg: Config) -> Section:
    settings = cfg.timing()
    simulate = simulate_function()
    params, params_err = optional_import("rotorpy.vehicles.hummingbird_params")
    env_mod, env_err = optional_import("rotorpy.environments")
    rotorpy_err = params_err or env_err
    if params is not None and env_mod is not None:
        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.trajectories.minsnap import MinSnap
        from rotorpy.vehicles.multirotor import Multirotor

        q = params.quad_params
    else:
        # The vehicle in rotorpy's units, so that quadcart still runs.
        q = None
    rates = (100.0,) if cfg.quick else (100.0, 222.0)
    last: dict[str, Any] = {}
    own: dict[str, list[float]] = {}  # quadcart's reported real-time factors, per call
    cands: list[Candidate] = []
    labels: dict[str, tuple[str, float, str]] = {}
    # (control rate, EKF, physics rate): quadcart's defaults at both control rates, with and
    # without the EKF, and once with one RK4 step per control period (as rotorpy takes one
    # RK45 solve per step), to show where quadcart's time goes.
    variants = [(rate, est, 1000.0) for rate in rates for est in ((False,) if cfg.quick else (False, True))]
    if not cfg.quick:
        variants.append((100.0, False, 100.0))
    if simulate is not None and q is not None:
        for rate, est, physics in variants:
            name = f"quadcart {rate:.0f} Hz" + (" + EKF" if est else "")
            if physics != 1000.0:
                name += f", RK4 {physics:.0f} Hz"
            sc = scenario(q, rate, est, physics)

            def ours(sc: dict[str, Any] = sc, name: str = name) -> None:
                last[name] = simulate(copy.deepcopy(sc))
                own.setdefault(name, []).append(float(last[name].summary["real_time_factor"]))

            cands.append(Candidate(name, ours))
            how = "RK4 1 kHz" if physics == 1000.0 else f"RK4 {physics:.0f} Hz (one step a control period)"
            labels[name] = ("quadcart `simulate`", rate, how + (", EKF on the IMU" if est else ""))
    if q is not None and env_mod is not None:
        environment = env_mod.Environment
        wp = circle()
        chord = float(np.linalg.norm(wp[1] - wp[0]))
        hover = float(np.sqrt(q["mass"] * 9.81 / 4.0 / q["k_eta"]))
        for rate in rates:
            name = f"rotorpy {rate:.0f} Hz"

            def peer(rate: float = rate, name: str = name) -> None:
                trajectory = MinSnap(wp, v_max=1e6, v_avg=chord / (DURATION / SEGMENTS), verbose=False)
                initial = {
                    "x": wp[0].copy(),
                    "v": np.zeros(3),
                    "q": np.array([0.0, 0.0, 0.0, 1.0]),
                    "w": np.zeros(3),
                    "wind": np.zeros(3),
                    "rotor_speeds": np.full(4, hover),
                }
                env = environment(
                    vehicle=Multirotor(q, initial_state=initial, aero=False),
                    controller=SE3Control(q),
                    trajectory=trajectory,
                    sim_rate=rate,
                )
                last[name] = env.run(t_final=DURATION, terminate=False)

            cands.append(Candidate(name, peer))
            labels[name] = ("rotorpy `Environment` + `SE3Control`", rate, "RK45 (scipy) per step")
    timings = interleaved(cands, **settings)  # type: ignore[arg-type]
    rows: list[list[str]] = []
    failures: list[str] = []
    values: dict[str, float] = {}
    for c in cands:
        tm: Timing = timings[c.name]
        what, rate, how = labels[c.name]
        if tm.error:
            failures.append(f"closed loop: {c.name} failed: {tm.error}")
        rmse = float("nan")
        own_rtf = "–"
        sim_s = DURATION
        if c.name in last:
            r = last[c.name]
            if c.name.startswith("quadcart"):
                err = np.asarray(r.tracking_error)
                rmse = float(np.sqrt(np.mean(err**2)))
                if abs(rmse - r.summary["tracking_rmse_m"]) > 1e-12:
                    failures.append(f"closed loop: {c.name} RMSE {rmse} differs from its summary")
                own_rtf = f"{np.median(own[c.name]):.0f}"
                sim_s = float(r.summary["sim_s"])
            else:
                err = np.linalg.norm(r["state"]["x"] - r["flat"]["x"], axis=1)
                rmse = float(np.sqrt(np.mean(err**2)))
                sim_s = float(r["time"][-1])
            # rotorpy adds its step to a float time until it reaches t_final: one step more.
            if not DURATION - 1e-9 <= sim_s <= DURATION + 1.0 / rate + 1e-9:
                failures.append(f"closed loop: {c.name} flew {sim_s} s, not {DURATION} s")
        rtf = sim_s / tm.median if tm.ok else float("nan")
        values[f"rtf {c.name}"] = rtf
        values[f"rmse {c.name}"] = rmse
        rows.append(
            [
                what,
                f"{rate:.0f} Hz",
                how,
                fmt_timing(tm),
                f"{rtf:.1f}" if rtf < 100 else f"{rtf:.0f}",
                own_rtf,
                f"{1e3 * rmse:.3g} mm",
            ]
        )
    # Real-time factor ratios, quadcart without the EKF over rotorpy, at equal control rates.
    notes = []
    for rate in rates:
        ours_rtf = values.get(f"rtf quadcart {rate:.0f} Hz")
        peer_rtf = values.get(f"rtf rotorpy {rate:.0f} Hz")
        if ours_rtf and peer_rtf and np.isfinite(ours_rtf) and np.isfinite(peer_rtf):
            values[f"rtf ratio {rate:.0f}"] = ours_rtf / peer_rtf
            notes.append(f"both at {rate:.0f} Hz, {fmt_factor(ours_rtf / peer_rtf)}")
    if q is None:
        rows.append(["rotorpy", "–", "–", "not installed", "–", "–", "–"])
    if simulate is None:
        rows.append(["quadcart `simulate`", "–", "–", "not in this build of quadcart", "–", "–", "–"])
    section = Section.compared(
        "Closed-loop simulation, 10 s tracking a circle",
        [
            "simulator",
            "control rate",
            "integration",
            "wall time per 10 s flight",
            "real-time factor",
            "quadcart's own (loop only)",
            "tracking RMSE",
        ],
        rows, failures, [f"rotorpy: {rotorpy_err}"] if q is None else [], values
    )
    ours_222, peer_100 = values.get("rtf quadcart 222 Hz"), values.get("rtf rotorpy 100 Hz")
    if ours_222 and peer_100 and np.isfinite(ours_222) and np.isfinite(peer_100):
        values["rtf ratio defaults"] = ours_222 / peer_100
        notes.append(
            f"each at its default rate (quadcart 222 Hz, rotorpy 100 Hz, 2.2× fewer steps): "
            f"{fmt_factor(ours_222 / peer_100)}"
        )
    coarse, peer_100 = values.get("rtf quadcart 100 Hz, RK4 100 Hz"), values.get("rtf rotorpy 100 Hz")
    fine = values.get("rtf quadcart 100 Hz")
    if coarse and peer_100 and fine and np.isfinite(coarse) and np.isfinite(peer_100):
        notes.append(
            f"with one RK4 step per control period instead of ten, {fmt_factor(coarse / peer_100)} "
            f"({fmt_factor(coarse / fine)} faster than at 1 kHz, tracking RMSE "
            f"{1e3 * values['rmse quadcart 100 Hz, RK4 100 Hz']:.3g} mm): most of quadcart's time is its "
            "fixed 1 kHz physics"
        )
    if notes:
        section.notes.append(
            "Real-time factor of quadcart (without the EKF) over rotorpy's: " + "; ".join(notes) + "."
        )
    section.notes.append(
        "rotorpy's default quadrotor (Hummingbird, 0.5 kg) in both, its aerodynamic terms off; one lap of a "
        "1 m circle in 10 s, minimum snap through 12 waypoints from rest to rest, zero yaw. Wall time of the "
        'whole call (setup, planning, flight, results). "quadcart\'s own" is the real-time factor '
        "`simulate` reports for its loop alone."
    )
    return section
