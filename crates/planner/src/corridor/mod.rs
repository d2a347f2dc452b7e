//! The corridor-constrained minimum-snap problem (thesis (4.23)-(4.28)) as one
//! sparse QP over all three axes, solved by Clarabel.
//!
//! # Formulation
//! The thesis writes the problem in the power coefficients of every segment, with
//! equality constraints (4.13)-(4.22) for the waypoints and continuity. Here every
//! equality is eliminated instead: segment `i` and axis `a` are parametrised by
//! their Hermite data ([`polynomial::hermite_to_power`], `c = M z`): the
//! derivatives `0..k−1` at both ends, which adjacent segments share, plus
//! `n + 1 − 2k` "bubble" coefficients that vanish with their first `k − 1`
//! derivatives at both ends. Positions at the waypoints and fixed end derivatives
//! are then constants, continuity of derivatives `1..k−1` holds by construction,
//! and the unknowns are only
//! - the free derivatives `1..k−1` at every knot (all of them at interior knots,
//!   those [`PlanRequest::start`] / [`PlanRequest::end`] leave `None` at the ends),
//!   for the three axes, and
//! - the bubble coefficients of every segment and axis.
//!
//! The solver works in the units of [`Scaling`] (positions `(p − origin)/L`, time
//! `t/T₀`). Knot unknowns are derivatives with respect to scaled time; in segment
//! `i` (scaled duration `T̃ᵢ`) the `τ`-derivative is `x⁽ʳ⁾ T̃ᵢʳ`. The cost of one
//! segment and axis is `zᵀ Mᵀ H M z / T̃ᵢ^(2k−1)` ((4.9) with erratum 8,
//! [`polynomial::hessian`]). Every unknown is further scaled by the square root
//! of its Hessian diagonal (Jacobi scaling) so that segments of very different
//! durations give a well-conditioned problem.
//!
//! # Corridors
//! For a segment with finite width `δᵢ`, `uᵢ = (Wᵢ₊₁ − Wᵢ)/‖Wᵢ₊₁ − Wᵢ‖` (4.23) and
//! the perpendicular offset is `d(τ) = (I − uᵢ uᵢᵀ)(p(τ) − Wᵢ)` ((4.24) with
//! erratum 10), which couples the three axes, so a corridor makes the three axes
//! one QP.
//! - [`CorridorMode::Sampled`] (4.26)-(4.28): `−δᵢ ≤ d_a(τ_j) ≤ δᵢ` at
//!   `τ_j = j/(n_c + 1)`, `j = 1..n_c`, for every axis `a`: `2 · 3 · n_c` rows per
//!   segment (erratum 11). The trajectory may leave the corridor between samples.
//! - [`CorridorMode::Guaranteed`]: every Bernstein control point of every
//!   component `d_a` lies within `±δᵢ` ([`polynomial::power_to_bernstein`]). The
//!   polynomial stays in the convex hull of its control points, so no point of
//!   the segment leaves the corridor. Control points `0` and `n` are the segment
//!   ends, where `d = 0`, and are skipped: `2 · 3 · (n − 1)` rows per segment.
//!
//! Where one component implies the others' bounds, its rows are left out: `uᵀd = 0`
//! gives `|d_a| ≤ Σ_{b≠a} |u_b| |d_b| / |u_a|`, so if the largest component of `u`
//! has `|u_a| ≥ Σ_{b≠a} |u_b|`, `|d_b| ≤ δᵢ` for the other two already bounds `d_a`
//! (`implied_axis`). The corridor's cross-section is then a parallelogram, not a
//! hexagon, and a segment has `2 · 2` rows per sample or control point instead of
//! `2 · 3` (the same feasible set; this includes a segment along a coordinate axis,
//! where `d_a ≡ 0`). For uniformly random directions, about 65 % of the segments
//! qualify.
//!
//! # Sparsity
//! `P` (upper triangle) and `A` are built column by column directly in
//! compressed-column form. Unknowns are ordered knot by knot with each segment's
//! bubbles between its two knots, so `P` is block-tridiagonal, and every corridor
//! row touches the unknowns of one segment only: the KKT matrix Clarabel factors is
//! banded and the work grows linearly with the number of segments. Two further
//! steps cut the nonzeros of the factor and the interior-point iterations
//! ([`Formulation::Lifted`], the default; [`Formulation::Direct`] writes the rows as
//! above, for comparison; the figures are in `docs/benchmarks.md`):
//! - the offset lies in the plane perpendicular to `uᵢ`, so at each sample only its
//!   two coordinates `ξ = [e₁ e₂]ᵀ (p − Wᵢ)` in an orthonormal basis of that plane
//!   are needed. They become unknowns (scaled by `δᵢ`), defined by two equality
//!   rows, and the `2 · 3` (or `2 · 2`) bounds `|(ξ₁ e₁ + ξ₂ e₂)_a| ≤ δᵢ` have two
//!   nonzeros each, instead of as many rows with up to 18 nonzeros;
//! - with sampled corridors, the derivative unknowns at an interior knot `j` are
//!   components along the directions of a knot frame, and segment `i` uses
//!   `e₁ = nᵢ₊₁`, `e₂ = uᵢ × nᵢ₊₁` with `nⱼ ∥ uⱼ₋₁ × uⱼ`. Between two constrained
//!   segments the frame is the skew `(nⱼ, uⱼ, uⱼ₋₁)`: the offsets of segment `j − 1`
//!   (`⊥ uⱼ₋₁`) depend only on the components along `nⱼ` and `uⱼ`, those of
//!   segment `j` only on those along `nⱼ` and `uⱼ₋₁`, so each segment's rows touch
//!   12 knot unknowns and each definition row 9. (With `|uⱼ₋₁ · uⱼ| > 0.9` the
//!   skew frame would be ill-conditioned and, next to an unconstrained segment,
//!   needless; the knot then has the orthonormal `(nⱼ, uⱼ × nⱼ, uⱼ)`, and a row
//!   up to 12 unknowns. End knots keep the world axes, so that end derivatives can
//!   be fixed or freed per axis.) Clarabel's iterates do not depend on this choice
//!   of coordinates (up to its static regularisation), only the factor's fill does.
//!
//! # Conditioning and solver settings
//! The objective is normalised so that the unconstrained optimum (found by a
//! banded Cholesky factorisation of `P`, cheap) is 10: the duals are then of order
//! one and the interior-point method needs few iterations (`docs/benchmarks.md`
//! has the counts). With this scaling
//! Clarabel's own equilibration, presolve and iterative refinement only cost time
//! and are off. The QP's objective leaves out the cost of the trajectory with all
//! unknowns zero, a constant that can be anything from about the optimum to
//! thousands of times it, so Clarabel's *relative* gap (relative to that objective)
//! would stop at an accuracy that depends on it; the rule is the *absolute* gap,
//! 1e-6 in the normalised units (at most 1e-7 of the cost), and the relative one,
//! 1e-12, is only a safety net for very expensive problems. Feasibility is to 1e-9;
//! steps go up to 0.999 of the way to the cone boundary (Clarabel's default is
//! 0.99); QDLDL factors the KKT matrix (faer's sparse `LDLᵀ`, Clarabel's feature
//! `faer-sparse`, was tried: with about ten flops per nonzero of the factor it stays
//! below faer's supernodal threshold and runs its simplicial code;
//! `docs/benchmarks.md` has what each of these choices measured). Without any
//! inequality the QP is a single linear solve, which is then refined.
//!
//! # Active set
//! Most corridor rows are inactive at the optimum. By default
//! ([`QpSettings::active_set`]) Clarabel only sees the rows that the unconstrained
//! optimum violates or nearly meets, then those that each restricted optimum does,
//! until none is left out that is violated or within 5 % of the width of its
//! bound. That is the full problem's optimum: every row left out then has a slack
//! of at least that margin, far beyond Clarabel's tolerances, so the restricted
//! problem's KKT point, with zero multipliers on those rows, is the full problem's
//! (and the strictly convex cost makes the trajectory the same). The set only
//! grows, so at worst the last solve has every row. Where few rows are active this
//! is several times as fast; where most are, the full problem is solved at once.
//!
//! # Warm structure
//! Replanning repeats problems of the same shape. A [`CorridorPlanner`] keeps the
//! Clarabel solvers of its last problem (one per restricted QP); a QP with exactly
//! the sparsity pattern of one of them only overwrites its numbers (`update_P`, `update_A`, …), which skips the
//! KKT assembly, the AMD ordering and the symbolic factorisation. A reused solver
//! whose solve does not end `Solved` is dropped and the solve repeated with a fresh
//! one before any error is reported. [`solve`] and [`crate::plan`] use a planner of
//! their own for the one call (so the solves of a duration refinement share it);
//! keep a [`CorridorPlanner`] to share it between calls.
//!
//! # Status
//! Anything but `Solved` is an error: `PrimalInfeasible` / `AlmostPrimalInfeasible`
//! become [`PlanError::Infeasible`] naming the constrained segments and the
//! [`CorridorMode`], every other status [`PlanError::Inaccurate`] with the
//! [`SolverStatus`] and the iterations; no trajectory is returned.
//!
//! Without any finite corridor the same QP is the unconstrained problem (used by
//! [`crate::Method::Qp`] to cross-check the banded solver).

use std::fmt;
use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus as ClarabelStatus, SupportedConeT,
};
use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::error::{Inaccuracy, SolverStatus};
use crate::polynomial;
use crate::request::CorridorMode;
use crate::scaling::Scaling;
use crate::{PlanError, PlanRequest, Stop, Trajectory};

use build::{
    CorridorRowSet, Frames, Segments, Unknown, constraint_matrix, corridor_functionals,
    cost_matrix, drop_round_off, jacobi_scale, normalise, parametrise,
};

mod active_set;
mod build;

/// Solves the corridor-constrained problem for the given segment durations (s),
/// with a [`CorridorPlanner`] of its own.
///
/// Segments with an infinite width (or a request without corridors) are only
/// subject to the waypoint, continuity and end conditions.
///
/// # Errors
/// [`PlanError::InvalidInput`] if `durations` does not match the request,
/// [`PlanError::Infeasible`] if the corridors and the fixed end derivatives admit
/// no trajectory, [`PlanError::Inaccurate`] if Clarabel stops short of `Solved` or
/// its solution violates a corridor row by more than 1e-6 of the width, also after
/// retrying with equilibration and with tolerances of 1e-12.
pub fn solve(request: &PlanRequest, durations: &[f64]) -> Result<Trajectory, PlanError> {
    CorridorPlanner::new().plan(request, durations, None)
}

/// Solver settings for [`CorridorPlanner::solve`]; the defaults are what [`solve`] uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpSettings {
    /// Clarabel's absolute duality-gap tolerance, in the units of the normalised
    /// objective (the unconstrained optimum costs 10): the stopping rule that matters,
    /// as it does not depend on the constant that the QP's objective leaves out.
    pub tol_gap_abs: f64,
    /// Clarabel's relative duality-gap tolerance, relative to the QP's objective
    /// (which leaves out a constant): only a safety net for very expensive problems,
    /// whose absolute gap cannot reach `tol_gap_abs` in floating point.
    pub tol_gap_rel: f64,
    /// Clarabel's primal and dual feasibility tolerance (scaled problem).
    pub tol_feas: f64,
    /// Iteration limit.
    pub max_iter: u32,
    /// Ruiz equilibration of the problem data inside Clarabel.
    pub equilibrate: bool,
    /// Iterative refinement of every KKT solve.
    pub iterative_refinement: bool,
    /// Static regularisation of the KKT matrix.
    pub static_regularization: bool,
    /// Its size.
    pub static_regularization_constant: f64,
    /// Largest fraction of the step to the cone boundary per iteration.
    pub max_step_fraction: f64,
    /// Let the [`CorridorPlanner`] reuse the solver it kept from its last problem
    /// when this one has the same sparsity pattern and settings (only its numbers
    /// are updated: skips Clarabel's setup, the KKT assembly, AMD ordering, symbolic
    /// factorisation and equilibration), and keep this problem's solver for the next.
    /// A reused solve that does not end `Solved` is repeated from scratch before any
    /// error is reported.
    pub reuse_structure: bool,
    /// Solve with only the corridor rows that the unconstrained optimum, and then
    /// each restricted optimum, violates or nearly meets, adding rows until no other
    /// is violated (the module's *Active set*): the same optimum as with every row, usually
    /// with far fewer of them. Off: every row from the start.
    pub active_set: bool,
    /// A row joins the active set once its slack is below this fraction of the
    /// corridor width (so every row left out is strictly inactive).
    pub active_set_margin: f64,
    /// If set, the first active set is refined by a rough solve, to this absolute
    /// gap (and feasibility to its tenth), whose rows within
    /// `active_set_rough_margin` of the width join before the accurate solves:
    /// fewer rounds at full accuracy.
    pub active_set_rough_gap: Option<f64>,
    /// The margin, as a fraction of the width, for the rows of the rough solve.
    pub active_set_rough_margin: f64,
}

impl Default for QpSettings {
    fn default() -> Self {
        Self {
            tol_gap_abs: 1e-6,
            tol_gap_rel: 1e-12,
            tol_feas: 1e-9,
            max_iter: 200,
            equilibrate: false,
            iterative_refinement: false,
            static_regularization: true,
            static_regularization_constant: 1e-8,
            max_step_fraction: 0.999,
            reuse_structure: true,
            active_set: true,
            active_set_margin: 0.05,
            active_set_rough_gap: Some(1e-2),
            active_set_rough_margin: 0.3,
        }
    }
}

impl QpSettings {
    fn clarabel(&self, constrained: bool) -> DefaultSettings<f64> {
        DefaultSettings {
            verbose: false,
            max_iter: self.max_iter,
            tol_gap_abs: self.tol_gap_abs,
            tol_gap_rel: self.tol_gap_rel,
            tol_feas: self.tol_feas,
            equilibrate_enable: self.equilibrate,
            // Without inequalities there is a single KKT solve: refine it to full accuracy.
            iterative_refinement_enable: self.iterative_refinement || !constrained,
            static_regularization_enable: self.static_regularization,
            static_regularization_constant: self.static_regularization_constant,
            max_step_fraction: self.max_step_fraction,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            direct_solve_method: "qdldl".to_string(),
            max_threads: 1,
            ..DefaultSettings::default()
        }
    }
}

/// Solves corridor QPs and keeps the Clarabel solvers of the last one for the next.
///
/// Replanning solves problems of one shape again and again; a planner given a
/// problem whose (restricted: the module's *Active set*) QPs have exactly the sparsity
/// patterns (and [`QpSettings`]) of its last one's only overwrites the solvers'
/// numbers, which skips Clarabel's setup (KKT assembly, AMD ordering, symbolic
/// factorisation). With the default settings (no equilibration) the answer is the
/// one a fresh solver gives (the tests compare them bit for bit); with
/// [`QpSettings::equilibrate`] a kept solver keeps the scaling of the problem it
/// was set up for. [`solve`] and [`crate::plan`] make a planner for the one call;
/// keep one to share the setup between calls.
///
/// ```
/// use nalgebra::Vector3;
/// use quadcart_planner::corridor::{self, CorridorPlanner};
/// use quadcart_planner::PlanRequest;
///
/// let waypoints = vec![Vector3::zeros(), Vector3::new(1.0, 1.0, 0.0), Vector3::new(2.0, 0.0, 0.5)];
/// let mut request = PlanRequest::new(waypoints, vec![1.0, 1.0]);
/// request.corridor = Some(vec![0.05, 0.05]);
///
/// let mut planner = CorridorPlanner::new();
/// let first = planner.plan(&request, &[1.0, 1.0], None)?;
/// // Replanning with other durations reuses the solvers' setup where it fits...
/// let again = planner.plan(&request, &[1.2, 0.9], None)?;
/// // ...and gives exactly what a fresh solve gives.
/// assert_eq!(again, corridor::solve(&request, &[1.2, 0.9])?);
/// assert_eq!(first, corridor::solve(&request, &[1.0, 1.0])?);
/// # Ok::<(), quadcart_planner::PlanError>(())
/// ```
#[derive(Default)]
pub struct CorridorPlanner {
    /// The solvers of the last problem, one per QP it solved.
    kept: Vec<KeptSolver>,
    /// While a problem is being solved, the solvers of the one before.
    previous: Vec<KeptSolver>,
}

/// A solver of a planner's last problem, with what identifies its structure.
struct KeptSolver {
    settings: QpSettings,
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
    a_colptr: Vec<usize>,
    a_rowval: Vec<usize>,
    equalities: usize,
    solver: DefaultSolver<f64>,
}

impl KeptSolver {
    /// Whether `data` with `settings` has this solver's structure.
    fn fits(&self, data: &QpData, settings: &QpSettings) -> bool {
        self.settings == *settings
            && self.equalities == data.equalities
            && self.p_colptr == data.p.colptr
            && self.p_rowval == data.p.rowval
            && self.a_colptr == data.a.colptr
            && self.a_rowval == data.a.rowval
    }
}

impl fmt::Debug for CorridorPlanner {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("CorridorPlanner")
            .field("kept_solvers", &self.kept.len())
            .finish()
    }
}

impl CorridorPlanner {
    /// A planner without a solver yet.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Builds the QP of `request` with segment `durations` (s) and solves it with
    /// the default [`QpSettings`], asking `stop` (if any) before each attempt and
    /// between Clarabel's iterations whether to give up.
    ///
    /// # Errors
    /// As [`solve`], and [`PlanError::Interrupted`] once `stop` is requested.
    pub fn plan(
        &mut self,
        request: &PlanRequest,
        durations: &[f64],
        stop: Option<&Stop>,
    ) -> Result<Trajectory, PlanError> {
        let qp = CorridorQp::build(request, durations)?;
        self.solve(&qp, &QpSettings::default(), stop)
            .map(|(trajectory, _)| trajectory)
    }

    /// Solves `qp` with `settings` and assembles the trajectory; also returns where
    /// the time went. Asks `stop` (if any) before each attempt and between
    /// Clarabel's iterations whether to give up.
    ///
    /// # Errors
    /// As [`solve`], and [`PlanError::Interrupted`] once `stop` is requested.
    pub fn solve(
        &mut self,
        qp: &CorridorQp,
        settings: &QpSettings,
        stop: Option<&Stop>,
    ) -> Result<(Trajectory, SolveStats), PlanError> {
        self.previous = std::mem::take(&mut self.kept);
        let result = if settings.active_set {
            self.solve_active_set(qp, settings, stop)
        } else {
            self.solve_scaled(qp, &qp.full, settings, stop)
        };
        self.previous.clear();
        let (y, stats) = result?;
        Ok((qp.trajectory(&y)?, stats))
    }

    /// Runs Clarabel on `data` (`qp`'s problem or a restriction of it) and checks
    /// its status; returns the scaled unknowns.
    fn solve_scaled(
        &mut self,
        qp: &CorridorQp,
        data: &QpData,
        settings: &QpSettings,
        stop: Option<&Stop>,
    ) -> Result<(Vec<f64>, SolveStats), PlanError> {
        if data.variables() == 0 {
            // Everything is fixed: nothing to solve (and nothing to violate but the data).
            return if data.b.iter().all(|x| *x >= 0.0) {
                Ok((Vec::new(), SolveStats::default()))
            } else {
                Err(qp.infeasible())
            };
        }
        // Fast first; then, only if that fails or its solution does not verify (Clarabel's
        // tolerances are relative to the size of the iterates, which on badly scaled
        // problems can hide a real violation), with equilibration, then also with much
        // tighter tolerances. A returned solution always satisfies every row of `data`.
        let equilibrated = QpSettings {
            equilibrate: true,
            reuse_structure: false,
            ..*settings
        };
        let tight = QpSettings {
            tol_gap_abs: settings.tol_gap_abs.min(1e-12),
            tol_gap_rel: settings.tol_gap_rel.min(1e-12),
            tol_feas: settings.tol_feas.min(1e-12),
            iterative_refinement: true,
            max_iter: settings.max_iter.max(400),
            ..equilibrated
        };
        let attempts = [
            Some(*settings),
            (!settings.equilibrate).then_some(equilibrated),
            Some(tight),
        ];
        // The last attempt's error is the one returned (there always is one:
        // the tight attempt runs whenever the others fail).
        let mut failed = None;
        for current in attempts.iter().flatten() {
            if stop.is_some_and(Stop::requested) {
                return Err(PlanError::Interrupted);
            }
            match self.solve_verified(qp, data, current, stop) {
                Err(PlanError::Interrupted) => return Err(PlanError::Interrupted),
                Err(error) => failed = Some(error),
                solved => return solved,
            }
        }
        Err(failed.unwrap_or_else(|| qp.infeasible()))
    }

    /// One solve whose solution satisfies every row of `data` ([`VIOLATION_TOLERANCE`]).
    fn solve_verified(
        &mut self,
        qp: &CorridorQp,
        data: &QpData,
        settings: &QpSettings,
        stop: Option<&Stop>,
    ) -> Result<(Vec<f64>, SolveStats), PlanError> {
        let (y, stats) = self.solve_once(qp, data, settings, stop)?;
        match data.violation_error(&data.residual(&y), &stats) {
            None => Ok((y, stats)),
            Some(error) => Err(error),
        }
    }

    /// One solve with a kept solver or a fresh one.
    fn solve_once(
        &mut self,
        qp: &CorridorQp,
        data: &QpData,
        settings: &QpSettings,
        stop: Option<&Stop>,
    ) -> Result<(Vec<f64>, SolveStats), PlanError> {
        if settings.reuse_structure
            && let Some(result) = self.solve_kept(qp, data, settings, stop)
        {
            return result;
        }
        let start = Instant::now();
        let mut solver = data.new_solver(settings)?;
        let setup_seconds = start.elapsed().as_secs_f64();
        let result = qp.run(data, &mut solver, setup_seconds, stop);
        if settings.reuse_structure {
            self.kept.push(KeptSolver {
                settings: *settings,
                p_colptr: data.p.colptr.clone(),
                p_rowval: data.p.rowval.clone(),
                a_colptr: data.a.colptr.clone(),
                a_rowval: data.a.rowval.clone(),
                equalities: data.equalities,
                solver,
            });
        }
        result
    }

    /// Solves with a solver of the last problem if one has this structure; `None` if
    /// none has or its solve did not end `Solved` (it is then dropped).
    fn solve_kept(
        &mut self,
        qp: &CorridorQp,
        data: &QpData,
        settings: &QpSettings,
        stop: Option<&Stop>,
    ) -> Option<Result<(Vec<f64>, SolveStats), PlanError>> {
        let index = self
            .previous
            .iter()
            .position(|kept| kept.fits(data, settings))?;
        let mut kept = self.previous.swap_remove(index);
        let start = Instant::now();
        let solver = &mut kept.solver;
        let updated = solver.update_P(&data.p.nzval).is_ok()
            && solver.update_q(&data.q).is_ok()
            && solver.update_A(&data.a.nzval).is_ok()
            && solver.update_b(&data.b).is_ok();
        if !updated {
            return None;
        }
        let setup_seconds = start.elapsed().as_secs_f64();
        let result = qp.run(data, solver, setup_seconds, stop);
        if result
            .as_ref()
            .is_err_and(|e| !matches!(e, PlanError::Interrupted))
        {
            // Possibly the equilibration of an earlier problem: start afresh.
            return None;
        }
        self.kept.push(kept);
        Some(result)
    }
}

/// Where the time of one solve went.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SolveStats {
    /// Clarabel's setup (copying, equilibration, KKT ordering and symbolic factorisation), s.
    pub setup_seconds: f64,
    /// Clarabel's interior-point iterations, s.
    pub iterate_seconds: f64,
    /// Interior-point iterations taken.
    pub iterations: u32,
    /// Nonzeros of the KKT matrix and of its `LDLᵀ` factor (of the last solve).
    pub kkt_nonzeros: (usize, usize),
    /// Clarabel solves: one per round of the active-set presolve (zero if the
    /// unconstrained optimum keeps every corridor row).
    pub solves: u32,
    /// Inequality rows of the last solve.
    pub rows: usize,
}

impl SolveStats {
    /// Adds the work of a further solve (its KKT size and rows replace these).
    fn add(&mut self, other: &Self) {
        self.setup_seconds += other.setup_seconds;
        self.iterate_seconds += other.iterate_seconds;
        self.iterations += other.iterations;
        self.kkt_nonzeros = other.kkt_nonzeros;
        self.solves += other.solves;
        self.rows = other.rows;
    }
}

/// How the corridor rows are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Formulation {
    /// Each of the `2 · 3` rows per sample (or control point; `2 · 2` where one offset
    /// component is implied) is written directly in the trajectory unknowns of its
    /// segment: up to 18 nonzeros each.
    Direct,
    /// Per sample, the offset's two coordinates `ξ = [e₁ e₂]ᵀ (p − Wᵢ)` in an
    /// orthonormal basis of the plane perpendicular to `uᵢ` are extra unknowns defined
    /// by two equality rows; the `2 · 3` (or `2 · 2`) bounds `|(ξ₁ e₁ + ξ₂ e₂)_a| ≤ δᵢ`
    /// then have two nonzeros each: fewer nonzeros in the KKT factor and fewer
    /// iterations (`docs/benchmarks.md` has the figures).
    #[default]
    Lifted,
}
/// The assembled QP of one request, ready for Clarabel: `min ½ yᵀ P y + qᵀ y`
/// subject to `A y + s = b`, `s` in `{0}ᵉ × ℝ₊ⁱ`.
///
/// [`CorridorQp::build`] and [`CorridorPlanner::solve`] are separate so that the
/// cost of building the problem can be measured apart from the solve.
#[derive(Debug, Clone)]
pub struct CorridorQp {
    waypoints: Vec<Vector3<f64>>,
    corridor: Option<Vec<f64>>,
    durations: Vec<f64>,
    scaling: Scaling,
    degree: usize,
    k: usize,
    /// Scaled durations `T̃ᵢ`.
    scaled: Vec<f64>,
    /// `Mᵀ H M` of one segment on `[0, 1]`.
    q_matrix: DMatrix<f64>,
    /// `M`, Hermite data to power coefficients.
    m_matrix: DMatrix<f64>,
    /// Directions of the unknowns: column `c` of frame `f` (frame 0 is the identity).
    frames: Vec<Matrix3<f64>>,
    /// Fixed Hermite data `(m, n + 1)` in scaled world coordinates (`τ` units).
    fixed: Vec<Vector3<f64>>,
    unknowns: Vec<Unknown>,
    /// The QP with every corridor row.
    full: QpData,
    /// The scaled cost of the problem without corridors.
    unconstrained_cost: f64,
    /// The trajectory unknowns of the problem without corridors (`None` if the banded
    /// factorisation failed), where the active-set presolve starts.
    unconstrained: Option<Vec<f64>>,
    /// The constrained segments, how their corridors are imposed and at how many
    /// points per segment, for [`PlanError::Infeasible`].
    constrained: Vec<usize>,
    mode: CorridorMode,
    points: usize,
}

impl CorridorQp {
    /// Builds the QP for `request` with segment `durations` (s).
    ///
    /// # Errors
    /// [`PlanError::InvalidInput`] if the request is malformed or `durations`
    /// does not have one positive duration per segment.
    pub fn build(request: &PlanRequest, durations: &[f64]) -> Result<Self, PlanError> {
        Self::build_with(request, durations, Formulation::default())
    }

    /// [`CorridorQp::build`] with a chosen [`Formulation`].
    ///
    /// In stages: the segments' directions and widths, the directions of the
    /// unknowns (the frames of "Sparsity" in the module docs), the Hermite
    /// parametrisation with its Jacobi scaling, the cost `P`, `q` and its
    /// normalisation, the corridor rows and their matrix `A`.
    ///
    /// # Errors
    /// As [`CorridorQp::build`].
    pub fn build_with(
        request: &PlanRequest,
        durations: &[f64],
        formulation: Formulation,
    ) -> Result<Self, PlanError> {
        request.validate()?;
        check_durations(request.segment_count(), durations)?;
        let n = request.degree;
        let k = request.derivative;
        let lifted = formulation == Formulation::Lifted;
        let scaling = Scaling::new(&request.waypoints, durations);
        let scaled: Vec<f64> = durations.iter().map(|t| scaling.duration(*t)).collect();
        let m_matrix = polynomial::hermite_to_power(n, k);
        let q_matrix = m_matrix.transpose() * polynomial::hessian(n, k) * &m_matrix;
        let weight: Vec<f64> = scaled.iter().map(|t| t.powi(-(2 * k as i32 - 1))).collect();

        let segments = Segments::new(request);
        let frames = Frames::new(request, &segments, lifted);
        let (fixed, mut unknowns) = parametrise(request, &scaling, &scaled, &frames);
        jacobi_scale(&mut unknowns, &q_matrix, &weight);
        let (mut p, mut q) = cost_matrix(&unknowns, &frames, &fixed, &q_matrix, &weight);
        let (unconstrained_cost, unconstrained) = normalise(
            &mut p,
            &mut q,
            &fixed,
            &q_matrix,
            &weight,
            !segments.constrained.is_empty(),
        );
        let functionals = drop_round_off(corridor_functionals(request, &m_matrix));
        let rows = CorridorRowSet::new(
            request,
            &segments,
            &frames,
            &scaling,
            &fixed,
            &functionals,
            lifted,
        );
        let a = constraint_matrix(&unknowns, &frames, &rows, &functionals, lifted);

        // P and q get the (zero) columns and entries of the lifted offsets.
        let nvar = a.n;
        p.n = nvar;
        p.m = nvar;
        let p_end = p.colptr.last().copied().unwrap_or(0);
        p.colptr.resize(nvar + 1, p_end);
        q.resize(nvar, 0.0);

        Ok(Self {
            waypoints: request.waypoints.clone(),
            corridor: request.corridor.clone(),
            durations: durations.to_vec(),
            scaling,
            degree: n,
            k,
            scaled,
            q_matrix,
            m_matrix,
            frames: frames.frames,
            fixed,
            unknowns,
            full: QpData {
                p,
                q,
                a,
                b: rows.b,
                equalities: rows.equalities,
                row_meta: rows.meta,
            },
            unconstrained_cost,
            unconstrained,
            constrained: segments.constrained,
            mode: request.corridor_mode,
            points: functionals.nrows(),
        })
    }

    /// Number of unknowns of the QP (trajectory unknowns plus lifted offsets).
    #[must_use]
    pub fn variables(&self) -> usize {
        self.full.variables()
    }

    /// Number of unknowns that parametrise the trajectory: free knot derivatives and bubbles.
    #[must_use]
    pub fn trajectory_unknowns(&self) -> usize {
        self.unknowns.len()
    }

    /// Number of inequality rows of the QP.
    #[must_use]
    pub fn inequalities(&self) -> usize {
        self.full.inequalities()
    }

    /// Number of equality rows of the QP (the lifted offsets' definitions).
    #[must_use]
    pub fn equalities(&self) -> usize {
        self.full.equalities
    }

    /// The cost of the same problem without corridors, SI units (from the banded
    /// factorisation used to normalise the objective).
    #[must_use]
    pub fn unconstrained_cost(&self) -> f64 {
        self.scaling.cost(self.unconstrained_cost, self.k)
    }

    /// Nonzeros of the upper triangle of `P` and of `A`.
    #[must_use]
    pub fn nonzeros(&self) -> (usize, usize) {
        (self.full.p.nzval.len(), self.full.a.nzval.len())
    }

    /// Solves the QP with the default [`QpSettings`] and a fresh solver, and
    /// assembles the trajectory.
    ///
    /// # Errors
    /// As [`solve`].
    pub fn solve(&self) -> Result<Trajectory, PlanError> {
        self.solve_with(&QpSettings::default())
            .map(|(trajectory, _)| trajectory)
    }

    /// Solves the QP with the given settings and a fresh solver; also returns
    /// where the time went. [`CorridorPlanner::solve`] reuses a solver.
    ///
    /// # Errors
    /// As [`solve`].
    pub fn solve_with(&self, settings: &QpSettings) -> Result<(Trajectory, SolveStats), PlanError> {
        CorridorPlanner::new().solve(self, settings, None)
    }

    /// Runs the iterations of `solver`, set up for `data` (this problem or a
    /// restriction of it), asking `stop` after each, and checks the status.
    fn run(
        &self,
        data: &QpData,
        solver: &mut DefaultSolver<f64>,
        setup_seconds: f64,
        stop: Option<&Stop>,
    ) -> Result<(Vec<f64>, SolveStats), PlanError> {
        let start = Instant::now();
        if let Some(stop) = stop {
            let stop = stop.clone();
            solver.set_termination_callback(move |_| stop.requested());
        }
        solver.solve();
        // The solver may be kept for the next problem, which brings its own stop.
        solver.unset_termination_callback();
        let stats = SolveStats {
            setup_seconds,
            iterate_seconds: start.elapsed().as_secs_f64(),
            iterations: solver.solution.iterations,
            kkt_nonzeros: (solver.info.linsolver.nnzA, solver.info.linsolver.nnzL),
            solves: 1,
            rows: data.inequalities(),
        };
        let inaccurate = |status, reason| PlanError::Inaccurate {
            status,
            iterations: stats.iterations,
            reason,
        };
        match status_of(solver.solution.status) {
            SolverStatus::Solved => {
                let y = solver.solution.x.clone();
                if y.len() == data.variables() && y.iter().all(|x| x.is_finite()) {
                    Ok((y, stats))
                } else {
                    Err(inaccurate(SolverStatus::Solved, Inaccuracy::NonFinite))
                }
            }
            SolverStatus::CallbackTerminated => Err(PlanError::Interrupted),
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                Err(self.infeasible())
            }
            other => Err(inaccurate(other, Inaccuracy::Status)),
        }
    }

    /// [`PlanError::Infeasible`] naming this problem's corridors.
    fn infeasible(&self) -> PlanError {
        PlanError::Infeasible {
            segments: self.constrained.clone(),
            mode: self.mode,
            points: self.points,
        }
    }

    /// Coefficients and cost from the scaled unknowns `y`.
    #[allow(clippy::needless_range_loop)]
    fn trajectory(&self, y: &[f64]) -> Result<Trajectory, PlanError> {
        let m = self.durations.len();
        let n1 = self.degree + 1;
        // Hermite data in scaled world coordinates: fixed part plus the unknowns.
        let mut data = self.fixed.clone();
        for (unknown, value) in self.unknowns.iter().zip(y) {
            let direction = self.frames[unknown.frame].column(unknown.component);
            for e in unknown.entries.iter().flatten() {
                data[e.segment * n1 + e.local] += direction * (value * e.factor);
            }
        }
        let mut coefficients = Vec::with_capacity(m * 3 * n1);
        let mut scaled_cost = 0.0;
        let mut z = nalgebra::DVector::zeros(n1);
        let mut work = nalgebra::DVector::zeros(n1);
        for i in 0..m {
            let weight = self.scaled[i].powi(-(2 * self.k as i32 - 1));
            for axis in 0..3 {
                for l in 0..n1 {
                    z[l] = data[i * n1 + l][axis];
                }
                work.gemv(1.0, &self.q_matrix, &z, 0.0);
                scaled_cost += z.dot(&work) * weight;
                work.gemv(1.0, &self.m_matrix, &z, 0.0);
                coefficients.extend(self.scaling.to_seconds(
                    work.as_slice(),
                    self.durations[i],
                    axis,
                ));
            }
        }
        Trajectory::new(
            self.waypoints.clone(),
            self.durations.clone(),
            self.degree,
            self.k,
            coefficients,
            self.scaling.cost(scaled_cost.max(0.0), self.k),
            self.corridor.clone(),
        )
    }
}

/// One QP as Clarabel takes it: `min ½ yᵀ P y + qᵀ y` subject to `A y + s = b`,
/// `s` in `{0}ᵉ × ℝ₊ⁱ`; a [`CorridorQp`]'s problem with all its corridor rows, or
/// a restriction of it to some of them ([`active_set`]).
#[derive(Debug, Clone)]
struct QpData {
    /// Upper triangle.
    p: CscMatrix<f64>,
    q: Vec<f64>,
    a: CscMatrix<f64>,
    b: Vec<f64>,
    /// The first `equalities` rows of `A` are equalities (the lifted offsets), the rest `≤`.
    equalities: usize,
    /// Per row of `A`: its segment, metres per unit of the row, and the segment's width (m).
    row_meta: Vec<(usize, f64, f64)>,
}

impl QpData {
    fn variables(&self) -> usize {
        self.q.len()
    }

    fn inequalities(&self) -> usize {
        self.b.len() - self.equalities
    }

    /// A fresh Clarabel solver for this QP.
    fn new_solver(&self, settings: &QpSettings) -> Result<DefaultSolver<f64>, PlanError> {
        let mut cones = Vec::new();
        if self.equalities > 0 {
            cones.push(SupportedConeT::ZeroConeT(self.equalities));
        }
        if self.inequalities() > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(self.inequalities()));
        }
        DefaultSolver::new(
            &self.p,
            &self.q,
            &self.a,
            &self.b,
            &cones,
            settings.clarabel(!self.b.is_empty()),
        )
        .map_err(|e| PlanError::Inaccurate {
            status: SolverStatus::Unsolved,
            iterations: 0,
            reason: Inaccuracy::Rejected {
                message: e.to_string(),
            },
        })
    }

    /// [`PlanError::Inaccurate`] if the point of `residual` ([`Self::residual`], solved
    /// in `stats.iterations`) violates a corridor row by more than
    /// [`VIOLATION_TOLERANCE`] of its width.
    fn violation_error(&self, residual: &[f64], stats: &SolveStats) -> Option<PlanError> {
        let ((excess, metres, fraction), segment) = self.worst_violation(residual);
        (excess > 0.0).then_some(PlanError::Inaccurate {
            status: SolverStatus::Solved,
            iterations: stats.iterations,
            reason: Inaccuracy::CorridorViolated {
                segment,
                metres,
                fraction,
            },
        })
    }

    /// `A y − b` for every row, `y` the first `y.len()` unknowns (the rest taken as
    /// zero).
    fn residual(&self, y: &[f64]) -> Vec<f64> {
        let mut residual: Vec<f64> = self.b.iter().map(|b| -b).collect();
        for (column, value) in y.iter().enumerate() {
            for idx in self.a.colptr[column]..self.a.colptr[column + 1] {
                residual[self.a.rowval[idx]] += self.a.nzval[idx] * value;
            }
        }
        residual
    }

    /// The worst violation of a row, from its `residual` ([`Self::residual`]), beyond
    /// [`VIOLATION_TOLERANCE`] of the width: `((excess, metres, fraction of the width),
    /// segment)`, `excess > 0` if any.
    fn worst_violation(&self, residual: &[f64]) -> ((f64, f64, f64), usize) {
        let mut worst = ((0.0, 0.0, 0.0), 0);
        for (row, (r, &(segment, metres, width))) in residual.iter().zip(&self.row_meta).enumerate()
        {
            let violation = if row < self.equalities {
                r.abs()
            } else {
                r.max(0.0)
            } * metres;
            let excess = violation - VIOLATION_TOLERANCE * width;
            if excess > worst.0.0 {
                worst = ((excess, violation, violation / width), segment);
            }
        }
        worst
    }
}

/// `durations` has one finite, positive duration for each of the `m` segments.
fn check_durations(m: usize, durations: &[f64]) -> Result<(), PlanError> {
    if durations.len() != m || !durations.iter().all(|t| t.is_finite() && *t > 0.0) {
        return Err(PlanError::invalid(
            "durations",
            format!(
                "need {m} finite, positive segment durations, got {} of them",
                durations.len()
            ),
        ));
    }
    Ok(())
}

/// A returned plan satisfies every corridor row to this fraction of the width.
const VIOLATION_TOLERANCE: f64 = 1e-6;

/// The planner's name for Clarabel's status.
fn status_of(status: ClarabelStatus) -> SolverStatus {
    match status {
        ClarabelStatus::Unsolved => SolverStatus::Unsolved,
        ClarabelStatus::Solved => SolverStatus::Solved,
        ClarabelStatus::PrimalInfeasible => SolverStatus::PrimalInfeasible,
        ClarabelStatus::DualInfeasible => SolverStatus::DualInfeasible,
        ClarabelStatus::AlmostSolved => SolverStatus::AlmostSolved,
        ClarabelStatus::AlmostPrimalInfeasible => SolverStatus::AlmostPrimalInfeasible,
        ClarabelStatus::AlmostDualInfeasible => SolverStatus::AlmostDualInfeasible,
        ClarabelStatus::MaxIterations => SolverStatus::MaxIterations,
        ClarabelStatus::MaxTime => SolverStatus::MaxTime,
        ClarabelStatus::NumericalError => SolverStatus::NumericalError,
        ClarabelStatus::InsufficientProgress => SolverStatus::InsufficientProgress,
        ClarabelStatus::CallbackTerminated => SolverStatus::CallbackTerminated,
    }
}
