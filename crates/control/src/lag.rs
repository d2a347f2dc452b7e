//! Motor-lag compensation: a lead on the commanded rotor speed.
//!
//! Each motor follows its command through a first-order lag,
//! `u̇ = (u_in − u)/τ` (thesis (2.22)). To make the speed `u` follow a desired
//! `u_d(t)`, the command must be `u_in = u_d + τ u̇_d`, the lag's inverse. With
//! the derivative taken as the backward difference over the controller period
//! `Δt`,
//!
//! ```text
//! u_in = clamp(u_d + (τ/Δt) (u_d − u_d,prev), 0, 1)
//! ```
//!
//! For a ramp `u_d = s t` the lagged speed is then exactly `s t` again (in
//! continuous time), so the lag `τ` (40 ms on the *Prometheus*) shrinks to the
//! hold's half period (2.3 ms at 222 Hz). The lead amplifies steps by `τ/Δt`
//! (≈ 9 at 222 Hz), which the clamp to `[0, 1]` bounds; the allocated thrusts
//! (`Command::thrusts`) are the steady-state targets, without the lead. The
//! memory is the previous desired speed, cleared by `Controller::reset`; the
//! first step after it has no lead.
//!
//! In the controller's scalar `S` (`f64` by default, `f32` onboard).

use nalgebra::Vector4;
use quadcart_core::Real;

/// The lead `u_d + (τ/Δt)(u_d − u_prev)` clamped to `[0, 1]`, per rotor, with
/// time constants `tau` (s) and controller period `dt` (s).
pub(crate) fn lead<S: Real>(
    desired: &Vector4<S>,
    previous: &Vector4<S>,
    tau: &Vector4<S>,
    dt: S,
) -> Vector4<S> {
    Vector4::from_fn(|i, _| {
        (desired[i] + tau[i] / dt * (desired[i] - previous[i])).clamp(S::zero(), S::one())
    })
}
