//! Large errors: the square-root approach that both loops use.
//!
//! Each loop is a double integrator (acceleration to error) closed by a PD law
//! written in cascade form, `a = −k_d (ė − ė_sp)` with the rate setpoint
//! `ė_sp = −k_p e`, `k_p = k_P / k_d`: for small errors that is exactly
//! `−k_P e − k_d ė`. For large errors a linear setpoint asks for rates the
//! bounded acceleration cannot stop in time (a PD law with a saturated input
//! overshoots once `|e| > 2 a / k_p²`), and a bounded-input PD never demands
//! less than its bound while the error is large. So beyond the distance
//! `d = a / k_p²` the setpoint follows the braking curve instead,
//!
//! ```text
//! |ė_sp| = k_p |e|                  for |e| ≤ d
//! |ė_sp| = √(2 a (|e| − d/2))       beyond (C¹ at d)
//! ```
//!
//! the speed from which the constant deceleration `a` stops exactly at zero
//! error, and the demanded acceleration is bounded too. With `a` half the bound
//! the loop accelerates at most at the bound, coasts, and brakes at half of it,
//! leaving the other half for the rate loop to follow the curve (and for model
//! error): time-optimal up to a factor, without overshoot. Linear-region
//! behaviour is untouched, so every small-error result (tracking accuracy, the
//! stability of the linear design) is that of the plain PD law.
//!
//! In the controller's scalar `S` (`f64` by default, `f32` onboard).

use quadcart_core::Real;

/// The setpoint speed `|ė_sp|` for an error of size `distance ≥ 0`, with the
/// linear gain `kp` (1/s) and the braking deceleration `deceleration`, and
/// whether the braking curve (not the linear law) gave it.
pub(crate) fn approach_speed<S: Real>(distance: S, kp: S, deceleration: S) -> (S, bool) {
    let linear = deceleration / (kp * kp);
    if distance <= linear {
        (kp * distance, false)
    } else {
        (
            (S::lit(2.0) * deceleration * (distance - S::lit(0.5) * linear)).sqrt(),
            true,
        )
    }
}
