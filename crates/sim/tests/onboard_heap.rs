//! No onboard tick allocates: the default mission's recorded inputs replayed
//! through `quadcart-onboard` (estimator updates, adaptations, controller
//! steps, excitation, reference evaluations) under the counting allocator of
//! `quadcart_test_support`, this binary's global allocator.

#![allow(clippy::unwrap_used, missing_docs)]

use nalgebra::Vector4;
use quadcart_onboard::recording::Recording;
use quadcart_sim::scenario::DEFAULT_SCENARIO;
use quadcart_sim::{Scenario, Simulation};
use quadcart_test_support::heap::{Counting, counted, installed};

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn onboard_ticks_do_not_allocate() {
    assert!(installed(), "the counting allocator is not installed");
    let scenario = Scenario::from_toml_str(DEFAULT_SCENARIO, "<default>").unwrap();
    let sim = Simulation::new(&scenario).unwrap();
    let recorded = sim.record_onboard().unwrap();
    let setup = sim.onboard_setup().unwrap();
    let bytes = sim.encode_onboard::<f64>(&setup, &recorded.events);
    let recording = Recording::<f64>::parse(&bytes).unwrap();
    let reference = recording.reference::<16, 16>().unwrap();
    let mut onboard = sim.onboard(Vector4::from(setup.initial_command)).unwrap();
    let ((commands, adapted), allocations) = counted(|| {
        let mut commands = 0;
        for event in recording.events() {
            if onboard.feed(&event.unwrap(), &reference).unwrap().is_some() {
                commands += 1;
            }
        }
        (commands, onboard.controller().model().total_mass())
    });
    assert_eq!(allocations, 0, "the onboard loop allocated");
    assert_eq!(commands, recorded.flight.samples.len());
    // The replay ran the adaptive loop: the model's mass moved off the nominal.
    assert!((adapted - sim.model().total_mass()).abs() > 1e-6);
}
