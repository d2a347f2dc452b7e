//! Fixed-step fourth-order Runge-Kutta integration of [`Dynamics`].
//!
//! One [`step`] advances `[p, v, q, ω, u]` by the classical RK4 with the motor
//! commands held (zero-order hold, as a flight controller outputs them) and the
//! cart following its profile at each stage time; the attitude is then
//! projected back onto the unit sphere. Allocation-free and deterministic: the
//! same state, input and step always give the same bits. Generic over the
//! scalar `S` (`f64` by default, `f32` onboard) like the model it steps.

use nalgebra::{SVector, Vector3, Vector4};

use crate::{ROTOR_COUNT, Real};

use crate::dynamics::{CartFrame, Dynamics, Input, STATE_DIM, State};
use crate::error::CoreError;
use crate::quaternion::Quaternion;

/// What happened during one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StepReport {
    /// Per rotor: the command was outside `[0, 1]` and was saturated.
    pub saturated: [bool; ROTOR_COUNT],
}

impl StepReport {
    /// Whether any command saturated.
    #[must_use]
    pub fn any_saturated(&self) -> bool {
        self.saturated.iter().any(|s| *s)
    }
}

/// Saturates commands into `[0, 1]` and reports which were outside.
///
/// # Errors
/// [`CoreError::NonFiniteCommand`] for a NaN or infinite command.
pub fn saturate<S: Real>(u_in: &Vector4<S>) -> Result<(Vector4<S>, StepReport), CoreError> {
    let mut report = StepReport::default();
    let mut u = *u_in;
    for i in 0..ROTOR_COUNT {
        if !u[i].is_finite() {
            return Err(CoreError::NonFiniteCommand { rotor: i });
        }
        if u[i] < S::zero() || u[i] > S::one() {
            report.saturated[i] = true;
            u[i] = u[i].clamp(S::zero(), S::one());
        }
    }
    Ok((u, report))
}

/// Advances `state` by `dt` seconds under `input` with one RK4 step.
///
/// On error the state is left untouched.
///
/// # Errors
/// [`CoreError::InvalidTimeStep`] for a non-finite or non-positive `dt`,
/// [`CoreError::NonFiniteCommand`] for a NaN or infinite command, an invalid cart
/// profile, or [`CoreError::StateNotFinite`] if the result is not finite.
///
/// ```
/// use quadcart_core::{Vehicle, dynamics::{Dynamics, Input, State}, integrate};
/// let dynamics = Dynamics::new(Vehicle::prometheus());
/// let mut state = State::at_rest(nalgebra::Vector4::zeros(), 0.0);
/// let report = integrate::step(&dynamics, &mut state, &Input::held(nalgebra::Vector4::zeros()), 0.1)?;
/// assert!(!report.any_saturated());
/// assert!((state.velocity.z + 0.981).abs() < 1e-12); // free fall
/// # Ok::<(), quadcart_core::CoreError>(())
/// ```
pub fn step<S: Real>(
    dynamics: &Dynamics<S>,
    state: &mut State<S>,
    input: &Input<S>,
    dt: S,
) -> Result<StepReport, CoreError> {
    let mut frame = dynamics.frame(&input.cart.at(state.time));
    step_from(dynamics, state, input, dt, &mut frame)
}

/// [`step`] for a simulator that steps on: `frame` is the cart's frame at
/// `state.time` ([`Dynamics::frame`] of `input.cart` then, usually the end
/// frame of the previous step), and becomes the frame at the end of this step,
/// so that each instant's frame is computed once.
///
/// On error the state and the frame are left untouched.
///
/// # Errors
/// As [`step`].
pub fn step_from<S: Real>(
    dynamics: &Dynamics<S>,
    state: &mut State<S>,
    input: &Input<S>,
    dt: S,
    frame: &mut CartFrame<S>,
) -> Result<StepReport, CoreError> {
    if !(dt.is_finite() && dt > S::zero()) {
        return Err(CoreError::InvalidTimeStep { dt: dt.to_f64() });
    }
    input.cart.validate()?;
    let (u_in, report) = saturate(&input.u_in)?;
    let t0 = state.time;
    let x0 = pack(state);
    // The cart's frame at the three instants RK4 visits (the midpoint twice).
    let f0 = &*frame;
    let (half, two) = (S::lit(0.5), S::lit(2.0));
    let fh = dynamics.frame(&input.cart.at(t0 + half * dt));
    let f1 = dynamics.frame(&input.cart.at(t0 + dt));
    let eval = |t: S, frame: &CartFrame<S>, x: &SVector<S, STATE_DIM>| {
        let s = unpack(x, t, frame.kinematics.angle);
        dynamics.derivative(&s, &u_in, frame)
    };
    let k1 = eval(t0, f0, &x0);
    let k2 = eval(t0 + half * dt, &fh, &(x0 + k1 * (half * dt)));
    let k3 = eval(t0 + half * dt, &fh, &(x0 + k2 * (half * dt)));
    let k4 = eval(t0 + dt, &f1, &(x0 + k3 * dt));
    let x1 = x0 + (k1 + k2 * two + k3 * two + k4) * (dt / S::lit(6.0));
    let mut next = unpack(&x1, t0 + dt, f1.kinematics.angle);
    next.attitude = next
        .attitude
        .normalize()
        .map_err(|_| CoreError::StateNotFinite)?;
    if !next.is_finite() {
        return Err(CoreError::StateNotFinite);
    }
    *state = next;
    *frame = f1;
    Ok(report)
}

fn pack<S: Real>(s: &State<S>) -> SVector<S, STATE_DIM> {
    let mut x = SVector::<S, STATE_DIM>::zeros();
    x.fixed_rows_mut::<3>(0).copy_from(&s.position);
    x.fixed_rows_mut::<3>(3).copy_from(&s.velocity);
    x.fixed_rows_mut::<4>(6).copy_from(&s.attitude.to_vector());
    x.fixed_rows_mut::<3>(10).copy_from(&s.omega);
    x.fixed_rows_mut::<4>(13).copy_from(&s.motor);
    x
}

fn unpack<S: Real>(x: &SVector<S, STATE_DIM>, time: S, cart_angle: S) -> State<S> {
    State {
        time,
        position: Vector3::new(x[0], x[1], x[2]),
        velocity: Vector3::new(x[3], x[4], x[5]),
        attitude: Quaternion::new(x[6], x[7], x[8], x[9]),
        omega: Vector3::new(x[10], x[11], x[12]),
        motor: Vector4::new(x[13], x[14], x[15], x[16]),
        cart_angle,
    }
}
