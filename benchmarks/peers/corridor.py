"""2. Corridor-constrained planning against the same QP in cvxpy + Clarabel.

The problem of the corridor bench: random unit steps, 1 s segments, degree 7,
minimum snap, zero end velocity, acceleration and jerk, and the sampled
corridor of the thesis (4.26)-(4.28) on every segment: half-width 0.1 m
(∞-norm of the offset from the segment's line) at `n_c = 10` samples
`τ_j = j/(n_c + 1)` of each segment.

The peer is the textbook formulation written with cvxpy: the power
coefficients of every segment and axis as unknowns, the waypoints, the
continuity of velocity, acceleration and jerk and the end conditions as
equality rows, `±(I − u uᵀ)(p(τ_j) − W_i) ≤ δ` for every sample and axis as
inequality rows (built vectorised with scipy.sparse), the cost
`Σ ‖Lᵢᵀ cᵢ‖²` with `Lᵢ Lᵢᵀ` the snap Hessian of a segment, solved by Clarabel
with quadcart's tolerances (1e-9) on one thread. Its time is the whole call
(building the matrices, cvxpy's canonicalisation, Clarabel); Clarabel's own
solve time is given as well. Costs are compared (relative difference at most
1e-6) and each trajectory's corridor violation is measured on a dense grid of
1000 samples a segment.
"""

from __future__ import annotations

from typing import Any

import numpy as np

import quadcart
from common import Config, Section, optional_import
from harness import Candidate, fmt_num, fmt_ratio, fmt_time, fmt_timing, interleaved
from problems import (
    corridor_violation,
    cost,
    dense_times,
    derivative_row,
    evaluate,
    snap_hessian,
    unit_steps,
)

SIZES = (19, 99)
WIDTH = 0.1
SAMPLES = 10
TOLERANCE = 1e-6  # relative cost difference
DEGREE = 7


def build(waypoints: np.ndarray, durations: np.ndarray, width: float, samples: int) -> dict[str, Any]:
    """The QP in power coefficients, vectorised: unknown `x[((i·3) + a)·8 + k]` is
    coefficient `k` of segment `i`, axis `a`. Returns sparse `L` (cost `‖L x‖²`),
    `A x = b` and `G x ≤ h`."""
    from scipy import sparse

    m = len(durations)
    n1 = DEGREE + 1
    nvar = m * 3 * n1
    var = np.arange(nvar).reshape(m, 3, n1)
    t_end = np.asarray(durations, dtype=float)

    # Cost: per segment and axis the Cholesky factor of the rank-4 snap Hessian block.
    lo = np.stack([np.linalg.cholesky(snap_hessian(float(d), DEGREE)[4:, 4:]) for d in t_end])  # (m,4,4)
    # Row (i, a, j) of L: Σ_k lo[i, k, j] x[var(i, a, 4 + k)].
    l_rows = np.broadcast_to(np.arange(m * 3 * 4).reshape(m, 3, 4, 1), (m, 3, 4, 4))
    l_cols = np.broadcast_to(var[:, :, None, 4:], (m, 3, 4, 4))
    l_vals = np.broadcast_to(np.transpose(lo, (0, 2, 1))[:, None], (m, 3, 4, 4))
    big_l = sparse.csr_matrix((l_vals.ravel(), (l_rows.ravel(), l_cols.ravel())), shape=(m * 3 * 4, nvar))

    # Equalities, as (rows, cols, vals) blocks with one row per leading index.
    blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    rhs: list[np.ndarray] = []
    count = 0

    def add(cols: np.ndarray, vals: np.ndarray, b: np.ndarray) -> None:
        """`cols`, `vals`: `(R, E)` entries of `R` new rows; `b`: `(R,)`."""
        nonlocal count
        r = cols.shape[0]
        blocks.append((np.repeat(np.arange(count, count + r), cols.shape[1]), cols.ravel(), vals.ravel()))
        rhs.append(b)
        count += r

    at0 = [derivative_row(DEGREE, k, 0.0) for k in range(4)]
    at_t = [derivative_row(DEGREE, k, t_end) for k in range(4)]  # (m, 8) each
    # Waypoints at both ends of every segment.
    add(var.reshape(-1, n1), np.broadcast_to(at0[0], (m * 3, n1)), waypoints[:-1].ravel())
    add(var.reshape(-1, n1), np.repeat(at_t[0], 3, axis=0), waypoints[1:].ravel())
    # Continuity of velocity, acceleration and jerk at the interior knots.
    for k in range(1, 4):
        left = var[:-1].reshape(-1, n1)
        right = var[1:].reshape(-1, n1)
        vals = np.hstack([np.repeat(at_t[k][:-1], 3, axis=0), -np.broadcast_to(at0[k], left.shape)])
        add(np.hstack([left, right]), vals, np.zeros(left.shape[0]))
    # At rest at both ends.
    for k in range(1, 4):
        add(var[0], np.broadcast_to(at0[k], (3, n1)), np.zeros(3))
        add(var[-1], np.broadcast_to(at_t[k][-1], (3, n1)), np.zeros(3))
    rows, cols, vals = (np.concatenate(x) for x in zip(*blocks, strict=True))
    big_a = sparse.csr_matrix((vals, (rows, cols)), shape=(count, nvar))

    # Corridor rows ±[(I − u uᵀ)(p(τ_j) − W_i)]_a ≤ δ for samples j and axes a.
    u = np.diff(waypoints, axis=0)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    proj = np.eye(3)[None] - u[:, :, None] * u[:, None, :]  # (m, 3, 3)
    taus = np.arange(1, samples + 1) / (samples + 1)
    basis = derivative_row(DEGREE, 0, taus[None, :] * t_end[:, None])  # (m, n_c, 8)
    offset = np.einsum("iab,ib->ia", proj, waypoints[:-1])  # (m, 3)
    # Entries (i, j, a, b, k): proj[i, a, b] basis[i, j, k] on x[var(i, b, k)].
    g_vals = proj[:, None, :, :, None] * basis[:, :, None, None, :]
    g_cols = np.broadcast_to(var[:, None, None, :, :], g_vals.shape)
    keep = np.broadcast_to((np.abs(proj).max(axis=2) > 1e-12)[:, None, :], (m, samples, 3))
    g_vals = g_vals[keep].reshape(-1, 3 * n1)
    g_cols = g_cols[keep].reshape(-1, 3 * n1)
    h_half = (width + np.broadcast_to(offset[:, None, :], (m, samples, 3)))[keep]
    h_low = (width - np.broadcast_to(offset[:, None, :], (m, samples, 3)))[keep]
    r = g_vals.shape[0]
    g_rows = np.repeat(np.arange(2 * r), 3 * n1)
    big_g = sparse.csr_matrix(
        (np.concatenate([g_vals.ravel(), -g_vals.ravel()]), (g_rows, np.concatenate([g_cols.ravel()] * 2))),
        shape=(2 * r, nvar),
    )
    return {
        "L": big_l,
        "A": big_a,
        "b": np.concatenate(rhs),
        "G": big_g,
        "h": np.concatenate([h_half, h_low]),
        "n": nvar,
    }


def solve_cvxpy(cp: Any, qp: dict[str, Any], stats: list[float]) -> np.ndarray:
    x = cp.Variable(qp["n"])
    problem = cp.Problem(
        cp.Minimize(cp.sum_squares(qp["L"] @ x)), [qp["A"] @ x == qp["b"], qp["G"] @ x <= qp["h"]]
    )
    problem.solve(solver=cp.CLARABEL, tol_gap_abs=1e-9, tol_gap_rel=1e-9, tol_feas=1e-9, max_threads=1)
    if problem.status != "optimal":
        raise RuntimeError(f"cvxpy + Clarabel: {problem.status}")
    stats.append(float(problem.solver_stats.solve_time))
    return np.asarray(x.value)


def compare(
    m: int,
    cp: Any,
    settings: dict[str, Any],
    rows: list[list[str]],
    failures: list[str],
    values: dict[str, float],
) -> None:
    """Times quadcart and the cvxpy formulation on `m` segments; appends the table rows."""
    waypoints = unit_steps(m)
    durations = np.ones(m)
    last: dict[str, Any] = {}
    solver_times: list[float] = []

    def ours() -> None:
        last["quadcart"] = quadcart.plan(
            waypoints, durations, corridor=WIDTH, corridor_samples=SAMPLES, corridor_mode="sampled"
        )

    cands = [Candidate("quadcart", ours)]
    if cp is not None:

        def peer() -> None:
            qp = build(waypoints, durations, WIDTH, SAMPLES)
            x = solve_cvxpy(cp, qp, solver_times)
            last["cvxpy + Clarabel"] = x.reshape(m, 3, DEGREE + 1)

        cands.append(Candidate("cvxpy + Clarabel", peer))
    timings = interleaved(cands, **settings)  # type: ignore[arg-type]
    q = last.get("quadcart")
    q_cost = q.cost if q is not None else float("nan")
    if q is None and "cvxpy + Clarabel" in last:
        failures.append(f"corridor, {m} segments: no quadcart answer to compare with")
    for c in cands:
        tm = timings[c.name]
        if tm.ok:
            values[f"time {m} {c.name}"] = tm.median
        if tm.error:
            failures.append(f"corridor, {m} segments: {c.name} failed: {tm.error}")
        coeffs = q.coefficients if c.name == "quadcart" and q is not None else last.get(c.name)
        if coeffs is None or q is None:
            rows.append([str(m), c.name, fmt_timing(tm), "–", "–", "–", "–", "–"])
            continue
        c_cost = cost(coeffs, durations)
        viol = corridor_violation(coeffs, durations, waypoints, WIDTH)
        rel = abs(c_cost - q_cost) / abs(q_cost)
        extra = fmt_time(float(np.median(solver_times))) if c.name != "quadcart" and solver_times else "–"
        if c.name == "quadcart":
            rel_s, ratio = "–", "1"
            reported = q.max_corridor_violation(1000)
            if abs(reported - viol) > 1e-6:  # a different grid
                failures.append(
                    f"corridor, {m} segments: quadcart reports a violation of {reported:.3e} m, "
                    f"the grid here {viol:.3e} m"
                )
        else:
            values[f"cost {m} {c.name}"] = rel
            rel_s = f"{rel:.1e}"
            ratio = fmt_ratio(tm, timings["quadcart"])
            if not rel <= TOLERANCE:
                failures.append(f"corridor, {m} segments: {c.name} cost differs by {rel:.2e} (relative)")
                rel_s += " ✗"
            t = dense_times(durations, 100)
            pos = float(np.max(np.abs(evaluate(coeffs, durations, t) - q.sample(t))))
            rel_s += f" (max ‖Δp‖ {pos:.0e} m)"
        rows.append(
            [str(m), c.name, fmt_timing(tm), ratio, extra, f"{c_cost:.10g}", rel_s, fmt_num(viol) + " m"]
        )


def run(cfg: Config) -> Section:
    sizes = SIZES[:1] if cfg.quick else SIZES
    settings = cfg.timing()
    cp, cp_err = optional_import("cvxpy")
    if cp is not None and "CLARABEL" not in cp.installed_solvers():
        cp, cp_err = None, "cvxpy has no Clarabel"
    rows: list[list[str]] = []
    failures: list[str] = []
    values: dict[str, float] = {}
    for m in sizes:
        compare(m, cp, settings, rows, failures, values)
        if cp is None:
            rows.append([str(m), "cvxpy + Clarabel", "not installed", "–", "–", "–", "–", "–"])
    section = Section.compared(
        "Corridor-constrained planning (sampled corridors, Clarabel)",
        [
            "segments",
            "implementation",
            "time per plan",
            "peer / quadcart",
            "Clarabel solve alone",
            "snap cost",
            "relative cost difference",
            "dense-grid corridor violation",
        ],
        rows, failures, [f"cvxpy: {cp_err}"] if cp is None else [], values
    )
    section.notes.append(
        f"Random unit steps, 1 s segments, degree 7, zero end derivatives, corridor half-width {WIDTH} m "
        f"sampled at {SAMPLES} points on every segment. quadcart: `plan(..., corridor={WIDTH}, "
        f"corridor_samples={SAMPLES})` (Hermite parametrisation, lifted offsets, sparse Clarabel QPs with the rows "
        "its active-set presolve keeps; every call sets up its own solvers, as a first plan does). "
        "cvxpy: power coefficients with equality rows, rebuilt and canonicalised on every call. "
        "Violation: largest excess of the ∞-norm offset over the half-width on 1000 samples a segment "
        "(the sampled constraints hold at their samples only)."
    )
    return section
