//! Reading a flight back from its MCAP log: the estimator run again over the
//! logged IMU samples and commands, as `quadcart identify` does.
//!
//! The log carries its scenario (metadata record `scenario`), so the same
//! vehicle model, estimator settings, initial guesses and cart profile are
//! used as in flight. Each IMU sample is paired with the command logged most
//! recently before it (the command held over the interval that ends at the
//! sample), and the first with the motor state of the first `/state`; with `/imu` and `/command` logged at the controller rate (the
//! default) this is exactly what the estimator saw in flight.

use std::collections::BTreeMap;
use std::path::Path;

use quadcart_estimator::{CommandTiming, IdentifyError, Recording, identify};
use serde::{Deserialize, Serialize};

use quadcart_log::topics::{CommandMsg, ImuMsg, StateMsg};
use quadcart_log::{self as log, LogError, METADATA_SCENARIO, Topic};

use crate::error::SimError;
use crate::runner::Simulation;
use crate::scenario::Scenario;

/// What can go wrong replaying a log.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The file cannot be read as a quadcart log.
    #[error("{0}")]
    Log(#[from] LogError),
    /// Something the replay needs is not in the log.
    #[error("the log has no {0}")]
    Missing(&'static str),
    /// The stored scenario does not load.
    #[error("the stored scenario: {0}")]
    Scenario(#[from] SimError),
    /// The estimator failed on the data.
    #[error("identification: {0}")]
    Identify(#[from] IdentifyError),
}

/// One identified parameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Identified {
    /// The final estimate.
    pub estimate: f64,
    /// Its standard deviation.
    pub std: f64,
}

/// The result of [`identify_log`].
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifiedLog {
    /// Final estimates by name.
    pub parameters: BTreeMap<String, Identified>,
    /// IMU samples used.
    pub samples: usize,
    /// Time they span, s.
    pub duration_s: f64,
}

/// Runs the estimator of the log's scenario over its `/imu` and `/command`
/// topics (a damaged log gives what its intact part holds).
///
/// `commands` says what a `/command` timestamp means:
/// [`CommandTiming::Issued`] (quadcart's own logs) the command was issued then
/// and held until the next one, so a sample takes the last command stamped
/// strictly before it; [`CommandTiming::Held`] the command was held over the
/// interval that ends at its stamp, so a sample takes the first command
/// stamped at or after it.
///
/// # Errors
/// [`ReplayError`] when the log cannot be read, lacks the scenario, the IMU
/// or the commands, or the estimator fails.
pub fn identify_log(path: &Path, commands: CommandTiming) -> Result<IdentifiedLog, ReplayError> {
    let timing = commands;
    let info = log::inspect(path)?;
    let toml = info
        .metadata(METADATA_SCENARIO)
        .and_then(|m| m.entries.get("toml"))
        .ok_or(ReplayError::Missing("scenario metadata record"))?;
    let scenario = Scenario::from_toml_str(toml, &format!("{} (scenario)", path.display()))?;
    let sim = Simulation::new(&scenario)?;
    let (config, initial) = sim
        .estimator_setup()
        .ok_or(ReplayError::Missing("estimator in its scenario"))?;
    let (messages, _damage) = log::read_messages(path)?;
    let mut imu = Vec::new();
    let mut commands: Vec<(f64, [f64; 4])> = Vec::new();
    let mut settled = None;
    for m in &messages {
        match Topic::from_name(&m.topic) {
            Some(Topic::State) if settled.is_none() => {
                settled = Some(m.parse::<StateMsg>()?.motor);
            }
            Some(Topic::Imu) => imu.push(m.parse::<ImuMsg>()?),
            Some(Topic::Command) => {
                let c: CommandMsg = m.parse()?;
                commands.push((c.timestamp.as_seconds(), c.u_in));
            }
            _ => {}
        }
    }
    if imu.is_empty() {
        return Err(ReplayError::Missing("/imu messages"));
    }
    if commands.is_empty() {
        return Err(ReplayError::Missing("/command messages"));
    }
    let t: Vec<f64> = imu.iter().map(|m| m.timestamp.as_seconds()).collect();
    let gyro: Vec<[f64; 3]> = imu.iter().map(|m| [m.gyro.x, m.gyro.y, m.gyro.z]).collect();
    let accel_z: Vec<f64> = imu.iter().map(|m| m.accel.z).collect();
    let mut u_in = Vec::with_capacity(t.len());
    // The first sample: the motors' state at the start (the first /state),
    // which the estimator takes as settled.
    u_in.push(settled.unwrap_or(commands[0].1));
    let mut next = 0;
    for &tk in &t[1..] {
        match timing {
            // The last command strictly before the sample (the first one for
            // the first sample).
            CommandTiming::Issued => {
                while next + 1 < commands.len() && commands[next + 1].0 < tk - 1e-9 {
                    next += 1;
                }
            }
            // The first command at or after the sample (the last one after
            // the last command).
            CommandTiming::Held => {
                while next + 1 < commands.len() && commands[next].0 < tk - 1e-9 {
                    next += 1;
                }
            }
        }
        u_in.push(commands[next].1);
    }
    let profile = *sim.cart_profile();
    let cart: Vec<_> = t.iter().map(|tk| profile.at(*tk)).collect();
    let cart_angle: Vec<f64> = cart.iter().map(|k| k.angle).collect();
    let cart_rate: Vec<f64> = cart.iter().map(|k| k.rate).collect();
    let cart_acceleration: Vec<f64> = cart.iter().map(|k| k.acceleration).collect();
    let recording = Recording {
        cart_angle: Some(&cart_angle),
        cart_rate: Some(&cart_rate),
        cart_acceleration: Some(&cart_acceleration),
        ..Recording::new(&t, &gyro, &accel_z, &u_in)
    };
    let result = identify(&recording, sim.model(), &config, Some(&initial))?;
    let parameters = result
        .final_estimate
        .iter()
        .map(|(name, e)| {
            (
                name.to_owned(),
                Identified {
                    estimate: e.value,
                    std: e.std,
                },
            )
        })
        .collect();
    Ok(IdentifiedLog {
        parameters,
        samples: t.len(),
        duration_s: t.last().copied().unwrap_or(0.0) - t[0],
    })
}
