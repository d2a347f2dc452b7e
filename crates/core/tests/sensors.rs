//! The IMU: what it measures without noise, and the statistics of its noise.

use nalgebra::{Vector3, Vector4};
use quadcart_core::cart::CartProfile;
use quadcart_core::dynamics::{Dynamics, State};
use quadcart_core::sensors::{Imu, ImuConfig};
use quadcart_core::{CoreError, GRAVITY, Quaternion};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::common::prometheus;

#[test]
fn at_hover_the_accelerometer_reads_plus_g_along_body_z_anywhere_on_the_frame() {
    let dynamics = Dynamics::new(prometheus());
    let state = State::hover(&dynamics, 1.2).unwrap();
    let kin = CartProfile::Fixed { angle: 1.2 }.at(0.0);
    for position in [Vector3::zeros(), Vector3::new(0.1, -0.05, 0.03)] {
        let imu = Imu::new(ImuConfig {
            position,
            ..ImuConfig::ideal(222.0)
        })
        .unwrap();
        let (gyro, accel) = imu.truth(&dynamics, &state, &dynamics.frame(&kin));
        assert!(gyro.norm() < 1e-15);
        assert!(
            (accel - Vector3::new(0.0, 0.0, GRAVITY)).norm() < 1e-12,
            "{accel:?}"
        );
    }
}

#[test]
fn in_free_fall_an_offset_accelerometer_reads_only_the_centripetal_term() {
    let mut state = State::at_rest(Vector4::zeros(), 0.0);
    state.attitude = Quaternion::from_euler_zyx(0.2, 0.3, -1.0);
    state.omega = Vector3::new(0.0, 0.0, 3.0);
    let r = Vector3::new(0.1, 0.0, 0.0);
    let imu = Imu::new(ImuConfig {
        position: r,
        ..ImuConfig::ideal(222.0)
    })
    .unwrap();
    // Without a cart, rotation about body z (a principal axis) is steady.
    let quad = prometheus();
    let no_cart = quadcart_core::Vehicle::new(*quad.body(), *quad.rotors(), None).unwrap();
    let dynamics = Dynamics::new(no_cart);
    let (_, accel) = imu.truth(
        &dynamics,
        &state,
        &dynamics.frame(&CartProfile::default().at(0.0)),
    );
    let w = state.omega;
    let expected = w.cross(&w.cross(&r));
    assert!(
        (accel - expected).norm() < 1e-12,
        "{accel:?} vs {expected:?}"
    );
}

#[test]
fn noise_has_the_configured_standard_deviation_and_is_reproducible() {
    let dynamics = Dynamics::new(prometheus());
    let state = State::hover(&dynamics, 0.0).unwrap();
    let frame = dynamics.frame(&CartProfile::default().at(0.0));
    let config = ImuConfig {
        gyro_bias_random_walk: 0.0,
        accel_bias_random_walk: 0.0,
        ..ImuConfig::default()
    };
    let sample_all = |seed: u64| {
        let mut imu = Imu::new(config).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..20_000)
            .map(|_| imu.sample(&dynamics, &state, &frame, &mut rng))
            .collect::<Vec<_>>()
    };
    let samples = sample_all(7);
    assert_eq!(samples, sample_all(7));
    assert_ne!(samples, sample_all(8));
    let (truth_g, truth_a) = Imu::new(config).unwrap().truth(&dynamics, &state, &frame);
    let n = samples.len() as f64;
    let std = |f: &dyn Fn(&quadcart_core::sensors::ImuSample) -> f64| {
        (samples.iter().map(|s| f(s).powi(2)).sum::<f64>() / n).sqrt()
    };
    let sigma_g = config.gyro_noise_density * config.rate.sqrt();
    let sigma_a = config.accel_noise_density * config.rate.sqrt();
    for axis in 0..3 {
        let sg = std(&|s| s.gyro[axis] - truth_g[axis]);
        let sa = std(&|s| s.accel[axis] - truth_a[axis]);
        assert!(
            (sg / sigma_g - 1.0).abs() < 0.03,
            "gyro axis {axis}: {sg} vs {sigma_g}"
        );
        assert!(
            (sa / sigma_a - 1.0).abs() < 0.03,
            "accel axis {axis}: {sa} vs {sigma_a}"
        );
    }
}

#[test]
fn bias_random_walk_grows_with_the_square_root_of_time() {
    let dynamics = Dynamics::new(prometheus());
    let state = State::hover(&dynamics, 0.0).unwrap();
    let frame = dynamics.frame(&CartProfile::default().at(0.0));
    let config = ImuConfig {
        gyro_noise_density: 0.0,
        accel_noise_density: 0.0,
        ..ImuConfig::default()
    };
    let steps = 2_220; // 10 s
    let mut total = 0.0;
    let runs = 200;
    for seed in 0..runs {
        let mut imu = Imu::new(config).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for _ in 0..steps {
            imu.sample(&dynamics, &state, &frame, &mut rng);
        }
        total += imu.biases().0.norm_squared();
    }
    let rms_per_axis = (total / (3.0 * runs as f64)).sqrt();
    let expected = config.gyro_bias_random_walk * 10.0_f64.sqrt();
    assert!(
        (rms_per_axis / expected - 1.0).abs() < 0.1,
        "{rms_per_axis} vs {expected}"
    );
}

#[test]
fn invalid_imu_settings_are_rejected() {
    let bad_rate = ImuConfig {
        rate: 0.0,
        ..ImuConfig::default()
    };
    assert!(matches!(
        Imu::new(bad_rate),
        Err(CoreError::NonPositive { .. })
    ));
    let bad_noise = ImuConfig {
        gyro_noise_density: -1.0,
        ..ImuConfig::default()
    };
    let err = Imu::new(bad_noise).unwrap_err();
    assert_eq!(
        err.to_string(),
        "`imu.gyro_noise_density`: must not be negative, got -1"
    );
    let nan = ImuConfig {
        position: Vector3::new(f64::NAN, 0.0, 0.0),
        ..ImuConfig::default()
    };
    assert!(matches!(Imu::new(nan), Err(CoreError::NonFinite { .. })));
}
