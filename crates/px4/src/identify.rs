//! Identification of a PX4 log: what the log supports, estimated; the rest
//! flagged, physically checked, and compared with PX4's own figures.
//!
//! 1. Load ([`Px4Log`]) and select the window ([`crate::window`]).
//! 2. The vehicle: the caller's (its rotors matched to PX4's by bearing), or
//!    one built from the log's geometry with guesses from the hover
//!    ([`vehicle_from_log`]).
//! 3. Assess ([`crate::identifiability`]) and freeze what the log cannot
//!    support: those keep their guess and prior σ.
//! 4. Run the EKF of `quadcart-estimator` over the window.
//! 5. Check every estimate for plausibility ([`crate::plausibility`]) and
//!    compare with PX4's `hover_thrust_estimate` and `esc_status`
//!    ([`crate::crosscheck`]).

use std::ops::Range;
use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use quadcart_core::error::Sig;
use quadcart_core::vehicle::{Body, Rotor};
use quadcart_core::{ROTOR_COUNT, Vehicle};
use quadcart_estimator::{
    CommandTiming, EkfConfig, Identification, Parameters, Recording, identify as run_ekf,
};

use crate::crosscheck::{CrossChecks, cross_check};
use crate::error::Px4Error;
use crate::geometry::{Geometry, frd_to_flu};
use crate::identifiability::{Assessment, assess, hover_balance};
use crate::load::{LoadOptions, Px4Log, TOPICS};
use crate::plausibility::{Check, check};
use crate::ulog::Ulog;
use crate::window::{WindowOptions, airborne_window};

/// Mass guessed for a vehicle built from the log, kg. Only ratios are
/// identified, so it sets nothing but the absolute numbers of the vehicle.
pub const DEFAULT_MASS: f64 = 1.5;

/// Motor time constant guessed for a vehicle built from the log, s.
pub const DEFAULT_TIME_CONSTANT: f64 = 0.04;

/// Radius of gyration about x and y guessed for a vehicle built from the
/// log, as a fraction of the arm length (a quadrotor's arms, motors and
/// battery), and about z.
pub const GYRATION_XY: f64 = 0.4;
/// See [`GYRATION_XY`].
pub const GYRATION_Z: f64 = 0.55;

/// Which samples to identify on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WindowChoice {
    /// The airborne window found from the commands.
    Airborne(WindowOptions),
    /// `(t_start, t_end)`, s from the log start, inclusive.
    Range(f64, f64),
    /// The whole log.
    All,
}

impl Default for WindowChoice {
    fn default() -> Self {
        Self::Airborne(WindowOptions::default())
    }
}

/// How to identify a log.
#[derive(Debug, Clone, Default)]
pub struct IdentifyOptions {
    /// How to read it.
    pub load: LoadOptions,
    /// Which samples.
    pub window: WindowChoice,
    /// How the held commands are timed for the filter (default
    /// [`CommandTiming::Held`]: row `k` held over `(t[k−1], t[k]]`).
    pub commands: CommandTiming,
    /// The filter's settings; its `frozen` is combined with the assessment.
    pub config: EkfConfig,
    /// Initial parameters overriding the vehicle's.
    pub initial: Option<Parameters>,
    /// The vehicle; `None` builds one from the log ([`vehicle_from_log`]).
    pub vehicle: Option<Vehicle>,
    /// Mass guess for a vehicle built from the log, kg (default [`DEFAULT_MASS`]).
    pub mass: Option<f64>,
    /// Motor time constant guess for a vehicle built from the log, s
    /// (default [`DEFAULT_TIME_CONSTANT`]).
    pub time_constant: Option<f64>,
    /// The cart angle held for every sample, rad (PX4 does not log a cart).
    pub cart_angle: Option<f64>,
    /// The accelerometer's position in the body frame (FLU, m); `None` takes
    /// PX4's `EKF2_IMU_POS_X/Y/Z` (FRD) from the log, else the origin.
    pub imu_position: Option<Vector3<f64>>,
    /// Estimate every parameter whatever the assessment says (for studies of
    /// the filter itself; the flags still say what the log supports).
    pub estimate_all: bool,
}

/// The identification of a PX4 log.
#[derive(Debug, Clone)]
pub struct Px4Identification {
    /// The log as read.
    pub log: Px4Log,
    /// The IMU rows identified on.
    pub rows: Range<usize>,
    /// Their first and last time, s.
    pub window: (f64, f64),
    /// The vehicle whose parameters were the guesses.
    pub vehicle: Vehicle,
    /// Whether it was built from the log.
    pub vehicle_from_log: bool,
    /// The guesses.
    pub guess: Parameters,
    /// What the log supports.
    pub assessment: Assessment,
    /// The filter's result (frozen parameters at their guesses).
    pub estimates: Identification,
    /// Plausibility of every final estimate.
    pub checks: Vec<Check>,
    /// PX4's own figures.
    pub px4: CrossChecks,
}

/// Identifies the log at `path`.
///
/// # Errors
/// Every error of [`Px4Log::read`], [`Px4Error::Argument`] for an empty
/// window or bad option, and [`Px4Error::Identify`] from the filter.
pub fn identify(path: &Path, options: &IdentifyOptions) -> Result<Px4Identification, Px4Error> {
    let mut load = options.load;
    let ulog = Ulog::read(path, Some(&TOPICS))?;
    if load.motor_order.is_none()
        && let Some(vehicle) = &options.vehicle
    {
        let geometry = Geometry::of_log(&ulog, load.frame)?;
        load.motor_order = Some(match_motor_order(vehicle, &geometry)?);
    }
    let log = Px4Log::from_ulog(ulog, &path.display().to_string(), &load)?;
    identify_log(log, options)
}

/// Identifies a loaded log (its `motor_order` must suit `options.vehicle`).
///
/// # Errors
/// As [`identify`].
pub fn identify_log(log: Px4Log, options: &IdentifyOptions) -> Result<Px4Identification, Px4Error> {
    let rows = select(&log, options.window)?;
    let window = (log.t[rows.start], log.t[rows.end - 1]);
    let (vehicle, vehicle_from_log) = match &options.vehicle {
        Some(v) => (*v, false),
        None => (
            vehicle_from_log(
                &log.geometry,
                hover_balance(&log, rows.clone()),
                options.mass.unwrap_or(DEFAULT_MASS),
                options.time_constant.unwrap_or(DEFAULT_TIME_CONSTANT),
            )?,
            true,
        ),
    };
    let angle = options.cart_angle.unwrap_or(0.0);
    let guess = options
        .initial
        .unwrap_or_else(|| Parameters::from_vehicle(&vehicle, angle));
    let assessment = assess(&log, rows.clone(), guess.motor_time_constant);
    let mut config = options.config;
    if !options.estimate_all {
        for (f, a) in config.frozen.iter_mut().zip(assessment.frozen()) {
            *f |= a;
        }
    }
    config.imu_position = options.imu_position.unwrap_or_else(|| {
        let get = |axis: &str| {
            log.ulog
                .parameter(&format!("EKF2_IMU_POS_{axis}"))
                .unwrap_or(0.0)
        };
        frd_to_flu(&Vector3::new(get("X"), get("Y"), get("Z")))
    });
    if !assessment.commands_resolve {
        widen_measurement_noise(&mut config, &log, rows.clone(), &assessment);
    }
    let t = &log.t[rows.clone()];
    let gyro = &log.gyro[rows.clone()];
    let accel_z: Vec<f64> = log.accel[rows.clone()].iter().map(|a| a[2]).collect();
    let u_in = &log.u_in[rows.clone()];
    let angles = options.cart_angle.map(|a| vec![a; t.len()]);
    let mut recording = Recording::new(t, gyro, &accel_z, u_in);
    recording.commands = options.commands;
    recording.cart_angle = angles.as_deref();
    let estimates = run_ekf(&recording, &vehicle, &config, Some(&guess))?;
    let checks = check(&estimates, &assessment, &log.geometry, &vehicle);
    let px4 = cross_check(&log, rows.clone());
    Ok(Px4Identification {
        log,
        rows,
        window,
        vehicle,
        vehicle_from_log,
        guess,
        assessment,
        estimates,
        checks,
        px4,
    })
}

/// With commands that do not resolve the motors, the model cannot predict
/// the measurements to the sensors' noise: the held staircase leaves errors
/// of the accelerometer around the hover balance and of the gyro around its
/// mean that are far larger than the noise, and correlated over a command
/// interval. The measurement noise is widened to what the data show, each
/// error's RMS times `√k` for `k` IMU samples per command (the effective
/// number of independent samples is `N / k`), so the hover balance gets an
/// honest σ and the robust weighting does not mistake the staircase for
/// outliers. Never narrower than the configured noise.
fn widen_measurement_noise(
    config: &mut EkfConfig,
    log: &Px4Log,
    rows: Range<usize>,
    assessment: &Assessment,
) {
    let k = (assessment.imu_rate_hz / assessment.command_rate_hz).max(1.0);
    let n = rows.len() as f64;
    let accel = rows
        .clone()
        .map(|i| {
            let u2: f64 = log.u_in[i].iter().map(|u| u * u).sum();
            (log.accel[i][2] - assessment.hover_balance * u2).powi(2)
        })
        .sum::<f64>()
        / n;
    let mut mean = [0.0; 3];
    for i in rows.clone() {
        for (m, g) in mean.iter_mut().zip(log.gyro[i]) {
            *m += g / n;
        }
    }
    let gyro = rows
        .map(|i| {
            (0..3)
                .map(|a| (log.gyro[i][a] - mean[a]).powi(2))
                .sum::<f64>()
                / 3.0
        })
        .sum::<f64>()
        / n;
    let noise = &mut config.measurement_noise;
    noise.accel_std = noise.accel_std.max(accel.sqrt() * k.sqrt());
    noise.gyro_std = noise.gyro_std.max(gyro.sqrt() * k.sqrt());
}

/// The rows of `choice`.
fn select(log: &Px4Log, choice: WindowChoice) -> Result<Range<usize>, Px4Error> {
    let rows = match choice {
        WindowChoice::Airborne(options) => {
            let (a, b) = airborne_window(log, options)?;
            a..b + 1
        }
        WindowChoice::All => 0..log.t.len(),
        WindowChoice::Range(t0, t1) => {
            if !(t0.is_finite() && t1.is_finite()) {
                return Err(Px4Error::Argument {
                    argument: "window",
                    reason: format!("(t_start, t_end) must be finite, got ({t0}, {t1})"),
                });
            }
            let a = log.t.partition_point(|&t| t < t0);
            let b = log.t.partition_point(|&t| t <= t1);
            a..b.max(a)
        }
    };
    if rows.len() < 2 {
        let (first, last) = (log.t[0], log.t[log.t.len() - 1]);
        return Err(Px4Error::Argument {
            argument: "window",
            reason: format!(
                "it holds fewer than 2 IMU samples of {} (which spans {first:.3} to {last:.3} s)",
                log.path
            ),
        });
    }
    Ok(rows)
}

/// A vehicle with the log's rotor geometry (PX4's motor order) and guesses:
/// `max_thrust_over_mass` the hover balance, inertia from radii of gyration
/// [`GYRATION_XY`] and [`GYRATION_Z`] of the arm length, reaction torque
/// `|CA_ROTORn_KM|` times the thrust, and the time constant `tau`.
///
/// # Errors
/// [`Px4Error::Argument`] for a mass, time constant or hover balance that is
/// not finite and positive, or a geometry that quadcart cannot fly.
pub fn vehicle_from_log(
    geometry: &Geometry,
    hover_balance: f64,
    mass: f64,
    tau: f64,
) -> Result<Vehicle, Px4Error> {
    for (argument, value) in [("mass", mass), ("time_constant", tau)] {
        if !(value.is_finite() && value > 0.0) {
            return Err(Px4Error::Argument {
                argument,
                reason: format!("must be finite and positive, got {}", Sig(value)),
            });
        }
    }
    if !(hover_balance.is_finite() && hover_balance > 0.0) {
        return Err(Px4Error::Argument {
            argument: "window",
            reason: format!(
                "the hover balance (mean specific force over mean Σu²) is {hover_balance}: \
                 the window holds no powered flight"
            ),
        });
    }
    let arm = geometry.arm_length();
    let max_thrust = hover_balance * mass;
    let ixy = mass * (GYRATION_XY * arm).powi(2);
    let izz = mass * (GYRATION_Z * arm).powi(2);
    let rotors: [Rotor; ROTOR_COUNT] = std::array::from_fn(|j| {
        let r = geometry.rotors[j];
        Rotor {
            position: r.position,
            axis: r.axis,
            direction: r.direction,
            max_thrust,
            max_torque: r.moment_ratio * max_thrust,
            time_constant: tau,
        }
    });
    let body = Body {
        mass,
        inertia: Matrix3::from_diagonal(&Vector3::new(ixy, ixy, izz)),
        centre_of_mass: Vector3::zeros(),
    };
    Vehicle::new(body, rotors, None).map_err(|e| Px4Error::Argument {
        argument: "vehicle",
        reason: format!("the log's rotor geometry does not make a flyable vehicle: {e}"),
    })
}

/// The PX4 motor of each of `vehicle`'s rotors: the assignment of least total
/// bearing difference about body z, each within 45° and spinning the same way.
///
/// # Errors
/// [`Px4Error::Argument`] (naming `motor_order`) when no assignment fits.
pub fn match_motor_order(
    vehicle: &Vehicle,
    geometry: &Geometry,
) -> Result<[usize; ROTOR_COUNT], Px4Error> {
    let bearing = |p: &Vector3<f64>| p.y.atan2(p.x);
    let gap = |a: f64, b: f64| {
        let d = (a - b).rem_euclid(std::f64::consts::TAU);
        d.min(std::f64::consts::TAU - d)
    };
    let ours: Vec<f64> = vehicle
        .rotors()
        .iter()
        .map(|r| bearing(&r.position))
        .collect();
    let theirs: Vec<f64> = geometry
        .rotors
        .iter()
        .map(|r| bearing(&r.position))
        .collect();
    let mut best: Option<(f64, [usize; ROTOR_COUNT])> = None;
    for order in permutations() {
        let total: f64 = (0..ROTOR_COUNT)
            .map(|i| gap(ours[i], theirs[order[i]]))
            .sum();
        if best.is_none_or(|(b, _)| total < b) {
            best = Some((total, order));
        }
    }
    let Some((_, order)) = best else {
        return Err(Px4Error::Argument {
            argument: "motor_order",
            reason: "no assignment of rotors".to_owned(),
        });
    };
    for i in 0..ROTOR_COUNT {
        let j = order[i];
        if gap(ours[i], theirs[j]) > std::f64::consts::FRAC_PI_4 {
            return Err(Px4Error::Argument {
                argument: "motor_order",
                reason: format!(
                    "the vehicle's rotor {i} has no PX4 rotor ({}) within 45°; pass motor_order",
                    geometry.source
                ),
            });
        }
        let ours_direction = vehicle.rotors()[i].direction;
        if ours_direction != geometry.rotors[j].direction {
            return Err(Px4Error::Argument {
                argument: "motor_order",
                reason: format!(
                    "the vehicle's rotor {i} (direction {ours_direction:+.0}) sits where PX4's \
                     Motor{} turns the other way (CA_ROTOR{j}_KM); pass motor_order",
                    j + 1
                ),
            });
        }
    }
    Ok(order)
}

/// The 24 orders of four rotors.
fn permutations() -> Vec<[usize; ROTOR_COUNT]> {
    let mut out = Vec::with_capacity(24);
    for a in 0..4 {
        for b in 0..4 {
            for c in 0..4 {
                for d in 0..4 {
                    let p = [a, b, c, d];
                    if (0..4).all(|k| p.contains(&k)) {
                        out.push(p);
                    }
                }
            }
        }
    }
    out
}
