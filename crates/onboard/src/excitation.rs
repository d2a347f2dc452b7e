//! The identification excitation: doublets on roll, pitch and yaw in turn,
//! added to the controller's rotor speeds so that the estimator sees the
//! parameters move the vehicle (thesis section 3.3, persistence of
//! excitation).
//!
//! Each axis gets a doublet, `+amplitude` for one half-period and
//! `−amplitude` for the next, mixed onto the rotors by the signs of their
//! position (roll: `y`, pitch: `−x`) and spin direction (yaw); the result is
//! kept in `[0, 1]`.

use nalgebra::Vector4;
use quadcart_core::vehicle::Rotor;
use quadcart_core::{ROTOR_COUNT, Real};

use crate::error::{OnboardError, positive};

/// How close (relative) below a half-period's end a time counts as at it.
///
/// A control tick can fall on a boundary exactly (at 222 Hz with 0.15 s
/// half-periods, every 1.5 s); the quotient `t / period` is then an integer
/// only up to rounding, and rounding would pick the half-period, differently
/// in `f32` and `f64` and with a period rounded to `f32`. `5e-7` is 4 `f32`
/// ulps, above the 1.5 ulps that rounding the time, the period and the
/// quotient gives; it moves a boundary by 0.3 ms ten minutes into a flight,
/// less than a tick there can be from one (0.45 ms at 222 Hz and 0.15 s). In
/// `f32` the loop's time resolves 61 µs at ten minutes; longer flights want
/// the time from a later origin.
pub const BOUNDARY: f64 = 5e-7;

/// Doublets of `amplitude` (of the normalised rotor speed) with half-periods
/// of `period` (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Excitation<S = f64> {
    amplitude: S,
    period: S,
    /// Per rotor, the sign on the roll, pitch and yaw doublets.
    mix: [[S; 3]; ROTOR_COUNT],
}

impl<S: Real> Excitation<S> {
    /// Doublets of `amplitude` and half-period `period` (s), mixed onto
    /// `rotors`.
    ///
    /// # Errors
    /// [`OnboardError::Setting`] naming `excitation.amplitude` or
    /// `excitation.period` unless both are finite and positive.
    pub fn new(
        amplitude: S,
        period: S,
        rotors: &[Rotor<S>; ROTOR_COUNT],
    ) -> Result<Self, OnboardError> {
        Ok(Self {
            amplitude: positive("excitation.amplitude", amplitude)?,
            period: positive("excitation.period", period)?,
            mix: core::array::from_fn(|i| {
                let r = &rotors[i];
                [
                    r.position.y.signum(),
                    -r.position.x.signum(),
                    r.direction.signum(),
                ]
            }),
        })
    }

    /// The amplitude, of the normalised rotor speed.
    #[must_use]
    pub fn amplitude(&self) -> S {
        self.amplitude
    }

    /// The half-period, s.
    #[must_use]
    pub fn period(&self) -> S {
        self.period
    }

    /// `u_in` with the doublet due at `t` (s, from 0) added, kept in `[0, 1]`.
    ///
    /// The half-period's index and its parity are counted in `S` (exact for
    /// every index below 2²⁴ in `f32`: 93 days at a 0.5 s half-period), so
    /// no integer conversion of a float is needed. A time within
    /// [`BOUNDARY`] (relative) below a half-period's end is at it.
    #[must_use]
    pub fn apply(&self, t: S, u_in: &Vector4<S>) -> Vector4<S> {
        let (two, three) = (S::lit(2.0), S::lit(3.0));
        let half = (t / self.period * (S::one() + S::lit(BOUNDARY))).floor();
        let even = half - two * (half / two).floor() < S::lit(0.5);
        let sign = if even { S::one() } else { -S::one() };
        let pair = (half / two).floor();
        let axis = pair - three * (pair / three).floor();
        let axis = if axis < S::lit(0.5) {
            0
        } else if axis < S::lit(1.5) {
            1
        } else {
            2
        };
        Vector4::from_fn(|i, _| {
            (u_in[i] + self.amplitude * sign * self.mix[i][axis]).clamp(S::zero(), S::one())
        })
    }
}
