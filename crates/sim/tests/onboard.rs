//! The onboard loop replayed: the default mission's recorded inputs, through
//! the recording format and `quadcart-onboard` alone, give the runner's
//! commands and estimates bit for bit, and the uploaded reference gives the
//! runner's setpoints bit for bit.

use nalgebra::Vector4;
use quadcart_onboard::recording::Recording;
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
}
