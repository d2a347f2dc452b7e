//! The onboard loop replayed: the default mission's recorded inputs, through
//! the recording format and `quadcart-onboard` alone, give the runner's
//! commands and estimates bit for bit, and the uploaded reference gives the
//! runner's setpoints bit for bit.

use nalgebra::Vector4;
use quadcart_onboard::recording::{EVENT_SCALARS, Recording};
use quadcart_onboard::setpoint;
use quadcart_sim::{Scenario, Simulation};

#[test]
fn the_recorded_default_mission_replays_bit_for_bit() {
    let sim = Simulation::new(&Scenario::default_mission().unwrap()).unwrap();
    let recorded = sim.record_onboard().unwrap();
    let setup = sim.onboard_setup().unwrap();
    let bytes = sim.encode_onboard::<f64>(&setup, &recorded.events);
    let recording = Recording::<f64>::parse(&bytes).unwrap();
    assert_eq!(*recording.setup(), setup);
    assert_eq!(recording.len(), recorded.events.len());
    let reference = recording.reference::<64, 16>().unwrap();

    let mut onboard = sim.onboard(Vector4::from(setup.initial_command)).unwrap();
    let mut samples = recorded.flight.samples.iter();
    let mut imu_events = 0;
    for (event, original) in recording.events().zip(&recorded.events) {
        let event = event.unwrap();
        assert_eq!(event, *original, "an event changed in the recording");
        let time = event.time();
        match onboard.feed(&event, &reference).unwrap() {
            None => imu_events += 1,
            Some(command) => {
                let sample = samples.next().unwrap();
                assert_eq!(
                    setpoint(&reference, time).unwrap(),
                    sim.reference(time).unwrap()
                );
                assert_eq!(command, sample.command, "t = {time}");
                let estimate = onboard.ekf().unwrap().estimate_arrays();
                assert_eq!(
                    estimate,
                    (sample.estimate, sample.estimate_std),
                    "t = {time}"
                );
            }
        }
    }
    let control_events = recorded.flight.samples.len();
    assert!(samples.next().is_none());
    // The default mission: IMU and control at 222 Hz over more than 10 s.
    assert!(imu_events > 2220 && control_events > 2220);
    assert_eq!(
        onboard.rejected_adaptations() as usize,
        recorded.flight.rejected_adaptations
    );
}

#[test]
fn a_malformed_recording_is_a_clear_error() {
    let sim = Simulation::new(&Scenario::hover(0.1)).unwrap();
    let recorded = sim.record_onboard().unwrap();
    let setup = sim.onboard_setup().unwrap();
    let bytes = sim.encode_onboard::<f32>(&setup, &recorded.events);
    let message = |b: &[u8]| Recording::<f64>::parse(b).unwrap_err().to_string();
    assert_eq!(
        message(&bytes),
        "recording: its scalar size is not this loop's"
    );
    assert!(Recording::<f32>::parse(&bytes).is_ok());
    assert_eq!(
        message(&bytes[..10]),
        "recording: not a quadcart onboard recording (no QCRC header)"
    );
    let f64_bytes = sim.encode_onboard::<f64>(&setup, &recorded.events);
    assert_eq!(
        message(&f64_bytes[..f64_bytes.len() - 1]),
        "recording: its length does not match its header"
    );
    let mut version = f64_bytes.clone();
    version[4] = 1;
    assert_eq!(
        message(&version),
        "recording: a recording version other than 2"
    );
    // The last event's kind: neither IMU nor control.
    let mut kind = f64_bytes.clone();
    let last = kind.len() - (4 + EVENT_SCALARS * 8);
    kind[last..last + 4].copy_from_slice(&7_u32.to_le_bytes());
    let recording = Recording::<f64>::parse(&kind).unwrap();
    let errors: Vec<String> = recording
        .events()
        .filter_map(|e| e.err().map(|e| e.to_string()))
        .collect();
    assert_eq!(
        errors,
        ["recording: an event kind other than 0 (IMU) or 1 (control)"]
    );
}

/// The `f32` loop on the `f32` recording, as the firmware runs it: the
/// filter fed the recorded command (held by `Onboard::feed`) ends within
/// 0.5σ of the flight's for every parameter (issue 17, item 3's bound), and
/// the controller refuses no adaptation the flight took.
#[test]
fn the_f32_loop_on_the_f32_recording_ends_within_half_a_sigma_of_the_flight() {
    let sim = Simulation::new(&Scenario::default_mission().unwrap()).unwrap();
    let recorded = sim.record_onboard().unwrap();
    let setup = sim.onboard_setup().unwrap();
    let bytes = sim.encode_onboard::<f32>(&setup, &recorded.events);
    let recording = Recording::<f32>::parse(&bytes).unwrap();
    let reference = recording.reference::<64, 16>().unwrap();
    let mut onboard = sim.onboard_in::<f32>(recording.setup()).unwrap();
    let mut worst_command = 0.0_f64;
    let mut samples = recorded.flight.samples.iter();
    for (event, original) in recording.events().zip(&recorded.events) {
        let event = event.unwrap();
        // The f32 recording holds the flight's inputs rounded to f32.
        assert_eq!(event, original.cast::<f32>());
        if let Some(command) = onboard.feed(&event, &reference).unwrap() {
            let flown = samples.next().unwrap().command.u_in;
            for (a, b) in command.u_in.iter().zip(flown.iter()) {
                worst_command = worst_command.max((f64::from(*a) - b).abs());
            }
        }
    }
    assert_eq!(
        onboard.rejected_adaptations() as usize,
        recorded.flight.rejected_adaptations
    );
    let last = recorded.flight.samples.last().unwrap();
    let (single, _) = onboard.ekf().unwrap().estimate_arrays();
    let mut worst = (0.0_f64, 0);
    for (k, value) in single.iter().enumerate() {
        let sigmas = (value - last.estimate[k]).abs() / last.estimate_std[k];
        assert!(sigmas < 0.5, "parameter {k}: {sigmas} σ from the flight");
        if sigmas > worst.0 {
            worst = (sigmas, k);
        }
    }
    println!(
        "f32 loop on the f32 recording against the f64 flight: estimates within {:.3} σ \
         (parameter {}), commands within {worst_command:.2e}",
        worst.0, worst.1
    );
}
