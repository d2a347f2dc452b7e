//! The banded unconstrained solver (`hermite`): the independent reference cases,
//! closed forms, a dense KKT solve of the thesis QP (4.3)/(4.15)-(4.22), scale
//! invariance, optimality (bubbles and knot perturbations, C^(2k−2)
//! continuity, natural boundary conditions), degree padding and 10 000 segments.

#![allow(clippy::needless_range_loop)] // index loops mirror the matrix notation

use nalgebra::{DMatrix, DVector, Vector3};
use quadcart_planner::{
    EndConditions, PlanError, PlanRequest, Trajectory, hermite, plan, polynomial,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

use crate::problems::random_walk;

/// A case of `shared/reference/planner_cases.json`.
pub(crate) fn reference_case(name: &str) -> Value {
    let path = quadcart_test_support::reference("planner_cases.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let all: Value = serde_json::from_str(&text).unwrap();
    let case = all["cases"][name].clone();
    assert!(case.is_object(), "no case {name}");
    case
}

pub(crate) fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

pub(crate) fn vectors(v: &Value) -> Vec<Vector3<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| {
            Vector3::new(
                p[0].as_f64().unwrap(),
                p[1].as_f64().unwrap(),
                p[2].as_f64().unwrap(),
            )
        })
        .collect()
}

/// `coefficients_local_ascending[i][j][axis]`.
pub(crate) fn reference_coefficients(case: &Value, segment: usize, axis: usize) -> Vec<f64> {
    case["coefficients_local_ascending"][segment]
        .as_array()
        .unwrap()
        .iter()
        .map(|row| row[axis].as_f64().unwrap())
        .collect()
}

/// The cost of a trajectory recomputed from its coefficients with (4.9).
pub(crate) fn cost_from_coefficients(t: &Trajectory) -> f64 {
    let k = t.derivative_order();
    let h = polynomial::hessian(t.degree(), k);
    let mut cost = 0.0;
    for (i, duration) in t.durations().iter().enumerate() {
        for axis in 0..3 {
            let tau = DVector::from_iterator(
                t.degree() + 1,
                t.segment_coefficients(i, axis)
                    .iter()
                    .enumerate()
                    .map(|(j, c)| c * duration.powi(j as i32)),
            );
            cost += (tau.transpose() * &h * &tau)[0] / duration.powi(2 * k as i32 - 1);
        }
    }
    cost
}

/// Compares pos..snap at the case's sample times; `tolerances[r]` is absolute,
/// multiplied by `max(1, max |reference|)` of that quantity when `relative`.
fn compare_samples(t: &Trajectory, case: &Value, tolerances: [f64; 5], relative: bool) -> [f64; 5] {
    let times = floats(&case["t_samples"]);
    let mut worst = [0.0_f64; 5];
    for (r, name) in ["pos", "vel", "acc", "jerk", "snap"]
        .into_iter()
        .enumerate()
    {
        let expected: Vec<Vector3<f64>> = vectors(&case[name]);
        let scale = if relative {
            expected.iter().map(|v| v.amax()).fold(1.0, f64::max)
        } else {
            1.0
        };
        for (time, e) in times.iter().zip(&expected) {
            let got = t.evaluate(*time, r).unwrap();
            let error = (got - e).amax() / scale;
            worst[r] = worst[r].max(error);
            assert!(
                error <= tolerances[r],
                "{name} at t = {time}: {got:?} vs {e:?} (scaled error {error:e})"
            );
        }
    }
    worst
}

fn compare_coefficients(t: &Trajectory, case: &Value, tolerance: f64) {
    for i in 0..t.segment_count() {
        for axis in 0..3 {
            let expected = reference_coefficients(case, i, axis);
            let got = t.segment_coefficients(i, axis);
            assert_eq!(got.len(), expected.len());
            // Coefficient j has units m/s^j: compare c_j T^j, relative to the largest.
            let duration = t.durations()[i];
            let scale = expected
                .iter()
                .enumerate()
                .map(|(j, c)| (c * duration.powi(j as i32)).abs())
                .fold(1.0, f64::max);
            for (j, (g, e)) in got.iter().zip(&expected).enumerate() {
                let error = (g - e).abs() * duration.powi(j as i32) / scale;
                assert!(
                    error <= tolerance,
                    "segment {i} axis {axis} c_{j}: {g} vs {e}"
                );
            }
        }
    }
}

/// The request of a reference case: its waypoints and durations.
pub(crate) fn request_from(case: &Value) -> PlanRequest {
    PlanRequest::new(
        vectors(&case["waypoints"]),
        floats(&case["segment_durations"]),
    )
}

/// `t` against the reference `case` (`label` in the printout): the samples
/// within `[1e-9, 1e-8, 1e-7, 1e-6, 1e-5]` for position to snap (relative to
/// each quantity's largest magnitude over the samples where `relative`), the
/// coefficients within 1e-10 and the cost within 1e-9 of the reference's.
fn check_reference(t: &Trajectory, case: &Value, label: &str, relative: bool) {
    let worst = compare_samples(t, case, [1e-9, 1e-8, 1e-7, 1e-6, 1e-5], relative);
    let cost = case["cost"].as_f64().unwrap();
    println!(
        "{label}: worst {}pos..snap errors {:?}, cost {:.3e} relative",
        if relative { "relative " } else { "" },
        worst.map(|w| format!("{w:.1e}")),
        t.cost() / cost - 1.0
    );
    compare_coefficients(t, case, 1e-10);
    assert!(
        (t.cost() - cost).abs() <= 1e-9 * cost,
        "{} vs {cost}",
        t.cost()
    );
}

#[test]
fn reference_wp5_nonuniform_durations() {
    let case = reference_case("wp5_nonuniform_T");
    let t = plan(&request_from(&case)).unwrap();
    // The README's tolerances (absolute); jerk and snap are not listed there: 1e-6, 1e-5.
    check_reference(&t, &case, "wp5_nonuniform_T", false);
    let cost = case["cost"].as_f64().unwrap();
    assert!((cost_from_coefficients(&t) - cost).abs() <= 1e-9 * cost);
}

#[test]
fn reference_wp5_short_durations() {
    let case = reference_case("wp5_short_T_x0.05");
    let request = request_from(&case);
    let t = hermite::solve(&request, request.durations.as_deref().unwrap()).unwrap();
    // Durations × 0.05 make derivative r larger by 20^r (snap ~ 1e7, cost ~ 1.8e13):
    // absolute tolerances are meaningless there, so each quantity is compared
    // relative to its largest magnitude over the samples (positions stay O(1)).
    check_reference(&t, &case, "wp5_short_T", true);
}

#[test]
fn rest_to_rest_costs_match_the_closed_form_for_every_k_and_degree() {
    // One segment from rest to rest over a unit step in T: the optimum costs
    // ((2k−1)!)² / (((k−1)!)² (2k−1)) / T^(2k−1) (the "smoothstep" polynomials).
    let closed = [1.0, 12.0, 720.0, 100_800.0, 25_401_600.0, 10_059_033_600.0];
    for k in 1..=6 {
        for n in (2 * k - 1)..=15 {
            for duration in [0.01, 1.0, 30.0] {
                let mut request = PlanRequest::new(
                    vec![Vector3::zeros(), Vector3::new(1.0, -2.0, 0.0)],
                    vec![duration],
                );
                request.derivative = k;
                request.degree = n;
                request.start = EndConditions::rest(k);
                request.end = EndConditions::rest(k);
                let t = hermite::solve(&request, &[duration]).unwrap();
                let expected = closed[k - 1] * 5.0 / duration.powi(2 * k as i32 - 1);
                assert!(
                    (t.cost() - expected).abs() <= 1e-10 * expected,
                    "k={k} n={n} T={duration}: {}",
                    t.cost()
                );
                let middle = t.evaluate(duration / 2.0, 0).unwrap();
                assert!(
                    (middle - Vector3::new(0.5, -1.0, 0.0)).norm() < 1e-12,
                    "k={k} n={n}"
                );
                for j in (2 * k)..=n {
                    assert_eq!(t.segment_coefficients(0, 0)[j], 0.0);
                }
            }
        }
    }
}

#[test]
fn first_order_problem_is_piecewise_linear() {
    let mut request = random_walk(5, 3);
    request.derivative = 1;
    request.degree = 1;
    request.start = EndConditions::rest(1);
    request.end = EndConditions::rest(1);
    request.durations = Some(vec![0.5, 1.0, 2.0, 0.25, 1.5]);
    let d = request.durations.clone().unwrap();
    let t = plan(&request).unwrap();
    let w = &request.waypoints;
    let expected: f64 = (0..5)
        .map(|i| (w[i + 1] - w[i]).norm_squared() / d[i])
        .sum();
    assert!((t.cost() - expected).abs() < 1e-12 * expected);
    let t1 = t.start_times()[1] + 0.25;
    let p = t.evaluate(t1, 0).unwrap();
    assert!((p - (w[1] + (w[2] - w[1]) * 0.25)).norm() < 1e-12);
}

/// The thesis' formulation (4.15)-(4.22) in coefficients, solved densely by its KKT
/// system: an independent solver to compare with.
fn dense_kkt(request: &PlanRequest, durations: &[f64], axis: usize) -> (Vec<f64>, f64) {
    let (k, n) = (request.derivative, request.degree);
    let n1 = n + 1;
    let m = durations.len();
    let w = &request.waypoints;
    let row = |s: f64, r: usize| -> Vec<f64> {
        (0..n1)
            .map(|j| {
                if j < r {
                    0.0
                } else {
                    polynomial::falling::<f64>(j, r) * s.powi((j - r) as i32)
                }
            })
            .collect()
    };
    // (segment, coefficient row, optional second segment and row, right-hand side)
    type Constraint = (usize, Vec<f64>, Option<(usize, Vec<f64>)>, f64);
    let mut rows: Vec<Constraint> = Vec::new();
    for i in 0..m {
        rows.push((i, row(0.0, 0), None, w[i][axis]));
        rows.push((i, row(durations[i], 0), None, w[i + 1][axis]));
    }
    for i in 0..m.saturating_sub(1) {
        for r in 1..k {
            let right: Vec<f64> = row(0.0, r).iter().map(|x| -x).collect();
            rows.push((i, row(durations[i], r), Some((i + 1, right)), 0.0));
        }
    }
    for r in 1..k {
        if let Some(v) = request.start.get(r, axis) {
            rows.push((0, row(0.0, r), None, v));
        }
        if let Some(v) = request.end.get(r, axis) {
            rows.push((m - 1, row(durations[m - 1], r), None, v));
        }
    }
    let nv = m * n1;
    let size = nv + rows.len();
    let mut kkt = DMatrix::zeros(size, size);
    let mut rhs = DVector::zeros(size);
    for (i, duration) in durations.iter().enumerate() {
        for a in k..n1 {
            for b in k..n1 {
                let e = (a + b + 1 - 2 * k) as i32;
                kkt[(i * n1 + a, i * n1 + b)] = 2.0
                    * polynomial::falling::<f64>(a, k)
                    * polynomial::falling::<f64>(b, k)
                    * duration.powi(e)
                    / e as f64;
            }
        }
    }
    for (c, (seg, coeffs, other, value)) in rows.iter().enumerate() {
        let mut put = |seg: usize, coeffs: &[f64]| {
            for (j, x) in coeffs.iter().enumerate() {
                kkt[(nv + c, seg * n1 + j)] = *x;
                kkt[(seg * n1 + j, nv + c)] = *x;
            }
        };
        put(*seg, coeffs);
        if let Some((s2, c2)) = other {
            put(*s2, c2);
        }
        rhs[nv + c] = *value;
    }
    let x = kkt.clone().lu().solve(&rhs).unwrap();
    let coefficients: Vec<f64> = x.iter().take(nv).copied().collect();
    let mut cost = 0.0;
    for i in 0..m {
        let c = DVector::from_column_slice(&coefficients[i * n1..(i + 1) * n1]);
        let block = kkt.view((i * n1, i * n1), (n1, n1));
        cost += 0.5 * (c.transpose() * block * &c)[0];
    }
    (coefficients, cost)
}

#[test]
fn agrees_with_a_dense_kkt_solve_of_the_thesis_qp() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for trial in 0..40 {
        let k = 2 + trial % 4;
        let n = 2 * k - 1 + (trial / 4) % 3;
        let m = 1 + rng.random_range(0..6);
        let mut request = random_walk(m, trial as u64);
        let durations: Vec<f64> = (0..m).map(|_| rng.random_range(0.5..2.0)).collect();
        request.derivative = k;
        request.degree = n;
        request.start = EndConditions::rest(k);
        request.end = EndConditions::rest(k);
        for r in 0..(k - 1) {
            for axis in 0..3 {
                request.start.rows[r][axis] = Some(rng.random_range(-1.0..1.0));
                // Free ends only where the problem stays determined.
                request.end.rows[r][axis] = if m >= k && rng.random_bool(0.5) {
                    None
                } else {
                    Some(rng.random_range(-1.0..1.0))
                };
            }
        }
        let t = hermite::solve(&request, &durations).unwrap();
        let mut total = 0.0;
        for axis in 0..3 {
            let (coefficients, cost) = dense_kkt(&request, &durations, axis);
            total += cost;
            for i in 0..m {
                let got = t.segment_coefficients(i, axis);
                // c_j T^j, relative to the largest of them (the dense monomial KKT
                // system is itself only accurate to about 1e-9 of that for n = 11).
                let scale = (0..=n)
                    .map(|j| (coefficients[i * (n + 1) + j] * durations[i].powi(j as i32)).abs())
                    .fold(1.0, f64::max);
                for j in 0..=n {
                    let e = coefficients[i * (n + 1) + j];
                    let error = (got[j] - e).abs() * durations[i].powi(j as i32) / scale;
                    assert!(
                        error < 1e-8,
                        "trial {trial} k={k} n={n} seg {i} c_{j}: {} vs {e}",
                        got[j]
                    );
                }
            }
        }
        assert!(
            (t.cost() - total).abs() <= 1e-8 * total,
            "trial {trial}: {} vs {total}",
            t.cost()
        );
    }
}

fn base_request(k: usize, n: usize) -> PlanRequest {
    let mut request = random_walk(6, 5);
    request.durations = Some(vec![1.0, 2.0, 0.5, 1.5, 0.8, 1.2]);
    request.derivative = k;
    request.degree = n;
    request.start = EndConditions::rest(k);
    request.end = EndConditions::rest(k);
    request
        .start
        .rows
        .iter_mut()
        .enumerate()
        .for_each(|(r, row)| row[0] = Some(0.3 / (r + 1) as f64));
    request
}

#[test]
fn scaling_durations_gives_the_same_normalised_solution() {
    for k in [2, 3, 4, 5] {
        let request = base_request(k, 2 * k - 1);
        let base = request.durations.clone().unwrap();
        let reference = plan(&request).unwrap();
        for factor in [0.01, 100.0] {
            let mut scaled = request.clone();
            scaled.durations = Some(base.iter().map(|d| d * factor).collect());
            // Fixed end derivatives scale with the time: x^(r) → x^(r) / factor^r.
            for ends in [&mut scaled.start, &mut scaled.end] {
                for (r, row) in ends.rows.iter_mut().enumerate() {
                    for v in row.iter_mut().flatten() {
                        *v /= factor.powi(r as i32 + 1);
                    }
                }
            }
            let t = plan(&scaled).unwrap();
            let expected_cost = reference.cost() / factor.powi(2 * k as i32 - 1);
            assert!(
                (t.cost() - expected_cost).abs() <= 1e-9 * expected_cost,
                "k={k} ×{factor}"
            );
            for i in 0..6 {
                for axis in 0..3 {
                    let (a, b) = (
                        t.segment_coefficients(i, axis),
                        reference.segment_coefficients(i, axis),
                    );
                    let scale = b
                        .iter()
                        .enumerate()
                        .map(|(j, c)| (c * base[i].powi(j as i32)).abs())
                        .fold(0.0, f64::max);
                    for j in 0..a.len() {
                        // c_j T^j is invariant.
                        let normalised = a[j] * (base[i] * factor).powi(j as i32);
                        let expected = b[j] * base[i].powi(j as i32);
                        assert!(
                            (normalised - expected).abs() <= 1e-9 * scale,
                            "k={k} ×{factor} seg {i} c_{j}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn scaling_lengths_gives_the_same_normalised_solution() {
    for k in [2, 4, 5] {
        let request = base_request(k, 2 * k - 1);
        let reference = plan(&request).unwrap();
        for factor in [1e-3, 1e3] {
            let mut scaled = request.clone();
            scaled.waypoints.iter_mut().for_each(|w| *w *= factor);
            for ends in [&mut scaled.start, &mut scaled.end] {
                ends.rows
                    .iter_mut()
                    .flatten()
                    .flatten()
                    .for_each(|v| *v *= factor);
            }
            let t = plan(&scaled).unwrap();
            let expected_cost = reference.cost() * factor * factor;
            assert!(
                (t.cost() - expected_cost).abs() <= 1e-9 * expected_cost,
                "k={k} ×{factor}"
            );
            let scale = reference
                .coefficients()
                .iter()
                .fold(0.0_f64, |a, c| a.max(c.abs()));
            for (a, b) in t.coefficients().iter().zip(reference.coefficients()) {
                assert!(
                    (a / factor - b).abs() <= 1e-9 * scale,
                    "k={k} ×{factor}: {a} vs {b}"
                );
            }
        }
    }
}

/// The trajectory's cost with `perturb(segment, axis, τ-coefficients)` applied.
fn perturbed_cost(t: &Trajectory, perturb: &dyn Fn(usize, usize, &mut [f64])) -> f64 {
    let k = t.derivative_order();
    let h = polynomial::hessian(t.degree(), k);
    let mut cost = 0.0;
    for (i, duration) in t.durations().iter().enumerate() {
        for axis in 0..3 {
            let mut tau: Vec<f64> = t
                .segment_coefficients(i, axis)
                .iter()
                .enumerate()
                .map(|(j, c)| c * duration.powi(j as i32))
                .collect();
            perturb(i, axis, &mut tau);
            let v = DVector::from_vec(tau);
            cost += (v.transpose() * &h * &v)[0] / duration.powi(2 * k as i32 - 1);
        }
    }
    cost
}

#[test]
fn bubbles_never_lower_the_cost() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for (k, n) in [(2, 5), (3, 8), (4, 9), (4, 11), (5, 12)] {
        let request = base_request(k, n);
        let t = plan(&request).unwrap();
        let m = polynomial::hermite_to_power(n, k);
        let optimum = perturbed_cost(&t, &|_, _, _| {});
        assert!((optimum - t.cost()).abs() <= 1e-10 * optimum);
        for _ in 0..20 {
            // A random bubble on every segment and axis: z = [0 (Hermite data), b].
            let bubbles: Vec<Vec<f64>> = (0..18)
                .map(|_| {
                    (0..(n + 1 - 2 * k))
                        .map(|_| rng.random_range(-1.0..1.0))
                        .collect()
                })
                .collect();
            for epsilon in [1e-4, -1e-4, 1e-2, -1e-2, 1.0] {
                let cost = perturbed_cost(&t, &|i, axis, tau| {
                    let b = &bubbles[i * 3 + axis];
                    for (row, c) in tau.iter_mut().enumerate() {
                        *c += epsilon
                            * b.iter()
                                .enumerate()
                                .map(|(j, x)| m[(row, 2 * k + j)] * x)
                                .sum::<f64>();
                    }
                });
                assert!(
                    cost >= optimum * (1.0 - 1e-12),
                    "k={k} n={n} ε={epsilon}: {cost} < {optimum}"
                );
            }
        }
    }
}

#[test]
fn moving_knot_derivatives_never_lowers_the_cost() {
    // Changing derivative r at an interior knot on both neighbouring segments (so
    // that continuity holds) is the other admissible direction.
    for (k, n) in [(2, 3), (3, 5), (4, 7), (5, 9)] {
        let request = base_request(k, n);
        let t = plan(&request).unwrap();
        let m = polynomial::hermite_to_power(n, k);
        let optimum = perturbed_cost(&t, &|_, _, _| {});
        let d = t.durations().to_vec();
        for knot in 1..6 {
            for r in 1..k {
                for epsilon in [1e-5, -1e-5, 1e-2, -1e-2] {
                    let cost = perturbed_cost(&t, &|i, axis, tau| {
                        if axis != 1 {
                            return;
                        }
                        // τ-derivative r of a unit change in d^r x/dt^r: T_i^r.
                        let (column, duration) = if i + 1 == knot {
                            (k + r, d[i])
                        } else if i == knot {
                            (r, d[i])
                        } else {
                            return;
                        };
                        for (row, c) in tau.iter_mut().enumerate() {
                            *c += epsilon * duration.powi(r as i32) * m[(row, column)];
                        }
                    });
                    assert!(
                        cost >= optimum * (1.0 - 1e-12),
                        "k={k} knot {knot} r={r} ε={epsilon}"
                    );
                }
            }
        }
    }
}

#[test]
fn the_optimum_is_c_2k_minus_2_at_interior_knots() {
    // The derivative blocks are ill-conditioned for large k (condition ~3e7 after
    // equilibration for k = 6 with these durations), and derivative 2k − 2 is
    // the most sensitive output: k ≤ 5 keeps 9 digits there, k = 6 about 7.
    for k in 2..=6 {
        let tolerance = if k == 6 { 1e-6 } else { 1e-8 };
        let request = base_request(k, 2 * k - 1);
        let t = plan(&request).unwrap();
        let d = t.durations();
        for knot in 1..6 {
            for axis in 0..3 {
                let (left, right) = (
                    t.segment_coefficients(knot - 1, axis),
                    t.segment_coefficients(knot, axis),
                );
                for r in 0..=(2 * k - 2) {
                    let a = polynomial::evaluate(left, d[knot - 1], r);
                    let b = polynomial::evaluate(right, 0.0, r);
                    // Scale: the size of that derivative on the two segments.
                    let scale = [0.0, 0.5, 1.0]
                        .iter()
                        .map(|f| polynomial::evaluate(left, f * d[knot - 1], r).abs())
                        .fold(1.0, f64::max);
                    assert!(
                        (a - b).abs() <= tolerance * scale,
                        "k={k} knot {knot} axis {axis} r={r}: {a} vs {b}"
                    );
                }
                // ... and generically not C^(2k−1).
                let jump = polynomial::evaluate(left, d[knot - 1], 2 * k - 1)
                    - polynomial::evaluate(right, 0.0, 2 * k - 1);
                assert!(jump.abs() > 1e-6, "k={k}");
            }
        }
    }
}

#[test]
fn free_ends_satisfy_the_natural_boundary_conditions() {
    // A free derivative r at an end makes derivative 2k − 1 − r vanish there (the
    // boundary term of the first variation); all free: derivatives k..2k−2.
    for k in 2..=5 {
        let mut request = base_request(k, 2 * k - 1);
        request.start = EndConditions::free(k);
        request.end = EndConditions::free(k);
        // Mixed: at the end, derivative 1 fixed on x only, the rest free.
        request.end.rows[0][0] = Some(0.4);
        let t = plan(&request).unwrap();
        let total = t.duration();
        for axis in 0..3 {
            let first = t.segment_coefficients(0, axis);
            let last = t.segment_coefficients(5, axis);
            let d_last = t.durations()[5];
            for r in 1..k {
                let order = 2 * k - 1 - r;
                let scale = (0..=10)
                    .map(|j| t.evaluate(total * j as f64 / 10.0, order).unwrap()[axis].abs())
                    .fold(1.0, f64::max);
                let at_start = polynomial::evaluate(first, 0.0, order);
                assert!(
                    at_start.abs() <= 1e-9 * scale,
                    "k={k} axis {axis} start d{order} = {at_start}"
                );
                if !(axis == 0 && r == 1) {
                    let at_end = polynomial::evaluate(last, d_last, order);
                    assert!(
                        at_end.abs() <= 1e-9 * scale,
                        "k={k} axis {axis} end d{order} = {at_end}"
                    );
                }
            }
        }
        let v = t.evaluate(total, 1).unwrap().x;
        assert!((v - 0.4).abs() < 1e-10, "k={k}: {v}");
    }
}

#[test]
fn axes_with_different_end_patterns_match_their_own_solves() {
    // x: start free, y: start at rest, z: start jerk only free; each axis must equal
    // the solve where all three axes have its pattern.
    let mut request = base_request(4, 7);
    request.start.rows[0][0] = None;
    request.start.rows[1][0] = None;
    request.start.rows[2][0] = None;
    request.start.rows[2][2] = None;
    let mixed = plan(&request).unwrap();
    for axis in 0..3 {
        let mut single = request.clone();
        for row in single.start.rows.iter_mut() {
            let v = row[axis];
            *row = [v; 3];
        }
        for row in single.end.rows.iter_mut() {
            let v = row[axis];
            *row = [v; 3];
        }
        let t = plan(&single).unwrap();
        for i in 0..6 {
            for (a, b) in mixed
                .segment_coefficients(i, axis)
                .iter()
                .zip(t.segment_coefficients(i, axis))
            {
                assert!(
                    (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
                    "axis {axis} seg {i}"
                );
            }
        }
    }
    assert!((mixed.cost() - cost_from_coefficients(&mixed)).abs() <= 1e-10 * mixed.cost());
}

#[test]
fn fixed_end_derivatives_are_met() {
    let mut request = base_request(4, 7);
    request.start.rows = vec![
        [Some(1.0), Some(-2.0), Some(0.5)],
        [Some(0.3), Some(0.0), Some(-0.7)],
        [Some(2.0), Some(1.0), Some(0.0)],
    ];
    request.end.rows = vec![
        [Some(-1.0), Some(0.2), Some(0.0)],
        [Some(0.0), Some(0.9), Some(0.1)],
        [Some(-3.0), Some(0.0), Some(4.0)],
    ];
    let t = plan(&request).unwrap();
    for r in 1..4 {
        let (a, b) = (
            t.evaluate(0.0, r).unwrap(),
            t.evaluate(t.duration(), r).unwrap(),
        );
        for axis in 0..3 {
            assert!(
                (a[axis] - request.start.get(r, axis).unwrap()).abs() < 1e-10,
                "start r={r}"
            );
            assert!(
                (b[axis] - request.end.get(r, axis).unwrap()).abs() < 1e-9,
                "end r={r}"
            );
        }
    }
}

#[test]
fn degree_nine_equals_degree_seven() {
    let seven = plan(&base_request(4, 7)).unwrap();
    let nine = plan(&base_request(4, 9)).unwrap();
    assert!((seven.cost() - nine.cost()).abs() <= 1e-12 * seven.cost());
    for i in 0..6 {
        for axis in 0..3 {
            let (a, b) = (
                seven.segment_coefficients(i, axis),
                nine.segment_coefficients(i, axis),
            );
            assert_eq!(b.len(), 10);
            assert_eq!(&b[..8], a);
            assert_eq!(&b[8..], &[0.0, 0.0]);
        }
    }
    for j in 0..=100 {
        let time = seven.duration() * j as f64 / 100.0;
        assert!(
            (seven.evaluate(time, 0).unwrap() - nine.evaluate(time, 0).unwrap()).norm() < 1e-14
        );
    }
}

#[test]
fn ten_thousand_segments_solve_and_hit_the_waypoints() {
    let request = random_walk(10_000, 99);
    let t = plan(&request).unwrap();
    assert_eq!(t.segment_count(), 10_000);
    for (i, w) in request.waypoints.iter().enumerate() {
        let p = t.evaluate(t.start_times()[i], 0).unwrap();
        assert!((p - w).amax() <= 1e-9 * (1.0 + w.amax()), "waypoint {i}");
    }
    // The trajectory is C³ and at rest at both ends.
    assert!(t.evaluate(0.0, 1).unwrap().norm() < 1e-12);
    assert!(t.evaluate(t.duration(), 3).unwrap().norm() < 1e-9);
    assert!((cost_from_coefficients(&t) - t.cost()).abs() <= 1e-9 * t.cost());
}

#[test]
fn undetermined_free_ends_are_singular_not_garbage() {
    // k = 3, one segment, both ends free: τ(1 − τ) costs nothing, so the optimum
    // is not unique.
    let mut request = PlanRequest::new(vec![Vector3::zeros(), Vector3::x()], vec![1.0]);
    request.derivative = 3;
    request.degree = 5;
    request.start = EndConditions::free(3);
    request.end = EndConditions::free(3);
    assert!(matches!(plan(&request), Err(PlanError::Singular { .. })));
    // k = 2 with free ends through two points is the straight line.
    request.derivative = 2;
    request.degree = 3;
    request.start = EndConditions::free(2);
    request.end = EndConditions::free(2);
    let t = plan(&request).unwrap();
    assert!(t.cost().abs() < 1e-20);
    assert!((t.evaluate(0.3, 0).unwrap().x - 0.3).abs() < 1e-14);
}

/// A request through `knots` waypoints on a parabola with every end derivative
/// free and the given durations.
fn free_ends(k: usize, knots: usize, durations: Vec<f64>) -> PlanRequest {
    let waypoints = (0..knots)
        .map(|j| Vector3::new(j as f64, (j * j) as f64, 0.5 * j as f64))
        .collect();
    minimising(k, waypoints, durations, EndConditions::free(k))
}

/// A request minimising derivative `k` with degree `2k − 1`, `ends` at both
/// ends.
fn minimising(
    k: usize,
    waypoints: Vec<Vector3<f64>>,
    durations: Vec<f64>,
    ends: EndConditions,
) -> PlanRequest {
    let mut request = PlanRequest::new(waypoints, durations);
    request.derivative = k;
    request.degree = 2 * k - 1;
    request.start = ends.clone();
    request.end = ends;
    request
}

#[test]
fn free_ends_with_fewer_than_k_waypoints_are_singular() {
    // Every polynomial of degree k − 1 through fewer than k waypoints costs
    // nothing: the optimum is not unique. Equal durations take the Cholesky sweep,
    // alternating 1 s and 2 s the QR sweep for k ≥ 5.
    for k in 3..=6 {
        for knots in 2..k {
            let equal = vec![1.0; knots - 1];
            let alternating = (0..knots - 1).map(|i| [1.0, 2.0][i % 2]).collect();
            for (durations, sweep) in [(equal, "equal"), (alternating, "alternating")] {
                if (k, knots, sweep) == (6, 5, "equal") {
                    // Not refused: see the ignored test below.
                    continue;
                }
                let result = plan(&free_ends(k, knots, durations));
                assert!(
                    matches!(result, Err(PlanError::Singular { .. })),
                    "k = {k}, {knots} waypoints, {sweep} durations: {result:?}"
                );
            }
        }
    }
}

#[test]
#[ignore = "finding of #16: the Cholesky sweep returns an arbitrary trajectory instead of PlanError::Singular"]
fn free_ends_with_fewer_than_k_waypoints_are_singular_on_the_cholesky_sweep_too() {
    // k = 6, five waypoints, equal durations: the normal equations are exactly
    // singular, but round-off leaves every Cholesky pivot above PIVOT_TOLERANCE
    // (their condition is ~1e9 for k = 6), so the sweep returns one of the
    // zero-cost optima, chosen by round-off (here with a start velocity of
    // −52 m/s along y, for waypoints on the parabola y = x²).
    let result = plan(&free_ends(6, 5, vec![1.0; 4]));
    assert!(
        matches!(result, Err(PlanError::Singular { .. })),
        "{result:?}"
    );
    // k = 5, four waypoints, durations within the Cholesky ratio of 3 (found by
    // the property test): the same.
    let waypoints = vec![
        Vector3::new(-54.95140297542697, 90.97190146322306, -42.72771871625292),
        Vector3::new(-93.3758412748125, 0.3628873238108367, -86.17414224128433),
        Vector3::new(28.628309249233904, -7.420491482746862, -67.59054086367796),
        Vector3::new(33.63365533445009, 22.727551738955164, 95.26853712331753),
    ];
    let mut request = free_ends(
        5,
        4,
        vec![0.7787714614433943, 2.323290246938938, 1.5022497437022215],
    );
    request.waypoints = waypoints;
    let result = plan(&request);
    assert!(
        matches!(result, Err(PlanError::Singular { .. })),
        "{result:?}"
    );
}

#[test]
fn malformed_direct_calls_are_errors() {
    let request = PlanRequest::new(
        vec![Vector3::zeros(), Vector3::x(), Vector3::y()],
        vec![1.0, 1.0],
    );
    assert!(matches!(
        hermite::solve(&request, &[1.0]),
        Err(PlanError::InvalidInput { .. })
    ));
    assert!(matches!(
        hermite::solve(&request, &[1.0, -1.0]),
        Err(PlanError::InvalidInput { .. })
    ));
    assert!(matches!(
        hermite::solve(&request, &[1.0, f64::NAN]),
        Err(PlanError::InvalidInput { .. })
    ));
    let mut bad = request.clone();
    bad.derivative = 7;
    assert!(matches!(
        hermite::solve(&bad, &[1.0, 1.0]),
        Err(PlanError::InvalidInput { .. })
    ));
    let mut bad = request.clone();
    bad.start.rows.pop();
    assert!(matches!(
        hermite::solve(&bad, &[1.0, 1.0]),
        Err(PlanError::InvalidInput { .. })
    ));
    let mut bad = request;
    bad.waypoints[1].x = f64::INFINITY;
    assert!(matches!(
        hermite::solve(&bad, &[1.0, 1.0]),
        Err(PlanError::InvalidInput { .. })
    ));
}

/// From rest to rest along x through 0, 1, 3, 2, 4 with the second segment
/// `short` seconds and the others 1 s, minimising derivative `k` with degree
/// `2k − 1`.
fn disparate(k: usize, short: f64) -> PlanRequest {
    let waypoints = [0.0, 1.0, 3.0, 2.0, 4.0]
        .map(|x| Vector3::new(x, 0.0, 0.0))
        .to_vec();
    minimising(
        k,
        waypoints,
        vec![1.0, short, 1.0, 1.0],
        EndConditions::rest(k),
    )
}

#[test]
#[allow(clippy::excessive_precision)] // the gold values, as printed
fn disparate_durations_match_an_exact_rational_solve() {
    // A short segment between long ones: the hardest case for the normal
    // equations (their condition grows like the ratio^(2k−3)), solved here by the
    // square-root sweep. Gold: the thesis' coefficient KKT system (4.15)-(4.22)
    // for x = [0, 1, 3, 2, 4], at rest at both ends, solved in exact rational
    // arithmetic (sympy), 20 digits; derivatives 1..k−1 at waypoint 2.
    let cases: [(usize, f64, f64, &[f64]); 3] = [
        (
            4,
            1e-3,
            41168021374.358566,
            &[2001.7307510426945, 3448.0929218007705, -40252.806216157172],
        ),
        (
            5,
            1e-2,
            21383998659.064873,
            &[
                202.51306442183105,
                490.00118324949943,
                -3825.4376746853686,
                -16526.547887197623,
            ],
        ),
        (
            6,
            1e-1,
            8791035115.534515,
            &[
                21.99319096139828,
                27.5056750122219,
                -407.2888727697895,
                -1237.6066839154448,
                12076.111049845078,
            ],
        ),
    ];
    for (k, short, cost, derivatives) in cases {
        let t = plan(&disparate(k, short)).unwrap();
        assert!(
            (t.cost() - cost).abs() <= 1e-7 * cost,
            "k={k}: {} vs {cost}",
            t.cost()
        );
        let scale = derivatives.iter().fold(0.0_f64, |a, d| a.max(d.abs()));
        for (r, expected) in derivatives.iter().enumerate() {
            let got = polynomial::evaluate(t.segment_coefficients(2, 0), 0.0, r + 1);
            assert!(
                (got - expected).abs() <= 1e-7 * scale,
                "k={k} derivative {}: {got} vs {expected}",
                r + 1
            );
        }
    }
}

#[test]
fn hopelessly_disparate_durations_are_refused() {
    for (k, short) in [(4, 1e-5), (5, 1e-4), (6, 1e-3)] {
        let result = plan(&disparate(k, short));
        assert!(
            matches!(result, Err(PlanError::Singular { .. })),
            "k={k}: {result:?}"
        );
    }
}

/// `is_one_banded_solve` holds exactly for durations given and no finite
/// corridor, and then `plan` is `hermite::solve`, bit for bit, asking its stop
/// once.
#[test]
fn one_banded_solve_is_what_plan_does_with_durations_and_no_corridor() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicUsize, Ordering};

    use quadcart_planner::{Method, Stop, plan_until};

    let request = random_walk(12, 7);
    assert!(request.durations.is_some() && request.is_one_banded_solve());
    let mut infinite = request.clone();
    infinite.corridor = Some(vec![f64::INFINITY; 12]);
    assert!(infinite.is_one_banded_solve());
    let mut corridor = request.clone();
    corridor.corridor = Some(vec![f64::INFINITY; 12]);
    corridor.corridor.as_mut().unwrap()[3] = 0.5;
    assert!(!corridor.is_one_banded_solve());
    let mut timed = request.clone();
    timed.durations = None;
    timed.max_speed = Some(2.0);
    timed.max_acceleration = Some(2.0);
    assert!(!timed.is_one_banded_solve());

    let asked = Arc::new(AtomicUsize::new(0));
    let counter = Arc::clone(&asked);
    let stop = Stop::new(move || {
        counter.fetch_add(1, Ordering::Relaxed);
        false
    });
    let planned = plan_until(&request, Method::Auto, &stop).unwrap();
    assert_eq!(asked.load(Ordering::Relaxed), 1);
    let durations = request.durations.clone().unwrap();
    let direct = hermite::solve(&request, &durations).unwrap();
    assert_eq!(planned.cost().to_bits(), direct.cost().to_bits());
    assert_eq!(
        planned
            .coefficients()
            .iter()
            .map(|c| c.to_bits())
            .collect::<Vec<_>>(),
        direct
            .coefficients()
            .iter()
            .map(|c| c.to_bits())
            .collect::<Vec<_>>()
    );
}
