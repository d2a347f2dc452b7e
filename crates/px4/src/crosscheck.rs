//! PX4's own figures beside quadcart's.
//!
//! - `hover_thrust_estimate` (PX4's hover thrust estimator, normalised
//!   collective thrust `h` at hover): with every motor at `h`, the signal is
//!   `x = THR_MDL_FAC⁻¹(h)` ([`thrust_to_signal`]) and the hover balance
//!   `n · β_m · x² = g` gives `max_thrust_over_mass = g / (n x²)`, thrust per
//!   rotor as quadcart defines it. (PX4's figure is for the collective:
//!   `n · β_m = g / x²`.)
//! - `esc_status` RPM, where logged: whether each motor's command follows
//!   its measured speed (correlation of the held command with the RPM over
//!   the window at least [`ESC_MATCH_CORRELATION`]). `esc[i].actuator_function`
//!   (101 = Motor1) says which ESC drives which motor where the log has it;
//!   otherwise ESC `i` is PX4's motor `i`.

use quadcart_core::{GRAVITY, ROTOR_COUNT};

use crate::commands::{median, relative_us, thrust_to_signal};
use crate::load::Px4Log;
use crate::outputs::MOTOR1_FUNCTION;

/// The correlation of command and RPM above which they are said to match.
pub const ESC_MATCH_CORRELATION: f64 = 0.9;

/// PX4's hover thrust estimate over the window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoverThrust {
    /// Median `hover_thrust` of the valid samples, normalised collective thrust.
    pub hover_thrust: f64,
    /// Its motor signal through `THR_MDL_FAC`.
    pub signal: f64,
    /// `g / (n x²)`, m/s²: quadcart's `max_thrust_over_mass`.
    pub max_thrust_over_mass: f64,
    /// Samples used.
    pub samples: usize,
}

/// Commands against the ESCs' RPM.
#[derive(Debug, Clone, PartialEq)]
pub struct EscCheck {
    /// Per PX4 motor: the correlation of command and RPM (NaN without RPM).
    pub correlation: Vec<f64>,
    /// Whether every motor's command follows its RPM.
    pub matches: bool,
    /// `esc_status` samples in the window.
    pub samples: usize,
}

/// PX4's figures, where the log has them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CrossChecks {
    /// From `hover_thrust_estimate`.
    pub hover_thrust: Option<HoverThrust>,
    /// From `esc_status`, if it logged RPM.
    pub esc: Option<EscCheck>,
}

/// PX4's figures over the rows `rows` of `log`.
#[must_use]
pub fn cross_check(log: &Px4Log, rows: std::ops::Range<usize>) -> CrossChecks {
    let (t0, t1) = (log.t_us[rows.start], log.t_us[rows.end - 1]);
    CrossChecks {
        hover_thrust: hover_thrust(log, t0, t1),
        esc: esc(log, t0, t1),
    }
}

fn hover_thrust(log: &Px4Log, t0: i64, t1: i64) -> Option<HoverThrust> {
    let topic = log.ulog.topic("hover_thrust_estimate", 0)?;
    let h = topic.field("hover_thrust")?;
    let valid = topic.field("valid");
    let t = relative_us(topic, log.start_timestamp_us);
    let mut values: Vec<f64> = (0..topic.len())
        .filter(|&k| t[k] >= t0 && t[k] <= t1)
        .filter(|&k| valid.is_none_or(|v| v[k] != 0.0))
        .map(|k| h[k])
        .filter(|v| v.is_finite() && *v > 0.0 && *v < 1.0)
        .collect();
    let median = median(&mut values)?;
    let signal = thrust_to_signal(median, log.commands.thrust_model_factor);
    Some(HoverThrust {
        hover_thrust: median,
        signal,
        max_thrust_over_mass: GRAVITY / (ROTOR_COUNT as f64 * signal * signal),
        samples: values.len(),
    })
}

fn esc(log: &Px4Log, t0: i64, t1: i64) -> Option<EscCheck> {
    let topic = log.ulog.topic("esc_status", 0)?;
    let t = relative_us(topic, log.start_timestamp_us);
    let rows: Vec<usize> = (0..topic.len())
        .filter(|&k| t[k] >= t0 && t[k] <= t1)
        .collect();
    let mut correlation = Vec::with_capacity(ROTOR_COUNT);
    for motor in 0..ROTOR_COUNT {
        let esc_index = (0..8)
            .find(|&i| {
                topic
                    .field(&format!("esc[{i}].actuator_function"))
                    .and_then(|f| f.first().copied())
                    .is_some_and(|f| (f - (MOTOR1_FUNCTION + motor as i64) as f64).abs() < 0.5)
            })
            .unwrap_or(motor);
        let Some(rpm) = topic.field(&format!("esc[{esc_index}].esc_rpm")) else {
            correlation.push(f64::NAN);
            continue;
        };
        let pairs: Vec<(f64, f64)> = rows
            .iter()
            .map(|&k| {
                let n = log.commands.t_us.partition_point(|&c| c <= t[k]);
                (log.commands.u[n.saturating_sub(1)][motor], rpm[k])
            })
            .filter(|(_, r)| r.is_finite() && *r != 0.0)
            .collect();
        correlation.push(pearson(&pairs));
    }
    if correlation.iter().all(|c| c.is_nan()) {
        return None;
    }
    let matches = correlation.iter().all(|c| *c >= ESC_MATCH_CORRELATION);
    Some(EscCheck {
        correlation,
        matches,
        samples: rows.len(),
    })
}

/// Pearson's correlation of the pairs (NaN with fewer than 3 or no spread).
fn pearson(pairs: &[(f64, f64)]) -> f64 {
    let n = pairs.len() as f64;
    if pairs.len() < 3 {
        return f64::NAN;
    }
    let (mx, my) = pairs
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (x, y) in pairs {
        sxy += (x - mx) * (y - my);
        sxx += (x - mx) * (x - mx);
        syy += (y - my) * (y - my);
    }
    if sxx <= 0.0 || syy <= 0.0 {
        return f64::NAN;
    }
    sxy / (sxx * syy).sqrt()
}
