//! When the vehicle flew, from the motor commands alone (no land detector).
//!
//! 1. The longest stretch in which the mean command is at least
//!    `min_command` (the motors are driven).
//! 2. The median of the mean command over it is the hover command.
//! 3. The window runs from the first to the last sample of that stretch at
//!    which the mean command reaches `hover_fraction` of hover: on the ground
//!    the take-off ramp rises to hover before lift-off and the command falls
//!    after touchdown, while a descent in flight dips below hover without
//!    ending the window.

use quadcart_core::ROTOR_COUNT;
use quadcart_core::error::Sig;

use crate::commands::median;
use crate::error::Px4Error;
use crate::load::Px4Log;

/// The thresholds of [`airborne_window`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowOptions {
    /// In `(0, 1)`: above ground idle, below hover (default 0.25).
    pub min_command: f64,
    /// In `(0, 1]` (default 0.95).
    pub hover_fraction: f64,
}

impl Default for WindowOptions {
    fn default() -> Self {
        Self {
            min_command: 0.25,
            hover_fraction: 0.95,
        }
    }
}

/// The airborne window `(first, last)` as IMU sample indices of `log`.
///
/// # Errors
/// [`Px4Error::Argument`] for a threshold out of range or a mean command
/// that never reaches `min_command`.
pub fn airborne_window(log: &Px4Log, options: WindowOptions) -> Result<(usize, usize), Px4Error> {
    airborne_rows(&log.u_in, options, &log.path)
}

/// The airborne window `(first, last)` as indices of the motor commands
/// `u_in` (one row per sample); `origin` names them in errors.
///
/// ```
/// use quadcart_px4::window::{WindowOptions, airborne_rows};
/// let mut u = vec![[0.1; 4]; 10];
/// for row in &mut u[3..8] {
///     *row = [0.5; 4];
/// }
/// assert_eq!(airborne_rows(&u, WindowOptions::default(), "<doc>")?, (3, 7));
/// # Ok::<(), quadcart_px4::Px4Error>(())
/// ```
///
/// # Errors
/// As [`airborne_window`].
pub fn airborne_rows(
    u_in: &[[f64; ROTOR_COUNT]],
    options: WindowOptions,
    origin: &str,
) -> Result<(usize, usize), Px4Error> {
    let WindowOptions {
        min_command,
        hover_fraction,
    } = options;
    if !(min_command > 0.0 && min_command < 1.0) {
        return Err(Px4Error::Argument {
            argument: "min_command",
            reason: format!("must be in (0, 1), got {}", Sig(min_command)),
        });
    }
    if !(hover_fraction > 0.0 && hover_fraction <= 1.0) {
        return Err(Px4Error::Argument {
            argument: "hover_fraction",
            reason: format!("must be in (0, 1], got {}", Sig(hover_fraction)),
        });
    }
    let mean: Vec<f64> = u_in
        .iter()
        .map(|u| u.iter().sum::<f64>() / u.len() as f64)
        .collect();
    let mut best: Option<(usize, usize)> = None;
    let mut start = None;
    for (k, &m) in mean
        .iter()
        .chain(std::iter::once(&f64::NEG_INFINITY))
        .enumerate()
    {
        match (m >= min_command, start) {
            (true, None) => start = Some(k),
            (false, Some(s)) => {
                if best.is_none_or(|(a, b)| k - s > b - a) {
                    best = Some((s, k));
                }
                start = None;
            }
            _ => {}
        }
    }
    let Some((a, b)) = best else {
        return Err(Px4Error::Argument {
            argument: "min_command",
            reason: format!("the mean motor command never reaches {min_command} in {origin}"),
        });
    };
    // The stretch is never empty: it starts at a sample above `min_command`.
    let hover = median(&mut mean[a..b].to_vec()).unwrap_or(min_command);
    let level = hover_fraction * hover;
    let first = (a..b).find(|&k| mean[k] >= level).unwrap_or(a);
    let last = (a..b).rev().find(|&k| mean[k] >= level).unwrap_or(b - 1);
    Ok((first, last))
}
