//! The onboard reference: a planned piecewise-polynomial trajectory in fixed
//! storage, evaluated to [`FlatOutput`]s without an allocator.
//!
//! A trajectory is planned on a companion computer (`quadcart-planner`'s
//! `Trajectory`, which lives in `Vec`s) and uploaded to the flight controller,
//! which has no heap. [`Reference<N, S, C>`] holds up to `N` segments of up to `C`
//! coefficients per axis (degree `C − 1`, by default [`MAX_DEGREE`] = 15, the
//! planner's highest). Segment `i` covers `t ∈ [tᵢ, tᵢ + Tᵢ]` with
//! `pᵢ(s) = Σ_j c[i][axis][j] sʲ` and `ψᵢ(s) = Σ_j y[i][j] sʲ` in local seconds
//! `s = t − tᵢ`, ascending powers, SI units: the planner's layout.
//!
//! [`Reference::evaluate`] locates `t` as the planner does (a knot belongs to
//! the segment it starts; times outside `[0, duration]` clamp to the ends)
//! and evaluates with the planner's own evaluator
//! ([`polynomial::evaluate_derivatives`]), so in f64 it returns
//! `Trajectory::derivatives::<5>` and `Trajectory::yaw_derivatives::<3>` bit
//! for bit. Unlike the planner, it also clamps times beyond its rounding
//! slack: a controller that runs past the end holds the final state.
//!
//! The numbers are of the scalar `S` (`f64` by default, `f32` onboard):
//! [`Reference::cast`] turns the companion computer's `f64` reference into the
//! `f32` one a flight controller evaluates (`Reference<16, f32>`).
//!
//! `size_of::<Reference<N, S, C>>()` is about `b (4C + 2) N` bytes, `b` the
//! scalar's size (8.4 kB for 16 segments of degree 15 in `f64`, half that in
//! `f32`); on a flight controller keep it in a `static` rather than on the
//! stack.
//!
//! ```
//! use quadcart_core::reference::Reference;
//!
//! // One axis moving as p(s) = s² for 1 s, then 1 + 2s for 1 s; no yaw.
//! let mut reference = Reference::<4>::new(2, None)?;
//! reference.push(1.0, [&[0.0, 0.0, 1.0], &[0.0; 3], &[1.0, 0.0, 0.0]], &[])?;
//! reference.push(1.0, [&[1.0, 2.0, 0.0], &[0.0; 3], &[1.0, 0.0, 0.0]], &[])?;
//! let flat = reference.evaluate(1.5)?;
//! assert_eq!(flat.position.x, 2.0);
//! assert_eq!(flat.velocity.x, 2.0);
//! assert_eq!(flat.acceleration.x, 0.0); // t = 1.5 s is in the second segment
//! assert_eq!(reference.evaluate(1.0)?.acceleration.x, 0.0); // so is its start
//! assert_eq!(reference.evaluate(9.0)?.position.x, 3.0); // held at the end
//! # Ok::<(), quadcart_core::CoreError>(())
//! ```

use nalgebra::Vector3;

use crate::Real;
use crate::error::{CoreError, Field};
use crate::flatness::FlatOutput;
use crate::polynomial::{self, MAX_DEGREE};

/// A piecewise-polynomial trajectory of position and yaw with room for `N`
/// segments of `C` coefficients per axis (degree at most `C − 1`), in the
/// scalar `S` (`f64` by default).
///
/// Every segment has the same position degree and the same yaw degree (or no
/// yaw, which evaluates to 0 rad), as the planner's trajectories do.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference<const N: usize, S = f64, const C: usize = { MAX_DEGREE + 1 }> {
    /// Segment start times `tᵢ`, s; the first `len` are used.
    starts: [S; N],
    /// Segment durations `Tᵢ`, s.
    durations: [S; N],
    /// The end time `t_{m−1} + T_{m−1}`, s (0 when empty).
    end: S,
    /// Position coefficients `[segment][axis][power]`, m/sʲ.
    position: [[[S; C]; 3]; N],
    /// Yaw coefficients `[segment][power]`, rad/sʲ.
    yaw: [[S; C]; N],
    /// Segments in use.
    len: usize,
    /// Position coefficients per axis, `degree + 1`.
    coefficients: usize,
    /// Yaw coefficients, `yaw_degree + 1`, or 0 without yaw.
    yaw_coefficients: usize,
}

impl<const N: usize, S: Real, const C: usize> Reference<N, S, C> {
    /// An empty reference for position polynomials of degree `degree` and yaw
    /// polynomials of degree `yaw_degree` (`None`: no yaw track, yaw 0 rad).
    ///
    /// # Errors
    /// [`CoreError::DegreeTooHigh`] for a degree above `C − 1`.
    pub fn new(degree: usize, yaw_degree: Option<usize>) -> Result<Self, CoreError> {
        let check = |path, degree: usize| {
            if degree < C {
                Ok(degree + 1)
            } else {
                Err(CoreError::DegreeTooHigh {
                    field: Field::new(path),
                    degree,
                    max: C.saturating_sub(1),
                })
            }
        };
        let coefficients = check("reference.degree", degree)?;
        let yaw_coefficients = match yaw_degree {
            Some(d) => check("reference.yaw_degree", d)?,
            None => 0,
        };
        Ok(Self {
            starts: [S::zero(); N],
            durations: [S::zero(); N],
            end: S::zero(),
            position: [[[S::zero(); C]; 3]; N],
            yaw: [[S::zero(); C]; N],
            len: 0,
            coefficients,
            yaw_coefficients,
        })
    }

    /// A reference from the planner's layout: `m` segment `durations` (s),
    /// `position` coefficients `(m, 3, degree + 1)` and `yaw` coefficients
    /// `(m, yaw_degree + 1)` (empty without yaw), row-major, local seconds,
    /// ascending powers. Start times are the running sums of the durations,
    /// summed as the planner sums them.
    ///
    /// # Errors
    /// As [`Self::new`]; [`CoreError::TooManySegments`] for `m > N`;
    /// [`CoreError::WrongLength`] when `position` or `yaw` does not hold `m`
    /// rows; then as [`Self::push`] for the first bad segment.
    pub fn from_parts(
        degree: usize,
        yaw_degree: Option<usize>,
        durations: &[S],
        position: &[S],
        yaw: &[S],
    ) -> Result<Self, CoreError> {
        let mut reference = Self::new(degree, yaw_degree)?;
        let m = durations.len();
        if m > N {
            return Err(CoreError::TooManySegments {
                segments: m,
                capacity: N,
            });
        }
        let (n, ny) = (reference.coefficients, reference.yaw_coefficients);
        let length = |path, expected: usize, got: usize| {
            if expected == got {
                Ok(())
            } else {
                Err(CoreError::WrongLength {
                    field: Field::new(path),
                    expected,
                    got,
                })
            }
        };
        length("reference.position", m * 3 * n, position.len())?;
        length("reference.yaw", m * ny, yaw.len())?;
        for (i, duration) in durations.iter().enumerate() {
            let row = &position[i * 3 * n..(i + 1) * 3 * n];
            reference.push(
                *duration,
                [&row[..n], &row[n..2 * n], &row[2 * n..]],
                &yaw[i * ny..(i + 1) * ny],
            )?;
        }
        Ok(reference)
    }

    /// Appends a segment of `duration` s that starts where the last one ends
    /// (at 0 s for the first), with the `degree + 1` ascending coefficients of
    /// each position axis (m/sʲ) and the `yaw_degree + 1` of yaw (rad/sʲ;
    /// empty without yaw). On an error the reference is unchanged.
    ///
    /// # Errors
    /// [`CoreError::TooManySegments`] when all `N` segments are in use;
    /// [`CoreError::NonFinite`] or [`CoreError::NonPositive`] for the duration;
    /// [`CoreError::WrongLength`] or [`CoreError::NonFinite`] for the
    /// coefficients; [`CoreError::NonIncreasingTime`] when the duration is lost
    /// in rounding against the start time; [`CoreError::Overflow`] when the end
    /// time overflows.
    pub fn push(&mut self, duration: S, position: [&[S]; 3], yaw: &[S]) -> Result<(), CoreError> {
        let i = self.len;
        if i >= N {
            return Err(CoreError::TooManySegments {
                segments: i + 1,
                capacity: N,
            });
        }
        let field = |path| Field::indexed(path, i);
        if !duration.is_finite() {
            return Err(CoreError::NonFinite {
                field: field("reference.segment.duration"),
            });
        }
        if duration <= S::zero() {
            return Err(CoreError::NonPositive {
                field: field("reference.segment.duration"),
                value: duration.to_f64(),
            });
        }
        let coefficients = |path, values: &[S], expected: usize| {
            if values.len() != expected {
                Err(CoreError::WrongLength {
                    field: field(path),
                    expected,
                    got: values.len(),
                })
            } else if values.iter().all(|c| c.is_finite()) {
                Ok(())
            } else {
                Err(CoreError::NonFinite { field: field(path) })
            }
        };
        for axis in position {
            coefficients("reference.segment.position", axis, self.coefficients)?;
        }
        coefficients("reference.segment.yaw", yaw, self.yaw_coefficients)?;
        let start = self.end;
        let end = start + duration;
        if !end.is_finite() {
            return Err(CoreError::Overflow {
                field: field("reference.segment.duration"),
                quantity: "the end time",
            });
        }
        if end <= start {
            return Err(CoreError::NonIncreasingTime {
                segment: i,
                start: start.to_f64(),
                end: end.to_f64(),
            });
        }
        self.starts[i] = start;
        self.durations[i] = duration;
        for (row, axis) in self.position[i].iter_mut().zip(position) {
            row[..axis.len()].copy_from_slice(axis);
        }
        self.yaw[i][..yaw.len()].copy_from_slice(yaw);
        self.end = end;
        self.len = i + 1;
        Ok(())
    }

    /// Removes every segment (to upload another trajectory of the same degrees).
    pub fn clear(&mut self) {
        self.len = 0;
        self.end = S::zero();
    }

    /// The number of segments it can hold, `N`.
    #[must_use]
    pub const fn capacity(&self) -> usize {
        N
    }

    /// Segments in use.
    #[must_use]
    pub const fn segment_count(&self) -> usize {
        self.len
    }

    /// The position polynomials' degree.
    #[must_use]
    pub const fn degree(&self) -> usize {
        self.coefficients - 1
    }

    /// The yaw polynomials' degree, `None` without yaw.
    #[must_use]
    pub const fn yaw_degree(&self) -> Option<usize> {
        self.yaw_coefficients.checked_sub(1)
    }

    /// Total duration, s (0 when empty).
    #[must_use]
    pub const fn duration(&self) -> S {
        self.end
    }

    /// Segment start times `t₀ = 0, t₁, …, t_{m−1}`, s.
    #[must_use]
    pub fn start_times(&self) -> &[S] {
        &self.starts[..self.len]
    }

    /// Segment durations, s.
    #[must_use]
    pub fn durations(&self) -> &[S] {
        &self.durations[..self.len]
    }

    /// The segment that `t` (s) falls in and the local time in it, s: `t`
    /// clamped to `[0, duration]`, a knot `tᵢ` in segment `i` at local time 0,
    /// the end in the last segment at its duration.
    ///
    /// # Errors
    /// [`CoreError::EmptyReference`] without segments,
    /// [`CoreError::NonFinite`] (`t`) for a NaN or infinite time.
    pub fn locate(&self, t: S) -> Result<(usize, S), CoreError> {
        let m = self.len;
        if m == 0 {
            return Err(CoreError::EmptyReference);
        }
        if !t.is_finite() {
            return Err(CoreError::NonFinite {
                field: Field::new("t"),
            });
        }
        let t = t.clamp(S::zero(), self.end);
        let i = self.starts[1..m].partition_point(|&s| s <= t);
        Ok((i, (t - self.starts[i]).min(self.durations[i])))
    }

    /// The flat outputs at `t` (s): position (m) through snap (m/s⁴), yaw
    /// (rad) through its second derivative (rad/s²); derivatives above a
    /// polynomial's degree are 0. Times outside `[0, duration]` give the ends.
    ///
    /// # Errors
    /// As [`Self::locate`].
    pub fn evaluate(&self, t: S) -> Result<FlatOutput<S>, CoreError> {
        let (i, s) = self.locate(t)?;
        let mut p = [Vector3::zeros(); 5];
        let mut values = [S::zero(); 5];
        for (axis, coefficients) in self.position[i].iter().enumerate() {
            polynomial::evaluate_derivatives(&coefficients[..self.coefficients], s, &mut values);
            for (o, v) in p.iter_mut().zip(values.iter()) {
                o[axis] = *v;
            }
        }
        let mut yaw = [S::zero(); 3];
        polynomial::evaluate_derivatives(&self.yaw[i][..self.yaw_coefficients], s, &mut yaw);
        Ok(FlatOutput::from_derivatives(p, yaw))
    }

    /// The same reference in another scalar type, every coefficient and
    /// duration rounded to `T` and the segments pushed again in order, so that
    /// the start times are `T`'s running sums (exact for `f64`, where the
    /// result equals `self`).
    ///
    /// # Errors
    /// As [`Self::push`], for a segment that `T` cannot hold: a duration lost in
    /// rounding against its start time, a coefficient beyond `T`'s range.
    pub fn cast<T: Real>(&self) -> Result<Reference<N, T, C>, CoreError> {
        let mut cast = Reference::new(self.degree(), self.yaw_degree())?;
        let (n, ny) = (self.coefficients, self.yaw_coefficients);
        for i in 0..self.len {
            let axis = |a: usize| -> [T; C] { self.position[i][a].map(Real::cast) };
            let (x, y, z) = (axis(0), axis(1), axis(2));
            let yaw = self.yaw[i].map(Real::cast);
            cast.push(
                self.durations[i].cast(),
                [&x[..n], &y[..n], &z[..n]],
                &yaw[..ny],
            )?;
        }
        Ok(cast)
    }
}
