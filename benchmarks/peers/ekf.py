"""4. One step of the 15-state parameter-identification EKF against the same
filter written in numpy on filterpy's `ExtendedKalmanFilter`.

The filterpy filter is `quadcart.ParameterEkf`'s default configuration
(`docs/estimator.md`) without the warm start and with the centripetal
lever-arm term only, written again here: state
`[ω, u (4), ln β_m, ln β_x, ln β_y, ln β_ψ, ξ_x, ξ_y, ln τ, ln β_z]`, the
exact first-order motor lag with the exact thrust integral over the held
command, the gyroscopic term (which carries `β_z`), untilted rotors, the
accelerometer's centripetal lever-arm term with the IMU at the frame origin,
not cart-aware, analytic Jacobians, process noise `Q Δt` with the offsets'
density mapped through the logistic's slope, and filterpy's Joseph-form
update followed by quadcart's covariance floor. Left out of the filterpy
version, so that it does strictly less: the robust weighting, the bounds, the
divergence checks and the periodic Cholesky factorisation of `P` (no update
is downweighted and no bound acts on the data here; the check below asserts
it).

Both filters run over the same simulated flight (open-loop doublets of the
*Prometheus* around hover at 222 Hz, gyro and accelerometer noise); their
parameter estimates and covariance must agree to 1e-6 (relative) at the end
before their times are compared.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

import quadcart
from common import Config, Section, optional_import
from harness import Candidate, fmt_ratio, fmt_timing, interleaved

DT = 1.0 / 222.0
GRAVITY = 9.81
TOLERANCE = 1e-6
STEPS = 600  # filter steps per timed pass


def flight(vehicle: quadcart.Vehicle, steps: int, seed: int = 7) -> dict[str, np.ndarray]:
    """Open-loop roll, pitch and yaw doublets and collective steps around
    hover, `steps` samples at 222 Hz: gyro (N, 3), body-z specific force (N,)
    and the command held over each sample interval (N − 1, 4)."""
    rng = np.random.default_rng(seed)
    hover = quadcart.hover_command(vehicle)
    t = np.arange(steps) * DT
    # Mixing of roll, pitch, yaw and collective onto the quad X rotors (FL, FR, RR, RL).
    mix = np.array([[-1, 1, 1, -1], [1, 1, -1, -1], [1, -1, 1, -1], [1, 1, 1, 1]], dtype=float)
    u = np.tile(hover, (steps, 1))
    period = 0.6
    for axis, amplitude in enumerate((0.03, 0.03, 0.05, 0.04)):
        phase = (t - 0.1 - 0.15 * axis) % period
        pulse = np.where(phase < 0.06, 1.0, np.where(phase < 0.12, -1.0, 0.0))
        u += amplitude * pulse[:, None] * mix[axis]
    u = np.clip(u, 0.0, 1.0)
    sim = quadcart.simulate_open_loop(vehicle, u, steps * DT, dt=DT)
    thrust = np.array([r.max_thrust for r in vehicle.rotors])
    accel_z = (sim["motor"] ** 2 @ thrust) / vehicle.mass
    gyro = sim["omega"] + rng.normal(0.0, 2.2e-3, sim["omega"].shape)
    return {
        # Sample 0 is at t = 0 (hover, before any command); sample k ≥ 1 ends the
        # interval over which u_in[k − 1] was held.
        "gyro": gyro,
        "accel_z": accel_z + rng.normal(0.0, 0.03, steps + 1),
        "u_in": u,
    }


def skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class Model:
    """The identification model of `quadcart-estimator` (default configuration)."""

    def __init__(self, vehicle: quadcart.Vehicle) -> None:
        rotors = vehicle.rotors
        self.p = np.array([r.position for r in rotors])  # (4, 3)
        self.n = np.array([r.axis for r in rotors])
        self.d = np.array([r.direction for r in rotors])
        self.arm = float(np.max(np.hypot(self.p[:, 0], self.p[:, 1])))
        mass, com, inertia = vehicle.mass_properties(0.0)
        self.centre0 = np.array([0.0, 0.0, com[2]])
        self.imu = np.zeros(3)
        thrust = float(np.mean([r.max_thrust for r in rotors]))
        torque = float(np.mean([r.max_torque for r in rotors]))
        tau = float(np.mean([r.time_constant for r in rotors]))
        self.initial = np.array(
            [
                thrust / mass,
                thrust / inertia[0, 0],
                thrust / inertia[1, 1],
                torque / inertia[2, 2],
                com[0],
                com[1],
                tau,
                thrust / inertia[2, 2],
            ]
        )

    def slope(self, xi: float) -> float:
        t = math.tanh(0.5 * xi)
        return max(0.5 * self.arm * (1.0 - t * t), 1e-9 * self.arm)

    def x0(self) -> np.ndarray:
        x = np.zeros(15)
        v = self.initial
        theta = np.zeros(8)
        for k in (0, 1, 2, 3, 6, 7):
            theta[k] = math.log(v[k])
        for k in (4, 5):
            r = v[k] / self.arm
            theta[k] = math.log((1.0 + r) / (1.0 - r))
        x[7:] = theta
        x[3:7] = math.sqrt(min(max(GRAVITY / v[0] / 4.0, 0.0), 1.0))
        return x

    def decode(self, x: np.ndarray) -> dict[str, Any]:
        e = np.exp(x[[7, 8, 9, 10, 14]])
        beta_m, bx, by, bpsi, bz = e
        tx, ty = math.tanh(0.5 * x[11]), math.tanh(0.5 * x[12])
        arm = self.arm
        return {
            "beta_m": beta_m,
            "beta": np.array([bx, by, bz]),
            "g": np.array([bpsi * bx / bz, bpsi * by / bz, bpsi]),
            "centre": self.centre0 + np.array([arm * tx, arm * ty, 0.0]),
            "slope": (0.5 * arm * (1.0 - tx * tx), 0.5 * arm * (1.0 - ty * ty)),
            "tau": math.exp(x[13]),
        }

    def transition(self, x: np.ndarray, d: dict[str, Any], u_in: np.ndarray, dt: float):
        """`(x⁻, F)`: the prediction over `dt` with `u_in` held, and its Jacobian."""
        tau = d["tau"]
        e = math.exp(-dt / tau)
        one_e, one_e2 = 1.0 - e, 1.0 - e * e
        s = np.clip(u_in, 0.0, 1.0)
        delta = x[3:7] - s
        a = tau * one_e - e * dt
        integral = s * s * dt + 2.0 * s * delta * tau * one_e + delta * delta * 0.5 * tau * one_e2
        d_integral = 2.0 * s * tau * one_e + delta * tau * one_e2
        tau_integral = 2.0 * s * delta * a + delta * delta * (0.5 * tau * one_e2 - e * e * dt)
        beta, g = d["beta"], d["g"]
        arms = np.cross(self.p - d["centre"], self.n)  # (p_i − c) × n_i, (4, 3)
        dn = self.n * self.d[:, None]
        v = arms * beta + dn * g  # rotor vectors (4, 3)
        t_sum = integral @ arms
        r_sum = integral @ dn
        n_sum = integral @ self.n
        w = x[0:3]
        # Gyroscopic term −B (ω × B⁻¹ ω) and its Jacobians (C = 1 without cart awareness).
        b_inv = 1.0 / beta
        vv = w * b_inv
        h = np.cross(w, vv)
        gyro = -(beta * h)
        j_omega = beta[:, None] * (skew(vv) - skew(w) * b_inv[None, :])
        x_next = x.copy()
        x_next[3:7] = s + delta * e
        x_next[0:3] += beta * t_sum + g * r_sum + gyro * dt
        f = np.eye(15)
        f[0:3, 0:3] += j_omega * dt
        f[0:3, 3:7] = v.T * d_integral
        f[0:3, 8] = np.array([1.0, 0.0, 0.0]) * (beta[0] * t_sum[0] + g[0] * r_sum[0])
        f[0:3, 9] = np.array([0.0, 1.0, 0.0]) * (beta[1] * t_sum[1] + g[1] * r_sum[1])
        f[0:3, 10] = g * r_sum
        f[0:3, 11] = beta * np.cross([1.0, 0.0, 0.0], n_sum) * (-d["slope"][0])
        f[0:3, 12] = beta * np.cross([0.0, 1.0, 0.0], n_sum) * (-d["slope"][1])
        f[0:3, 13] = tau_integral @ v
        for a_idx, col in ((0, 8), (1, 9), (2, 14)):
            ea = np.zeros(3)
            ea[a_idx] = 1.0
            c = -ea * (beta[a_idx] * h[a_idx]) + beta * np.cross(w, ea) * vv[a_idx]
            f[0:3, col] += c * dt
        idx = np.arange(3, 7)
        f[idx, idx] = e
        f[idx, 13] = delta * e * dt / tau
        return x_next, f

    def measurement(self, x: np.ndarray, d: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        """`(h(x), H)`: predicted `[ω, accel_z]` and the 4 × 15 Jacobian."""
        u = x[3:7]
        nz = self.n[:, 2]
        hm = np.zeros((4, 15))
        hm[0, 0] = hm[1, 1] = hm[2, 2] = 1.0
        hm[3, 3:7] = d["beta_m"] * nz * 2.0 * u
        accel = d["beta_m"] * float(nz @ (u * u))
        hm[3, 7] = accel
        w = x[0:3]
        lever = self.imu - d["centre"]
        wd = float(w @ lever)
        accel += w[2] * wd - float(w @ w) * lever[2]
        hm[3, 0:3] += lever * w[2] + np.array([0.0, 0.0, wd]) - 2.0 * lever[2] * w
        hm[3, 11] -= d["slope"][0] * w[2] * w[0]
        hm[3, 12] -= d["slope"][1] * w[2] * w[1]
        return np.array([w[0], w[1], w[2], accel]), hm


def filterpy_filter(filterpy_ekf: Any, model: Model):
    """A filterpy `ExtendedKalmanFilter` set up as `quadcart.ParameterEkf(vehicle)`,
    and the function doing one predict + update on it."""
    ekf = filterpy_ekf.ExtendedKalmanFilter(dim_x=15, dim_z=4)
    x = model.x0()
    ekf.x = x
    p0 = np.zeros(15)
    p0[0:3] = 0.1**2
    p0[3:7] = 0.05**2
    p0[7:11] = 0.7**2
    p0[[11, 12]] = [(0.03 / model.slope(x[k])) ** 2 for k in (11, 12)]
    p0[13] = 0.7**2
    p0[14] = 0.7**2
    ekf.P = np.diag(p0)
    q = np.zeros(15)
    q[0:3] = 1e-4**2
    q[3:7] = 1e-5**2
    q[7:11] = 1e-3**2
    q[[11, 12]] = 1e-7**2
    q[13] = 1e-3**2
    q[14] = 1e-3**2
    ekf.R = np.diag([3e-3**2] * 3 + [0.1**2])
    cache: dict[str, Any] = {}
    diag = np.arange(15)

    def predict_x(u: Any = 0) -> None:
        ekf.x = cache["x_next"]

    ekf.predict_x = predict_x

    def jacobian(x: np.ndarray) -> np.ndarray:
        z, hm = model.measurement(x, cache["decoded"])
        cache["hx"] = z
        return hm

    def hx(x: np.ndarray) -> np.ndarray:
        return cache["hx"]

    def step(gyro: np.ndarray, accel_z: float, u_in: np.ndarray, dt: float) -> None:
        x = ekf.x
        decoded = model.decode(x)
        cache["decoded"] = decoded
        x_next, f = model.transition(x, decoded, u_in, dt)
        cache["x_next"] = x_next
        qd = q.copy()
        qd[11] /= model.slope(x[11]) ** 2
        qd[12] /= model.slope(x[12]) ** 2
        ekf.F = f
        ekf.Q = np.diag(qd * dt)
        ekf.predict()
        ekf.update(np.array([gyro[0], gyro[1], gyro[2], accel_z]), jacobian, hx)
        p = ekf.P
        p[diag, diag] = np.maximum(p[diag, diag], 1e-12)

    return ekf, step


def estimates(x: np.ndarray, model: Model) -> np.ndarray:
    """The eight estimated parameters in physical units, `quadcart.PARAMETER_NAMES` order."""
    v = np.exp(x[7:15])
    v[4] = model.arm * math.tanh(0.5 * x[11])
    v[5] = model.arm * math.tanh(0.5 * x[12])
    return v


def run(cfg: Config) -> Section:
    settings = cfg.timing()
    filterpy_kalman, err = optional_import("filterpy.kalman")
    vehicle = quadcart.Vehicle.prometheus()
    steps = 100 if cfg.quick else STEPS
    data = flight(vehicle, steps)
    gyro = list(data["gyro"][1:])
    accel = [float(a) for a in data["accel_z"][1:]]
    u_in = list(data["u_in"])
    model = Model(vehicle)
    last: dict[str, Any] = {}

    # The configuration the filterpy version writes again.
    as_filterpy: dict[str, Any] = {"warm_start": {"duration": 0.0}, "lever_arm": "centripetal"}

    def ours() -> None:
        ekf = quadcart.ParameterEkf(vehicle, **as_filterpy)
        update = ekf.update
        accepted = True
        for k in range(steps):
            accepted &= update(gyro[k], accel[k], u_in[k], DT)
        last["quadcart"] = (ekf, accepted)

    t_all = np.arange(steps + 1) * DT
    u_all = np.vstack([quadcart.hover_command(vehicle)[None, :], data["u_in"]])

    def ours_batch() -> None:
        # identify: the first sample is an update without prediction, then `steps` steps.
        last["identify"] = quadcart.identify(t_all, data["gyro"], data["accel_z"], u_all, vehicle, **as_filterpy)

    cands = [
        Candidate("quadcart `ParameterEkf.update`", ours),
        Candidate("quadcart `identify` (whole recording)", ours_batch),
    ]
    if filterpy_kalman is not None:

        def peer() -> None:
            ekf, step = filterpy_filter(filterpy_kalman, model)
            for k in range(steps):
                step(gyro[k], accel[k], u_in[k], DT)
            last["filterpy"] = ekf

        cands.append(Candidate("filterpy `ExtendedKalmanFilter` (numpy)", peer))
    timings = interleaved(cands, **settings)  # type: ignore[arg-type]
    for t in timings.values():  # per filter step
        t.times = [x / steps for x in t.times]
        if t.estimated is not None:
            t.estimated /= steps
    failures: list[str] = []
    ours_t = timings["quadcart `ParameterEkf.update`"]
    rows: list[list[str]] = []
    values: dict[str, float] = {}
    ref = None
    if "quadcart" in last:
        ekf, accepted = last["quadcart"]
        if not accepted:
            failures.append("EKF: quadcart downweighted an update; the filterpy version does not")
        final = ekf.estimate()
        ref = np.array([final[name][0] for name in quadcart.PARAMETER_NAMES])
        ref_p = np.asarray(ekf.covariance)
    for c in cands:
        tm = timings[c.name]
        if tm.error:
            failures.append(f"EKF: {c.name} failed: {tm.error}")
        diff = "–"
        if c.name.startswith("filterpy") and "filterpy" in last and ref is not None:
            fp = last["filterpy"]
            est = estimates(fp.x, model)
            rel = float(np.max(np.abs(est - ref) / np.maximum(np.abs(ref), 1e-3)))
            rel_p = float(np.max(np.abs(fp.P - ref_p)) / np.max(np.abs(ref_p)))
            diff = f"{rel:.1e} (P: {rel_p:.1e})"
            if not (rel <= TOLERANCE and rel_p <= TOLERANCE):
                failures.append(f"EKF: filterpy estimates differ by {rel:.2e}, covariance by {rel_p:.2e}")
                diff += " ✗"
        elif c.name.startswith("quadcart `identify`") and "identify" in last and ref is not None:
            final = last["identify"]["final"]
            est = np.array([final[name][0] for name in quadcart.PARAMETER_NAMES])
            rel = float(np.max(np.abs(est - ref) / np.maximum(np.abs(ref), 1e-3)))
            diff = f"{rel:.1e} (not compared: starts with an update at t = 0)"
        if tm.ok:
            values[c.name] = tm.median
        ratio = "1" if c.name == "quadcart `ParameterEkf.update`" else fmt_ratio(tm, ours_t)
        rows.append([c.name, fmt_timing(tm), ratio, diff])
    if filterpy_kalman is None:
        rows.append(["filterpy `ExtendedKalmanFilter` (numpy)", "not installed", "–", "–"])
    section = Section.compared(
        "Parameter-identification EKF, one step (predict + update)",
        [
            "implementation",
            "time per step",
            "vs `ParameterEkf.update`",
            "largest relative difference of the estimates",
        ],
        rows, failures, [f"filterpy: {err}"] if filterpy_kalman is None else [], values
    )
    section.notes.append(
        f"The *Prometheus*, the default filter configuration without the warm start and with the centripetal lever arm only, {steps} steps of a 222 Hz open-loop flight with "
        "doublets, each pass from a new filter, called step by step from Python (the data as "
        "prepared Python lists); `identify` runs the whole recording in Rust in one call. The "
        "filterpy version is the same model in numpy with analytic Jacobians and filterpy's "
        "Joseph-form update, without the robust weighting, bounds or divergence checks; relative differences are "
        "of the eight estimates after the last step (offsets relative to 1 mm) and of the covariance "
        "(relative to its largest entry)."
    )
    return section
