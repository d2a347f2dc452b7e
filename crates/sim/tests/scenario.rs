//! The scenario schema: the default parses and round-trips, bad input is named.

use quadcart_sim::scenario::DEFAULT_SCENARIO;
use quadcart_sim::{Scenario, SimError, Simulation};

#[test]
fn the_default_scenario_parses_and_round_trips() {
    let s = Scenario::from_toml_str(DEFAULT_SCENARIO, "<default>").unwrap();
    assert_eq!(s, Scenario::default_mission().unwrap());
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

#[test]
fn a_file_with_only_waypoints_flies_with_the_default_limits() {
    let text = "[trajectory]\nwaypoints = [[0, 0, 1], [1, 0, 1]]\n";
    let s = Scenario::from_toml_str(text, "waypoints.toml").unwrap();
    let request = s.trajectory.request().unwrap();
    assert_eq!(
        request.max_speed,
        Some(quadcart_sim::scenario::DEFAULT_MAX_SPEED)
    );
    assert_eq!(
        request.max_acceleration,
        Some(quadcart_sim::scenario::DEFAULT_MAX_ACCELERATION)
    );
    let sim = Simulation::new(&s).unwrap();
    // 1 m at 2 m/s and 2.5 m/s² is a triangle profile: 2 √(1 / 2.5) s, then the settle.
    let expected = 2.0 * (1.0_f64 / 2.5).sqrt() + s.settle;
    assert!(
        (sim.duration() - expected).abs() < 1e-12,
        "{}",
        sim.duration()
    );
    let (_, summary) = sim.run().unwrap();
    assert!(summary.tracking_rmse_m < 0.05, "{summary:?}");
}

#[test]
fn a_negative_noise_density_is_rejected_while_parsing_by_its_name() {
    let text = format!("{MINIMAL}[imu]\ngyro_noise_density = -1.0\n");
    let e = Scenario::from_toml_str(&text, "test.toml").unwrap_err();
    assert!(matches!(e, SimError::Parse { .. }), "{e}");
    assert_eq!(
        e.to_string(),
        "test.toml: line 5, column 22: `imu.gyro_noise_density`: must not be negative, got -1"
    );
    // The dict path (serde, as `Scenario.from_dict` reads it) names it too.
    let mut dict = serde_json::to_value(Scenario::default_mission().unwrap()).unwrap();
    dict["imu"]["accel_bias_random_walk"] = serde_json::json!(-1e300);
    let e = serde_path_to_error::deserialize::<_, Scenario>(dict).unwrap_err();
    assert_eq!(e.path().to_string(), "imu.accel_bias_random_walk");
    assert_eq!(e.inner().to_string(), "must not be negative, got -1e300");
}

#[test]
fn imu_errors_name_the_field_once() {
    let mut s = Scenario::from_toml_str(MINIMAL, "minimal.toml").unwrap();
    s.imu.gyro_noise_density = -1.0;
    let e = Simulation::new(&s).unwrap_err();
    assert_eq!(e.field(), Some("imu.gyro_noise_density"), "{e}");
    s.imu.gyro_noise_density = 0.0;
    s.imu.position = nalgebra::Vector3::new(f64::NAN, 0.0, 0.0);
    let e = Simulation::new(&s).unwrap_err();
    assert_eq!(e.to_string(), "`imu.position`: must be finite");
}

#[test]
fn rates_have_documented_bounds() {
    for (rate, field) in [
        ("physics = 1e9", "rates.physics"),
        ("imu = 20000.0", "rates.imu"),
        ("control = 1e9", "rates.control"),
        ("control = 0.5", "rates.control"),
    ] {
        let text = format!("{MINIMAL}[rates]\n{rate}\n");
        let e = error_of(&text);
        assert_eq!(e.field(), Some(field), "{e}");
        assert!(
            e.to_string().contains("must be between 1 Hz and 10000 Hz"),
            "{e}"
        );
    }
    let at_bounds = format!("{MINIMAL}[rates]\nphysics = 10000.0\nimu = 1.0\ncontrol = 10000.0\n");
    let s = Scenario::from_toml_str(&at_bounds, "bounds.toml").unwrap();
    assert!(Simulation::new(&s).is_ok());
}

#[test]
fn parse_errors_are_one_line_with_the_position_and_the_field() {
    let e = error_of(&format!("{MINIMAL}[controller]\ngain = 3\n")).to_string();
    assert!(
        e.starts_with("test.toml: line 5, column 1: `controller.gain`: unknown field `gain`"),
        "{e}"
    );
    let e = error_of(&format!("seed = \"one\"\n{MINIMAL}")).to_string();
    assert!(
        e.starts_with("test.toml: line 1, column 8: `seed`: invalid type"),
        "{e}"
    );
    let e = error_of("[trajectory\nwaypoints = 1").to_string();
    assert!(e.starts_with("test.toml: line 1, column"), "{e}");
    for e in [
        error_of(&format!("{MINIMAL}[controller]\ngain = 3\n")),
        error_of("[trajectory\nwaypoints = 1"),
        error_of(&format!("{MINIMAL}[imu]\ngyro_noise_density = nan\n")),
    ] {
        assert!(!e.to_string().contains('\n'), "{e}");
    }
}

#[test]
fn an_inline_cart_inertia_table_row_is_named_by_its_index() {
    let example = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/prometheus.toml"),
    )
    .unwrap();
    let vehicle = example
        .replace("[body]", "[vehicle.body]")
        .replace("[[rotor]]", "[[vehicle.rotor]]")
        .replace("[cart]", "[vehicle.cart]");
    let table = "[[vehicle.cart.inertia_table]]\nangle = 0.0\n\
                 inertia = [[0.02, 0, 0], [0, 0.02, 0], [0, 0, 0.03]]\n\
                 [[vehicle.cart.inertia_table]]\nangle = 1.0\n\
                 inertia = [[0.02, 0, 0], [0, 0.02, 0], [0, 0, -0.03]]\n";
    let text = format!("{MINIMAL}{vehicle}\n{table}");
    let e = error_of(&text);
    assert_eq!(
        e.field(),
        Some("vehicle.cart.inertia_table[1].inertia"),
        "{e}"
    );
}

#[test]
fn a_huge_float_where_an_integer_belongs_is_shown_with_six_digits() {
    let text = MINIMAL.replace("durations = [2.0]\n", "corridor_samples = 1e300\n");
    let e = Scenario::from_toml_str(&text, "test.toml").unwrap_err();
    assert_eq!(
        e.to_string(),
        "test.toml: line 3, column 20: `trajectory.corridor_samples`: invalid type: floating point \
         `1e300`, expected usize"
    );
}

#[test]
fn absurd_values_are_named_by_the_field_that_holds_them() {
    let cases = [
        // A model a thousand times off is of another vehicle.
        (
            "[controller.model_error]\nmax_thrust = 1e300\n",
            "`controller.model_error.max_thrust`: must be a factor between 0.001 and 1000, got 1e300",
        ),
        (
            "[[trajectory.corridors]]\nsegment = 0\nwidth = 1e-300\n",
            "`trajectory.corridors[0].width`: must be between 1e-6 m and 1e9 m (inf for no corridor), got 1e-300",
        ),
        (
            "[[trajectory.corridors]]\nsegment = 0\nwidth = inf\n",
            "`trajectory.corridors[0].width`: must be finite",
        ),
        (
            "[[trajectory.corridors]]\nsegment = 1\nwidth = 0.5\n",
            "`trajectory.corridors[0].segment`: the 2 `trajectory.waypoints` make 1 segments",
        ),
        (
            "[cart]\nprofile = \"constant_rate\"\ninitial_angle = 0.0\nrate = 1e300\n",
            "`cart`: the rate must be within ±100 rad/s",
        ),
    ];
    for (extra, expected) in cases {
        let e = error_of(&format!("{MINIMAL}{extra}")).to_string();
        assert!(e.contains(expected), "{extra}: {e}");
    }
    // The flight would last too long because of the hover after the trajectory.
    let e = error_of(&format!("settle = 1e300\n{MINIMAL}")).to_string();
    assert!(e.contains("`settle`: the flight would last 1e300 s"), "{e}");
}

#[test]
fn the_estimator_table_is_the_filters_config() {
    let text = format!(
        "{MINIMAL}[estimator]\nmotor_model = \"squared\"\nlever_arm = \"none\"\n\
         frozen = [\"motor_time_constant\"]\nprocess_noise = {{ omega = 2e-4 }}\n\
         warm_start = {{ duration = 0.0 }}\n"
    );
    let s = Scenario::from_toml_str(&text, "filter.toml").unwrap();
    let f = &s.estimator.filter;
    let defaults = quadcart_estimator::EkfConfig::default();
    assert_eq!(f.motor_model, quadcart_estimator::MotorModel::Squared);
    assert_eq!(f.lever_arm, quadcart_estimator::LeverArm::None);
    assert_eq!(
        f.frozen,
        [false, false, false, false, false, false, true, false]
    );
    assert_eq!(f.process_noise.omega, 2e-4);
    assert_eq!(f.process_noise.motor, defaults.process_noise.motor);
    assert_eq!(f.warm_start.duration, 0.0);
    assert_eq!(f.warm_start.span, defaults.warm_start.span);
    // The scenario's filter is cart-aware unless it says otherwise.
    assert!(f.cart_aware);
    let back = Scenario::from_toml_str(&s.to_toml_string().unwrap(), "back").unwrap();
    assert_eq!(back, s);
    let off =
        format!("{MINIMAL}[estimator]\ncart_aware = false\n[controller]\nmode = \"nominal\"\n");
    assert!(
        !Scenario::from_toml_str(&off, "off.toml")
            .unwrap()
            .estimator
            .filter
            .cart_aware
    );
}

#[test]
fn the_filters_fields_are_checked_by_the_filter_and_named() {
    let cases = [
        ("bogus = 1\n", "bogus"),
        ("process_noise = { omegaa = 1.0 }\n", "omegaa"),
        ("frozen = [\"nope\"]\n", "nope"),
        ("lever_arm = \"sideways\"\n", "sideways"),
        (
            "process_noise = { omega = -1.0 }\n",
            "`estimator.process_noise.omega`: must not be negative",
        ),
        (
            "bounds = { factor = 0.5 }\n",
            "`estimator.bounds.factor`: must be greater than 1",
        ),
        (
            "imu_position = [0.0, 0.0, 0.1]\n",
            "`estimator.imu_position`",
        ),
        // A list where a table belongs is not read positionally.
        ("process_noise = [1e-4]\n", "expected struct ProcessNoise"),
        (
            "bounds = { min_time_constant = 5.0 }\n",
            "`bounds.min_time_constant` (5)",
        ),
    ];
    for (table, expected) in cases {
        let e = error_of(&format!("{MINIMAL}[estimator]\n{table}")).to_string();
        assert!(
            e.contains(expected) && e.contains("estimator"),
            "{table}: {e}"
        );
    }
}
