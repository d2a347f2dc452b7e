//! Bad gains, time steps, observations, references and setpoints are typed
//! errors that name the field; an error leaves the controller as it was; no
//! finite input, however extreme, gives a panic, a NaN or a command outside
//! `[0, 1]`.

use nalgebra::{Vector3, Vector4};
use quadcart_control::{
    AttitudeSetpoint, ControlError, Controller, ControllerConfig, Gains, Observation, RateSetpoint,
    SecondOrder,
};
use quadcart_core::cart::CartKinematics;
use quadcart_core::dynamics::{Dynamics, State};
use quadcart_core::flatness::FlatOutput;
use quadcart_core::{Quaternion, Vehicle};

use crate::allocation::Rng;

fn rejected(edit: impl FnOnce(&mut ControllerConfig)) -> String {
    let mut config = ControllerConfig::default();
    edit(&mut config);
    let err = Controller::new(&Vehicle::prometheus(), config).unwrap_err();
    assert_eq!(config.validate(), Err(err));
    err.to_string()
}

#[test]
fn bad_gains_name_the_field_and_value() {
    let nan = f64::NAN;
    let cases: Vec<(String, &str)> = vec![
        (
            rejected(|c| c.gains.position.damping = -1.0),
            "`gains.position.damping`: must be positive, got -1",
        ),
        (
            rejected(|c| c.gains.position.natural_frequency = nan),
            "`gains.position.natural_frequency`: must be finite",
        ),
        (
            rejected(|c| c.gains.position.natural_frequency = 1e-300),
            "`gains.position.natural_frequency`: must be between 0.001 and 10000 (docs/limits.md), got 1e-300",
        ),
        (
            rejected(|c| c.gains.attitude.damping = 1e300),
            "`gains.attitude.damping`: must be between 0.001 and 1000 (docs/limits.md), got 1e300",
        ),
        (
            rejected(|c| c.gains.position.natural_frequency = 0.0),
            "`gains.position.natural_frequency`: must be positive, got 0",
        ),
        (
            rejected(|c| c.gains.attitude.damping = nan),
            "`gains.attitude.damping`: must be finite",
        ),
        (
            rejected(|c| c.gains.attitude.natural_frequency = -14.0),
            "`gains.attitude.natural_frequency`: must be positive, got -14",
        ),
        (
            rejected(|c| c.gains.yaw = SecondOrder::new(4.0, 0.0)),
            "`gains.yaw.damping`: must be positive, got 0",
        ),
        (
            rejected(|c| c.gains.yaw.natural_frequency = f64::INFINITY),
            "`gains.yaw.natural_frequency`: must be finite",
        ),
        (
            rejected(|c| c.gains.position_integral = -0.5),
            "`gains.position_integral`: must not be negative, got -0.5",
        ),
        (
            rejected(|c| c.gains.position_integral = 10.0),
            "`gains.position_integral`: must be less than 10, got 10",
        ),
        (
            rejected(|c| c.gains.integral_limit = nan),
            "`gains.integral_limit`: must be finite",
        ),
        (
            rejected(|c| c.gains.max_acceleration = 0.0),
            "`gains.max_acceleration`: must be positive, got 0",
        ),
        (
            rejected(|c| c.gains.max_tilt = -0.1),
            "`gains.max_tilt`: must be positive, got -0.1",
        ),
        (
            rejected(|c| c.gains.max_tilt = 1.6),
            "`gains.max_tilt`: must be less than 1.5708, got 1.6",
        ),
        (
            rejected(|c| c.gravity = 0.0),
            "`gravity`: must be positive, got 0",
        ),
        (rejected(|c| c.gravity = nan), "`gravity`: must be finite"),
    ];
    for (got, expected) in cases {
        assert_eq!(got, expected);
    }
    // The integral is allowed off, and the defaults are valid.
    let off = Gains {
        position_integral: 0.0,
        integral_limit: 0.0,
        ..Gains::default()
    };
    assert!(off.validate().is_ok() && Gains::default().validate().is_ok());
}

fn setup() -> (Controller, Observation, FlatOutput, CartKinematics) {
    let vehicle = Vehicle::prometheus();
    let dynamics = Dynamics::new(vehicle);
    let state = State::hover(&dynamics, 0.3).unwrap();
    let c = Controller::new(&vehicle, ControllerConfig::default()).unwrap();
    let reference = FlatOutput::hover(dynamics.centre_of_mass_world(&state) + Vector3::x(), 0.2);
    let cart = CartKinematics {
        angle: 0.3,
        rate: 1.0,
        acceleration: -0.5,
    };
    (c, Observation::from(&state), reference, cart)
}

/// A controller with memory (integral, lag lead) from ten steps, its inputs,
/// and setpoints for the attitude and rate loops.
struct Primed {
    c: Controller,
    before: Controller,
    obs: Observation,
    reference: FlatOutput,
    cart: CartKinematics,
    level: AttitudeSetpoint,
    still: RateSetpoint,
}

const DT: f64 = 1.0 / 222.0;

fn primed() -> Primed {
    let (mut c, obs, reference, cart) = setup();
    for _ in 0..10 {
        c.track(&obs, &reference, &cart, DT).unwrap();
    }
    Primed {
        before: c.clone(),
        c,
        obs,
        reference,
        cart,
        level: AttitudeSetpoint::level(0.0, 16.0),
        still: RateSetpoint {
            omega: Vector3::zeros(),
            thrust: 16.0,
        },
    }
}

impl Drop for Primed {
    /// Every test below ends here: no error changed the controller.
    fn drop(&mut self) {
        if !std::thread::panicking() {
            assert_eq!(self.c, self.before, "an error changed the controller");
        }
    }
}

#[test]
fn bad_time_steps_are_errors_that_change_nothing() {
    let mut p = primed();
    let (obs, reference, cart, level, still) = (p.obs, p.reference, p.cart, p.level, p.still);
    let c = &mut p.c;
    let nan = f64::NAN;
    for bad in [0.0, -0.01, nan, f64::INFINITY] {
        let expected = ControlError::InvalidTimeStep { dt: bad };
        assert_eq!(
            c.track(&obs, &reference, &cart, bad)
                .unwrap_err()
                .to_string(),
            expected.to_string()
        );
        assert!(matches!(
            c.attitude(&obs, &level, &cart, bad),
            Err(ControlError::InvalidTimeStep { .. })
        ));
        assert!(matches!(
            c.rate(&obs, &still, &cart, bad),
            Err(ControlError::InvalidTimeStep { .. })
        ));
    }
    assert_eq!(
        c.track(&obs, &reference, &cart, 0.0)
            .unwrap_err()
            .to_string(),
        "`dt`: must be finite and positive, got 0"
    );
}

#[test]
fn bad_observations_are_errors_of_every_loop_that_change_nothing() {
    let mut p = primed();
    let (obs, reference, cart, level, still) = (p.obs, p.reference, p.cart, p.level, p.still);
    let c = &mut p.c;
    let nan = f64::NAN;
    let observations = [
        (
            Observation {
                position: Vector3::new(0.0, nan, 0.0),
                ..obs
            },
            "`observation.position`: must be finite",
        ),
        (
            Observation {
                velocity: Vector3::new(f64::INFINITY, 0.0, 0.0),
                ..obs
            },
            "`observation.velocity`: must be finite",
        ),
        (
            Observation {
                attitude: Quaternion::new(nan, 0.0, 0.0, 0.0),
                ..obs
            },
            "`observation.attitude`: must be finite",
        ),
        (
            Observation {
                attitude: Quaternion::new(0.0, 0.0, 0.0, 0.0),
                ..obs
            },
            "`observation.attitude`: quaternion must not be zero",
        ),
        (
            Observation {
                omega: Vector3::new(0.0, 0.0, nan),
                ..obs
            },
            "`observation.omega`: must be finite",
        ),
    ];
    for (o, message) in observations {
        assert_eq!(
            c.track(&o, &reference, &cart, DT).unwrap_err().to_string(),
            message
        );
        assert_eq!(
            c.attitude(&o, &level, &cart, DT).unwrap_err().to_string(),
            message
        );
        assert_eq!(
            c.rate(&o, &still, &cart, DT).unwrap_err().to_string(),
            message
        );
    }
}

#[test]
fn bad_references_are_errors_that_change_nothing() {
    let mut p = primed();
    let (obs, reference, cart) = (p.obs, p.reference, p.cart);
    let c = &mut p.c;
    let nan = f64::NAN;
    let v = Vector3::new(nan, 0.0, 0.0);
    let references = [
        (
            FlatOutput {
                position: v,
                ..reference
            },
            "position",
        ),
        (
            FlatOutput {
                velocity: v,
                ..reference
            },
            "velocity",
        ),
        (
            FlatOutput {
                acceleration: v,
                ..reference
            },
            "acceleration",
        ),
        (
            FlatOutput {
                jerk: v,
                ..reference
            },
            "jerk",
        ),
        (
            FlatOutput {
                snap: v,
                ..reference
            },
            "snap",
        ),
        (
            FlatOutput {
                yaw: nan,
                ..reference
            },
            "yaw",
        ),
        (
            FlatOutput {
                yaw_rate: nan,
                ..reference
            },
            "yaw_rate",
        ),
        (
            FlatOutput {
                yaw_acceleration: nan,
                ..reference
            },
            "yaw_acceleration",
        ),
    ];
    for (r, field) in references {
        let err = c.track(&obs, &r, &cart, DT).unwrap_err();
        assert!(matches!(err, ControlError::NonFinite { .. }));
        assert_eq!(
            err.to_string(),
            format!("`reference.{field}`: must be finite")
        );
    }
}

#[test]
fn bad_cart_kinematics_are_errors_that_change_nothing() {
    let mut p = primed();
    let (obs, reference, cart, still) = (p.obs, p.reference, p.cart, p.still);
    let c = &mut p.c;
    let nan = f64::NAN;
    for (k, field) in [
        (
            CartKinematics { angle: nan, ..cart },
            "`cart.angle`: must be finite",
        ),
        (
            CartKinematics { rate: nan, ..cart },
            "`cart.rate`: must be finite",
        ),
        (
            CartKinematics {
                acceleration: f64::NEG_INFINITY,
                ..cart
            },
            "`cart.acceleration`: must be finite",
        ),
    ] {
        assert_eq!(
            c.track(&obs, &reference, &k, DT).unwrap_err().to_string(),
            field
        );
        assert_eq!(c.rate(&obs, &still, &k, DT).unwrap_err().to_string(), field);
    }
}

#[test]
fn bad_setpoints_are_errors_that_change_nothing() {
    let mut p = primed();
    let (obs, cart, level) = (p.obs, p.cart, p.level);
    let c = &mut p.c;
    let nan = f64::NAN;
    let setpoints = [
        (
            AttitudeSetpoint {
                attitude: Quaternion::new(1.0, nan, 0.0, 0.0),
                thrust: 16.0,
            },
            "`setpoint.attitude`: must be finite",
        ),
        (
            AttitudeSetpoint {
                attitude: Quaternion::new(0.0, 0.0, 0.0, 0.0),
                thrust: 16.0,
            },
            "`setpoint.attitude`: quaternion must not be zero",
        ),
        (
            AttitudeSetpoint {
                thrust: -1.0,
                ..level
            },
            "`setpoint.thrust`: must not be negative, got -1",
        ),
        (
            AttitudeSetpoint {
                thrust: nan,
                ..level
            },
            "`setpoint.thrust`: must be finite",
        ),
    ];
    for (s, message) in setpoints {
        assert_eq!(
            c.attitude(&obs, &s, &cart, DT).unwrap_err().to_string(),
            message
        );
    }
    assert_eq!(
        c.rate(
            &obs,
            &RateSetpoint {
                omega: Vector3::new(nan, 0.0, 0.0),
                thrust: 1.0
            },
            &cart,
            DT
        )
        .unwrap_err()
        .to_string(),
        "`setpoint.omega`: must be finite"
    );
    assert_eq!(
        c.rate(
            &obs,
            &RateSetpoint {
                omega: Vector3::zeros(),
                thrust: -2.0
            },
            &cart,
            DT
        )
        .unwrap_err()
        .to_string(),
        "`setpoint.thrust`: must not be negative, got -2"
    );
}

#[test]
fn a_non_unit_attitude_is_normalised_and_reset_clears_the_memory() {
    let p = primed();
    let (before, obs, reference, cart, dt) = (p.before.clone(), p.obs, p.reference, p.cart, DT);
    let scaled = Observation {
        attitude: obs.attitude * 3.0,
        ..obs
    };
    let mut d = before.clone();
    let mut e = before.clone();
    let u = d.track(&scaled, &reference, &cart, dt).unwrap().u_in;
    assert!((u - e.track(&obs, &reference, &cart, dt).unwrap().u_in).norm() < 1e-12);
    // `reset` clears the memory.
    d.reset();
    assert_eq!(*d.integral(), Vector3::zeros());
}

#[test]
fn huge_references_and_observations_name_the_field_and_the_bound() {
    let (mut c, obs, reference, cart) = setup();
    let before = c.clone();
    let dt = 1.0 / 222.0;
    let huge = Vector3::new(0.0, -1e300, 0.0);
    let message = |field: &str| {
        format!("`{field}`: must be between -1e9 and 1e9 (docs/limits.md), got -1e300")
    };
    let references = [
        (
            FlatOutput {
                position: huge,
                ..reference
            },
            "reference.position",
        ),
        (
            FlatOutput {
                velocity: huge,
                ..reference
            },
            "reference.velocity",
        ),
        (
            FlatOutput {
                acceleration: huge,
                ..reference
            },
            "reference.acceleration",
        ),
        (
            FlatOutput {
                jerk: huge,
                ..reference
            },
            "reference.jerk",
        ),
        (
            FlatOutput {
                snap: huge,
                ..reference
            },
            "reference.snap",
        ),
        (
            FlatOutput {
                yaw: -1e300,
                ..reference
            },
            "reference.yaw",
        ),
    ];
    for (r, field) in references {
        let err = c.track(&obs, &r, &cart, dt).unwrap_err();
        assert_eq!(err.to_string(), message(field));
    }
    let observations = [
        (
            Observation {
                position: huge,
                ..obs
            },
            "observation.position",
        ),
        (
            Observation {
                velocity: huge,
                ..obs
            },
            "observation.velocity",
        ),
        (Observation { omega: huge, ..obs }, "observation.omega"),
        (
            Observation {
                attitude: Quaternion::new(-1e300, 0.0, 0.0, 0.0),
                ..obs
            },
            "observation.attitude",
        ),
    ];
    for (o, field) in observations {
        let err = c.track(&o, &reference, &cart, dt).unwrap_err();
        assert_eq!(err.to_string(), message(field));
    }
    let spinning = CartKinematics {
        rate: -1e300,
        ..cart
    };
    assert_eq!(
        c.track(&obs, &reference, &spinning, dt)
            .unwrap_err()
            .to_string(),
        message("cart.rate")
    );
    // At the bound the controller still commands finite speeds.
    let far = FlatOutput {
        position: Vector3::new(0.0, 1e9, 0.0),
        acceleration: Vector3::new(0.0, 0.0, 1e9),
        ..reference
    };
    let mut d = c.clone();
    let command = d.track(&obs, &far, &cart, dt).unwrap();
    assert!(command.u_in.iter().all(|u| (0.0..=1.0).contains(u)));
    assert_eq!(c, before);
}

#[test]
fn the_rate_and_the_time_step_have_documented_bounds() {
    use quadcart_control::config::{MAX_RATE, MIN_TIME_STEP, period_of_rate};
    assert_eq!(period_of_rate(MAX_RATE).unwrap(), 1e-4);
    assert_eq!(
        period_of_rate(1e9).unwrap_err().to_string(),
        "`rate`: must be between 0 and 10000 (docs/limits.md), got 1e9"
    );
    assert_eq!(
        period_of_rate(-1.0).unwrap_err().to_string(),
        "`rate`: must be positive, got -1"
    );
    assert_eq!(
        period_of_rate(f64::NAN).unwrap_err().to_string(),
        "`rate`: must be finite"
    );
    let (mut c, obs, reference, cart) = setup();
    assert_eq!(
        c.track(&obs, &reference, &cart, 1e-9)
            .unwrap_err()
            .to_string(),
        "`dt`: must be at least 5e-5 (docs/limits.md), got 1e-9"
    );
    assert!(c.track(&obs, &reference, &cart, MIN_TIME_STEP).is_ok());
}

#[test]
fn no_finite_input_gives_a_nan_or_a_command_outside_the_unit_interval() {
    let (mut c, _, _, _) = setup();
    let mut rng = Rng::new(7);
    let vector = |rng: &mut Rng, scale: f64| {
        let s = scale * 10f64.powf(rng.uniform(-3.0, 0.0));
        Vector3::new(rng.uniform(-s, s), rng.uniform(-s, s), rng.uniform(-s, s))
    };
    for k in 0..20_000 {
        let attitude = Quaternion::new(
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
        );
        let obs = Observation {
            position: vector(&mut rng, 1e6),
            velocity: vector(&mut rng, 1e3),
            attitude,
            omega: vector(&mut rng, 1e2),
        };
        let reference = FlatOutput {
            position: vector(&mut rng, 1e6),
            velocity: vector(&mut rng, 1e2),
            acceleration: vector(&mut rng, 1e2),
            jerk: vector(&mut rng, 1e3),
            snap: vector(&mut rng, 1e4),
            yaw: rng.uniform(-1e3, 1e3),
            yaw_rate: rng.uniform(-1e2, 1e2),
            yaw_acceleration: rng.uniform(-1e3, 1e3),
        };
        let cart = CartKinematics {
            angle: rng.uniform(-1e3, 1e3),
            rate: rng.uniform(-20.0, 20.0),
            acceleration: rng.uniform(-1e3, 1e3),
        };
        let dt = 10f64.powf(rng.uniform(-4.3, 1.0));
        let command = match k % 3 {
            0 => c.track(&obs, &reference, &cart, dt),
            1 => c.attitude(
                &obs,
                &AttitudeSetpoint {
                    attitude,
                    thrust: rng.uniform(0.0, 1e3),
                },
                &cart,
                dt,
            ),
            _ => c.rate(
                &obs,
                &RateSetpoint {
                    omega: vector(&mut rng, 1e2),
                    thrust: rng.uniform(0.0, 1e3),
                },
                &cart,
                dt,
            ),
        };
        let command = match command {
            Ok(command) => command,
            // A zero quaternion drawn at random is the only error possible.
            Err(ControlError::ZeroQuaternion { .. }) => continue,
            Err(e) => panic!("{e}"),
        };
        assert!(
            command.u_in.iter().all(|u| (0.0..=1.0).contains(u)),
            "{command:?}"
        );
        let finite = |v: &Vector4<f64>| v.iter().all(|x| x.is_finite());
        assert!(
            finite(&command.thrusts) && finite(&command.wrench) && finite(&command.wrench_desired)
        );
        assert!(
            command.attitude_error.is_finite()
                && command.position_error.iter().all(|x| x.is_finite())
        );
        assert!(c.integral().iter().all(|x| x.is_finite()));
    }
}
