//! Which `actuator_outputs` channel drives each motor, and the output values
//! of zero and full signal: every parameter scheme PX4 has used.
//!
//! - **PX4 1.13 and later** (control allocation): each output driver has a
//!   parameter group, `PWM_MAIN`, `PWM_AUX`, `PWM_EXTRA`, `HIL_ACT` (SITL),
//!   `SIM_GZ_EC` (Gazebo), `UAVCAN_EC`. Channel `n`'s function is
//!   `<group>_FUNCn` (101 = Motor1, ..., 112 = Motor12) and its limits are
//!   `<group>_MINn` / `<group>_MAXn`.
//! - **PX4 1.11 and 1.12** (mixer files): the motors are the first channels
//!   of the main outputs in mixer order. `PWM_MAIN_MINn` / `MAXn` of −1 mean
//!   unset.
//! - A per-channel limit that is absent or −1 falls back to the group's
//!   `<group>_MIN` / `<group>_MAX`, then to PX4's global `PWM_MIN` / `PWM_MAX`
//!   (PWM groups), then to the driver's default (1000/2000 µs for PWM and
//!   SITL, 0/1000 for Gazebo's rotor speed, 0/8191 for UAVCAN ESCs).
//!
//! DShot outputs (a `<group>_TIMn` of −5 to −2) carry DShot throttle values,
//! not PWM: they are mapped through `[DSHOT_MIN · 1999, 1999]`. Every PX4
//! that drives DShot through control allocation also logs `actuator_motors`,
//! which is preferred anyway.

use crate::error::Px4Error;
use crate::ulog::Ulog;

/// PX4's output function number of `Motor1` (`<group>_FUNCn`).
pub const MOTOR1_FUNCTION: i64 = 101;

/// The output groups of PX4 1.13+, with the values of zero and full signal
/// when no parameter says otherwise.
const GROUPS: [(&str, (f64, f64)); 6] = [
    ("PWM_MAIN", (1000.0, 2000.0)),
    ("PWM_AUX", (1000.0, 2000.0)),
    ("PWM_EXTRA", (1000.0, 2000.0)),
    ("HIL_ACT", (1000.0, 2000.0)),
    ("SIM_GZ_EC", (0.0, 1000.0)),
    ("UAVCAN_EC", (0.0, 8191.0)),
];

/// The highest channel number a group can have.
const MAX_CHANNELS: usize = 16;

/// DShot's full-scale throttle value.
const DSHOT_FULL_SCALE: f64 = 1999.0;

/// How the motors' signals appear in `actuator_outputs`.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputMap {
    /// The parameter group, e.g. `"PWM_MAIN"`, or `"pwm_limits"` when the
    /// caller gave the limits.
    pub group: String,
    /// The channel (0-based) of each PX4 motor in `actuator_outputs`.
    pub channels: Vec<usize>,
    /// `(zero, full)` output value per PX4 motor.
    pub limits: Vec<(f64, f64)>,
    /// Where each motor's limits came from, e.g. `"PWM_MAIN_MIN3/PWM_MAIN_MAX3"`.
    pub limit_sources: Vec<String>,
    /// Whether the channels were assigned by `<group>_FUNCn` (PX4 1.13+)
    /// rather than taken in mixer order.
    pub by_function: bool,
}

impl OutputMap {
    /// The map for `motors` PX4 motors from the log's parameters;
    /// `pwm_limits` overrides every limit.
    ///
    /// # Errors
    /// [`Px4Error::Missing`] when the output functions assign only some
    /// motors, [`Px4Error::Parameter`] when a motor's limits are unusable
    /// (not finite, or max ≤ min after the fallbacks).
    pub fn of_log(
        log: &Ulog,
        motors: usize,
        pwm_limits: Option<(f64, f64)>,
    ) -> Result<Self, Px4Error> {
        let (group, defaults, channels, by_function) = match assigned(log, motors)? {
            Some((group, defaults, channels)) => (group, defaults, channels, true),
            None => ("PWM_MAIN", (1000.0, 2000.0), (0..motors).collect(), false),
        };
        let dshot = is_dshot(log, group);
        let mut limits = Vec::with_capacity(motors);
        let mut sources = Vec::with_capacity(motors);
        for &channel in &channels {
            let (low, high, source) = if let Some((low, high)) = pwm_limits {
                (low, high, "pwm_limits".to_owned())
            } else if dshot {
                let min = log.parameter("DSHOT_MIN").unwrap_or(0.055);
                (
                    min * DSHOT_FULL_SCALE,
                    DSHOT_FULL_SCALE,
                    "DShot (DSHOT_MIN · 1999 to 1999)".to_owned(),
                )
            } else {
                let n = channel + 1;
                let (low, low_source) = limit(log, group, "MIN", n, defaults.0);
                let (high, high_source) = limit(log, group, "MAX", n, defaults.1);
                (low, high, format!("{low_source}/{high_source}"))
            };
            if !(low.is_finite() && high.is_finite() && high > low) {
                return Err(Px4Error::Parameter {
                    name: source,
                    reason: format!(
                        "output channel {} needs finite limits with max > min, got ({low}, {high}); \
                         pass pwm_limits=(min, max)",
                        channel + 1
                    ),
                });
            }
            limits.push((low, high));
            sources.push(source);
        }
        Ok(Self {
            group: if pwm_limits.is_some() {
                "pwm_limits".to_owned()
            } else {
                group.to_owned()
            },
            channels,
            limits,
            limit_sources: sources,
            by_function,
        })
    }

    /// The normalised signal `clip((out − zero) / (full − zero), 0, 1)` of
    /// PX4 motor `motor` for the raw output `value` (NaN becomes 0).
    #[must_use]
    pub fn normalise(&self, motor: usize, value: f64) -> f64 {
        let (low, high) = self.limits[motor];
        let u = (value - low) / (high - low);
        if u.is_nan() { 0.0 } else { u.clamp(0.0, 1.0) }
    }
}

/// A group, its default limits and the channel of each motor.
type Assignment = (&'static str, (f64, f64), Vec<usize>);

/// The group whose `<group>_FUNCn` assign PX4's motors 1 to `motors`, with
/// the channels; `None` when the log has no output functions for motors.
fn assigned(log: &Ulog, motors: usize) -> Result<Option<Assignment>, Px4Error> {
    for (group, defaults) in GROUPS {
        let mut channels = vec![None; motors];
        for n in 1..=MAX_CHANNELS {
            let Some(function) = log.parameter(&format!("{group}_FUNC{n}")) else {
                continue;
            };
            let motor = function.round() as i64 - MOTOR1_FUNCTION;
            if let Ok(m) = usize::try_from(motor)
                && m < motors
                && channels[m].is_none()
            {
                channels[m] = Some(n - 1);
            }
        }
        let found = channels.iter().filter(|c| c.is_some()).count();
        if found == motors {
            return Ok(Some((
                group,
                defaults,
                channels.into_iter().flatten().collect(),
            )));
        }
        if found > 0 {
            let missing: Vec<String> = channels
                .iter()
                .enumerate()
                .filter(|(_, c)| c.is_none())
                .map(|(m, _)| format!("Motor{}", m + 1))
                .collect();
            return Err(Px4Error::Missing {
                what: format!(
                    "no {group}_FUNCn is {} in this log's parameters, so their actuator_outputs \
                     channels are unknown; use source=\"actuator_motors\"",
                    missing.join(", ")
                ),
            });
        }
    }
    Ok(None)
}

/// A limit of channel `n`: `<group>_<kind>n` unless absent or negative (−1
/// is "unset"), then `<group>_<kind>`, then `PWM_<kind>` for PWM groups,
/// then `default`; with the name of what was used.
fn limit(log: &Ulog, group: &str, kind: &str, n: usize, default: f64) -> (f64, String) {
    let mut names = vec![format!("{group}_{kind}{n}"), format!("{group}_{kind}")];
    if group.starts_with("PWM_") {
        names.push(format!("PWM_{kind}"));
    }
    for name in names {
        if let Some(value) = log.parameter(&name)
            && value >= 0.0
        {
            return (value, name);
        }
    }
    (default, format!("default {default}"))
}

/// Whether `group`'s timers are configured for DShot (`<group>_TIMn` −5 to −2).
fn is_dshot(log: &Ulog, group: &str) -> bool {
    (0..MAX_CHANNELS).any(|k| {
        log.parameter(&format!("{group}_TIM{k}"))
            .is_some_and(|v| (-5.0..=-2.0).contains(&v))
    })
}
