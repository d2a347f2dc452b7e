//! A PX4 log as a quadcart recording on the IMU clock (`docs/px4.md`).
//!
//! - `sensor_combined`: `gyro_rad` (rad/s) and `accelerometer_m_s2` (m/s²,
//!   specific force) from PX4's body FRD to quadcart's FLU, `(x, −y, −z)`;
//!   hovering, the accelerometer reads about `[0, 0, +9.81]`. Its samples
//!   are the clock; repeated timestamps keep the first, and samples before
//!   the first motor command are dropped (nothing was held over them).
//! - The motor commands ([`crate::commands`]) in quadcart's rotor order, by
//!   a zero-order hold: row `k` is the last command at or before `t[k]`, in
//!   integer µs so "at" is exact.
//! - `vehicle_attitude`: body FRD → NED as body FLU → **ENU**,
//!   `q_ENU←NED ⊗ q ⊗ q_FRD←FLU`, scalar part made non-negative, slerped onto
//!   the IMU clock (NaN outside its samples).

use std::path::Path;

use nalgebra::Vector4;
use quadcart_core::error::Sig;
use quadcart_core::{Quaternion, ROTOR_COUNT};

use crate::commands::{Commands, SourceChoice, median_rate_us, relative_us};
use crate::error::Px4Error;
use crate::geometry::{Frame, Geometry};
use crate::ulog::{Topic, Ulog};

/// The topics this crate reads.
pub const TOPICS: [&str; 13] = [
    "sensor_combined",
    "actuator_motors",
    "actuator_outputs",
    "actuator_controls_0",
    "vehicle_thrust_setpoint",
    "vehicle_torque_setpoint",
    "vehicle_attitude",
    "hover_thrust_estimate",
    "esc_status",
    "vehicle_land_detected",
    "vehicle_status",
    "vehicle_local_position",
    "battery_status",
];

/// PX4's standard quadrotor X (motors 1-4: front right, rear left, front
/// left, rear right) in quadcart's rotor order of `Vehicle::prometheus()`
/// (front left, front right, rear right, rear left).
pub const PX4_QUAD_X: [usize; ROTOR_COUNT] = [2, 0, 3, 1];

/// The largest `command_delay`, s: PX4's delays from command to motor are
/// milliseconds; a command a second late belongs to another moment of the
/// flight, and a larger shift only moves the commands past the IMU samples.
pub const MAX_COMMAND_DELAY: f64 = 1.0;

/// The largest magnitude of a `pwm_limits` value: PWM outputs are µs (about
/// 1000 to 2000), DShot 0 to 1999, normalised outputs −1 to 1; no driver
/// writes beyond a 16-bit value.
pub const MAX_OUTPUT_VALUE: f64 = 65_535.0;

/// How to read a log.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoadOptions {
    /// Which topic the commands come from.
    pub source: SourceChoice,
    /// For each quadcart rotor, the PX4 motor (0-based) that drives it;
    /// `None` is PX4's own order (rotor `i` is `Motor{i+1}`).
    pub motor_order: Option<[usize; ROTOR_COUNT]>,
    /// `(zero, full)` output values for `actuator_outputs`, overriding the
    /// parameters; checked whatever the source, within ±[`MAX_OUTPUT_VALUE`].
    pub pwm_limits: Option<(f64, f64)>,
    /// Added to the command times before the hold, s (rounded to 1 µs),
    /// within ±[`MAX_COMMAND_DELAY`].
    pub command_delay: f64,
    /// The standard layout to assume instead of the log's geometry.
    pub frame: Option<Frame>,
}

/// A topic's presence in the log, for the report.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicSummary {
    /// Topic name.
    pub name: String,
    /// Instance.
    pub multi_id: u8,
    /// Samples.
    pub samples: usize,
    /// Median rate, Hz.
    pub rate_hz: f64,
}

/// A PX4 log on the IMU clock, in quadcart's conventions.
#[derive(Debug, Clone)]
pub struct Px4Log {
    /// The file read.
    pub path: String,
    /// The header's timestamp on PX4's boot clock, µs.
    pub start_timestamp_us: u64,
    /// IMU sample times, µs from the start, strictly increasing.
    pub t_us: Vec<i64>,
    /// IMU sample times, s from the start.
    pub t: Vec<f64>,
    /// Body rates, body FLU, rad/s.
    pub gyro: Vec<[f64; 3]>,
    /// Specific force, body FLU, m/s².
    pub accel: Vec<[f64; 3]>,
    /// Motor commands held onto the IMU clock, quadcart's rotor order.
    pub u_in: Vec<[f64; ROTOR_COUNT]>,
    /// Attitude body FLU → world ENU, `[w, x, y, z]`; NaN where unknown.
    pub attitude: Vec<[f64; 4]>,
    /// The logged commands (PX4's motor order, `command_delay` applied).
    pub commands: Commands,
    /// For each quadcart rotor, its PX4 motor (0-based).
    pub motor_order: [usize; ROTOR_COUNT],
    /// The rotor geometry (PX4's order).
    pub geometry: Geometry,
    /// The topics read, with their rates.
    pub topics: Vec<TopicSummary>,
    /// The parsed file (parameters, info, the other topics).
    pub ulog: Ulog,
}

impl Px4Log {
    /// Reads `path`.
    ///
    /// # Errors
    /// [`Px4Error::Io`] when the file cannot be read, [`Px4Error::NotUlog`],
    /// and every error of [`Px4Log::from_ulog`].
    pub fn read(path: &Path, options: &LoadOptions) -> Result<Self, Px4Error> {
        let ulog = Ulog::read(path, Some(&TOPICS))?;
        Self::from_ulog(ulog, &path.display().to_string(), options)
    }

    /// The recording of a parsed log.
    ///
    /// # Errors
    /// [`Px4Error::Missing`] without IMU samples, motor commands or any rotor
    /// geometry; [`Px4Error::Argument`] for a bad option;
    /// [`Px4Error::Parameter`] for unusable output limits.
    pub fn from_ulog(ulog: Ulog, path: &str, options: &LoadOptions) -> Result<Self, Px4Error> {
        if options.command_delay.is_nan() || options.command_delay.abs() > MAX_COMMAND_DELAY {
            return Err(Px4Error::Argument {
                argument: "command_delay",
                reason: format!(
                    "must be within ±{} s, got {}",
                    Sig(MAX_COMMAND_DELAY),
                    Sig(options.command_delay)
                ),
            });
        }
        if let Some((low, high)) = options.pwm_limits
            && !(low.abs() <= MAX_OUTPUT_VALUE && high.abs() <= MAX_OUTPUT_VALUE && low < high)
        {
            return Err(Px4Error::Argument {
                argument: "pwm_limits",
                reason: format!(
                    "must be (min, max) with min < max within ±{}, got ({}, {})",
                    Sig(MAX_OUTPUT_VALUE),
                    Sig(low),
                    Sig(high)
                ),
            });
        }
        let order = match options.motor_order {
            Some(order) => check_motor_order(order)?,
            None => [0, 1, 2, 3],
        };
        let geometry = Geometry::of_log(&ulog, options.frame).map_err(|e| e.in_log(path))?;
        let mut commands = Commands::of_log(&ulog, options.source, &geometry, options.pwm_limits)
            .map_err(|e| e.in_log(path))?;
        let delay = (options.command_delay * 1e6).round() as i64;
        for t in &mut commands.t_us {
            *t += delay;
        }
        let start = ulog.start_timestamp_us;
        let imu = ulog
            .topic("sensor_combined", 0)
            .ok_or_else(|| Px4Error::Missing {
                what: format!("{path} has no sensor_combined samples (IMU)"),
            })?;
        let imu_t = relative_us(imu, start);
        let mut rows: Vec<usize> = (0..imu_t.len()).collect();
        rows.sort_by_key(|&k| imu_t[k]);
        rows.dedup_by_key(|k| imu_t[*k]);
        let first_command = commands.t_us.first().copied().unwrap_or(i64::MAX);
        rows.retain(|&k| imu_t[k] >= first_command);
        if rows.len() < 2 {
            return Err(Px4Error::Missing {
                what: format!("{path} has fewer than 2 IMU samples after the first motor command"),
            });
        }
        let gyro = vectors(imu, "gyro_rad", &rows)?;
        let accel = vectors(imu, "accelerometer_m_s2", &rows)?;
        let t_us: Vec<i64> = rows.iter().map(|&k| imu_t[k]).collect();
        let t: Vec<f64> = t_us.iter().map(|&us| us as f64 * 1e-6).collect();
        let u_in = t_us
            .iter()
            .map(|&tk| {
                let n = commands.t_us.partition_point(|&c| c <= tk);
                let row = commands.u[n.saturating_sub(1)];
                std::array::from_fn(|i| row[order[i]])
            })
            .collect();
        let attitude = attitude(&ulog, &t);
        let topics = ulog
            .topics
            .iter()
            .map(|topic| TopicSummary {
                name: topic.name.clone(),
                multi_id: topic.multi_id,
                samples: topic.len(),
                rate_hz: median_rate_us(&sorted(relative_us(topic, start))),
            })
            .collect();
        Ok(Self {
            path: path.to_owned(),
            start_timestamp_us: start,
            t_us,
            t,
            gyro,
            accel,
            u_in,
            attitude,
            commands,
            motor_order: order,
            geometry,
            topics,
            ulog,
        })
    }

    /// The median IMU rate, Hz.
    #[must_use]
    pub fn rate_hz(&self) -> f64 {
        median_rate_us(&self.t_us)
    }

    /// The logged commands' median rate, Hz.
    #[must_use]
    pub fn command_rate_hz(&self) -> f64 {
        self.commands.rate_hz()
    }
}

fn sorted(mut v: Vec<i64>) -> Vec<i64> {
    v.sort_unstable();
    v
}

/// `motor_order` checked: four distinct PX4 motors 0-3.
fn check_motor_order(order: [usize; ROTOR_COUNT]) -> Result<[usize; ROTOR_COUNT], Px4Error> {
    let mut seen = [false; ROTOR_COUNT];
    for &j in &order {
        if j >= ROTOR_COUNT || seen[j] {
            return Err(Px4Error::Argument {
                argument: "motor_order",
                reason: format!(
                    "expected {ROTOR_COUNT} distinct PX4 motor indices 0-3 (0 = Motor1), got {order:?}"
                ),
            });
        }
        seen[j] = true;
    }
    Ok(order)
}

/// `base[0..3]` of the `rows`, FRD → FLU.
fn vectors(topic: &Topic, base: &str, rows: &[usize]) -> Result<Vec<[f64; 3]>, Px4Error> {
    let missing = || Px4Error::Missing {
        what: format!("sensor_combined has no {base}[0..2]"),
    };
    let x = topic.array(base, 0).ok_or_else(missing)?;
    let y = topic.array(base, 1).ok_or_else(missing)?;
    let z = topic.array(base, 2).ok_or_else(missing)?;
    Ok(rows
        .iter()
        .map(|&k| [x[k], -y[k] + 0.0, -z[k] + 0.0])
        .collect())
}

/// `vehicle_attitude` as body FLU → ENU, slerped onto `t` (s); NaN outside.
fn attitude(ulog: &Ulog, t: &[f64]) -> Vec<[f64; 4]> {
    let nan = [f64::NAN; 4];
    let Some(topic) = ulog.topic("vehicle_attitude", 0) else {
        return vec![nan; t.len()];
    };
    let columns: Option<Vec<&[f64]>> = (0..4).map(|i| topic.array("q", i)).collect();
    let Some(q) = columns else {
        return vec![nan; t.len()];
    };
    let sample_t = relative_us(topic, ulog.start_timestamp_us);
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let enu_ned = Quaternion::new(0.0, h, h, 0.0);
    let frd_flu = Quaternion::new(0.0, 1.0, 0.0, 0.0);
    let mut samples: Vec<(f64, Quaternion)> = (0..topic.len())
        .filter_map(|k| {
            let v = Vector4::new(q[0][k], q[1][k], q[2][k], q[3][k]);
            let norm = v.norm();
            (norm.is_finite() && norm > 0.0).then(|| {
                let p = enu_ned
                    .multiply(&Quaternion::from_vector(&(v / norm)))
                    .multiply(&frd_flu);
                let p = if p.w < 0.0 { p.scale(-1.0) } else { p };
                (sample_t[k] as f64 * 1e-6, p)
            })
        })
        .collect();
    samples.sort_by(|a, b| a.0.total_cmp(&b.0));
    t.iter()
        .map(|&tk| slerp(&samples, tk).unwrap_or(nan))
        .collect()
}

/// The attitude at `t` along the shorter arc between the samples around it.
fn slerp(samples: &[(f64, Quaternion)], t: f64) -> Option<[f64; 4]> {
    let (first, last) = (samples.first()?, samples.last()?);
    if t < first.0 || t > last.0 {
        return None;
    }
    let n = samples.partition_point(|s| s.0 <= t);
    let k = n.saturating_sub(1).min(samples.len().saturating_sub(2));
    let (t0, q0) = samples[k];
    let Some(&(t1, q1)) = samples.get(k + 1) else {
        return Some(q0.to_vector().into());
    };
    let a = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
    let dot = q0.dot(&q1);
    let q1 = if dot < 0.0 { q1.scale(-1.0) } else { q1 };
    let angle = dot.abs().clamp(-1.0, 1.0).acos();
    let (w0, w1) = if angle < 1e-6 {
        (1.0 - a, a)
    } else {
        let s = angle.sin();
        (((1.0 - a) * angle).sin() / s, (a * angle).sin() / s)
    };
    let blend = q0.scale(w0).add(&q1.scale(w1));
    let norm = blend.norm();
    Some(blend.scale(1.0 / norm).to_vector().into())
}
