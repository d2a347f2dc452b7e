//! The motor commands of a log, from whichever topic set its PX4 version
//! wrote, as quadcart's normalised motor signal `u ∈ [0, 1]` per PX4 motor.
//!
//! | topic | PX4 | holds | becomes `u` by |
//! | --- | --- | --- | --- |
//! | `actuator_motors` | 1.13+ | normalised thrust per motor (NaN = stopped) | inverting `THR_MDL_FAC` |
//! | `actuator_outputs` (any instance) | all | the output signal, e.g. PWM µs | the [`OutputMap`] limits |
//! | `actuator_controls_0` | ≤ 1.12 | normalised roll, pitch, yaw torque and thrust | the standard mixer |
//! | `vehicle_thrust_setpoint` + `vehicle_torque_setpoint` | 1.13+ | the same, in FRD | the standard mixer |
//!
//! quadcart's thrust is `max_thrust · u²` in the signal `u`, the form of
//! PX4's `CA_ROTORn_CT` ("thrust = CT · u²"). PX4's drivers turn a normalised
//! thrust `t` into the signal `x` by inverting `t = f x² + (1 − f) x` with
//! `f = THR_MDL_FAC`. The standard mixer (per motor `t + roll · R + pitch ·
//! P + yaw · Y`, scaled by the geometry, clipped to `[0, 1]`) ignores PX4's
//! desaturation, so commands from torque setpoints are an approximation: they
//! are used only when a log has no per-motor commands.

use std::fmt;

use quadcart_core::ROTOR_COUNT;

use crate::error::Px4Error;
use crate::geometry::Geometry;
use crate::outputs::OutputMap;
use crate::ulog::{Topic, Ulog};

/// Where the commands came from.
#[derive(Debug, Clone, PartialEq)]
pub enum CommandSource {
    /// `actuator_motors`.
    ActuatorMotors,
    /// `actuator_outputs` of one instance, through an output map.
    ActuatorOutputs {
        /// The instance (`multi_id`) used.
        instance: u8,
        /// Channels and limits.
        map: OutputMap,
    },
    /// `actuator_controls_0` through the standard mixer.
    ActuatorControls,
    /// `vehicle_thrust_setpoint` and `vehicle_torque_setpoint` through the
    /// standard mixer.
    Setpoints,
}

impl CommandSource {
    /// The topic's name, as `source=` spells it.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Self::ActuatorMotors => "actuator_motors",
            Self::ActuatorOutputs { .. } => "actuator_outputs",
            Self::ActuatorControls => "actuator_controls_0",
            Self::Setpoints => "vehicle_thrust_setpoint",
        }
    }

    /// Whether the commands are per motor as PX4 sent them (not mixed here).
    #[must_use]
    pub fn is_per_motor(&self) -> bool {
        matches!(self, Self::ActuatorMotors | Self::ActuatorOutputs { .. })
    }
}

impl fmt::Display for CommandSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ActuatorOutputs { instance, map } => write!(
                f,
                "actuator_outputs instance {instance}, {} channels {:?}, limits {}",
                map.group,
                map.channels.iter().map(|c| c + 1).collect::<Vec<_>>(),
                map.limit_sources.join(", ")
            ),
            Self::ActuatorMotors => f.write_str("actuator_motors (THR_MDL_FAC inverted)"),
            Self::ActuatorControls => f.write_str("actuator_controls_0 (standard mixer)"),
            Self::Setpoints => {
                f.write_str("vehicle_thrust_setpoint + vehicle_torque_setpoint (standard mixer)")
            }
        }
    }
}

/// Which topic to take the commands from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SourceChoice {
    /// The first the log has of `actuator_motors`, `actuator_outputs`,
    /// `actuator_controls_0` and the setpoints.
    #[default]
    Auto,
    /// `actuator_motors`.
    ActuatorMotors,
    /// `actuator_outputs`.
    ActuatorOutputs,
    /// `actuator_controls_0`.
    ActuatorControls,
    /// `vehicle_thrust_setpoint` + `vehicle_torque_setpoint`.
    Setpoints,
}

impl SourceChoice {
    /// The choice called `name`: `"auto"` or a topic name.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "auto" => Some(Self::Auto),
            "actuator_motors" => Some(Self::ActuatorMotors),
            "actuator_outputs" => Some(Self::ActuatorOutputs),
            "actuator_controls_0" | "actuator_controls" => Some(Self::ActuatorControls),
            "vehicle_thrust_setpoint" | "setpoints" => Some(Self::Setpoints),
            _ => None,
        }
    }
}

/// Motor commands in PX4's motor order.
#[derive(Debug, Clone, PartialEq)]
pub struct Commands {
    /// Publication times, µs from the log start (signed: some topics start
    /// before the header's timestamp), sorted.
    pub t_us: Vec<i64>,
    /// Normalised signal per PX4 motor, `[0, 1]`.
    pub u: Vec<[f64; ROTOR_COUNT]>,
    /// Where they came from.
    pub source: CommandSource,
    /// `THR_MDL_FAC` (0 when absent).
    pub thrust_model_factor: f64,
}

/// Inverts PX4's thrust curve `t = f x² + (1 − f) x` for the signal `x`
/// (`f = THR_MDL_FAC`); NaN (stopped) and negative thrust become 0.
///
/// ```
/// use quadcart_px4::commands::thrust_to_signal;
/// assert_eq!(thrust_to_signal(0.25, 0.0), 0.25);
/// let x = thrust_to_signal(0.25, 1.0); // t = x²
/// assert!((x - 0.5).abs() < 1e-15);
/// ```
#[must_use]
pub fn thrust_to_signal(thrust: f64, factor: f64) -> f64 {
    let t = if thrust.is_finite() {
        thrust.clamp(0.0, 1.0)
    } else {
        0.0
    };
    if factor <= 0.0 {
        return t;
    }
    let b = 1.0 - factor;
    ((b * b + 4.0 * factor * t).sqrt() - b) / (2.0 * factor)
}

/// Microseconds of `topic`'s timestamps from `start` (signed).
#[must_use]
pub fn relative_us(topic: &Topic, start: u64) -> Vec<i64> {
    topic
        .timestamp
        .iter()
        .map(|&t| i64::try_from(t).unwrap_or(i64::MAX) - i64::try_from(start).unwrap_or(0))
        .collect()
}

impl Commands {
    /// The commands of `log` for PX4's motors 1-4.
    ///
    /// # Errors
    /// [`Px4Error::Missing`] when the chosen topic (or, for `Auto`, every
    /// topic) is absent; [`Px4Error::Parameter`] for unusable output limits.
    pub fn of_log(
        log: &Ulog,
        choice: SourceChoice,
        geometry: &Geometry,
        pwm_limits: Option<(f64, f64)>,
    ) -> Result<Self, Px4Error> {
        let factor = log.parameter("THR_MDL_FAC").unwrap_or(0.0);
        let order: &[SourceChoice] = match choice {
            SourceChoice::Auto => &[
                SourceChoice::ActuatorMotors,
                SourceChoice::ActuatorOutputs,
                SourceChoice::ActuatorControls,
                SourceChoice::Setpoints,
            ],
            SourceChoice::ActuatorMotors => &[SourceChoice::ActuatorMotors],
            SourceChoice::ActuatorOutputs => &[SourceChoice::ActuatorOutputs],
            SourceChoice::ActuatorControls => &[SourceChoice::ActuatorControls],
            SourceChoice::Setpoints => &[SourceChoice::Setpoints],
        };
        for &candidate in order {
            let found = match candidate {
                SourceChoice::ActuatorMotors => motors(log, factor)?,
                SourceChoice::ActuatorOutputs => outputs(log, pwm_limits)?,
                SourceChoice::ActuatorControls => controls(log, geometry, factor),
                SourceChoice::Setpoints | SourceChoice::Auto => setpoints(log, geometry, factor),
            };
            if let Some((t_us, u, source)) = found {
                let mut rows: Vec<(i64, [f64; ROTOR_COUNT])> = t_us.into_iter().zip(u).collect();
                rows.sort_by_key(|(t, _)| *t);
                let (t_us, u) = rows.into_iter().unzip();
                return Ok(Self {
                    t_us,
                    u,
                    source,
                    thrust_model_factor: factor,
                });
            }
        }
        Err(Px4Error::Missing {
            what: match choice {
                SourceChoice::Auto => "the log has no motor commands: none of actuator_motors, \
                                       actuator_outputs, actuator_controls_0 or \
                                       vehicle_thrust_setpoint/vehicle_torque_setpoint"
                    .to_owned(),
                other => format!(
                    "`source`: the log has no usable {} topic",
                    match other {
                        SourceChoice::ActuatorMotors => "actuator_motors",
                        SourceChoice::ActuatorOutputs => "actuator_outputs",
                        SourceChoice::ActuatorControls => "actuator_controls_0",
                        _ => "vehicle_thrust_setpoint + vehicle_torque_setpoint",
                    }
                ),
            },
        })
    }

    /// The median publication rate, Hz (NaN with fewer than two distinct times).
    #[must_use]
    pub fn rate_hz(&self) -> f64 {
        median_rate_us(&self.t_us)
    }
}

/// `1 / median(diff)` of sorted µs times, Hz; NaN with fewer than two distinct.
#[must_use]
pub fn median_rate_us(t_us: &[i64]) -> f64 {
    let mut steps: Vec<f64> = t_us
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0)
        .map(|d| d as f64)
        .collect();
    median(&mut steps).map_or(f64::NAN, |step| 1e6 / step)
}

/// The median of `values` (sorted in place; the mean of the middle two for
/// an even count), `None` when empty.
pub(crate) fn median(values: &mut [f64]) -> Option<f64> {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(values[n / 2]),
        _ => Some(0.5 * (values[n / 2 - 1] + values[n / 2])),
    }
}

type Found = Option<(Vec<i64>, Vec<[f64; ROTOR_COUNT]>, CommandSource)>;

fn columns<'a>(topic: &'a Topic, base: &str) -> Option<[&'a [f64]; ROTOR_COUNT]> {
    let mut out: [&[f64]; ROTOR_COUNT] = [&[]; ROTOR_COUNT];
    for (j, column) in out.iter_mut().enumerate() {
        *column = topic.array(base, j)?;
    }
    Some(out)
}

fn motors(log: &Ulog, factor: f64) -> Result<Found, Px4Error> {
    let Some(topic) = log.topic("actuator_motors", 0) else {
        return Ok(None);
    };
    let Some(cols) = columns(topic, "control") else {
        return Err(Px4Error::Missing {
            what: format!(
                "actuator_motors has {} controls; quadcart needs 4",
                topic.array_len("control")
            ),
        });
    };
    let u = (0..topic.len())
        .map(|k| std::array::from_fn(|j| thrust_to_signal(cols[j][k], factor)))
        .collect();
    Ok(Some((
        relative_us(topic, log.start_timestamp_us),
        u,
        CommandSource::ActuatorMotors,
    )))
}

/// The `actuator_outputs` instance that carries the motors: the one whose
/// motor channels spend the most samples inside the mapped range and vary
/// (a disabled driver's instance sits at a constant); the lowest `multi_id`
/// on a tie.
fn outputs(log: &Ulog, pwm_limits: Option<(f64, f64)>) -> Result<Found, Px4Error> {
    let instances: Vec<&Topic> = log.instances("actuator_outputs").collect();
    if instances.is_empty() {
        return Ok(None);
    }
    let map = OutputMap::of_log(log, ROTOR_COUNT, pwm_limits)?;
    let mut best: Option<(usize, &Topic, [&[f64]; ROTOR_COUNT])> = None;
    for topic in instances {
        let mut cols: [&[f64]; ROTOR_COUNT] = [&[]; ROTOR_COUNT];
        let mut complete = true;
        for (j, column) in cols.iter_mut().enumerate() {
            match topic.array("output", map.channels[j]) {
                Some(c) => *column = c,
                None => complete = false,
            }
        }
        if !complete {
            continue;
        }
        let score = (0..topic.len())
            .filter(|&k| {
                (0..ROTOR_COUNT).all(|j| {
                    let (low, high) = map.limits[j];
                    let v = cols[j][k];
                    v > low && v <= high && v != cols[j][0]
                })
            })
            .count();
        if best.as_ref().is_none_or(|(s, _, _)| score > *s) {
            best = Some((score, topic, cols));
        }
    }
    let Some((_, topic, cols)) = best else {
        return Err(Px4Error::Missing {
            what: format!(
                "no actuator_outputs instance has the motor channels {:?} ({})",
                map.channels.iter().map(|c| c + 1).collect::<Vec<_>>(),
                map.group
            ),
        });
    };
    let u = (0..topic.len())
        .map(|k| std::array::from_fn(|j| map.normalise(j, cols[j][k])))
        .collect();
    Ok(Some((
        relative_us(topic, log.start_timestamp_us),
        u,
        CommandSource::ActuatorOutputs {
            instance: topic.multi_id,
            map,
        },
    )))
}

/// The standard mixer: per PX4 motor, `t + roll · R + pitch · P + yaw · Y`
/// with `(P, R)` the rotor's unit bearing `(x, y)/|r|` in FLU (positive roll,
/// right side down, raises the left rotors; nose up raises the front ones;
/// PX4's `quad_x` table has ±0.707 for both, `quad_+` ±1 for one) and `Y =
/// −direction` (positive yaw, clockwise from above, needs the
/// counter-clockwise rotors), clipped to `[0, 1]`, then the thrust model
/// inverted.
fn mix(geometry: &Geometry, torque: [f64; 3], thrust: f64, factor: f64) -> [f64; ROTOR_COUNT] {
    std::array::from_fn(|j| {
        let rotor = geometry.rotors[j];
        let reach = rotor.position.x.hypot(rotor.position.y);
        let t = thrust + (torque[0] * rotor.position.y + torque[1] * rotor.position.x) / reach
            - torque[2] * rotor.direction;
        thrust_to_signal(t, factor)
    })
}

fn controls(log: &Ulog, geometry: &Geometry, factor: f64) -> Found {
    let topic = log.topic("actuator_controls_0", 0)?;
    let c: Vec<&[f64]> = (0..4)
        .map(|i| topic.array("control", i))
        .collect::<Option<_>>()?;
    let u = (0..topic.len())
        .map(|k| mix(geometry, [c[0][k], c[1][k], c[2][k]], c[3][k], factor))
        .collect();
    Some((
        relative_us(topic, log.start_timestamp_us),
        u,
        CommandSource::ActuatorControls,
    ))
}

/// The setpoints on the thrust setpoint's clock. PX4's rate controller
/// publishes both for one gyro sample, the torque a few µs after the thrust,
/// with the same `timestamp_sample`: each thrust takes the torque of its own
/// `timestamp_sample` (the latest at or before it when one is missing, or by
/// `timestamp` in logs without that field). The thrust is `−xyz[2]` (FRD: up
/// is −z); the torques are FRD roll, pitch, yaw, the axes of
/// `actuator_controls_0`.
fn setpoints(log: &Ulog, geometry: &Geometry, factor: f64) -> Found {
    let thrust = log.topic("vehicle_thrust_setpoint", 0)?;
    let torque = log.topic("vehicle_torque_setpoint", 0)?;
    let tz = thrust.array("xyz", 2)?;
    let tq: Vec<&[f64]> = (0..3)
        .map(|i| torque.array("xyz", i))
        .collect::<Option<_>>()?;
    let stamps = |topic: &Topic| -> Vec<f64> {
        topic.field("timestamp_sample").map_or_else(
            || topic.timestamp.iter().map(|&t| t as f64).collect(),
            <[f64]>::to_vec,
        )
    };
    let (thrust_key, torque_key) = (stamps(thrust), stamps(torque));
    let mut order: Vec<usize> = (0..torque_key.len()).collect();
    order.sort_by(|&a, &b| torque_key[a].total_cmp(&torque_key[b]));
    let sorted: Vec<f64> = order.iter().map(|&k| torque_key[k]).collect();
    let thrust_t = relative_us(thrust, log.start_timestamp_us);
    let mut t_out = Vec::with_capacity(thrust_t.len());
    let mut u = Vec::with_capacity(thrust_t.len());
    for (k, &t) in thrust_t.iter().enumerate() {
        let n = sorted.partition_point(|&s| s <= thrust_key[k]);
        if n == 0 {
            continue;
        }
        let m = order[n - 1];
        t_out.push(t);
        u.push(mix(
            geometry,
            [tq[0][m], tq[1][m], tq[2][m]],
            -tz[k],
            factor,
        ));
    }
    if t_out.is_empty() {
        return None;
    }
    Some((t_out, u, CommandSource::Setpoints))
}
