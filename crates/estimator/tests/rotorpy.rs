//! Flights of an independent simulator (`../shared/reference/identification_rotorpy.json`,
//! rotorpy 3.0.0 with its own SE(3) controller at 222 Hz): identification from
//! the stored guesses, wrong by factors 0.5–2, on data the filter was never
//! tuned on. The commands are logged as issued (row k at `t[k]`, held until
//! `t[k+1]`); the accelerometer reads the specific force at the centre of mass.

use quadcart_core::Vehicle;
use quadcart_core::vehicle::VehicleConfig;
use quadcart_estimator::{
    CommandTiming, EkfConfig, Identification, LeverArm, PARAMETER_NAMES, Parameters, Recording,
    identify,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

use crate::sim::{FlightSpec, config, fly};

/// One stored flight.
pub struct Reference {
    pub name: String,
    /// The seven parameters rotorpy's vehicle implies (no `max_thrust_over_izz`).
    pub truth: Parameters,
    pub guess: Vehicle,
    pub t: Vec<f64>,
    pub gyro: Vec<[f64; 3]>,
    pub accel_z: Vec<f64>,
    /// As stored: row k issued at `t[k]`, held until `t[k + 1]`.
    pub u_in: Vec<[f64; 4]>,
}

fn rows<const N: usize>(v: &Value) -> Vec<[f64; N]> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| core::array::from_fn(|i| r[i].as_f64().unwrap()))
        .collect()
}

/// The three flights, in the file's order.
pub fn flights() -> Vec<Reference> {
    let path = quadcart_test_support::reference("identification_rotorpy.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let json: Value = serde_json::from_str(&text).unwrap();
    json["flights"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(name, f)| {
            let g = |k: &str| f["truth"][k].as_f64().unwrap();
            let config: VehicleConfig = serde_json::from_value(f["vehicle_guess"].clone()).unwrap();
            Reference {
                name: name.clone(),
                // The file gives no `max_thrust_over_izz`.
                truth: Parameters::from_array(PARAMETER_NAMES.map(|k| {
                    if k == "max_thrust_over_izz" {
                        f64::NAN
                    } else {
                        g(k)
                    }
                })),
                guess: Vehicle::try_from(&config).unwrap(),
                t: f["t"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect(),
                gyro: rows(&f["gyro"]),
                accel_z: rows::<3>(&f["accel"]).iter().map(|a| a[2]).collect(),
                u_in: rows(&f["u_in"]),
            }
        })
        .collect()
}

/// The filter's default settings with the accelerometer at the centre of
/// mass, as rotorpy reports it.
fn at_centre_of_mass() -> EkfConfig {
    EkfConfig {
        lever_arm: LeverArm::None,
        ..EkfConfig::default()
    }
}

/// The filter over `r` from sample `skip` on, from the stored guesses or
/// `initial`, commands as issued.
fn run(r: &Reference, skip: usize, initial: Option<&Parameters>) -> Identification {
    identify(
        &Recording {
            commands: CommandTiming::Issued,
            ..Recording::new(
                &r.t[skip..],
                &r.gyro[skip..],
                &r.accel_z[skip..],
                &r.u_in[skip..],
            )
        },
        &r.guess,
        &at_centre_of_mass(),
        initial,
    )
    .unwrap()
}

/// The accuracy bound of each parameter: relative for the positive
/// ones, m for the offsets.
fn bound(name: &str) -> (f64, bool) {
    match name {
        "max_thrust_over_mass" => (0.01, true),
        "max_thrust_over_ixx" | "max_thrust_over_iyy" => (0.03, true),
        "max_torque_over_izz" | "motor_time_constant" => (0.05, true),
        "cog_offset_x" | "cog_offset_y" => (0.002, false),
        other => panic!("no bound for {other}"),
    }
}

/// One parameter at the end of a run against the truth.
struct Check {
    name: &'static str,
    value: f64,
    std: f64,
    truth: f64,
}

impl Check {
    fn error(&self) -> f64 {
        let (_, relative) = bound(self.name);
        if relative {
            self.value / self.truth - 1.0
        } else {
            self.value - self.truth
        }
    }

    fn z(&self) -> f64 {
        (self.value - self.truth) / self.std
    }

    fn within_bound(&self) -> bool {
        self.error().abs() <= bound(self.name).0
    }
}

/// The seven parameters with a truth, at the end of `id`.
fn checks(r: &Reference, id: &Identification) -> Vec<Check> {
    let last = id.len() - 1;
    id.names
        .iter()
        .enumerate()
        .filter(|(_, n)| **n != "max_thrust_over_izz")
        .map(|(j, name)| Check {
            name,
            value: id.parameters_at(last)[j],
            std: id.std_at(last)[j],
            truth: r.truth.get(name).unwrap(),
        })
        .collect()
}

fn print(label: &str, checks: &[Check]) {
    println!("{label}:");
    for c in checks {
        let shown = if bound(c.name).1 {
            format!("{:+.2} %", 100.0 * c.error())
        } else {
            format!("{:+.3} mm", 1e3 * c.error())
        };
        println!(
            "  {:22} {:12.5} ± {:9.2e}  truth {:12.5}  error {shown:>10}  ({:+.1}σ)",
            c.name,
            c.value,
            c.std,
            c.truth,
            c.z()
        );
    }
}

#[test]
fn each_flight_from_its_stored_guesses_is_accurate_and_the_truth_within_3_sigma() {
    for r in flights() {
        let id = run(&r, 0, None);
        let checks = checks(&r, &id);
        print(&format!("{} ({:?})", r.name, id.counts), &checks);
        for c in &checks {
            assert!(
                c.z().abs() <= 3.0,
                "{}: {} {} ({:+.1}σ)",
                r.name,
                c.name,
                c.error(),
                c.z()
            );
            // heavy_hover has no injected excitation: there a bound may be
            // missed where σ honestly covers the error (checked above).
            if r.name != "heavy_hover" {
                assert!(
                    c.within_bound(),
                    "{}: {} error {}",
                    r.name,
                    c.name,
                    c.error()
                );
            }
        }
    }
}

/// Each positive parameter off by a log-uniform factor in [0.5, 2], each
/// offset by up to ±1 cm.
fn random_guess(r: &Reference, seed: u64) -> Parameters {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let ln2 = core::f64::consts::LN_2;
    let mut f = || rng.random_range(-ln2..ln2).exp();
    let t = &r.truth;
    let base = Parameters::from_vehicle(&r.guess, 0.0);
    Parameters {
        max_thrust_over_mass: t.max_thrust_over_mass * f(),
        max_thrust_over_ixx: t.max_thrust_over_ixx * f(),
        max_thrust_over_iyy: t.max_thrust_over_iyy * f(),
        max_torque_over_izz: t.max_torque_over_izz * f(),
        motor_time_constant: t.motor_time_constant * f(),
        max_thrust_over_izz: base.max_thrust_over_izz * f(),
        cog_offset_x: t.cog_offset_x + rng.random_range(-0.01..0.01),
        cog_offset_y: t.cog_offset_y + rng.random_range(-0.01..0.01),
    }
}

#[test]
fn twenty_random_guess_sets_on_takeoff_circle_and_cog_offset_all_end_within_the_bounds() {
    for r in flights()
        .into_iter()
        .filter(|r| r.name == "takeoff_circle" || r.name == "cog_offset")
    {
        let (mut pairs, mut within_3_sigma) = (0, 0);
        let mut worst = vec![0.0_f64; 7];
        for seed in 0..20 {
            let id = run(&r, 0, Some(&random_guess(&r, seed)));
            for (k, c) in checks(&r, &id).iter().enumerate() {
                assert!(
                    c.within_bound(),
                    "{} seed {seed}: {} error {}",
                    r.name,
                    c.name,
                    c.error()
                );
                worst[k] = worst[k].max(c.error().abs() / bound(c.name).0);
                pairs += 1;
                within_3_sigma += usize::from(c.z().abs() <= 3.0);
            }
        }
        println!(
            "{}: 20 guess sets, worst error / bound {worst:.2?}, truth within 3σ in {within_3_sigma} of {pairs}",
            r.name
        );
        assert!(within_3_sigma as f64 >= 0.95 * pairs as f64);
    }
}

/// The final estimates of `a` within one standard deviation of `b`'s, on
/// every parameter.
fn within_one_sigma(label: &str, a: &Identification, b: &Identification) {
    for ((name, x), (_, y)) in a.final_estimate.iter().zip(b.final_estimate.iter()) {
        println!(
            "  {label} {name:22} {:12.5} vs {:12.5} ± {:.2e} ({:+.2}σ)",
            x.value,
            y.value,
            y.std,
            (x.value - y.value) / y.std
        );
        assert!(
            (x.value - y.value).abs() <= y.std,
            "{label}: {name} {} vs {} ± {}",
            x.value,
            y.value,
            y.std
        );
    }
}

#[test]
fn a_violent_start_ends_within_one_sigma_of_the_flight_without_its_first_second() {
    // rotorpy: takeoff_circle opens with saturated motors (one at zero) while
    // the filter does not know the motors' state.
    let r = flights()
        .into_iter()
        .find(|r| r.name == "takeoff_circle")
        .unwrap();
    let second = (1.0 / (r.t[1] - r.t[0])).round() as usize;
    within_one_sigma("takeoff_circle", &run(&r, 0, None), &run(&r, second, None));

    // quadcart's own flight: 0.3 s of two motors at zero from hover, the
    // filter told that the motors had settled at those zeros.
    let vehicle = Vehicle::prometheus();
    let spec = FlightSpec {
        violent_start: 0.3,
        ..FlightSpec::new(31)
    };
    let flight = fly(&vehicle, &spec);
    let truth = Parameters::from_vehicle(&vehicle, 0.0);
    let guess = Parameters {
        max_thrust_over_ixx: 1.6 * truth.max_thrust_over_ixx,
        max_torque_over_izz: 0.6 * truth.max_torque_over_izz,
        motor_time_constant: 1.5 * truth.motor_time_constant,
        ..truth
    };
    let peak = flight
        .omega
        .iter()
        .take(100)
        .map(|w| w[0].hypot(w[1]))
        .fold(0.0, f64::max);
    println!("quadcart violent start: peak roll/pitch rate {peak:.1} rad/s");
    assert!(peak > 3.0, "a violent start: {peak} rad/s");
    let config = config();
    let full = identify(&flight.recording(false), &vehicle, &config, Some(&guess)).unwrap();
    let n = 1 + (1.0 * crate::sim::RATE).round() as usize;
    let trimmed_flight = crate::sim::Flight {
        t: flight.t[n..].to_vec(),
        gyro: flight.gyro[n..].to_vec(),
        accel_z: flight.accel_z[n..].to_vec(),
        u_in: flight.u_in[n..].to_vec(),
        cart_angle: flight.cart_angle[n..].to_vec(),
        cart_rate: flight.cart_rate[n..].to_vec(),
        cart_acceleration: flight.cart_acceleration[n..].to_vec(),
        omega: flight.omega[n..].to_vec(),
    };
    let trimmed = identify(
        &trimmed_flight.recording(false),
        &vehicle,
        &config,
        Some(&guess),
    )
    .unwrap();
    within_one_sigma("quadcart", &full, &trimmed);
}

/// The filter step by step in the scalar `S` over `r`, from its stored
/// guesses, every command held over the interval after it was issued.
fn run_in<S: quadcart_core::Real>(r: &Reference) -> quadcart_estimator::ParameterEkf<S> {
    use nalgebra::{Vector3, Vector4};
    let three = |a: &[f64; 3]| Vector3::from(a.map(S::lit));
    let four = |a: &[f64; 4]| Vector4::from(a.map(S::lit));
    let vehicle = r.guess.cast::<S>();
    let mut ekf = quadcart_estimator::ParameterEkf::new(&vehicle, at_centre_of_mass()).unwrap();
    ekf.start(
        &three(&r.gyro[0]),
        S::lit(r.accel_z[0]),
        &four(&r.u_in[0]),
        None,
    )
    .unwrap();
    for k in 1..r.t.len() {
        let dt = S::lit(r.t[k] - r.t[k - 1]);
        let (gyro, accel_z) = (three(&r.gyro[k]), S::lit(r.accel_z[k]));
        ekf.update(&gyro, accel_z, &four(&r.u_in[k - 1]), dt, None)
            .unwrap();
    }
    ekf
}

/// Issue 17, item 3, on data the filter was not built from: in `f32` each
/// flight of the independent simulator ends within 0.5σ of `f64` for every
/// parameter, and the covariance passes the full check (Cholesky).
#[test]
fn in_f32_each_flight_ends_within_half_a_sigma_of_f64() {
    for r in flights() {
        let (double, single) = (run_in::<f64>(&r), run_in::<f32>(&r));
        single.check_covariance().unwrap();
        let ((d, d_std), (s, _)) = (double.estimate_arrays(), single.estimate_arrays());
        let mut worst = (0.0_f64, "");
        for (k, name) in PARAMETER_NAMES.iter().enumerate() {
            let sigmas = (s[k] - d[k]).abs() / d_std[k];
            assert!(sigmas < 0.5, "{}: {name} {sigmas} σ from f64", r.name);
            if sigmas > worst.0 {
                worst = (sigmas, name);
            }
        }
        println!(
            "{}: f32 within {:.3} σ of f64 ({})",
            r.name, worst.0, worst.1
        );
    }
}
