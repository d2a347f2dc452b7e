//! The same scenario and seed give bit-identical flights; another seed does not.

use quadcart_sim::{Scenario, Simulation};

fn short_default(seed: u64) -> Scenario {
    Scenario {
        duration: Some(3.0),
        seed,
        ..Scenario::default_mission().unwrap()
    }
}

#[test]
fn same_seed_same_flight() {
    let a = Simulation::new(&short_default(3)).unwrap().run().unwrap().0;
    let b = Simulation::new(&short_default(3)).unwrap().run().unwrap().0;
    assert_eq!(a.len(), b.len());
    assert!(a == b, "flights differ");
    let c = Simulation::new(&short_default(4)).unwrap().run().unwrap().0;
    assert!(a != c, "another seed gave the same noise");
}

#[test]
fn records_one_sample_per_controller_step() {
    let mut s = short_default(1);
    s.rates.control = 100.0;
    s.rates.imu = 250.0;
    s.rates.physics = 800.0;
    let sim = Simulation::new(&s).unwrap();
    let (flight, summary) = sim.run().unwrap();
    assert_eq!(flight.len(), 301);
    for (k, sample) in flight.samples.iter().enumerate() {
        assert_eq!(sample.state.time, k as f64 / 100.0);
    }
    assert_eq!(summary.sim_s, 3.0);
}
