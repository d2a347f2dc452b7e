//! The corridor QP (thesis (4.23)-(4.28)): the independent reference case, agreement
//! with the banded solver without corridors, both corridor modes, infeasibility,
//! mixed and free-end problems, and a property test.

use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use quadcart_planner::corridor::{self, CorridorPlanner, CorridorQp, Formulation, QpSettings};
use quadcart_planner::{
    CorridorMode, EndConditions, Method, PlanError, PlanRequest, Trajectory, plan, plan_with,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::problems::unit_steps;
use crate::unconstrained::{floats, reference_case, request_from, vectors};

/// `|a − b| ≤ tol · max(1, |b|)`.
fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

/// The ∞-norm of the perpendicular offset of `p` from the line of segment `i`.
fn offset(trajectory: &Trajectory, i: usize, p: &Vector3<f64>) -> f64 {
    let w = trajectory.waypoints();
    let u = (w[i + 1] - w[i]).normalize();
    ((Matrix3::identity() - u * u.transpose()) * (p - w[i])).amax()
}

/// The largest `offset − δ` over the sampled points `t_i + T_i j/(n_c+1)` of constrained segments.
fn worst_sample_excess(trajectory: &Trajectory, widths: &[f64], nc: usize) -> f64 {
    let mut worst = f64::NEG_INFINITY;
    for (i, width) in widths.iter().enumerate() {
        if !width.is_finite() {
            continue;
        }
        for j in 1..=nc {
            let t = trajectory.start_times()[i]
                + trajectory.durations()[i] * j as f64 / (nc + 1) as f64;
            let p = trajectory.evaluate(t, 0).unwrap();
            worst = worst.max(offset(trajectory, i, &p) - width);
        }
    }
    worst
}

fn with_corridor(
    mut request: PlanRequest,
    width: f64,
    mode: CorridorMode,
    nc: usize,
) -> PlanRequest {
    request.corridor = Some(vec![width; request.segment_count()]);
    request.corridor_mode = mode;
    request.corridor_samples = nc;
    request
}

#[test]
fn reference_corridor_case_is_reproduced() {
    let case = reference_case("wp5_corridor_delta1_nc5");
    let nc = case["corridor"]["n_c"].as_u64().unwrap() as usize;
    let delta = case["corridor"]["delta"].as_f64().unwrap();
    let request = with_corridor(request_from(&case), delta, CorridorMode::Sampled, nc);
    let trajectory = plan(&request).unwrap();

    let cost = case["cost"].as_f64().unwrap();
    assert!(
        ((trajectory.cost() - cost) / cost).abs() < 1e-6,
        "cost {} vs reference {cost}",
        trajectory.cost()
    );
    let reference = case["coefficients_local_ascending"].as_array().unwrap();
    for (i, segment) in reference.iter().enumerate() {
        for (power, row) in segment.as_array().unwrap().iter().enumerate() {
            for axis in 0..3 {
                let ours = trajectory.segment_coefficients(i, axis)[power];
                let theirs = row[axis].as_f64().unwrap();
                assert!(
                    close(ours, theirs, 1e-6),
                    "segment {i} axis {axis} power {power}: {ours} vs {theirs}"
                );
            }
        }
    }
    let times = floats(&case["t_samples"]);
    for (order, field) in ["pos", "vel", "acc", "jerk", "snap"].iter().enumerate() {
        let expected = vectors(&case[*field]);
        let ours = trajectory.sample(&times, order).unwrap();
        for (j, (a, b)) in ours.iter().zip(&expected).enumerate() {
            for axis in 0..3 {
                assert!(
                    close(a[axis], b[axis], 1e-6),
                    "{field} at t = {}: {a} vs {b}",
                    times[j]
                );
            }
        }
    }
    // The reference's own diagnostics: active at the samples, slightly outside between them.
    let excess = worst_sample_excess(&trajectory, &[delta; 4], nc);
    assert!(
        excess.abs() < 1e-6,
        "the corridor is active at a sample: {excess}"
    );
    let dense = case["max_deviation_dense_grid"].as_f64().unwrap() - delta;
    assert!((trajectory.max_corridor_violation(1000) - dense).abs() < 1e-4);
}

#[test]
fn qp_reproduces_the_reference_unconstrained_case() {
    let case = reference_case("wp5_nonuniform_T");
    let request = request_from(&case);
    let durations = floats(&case["segment_durations"]);
    let trajectory = corridor::solve(&request, &durations).unwrap();
    let cost = case["cost"].as_f64().unwrap();
    assert!(
        ((trajectory.cost() - cost) / cost).abs() < 1e-9,
        "cost {} vs reference {cost}",
        trajectory.cost()
    );
    let times = floats(&case["t_samples"]);
    for (order, field, tol) in [(0, "pos", 1e-9), (1, "vel", 1e-8), (2, "acc", 1e-7)] {
        let expected = vectors(&case[field]);
        let ours = trajectory.sample(&times, order).unwrap();
        for (a, b) in ours.iter().zip(&expected) {
            assert!((a - b).amax() < tol, "{field}: {a} vs {b}");
        }
    }
}

#[test]
fn qp_agrees_with_the_banded_solver_without_corridors() {
    for (seed, m) in [(1, 1), (2, 4), (3, 19), (4, 40)] {
        let mut request = unit_steps(m, seed);
        let mut rng = ChaCha8Rng::seed_from_u64(seed + 100);
        request.durations = Some((0..m).map(|_| rng.random_range(0.3..3.0)).collect());
        if seed % 2 == 0 {
            request.end = EndConditions::free(4);
            request.start.rows[0] = [Some(0.5), None, Some(-0.2)];
        }
        let banded = plan(&request).unwrap();
        let qp = plan_with(&request, Method::Qp).unwrap();
        assert!(
            ((qp.cost() - banded.cost()) / banded.cost()).abs() < 1e-9,
            "m = {m}: QP cost {} vs banded {}",
            qp.cost(),
            banded.cost()
        );
        let total = banded.duration();
        for j in 0..=200 {
            let t = total * j as f64 / 200.0;
            let (a, b) = (qp.evaluate(t, 0).unwrap(), banded.evaluate(t, 0).unwrap());
            assert!((a - b).amax() < 1e-7, "m = {m}, t = {t}: {a} vs {b}");
        }
    }
}

#[test]
fn waypoints_are_hit_exactly_and_derivatives_are_continuous() {
    let request = with_corridor(unit_steps(6, 7), 0.05, CorridorMode::Sampled, 10);
    let trajectory = plan(&request).unwrap();
    let starts = trajectory.start_times().to_vec();
    for (i, w) in request.waypoints.iter().enumerate() {
        assert!((trajectory.evaluate(starts[i], 0).unwrap() - w).amax() < 1e-12);
    }
    for (i, &t) in starts.iter().enumerate().take(6).skip(1) {
        let previous = trajectory.durations()[i - 1];
        for order in 1..4 {
            let right = trajectory.evaluate(t, order).unwrap();
            for a in 0..3 {
                let left = quadcart_planner::polynomial::evaluate(
                    trajectory.segment_coefficients(i - 1, a),
                    previous,
                    order,
                );
                assert!(
                    (left - right[a]).abs() < 1e-9 * right[a].abs().max(1.0),
                    "knot {i} order {order}"
                );
            }
        }
    }
    assert!(
        trajectory
            .evaluate(trajectory.duration(), 1)
            .unwrap()
            .amax()
            < 1e-12
    );
}

#[test]
fn sampled_mode_satisfies_every_sample() {
    for (seed, width, nc) in [(11, 0.1, 10), (12, 0.02, 3), (13, 0.3, 7)] {
        let request = with_corridor(unit_steps(8, seed), width, CorridorMode::Sampled, nc);
        let trajectory = plan(&request).unwrap();
        let excess = worst_sample_excess(&trajectory, &[width; 8], nc);
        assert!(excess < 1e-6, "seed {seed}: a sample is {excess} m outside");
    }
}

#[test]
fn guaranteed_mode_stays_inside_on_a_dense_grid() {
    for (seed, width) in [(21, 0.1), (22, 0.01), (23, 0.5)] {
        let request = with_corridor(unit_steps(8, seed), width, CorridorMode::Guaranteed, 10);
        let trajectory = plan(&request).unwrap();
        let violation = trajectory.max_corridor_violation(1000);
        assert!(violation < 1e-6, "seed {seed}: {violation} m outside");
    }
}

#[test]
fn guaranteed_mode_holds_where_sampled_mode_leaves_between_samples() {
    // The reference case: active at its 5 samples and 8 mm outside between them.
    let case = reference_case("wp5_corridor_delta1_nc5");
    let sampled = with_corridor(request_from(&case), 1.0, CorridorMode::Sampled, 5);
    let sampled_violation = plan(&sampled).unwrap().max_corridor_violation(1000);
    assert!(
        sampled_violation > 5e-3,
        "sampled violation {sampled_violation}"
    );
    let mut guaranteed = sampled.clone();
    guaranteed.corridor_mode = CorridorMode::Guaranteed;
    let trajectory = plan(&guaranteed).unwrap();
    assert!(trajectory.max_corridor_violation(1000) < 1e-6);
    // The certificate is conservative: it costs more than the samples.
    assert!(trajectory.cost() > plan(&sampled).unwrap().cost());
}

#[test]
fn corridor_cost_is_at_least_the_unconstrained_cost() {
    for seed in 31..35 {
        let free = unit_steps(10, seed);
        let unconstrained = plan_with(&free, Method::Qp).unwrap().cost();
        for mode in [CorridorMode::Sampled, CorridorMode::Guaranteed] {
            let narrow = plan(&with_corridor(free.clone(), 0.05, mode, 10))
                .unwrap()
                .cost();
            let wide = plan(&with_corridor(free.clone(), 100.0, mode, 10))
                .unwrap()
                .cost();
            assert!(
                narrow >= unconstrained * (1.0 - 1e-9),
                "{narrow} < {unconstrained}"
            );
            assert!(narrow >= wide * (1.0 - 1e-9));
            // A corridor wider than anything the plan reaches changes nothing.
            assert!(
                ((wide - unconstrained) / unconstrained).abs() < 1e-7,
                "{wide} vs {unconstrained}"
            );
        }
    }
}

fn pointing_out_of_the_corridor(mode: CorridorMode) -> PlanRequest {
    // Along x, ending with 2 m/s along y: the end velocity leaves a 1 mm corridor.
    let waypoints = vec![
        Vector3::zeros(),
        Vector3::new(1.0, 0.5, 0.0),
        Vector3::new(2.0, 0.5, 0.0),
    ];
    let mut request = PlanRequest::new(waypoints, vec![1.0, 1.0]);
    request.end.rows[0] = [Some(0.0), Some(2.0), Some(0.0)];
    request.corridor = Some(vec![f64::INFINITY, 1e-3]);
    request.corridor_mode = mode;
    request.corridor_samples = 10;
    request
}

#[test]
fn an_infeasible_corridor_is_an_error_naming_it() {
    for mode in [CorridorMode::Sampled, CorridorMode::Guaranteed] {
        let request = pointing_out_of_the_corridor(mode);
        // Sampled: n_c = 10 points; guaranteed: the n − 1 = 6 interior control points.
        let points = if mode == CorridorMode::Sampled { 10 } else { 6 };
        match plan(&request) {
            Err(error @ PlanError::Infeasible { .. }) => {
                assert_eq!(
                    error,
                    PlanError::Infeasible {
                        segments: vec![1],
                        mode,
                        points
                    }
                );
                let message = error.to_string();
                assert!(message.contains("corridor"), "{message}");
                assert!(message.contains("segments 1"), "{message}");
                assert!(message.contains("end derivatives"), "{message}");
            }
            other => panic!("{mode:?}: expected Infeasible, got {other:?}"),
        }
        // The same corridor without the end velocity is feasible.
        let mut relaxed = request.clone();
        relaxed.end = EndConditions::rest(4);
        assert!(plan(&relaxed).is_ok());
    }
    let message = plan(&pointing_out_of_the_corridor(CorridorMode::Sampled))
        .unwrap_err()
        .to_string();
    assert!(
        message.starts_with("infeasible: corridor constraints (sampled, n_c = 10"),
        "{message}"
    );
}

#[test]
fn a_corridor_planner_reusing_its_solver_gives_what_a_fresh_one_gives() {
    let mut planner = CorridorPlanner::new();
    for mode in [CorridorMode::Sampled, CorridorMode::Guaranteed] {
        let request = with_corridor(unit_steps(6, 7), 0.05, mode, 8);
        // Same structure, other durations (as when replanning), then another structure.
        for durations in [
            vec![1.0; 6],
            vec![0.8, 1.3, 1.0, 0.6, 1.1, 1.0],
            vec![1.0; 6],
        ] {
            let kept = planner.plan(&request, &durations, None).unwrap();
            assert_eq!(
                kept,
                corridor::solve(&request, &durations).unwrap(),
                "{mode:?}"
            );
        }
    }
}

#[test]
fn mixed_corridors_constrain_only_their_segments() {
    let free = unit_steps(6, 41);
    let mut mixed = free.clone();
    let widths = vec![
        f64::INFINITY,
        0.02,
        f64::INFINITY,
        f64::INFINITY,
        0.02,
        0.02,
    ];
    mixed.corridor = Some(widths.clone());
    let trajectory = plan(&mixed).unwrap();
    assert!(worst_sample_excess(&trajectory, &widths, 10) < 1e-6);
    let unconstrained = plan_with(&free, Method::Qp).unwrap();
    let everywhere = plan(&with_corridor(free, 0.02, CorridorMode::Sampled, 10)).unwrap();
    assert!(unconstrained.cost() <= trajectory.cost() && trajectory.cost() <= everywhere.cost());
    // An unconstrained segment of the mixed plan does leave the 2 cm corridor somewhere.
    let loose = (0..=100)
        .map(|j| {
            let t = trajectory.start_times()[2] + j as f64 / 100.0;
            offset(&trajectory, 2, &trajectory.evaluate(t, 0).unwrap())
        })
        .fold(0.0, f64::max);
    assert!(loose > 0.02, "segment 2 reaches only {loose}");
}

#[test]
fn free_end_derivatives_with_corridors() {
    for mode in [CorridorMode::Sampled, CorridorMode::Guaranteed] {
        let fixed = with_corridor(unit_steps(5, 51), 0.05, mode, 10);
        let mut free = fixed.clone();
        free.start = EndConditions::free(4);
        free.end = EndConditions::free(4);
        free.end.rows[0][2] = Some(0.0);
        let at_rest = plan(&fixed).unwrap();
        let loose = plan(&free).unwrap();
        assert!(loose.cost() <= at_rest.cost() * (1.0 + 1e-9));
        assert!(
            loose.evaluate(0.0, 1).unwrap().norm() > 1e-3,
            "the free start should move"
        );
        assert!(loose.evaluate(loose.duration(), 1).unwrap()[2].abs() < 1e-12);
        match mode {
            CorridorMode::Sampled => assert!(worst_sample_excess(&loose, &[0.05; 5], 10) < 1e-6),
            CorridorMode::Guaranteed => assert!(loose.max_corridor_violation(1000) < 1e-6),
        }
    }
}

#[test]
fn the_solution_does_not_depend_on_units() {
    let base = with_corridor(unit_steps(5, 61), 0.05, CorridorMode::Sampled, 10);
    let reference = plan(&base).unwrap();
    for (time, length) in [(0.01, 1.0), (100.0, 1.0), (1.0, 1e3), (0.01, 1e-3)] {
        let mut scaled = base.clone();
        scaled.waypoints = base
            .waypoints
            .iter()
            .map(|w| w * length + Vector3::new(5.0, -3.0, 2.0) * length)
            .collect();
        scaled.durations = Some(vec![time; 5]);
        scaled.corridor = Some(vec![0.05 * length; 5]);
        let trajectory = plan(&scaled).unwrap();
        let normalised = trajectory.cost() * time.powi(7) / (length * length);
        assert!(
            ((normalised - reference.cost()) / reference.cost()).abs() < 1e-6,
            "time ×{time}, length ×{length}: {normalised} vs {}",
            reference.cost()
        );
        for j in 0..=50 {
            let t = reference.duration() * j as f64 / 50.0;
            let p =
                trajectory.evaluate(t * time, 0).unwrap() / length - Vector3::new(5.0, -3.0, 2.0);
            assert!((p - reference.evaluate(t, 0).unwrap()).amax() < 1e-6);
        }
    }
}

#[test]
fn problem_size_and_sparsity_are_linear_in_the_segments() {
    for m in [19, 99] {
        let request = with_corridor(unit_steps(m, 71), 0.1, CorridorMode::Sampled, 10);
        for formulation in [Formulation::Direct, Formulation::Lifted] {
            let qp = CorridorQp::build_with(&request, &vec![1.0; m], formulation).unwrap();
            // 9 free derivatives per interior knot, 2 · 3 · n_c bounds per segment (erratum 11),
            // 2 · 2 · n_c where the bounds of two offset components imply the third's
            // (`|u_a| ≥ Σ_{b≠a} |u_b|`: the corridor's cross-section is a parallelogram).
            assert_eq!(qp.trajectory_unknowns(), (m - 1) * 9);
            let bounds: usize = request
                .waypoints
                .windows(2)
                .map(|w| {
                    let u = (w[1] - w[0]).normalize().abs();
                    if 2.0 * u.max() >= u.sum() { 40 } else { 60 }
                })
                .sum();
            assert_eq!(qp.inequalities(), bounds);
            assert!(bounds < m * 60);
            let (p, a) = qp.nonzeros();
            // Each Hessian column: its own knot (the same component, orders up to its
            // own, or also the other non-orthogonal one of a skew frame) and the
            // previous knot (one component, or all three when the two knots' unknowns
            // are in different frames).
            let per_column = if formulation == Formulation::Direct {
                6
            } else {
                12
            };
            assert!(
                p <= qp.trajectory_unknowns() * per_column,
                "P has {p} nonzeros"
            );
            match formulation {
                Formulation::Direct => {
                    assert_eq!(qp.equalities(), 0);
                    assert!(a <= m * 60 * 18, "A has {a} nonzeros");
                }
                Formulation::Lifted => {
                    // Two offset coordinates per sample, defined by one row each.
                    assert_eq!(qp.variables(), qp.trajectory_unknowns() + m * 20);
                    assert_eq!(qp.equalities(), m * 20);
                    assert!(a <= m * 20 * 19 + m * 60 * 2, "A has {a} nonzeros");
                }
            }
        }
    }
}

#[test]
fn the_objective_normalisation_finds_the_unconstrained_optimum() {
    // CorridorQp factors P once (banded Cholesky) to normalise the objective; that
    // must be the unconstrained optimum of the banded solver (`const − qᵀP⁻¹q` cancels,
    // hence the looser tolerance; a normalisation needs no more).
    for (seed, m) in [(101, 3), (102, 19), (103, 60)] {
        let mut request = with_corridor(unit_steps(m, seed), 0.05, CorridorMode::Sampled, 10);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let durations: Vec<f64> = (0..m).map(|_| rng.random_range(0.3..3.0)).collect();
        request.durations = Some(durations.clone());
        request.start = EndConditions::free(4);
        let qp = CorridorQp::build(&request, &durations).unwrap();
        let mut free = request.clone();
        free.corridor = None;
        let banded = plan(&free).unwrap().cost();
        assert!(
            ((qp.unconstrained_cost() - banded) / banded).abs() < 1e-7,
            "{} vs {banded}",
            qp.unconstrained_cost()
        );
    }
}

#[test]
fn both_formulations_give_the_same_plan() {
    for mode in [CorridorMode::Sampled, CorridorMode::Guaranteed] {
        let mut request = with_corridor(unit_steps(7, 81), 0.03, mode, 6);
        request.corridor.as_mut().unwrap()[3] = f64::INFINITY;
        request.end = EndConditions::free(4);
        let durations = vec![0.7, 1.0, 1.3, 0.5, 2.0, 1.0, 0.8];
        let direct = CorridorQp::build_with(&request, &durations, Formulation::Direct)
            .unwrap()
            .solve()
            .unwrap();
        let lifted = CorridorQp::build_with(&request, &durations, Formulation::Lifted)
            .unwrap()
            .solve()
            .unwrap();
        assert!(((direct.cost() - lifted.cost()) / direct.cost()).abs() < 1e-7);
        for j in 0..=100 {
            let t = direct.duration() * j as f64 / 100.0;
            assert!(
                (direct.evaluate(t, 0).unwrap() - lifted.evaluate(t, 0).unwrap()).amax() < 1e-6
            );
        }
    }
}

#[test]
fn other_degrees_and_derivatives_with_bubbles() {
    for (degree, derivative) in [(9, 4), (5, 3), (8, 3), (11, 5)] {
        let mut free = unit_steps(5, 91);
        free.degree = degree;
        free.derivative = derivative;
        free.start = EndConditions::rest(derivative);
        free.end = EndConditions::rest(derivative);
        let banded = plan(&free).unwrap();
        let qp = plan_with(&free, Method::Qp).unwrap();
        assert!(
            ((qp.cost() - banded.cost()) / banded.cost()).abs() < 1e-8,
            "n = {degree}, k = {derivative}: {} vs {}",
            qp.cost(),
            banded.cost()
        );
        for mode in [CorridorMode::Sampled, CorridorMode::Guaranteed] {
            let request = with_corridor(free.clone(), 0.05, mode, 8);
            let trajectory = plan(&request).unwrap();
            assert!(trajectory.cost() >= banded.cost() * (1.0 - 1e-9));
            match mode {
                CorridorMode::Sampled => {
                    assert!(worst_sample_excess(&trajectory, &[0.05; 5], 8) < 1e-6)
                }
                CorridorMode::Guaranteed => assert!(trajectory.max_corridor_violation(1000) < 1e-6),
            }
        }
    }
}

#[test]
fn extreme_duration_ratios_plan_within_the_corridor() {
    // Rest to rest: stopping at every waypoint along the segment lines is feasible
    // for any durations, so the plan must succeed and keep the corridor.
    let mut request = with_corridor(unit_steps(4, 95), 0.05, CorridorMode::Sampled, 10);
    request.durations = Some(vec![1e-3, 1.0, 1e3, 0.5]);
    let trajectory = plan(&request).unwrap();
    assert!(worst_sample_excess(&trajectory, &[0.05; 4], 10) < 1e-6);
}

fn arbitrary_request() -> impl Strategy<Value = PlanRequest> {
    (
        2usize..6,
        any::<u64>(),
        prop::collection::vec(0.2f64..3.0, 6),
        prop::collection::vec(prop_oneof![Just(f64::INFINITY), 1e-3f64..1.0], 6),
        any::<bool>(),
        1usize..12,
        0u8..4,
    )
        .prop_map(|(m, seed, durations, widths, guaranteed, nc, ends)| {
            let mut request = unit_steps(m, seed);
            request.durations = Some(durations[..m].to_vec());
            request.corridor = Some(widths[..m].to_vec());
            request.corridor_mode = if guaranteed {
                CorridorMode::Guaranteed
            } else {
                CorridorMode::Sampled
            };
            request.corridor_samples = nc;
            if ends & 1 == 1 {
                request.start = EndConditions::free(4);
            }
            if ends & 2 == 2 {
                request.end.rows[0] = [Some(1.0), Some(-0.5), None];
            }
            request
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn random_corridor_problems_plan_within_their_corridors(request in arbitrary_request()) {
        // Stopping at every waypoint along the segment lines keeps every corridor, so
        // with the end at rest (and the start at rest or free) a plan must exist. Only a
        // fixed end velocity on a constrained last segment can make the corridors
        // infeasible.
        let m = request.segment_count();
        let widths = request.corridor.clone().unwrap();
        let may_be_infeasible = request.end.get(1, 0).is_some_and(|v| v != 0.0) && widths[m - 1].is_finite();
        match plan_with(&request, Method::Qp) {
            Ok(trajectory) => {
                match request.corridor_mode {
                    CorridorMode::Sampled => {
                        let excess = worst_sample_excess(&trajectory, &widths, request.corridor_samples);
                        prop_assert!(excess < 1e-6, "a sample is {} m outside", excess);
                    }
                    CorridorMode::Guaranteed => {
                        prop_assert!(trajectory.max_corridor_violation(200) < 1e-6);
                    }
                }
                prop_assert!(trajectory.cost().is_finite() && trajectory.cost() >= 0.0);
            }
            Err(PlanError::Infeasible { segments, mode, .. }) if may_be_infeasible => {
                prop_assert!(segments.contains(&(m - 1)) && mode == request.corridor_mode);
            }
            Err(other) => prop_assert!(false, "unexpected error {other}"),
        }
    }
}

/// `m` segments zig-zagging across the x axis: each turn is sharp, so a narrow
/// corridor is active at many samples.
fn zig_zag(m: usize) -> PlanRequest {
    let waypoints = (0..=m)
        .map(|i| {
            Vector3::new(
                i as f64 * 0.4,
                if i % 2 == 0 { 0.0 } else { 0.6 },
                0.1 * i as f64,
            )
        })
        .collect();
    PlanRequest::new(waypoints, vec![1.0; m])
}

#[test]
fn the_active_set_presolve_gives_the_optimum_with_every_row() {
    let all_rows = QpSettings {
        active_set: false,
        ..QpSettings::default()
    };
    let variants = [
        QpSettings::default(),
        // Rounds of accurate solves only, with rows added only once violated.
        QpSettings {
            active_set_margin: 0.0,
            active_set_rough_gap: None,
            ..QpSettings::default()
        },
        QpSettings {
            active_set_margin: 0.5,
            ..QpSettings::default()
        },
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    let mut cases = Vec::new();
    for (seed, width) in [(1, 0.02), (2, 0.05), (3, 0.1), (4, 0.3), (5, 10.0)] {
        for mode in [CorridorMode::Sampled, CorridorMode::Guaranteed] {
            let m = rng.random_range(3..12);
            cases.push(with_corridor(unit_steps(m, seed), width, mode, 10));
        }
    }
    for width in [0.01, 0.05, 0.2] {
        cases.push(with_corridor(zig_zag(9), width, CorridorMode::Sampled, 10));
    }
    let (mut none_active, mut rounds, mut every_row) = (0, 0, 0);
    for request in &cases {
        let m = request.segment_count();
        let widths = request.corridor.clone().unwrap();
        let durations: Vec<f64> = (0..m).map(|_| rng.random_range(0.5..2.0)).collect();
        let qp = CorridorQp::build(request, &durations).unwrap();
        let (reference, _) = qp.solve_with(&all_rows).unwrap();
        for settings in &variants {
            let (trajectory, stats) = qp.solve_with(settings).unwrap();
            let what = format!(
                "{:?}, width {}, {m} segments, margin {}: {stats:?}",
                request.corridor_mode, widths[0], settings.active_set_margin
            );
            assert!(
                ((trajectory.cost() - reference.cost()) / reference.cost()).abs() < 1e-7,
                "{what}: cost {} vs {}",
                trajectory.cost(),
                reference.cost()
            );
            for j in 0..=200 {
                let t = reference.duration() * j as f64 / 200.0;
                let error =
                    (trajectory.evaluate(t, 0).unwrap() - reference.evaluate(t, 0).unwrap()).amax();
                assert!(error < 5e-5, "{what}: {error} m apart at t = {t}");
            }
            match request.corridor_mode {
                CorridorMode::Sampled => {
                    let excess = worst_sample_excess(&trajectory, &widths, 10);
                    assert!(excess < 1e-6, "{what}: a sample is {excess} m outside");
                }
                CorridorMode::Guaranteed => {
                    assert!(trajectory.max_corridor_violation(200) < 1e-6, "{what}");
                }
            }
            if stats.solves == 0 {
                // The unconstrained optimum keeps every row: it is the answer.
                let unconstrained = qp.unconstrained_cost();
                assert!(
                    ((trajectory.cost() - unconstrained) / unconstrained).abs() < 1e-9,
                    "{what}"
                );
                none_active += 1;
            } else if stats.rows == qp.inequalities() {
                every_row += 1;
            } else {
                assert!(stats.rows > 0 && stats.rows < qp.inequalities(), "{what}");
                rounds += usize::from(stats.solves >= 2);
            }
        }
    }
    // The 10 m corridors constrain nothing; the narrowest are active nearly
    // everywhere (solved with every row); the others take rounds.
    assert!(none_active >= 2 * variants.len(), "{none_active}");
    assert!(every_row >= 3 && rounds >= 10, "{every_row}, {rounds}");
}
