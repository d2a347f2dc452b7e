//! Can the vehicle fly this trajectory? Rotor thrusts and body rates along it,
//! through the differential-flatness map of `quadcart-core`.
//!
//! A minimum-snap trajectory is smooth but says nothing about the vehicle: too
//! short a duration asks for more thrust than the rotors have, for a rotor to
//! pull, or for body rates the vehicle (or its gyro, or the lidar's scan
//! pattern) cannot take. [`Trajectory::check_feasibility`] samples the
//! trajectory, treats it as the path of the combined centre of mass with its yaw
//! (yaw 0 without a yaw track), and at every sample runs
//! [`quadcart_core::flatness::flat_to_state_with_cart`] with the cart where its
//! [`CartProfile`] puts it at that time (angle, rate and acceleration; exact for
//! the default [`quadcart_core::dynamics::CartCoupling::Full`] model, and the
//! same as the quasi-static map for a fixed cart). The cart matters: it moves the
//! centre of mass, so the same trajectory loads the front and rear rotors
//! differently depending on where the cart is.
//!
//! The checked limits:
//! - every rotor thrust within `[0, max_thrust]` (the vehicle's own rotors);
//! - the body rate `|ω|` (Euclidean norm) at most [`FeasibilityLimits::max_body_rate`];
//! - the attitude change between neighbouring samples: its angle divided by the
//!   time between them is a lower bound on the peak rate in between, which
//!   catches a flip through free fall that no sample sees (a vertical move that
//!   decelerates harder than gravity flips the thrust direction between two
//!   samples, while the rates at the samples stay zero).
//!
//! Every violation is measured relative to its limit (thrust beyond the range
//! over `max_thrust`, rate beyond the limit over the limit). For each point limit
//! (each rotor's two thrust bounds, the rate) its worst sample is refined by a
//! golden-section search between the neighbouring samples, so values and times
//! are accurate rather than on the grid; the largest relative violation is the
//! report's [`FeasibilityReport::worst`]. The thrust and rate extremes are over
//! the samples and the refined points.
//!
//! ```
//! use nalgebra::Vector3;
//! use quadcart_core::{Vehicle, cart::CartProfile};
//! use quadcart_planner::{Trajectory, feasibility::FeasibilityLimits};
//!
//! // Hold still at 1 m for 2 s (a degree-7 segment with only a constant term).
//! let p = Vector3::new(0.0, 0.0, 1.0);
//! let mut c = vec![0.0; 24];
//! (c[0], c[8], c[16]) = (p.x, p.y, p.z);
//! let hold = Trajectory::new(vec![p, p], vec![2.0], 7, 4, c, 0.0, None)?;
//! let vehicle = Vehicle::prometheus();
//! let report = hold.check_feasibility(&vehicle, &CartProfile::Fixed { angle: 0.0 },
//!                                     &FeasibilityLimits::default())?;
//! assert!(report.feasible);
//! // The cart at angle 0 sits forward: the front rotors (0, 1) carry more.
//! assert!(report.rotor_thrusts[0].max.0 > report.rotor_thrusts[2].max.0 + 1.0);
//! # Ok::<(), quadcart_planner::PlanError>(())
//! ```

use core::fmt;

use quadcart_core::cart::CartProfile;
use quadcart_core::error::Sig;
use quadcart_core::flatness::{FlatOutput, FlatState, flat_to_state_with_cart};
use quadcart_core::{GRAVITY, Quaternion, ROTOR_COUNT, Vehicle};

use crate::error::PlanError;
use crate::polynomial;
use crate::trajectory::Trajectory;

/// Attitude changes below this (rad) between samples at the same time (a
/// segment boundary) are rounding, not a jump.
const JUMP_TOLERANCE: f64 = 1e-6;

/// Golden-section iterations when refining a violated limit (the bracket
/// shrinks by 0.618 each: 60 take it below 1e-12 of a sample interval).
const REFINE_ITERATIONS: usize = 60;

/// The most samples per segment a check may take: a sample every 10 µs of a
/// 1 s segment, far beyond any feasibility or corridor question, while the
/// work stays bounded (each sample costs a polynomial evaluation and, here,
/// the flatness map).
pub const MAX_SAMPLES_PER_SEGMENT: usize = 100_000;

/// The most samples of one check over the whole trajectory: a few seconds at
/// most (`docs/benchmarks.md` has the time of a sample).
pub const MAX_SAMPLES: usize = 10_000_000;

/// `samples_per_segment` within `2..=`[`MAX_SAMPLES_PER_SEGMENT`], and no more
/// than [`MAX_SAMPLES`] over `segments` segments.
///
/// # Errors
/// [`PlanError::InvalidInput`] naming `samples_per_segment`.
pub fn check_samples_per_segment(
    samples_per_segment: usize,
    segments: usize,
) -> Result<(), PlanError> {
    if !(2..=MAX_SAMPLES_PER_SEGMENT).contains(&samples_per_segment) {
        return Err(PlanError::invalid(
            "samples_per_segment",
            format!("must be between 2 and {MAX_SAMPLES_PER_SEGMENT}, got {samples_per_segment}"),
        ));
    }
    let total = samples_per_segment.saturating_mul(segments);
    if total > MAX_SAMPLES {
        return Err(PlanError::invalid(
            "samples_per_segment",
            format!(
                "{segments} segments × {samples_per_segment} make {total} samples, more than \
                 the {MAX_SAMPLES} of one check"
            ),
        ));
    }
    Ok(())
}

/// The limits a trajectory is checked against (the rotor thrust limits come from
/// the vehicle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeasibilityLimits {
    /// Largest body rate `|ω|`, rad/s. Default 6 rad/s (about 340°/s).
    pub max_body_rate: f64,
    /// Samples per segment, both ends included, at least 2. Default 100.
    pub samples_per_segment: usize,
}

impl Default for FeasibilityLimits {
    fn default() -> Self {
        Self {
            max_body_rate: 6.0,
            samples_per_segment: 100,
        }
    }
}

impl FeasibilityLimits {
    /// Checks the limits for a trajectory of `segments` segments.
    ///
    /// # Errors
    /// [`PlanError::InvalidInput`] for a body-rate limit that is not finite and
    /// positive, or samples per segment outside [`check_samples_per_segment`]'s bounds.
    pub fn validate(&self, segments: usize) -> Result<(), PlanError> {
        if !(self.max_body_rate.is_finite() && self.max_body_rate > 0.0) {
            return Err(PlanError::invalid(
                "max_body_rate",
                format!(
                    "must be finite and positive, got {}",
                    Sig(self.max_body_rate)
                ),
            ));
        }
        check_samples_per_segment(self.samples_per_segment, segments)?;
        Ok(())
    }
}

/// Which limit a violation breaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limit {
    /// A rotor would have to pull: its thrust is below 0.
    NegativeThrust {
        /// Rotor index, from 0.
        rotor: usize,
    },
    /// A rotor thrust is above its `max_thrust`.
    ThrustAboveMax {
        /// Rotor index, from 0.
        rotor: usize,
    },
    /// `|ω|` at a sample is above the body-rate limit.
    BodyRate,
    /// The attitude turns between two neighbouring samples by more than the
    /// body-rate limit allows in that time (typically a flip through free fall).
    AttitudeJump,
}

impl fmt::Display for Limit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NegativeThrust { rotor } => write!(f, "rotor {rotor} thrust below 0"),
            Self::ThrustAboveMax { rotor } => write!(f, "rotor {rotor} thrust above its maximum"),
            Self::BodyRate => f.write_str("body rate above the limit"),
            Self::AttitudeJump => {
                f.write_str("attitude change between samples faster than the body-rate limit")
            }
        }
    }
}

/// One violation of a limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Violation {
    /// The limit broken.
    pub limit: Limit,
    /// When, s (for [`Limit::AttitudeJump`], the middle of the two samples).
    pub time: f64,
    /// The value there: the rotor thrust (N) or the rate (rad/s).
    pub value: f64,
    /// How far beyond the limit, N or rad/s (positive; infinite for an attitude
    /// jump at a segment boundary, where the trajectory's acceleration jumps).
    pub excess: f64,
    /// `excess` over the limit's scale (`max_thrust` of that rotor, or the
    /// body-rate limit): what "worst" compares.
    pub relative: f64,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let unit = match self.limit {
            Limit::NegativeThrust { .. } | Limit::ThrustAboveMax { .. } => "N",
            Limit::BodyRate | Limit::AttitudeJump => "rad/s",
        };
        write!(
            f,
            "{} at t = {:.6} s: {:.6} {unit}, {:.6} {unit} ({:.1} %) beyond the limit",
            self.limit,
            self.time,
            self.value,
            self.excess,
            100.0 * self.relative
        )
    }
}

/// The thrust range one rotor sees along the trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorThrustRange {
    /// Smallest thrust and when: (N, s).
    pub min: (f64, f64),
    /// Largest thrust and when: (N, s).
    pub max: (f64, f64),
}

/// The result of [`Trajectory::check_feasibility`].
#[derive(Debug, Clone, PartialEq)]
pub struct FeasibilityReport {
    /// No limit is violated anywhere (at the samples and between them, for
    /// attitude jumps).
    pub feasible: bool,
    /// The smallest thrust of any rotor: (N, time s, rotor).
    pub min_rotor_thrust: (f64, f64, usize),
    /// The largest thrust of any rotor: (N, time s, rotor).
    pub max_rotor_thrust: (f64, f64, usize),
    /// Per rotor, its thrust range.
    pub rotor_thrusts: [RotorThrustRange; ROTOR_COUNT],
    /// The peak body rate `|ω|` and when: (rad/s, s). Includes the rate implied by
    /// the attitude change between neighbouring samples when that is larger.
    pub max_body_rate: (f64, f64),
    /// How far the worst violation goes beyond its limit, in its own unit (N for a
    /// thrust outside `[0, max_thrust]`, rad/s for a rate); 0 when feasible.
    pub worst_violation: f64,
    /// The worst violation (largest relative excess): which limit, when, by how
    /// much. `None` when feasible.
    pub worst: Option<Violation>,
    /// Samples at which some limit is violated (attitude jumps count once per
    /// interval).
    pub violating_samples: usize,
    /// Samples evaluated.
    pub samples: usize,
}

impl Trajectory {
    /// Checks that `vehicle` can fly this trajectory with its cart moving as `cart`:
    /// rotor thrusts within `[0, max_thrust]` and body rates within
    /// `limits.max_body_rate` (see the [module docs](crate::feasibility)).
    ///
    /// The trajectory is the path of the combined centre of mass; without a yaw
    /// track the yaw is 0. Gravity is [`quadcart_core::GRAVITY`].
    ///
    /// # Errors
    /// [`PlanError::InvalidInput`] for invalid limits, an invalid cart profile or a
    /// trajectory without segments; [`PlanError::Flatness`] if a sample is a
    /// singularity of the flatness map (exact free fall, or the thrust horizontal
    /// and perpendicular to the heading), where no attitude flies the trajectory.
    pub fn check_feasibility(
        &self,
        vehicle: &Vehicle,
        cart: &CartProfile,
        limits: &FeasibilityLimits,
    ) -> Result<FeasibilityReport, PlanError> {
        limits.validate(self.segment_count())?;
        cart.validate()
            .map_err(|e| PlanError::invalid("cart", e.to_string()))?;
        if self.segment_count() == 0 {
            return Err(PlanError::invalid("trajectory", "has no segments"));
        }
        let checker = Checker {
            trajectory: self,
            vehicle,
            cart,
            limits,
        };
        checker.run()
    }
}

/// The flat outputs of segment `segment` at local time `s`.
fn flat_output(trajectory: &Trajectory, segment: usize, s: f64) -> FlatOutput {
    let axis = |order: usize| {
        nalgebra::Vector3::from_fn(|a, _| {
            polynomial::evaluate(trajectory.segment_coefficients(segment, a), s, order)
        })
    };
    let yaw = |order: usize| {
        trajectory.yaw_track().map_or(0.0, |track| {
            let n1 = track.degree + 1;
            track
                .coefficients
                .get(segment * n1..(segment + 1) * n1)
                .map_or(0.0, |c| polynomial::evaluate(c, s, order))
        })
    };
    FlatOutput {
        position: axis(0),
        velocity: axis(1),
        acceleration: axis(2),
        jerk: axis(3),
        snap: axis(4),
        yaw: yaw(0),
        yaw_rate: yaw(1),
        yaw_acceleration: yaw(2),
    }
}

/// A limit checked at single points: the relative excess over it.
#[derive(Clone, Copy)]
enum Measure {
    Below(usize),
    Above(usize),
    Rate,
}

/// Number of point measures: below 0 and above max for each rotor, and the rate.
const MEASURES: usize = 2 * ROTOR_COUNT + 1;

impl Measure {
    fn all() -> [Self; MEASURES] {
        let mut all = [Self::Rate; MEASURES];
        for i in 0..ROTOR_COUNT {
            all[2 * i] = Self::Below(i);
            all[2 * i + 1] = Self::Above(i);
        }
        all
    }
}

/// Where a sample sits: its segment and the local times of its neighbours.
#[derive(Clone, Copy)]
struct Bracket {
    segment: usize,
    lo: f64,
    hi: f64,
}

struct Checker<'a> {
    trajectory: &'a Trajectory,
    vehicle: &'a Vehicle,
    cart: &'a CartProfile,
    limits: &'a FeasibilityLimits,
}

/// The running extremes and, per limit, its worst violation.
struct Tally {
    rotors: [RotorThrustRange; ROTOR_COUNT],
    max_rate: (f64, f64),
    /// Per point measure (index as in [`Measure::all`]), its worst sample.
    point: [Option<(Violation, Bracket)>; MEASURES],
    jump: Option<Violation>,
    violating: usize,
    samples: usize,
}

impl Checker<'_> {
    fn state(&self, segment: usize, s: f64) -> Result<(f64, FlatState), PlanError> {
        let t = self.trajectory.start_times()[segment] + s;
        let flat = flat_output(self.trajectory, segment, s);
        let kinematics = self.cart.at(t);
        flat_to_state_with_cart(self.vehicle, &kinematics, GRAVITY, &flat)
            .map(|state| (t, state))
            .map_err(|error| PlanError::Flatness { t, error })
    }

    /// The value of `measure` at a state (N or rad/s), its limit's scale, and the
    /// relative excess (≤ 0 within the limit).
    fn measure(&self, measure: Measure, state: &FlatState) -> (Limit, f64, f64, f64) {
        let rotors = self.vehicle.rotors();
        match measure {
            Measure::Below(i) => {
                let (thrust, max) = (state.rotor_thrusts[i], rotors[i].max_thrust);
                (
                    Limit::NegativeThrust { rotor: i },
                    thrust,
                    max,
                    -thrust / max,
                )
            }
            Measure::Above(i) => {
                let (thrust, max) = (state.rotor_thrusts[i], rotors[i].max_thrust);
                (
                    Limit::ThrustAboveMax { rotor: i },
                    thrust,
                    max,
                    (thrust - max) / max,
                )
            }
            Measure::Rate => {
                let (rate, max) = (state.omega.norm(), self.limits.max_body_rate);
                (Limit::BodyRate, rate, max, (rate - max) / max)
            }
        }
    }

    /// The violation of `measure` at a state, if any.
    fn violation(&self, measure: Measure, t: f64, state: &FlatState) -> Option<Violation> {
        let (limit, value, scale, relative) = self.measure(measure, state);
        (relative > 0.0).then_some(Violation {
            limit,
            time: t,
            value,
            excess: relative * scale,
            relative,
        })
    }

    /// Updates the thrust and rate extremes with one state.
    fn extremes(tally: &mut Tally, t: f64, state: &FlatState) {
        for (i, range) in tally.rotors.iter_mut().enumerate() {
            let thrust = state.rotor_thrusts[i];
            if thrust < range.min.0 {
                range.min = (thrust, t);
            }
            if thrust > range.max.0 {
                range.max = (thrust, t);
            }
        }
        let rate = state.omega.norm();
        if rate > tally.max_rate.0 {
            tally.max_rate = (rate, t);
        }
    }

    /// Records one sample: its extremes and its violations.
    fn record(&self, tally: &mut Tally, t: f64, state: &FlatState, bracket: Bracket) {
        Self::extremes(tally, t, state);
        let mut violated = false;
        for (slot, measure) in tally.point.iter_mut().zip(Measure::all()) {
            if let Some(v) = self.violation(measure, t, state) {
                violated = true;
                if slot.as_ref().is_none_or(|(w, _)| v.relative > w.relative) {
                    *slot = Some((v, bracket));
                }
            }
        }
        if violated {
            tally.violating += 1;
        }
    }

    fn run(&self) -> Result<FeasibilityReport, PlanError> {
        let n = self.limits.samples_per_segment;
        let mut tally = Tally {
            rotors: [RotorThrustRange {
                min: (f64::INFINITY, 0.0),
                max: (f64::NEG_INFINITY, 0.0),
            }; ROTOR_COUNT],
            max_rate: (0.0, 0.0),
            point: [None; MEASURES],
            jump: None,
            violating: 0,
            samples: 0,
        };
        let mut previous: Option<(f64, Quaternion)> = None;
        for (segment, &duration) in self.trajectory.durations().iter().enumerate() {
            let step = duration / (n - 1) as f64;
            for j in 0..n {
                let s = if j == n - 1 {
                    duration
                } else {
                    step * j as f64
                };
                let (t, state) = self.state(segment, s)?;
                let bracket = Bracket {
                    segment,
                    lo: (s - step).max(0.0),
                    hi: (s + step).min(duration),
                };
                self.record(&mut tally, t, &state, bracket);
                tally.samples += 1;
                if let Some((t0, q0)) = previous {
                    self.check_jump(&mut tally, (t0, &q0), (t, &state.attitude));
                }
                previous = Some((t, state.attitude));
            }
        }
        for (k, measure) in Measure::all().into_iter().enumerate() {
            self.refine(&mut tally, k, measure);
        }
        // The worst point violation, then an attitude jump only if it is worse
        // (a smooth rate peak also raises the mean rate between samples, but never
        // above the peak itself).
        let mut worst: Option<Violation> = None;
        for v in tally
            .point
            .iter()
            .flatten()
            .map(|(v, _)| *v)
            .chain(tally.jump)
        {
            if worst.is_none_or(|w| v.relative > w.relative) {
                worst = Some(v);
            }
        }
        let (min_rotor, max_rotor) = overall(&tally.rotors);
        Ok(FeasibilityReport {
            feasible: worst.is_none(),
            min_rotor_thrust: min_rotor,
            max_rotor_thrust: max_rotor,
            rotor_thrusts: tally.rotors,
            max_body_rate: tally.max_rate,
            worst_violation: worst.map_or(0.0, |v| v.excess),
            worst,
            violating_samples: tally.violating,
            samples: tally.samples,
        })
    }

    /// The mean rate implied by the attitude change between two samples: a lower
    /// bound on the peak rate between them.
    fn check_jump(
        &self,
        tally: &mut Tally,
        (t0, q0): (f64, &Quaternion),
        (t1, q1): (f64, &Quaternion),
    ) {
        let angle = q0.angle_to(q1);
        let dt = t1 - t0;
        let rate = if dt > 0.0 {
            angle / dt
        } else if angle > JUMP_TOLERANCE {
            f64::INFINITY
        } else {
            return;
        };
        let time = 0.5 * (t0 + t1);
        if rate > tally.max_rate.0 {
            tally.max_rate = (rate, time);
        }
        let max = self.limits.max_body_rate;
        if rate > max {
            tally.violating += 1;
            let v = Violation {
                limit: Limit::AttitudeJump,
                time,
                value: rate,
                excess: rate - max,
                relative: (rate - max) / max,
            };
            if tally.jump.is_none_or(|w| v.relative > w.relative) {
                tally.jump = Some(v);
            }
        }
    }

    /// Golden-section search for the peak of a violated point limit between the
    /// samples next to its worst sample; keeps the refined point if it is worse.
    fn refine(&self, tally: &mut Tally, k: usize, measure: Measure) {
        let Some((worst, bracket)) = tally.point[k] else {
            return;
        };
        let score = |s: f64| {
            self.state(bracket.segment, s)
                .map_or(f64::NEG_INFINITY, |(_, state)| {
                    self.measure(measure, &state).3
                })
        };
        let ratio = 0.5 * (5f64.sqrt() - 1.0);
        let (mut a, mut b) = (bracket.lo, bracket.hi);
        let mut c = b - ratio * (b - a);
        let mut d = a + ratio * (b - a);
        let (mut fc, mut fd) = (score(c), score(d));
        for _ in 0..REFINE_ITERATIONS {
            if fc >= fd {
                b = d;
                d = c;
                fd = fc;
                c = b - ratio * (b - a);
                fc = score(c);
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + ratio * (b - a);
                fd = score(d);
            }
        }
        let Ok((t, state)) = self.state(bracket.segment, 0.5 * (a + b)) else {
            return;
        };
        if let Some(v) = self.violation(measure, t, &state)
            && v.relative > worst.relative
        {
            // A real point of the trajectory: it counts for the extremes too.
            Self::extremes(tally, t, &state);
            tally.point[k] = Some((v, bracket));
        }
    }
}

/// The overall smallest and largest rotor thrusts with their time and rotor.
fn overall(rotors: &[RotorThrustRange; ROTOR_COUNT]) -> ((f64, f64, usize), (f64, f64, usize)) {
    let mut min = (f64::INFINITY, 0.0, 0);
    let mut max = (f64::NEG_INFINITY, 0.0, 0);
    for (i, r) in rotors.iter().enumerate() {
        if r.min.0 < min.0 {
            min = (r.min.0, r.min.1, i);
        }
        if r.max.0 > max.0 {
            max = (r.max.0, r.max.1, i);
        }
    }
    (min, max)
}
