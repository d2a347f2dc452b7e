//! The parameter schemes and topic sets of PX4 on synthetic logs written
//! with `UlogWriter`: each test writes a few seconds of hover with the
//! command topic of one scheme, reads it with `Px4Log::from_ulog`, and checks
//! the normalised commands, the geometry and the assessments against values
//! computed here from what was written.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeMap;

use quadcart_core::ROTOR_COUNT;
use quadcart_estimator::PARAMETER_NAMES;
use quadcart_px4::commands::CommandSource;
use quadcart_px4::crosscheck::cross_check;
use quadcart_px4::geometry::{ASSUMED_ARM_LENGTH, GeometrySource};
use quadcart_px4::identifiability::assess;
use quadcart_px4::{
    FieldKind, Frame, LoadOptions, PX4_QUAD_X, Px4Error, Px4Log, SourceChoice, Topic, TopicId,
    Ulog, UlogWriter,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The header's timestamp, µs since boot.
const START: u64 = 5_000_000;
const IMU_HZ: u64 = 200;
const G: f64 = 9.81;
const TOL: f64 = 1e-12;

/// PX4's `quad_x` mixer (roll, pitch, yaw per motor, PX4 order): Motor1
/// front right CCW, Motor2 rear left CCW, Motor3 front left CW, Motor4 rear
/// right CW; roll and pitch ±1/√2, the rotors' unit bearings (PX4 1.15's
/// allocation of the real reference flight matches it to 4e-4).
const QUAD_X_MIXER: [[f64; 3]; 4] = [[-H, H, 1.0], [H, -H, 1.0], [H, H, -1.0], [-H, -H, -1.0]];

/// `1/√2`.
const H: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// Commands as written: (µs from the log start, one value per PX4 motor).
type Written = Vec<(i64, [f64; ROTOR_COUNT])>;

/// `v` as a `float` field stores it.
fn f32v(v: f64) -> f64 {
    f64::from(v as f32)
}

fn ints(w: &mut UlogWriter, params: &[(&str, i32)]) {
    for &(name, value) in params {
        w.parameter_i32(name, value);
    }
}

fn floats(w: &mut UlogWriter, params: &[(&str, f32)]) {
    for &(name, value) in params {
        w.parameter_f32(name, value);
    }
}

/// `sensor_combined` at 200 Hz for `seconds`, hovering (FRD accel `(0, 0,
/// −g)`) with body rates `gyro(t)` (FRD).
fn imu(w: &mut UlogWriter, seconds: u64, mut gyro: impl FnMut(f64) -> [f64; 3]) {
    let id = w
        .topic(
            "sensor_combined",
            0,
            &[
                ("gyro_rad", FieldKind::F32, 3),
                ("accelerometer_m_s2", FieldKind::F32, 3),
            ],
        )
        .unwrap();
    for k in 0..seconds * IMU_HZ {
        let t_us = k * 1_000_000 / IMU_HZ;
        let g = gyro(t_us as f64 * 1e-6);
        w.push(id, START + t_us, &[g[0], g[1], g[2], 0.0, 0.0, -G])
            .unwrap();
    }
}

/// A hover log: still IMU for `seconds`, no parameters.
fn bare(seconds: u64) -> UlogWriter {
    let mut w = UlogWriter::new(START);
    imu(&mut w, seconds, |_| [0.0; 3]);
    w
}

/// [`bare`] of a generic quad X (`SYS_AUTOSTART` 4001).
fn hover(seconds: u64) -> UlogWriter {
    let mut w = bare(seconds);
    w.parameter_i32("SYS_AUTOSTART", 4001);
    w
}

/// Pushes `row(k, t)` to `id` at `hz` for `seconds`, the first at
/// `offset_us` from the start; returns the samples as stored (f32).
fn series(
    w: &mut UlogWriter,
    id: TopicId,
    hz: u64,
    seconds: u64,
    offset_us: u64,
    mut row: impl FnMut(usize, f64) -> Vec<f64>,
) -> Vec<(i64, Vec<f64>)> {
    (0..hz * seconds)
        .map(|k| {
            let t_us = offset_us + k * 1_000_000 / hz;
            let values = row(k as usize, t_us as f64 * 1e-6);
            w.push(id, START + t_us, &values).unwrap();
            (t_us as i64, values.into_iter().map(f32v).collect())
        })
        .collect()
}

fn load(w: &UlogWriter, options: &LoadOptions) -> Result<Px4Log, Px4Error> {
    Px4Log::from_ulog(Ulog::from_bytes(&w.to_bytes(), None)?, "<test>", options)
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// `log.commands` are `want` (PX4 order) and `log.u_in` holds them by the
/// last command at or before each IMU sample, in quadcart order `order`.
fn assert_commands(log: &Px4Log, want: &Written, order: [usize; ROTOR_COUNT]) {
    let t: Vec<i64> = want.iter().map(|w| w.0).collect();
    assert_eq!(log.commands.t_us, t);
    for (k, (got, (_, expected))) in log.commands.u.iter().zip(want).enumerate() {
        for j in 0..ROTOR_COUNT {
            assert!(
                close(got[j], expected[j], TOL),
                "command {k}, motor {j}: {} vs {}",
                got[j],
                expected[j]
            );
        }
    }
    assert_eq!(log.motor_order, order);
    assert_eq!(log.u_in.len(), log.t_us.len());
    for (k, &tk) in log.t_us.iter().enumerate() {
        let n = want.iter().filter(|w| w.0 <= tk).count();
        assert!(n > 0, "IMU sample {k} at {tk} µs before the first command");
        let row = want[n - 1].1;
        for i in 0..ROTOR_COUNT {
            assert!(
                close(log.u_in[k][i], row[order[i]], TOL),
                "IMU {k}, rotor {i}: {} vs {}",
                log.u_in[k][i],
                row[order[i]]
            );
        }
    }
}

// ------------------------------------------------------------ actuator_outputs

const OUTPUTS: &[(&str, FieldKind, usize)] = &[
    ("noutputs", FieldKind::U32, 1),
    ("output", FieldKind::F32, 16),
];

/// A PWM value of channel `c` (0-based) at sample `k`: 1000-1960 µs,
/// different per channel, crossing every limit used here.
fn pwm(c: usize, k: usize) -> f64 {
    1000.0 + ((k * (7 + 3 * c) + 100 * c) % 961) as f64
}

/// `actuator_outputs` instance `multi_id` at 50 Hz for `seconds`, channel
/// `c` at `value(c, k)`; returns the samples as stored.
fn outputs(
    w: &mut UlogWriter,
    multi_id: u8,
    seconds: u64,
    value: impl Fn(usize, usize) -> f64,
) -> Vec<(i64, Vec<f64>)> {
    let id = w.topic("actuator_outputs", multi_id, OUTPUTS).unwrap();
    series(w, id, 50, seconds, 0, |k, _| {
        std::iter::once(8.0)
            .chain((0..16).map(|c| value(c, k)))
            .collect()
    })
}

/// Per PX4 motor, `clip((out − min) / (max − min), 0, 1)` of its channel.
fn normalised(
    written: &[(i64, Vec<f64>)],
    channels: [usize; ROTOR_COUNT],
    limits: [(f64, f64); ROTOR_COUNT],
) -> Written {
    written
        .iter()
        .map(|(t, v)| {
            (
                *t,
                std::array::from_fn(|j| {
                    let (low, high) = limits[j];
                    ((v[1 + channels[j]] - low) / (high - low)).clamp(0.0, 1.0)
                }),
            )
        })
        .collect()
}

fn output_map(log: &Px4Log) -> (u8, &quadcart_px4::outputs::OutputMap) {
    match &log.commands.source {
        CommandSource::ActuatorOutputs { instance, map } => (*instance, map),
        other => panic!("expected actuator_outputs, got {other:?}"),
    }
}

#[test]
fn px4_113_functions_permuted_with_per_channel_limits() {
    const FUNC: [i32; 8] = [103, 101, 104, 102, 201, 0, 0, 0];
    const MIN: [i32; 4] = [1100, 1050, 1000, 1200];
    const MAX: [i32; 4] = [1900, 1950, 2000, 1800];
    let mut w = hover(3);
    for n in 1..=8 {
        w.parameter_i32(&format!("PWM_MAIN_FUNC{n}"), FUNC[n - 1]);
    }
    for n in 1..=4 {
        w.parameter_i32(&format!("PWM_MAIN_MIN{n}"), MIN[n - 1]);
        w.parameter_i32(&format!("PWM_MAIN_MAX{n}"), MAX[n - 1]);
    }
    // Fallbacks that must not be used.
    ints(
        &mut w,
        &[
            ("PWM_MAIN_MIN", 1300),
            ("PWM_MAIN_MAX", 1700),
            ("PWM_MIN", 1400),
            ("PWM_MAX", 1600),
        ],
    );
    let written = outputs(&mut w, 0, 3, pwm);

    // Motor j is on the channel whose function is 101 + j.
    let channels: [usize; 4] =
        std::array::from_fn(|j| FUNC.iter().position(|&f| f == 101 + j as i32).unwrap());
    assert_eq!(channels, [1, 3, 0, 2]);
    let limits = channels.map(|c| (f64::from(MIN[c]), f64::from(MAX[c])));
    let want = normalised(&written, channels, limits);
    // The values cross the limits: clipping is exercised at both ends.
    assert!(want.iter().any(|(_, u)| u.contains(&0.0)));
    assert!(want.iter().any(|(_, u)| u.contains(&1.0)));

    let options = LoadOptions {
        motor_order: Some(PX4_QUAD_X),
        ..LoadOptions::default()
    };
    let log = load(&w, &options).unwrap();
    assert_commands(&log, &want, [2, 0, 3, 1]);
    let (instance, map) = output_map(&log);
    assert_eq!(instance, 0);
    assert_eq!(map.group, "PWM_MAIN");
    assert!(map.by_function);
    assert_eq!(map.channels, channels.to_vec());
    assert_eq!(map.limits, limits.to_vec());
    assert_eq!(map.limit_sources[0], "PWM_MAIN_MIN2/PWM_MAIN_MAX2");
    assert!(log.commands.source.is_per_motor());
}

#[test]
fn aux_functions_pick_the_driving_instance() {
    const MIN: [i32; 4] = [1100, 1120, 1140, 1160];
    const MAX: [i32; 4] = [1900, 1880, 1860, 1840];
    for constant_main in [true, false] {
        let mut w = hover(3);
        for n in 1..=8 {
            w.parameter_i32(&format!("PWM_MAIN_FUNC{n}"), 0);
            w.parameter_i32(&format!("PWM_MAIN_MIN{n}"), 1000);
            w.parameter_i32(&format!("PWM_MAIN_MAX{n}"), 2000);
        }
        for n in 1..=4 {
            w.parameter_i32(&format!("PWM_AUX_FUNC{n}"), 100 + n as i32);
            w.parameter_i32(&format!("PWM_AUX_MIN{n}"), MIN[n - 1]);
            w.parameter_i32(&format!("PWM_AUX_MAX{n}"), MAX[n - 1]);
        }
        if constant_main {
            outputs(&mut w, 0, 3, |_, _| 1500.0);
        } else {
            // Subscribed, never published.
            w.topic("actuator_outputs", 0, OUTPUTS).unwrap();
        }
        let written = outputs(&mut w, 1, 3, pwm);
        let limits = std::array::from_fn(|j| (f64::from(MIN[j]), f64::from(MAX[j])));
        let want = normalised(&written, [0, 1, 2, 3], limits);

        let log = load(&w, &LoadOptions::default()).unwrap();
        assert_commands(&log, &want, [0, 1, 2, 3]);
        let (instance, map) = output_map(&log);
        assert_eq!(instance, 1, "constant instance 0: {constant_main}");
        assert_eq!(map.group, "PWM_AUX");
        assert_eq!(map.limits, limits.to_vec());
        assert!(matches!(
            log.commands.source,
            CommandSource::ActuatorOutputs { instance: 1, .. }
        ));
    }
}

#[test]
fn unset_channel_limits_fall_back_to_the_group() {
    // The FMU v5 log of the issue: every PWM_MAIN_MINn/MAXn is −1.
    let mut w = hover(3);
    for n in 1..=8 {
        if n <= 4 {
            w.parameter_i32(&format!("PWM_MAIN_FUNC{n}"), 100 + n);
        }
        w.parameter_i32(&format!("PWM_MAIN_MIN{n}"), -1);
        w.parameter_i32(&format!("PWM_MAIN_MAX{n}"), -1);
    }
    ints(
        &mut w,
        &[
            ("PWM_MAIN_MIN", 1230),
            ("PWM_MAIN_MAX", 1950),
            ("PWM_MIN", 1000),
            ("PWM_MAX", 2000),
        ],
    );
    let written = outputs(&mut w, 0, 3, pwm);
    let want = normalised(&written, [0, 1, 2, 3], [(1230.0, 1950.0); 4]);
    let log = load(&w, &LoadOptions::default()).unwrap();
    assert_commands(&log, &want, [0, 1, 2, 3]);
    let (_, map) = output_map(&log);
    assert_eq!(map.limits, vec![(1230.0, 1950.0); 4]);
    assert!(map.by_function);
    assert_eq!(map.limit_sources[2], "PWM_MAIN_MIN/PWM_MAIN_MAX");
}

#[test]
fn legacy_mixer_order_and_global_limits() {
    // PX4 1.11: no functions, per-channel limits unset, PWM_MIN/PWM_MAX.
    let mut w = hover(3);
    for n in 1..=8 {
        w.parameter_i32(&format!("PWM_MAIN_MIN{n}"), -1);
        w.parameter_i32(&format!("PWM_MAIN_MAX{n}"), -1);
    }
    ints(&mut w, &[("PWM_MIN", 1075), ("PWM_MAX", 1925)]);
    let written = outputs(&mut w, 0, 3, pwm);
    let want = normalised(&written, [0, 1, 2, 3], [(1075.0, 1925.0); 4]);
    let log = load(&w, &LoadOptions::default()).unwrap();
    assert_commands(&log, &want, [0, 1, 2, 3]);
    let (_, map) = output_map(&log);
    assert!(!map.by_function);
    assert_eq!(map.channels, vec![0, 1, 2, 3]);
    assert_eq!(map.limits, vec![(1075.0, 1925.0); 4]);
    assert_eq!(map.limit_sources[0], "PWM_MIN/PWM_MAX");

    // No parameters at all: 1000/2000 µs.
    let mut w = hover(3);
    let written = outputs(&mut w, 0, 3, pwm);
    let want = normalised(&written, [0, 1, 2, 3], [(1000.0, 2000.0); 4]);
    let log = load(&w, &LoadOptions::default()).unwrap();
    assert_commands(&log, &want, [0, 1, 2, 3]);
    assert_eq!(output_map(&log).1.limits, vec![(1000.0, 2000.0); 4]);

    // pwm_limits overrides the parameters.
    let options = LoadOptions {
        pwm_limits: Some((1100.0, 1900.0)),
        ..LoadOptions::default()
    };
    let log = load(&w, &options).unwrap();
    let want = normalised(&written, [0, 1, 2, 3], [(1100.0, 1900.0); 4]);
    assert_commands(&log, &want, [0, 1, 2, 3]);
    assert_eq!(output_map(&log).1.group, "pwm_limits");
}

#[test]
fn partial_assignment_and_bad_limits_are_errors() {
    let mut w = hover(2);
    for n in 1..=3 {
        w.parameter_i32(&format!("PWM_MAIN_FUNC{n}"), 100 + n);
    }
    w.parameter_i32("PWM_MAIN_FUNC4", 0);
    outputs(&mut w, 0, 2, pwm);
    match load(&w, &LoadOptions::default()) {
        Err(Px4Error::Missing { what }) => {
            assert!(what.contains("Motor4"), "{what}");
            assert!(!what.contains("Motor1"), "{what}");
        }
        other => panic!("expected Missing naming Motor4, got {other:?}"),
    }

    // Channel 3: max < min.
    let mut w = hover(2);
    for n in 1..=4 {
        w.parameter_i32(&format!("PWM_MAIN_FUNC{n}"), 100 + n);
    }
    ints(&mut w, &[("PWM_MAIN_MIN3", 1900), ("PWM_MAIN_MAX3", 1100)]);
    outputs(&mut w, 0, 2, pwm);
    match load(&w, &LoadOptions::default()) {
        Err(Px4Error::Parameter { name, reason }) => {
            assert_eq!(name, "PWM_MAIN_MIN3/PWM_MAIN_MAX3");
            assert!(reason.contains("channel 3"), "{reason}");
        }
        other => panic!("expected Parameter, got {other:?}"),
    }

    // Channel 1: the minimum set to the default maximum (max = min after
    // the fallbacks).
    let mut w = hover(2);
    ints(&mut w, &[("PWM_MAIN_MIN1", 2000)]);
    outputs(&mut w, 0, 2, pwm);
    match load(&w, &LoadOptions::default()) {
        Err(Px4Error::Parameter { name, .. }) => assert!(name.contains("PWM_MAIN_MIN1"), "{name}"),
        other => panic!("expected Parameter, got {other:?}"),
    }
}

// ------------------------------------------------------------- actuator_motors

/// `x` with `f x² + (1 − f) x = clip(t, 0, 1)`, by bisection (NaN is 0).
fn signal(t: f64, f: f64) -> f64 {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f * mid * mid + (1.0 - f) * mid < t {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

const MOTORS: &[(&str, FieldKind, usize)] = &[("control", FieldKind::F32, 12)];

/// `actuator_motors` at `hz` for `seconds` with `u(j, k, t)` for motor `j`
/// (NaN for the unused 8).
fn motors(
    w: &mut UlogWriter,
    hz: u64,
    seconds: u64,
    u: impl Fn(usize, usize, f64) -> f64,
) -> Written {
    let id = w.topic("actuator_motors", 0, MOTORS).unwrap();
    series(w, id, hz, seconds, 0, |k, t| {
        (0..12)
            .map(|j| if j < 4 { u(j, k, t) } else { f64::NAN })
            .collect()
    })
    .into_iter()
    .map(|(t, v)| (t, std::array::from_fn(|j| v[j])))
    .collect()
}

#[test]
fn actuator_motors_invert_the_thrust_model() {
    let mut w = hover(3);
    floats(&mut w, &[("THR_MDL_FAC", 0.3)]);
    let thrust = motors(&mut w, 50, 3, |j, k, _| match (k + j) % 9 {
        0 => f64::NAN,
        1 => -0.1,
        2 => 1.2,
        _ => 0.05 + 0.1 * ((k * (j + 2)) % 10) as f64,
    });
    // actuator_outputs too: actuator_motors comes first.
    outputs(&mut w, 0, 3, pwm);
    let f = f32v(0.3);
    let want: Written = thrust
        .iter()
        .map(|(t, v)| (*t, v.map(|x| signal(x, f))))
        .collect();
    let log = load(&w, &LoadOptions::default()).unwrap();
    assert_eq!(log.commands.source, CommandSource::ActuatorMotors);
    assert!(log.commands.source.is_per_motor());
    assert_eq!(log.commands.thrust_model_factor, f);
    assert_commands(&log, &want, [0, 1, 2, 3]);
    let forced = LoadOptions {
        source: SourceChoice::ActuatorOutputs,
        ..LoadOptions::default()
    };
    let outputs_log = load(&w, &forced).unwrap();
    assert_eq!(outputs_log.commands.source.name(), "actuator_outputs");
    // The thrust curve of the signals is the thrust written.
    for ((_, t), u) in thrust.iter().zip(&log.commands.u) {
        for j in 0..4 {
            let x = u[j];
            if t[j].is_nan() {
                assert_eq!(x, 0.0);
            } else {
                assert!(close(
                    f * x * x + (1.0 - f) * x,
                    t[j].clamp(0.0, 1.0),
                    1e-12
                ));
            }
        }
    }
}

// ------------------------------------------------- mixed from torque and thrust

/// Thrust and FRD roll, pitch, yaw torque of sample `k`: none, each axis
/// alone, a mix and a saturating roll.
fn setting(k: usize) -> (f64, [f64; 3]) {
    match k % 6 {
        0 => (0.5, [0.0; 3]),
        1 => (0.45, [0.1, 0.0, 0.0]),
        2 => (0.55, [0.0, 0.08, 0.0]),
        3 => (0.5, [0.0, 0.0, 0.05]),
        4 => (0.6, [-0.05, 0.03, -0.02]),
        _ => (0.95, [0.2, 0.0, 0.0]),
    }
}

/// The quad X mixer on stored values, clipped, through the thrust model.
fn mixed(thrust: f64, torque: [f64; 3], f: f64) -> [f64; 4] {
    std::array::from_fn(|j| {
        let t = thrust + (0..3).map(|a| torque[a] * QUAD_X_MIXER[j][a]).sum::<f64>();
        signal(t, f)
    })
}

/// CA_ROTOR* of a symmetric quad X (FRD, PX4's motor order).
fn quad_x_rotors(w: &mut UlogWriter) {
    const P: [(f32, f32, f32); 4] = [
        (0.15, 0.15, 0.05),
        (-0.15, -0.15, 0.05),
        (0.15, -0.15, -0.05),
        (-0.15, 0.15, -0.05),
    ];
    w.parameter_i32("CA_ROTOR_COUNT", 4);
    for (j, (px, py, km)) in P.into_iter().enumerate() {
        w.parameter_f32(&format!("CA_ROTOR{j}_PX"), px);
        w.parameter_f32(&format!("CA_ROTOR{j}_PY"), py);
        w.parameter_f32(&format!("CA_ROTOR{j}_KM"), km);
    }
}

/// The motor directions the mixer must give for each `setting`.
fn assert_mixer_directions(log: &Px4Log) {
    let u = &log.commands.u;
    let at = |phase: usize| u[phase];
    let none = at(0);
    assert!(none.iter().all(|&x| close(x, f32v(0.5), TOL)), "{none:?}");
    // Positive roll (right side down): the left rotors Motor2 and Motor3.
    let roll = at(1);
    assert!(roll[1] > roll[0] && roll[2] > roll[3], "{roll:?}");
    // Positive pitch (nose up): the front rotors Motor1 and Motor3.
    let pitch = at(2);
    assert!(pitch[0] > pitch[1] && pitch[2] > pitch[3], "{pitch:?}");
    // Positive yaw (clockwise from above): the CCW rotors Motor1 and Motor2.
    let yaw = at(3);
    assert!(yaw[0] > yaw[2] && yaw[1] > yaw[3], "{yaw:?}");
    // Saturated: clipped to [0, 1].
    assert!(at(5).contains(&1.0));
}

#[test]
fn actuator_controls_through_the_quad_x_mixer() {
    for ca_rotors in [true, false] {
        let mut w = bare(2);
        if ca_rotors {
            quad_x_rotors(&mut w);
        } else {
            w.parameter_i32("SYS_AUTOSTART", 4001);
        }
        let id = w
            .topic("actuator_controls_0", 0, &[("control", FieldKind::F32, 8)])
            .unwrap();
        let written = series(&mut w, id, 50, 2, 0, |k, _| {
            let (thrust, [r, p, y]) = setting(k);
            vec![r, p, y, thrust, 0.0, 0.0, 0.0, -1.0]
        });
        let want: Written = written
            .iter()
            .map(|(t, v)| (*t, mixed(v[3], [v[0], v[1], v[2]], 0.0)))
            .collect();
        let log = load(&w, &LoadOptions::default()).unwrap();
        assert_eq!(log.commands.source, CommandSource::ActuatorControls);
        assert!(!log.commands.source.is_per_motor());
        assert_commands(&log, &want, [0, 1, 2, 3]);
        assert_mixer_directions(&log);
    }
}

#[test]
fn setpoints_through_the_quad_x_mixer() {
    for factor in [0.0_f32, 0.3] {
        let mut w = hover(2);
        quad_x_rotors(&mut w);
        floats(&mut w, &[("THR_MDL_FAC", factor)]);
        let xyz = &[("xyz", FieldKind::F32, 3)];
        let thrust_id = w.topic("vehicle_thrust_setpoint", 0, xyz).unwrap();
        let torque_id = w.topic("vehicle_torque_setpoint", 0, xyz).unwrap();
        let torques = series(&mut w, torque_id, 50, 2, 0, |k, _| setting(k).1.to_vec());
        // Each thrust 0.5 ms after its torque: the latest torque at or before.
        let thrusts = series(&mut w, thrust_id, 50, 2, 500, |k, _| {
            vec![0.0, 0.0, -setting(k).0]
        });
        let want: Written = thrusts
            .iter()
            .zip(&torques)
            .map(|((t, v), (_, q))| (*t, mixed(-v[2], [q[0], q[1], q[2]], f64::from(factor))))
            .collect();
        let log = load(&w, &LoadOptions::default()).unwrap();
        assert_eq!(log.commands.source, CommandSource::Setpoints);
        assert!(!log.commands.source.is_per_motor());
        assert_eq!(
            log.t_us[0], 5000,
            "the IMU sample before the first command is dropped"
        );
        assert_commands(&log, &want, [0, 1, 2, 3]);
        if factor == 0.0 {
            assert_mixer_directions(&log);
        }
    }
}

// -------------------------------------------------------------------- geometry

/// A loadable log (actuator_motors at hover) with `params`.
fn geometry_log(ints_: &[(&str, i32)], floats_: &[(&str, f32)]) -> Result<Px4Log, Px4Error> {
    let mut w = bare(1);
    ints(&mut w, ints_);
    floats(&mut w, floats_);
    motors(&mut w, 50, 1, |_, _, _| 0.5);
    load(&w, &LoadOptions::default())
}

#[test]
fn control_allocation_geometry_in_flu() {
    const PX: [f32; 4] = [0.2, -0.18, 0.17, -0.21];
    const PY: [f32; 4] = [0.19, -0.2, -0.16, 0.22];
    const PZ: [f32; 4] = [-0.01, 0.0, 0.02, 0.0];
    const KM: [f32; 4] = [0.05, 0.04, -0.05, -0.06];
    let mut fl = Vec::new();
    let names: Vec<[String; 4]> = (0..4)
        .map(|j| ["PX", "PY", "PZ", "KM"].map(|s| format!("CA_ROTOR{j}_{s}")))
        .collect();
    for j in 0..4 {
        for (name, value) in names[j].iter().zip([PX[j], PY[j], PZ[j], KM[j]]) {
            fl.push((name.as_str(), value));
        }
    }
    // Rotor 3's thrust axis tilted forward (FRD (0.1, 0, −1)).
    fl.push(("CA_ROTOR3_AX", 0.1));
    fl.push(("CA_ROTOR3_AZ", -1.0));
    let log = geometry_log(&[("CA_ROTOR_COUNT", 4), ("SYS_AUTOSTART", 6001)], &fl).unwrap();
    let g = &log.geometry;
    assert_eq!(g.source, GeometrySource::ControlAllocation);
    assert!(g.is_measured());
    for (j, r) in g.rotors.iter().enumerate() {
        let frd = [PX[j], PY[j], PZ[j]].map(f64::from);
        assert_eq!(
            [r.position.x, r.position.y, r.position.z],
            [frd[0], -frd[1], -frd[2]],
            "rotor {j}"
        );
        assert_eq!(r.direction, -f64::from(KM[j]).signum(), "rotor {j}");
        assert_eq!(r.moment_ratio, f64::from(KM[j]).abs());
    }
    assert_eq!(
        [g.rotors[0].axis.x, g.rotors[0].axis.y, g.rotors[0].axis.z],
        [0.0, 0.0, 1.0]
    );
    let ax = f32v(0.1);
    let n = ax.hypot(1.0);
    let a = g.rotors[3].axis;
    assert!(close(a.x, ax / n, TOL) && a.y == 0.0 && close(a.z, 1.0 / n, TOL));
    assert!(g.has_tilted_rotors());
    // Uneven, but a quad X in PX4's order and spins: the report's vehicle type.
    assert_eq!(g.layout(), Some(Frame::QuadX));
    // The same bearings with every spin reversed are a quad H; two rotors
    // swapped are no standard layout.
    let mut reversed = g.clone();
    for r in &mut reversed.rotors {
        r.direction = -r.direction;
    }
    assert_eq!(reversed.layout(), Some(Frame::QuadH));
    let mut swapped = g.clone();
    swapped.rotors.swap(0, 2);
    assert_eq!(swapped.layout(), None);
}

#[test]
fn standard_layouts_and_unsupported_frames() {
    let h = std::f64::consts::FRAC_1_SQRT_2 * ASSUMED_ARM_LENGTH;
    let a = ASSUMED_ARM_LENGTH;
    let cases = [
        (
            4001,
            Frame::QuadX,
            // front right, rear left, front left, rear right (FLU).
            [[h, -h], [-h, h], [h, h], [-h, -h]],
        ),
        (
            5001,
            Frame::QuadPlus,
            // right, left, front, rear.
            [[0.0, -a], [0.0, a], [a, 0.0], [-a, 0.0]],
        ),
    ];
    for (autostart, frame, positions) in cases {
        let log = geometry_log(&[("SYS_AUTOSTART", autostart)], &[]).unwrap();
        let g = &log.geometry;
        assert_eq!(
            g.source,
            GeometrySource::Standard {
                frame,
                autostart: Some(i64::from(autostart))
            }
        );
        assert!(!g.is_measured());
        assert_eq!(g.layout(), Some(frame));
        for (j, r) in g.rotors.iter().enumerate() {
            assert!(
                close(r.position.x, positions[j][0], TOL)
                    && close(r.position.y, positions[j][1], TOL)
                    && r.position.z == 0.0,
                "{autostart}, rotor {j}: {:?}",
                r.position
            );
        }
        // Motors 1 and 2 CCW (direction −1), 3 and 4 CW.
        let directions: Vec<f64> = g.rotors.iter().map(|r| r.direction).collect();
        assert_eq!(directions, [-1.0, -1.0, 1.0, 1.0], "{autostart}");
    }

    match geometry_log(&[("SYS_AUTOSTART", 6001)], &[]) {
        Err(Px4Error::Missing { what }) => assert!(what.contains("6001"), "{what}"),
        other => panic!("expected Missing for a hexa, got {other:?}"),
    }
    match geometry_log(&[], &[]) {
        Err(Px4Error::Missing { what }) => assert!(what.contains("absent"), "{what}"),
        other => panic!("expected Missing without any airframe, got {other:?}"),
    }
    match geometry_log(&[("CA_ROTOR_COUNT", 6), ("SYS_AUTOSTART", 4001)], &[]) {
        Err(Px4Error::Missing { what }) => assert!(what.contains("6 rotors"), "{what}"),
        other => panic!("expected Missing for 6 rotors, got {other:?}"),
    }
}

// ---------------------------------------------------------------- cross-checks

/// Distinct, uncorrelated per-motor commands around hover.
fn wobble(j: usize, t: f64) -> f64 {
    const F: [f64; 4] = [1.0, 1.7, 2.3, 3.1];
    0.5 + 0.1 * (std::f64::consts::TAU * F[j] * t + j as f64).sin()
}

/// `esc_status` at 50 Hz, 5 ms after each command: ESC `i` reports
/// `rpm(i, u)` of the commands `u` (PX4 order) then in force, and
/// `esc[i].actuator_function` when given. `UlogWriter` writes no nested
/// formats, so the topic is added to the parsed log with the names the
/// reader gives nested fields (`esc[i].esc_rpm`).
fn add_esc(
    log: &mut Px4Log,
    written: &Written,
    functions: Option<[f64; 4]>,
    rpm: impl Fn(usize, &[f64; 4], usize) -> f64,
) {
    let mut fields = BTreeMap::new();
    for i in 0..4 {
        let column = written
            .iter()
            .enumerate()
            .map(|(k, (_, u))| rpm(i, u, k))
            .collect();
        fields.insert(format!("esc[{i}].esc_rpm"), column);
        if let Some(f) = functions {
            fields.insert(
                format!("esc[{i}].actuator_function"),
                vec![f[i]; written.len()],
            );
        }
    }
    log.ulog.topics.push(Topic {
        name: "esc_status".to_owned(),
        multi_id: 0,
        timestamp: written
            .iter()
            .map(|(t, _)| START + *t as u64 + 5000)
            .collect(),
        fields,
    });
}

#[test]
fn esc_rpm_cross_check() {
    let mut w = hover(3);
    let written = motors(&mut w, 50, 3, |j, _, t| wobble(j, t));
    let base = load(&w, &LoadOptions::default()).unwrap();
    let rows = 0..base.t.len();
    let proportional = |u: f64, k: usize| 800.0 + 9000.0 * u + (k % 3) as f64;
    let esc_of = |mutate: &dyn Fn(&mut Px4Log)| {
        let mut log = base.clone();
        mutate(&mut log);
        cross_check(&log, rows.clone())
            .esc
            .expect("esc_status has RPM")
    };

    // ESC i is motor i.
    let check = esc_of(&|log| add_esc(log, &written, None, |i, u, k| proportional(u[i], k)));
    assert!(check.matches, "{check:?}");
    assert!(check.correlation.iter().all(|&c| c > 0.99), "{check:?}");
    assert!(check.samples > 100);

    // ESC i drives the motor its actuator_function names.
    let perm = [2, 0, 3, 1];
    let functions = perm.map(|m| 101.0 + m as f64);
    let check = esc_of(&|log| {
        add_esc(log, &written, Some(functions), |i, u, k| {
            proportional(u[perm[i]], k)
        });
    });
    assert!(check.matches, "{check:?}");

    // Anti-correlated.
    let check = esc_of(&|log| add_esc(log, &written, None, |i, u, _| 9800.0 - 9000.0 * u[i]));
    assert!(!check.matches, "{check:?}");
    assert!(check.correlation.iter().all(|&c| c < -0.99), "{check:?}");

    // Shuffled: ESC i reports motor i + 1.
    let check = esc_of(&|log| {
        add_esc(log, &written, None, |i, u, k| {
            proportional(u[(i + 1) % 4], k)
        });
    });
    assert!(!check.matches, "{check:?}");

    // The same permutation without actuator_function: no match either.
    let check = esc_of(&|log| {
        add_esc(log, &written, None, |i, u, k| proportional(u[perm[i]], k));
    });
    assert!(!check.matches, "{check:?}");
}

#[test]
fn hover_thrust_estimate_cross_check() {
    for factor in [0.0_f32, 0.3] {
        let mut w = hover(3);
        floats(&mut w, &[("THR_MDL_FAC", factor)]);
        motors(&mut w, 50, 3, |_, _, _| 0.5);
        let id = w
            .topic(
                "hover_thrust_estimate",
                0,
                &[
                    ("hover_thrust", FieldKind::F32, 1),
                    ("valid", FieldKind::Bool, 1),
                ],
            )
            .unwrap();
        // 10 Hz: 0.5 valid in the first 2 s (every third sample 0.8 and
        // invalid), 0.3 valid after the window.
        series(&mut w, id, 10, 3, 0, |k, t| {
            if t >= 2.0 {
                vec![0.3, 1.0]
            } else if k % 3 == 2 {
                vec![0.8, 0.0]
            } else {
                vec![0.5, 1.0]
            }
        });
        let log = load(&w, &LoadOptions::default()).unwrap();
        let end = log.t.partition_point(|&t| t < 2.0);
        let hover = cross_check(&log, 0..end).hover_thrust.unwrap();
        assert_eq!(hover.hover_thrust, 0.5);
        assert_eq!(hover.samples, 14);
        let x = signal(0.5, f64::from(factor));
        assert!(close(hover.signal, x, TOL));
        let expected = G / (4.0 * x * x);
        assert!(
            close(hover.max_thrust_over_mass, expected, 1e-9),
            "{} vs {expected}",
            hover.max_thrust_over_mass
        );
        if factor == 0.0 {
            assert!(close(hover.max_thrust_over_mass, 9.81 / (4.0 * 0.25), 1e-9));
        }
    }
}

// ------------------------------------------------------------- identifiability

/// A 4 s log with roll, pitch and yaw excitation (amplitude `amplitude`
/// rad/s) plus white gyro noise, and per-motor commands at `command_hz`.
fn excited(command_hz: u64, amplitude: f64, ca_rotors: bool, source: &str) -> Px4Log {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let tau = std::f64::consts::TAU;
    let mut w = UlogWriter::new(START);
    imu(&mut w, 4, |t| {
        let noise =
            |rng: &mut ChaCha8Rng| 0.002 * 3.0_f64.sqrt() * (2.0 * rng.random::<f64>() - 1.0);
        [
            amplitude * (tau * 1.5 * t).sin() + noise(&mut rng),
            amplitude * (tau * 2.1 * t + 1.0).sin() + noise(&mut rng),
            amplitude * (tau * 0.9 * t + 2.0).sin() + noise(&mut rng),
        ]
    });
    if ca_rotors {
        quad_x_rotors(&mut w);
    } else {
        w.parameter_i32("SYS_AUTOSTART", 4001);
    }
    match source {
        "actuator_motors" => {
            motors(&mut w, command_hz, 4, |j, _, t| wobble(j, t));
        }
        _ => {
            let xyz = &[("xyz", FieldKind::F32, 3)];
            let thrust = w.topic("vehicle_thrust_setpoint", 0, xyz).unwrap();
            let torque = w.topic("vehicle_torque_setpoint", 0, xyz).unwrap();
            series(&mut w, torque, command_hz, 4, 0, |_, t| {
                vec![0.05 * (tau * t).sin(), 0.0, 0.0]
            });
            series(&mut w, thrust, command_hz, 4, 0, |_, _| {
                vec![0.0, 0.0, -0.5]
            });
        }
    }
    load(&w, &LoadOptions::default()).unwrap()
}

fn identifiable(names: &[&str]) -> Vec<bool> {
    PARAMETER_NAMES.iter().map(|n| names.contains(n)).collect()
}

#[test]
fn slow_commands_leave_only_the_hover_balance() {
    let log = excited(10, 0.3, true, "actuator_motors");
    let a = assess(&log, 0..log.t.len(), 0.04);
    assert!(
        close(a.command_rate_hz, 10.0, 1e-9),
        "{}",
        a.command_rate_hz
    );
    assert!(close(a.imu_rate_hz, 200.0, 1e-9), "{}", a.imu_rate_hz);
    assert!(!a.commands_resolve);
    assert_eq!(
        a.identifiable.to_vec(),
        identifiable(&["max_thrust_over_mass"])
    );
    // The hover balance: mean specific force over mean Σu².
    let n = log.t.len() as f64;
    let accel = log.accel.iter().map(|a| a[2]).sum::<f64>() / n;
    let u2 = log
        .u_in
        .iter()
        .map(|u| u.iter().map(|x| x * x).sum::<f64>())
        .sum::<f64>()
        / n;
    assert!(close(a.hover_balance, accel / u2, 1e-9));
    assert!(close(accel, G, 1e-5));
}

#[test]
fn fast_excited_commands_resolve_everything() {
    let log = excited(200, 0.3, true, "actuator_motors");
    let a = assess(&log, 0..log.t.len(), 0.04);
    assert!(a.commands_resolve, "{:?}", a.reasons);
    for axis in 0..3 {
        assert!(
            a.excitation[axis] > 10.0 * a.excitation_noise[axis] && a.excitation[axis] > 1.0,
            "axis {axis}: {} vs noise {}",
            a.excitation[axis],
            a.excitation_noise[axis]
        );
    }
    assert!(a.identifiable.iter().all(|&b| b), "{:?}", a.reasons);

    // Without excitation: the hover balance and the steady torque balance
    // (the offsets) are left.
    let still = excited(200, 0.0, true, "actuator_motors");
    let a = assess(&still, 0..still.t.len(), 0.04);
    assert!(a.commands_resolve);
    assert_eq!(
        a.identifiable.to_vec(),
        identifiable(&["max_thrust_over_mass", "cog_offset_x", "cog_offset_y"]),
        "{:?}",
        a.reasons
    );

    // An assumed layout: nothing that scales with the arm length.
    let standard = excited(200, 0.3, false, "actuator_motors");
    let a = assess(&standard, 0..standard.t.len(), 0.04);
    assert!(a.commands_resolve);
    assert_eq!(
        a.identifiable.to_vec(),
        identifiable(&[
            "max_thrust_over_mass",
            "max_torque_over_izz",
            "motor_time_constant",
            "max_thrust_over_izz"
        ]),
        "{:?}",
        a.reasons
    );

    // Mixed from setpoints: not per motor, whatever the rate.
    let mixed = excited(200, 0.3, true, "setpoints");
    assert_eq!(mixed.commands.source, CommandSource::Setpoints);
    let a = assess(&mixed, 0..mixed.t.len(), 0.04);
    assert!(!a.commands_resolve);
    assert_eq!(
        a.identifiable.to_vec(),
        identifiable(&["max_thrust_over_mass"])
    );
}
