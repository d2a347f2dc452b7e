//! The active-set presolve: the corridor QP solved with only the rows that matter.
//!
//! Most corridor rows are inactive at the optimum, and an inactive inequality can
//! be left out without changing it. Starting from the unconstrained optimum (the
//! banded solve that normalises the objective, [`super::build::normalise`]), every
//! row is evaluated; the rows that it violates, or meets within
//! [`QpSettings::active_set_margin`] of the corridor width, form the active set,
//! and Clarabel solves the QP restricted to them (with the lifted offsets those rows
//! use). All rows are evaluated again at that optimum, the rows that are now
//! violated or nearly met join the active set, and so on until a round adds no row.
//! Two refinements:
//! - each Clarabel solve starts afresh (an interior-point method cannot be warm
//!   started), so rounds are expensive; with [`QpSettings::active_set_rough_gap`]
//!   the first restricted problem is first solved roughly (absolute gap 1e-2 by
//!   default, a few iterations) and the rows within 30 % of the width there join
//!   before the first accurate solve, which usually makes it the last (on the
//!   bench problems, 2 solves of 11-13 iterations in all instead of 2-3 solves of
//!   16-30 iterations without the rough solve);
//! - when the unconstrained optimum already violates or nearly meets more than a
//!   quarter of the rows, most rows will be active and the full problem is solved
//!   at once.
//!
//! The answer is the optimum of the full problem: the restricted problem relaxes
//! it (a subset of its rows), so its optimum costs at most the full optimum, and
//! once that optimum satisfies every row it is feasible for the full problem and so
//! optimal for it. Better, every row left out then has a slack of at least the margin
//! (5 % of the width by default), far beyond Clarabel's tolerances, so the
//! restricted problem's KKT conditions, with zero multipliers for the rows left out,
//! are the full problem's: the returned point is what a solve with every row
//! converges to, to the same tolerances. The cost is strictly convex in the
//! trajectory unknowns, so the trajectory is the same too.
//!
//! Termination: a round that adds no row ends the loop; every other round adds at
//! least one of finitely many rows and never removes one, so after at most as many
//! rounds as there are rows the active set holds every row, no row is left to add,
//! and the last solve was the full problem's. A restricted problem that is
//! infeasible makes the full one infeasible (it has more rows).

use super::{CorridorPlanner, CorridorQp, QpData, QpSettings, SolveStats};
use crate::{PlanError, Stop};

/// When the unconstrained optimum violates or nearly meets more than this fraction
/// of the rows, the full problem is solved at once.
const FULL_PROBLEM_FRACTION: f64 = 0.25;

impl CorridorPlanner {
    /// Solves `qp` by the active-set presolve (module docs); returns the scaled
    /// unknowns of the full problem (lifted offsets included) and the work of
    /// every round.
    pub(super) fn solve_active_set(
        &mut self,
        qp: &CorridorQp,
        settings: &QpSettings,
        stop: Option<&Stop>,
    ) -> Result<(Vec<f64>, SolveStats), PlanError> {
        let full = &qp.full;
        let Some(start) = qp
            .unconstrained
            .as_ref()
            .filter(|_| full.inequalities() > 0)
        else {
            return self.solve_scaled(qp, full, settings, stop);
        };
        let margin = settings.active_set_margin;
        let mut active = vec![false; full.inequalities()];
        let (mut x, mut residual) = qp.complete(start);
        let mut stats = SolveStats::default();
        let initial = qp.activate(&residual, margin, &mut active);
        if initial == 0 {
            return Ok((x, stats));
        }
        if initial as f64 > FULL_PROBLEM_FRACTION * active.len() as f64 {
            // Most rows will be active: the rounds would cost more than they save.
            return self.solve_scaled(qp, full, settings, stop);
        }
        if let Some(gap) = settings.active_set_rough_gap {
            let rough = QpSettings {
                tol_gap_abs: gap,
                tol_gap_rel: gap,
                tol_feas: gap * 0.1,
                reuse_structure: false,
                ..*settings
            };
            let data = qp.restricted(&active);
            // A rough solve that fails only leaves the active set as it was.
            match self.solve_once(qp, &data, &rough, stop) {
                Ok((y, round)) => {
                    stats.add(&round);
                    let (_, rough_residual) = qp.complete(&y[..qp.trajectory_unknowns()]);
                    qp.activate(
                        &rough_residual,
                        settings.active_set_rough_margin,
                        &mut active,
                    );
                }
                Err(PlanError::Interrupted) => return Err(PlanError::Interrupted),
                Err(_) => {}
            }
        }
        loop {
            let restricted;
            let data = if active.iter().all(|a| *a) {
                full
            } else {
                restricted = qp.restricted(&active);
                &restricted
            };
            let (y, round) = self.solve_scaled(qp, data, settings, stop)?;
            stats.add(&round);
            (x, residual) = qp.complete(&y[..qp.trajectory_unknowns()]);
            if qp.activate(&residual, margin, &mut active) == 0 {
                break;
            }
        }
        match full.violation_error(&residual, &stats) {
            None => Ok((x, stats)),
            Some(error) => Err(error),
        }
    }
}

impl CorridorQp {
    /// The full problem's unknowns `x` from the trajectory unknowns `y`, the lifted
    /// offsets from their definition rows (each lifted column's first entry, in an
    /// equality row that no other lifted column enters), and the full residual
    /// `A x − b`. The lifted columns come last, so adding their entries to the
    /// residual of `y` is the same sum, in the same order, as the residual of `x`.
    fn complete(&self, y: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let a = &self.full.a;
        let mut residual = self.full.residual(y);
        let mut x = y.to_vec();
        for column in y.len()..a.n {
            let entries = a.colptr[column]..a.colptr[column + 1];
            let value = -residual[a.rowval[entries.start]] / a.nzval[entries.start];
            for idx in entries {
                residual[a.rowval[idx]] += a.nzval[idx] * value;
            }
            x.push(value);
        }
        (x, residual)
    }

    /// Marks as active every inequality row whose residual (`A x − b` of the full
    /// problem) is a violation or within `margin` of its corridor's width; returns
    /// how many were added.
    fn activate(&self, residual: &[f64], margin: f64, active: &mut [bool]) -> usize {
        let full = &self.full;
        let equalities = full.equalities;
        let mut added = 0;
        for ((r, is_active), &(_, metres, width)) in residual[equalities..]
            .iter()
            .zip(active.iter_mut())
            .zip(&full.row_meta[equalities..])
        {
            if !*is_active && r * metres > -margin * width {
                *is_active = true;
                added += 1;
            }
        }
        added
    }

    /// The QP restricted to the `active` inequality rows: every trajectory unknown,
    /// the lifted offsets that those rows use and their definition rows.
    fn restricted(&self, active: &[bool]) -> QpData {
        let full = &self.full;
        let a = &full.a;
        let equalities = full.equalities;
        let nx = self.trajectory_unknowns();
        let uses_active = |column: usize| {
            (a.colptr[column]..a.colptr[column + 1]).any(|idx| {
                a.rowval[idx]
                    .checked_sub(equalities)
                    .is_some_and(|row| active[row])
            })
        };
        let lifted: Vec<usize> = (nx..a.n).filter(|c| uses_active(*c)).collect();
        // The kept rows, renumbered: the definition rows in order, then the active rows.
        let mut rows: Vec<usize> = lifted.iter().map(|c| a.rowval[a.colptr[*c]]).collect();
        rows.sort_unstable();
        let kept_equalities = rows.len();
        rows.extend(
            (0..active.len())
                .filter(|row| active[*row])
                .map(|row| equalities + row),
        );
        let mut row_map = vec![usize::MAX; a.m];
        for (new, row) in rows.iter().enumerate() {
            row_map[*row] = new;
        }
        let b: Vec<f64> = rows.iter().map(|row| full.b[*row]).collect();
        let row_meta = rows.iter().map(|row| full.row_meta[*row]).collect();
        let columns = nx + lifted.len();
        let mut colptr = Vec::with_capacity(columns + 1);
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        colptr.push(0);
        for column in (0..nx).chain(lifted.iter().copied()) {
            for idx in a.colptr[column]..a.colptr[column + 1] {
                let row = row_map[a.rowval[idx]];
                if row != usize::MAX {
                    rowval.push(row);
                    nzval.push(a.nzval[idx]);
                }
            }
            colptr.push(rowval.len());
        }
        // P has no entries in the lifted columns.
        let mut p = full.p.clone();
        p.n = columns;
        p.m = columns;
        p.colptr.truncate(columns + 1);
        let mut q = full.q.clone();
        q.truncate(columns);
        q[nx..].iter_mut().for_each(|x| *x = 0.0);
        QpData {
            p,
            q,
            a: clarabel::algebra::CscMatrix::new(b.len(), columns, colptr, rowval, nzval),
            b,
            equalities: kept_equalities,
            row_meta,
        }
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use crate::{CorridorMode, PlanRequest};

    use super::CorridorQp;

    /// `complete`'s residual, built from the residual of the trajectory unknowns,
    /// is the residual of the completed point bit for bit, with the definition
    /// rows met.
    #[test]
    fn the_completed_residual_is_the_residual_of_the_completed_point() {
        let waypoints: Vec<Vector3<f64>> = (0..7)
            .map(|i| {
                let t = f64::from(i);
                Vector3::new(t, (0.9 * t).sin(), 0.3 * (1.3 * t).cos())
            })
            .collect();
        for mode in [CorridorMode::Sampled, CorridorMode::Guaranteed] {
            let mut request = PlanRequest::new(waypoints.clone(), vec![1.0; 6]);
            request.corridor = Some(vec![0.05; 6]);
            request.corridor_mode = mode;
            let qp = CorridorQp::build(&request, &[1.0, 0.7, 1.2, 1.0, 0.9, 1.1]).unwrap();
            let start = qp.unconstrained.clone().unwrap();
            let (x, residual) = qp.complete(&start);
            assert_eq!(x.len(), qp.full.a.n);
            assert!(x.len() > start.len(), "the problem has lifted offsets");
            let direct = qp.full.residual(&x);
            assert_eq!(
                residual.iter().map(|r| r.to_bits()).collect::<Vec<_>>(),
                direct.iter().map(|r| r.to_bits()).collect::<Vec<_>>()
            );
            let equalities = qp.full.equalities;
            assert!(equalities > 0);
            assert!(residual[..equalities].iter().all(|r| r.abs() < 1e-12));
        }
    }
}
