//! The analytic Jacobians `F` and `H` against central finite differences.

use nalgebra::{SMatrix, Vector3, Vector4};
use quadcart_core::Vehicle;
use quadcart_estimator::model::{CartCorrection, Model};
use quadcart_estimator::parameters::{index, to_coordinates};
use quadcart_estimator::{
    CartKinematics, EkfConfig, LeverArm, MotorModel, Parameters, STATE_DIM, StateVector,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::sim::tilted_vehicle;

const STEP: f64 = 1e-5;
const RELATIVE: f64 = 1e-6;

fn random_state(
    rng: &mut ChaCha8Rng,
    model: &Model,
    truth: &Parameters,
    motor: MotorModel,
) -> StateVector {
    let mut x = StateVector::zeros();
    for k in 0..3 {
        x[index::OMEGA + k] = rng.random_range(-3.0..3.0);
    }
    for i in 0..4 {
        x[index::MOTOR + i] = match motor {
            MotorModel::Exact => rng.random_range(0.2..0.95),
            MotorModel::Squared => rng.random_range(0.05..0.9),
        };
    }
    let theta = to_coordinates(truth, model.arm_length()).unwrap();
    for (k, t) in theta.iter().enumerate() {
        x[index::PARAMETERS + k] = t + rng.random_range(-0.7..0.7);
    }
    x[index::OFFSET_X] = rng.random_range(-1.5..1.5);
    x[index::OFFSET_Y] = rng.random_range(-1.5..1.5);
    x
}

/// Checks `analytic` against the central difference of `f` entry by entry:
/// `|a − fd| ≤ 1e-6 max(|a|, |fd|) + 1e-6 · 1e-2 · (largest entry of the row)`.
fn compare<const R: usize>(
    what: &str,
    analytic: &SMatrix<f64, R, STATE_DIM>,
    x: &StateVector,
    f: impl Fn(&StateVector) -> SMatrix<f64, R, 1>,
) {
    for j in 0..STATE_DIM {
        let mut plus = *x;
        let mut minus = *x;
        plus[j] += STEP;
        minus[j] -= STEP;
        let fd = (f(&plus) - f(&minus)) / (2.0 * STEP);
        for i in 0..R {
            let a = analytic[(i, j)];
            let scale = analytic.row(i).abs().max().max(1.0);
            let tol = RELATIVE * a.abs().max(fd[i].abs()) + 1e-8 * scale;
            assert!(
                (a - fd[i]).abs() <= tol,
                "{what}: entry ({i}, {j}) analytic {a:e} vs finite difference {:e}",
                fd[i]
            );
        }
    }
}

fn check_model(vehicle: &Vehicle, motor: MotorModel, cart_aware: bool, imu: LeverArm) {
    for gyroscopic in [false, true] {
        let config = EkfConfig {
            motor_model: motor,
            cart_aware,
            imu_position: Vector3::new(0.01, -0.02, 0.03),
            lever_arm: imu,
            gyroscopic,
            ..EkfConfig::default()
        };
        check_config(vehicle, &config);
    }
}

fn check_config(vehicle: &Vehicle, config: &EkfConfig) {
    let (motor, cart_aware, imu) = (config.motor_model, config.cart_aware, config.lever_arm);
    let model = Model::new(vehicle, config);
    let truth = Parameters::from_vehicle(vehicle, 0.0);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for trial in 0..25 {
        let x = random_state(&mut rng, &model, &truth, motor);
        let u_in = Vector4::from_fn(|_, _| rng.random_range(0.05..0.95));
        let dt = if trial % 2 == 0 { 1.0 / 222.0 } else { 0.03 };
        // The cart moving: its momentum terms enter both F and H.
        let cart = CartKinematics {
            angle: rng.random_range(-3.0..3.0),
            rate: rng.random_range(-3.0..3.0),
            acceleration: rng.random_range(-5.0..5.0),
        };
        let corr: CartCorrection = model.correction(&cart);
        assert_eq!(corr.moving(), model.cart_aware());
        let what = format!(
            "F, {motor:?}, cart_aware {cart_aware}, gyroscopic {}, tilted {}, trial {trial}",
            model.gyroscopic(),
            model.tilted()
        );
        let (_, jac) = model.transition(&x, &u_in, dt, &corr);
        compare(&what, &jac.dense(), &x, |y| {
            model.transition(y, &u_in, dt, &corr).0
        });
        let what = format!(
            "H, {motor:?}, cart_aware {cart_aware}, gyroscopic {}, imu {imu:?}, tilted {}, trial {trial}",
            model.gyroscopic(),
            model.tilted()
        );
        let h = model.measurement(&x, &corr).dense();
        compare(&what, &h, &x, |y| model.measurement(y, &corr).predicted);
        if !model.tilted() && !model.gyroscopic() && !cart_aware {
            // Nothing else carries max_thrust_over_izz with rotors along e_z.
            assert!(
                jac.dense()
                    .column(index::LN_THRUST_OVER_IZZ)
                    .iter()
                    .enumerate()
                    .all(|(i, v)| { (i == index::LN_THRUST_OVER_IZZ && *v == 1.0) || *v == 0.0 })
            );
            assert_eq!(h.column(index::LN_THRUST_OVER_IZZ).norm(), 0.0);
        }
    }
}

#[test]
fn jacobians_match_central_differences_untilted_both_motor_models_cart_aware_on_and_off() {
    let vehicle = Vehicle::prometheus();
    for motor in [MotorModel::Exact, MotorModel::Squared] {
        for cart_aware in [false, true] {
            for imu in [LeverArm::None, LeverArm::Centripetal, LeverArm::Full] {
                check_model(&vehicle, motor, cart_aware, imu);
            }
        }
    }
}

#[test]
fn jacobians_match_central_differences_with_tilted_rotors() {
    let vehicle = tilted_vehicle(0.15);
    let model = Model::new(&vehicle, &EkfConfig::default());
    assert!(model.tilted());
    for motor in [MotorModel::Exact, MotorModel::Squared] {
        for imu in [LeverArm::None, LeverArm::Full] {
            check_model(&vehicle, motor, true, imu);
            check_model(&vehicle, motor, false, imu);
        }
    }
}

#[test]
fn the_tau_columns_are_not_zero() {
    // Erratum 6: the printed A_est has no τ column in the motor rows.
    let vehicle = Vehicle::prometheus();
    let model = Model::new(&vehicle, &EkfConfig::default());
    let truth = Parameters::from_vehicle(&vehicle, 0.0);
    let mut x = StateVector::zeros();
    for (k, t) in to_coordinates(&truth, model.arm_length())
        .unwrap()
        .iter()
        .enumerate()
    {
        x[index::PARAMETERS + k] = *t;
    }
    for i in 0..4 {
        x[index::MOTOR + i] = 0.5;
    }
    let u_in = Vector4::new(0.8, 0.6, 0.8, 0.6);
    let (_, jac) = model.transition(
        &x,
        &u_in,
        1.0 / 222.0,
        &model.correction(&CartKinematics::default()),
    );
    let f = jac.dense();
    for i in 0..4 {
        assert!(f[(index::MOTOR + i, index::LN_TIME_CONSTANT)].abs() > 1e-3);
    }
    assert!(f.fixed_view::<3, 1>(0, index::LN_TIME_CONSTANT).norm() > 1e-3);
}
