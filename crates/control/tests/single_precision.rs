//! The controller in `f32` (a flight controller's single-precision FPU)
//! against `f64`: the allocation meets feasible wrenches to `f32` rounding and
//! keeps its priorities, the attitude error and the hover equilibrium agree
//! with `f64`, and an `f32` controller flies the figure-eight as the `f64` one
//! does. The default mission is in `quadcart-sim`'s `f32_controller` test.

use nalgebra::{Vector3, Vector4};
use quadcart_control::attitude::attitude_error;
use quadcart_control::{Allocator, AttitudeSetpoint, Controller, ControllerConfig, Observation};
use quadcart_core::cart::CartKinematics;
use quadcart_core::dynamics::{Dynamics, State};
use quadcart_core::flatness::FlatOutput;
use quadcart_core::{GRAVITY, Quaternion, Real, Vehicle};

use crate::allocation::{Rng, tilted};
use crate::sim::{DT, cart_running, controller, figure_eight, track};

/// `v` rounded to `f32`.
fn single(v: &Vector4<f64>) -> Vector4<f32> {
    v.map(f32::lit)
}

/// `v` widened to `f64`.
fn double<const N: usize>(v: &nalgebra::SVector<f32, N>) -> nalgebra::SVector<f64, N> {
    v.map(Real::to_f64)
}

#[test]
fn f32_allocation_meets_feasible_wrenches_to_rounding() {
    let mut rng = Rng::new(17);
    for (vehicle, angle) in [
        (Vehicle::prometheus(), 0.0),
        (Vehicle::prometheus(), 2.5),
        (tilted(10f64.to_radians()), 0.7),
    ] {
        let exact = Allocator::new(&vehicle, angle).unwrap();
        let allocator = Allocator::new(&vehicle.cast::<f32>(), f32::lit(angle)).unwrap();
        let max = *exact.max_thrust();
        for _ in 0..2000 {
            // Thrusts inside the box, away from its faces by more than rounding.
            let t = Vector4::from_fn(|i, _| rng.uniform(0.01, 0.99) * max[i]);
            let w = exact.effectiveness() * t;
            let a = allocator.allocate(&single(&w)).unwrap();
            assert!(!a.saturated && a.torque_scale == 1.0 && a.yaw_scale == 1.0);
            // B T = W to the f32 rounding of a wrench of some 20 N.
            let wrench = double(&a.wrench);
            assert!((wrench - w).norm() < 2e-5, "{wrench:?} {w:?}");
            assert!(
                (double(&a.thrusts) - t).norm() < 2e-5,
                "{:?} {t:?}",
                a.thrusts
            );
        }
    }
}

#[test]
fn f32_allocation_gives_up_yaw_first() {
    let vehicle = Vehicle::prometheus();
    let allocator = Allocator::new(&vehicle.cast::<f32>(), 0.3_f32).unwrap();
    let weight = vehicle.total_mass() * GRAVITY;
    let w = Vector4::new(weight, 0.1, -0.2, 5.0);
    let a = allocator.allocate(&single(&w)).unwrap();
    assert!(a.saturated && a.torque_scale == 1.0 && a.yaw_scale < 1.0);
    let kept = double(&a.wrench).fixed_rows::<3>(0) - w.fixed_rows::<3>(0);
    assert!(kept.norm() < 1e-5, "{kept:?}");
    let reference = Allocator::new(&vehicle, 0.3).unwrap().allocate(&w).unwrap();
    assert!((a.yaw_scale.to_f64() - reference.yaw_scale).abs() < 1e-5);
}

#[test]
fn f32_attitude_error_is_the_f64_one() {
    let mut rng = Rng::new(3);
    let mut worst = 0.0_f64;
    for _ in 0..5000 {
        let euler = |rng: &mut Rng| {
            Quaternion::from_euler_zyx(
                rng.uniform(-3.1, 3.1),
                rng.uniform(-1.5, 1.5),
                rng.uniform(-3.1, 3.1),
            )
        };
        let (q, q_d) = (euler(&mut rng), euler(&mut rng));
        let e = attitude_error(&q, &q_d);
        if e.xy().norm() > 3.1 {
            // Within 0.04 rad of 180° of tilt the axis is ill-defined.
            continue;
        }
        let e32 = attitude_error(&q.cast::<f32>(), &q_d.cast::<f32>());
        worst = worst.max((double(&e32) - e).norm());
    }
    eprintln!("f32 attitude error: worst difference from f64 {worst:.2e} rad");
    assert!(worst < 1e-5, "{worst}");
}

#[test]
fn f32_upside_down_is_all_tilt_as_in_f64() {
    // Turned over by 180° about a horizontal body axis from a general
    // attitude: the error quaternion's w and z are what f32 rounding leaves
    // of a cancellation (1e-8, not 1e-17), so the threshold of "exactly
    // inverted" must sit above it, else the yaw part is the angle of noise.
    for (roll, pitch, yaw, axis) in [
        (0.3, -0.4, 1.2, 0.5),
        (1.0, 0.2, -2.0, 2.0),
        (-0.7, 0.9, 0.1, -1.0),
    ] {
        let q_d = Quaternion::from_euler_zyx(roll, pitch, yaw);
        let n = Vector3::new(f64::cos(axis), f64::sin(axis), 0.0);
        let q = q_d.multiply(&Quaternion::from_axis_angle(&n, core::f64::consts::PI).unwrap());
        let e = attitude_error(&q, &q_d);
        let e32 = attitude_error(&q.cast::<f32>(), &q_d.cast::<f32>());
        assert!((e.xy().norm() - core::f64::consts::PI).abs() < 1e-9 && e.z == 0.0);
        assert!((double(&e32) - e).norm() < 1e-5, "{e32:?} {e:?}");
    }
}

#[test]
fn the_f32_hover_command_is_the_f64_one() {
    let vehicle = Vehicle::prometheus();
    let dynamics = Dynamics::new(vehicle);
    let weight = vehicle.total_mass() * GRAVITY;
    let mut c64 = Controller::new(&vehicle, ControllerConfig::default()).unwrap();
    let mut c32 = Controller::new(&vehicle.cast::<f32>(), ControllerConfig::default()).unwrap();
    for k in 0..12 {
        let angle = -core::f64::consts::PI + f64::from(k) * core::f64::consts::PI / 6.0 + 0.1;
        let mut state = State::hover(&dynamics, angle).unwrap();
        state.position = Vector3::new(1.0, -2.0, 3.0);
        let obs = Observation::from(&state);
        let hover = FlatOutput::hover(dynamics.centre_of_mass_world(&state), 0.0);
        let cart = CartKinematics {
            angle,
            ..CartKinematics::default()
        };
        let expected = dynamics.hover_command(angle).unwrap();
        // Twice: the second step has the lag lead's memory.
        for _ in 0..2 {
            let a = c64.track(&obs, &hover, &cart, DT).unwrap();
            let b = c32
                .track(&obs.cast(), &hover.cast(), &cart.cast(), f32::lit(DT))
                .unwrap();
            assert!((a.u_in - expected).norm() < 1e-9);
            let du = (double(&b.u_in) - a.u_in).norm();
            assert!(du < 1e-5, "{angle}: {du:e}");
            assert!((double(&b.wrench_desired) - a.wrench_desired).norm() < 1e-5 * weight);
            assert!(!b.saturated);

            let level = AttitudeSetpoint::level(0.0_f32, f32::lit(weight));
            let b = c32
                .attitude(&obs.cast(), &level, &cart.cast(), f32::lit(DT))
                .unwrap();
            assert!((double(&b.u_in) - expected).norm() < 1e-5);
        }
        c64.reset();
        c32.reset();
    }
}

#[test]
fn an_f32_controller_flies_the_figure_eight_as_the_f64_one() {
    let truth = Vehicle::prometheus();
    let mut c64 = controller(&truth, |_| {});
    let reference = track(&truth, &mut c64, figure_eight, cart_running(), 14.0);
    let mut c32 = Controller::new(&truth.cast::<f32>(), ControllerConfig::default()).unwrap();
    let single =
        crate::sim::track_with(&truth, figure_eight, cart_running(), 14.0, |obs, r, kin| {
            c32.track(&obs.cast(), &r.cast(), &kin.cast(), f32::lit(DT))
                .map(|c| c.cast())
        });
    eprintln!(
        "figure-eight: f64 RMSE {:.3e} m, f32 RMSE {:.3e} m, max {:.3e} / {:.3e} m",
        reference.rmse, single.rmse, reference.max, single.max
    );
    assert!(
        (single.rmse - reference.rmse).abs() < 1e-5,
        "{single:?} {reference:?}"
    );
    assert!(
        (single.max - reference.max).abs() < 1e-5,
        "{single:?} {reference:?}"
    );
}
