//! The controller in `f32` over the default mission (issue 17, item 3).
//!
//! The inputs of every controller step of the simulated flight (navigation
//! solution, reference, cart, time step, adapted parameters; see
//! [`Sample`]) are fed again to an `f64` controller, which gives the runner's
//! commands bit for bit (so the replay is the flight), and to `f32` ones.
//!
//! The `f32` controller that is checked gets the positions in well-scaled
//! coordinates: relative to the reference's position, formed before rounding
//! (the law depends on positions only through `p − p_r`). Its commands stay
//! within 1e-4 of the flight's (1.3e-5 measured).
//!
//! Given the absolute positions instead (up to 11 m from the origin, rounded
//! by up to 0.5 µm in `f32`) they do not (2.0e-4), and no `f32` arithmetic
//! could make them: the `f64` controller itself, given the same rounded
//! inputs, moves by 1.6e-4 without the integral, and by 1.9e-3 with it, where
//! the rounding flips the sign of `e_p · e_v` at a zero crossing (t = 10 s)
//! and with it the conditional integration. The attitude loop turns a
//! position error into torque at `k_R kₓ / g`, and the motor-lag lead
//! multiplies each step's change by `1 + τ/Δt ≈ 10`. Both are reported.

use nalgebra::{Vector3, Vector4};
use quadcart_control::{Command, Controller, Observation};
use quadcart_core::Real;
use quadcart_core::flatness::FlatOutput;
use quadcart_sim::{Sample, Scenario, Simulation};

/// The largest `|f32 − f64|` of a motor command `u_in` allowed at any step
/// (issue 17), with the positions in well-scaled coordinates.
const TOLERANCE: f64 = 1e-4;

/// The controller's inputs at `sample` as the runner gave them (see
/// [`Sample`]): the observation with the gyro's body rates, the reference.
fn inputs(sample: &Sample) -> (Observation, FlatOutput) {
    let observation = Observation {
        omega: sample.imu.gyro,
        ..Observation::from(&sample.state)
    };
    (observation, sample.reference)
}

/// The same inputs with the positions relative to the reference's.
fn relative(observation: &Observation, reference: &FlatOutput) -> (Observation, FlatOutput) {
    let shifted = Observation {
        position: observation.position - reference.position,
        ..*observation
    };
    let origin = FlatOutput {
        position: Vector3::zeros(),
        ..*reference
    };
    (shifted, origin)
}

/// `max |a_i − b_i|`.
fn worst(a: &Vector4<f32>, b: &Vector4<f64>) -> f64 {
    a.iter()
        .zip(b.iter())
        .map(|(a, b)| (a.to_f64() - b).abs())
        .fold(0.0, f64::max)
}

/// The worst difference and its time.
#[derive(Debug, Clone, Copy, Default)]
struct Worst {
    u_in: f64,
    at: f64,
    thrust: f64,
}

impl Worst {
    fn add(&mut self, now: f64, single: &Command<f32>, double: &Command) {
        let du = worst(&single.u_in, &double.u_in);
        if du > self.u_in {
            (self.u_in, self.at) = (du, now);
        }
        self.thrust = self.thrust.max(worst(&single.thrusts, &double.thrusts));
    }
}

#[test]
fn f32_commands_stay_within_1e_4_of_f64_over_the_default_mission() {
    let sim = Simulation::new(&Scenario::default_mission().unwrap()).unwrap();
    let (flight, _) = sim.run().unwrap();
    let config = sim.scenario().controller.config();
    let mut double = Controller::new(sim.model(), config).unwrap();
    let single_model = sim.model().cast::<f32>();
    let mut scaled = Controller::new(&single_model, config).unwrap();
    let mut absolute = Controller::new(&single_model, config).unwrap();
    let mut rounded = Controller::new(sim.model(), config).unwrap();
    let period = 1.0 / sim.scenario().rates.control;

    let mut previous = None;
    let (mut worst_scaled, mut worst_absolute) = (Worst::default(), Worst::default());
    let mut worst_rounded = 0.0_f64;
    let mut adaptations = 0;
    for sample in &flight.samples {
        let now = sample.state.time;
        let dt = previous.map_or(period, |t| now - t);
        previous = Some(now);
        if let Some(p) = &sample.adapted {
            adaptations += 1;
            let adopted = double.adapt(p).is_ok();
            let single = p.map(f32::lit);
            assert_eq!(scaled.adapt(&single).is_ok(), adopted, "adapt at {now}");
            assert_eq!(absolute.adapt(&single).is_ok(), adopted, "adapt at {now}");
            assert_eq!(rounded.adapt(p).is_ok(), adopted, "adapt at {now}");
        }
        let (obs, reference) = inputs(sample);
        let command = double.track(&obs, &reference, &sample.cart, dt).unwrap();
        let flown = Command {
            u_in: sample.controller_u_in,
            ..sample.command
        };
        assert!(command == flown, "the f64 replay differs at {now}");

        let (cart, dt) = (sample.cart.cast(), f32::lit(dt));
        let (obs_r, reference_r) = relative(&obs, &reference);
        let s = scaled.track(&obs_r.cast(), &reference_r.cast(), &cart, dt);
        worst_scaled.add(now, &s.unwrap(), &command);
        let (obs, reference) = (obs.cast::<f32>(), reference.cast::<f32>());
        let a = absolute.track(&obs, &reference, &cart, dt);
        worst_absolute.add(now, &a.unwrap(), &command);
        let r = rounded.track(&obs.cast(), &reference.cast(), &cart.cast(), dt.to_f64());
        worst_rounded = worst_rounded.max((r.unwrap().u_in - command.u_in).abs().max());
    }
    eprintln!(
        "f32 vs f64 over the default mission ({} steps, {adaptations} adaptations), worst |Δu_in| \
         and |Δthrust|: positions relative to the reference {:.2e} at t = {:.3} s, {:.2e} N; \
         absolute positions {:.2e} at t = {:.3} s, {:.2e} N (the f64 controller on the same \
         rounded inputs {worst_rounded:.2e})",
        flight.len(),
        worst_scaled.u_in,
        worst_scaled.at,
        worst_scaled.thrust,
        worst_absolute.u_in,
        worst_absolute.at,
        worst_absolute.thrust,
    );
    assert!(adaptations > 0, "the default mission adapts");
    assert!(worst_scaled.u_in <= TOLERANCE, "{worst_scaled:?}");
}
