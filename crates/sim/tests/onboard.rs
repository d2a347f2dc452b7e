//! The onboard loop replayed: the default mission's recorded inputs, through
//! the recording format and `quadcart-onboard` alone, give the runner's
//! commands and estimates bit for bit, and the uploaded reference gives the
//! runner's setpoints bit for bit.

use nalgebra::{Vector3, Vector4};
use quadcart_control::Observation;
use quadcart_core::Quaternion;
use quadcart_core::cart::CartKinematics;
use quadcart_onboard::recording::{Event, Recording};
use quadcart_onboard::setpoint;
use quadcart_sim::{Scenario, Simulation};

fn cart(c: [f64; 3]) -> CartKinematics {
    CartKinematics {
        angle: c[0],
        rate: c[1],
        acceleration: c[2],
    }
}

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
    let (mut imu_events, mut control_events) = (0, 0);
    for (event, original) in recording.events().zip(&recorded.events) {
        let event = event.unwrap();
        assert_eq!(event, *original, "an event changed in the recording");
        match event {
            Event::Imu {
                time,
                gyro,
                accel_z,
                cart: c,
            } => {
                onboard
                    .sense(time, &Vector3::from(gyro), accel_z, &cart(c))
                    .unwrap();
                imu_events += 1;
            }
            Event::Control {
                time,
                position,
                velocity,
                attitude,
                omega,
                cart: c,
            } => {
                let observation = Observation {
                    position: position.into(),
                    velocity: velocity.into(),
                    attitude: Quaternion::from_vector(&attitude.into()),
                    omega: omega.into(),
                };
                let sample = samples.next().unwrap();
                let wanted = sim.reference(time).unwrap();
                assert_eq!(setpoint(&reference, time).unwrap(), wanted, "t = {time}");
                let command = onboard
                    .control_along(time, &observation, &reference, &cart(c))
                    .unwrap();
                assert_eq!(command, sample.command, "t = {time}");
                let estimate = onboard.ekf().unwrap().estimate_arrays();
                assert_eq!(
                    estimate,
                    (sample.estimate, sample.estimate_std),
                    "t = {time}"
                );
                control_events += 1;
            }
        }
    }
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
