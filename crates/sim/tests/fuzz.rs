//! Fuzzing the scenario and vehicle parsers (issue #15): mutations of the
//! valid default files (a deleted line, a number turned into NaN, infinity,
//! `1e300`, a negative, zero or a string, an unknown key, a duplicated table,
//! truncation, random bytes) and structured random values. Parsing never
//! panics; what parses is valid (a vehicle has a finite, positive mass and a
//! positive definite inertia; a scenario sets up a simulation or names what is
//! wrong); every error is one line that names a field or a position.
//!
//! `PROPTEST_CASES` sets the number of cases of each test (defaults below,
//! about 2 s in all in the test profile on two cores) and
//! `PROPTEST_RNG_SEED` the seed (default [`SEED`](quadcart_test_support::fuzz::SEED), so CI runs the same cases
//! every time). A failure prints the minimal failing input.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use nalgebra::SymmetricEigen;
use proptest::prelude::*;
use quadcart_core::Vehicle;
use quadcart_sim::scenario::DEFAULT_SCENARIO;
use quadcart_sim::{Scenario, Simulation};
use quadcart_test_support::fuzz::config;

/// What replaces a number: values that break arithmetic, and wrong types.
const REPLACEMENTS: [&str; 16] = [
    "nan",
    "inf",
    "-inf",
    "1e300",
    "-1e300",
    "1e-300",
    "-1.0",
    "0",
    "-0.0",
    "0.0",
    "2e9",
    "\"text\"",
    "true",
    "[1, 2]",
    "{}",
    "18446744073709551616",
];

/// One edit of a valid file.
#[derive(Debug, Clone)]
enum Mutation {
    /// Delete line `n` (modulo the line count).
    DeleteLine(usize),
    /// Replace number `n` (modulo the number count) with `REPLACEMENTS[r]`.
    Number(usize, usize),
    /// Scale number `n` by `10^e`.
    Scale(usize, i32),
    /// Insert `unknown = 1` after line `n`.
    UnknownKey(usize),
    /// Repeat table header `n` (modulo the header count) at the end.
    DuplicateTable(usize),
    /// Keep the first `n` bytes (modulo the length, at a character boundary).
    Truncate(usize),
    /// Replace byte range `n..n + len` with random text.
    Splice(usize, String),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        2 => any::<usize>().prop_map(Mutation::DeleteLine),
        4 => (any::<usize>(), 0..REPLACEMENTS.len()).prop_map(|(n, r)| Mutation::Number(n, r)),
        2 => (any::<usize>(), -320i32..320).prop_map(|(n, e)| Mutation::Scale(n, e)),
        1 => any::<usize>().prop_map(Mutation::UnknownKey),
        1 => any::<usize>().prop_map(Mutation::DuplicateTable),
        1 => any::<usize>().prop_map(Mutation::Truncate),
        1 => (any::<usize>(), "\\PC{0,8}").prop_map(|(n, s)| Mutation::Splice(n, s)),
    ]
}

/// Byte ranges of the numbers in `text` (a digit not inside a word, with its
/// sign, fraction and exponent).
fn numbers(text: &str) -> Vec<std::ops::Range<usize>> {
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let starts = bytes[i].is_ascii_digit()
            && (i == 0 || b" =[,-\t".contains(&bytes[i - 1]) && !bytes[..i].ends_with(b"e-"));
        if starts {
            let start = if i > 0 && bytes[i - 1] == b'-' {
                i - 1
            } else {
                i
            };
            let mut end = i;
            while end < bytes.len()
                && (bytes[end].is_ascii_digit() || b".eE+-_".contains(&bytes[end]))
            {
                end += 1;
            }
            out.push(start..end);
            i = end;
        } else {
            i += 1;
        }
    }
    out
}

/// The largest character boundary of `text` at or below `n`.
fn boundary(text: &str, n: usize) -> usize {
    (0..=n.min(text.len()))
        .rev()
        .find(|i| text.is_char_boundary(*i))
        .unwrap_or(0)
}

fn apply(text: &str, mutation: &Mutation) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let spans = numbers(text);
    let headers: Vec<&&str> = lines.iter().filter(|l| l.starts_with('[')).collect();
    let nothing_to_edit = match mutation {
        Mutation::DeleteLine(_) | Mutation::UnknownKey(_) => lines.is_empty(),
        Mutation::Number(..) | Mutation::Scale(..) => spans.is_empty(),
        Mutation::DuplicateTable(_) => headers.is_empty(),
        Mutation::Truncate(_) | Mutation::Splice(..) => false,
    };
    if nothing_to_edit {
        return text.to_owned();
    }
    match mutation {
        Mutation::DeleteLine(n) => {
            let skip = n % lines.len();
            lines
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != skip)
                .map(|(_, l)| format!("{l}\n"))
                .collect()
        }
        Mutation::Number(n, r) => {
            let span = spans[n % spans.len()].clone();
            format!(
                "{}{}{}",
                &text[..span.start],
                REPLACEMENTS[*r],
                &text[span.end..]
            )
        }
        Mutation::Scale(n, e) => {
            let span = spans[n % spans.len()].clone();
            let value: f64 = text[span.clone()].replace('_', "").parse().unwrap_or(1.0);
            let scaled = value * 10f64.powi(*e);
            format!("{}{scaled:e}{}", &text[..span.start], &text[span.end..])
        }
        Mutation::UnknownKey(n) => {
            let at = n % lines.len();
            let mut out: Vec<String> = lines.iter().map(|l| (*l).to_owned()).collect();
            out.insert(at + 1, "unknown = 1".to_owned());
            out.join("\n")
        }
        Mutation::DuplicateTable(n) => {
            let header = headers[n % headers.len()];
            format!("{text}\n{header}\n")
        }
        Mutation::Truncate(n) => text[..boundary(text, n % (text.len() + 1))].to_owned(),
        Mutation::Splice(n, s) => {
            let start = boundary(text, n % (text.len() + 1));
            let end = boundary(text, start + s.len());
            format!("{}{s}{}", &text[..start], &text[end..])
        }
    }
}

/// One non-empty line that names a field (in backticks), a position, or the
/// planner's failure on the mission (a solver status on a segment).
fn check_message(message: &str) -> Result<(), TestCaseError> {
    prop_assert!(!message.trim().is_empty());
    prop_assert!(!message.contains('\n'), "more than one line: {message}");
    prop_assert!(
        message.contains('`')
            || message.contains("line ")
            || message.starts_with("planning the trajectory: "),
        "names nothing: {message}"
    );
    let longest = message
        .split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0);
    prop_assert!(longest <= 20, "a number with {longest} digits: {message}");
    Ok(())
}

/// What a parsed vehicle must be: finite positive mass, positive definite
/// symmetric inertia and finite centre of mass at every cart angle.
fn check_vehicle(v: &Vehicle) -> Result<(), TestCaseError> {
    prop_assert!(v.total_mass().is_finite() && v.total_mass() > 0.0);
    for k in 0..8 {
        let angle = f64::from(k) * std::f64::consts::FRAC_PI_4;
        let properties = v.mass_properties(angle);
        let inertia = properties.inertia;
        prop_assert!(inertia.iter().all(|x| x.is_finite()), "{inertia}");
        prop_assert!(properties.centre_of_mass.iter().all(|x| x.is_finite()));
        prop_assert!((inertia - inertia.transpose()).amax() <= 1e-12 * inertia.amax());
        let eigenvalues = SymmetricEigen::new(inertia).eigenvalues;
        prop_assert!(eigenvalues.min() > 0.0, "{eigenvalues}");
    }
    Ok(())
}

/// Parses `text` as a vehicle and checks the outcome.
fn check_vehicle_text(text: &str) -> Result<(), TestCaseError> {
    match Vehicle::from_toml_str(text, "v.toml") {
        Ok(v) => check_vehicle(&v),
        Err(e) => check_message(&e.to_string()),
    }
    .map_err(|e| with_text(e, text))
}

/// A failure with the file that caused it.
fn with_text(error: TestCaseError, text: &str) -> TestCaseError {
    TestCaseError::fail(format!("{error}\n--- the file ---\n{text}"))
}

/// Parses `text` as a scenario and, if it parses, sets up its simulation.
fn check_scenario_text(text: &str) -> Result<(), TestCaseError> {
    let check = || match Scenario::from_toml_str(text, "s.toml") {
        Ok(s) => match Simulation::new(&s) {
            Ok(sim) => {
                prop_assert!(sim.duration().is_finite() && sim.duration() > 0.0);
                Ok(())
            }
            Err(e) => check_message(&e.to_string()),
        },
        Err(e) => check_message(&e.to_string()),
    };
    check().map_err(|e| with_text(e, text))
}

fn prometheus_toml() -> String {
    Vehicle::prometheus().to_toml_string().unwrap()
}

/// A number for a structured file: ordinary, tiny, huge or non-finite.
fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (-3.0..3.0f64).prop_map(|x| format!("{:e}", 10f64.powf(x))),
        2 => (-3.0..3.0f64).prop_map(|x| format!("{:e}", -(10f64.powf(x)))),
        2 => prop::sample::select(REPLACEMENTS[..11].to_vec()).prop_map(str::to_owned),
    ]
}

fn vector(v: &[String]) -> String {
    format!("[{}]", v.join(", "))
}

/// A vehicle file with random numbers in the preset's layout.
fn structured_vehicle() -> impl Strategy<Value = String> {
    (
        prop::collection::vec(value(), 10),
        prop::collection::vec(prop::collection::vec(value(), 6), 4),
        prop::collection::vec(value(), 12),
        prop::bool::ANY,
    )
        .prop_map(|(body, rotors, cart, with_cart)| {
            let mut text = format!(
                "[body]\nmass = {}\ninertia = [{}, {}, {}]\ncentre_of_mass = {}\n",
                body[0],
                vector(&[body[1].clone(), "0.0".into(), "0.0".into()]),
                vector(&["0.0".into(), body[2].clone(), "0.0".into()]),
                vector(&["0.0".into(), "0.0".into(), body[3].clone()]),
                vector(&body[4..7]),
            );
            let signs = [(1, 1, 1), (1, -1, -1), (-1, -1, 1), (-1, 1, -1)];
            for (r, (sx, sy, direction)) in rotors.iter().zip(signs) {
                text += &format!(
                    "[[rotor]]\nposition = [{sx}{}, {sy}{}, 0.0]\ndirection = {direction}\n\
                     max_thrust = {}\nmax_torque = {}\ntime_constant = {}\n",
                    r[0].trim_start_matches('-'),
                    r[1].trim_start_matches('-'),
                    r[2],
                    r[3],
                    r[4]
                );
            }
            if with_cart {
                text += &format!(
                    "[cart]\nmass = {}\ninertia = [[{}, 0, 0], [0, {}, 0], [0, 0, {}]]\n\
                     ring_centre = {}\nring_axes = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]\nradius = {}\n",
                    cart[0],
                    cart[1],
                    cart[2],
                    cart[3],
                    vector(&cart[4..7]),
                    cart[7]
                );
            }
            text
        })
}

/// A scenario with random rates, IMU noise, durations and limits.
fn structured_scenario() -> impl Strategy<Value = String> {
    (
        prop::collection::vec(value(), 3),
        prop::collection::vec(value(), 4),
        prop::option::of(prop::collection::vec(value(), 2)),
        prop::collection::vec(value(), 4),
    )
        .prop_map(|(rates, imu, durations, other)| {
            let durations = durations.map_or_else(String::new, |d| format!("durations = {}\n", vector(&d)));
            format!(
                "settle = {}\n[trajectory]\nwaypoints = [[0, 0, 1], [1, 0, 1], [1, 1, {}]]\n{durations}\
                 max_speed = {}\nmax_acceleration = {}\n\
                 [rates]\nphysics = {}\nimu = {}\ncontrol = {}\n\
                 [imu]\ngyro_noise_density = {}\naccel_noise_density = {}\n\
                 gyro_bias_random_walk = {}\naccel_bias_random_walk = {}\n",
                other[0], other[1], other[2], other[3], rates[0], rates[1], rates[2], imu[0], imu[1],
                imu[2], imu[3]
            )
        })
}

proptest! {
    #![proptest_config(config(5000))]

    #[test]
    fn mutated_vehicle_files_parse_valid_or_fail_in_one_line(
        mutations in prop::collection::vec(mutation(), 1..4)
    ) {
        let mut text = prometheus_toml();
        for m in &mutations {
            text = apply(&text, m);
        }
        check_vehicle_text(&text)?;
    }

    #[test]
    fn structured_vehicle_files_parse_valid_or_fail_in_one_line(text in structured_vehicle()) {
        check_vehicle_text(&text)?;
    }

    #[test]
    fn random_text_is_no_vehicle_and_no_scenario(text in "\\PC{0,200}") {
        if let Ok(v) = Vehicle::from_toml_str(&text, "v.toml") {
            check_vehicle(&v)?;
        }
        check_scenario_text(&text)?;
    }
}

proptest! {
    #![proptest_config(config(1000))]

    #[test]
    fn mutated_scenario_files_set_up_or_fail_in_one_line(
        mutations in prop::collection::vec(mutation(), 1..4)
    ) {
        let mut text = DEFAULT_SCENARIO.to_owned();
        for m in &mutations {
            text = apply(&text, m);
        }
        check_scenario_text(&text)?;
    }

    #[test]
    fn structured_scenarios_set_up_or_fail_in_one_line(text in structured_scenario()) {
        check_scenario_text(&text)?;
    }
}
