//! Frozen parameters (`EkfConfig::frozen`): Schmidt consider states that keep
//! their guess and exactly their prior standard deviation, through the warm
//! start, the bounds and the covariance floor, while the others are
//! identified; and a filter with nothing frozen is the filter as it was.

use nalgebra::{Vector3, Vector4};
use quadcart_core::Vehicle;
use quadcart_core::cart::CartKinematics;
use quadcart_estimator::parameters::index;
use quadcart_estimator::{
    Bounds, EkfConfig, EstimatorError, InitialStd, PARAMETER_COUNT, PARAMETER_NAMES, ParameterEkf,
    Parameters, Phase, WarmStart,
};

use crate::sim::{Flight, FlightSpec, config, error, fly, guesses, run, tolerance};
use quadcart_test_support::plant::{DT, RATE};

/// What PX4 logs cannot identify from 10 Hz commands: the lag and the torque
/// side (thrust and torque over the inertias).
const LAG_AND_TORQUES: [&str; 5] = [
    "motor_time_constant",
    "max_thrust_over_ixx",
    "max_thrust_over_iyy",
    "max_torque_over_izz",
    "max_thrust_over_izz",
];

/// `max_thrust_over_mass` 40 % low; the others off by 20-50 %, so that a
/// frozen parameter that moved, or a fit that replaced it, would show.
fn off_guesses(truth: &Parameters) -> Parameters {
    Parameters {
        max_thrust_over_izz: 0.8 * truth.max_thrust_over_izz,
        ..guesses(truth, [0.6, 1.2, 0.8, 1.3, 1.5], [-0.01, 0.01])
    }
}

/// The filter's values and standard deviations before any sample: the
/// guesses with the initial standard deviations, as the filter reports them.
fn prior(vehicle: &Vehicle, config: &EkfConfig, guess: &Parameters) -> [[f64; PARAMETER_COUNT]; 2] {
    let (values, stds) = ParameterEkf::with_initial(vehicle, *config, guess)
        .unwrap()
        .estimate_arrays();
    [values, stds]
}

/// Asserts that every frozen column of `id` is the prior at every sample,
/// bit for bit, and that the prior is the guess with the initial standard
/// deviation (relative for the positive parameters, in metres for offsets).
fn assert_frozen_columns_are_the_prior(
    id: &quadcart_estimator::Identification,
    [values, stds]: [[f64; PARAMETER_COUNT]; 2],
    guess: &Parameters,
    config: &EkfConfig,
) {
    assert_eq!(id.frozen, config.frozen);
    for (j, name) in PARAMETER_NAMES.iter().enumerate() {
        if !config.frozen[j] {
            continue;
        }
        let g = guess.get(name).unwrap();
        assert!(
            (values[j] / g - 1.0).abs() < 1e-14,
            "{name}: {} vs {g}",
            values[j]
        );
        let s = &config.initial_std;
        let expected = match *name {
            "max_thrust_over_mass" => s.max_thrust_over_mass * g,
            "max_torque_over_izz" => s.max_torque_over_izz * g,
            "motor_time_constant" => s.motor_time_constant * g,
            "cog_offset_x" | "cog_offset_y" => s.cog_offset,
            _ => s.max_thrust_over_inertia * g,
        };
        assert!(
            (stds[j] / expected - 1.0).abs() < 1e-12,
            "{name}: {} vs {expected}",
            stds[j]
        );
        for k in 0..id.len() {
            assert_eq!(id.parameters_at(k)[j], values[j], "{name} at sample {k}");
            assert_eq!(id.std_at(k)[j], stds[j], "{name} std at sample {k}");
        }
    }
}

/// The flight with its commands as a 10 Hz log holds them: each sample sees
/// the command last logged at or before it (zero-order hold), while the
/// IMU keeps its 222 Hz.
fn commands_logged_at_10_hz(flight: &Flight) -> Flight {
    let period = (RATE / 10.0).round() as usize;
    let mut slow = flight.clone();
    for (k, u) in slow.u_in.iter_mut().enumerate() {
        *u = flight.u_in[k - k % period];
    }
    slow
}

#[test]
fn freezing_the_lag_and_the_torques_holds_them_at_the_guess_and_thrust_over_mass_converges() {
    let vehicle = Vehicle::prometheus();
    let flight = fly(&vehicle, &FlightSpec::new(11));
    let truth = Parameters::from_vehicle(&vehicle, 0.0);
    let guess = off_guesses(&truth);
    let config = EkfConfig {
        frozen: EkfConfig::frozen_from_names(&LAG_AND_TORQUES).unwrap(),
        ..config()
    };
    let id = run(&flight, &vehicle, &config, &guess);
    assert_frozen_columns_are_the_prior(&id, prior(&vehicle, &config, &guess), &guess, &config);

    // The τ candidates collapse to the guess: the data count after `settle`
    // time constants of the guess itself (not of `span` times it).
    let ws = config.warm_start;
    let hand_over = ws.settle * guess.motor_time_constant + ws.duration;
    assert_eq!(id.counts.warm_up as f64, (hand_over / DT).ceil() + 1.0);
    assert!(id.counts.updates > id.counts.warm_up);

    // The parameters left free are identified within the tolerances of the
    // identification tests, and within 3σ.
    let last = id.len() - 1;
    for (j, name) in PARAMETER_NAMES.iter().enumerate() {
        if config.frozen[j] {
            continue;
        }
        let (value, std) = (id.parameters_at(last)[j], id.std_at(last)[j]);
        let target = truth.get(name).unwrap();
        let (tol, _) = tolerance(name);
        assert!(
            error(name, value, target) <= tol,
            "{name}: {value} vs {target}"
        );
        assert!(
            (value - target).abs() <= 3.0 * std,
            "{name}: {value} ± {std} vs {target}"
        );
    }
    let e = id.final_estimate.max_thrust_over_mass;
    assert!(e.std < 0.01 * e.value, "{e:?}");
}

#[test]
fn from_commands_logged_at_10_hz_thrust_over_mass_alone_is_identified_within_2_percent() {
    let vehicle = Vehicle::prometheus();
    let flight = commands_logged_at_10_hz(&fly(&vehicle, &FlightSpec::new(11)));
    assert_eq!(flight.u_in[21], flight.u_in[0]);
    assert_ne!(flight.u_in[22], flight.u_in[21]);
    let truth = Parameters::from_vehicle(&vehicle, 0.0);
    let guess = off_guesses(&truth);
    let all_but_mass: Vec<&str> = PARAMETER_NAMES[1..].to_vec();
    let config = EkfConfig {
        frozen: EkfConfig::frozen_from_names(&all_but_mass).unwrap(),
        ..config()
    };
    assert_eq!(
        config.frozen,
        [false, true, true, true, true, true, true, true]
    );
    let id = run(&flight, &vehicle, &config, &guess);
    assert_frozen_columns_are_the_prior(&id, prior(&vehicle, &config, &guess), &guess, &config);
    let value = id.final_estimate.max_thrust_over_mass.value;
    let relative = value / truth.max_thrust_over_mass - 1.0;
    assert!(
        relative.abs() < 0.02,
        "max_thrust_over_mass off by {relative}"
    );
    assert!(id.counts.warm_up < id.counts.updates);
    assert_eq!(id.counts.divergences, 0);
}

#[test]
fn with_nothing_frozen_the_filter_is_the_filter_as_before() {
    assert_eq!(
        EkfConfig::frozen_from_names(&[]),
        Ok([false; PARAMETER_COUNT])
    );
    assert_eq!(EkfConfig::default().frozen, [false; PARAMETER_COUNT]);
    let vehicle = Vehicle::prometheus();
    let flight = fly(
        &vehicle,
        &FlightSpec {
            duration: 4.0,
            ..FlightSpec::new(3)
        },
    );
    let truth = Parameters::from_vehicle(&vehicle, 0.0);
    let guess = guesses(&truth, [0.6, 1.8, 0.5, 2.0, 1.6], [-0.03, 0.02]);
    let default = run(&flight, &vehicle, &config(), &guess);
    let explicit = run(
        &flight,
        &vehicle,
        &EkfConfig {
            frozen: EkfConfig::frozen_from_names(&[]).unwrap(),
            ..config()
        },
        &guess,
    );
    assert_eq!(default, explicit);
    assert_eq!(default.frozen, [false; PARAMETER_COUNT]);
    // The final estimates of this run by the code before `frozen` existed
    // (commit 9ca803e; bit for bit on x86-64 Linux, 1e-9 leaves room for
    // another platform's libm).
    let before = [
        (
            "max_thrust_over_mass",
            5.454133014860707,
            4.538336996226929e-3,
        ),
        (
            "max_thrust_over_ixx",
            4.2512068680275985e2,
            4.2270885141130077e-1,
        ),
        ("cog_offset_x", 4.2426185999504804e-2, 1.987594900330666e-6),
        (
            "motor_time_constant",
            4.0031606608945045e-2,
            4.253309522561332e-5,
        ),
    ];
    for (name, value, std) in before {
        let e = default.final_estimate.get(name).unwrap();
        assert!(
            (e.value / value - 1.0).abs() < 1e-9,
            "{name}: {} vs {value}",
            e.value
        );
        assert!(
            (e.std / std - 1.0).abs() < 1e-9,
            "{name}: std {} vs {std}",
            e.std
        );
    }
    assert_eq!((default.counts.warm_up, default.counts.updates), (531, 889));
}

#[test]
fn an_unknown_name_is_an_error_naming_frozen_and_its_position() {
    let e = EkfConfig::frozen_from_names(&["max_thrust_over_mass", "tau"]).unwrap_err();
    assert_eq!(
        e,
        EstimatorError::UnknownParameter {
            argument: "frozen",
            position: 1
        }
    );
    assert_eq!(
        e.to_string(),
        "`frozen`: entry 1 is not a parameter name, expected one of \"max_thrust_over_mass\", \
         \"max_thrust_over_ixx\", \"max_thrust_over_iyy\", \"max_torque_over_izz\", \
         \"cog_offset_x\", \"cog_offset_y\", \"motor_time_constant\", \"max_thrust_over_izz\""
    );
    // Case matters, and so does the exact spelling.
    assert_eq!(
        EkfConfig::frozen_from_names(&["Motor_time_constant"]),
        Err(EstimatorError::UnknownParameter {
            argument: "frozen",
            position: 0
        })
    );
    // Order and repetition do not.
    assert_eq!(
        EkfConfig::frozen_from_names(&["cog_offset_y", "max_thrust_over_mass", "cog_offset_y"]),
        Ok([true, false, false, false, false, true, false, false])
    );
}

/// Feeds sample `k` of a [`model_flight`] to `ekf`: the first starts it, the
/// others update it.
fn feed(ekf: &mut ParameterEkf, k: usize, (gyro, accel_z, u): &(Vector3<f64>, f64, Vector4<f64>)) {
    if k == 0 {
        ekf.start(gyro, *accel_z, u, None)
    } else {
        ekf.update(gyro, *accel_z, u, DT, None)
    }
    .unwrap();
}

/// Samples of the filter's own model started at `truth`, under roll, pitch
/// and yaw doublets with a rate damper (as the crate example): `(gyro,
/// accel_z, u_in)` for each step of `DT`, the first one the start.
fn model_flight(
    vehicle: &Vehicle,
    truth: &Parameters,
    n: usize,
) -> Vec<(Vector3<f64>, f64, Vector4<f64>)> {
    let mut sim = ParameterEkf::with_initial(vehicle, EkfConfig::default(), truth).unwrap();
    let hover = sim.motor()[0];
    let still = sim.model().correction(&CartKinematics::default());
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let square = |period: usize| {
            if (k / period).is_multiple_of(2) {
                1.0
            } else {
                -1.0
            }
        };
        let w = sim.omega();
        let roll = 0.04 * square(40) - 0.02 * w.x;
        let pitch = 0.04 * square(56) - 0.02 * w.y;
        let yaw = 0.03 * square(90) - 0.02 * w.z;
        let u = Vector4::new(
            hover + roll - pitch + yaw,
            hover - roll - pitch - yaw,
            hover - roll + pitch + yaw,
            hover + roll + pitch - yaw,
        );
        if k > 0 {
            sim.predict(&u, DT, None).unwrap();
        }
        let z = sim.model().measurement(sim.state(), &still).predicted;
        out.push((Vector3::new(z.x, z.y, z.z), z.w, u));
    }
    out
}

#[test]
fn a_frozen_parameter_keeps_its_state_and_variance_in_every_update_and_its_correlations() {
    let vehicle = Vehicle::prometheus();
    let truth = Parameters {
        cog_offset_x: 0.0,
        ..Parameters::from_vehicle(&vehicle, 0.0)
    };
    let guess = Parameters {
        max_thrust_over_mass: 0.8 * truth.max_thrust_over_mass,
        max_thrust_over_ixx: 1.2 * truth.max_thrust_over_ixx,
        cog_offset_y: 0.01,
        ..truth
    };
    // τ's prior variance (1e-14) is below the covariance floor (1e-12): the
    // floor must spare it.
    let config = EkfConfig {
        frozen: EkfConfig::frozen_from_names(&[
            "max_thrust_over_ixx",
            "cog_offset_y",
            "motor_time_constant",
        ])
        .unwrap(),
        initial_std: InitialStd {
            motor_time_constant: 1e-7,
            ..InitialStd::default()
        },
        ..EkfConfig::default()
    };
    assert!(config.covariance_floor > 1e-14);
    let mut ekf = ParameterEkf::with_initial(&vehicle, config, &guess).unwrap();
    let frozen = [
        index::LN_THRUST_OVER_IXX,
        index::OFFSET_Y,
        index::LN_TIME_CONSTANT,
    ];
    let x0 = *ekf.state();
    let p0 = ekf.covariance().diagonal();
    assert_eq!(p0[index::LN_TIME_CONSTANT], 1e-7 * 1e-7);
    let samples = model_flight(&vehicle, &truth, 1500);
    for (k, sample) in samples.iter().enumerate() {
        feed(&mut ekf, k, sample);
        for i in frozen {
            assert_eq!(ekf.state()[i], x0[i], "state {i} at sample {k}");
            assert_eq!(
                ekf.covariance()[(i, i)],
                p0[i],
                "variance {i} at sample {k}"
            );
        }
    }
    assert_eq!(ekf.phase(), Phase::Tracking);
    assert!(ekf.check_covariance().is_ok());
    // Consider states: their uncertainty reaches the body rates and the
    // motors through the propagated cross-covariances.
    let p = ekf.covariance();
    assert!(p[(index::LN_THRUST_OVER_IXX, index::OMEGA)].abs() > 0.0);
    assert!(p[(index::LN_TIME_CONSTANT, index::MOTOR)].abs() > 0.0);
    // The parameters left free still converge on the model's own data.
    let e = ekf.estimate();
    let relative = e.max_thrust_over_mass.value / truth.max_thrust_over_mass - 1.0;
    assert!(
        relative.abs() < 0.01,
        "max_thrust_over_mass off by {relative}"
    );
}

#[test]
fn a_frozen_parameter_is_never_the_one_bounded() {
    let vehicle = Vehicle::prometheus();
    let truth = Parameters::from_vehicle(&vehicle, 0.0);
    // The guess of τ (0.04 s) lies above the largest time constant allowed:
    // a free τ is pulled to the bound at once, a frozen one stays.
    let base = EkfConfig {
        warm_start: WarmStart {
            duration: 0.0,
            ..WarmStart::default()
        },
        bounds: Bounds {
            max_time_constant: 0.03,
            ..Bounds::default()
        },
        ..EkfConfig::default()
    };
    let samples = model_flight(&vehicle, &truth, 200);
    let run = |config: EkfConfig| {
        let mut ekf = ParameterEkf::with_initial(&vehicle, config, &truth).unwrap();
        for (k, sample) in samples.iter().enumerate() {
            feed(&mut ekf, k, sample);
        }
        ekf
    };
    let free = run(base);
    assert!(free.counts().bounded > 0);
    assert!(free.estimate().motor_time_constant.value <= 0.03 * (1.0 + 1e-12));
    let frozen = run(EkfConfig {
        frozen: EkfConfig::frozen_from_names(&["motor_time_constant"]).unwrap(),
        ..base
    });
    assert_eq!(frozen.counts().bounded, 0);
    let tau = frozen.estimate().motor_time_constant.value;
    assert!(
        (tau / truth.motor_time_constant - 1.0).abs() < 1e-14,
        "{tau}"
    );
}
