//! What a log can support, measured before the filter runs (`docs/px4.md`).
//!
//! The EKF fits a model driven by the logged motor commands. Logs usually
//! record those far below the controller's rate (10 Hz where the rate loop
//! runs at the IMU's 200-400 Hz), and a zero-order hold of such commands is
//! not what the motors saw: over one 100 ms interval the real command changed
//! 20-40 times, far faster than a motor time constant of tens of
//! milliseconds. Fitting the torque balance or the motor lag to it gives
//! numbers that absorb the staircase, with a standard deviation that only
//! measures how well the filter fitted the wrong input. So:
//!
//! 1. **The commands resolve the motors** when they come per motor (not mixed
//!    here from setpoints), at least every 2.5 IMU periods, and at least
//!    every half motor time constant (the guess). Only then are the motor
//!    time constant, the torque and inertia ratios and the centre-of-mass
//!    offsets estimated.
//! 2. **Excitation**: each axis needs angular acceleration well above what the
//!    gyro noise fakes. The RMS of `ω̇` by a ±25 ms central difference must
//!    reach three times its noise level (from the gyro's second differences,
//!    which white noise dominates) and [`MIN_ANGULAR_ACCELERATION`]. Roll
//!    sets `max_thrust_over_ixx`, pitch `max_thrust_over_iyy`, yaw the two
//!    yaw ratios; the motor time constant needs any axis.
//! 3. **Geometry**: the inertia ratios and the offsets scale with the arm
//!    length, so they need the log's own rotor positions (`CA_ROTOR*`), not
//!    an assumed layout.
//! 4. **The hover balance** `max_thrust_over_mass` needs only
//!    [`MIN_AIRBORNE`] seconds in the air: the mean specific force over the
//!    mean `Σ u²` is unbiased for any command rate, since the errors of a
//!    hold average out.
//!
//! A parameter that fails is not estimated: it keeps its guess and its prior
//! standard deviation, and its reason says why in words.

use quadcart_estimator::{PARAMETER_COUNT, PARAMETER_NAMES};

use crate::load::Px4Log;

/// Seconds airborne needed for the hover balance.
pub const MIN_AIRBORNE: f64 = 2.0;

/// The smallest RMS angular acceleration that counts as excitation, rad/s².
pub const MIN_ANGULAR_ACCELERATION: f64 = 0.1;

/// How many times its noise level the RMS angular acceleration must reach.
pub const EXCITATION_OVER_NOISE: f64 = 3.0;

/// Commands must come at least every this many IMU periods.
pub const MAX_COMMAND_INTERVAL_IN_IMU_PERIODS: f64 = 2.5;

/// Commands must come at least every this fraction of the motor time constant.
pub const MAX_COMMAND_INTERVAL_IN_TIME_CONSTANTS: f64 = 0.5;

/// Half-width of the central difference for `ω̇`, s.
const DIFFERENCE_HALF_WIDTH: f64 = 0.025;

/// What the log supports, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Assessment {
    /// Per parameter (in `PARAMETER_NAMES` order): estimated or not.
    pub identifiable: [bool; PARAMETER_COUNT],
    /// Per parameter: the reason, in words.
    pub reasons: Vec<String>,
    /// Median IMU rate, Hz.
    pub imu_rate_hz: f64,
    /// Median rate of the logged commands, Hz.
    pub command_rate_hz: f64,
    /// The motor time constant the rules compare with, s (the guess).
    pub time_constant: f64,
    /// Whether the commands resolve the motors (rule 1).
    pub commands_resolve: bool,
    /// RMS angular acceleration per body axis over the window, rad/s².
    pub excitation: [f64; 3],
    /// Its noise level per axis, rad/s².
    pub excitation_noise: [f64; 3],
    /// Seconds in the window.
    pub airborne: f64,
    /// `mean(accel_z) / mean(Σ u²)` over the window, m/s² (quadcart's
    /// `max_thrust_over_mass`, thrust per rotor).
    pub hover_balance: f64,
}

impl Assessment {
    /// The parameters not estimated, in `PARAMETER_NAMES` order.
    #[must_use]
    pub fn frozen(&self) -> [bool; PARAMETER_COUNT] {
        self.identifiable.map(|b| !b)
    }

    /// Whether `name` is identifiable (`false` for an unknown name).
    #[must_use]
    pub fn is_identifiable(&self, name: &str) -> bool {
        PARAMETER_NAMES
            .iter()
            .position(|n| *n == name)
            .is_some_and(|i| self.identifiable[i])
    }
}

/// `mean(accel_z) / mean(Σ u²)` over rows `rows` of `log`, m/s²: quadcart's
/// `max_thrust_over_mass` (thrust per rotor) from the hover balance.
#[must_use]
pub fn hover_balance(log: &Px4Log, rows: std::ops::Range<usize>) -> f64 {
    let accel = log.accel[rows.clone()].iter().map(|a| a[2]).sum::<f64>();
    let u2 = log.u_in[rows]
        .iter()
        .map(|u| u.iter().map(|v| v * v).sum::<f64>())
        .sum::<f64>();
    accel / u2
}

/// Assesses rows `rows` of `log` for a motor time constant guess `tau` (s).
#[must_use]
pub fn assess(log: &Px4Log, rows: std::ops::Range<usize>, tau: f64) -> Assessment {
    let t = &log.t[rows.clone()];
    let gyro = &log.gyro[rows.clone()];
    let imu_rate_hz = log.rate_hz();
    let command_rate_hz = log.command_rate_hz();
    let airborne = t.last().copied().unwrap_or(0.0) - t.first().copied().unwrap_or(0.0);
    let hover_balance = hover_balance(log, rows.clone());

    let imu_interval = 1.0 / imu_rate_hz;
    let command_interval = 1.0 / command_rate_hz;
    let per_motor = log.commands.source.is_per_motor();
    let fast_enough = command_interval <= MAX_COMMAND_INTERVAL_IN_IMU_PERIODS * imu_interval;
    let within_lag = command_interval <= MAX_COMMAND_INTERVAL_IN_TIME_CONSTANTS * tau;
    let commands_resolve = per_motor && fast_enough && within_lag;
    let (excitation, excitation_noise) = excitation(t, gyro, imu_rate_hz);
    let excited: [bool; 3] = std::array::from_fn(|a| {
        excitation[a] >= MIN_ANGULAR_ACCELERATION
            && excitation[a] >= EXCITATION_OVER_NOISE * excitation_noise[a]
    });
    let measured = log.geometry.is_measured();

    let command_reason = if commands_resolve {
        String::new()
    } else if !per_motor {
        format!(
            "the log has no per-motor commands: they were mixed here from {}, which ignores \
             PX4's saturation handling",
            log.commands.source.name()
        )
    } else {
        format!(
            "the motor commands are logged at {command_rate_hz:.1} Hz (every {:.0} ms) against an \
             IMU at {imu_rate_hz:.0} Hz and a motor time constant of about {:.0} ms: held between \
             samples they are not what the motors saw, so the torque balance and the motor lag \
             cannot be fitted to them (log the commands at the controller's rate, e.g. PX4's \
             high-rate logging profile)",
            command_interval * 1e3,
            tau * 1e3
        )
    };
    let axis_reason = |a: usize, what: &str| -> Option<String> {
        (!excited[a]).then(|| {
            format!(
                "no {what} excitation: RMS angular acceleration {:.2} rad/s² (noise {:.2}), below \
                 max({MIN_ANGULAR_ACCELERATION}, {EXCITATION_OVER_NOISE} × noise)",
                excitation[a], excitation_noise[a]
            )
        })
    };
    let geometry_reason = (!measured).then(|| {
        format!(
            "the rotor positions are assumed ({}), and this parameter scales with the arm length",
            log.geometry.source
        )
    });
    let short = airborne < MIN_AIRBORNE;
    let short_reason = format!("only {airborne:.1} s in the air, fewer than {MIN_AIRBORNE} s");

    let mut identifiable = [false; PARAMETER_COUNT];
    let mut reasons = Vec::with_capacity(PARAMETER_COUNT);
    for (i, name) in PARAMETER_NAMES.iter().enumerate() {
        let blocker: Option<String> = if short {
            Some(short_reason.clone())
        } else if *name == "max_thrust_over_mass" {
            None
        } else if !commands_resolve {
            Some(command_reason.clone())
        } else {
            match *name {
                "max_thrust_over_ixx" => geometry_reason.clone().or_else(|| axis_reason(0, "roll")),
                "max_thrust_over_iyy" => {
                    geometry_reason.clone().or_else(|| axis_reason(1, "pitch"))
                }
                "max_torque_over_izz" | "max_thrust_over_izz" => axis_reason(2, "yaw"),
                "cog_offset_x" | "cog_offset_y" => geometry_reason.clone(),
                _ => (!excited.iter().any(|e| *e)).then(|| {
                    "no excitation on any axis: the motor lag is seen only in transients".to_owned()
                }),
            }
        };
        identifiable[i] = blocker.is_none();
        reasons.push(blocker.unwrap_or_else(|| match *name {
            "max_thrust_over_mass" => format!(
                "hover balance over {airborne:.1} s in the air (mean specific force over mean Σu²)"
            ),
            "max_thrust_over_ixx" => "roll excitation, commands at the controller's rate".to_owned(),
            "max_thrust_over_iyy" => {
                "pitch excitation, commands at the controller's rate".to_owned()
            }
            "max_torque_over_izz" | "max_thrust_over_izz" => {
                "yaw excitation, commands at the controller's rate".to_owned()
            }
            "cog_offset_x" | "cog_offset_y" => {
                "torque balance with the log's rotor positions, commands at the controller's rate"
                    .to_owned()
            }
            _ => "excitation, commands faster than the motor lag".to_owned(),
        }));
    }
    Assessment {
        identifiable,
        reasons,
        imu_rate_hz,
        command_rate_hz,
        time_constant: tau,
        commands_resolve,
        excitation,
        excitation_noise,
        airborne,
        hover_balance,
    }
}

/// RMS angular acceleration per axis by a ±[`DIFFERENCE_HALF_WIDTH`]
/// central difference, and the level that white gyro noise alone gives it
/// (noise σ from the second differences: `var(Δ²ω) = 6σ²`).
fn excitation(t: &[f64], gyro: &[[f64; 3]], rate_hz: f64) -> ([f64; 3], [f64; 3]) {
    let n = t.len();
    let m = ((DIFFERENCE_HALF_WIDTH * rate_hz).round() as usize).max(1);
    if n < 2 * m + 3 {
        return ([0.0; 3], [f64::INFINITY; 3]);
    }
    let mut rms = [0.0; 3];
    let mut noise = [0.0; 3];
    for a in 0..3 {
        let mut sum = 0.0;
        let mut count = 0.0_f64;
        for k in m..n - m {
            let span = t[k + m] - t[k - m];
            if span > 0.0 {
                let d = (gyro[k + m][a] - gyro[k - m][a]) / span;
                sum += d * d;
                count += 1.0;
            }
        }
        rms[a] = (sum / count.max(1.0)).sqrt();
        let second: f64 = (1..n - 1)
            .map(|k| {
                let d = gyro[k + 1][a] - 2.0 * gyro[k][a] + gyro[k - 1][a];
                d * d
            })
            .sum::<f64>()
            / (n - 2) as f64;
        let sigma = (second / 6.0).sqrt();
        let span = 2.0 * m as f64 / rate_hz;
        noise[a] = sigma * std::f64::consts::SQRT_2 / span;
    }
    (rms, noise)
}
