//! The scenario schema: the default parses and round-trips, bad input is named.

use quadcart_sim::scenario::DEFAULT_SCENARIO;
use quadcart_sim::{Scenario, SimError, Simulation};

#[test]
fn the_default_scenario_parses_and_round_trips() {
    let s = Scenario::from_toml_str(DEFAULT_SCENARIO, "<default>").unwrap();
    assert_eq!(s, Scenario::default());
    assert_eq!(s.trajectory.waypoints.len(), 10);
    let text = s.to_toml_string().unwrap();
    let back = Scenario::from_toml_str(&text, "<round trip>").unwrap();
    assert_eq!(back, s);
    // Within the 12 × 8 × 4 m space, yaw following the path.
    for w in &s.trajectory.waypoints {
        assert!((0.0..=12.0).contains(&w[0]) && (0.0..=8.0).contains(&w[1]));
        assert!((0.0..=4.0).contains(&w[2]));
    }
    let sim = Simulation::new(&s).unwrap();
    assert!(sim.duration() > 10.0);
}

fn error_of(text: &str) -> SimError {
    match Scenario::from_toml_str(text, "test.toml").and_then(|s| Simulation::new(&s).map(|_| ())) {
        Err(e) => e,
        Ok(()) => panic!("accepted:\n{text}"),
    }
}

const MINIMAL: &str = "[trajectory]\nwaypoints = [[0, 0, 1], [1, 0, 1]]\ndurations = [2.0]\n";

#[test]
fn a_minimal_file_is_enough() {
    let s = Scenario::from_toml_str(MINIMAL, "minimal.toml").unwrap();
    let (flight, summary) = Simulation::new(&s).unwrap().run().unwrap();
    assert!(!flight.is_empty());
    assert!(summary.tracking_rmse_m < 0.05, "{summary:?}");
}

#[test]
fn unknown_fields_and_wrong_types_are_named() {
    let e = error_of(&format!("{MINIMAL}[controller]\ngain = 3\n")).to_string();
    assert!(e.contains("test.toml") && e.contains("gain"), "{e}");
    let e = error_of(&format!("{MINIMAL}seed = \"one\"\n")).to_string();
    assert!(e.contains("seed") && e.contains("line"), "{e}");
}

#[test]
fn bad_values_are_named() {
    let cases = [
        (
            "[vehicle.body]\nmass = -1.45\ninertia = [[0.021, 0, 0], [0, 0.021, 0], [0, 0, 0.037]]\n",
            "vehicle.body.mass",
        ),
        ("[rates]\ncontrol = 0.0\n", "rates.control"),
        (
            "[controller.model_error]\nmass = -1.0\n",
            "controller.model_error.mass",
        ),
        (
            "[estimator.initial_scale]\nbeta = 1.0\n",
            "estimator.initial_scale.beta",
        ),
        (
            "[cart]\nprofile = \"sweep\"\nfrom = 1.0\nto = 1.0\nrate = 1.0\n",
            "cart",
        ),
    ];
    for (extra, field) in cases {
        let text = format!("{MINIMAL}{extra}");
        let text = if extra.starts_with("[vehicle.body]") {
            // An inline body needs its rotors: take the preset's from the example file.
            let example = std::fs::read_to_string(
                std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("../../examples/prometheus.toml"),
            )
            .unwrap();
            let rotors: String = example
                .split("[[rotor]]")
                .skip(1)
                .map(|r| format!("[[vehicle.rotor]]{}", r.split("[cart]").next().unwrap()))
                .collect();
            format!("{text}{rotors}")
        } else {
            text
        };
        let e = error_of(&text);
        assert_eq!(e.field(), Some(field), "{e}");
    }
    let nan = MINIMAL.replace("[1, 0, 1]", "[1, nan, 1]");
    let e = error_of(&nan);
    assert_eq!(e.field(), Some("trajectory.waypoints[1]"), "{e}");
}

#[test]
fn a_segment_with_two_corridors_is_an_error_naming_the_second() {
    let text = "[trajectory]\nwaypoints = [[0, 0, 1], [1, 0, 1], [1, 1, 1]]\ndurations = [2.0, 2.0]\n\
                corridors = [{ segment = 1, width = 0.2 }, { segment = 0, width = 0.3 }, \
                { segment = 1, width = 0.1 }]\n";
    let e = error_of(text).to_string();
    assert!(
        e.contains("trajectory.corridors[2].segment")
            && e.contains("segment 1 already has a corridor"),
        "{e}"
    );
}
