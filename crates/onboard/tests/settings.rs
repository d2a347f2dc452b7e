//! The loop's settings and inputs that it refuses, with the field named, and
//! the excitation's schedule, which `f32` and `f64` keep alike at the
//! boundaries of its half-periods.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use nalgebra::Vector4;
use quadcart_control::{Controller, ControllerConfig};
use quadcart_core::{Real, Vehicle};
use quadcart_onboard::{Adaptation, Excitation, Onboard, OnboardConfig, OnboardError};

fn field(error: OnboardError) -> &'static str {
    match error {
        OnboardError::Setting { field, .. } => field,
        other => panic!("not a setting error: {other}"),
    }
}

#[test]
fn rates_amplitudes_and_periods_must_be_finite_and_positive() {
    let rotors = *Vehicle::prometheus().rotors();
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert_eq!(
            field(Adaptation::new(bad, 0.02).unwrap_err()),
            "adaptation.rate"
        );
        assert_eq!(
            field(Adaptation::new(10.0, bad).unwrap_err()),
            "adaptation.threshold"
        );
        assert_eq!(
            field(Excitation::new(bad, 0.15, &rotors).unwrap_err()),
            "excitation.amplitude"
        );
        assert_eq!(
            field(Excitation::new(0.02, bad, &rotors).unwrap_err()),
            "excitation.period"
        );
    }
    let message = Adaptation::new(0.0, 0.02).unwrap_err().to_string();
    assert_eq!(
        message,
        "`adaptation.rate`: must be finite and positive, got 0"
    );
}

fn loop_without_estimator(config: OnboardConfig) -> Result<Onboard, OnboardError> {
    let vehicle = Vehicle::prometheus();
    let controller = Controller::new(&vehicle, ControllerConfig::default()).unwrap();
    Onboard::new(controller, &vehicle, None, config, Vector4::repeat(0.6))
}

#[test]
fn a_bad_control_rate_or_an_adaptation_without_estimator_is_refused() {
    let nominal = OnboardConfig {
        control_rate: 222.0,
        adaptation: None,
        excitation: None,
    };
    for bad in [0.0, f64::NAN, f64::NEG_INFINITY] {
        let config = OnboardConfig {
            control_rate: bad,
            ..nominal
        };
        assert_eq!(
            field(loop_without_estimator(config).unwrap_err()),
            "control_rate"
        );
    }
    let adaptive = OnboardConfig {
        adaptation: Some(Adaptation::new(10.0, 0.02).unwrap()),
        ..nominal
    };
    let error = loop_without_estimator(adaptive).unwrap_err();
    assert_eq!(error.to_string(), "`adaptation`: needs an estimator, got 0");
    assert!(loop_without_estimator(nominal).is_ok());
}

#[test]
fn a_held_command_outside_0_1_is_refused_and_the_held_one_kept() {
    let mut onboard = loop_without_estimator(OnboardConfig {
        control_rate: 222.0,
        adaptation: None,
        excitation: None,
    })
    .unwrap();
    for bad in [-1e-9, 1.0 + 1e-9, f64::NAN, f64::INFINITY] {
        let error = onboard.hold(&Vector4::new(0.5, bad, 0.5, 0.5)).unwrap_err();
        assert_eq!(field(error), "u_in");
        assert_eq!(*onboard.held_command(), Vector4::repeat(0.6));
    }
    let applied = Vector4::new(0.0, 0.25, 0.75, 1.0);
    onboard.hold(&applied).unwrap();
    assert_eq!(*onboard.held_command(), applied);
}

/// Every doublet's sign and axis at `t` (s): the excitation applied to a
/// mid-range command, less the command.
fn doublet<S: Real>(excitation: &Excitation<S>, t: f64) -> [i8; 4] {
    let u = Vector4::repeat(S::lit(0.5));
    let excited = excitation.apply(S::lit(t), &u);
    core::array::from_fn(|i| {
        let d = (excited[i] - u[i]).to_f64() / excitation.amplitude().to_f64();
        assert!((d.abs() - 1.0).abs() < 1e-6, "not a doublet: {d}");
        if d > 0.0 { 1 } else { -1 }
    })
}

#[test]
fn f32_and_f64_excite_alike_at_every_tick_and_on_the_boundaries() {
    let rotors = *Vehicle::prometheus().rotors();
    let (amplitude, period, rate) = (0.02, 0.15, 222.0);
    let double = Excitation::new(amplitude, period, &rotors).unwrap();
    let single =
        Excitation::new(amplitude as f32, period as f32, &rotors.map(|r| r.cast())).unwrap();
    let mut on_boundary = 0;
    // Ten minutes of ticks at 222 Hz, every 1.5 s one on a boundary exactly.
    for k in 0..(600.0 * rate) as u32 {
        let t = f64::from(k) / rate;
        let half = t / period;
        on_boundary += usize::from((half - half.round()).abs() < 1e-9);
        assert_eq!(doublet(&double, t), doublet(&single, t), "t = {t} s");
    }
    assert_eq!(on_boundary, 400);
    // A boundary is the start of the next half-period: at t = 10 half-periods,
    // the doublet of half-period 10 (even: +, on axis 10 / 2 mod 3 = 2, yaw).
    let at = doublet(&double, 1.5);
    let after = doublet(&double, 1.5 + 1e-3);
    assert_eq!(at, after);
    assert_ne!(at, doublet(&double, 1.5 - 1e-3));
}
