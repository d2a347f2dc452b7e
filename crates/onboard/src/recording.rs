//! A recorded input sequence of the onboard loop, in a flat binary form that
//! a firmware image embeds and reads without an allocator: the uploaded
//! reference, then every IMU sample and control tick in the order the loop
//! saw them.
//!
//! The simulator writes one from a flight ([`encode`], with `std`); a
//! firmware reads it back ([`Recording::parse`]) and feeds the same loop, so
//! the embedded and the host run can be compared input for input.
//!
//! Layout, little-endian, every number in the recording's scalar (`f32` or
//! `f64`, [`Wire`]):
//! - `b"QCRC"`, `u16` version 2, `u16` scalar size in bytes;
//! - `u32` position degree, `u32` yaw coefficients (0 without yaw),
//!   `u32` segments, `u32` events;
//! - the [`Setup`], [`SETUP_SCALARS`] numbers in its field order;
//! - per segment: its duration (s), the `3 (degree + 1)` position
//!   coefficients (x, y, z, lowest power first), the yaw coefficients;
//! - per event: `u32` kind (0 IMU, 1 control) and [`EVENT_SCALARS`] numbers:
//!   - IMU: time (s), gyro (rad/s, 3), specific force along body z (m/s²),
//!     cart angle (rad), rate (rad/s), acceleration (rad/s²), zeros;
//!   - control: time (s), position (m, 3), velocity (m/s, 3), attitude
//!     (`[w, x, y, z]`), body rates (rad/s, 3), cart angle, rate, acceleration,
//!     the command the motors got (4).
//!
//! The command the motors got is the flight's. A replay holds it in place of
//! its own ([`crate::Onboard::hold`]): its estimator then predicts with what
//! the recorded vehicle flew, as the recorded IMU answers, whatever the
//! replay's own commands (in `f32`, or with another controller) are.

use nalgebra::{Vector3, Vector4};
use quadcart_control::Observation;
use quadcart_core::cart::CartKinematics;
use quadcart_core::reference::Reference;
use quadcart_core::vehicle::Rotor;
use quadcart_core::{Quaternion, ROTOR_COUNT, Real};

use crate::adaptation::Adaptation;
use crate::error::OnboardError;
use crate::excitation::Excitation;
use crate::tick::OnboardConfig;

/// How the loop was set up for the recorded flight, beyond the vehicle model
/// and the filter's and controller's defaults that the replaying program
/// compiles in. A rate or an amplitude of 0 means "off".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setup<S> {
    /// The estimator's initial parameters, in `PARAMETER_NAMES` order.
    pub initial: [S; 8],
    /// The command the motors had settled at, normalised rotor speeds.
    pub initial_command: [S; 4],
    /// The control rate, Hz.
    pub control_rate: S,
    /// The adaptation rate, Hz (0: the controller keeps its model).
    pub adaptation_rate: S,
    /// The adaptation's relative standard deviation threshold.
    pub adaptation_threshold: S,
    /// The excitation's amplitude (0: no excitation).
    pub excitation_amplitude: S,
    /// The excitation's half-period, s.
    pub excitation_period: S,
    /// Where the IMU sits in the body frame, m.
    pub imu_position: [S; 3],
}

impl<S: Real> Setup<S> {
    /// The loop's settings this set-up names: its control rate, the adaptive
    /// mode if its rate is positive, and the excitation, mixed onto `rotors`,
    /// if its amplitude is positive.
    ///
    /// # Errors
    /// As [`Adaptation::new`] and [`Excitation::new`].
    pub fn config(
        &self,
        rotors: &[Rotor<S>; ROTOR_COUNT],
    ) -> Result<OnboardConfig<S>, OnboardError> {
        let adaptation = if self.adaptation_rate > S::zero() {
            Some(Adaptation::new(
                self.adaptation_rate,
                self.adaptation_threshold,
            )?)
        } else {
            None
        };
        let excitation = if self.excitation_amplitude > S::zero() {
            Some(Excitation::new(
                self.excitation_amplitude,
                self.excitation_period,
                rotors,
            )?)
        } else {
            None
        };
        Ok(OnboardConfig {
            control_rate: self.control_rate,
            adaptation,
            excitation,
        })
    }

    /// The set-up with every number rounded to `T` (exact when `T` is at
    /// least as wide): an `f32` recording's set-up for an `f64` loop.
    #[must_use]
    pub fn cast<T: Real>(&self) -> Setup<T> {
        Setup {
            initial: cast_all(self.initial),
            initial_command: cast_all(self.initial_command),
            control_rate: self.control_rate.cast(),
            adaptation_rate: self.adaptation_rate.cast(),
            adaptation_threshold: self.adaptation_threshold.cast(),
            excitation_amplitude: self.excitation_amplitude.cast(),
            excitation_period: self.excitation_period.cast(),
            imu_position: cast_all(self.imu_position),
        }
    }
}

/// Every number of `v` rounded to `T`.
fn cast_all<S: Real, T: Real, const K: usize>(v: [S; K]) -> [T; K] {
    v.map(Real::cast)
}

/// The numbers of a [`Setup`].
pub const SETUP_SCALARS: usize = 8 + 4 + 5 + 3;

impl<S: Copy> Setup<S> {
    #[cfg(feature = "std")]
    fn to_array(self) -> [S; SETUP_SCALARS] {
        let mut v = [self.control_rate; SETUP_SCALARS];
        v[..8].copy_from_slice(&self.initial);
        v[8..12].copy_from_slice(&self.initial_command);
        v[12..17].copy_from_slice(&[
            self.control_rate,
            self.adaptation_rate,
            self.adaptation_threshold,
            self.excitation_amplitude,
            self.excitation_period,
        ]);
        v[17..].copy_from_slice(&self.imu_position);
        v
    }

    fn from_array(v: &[S; SETUP_SCALARS]) -> Self {
        Self {
            initial: core::array::from_fn(|k| v[k]),
            initial_command: core::array::from_fn(|k| v[8 + k]),
            control_rate: v[12],
            adaptation_rate: v[13],
            adaptation_threshold: v[14],
            excitation_amplitude: v[15],
            excitation_period: v[16],
            imu_position: [v[17], v[18], v[19]],
        }
    }
}

/// The numbers after an event's kind.
pub const EVENT_SCALARS: usize = 21;

const MAGIC: &[u8; 4] = b"QCRC";
const VERSION: u16 = 2;
/// Magic, version, scalar size, then four `u32`.
const COUNTS_BYTES: usize = 4 + 2 + 2 + 4 * 4;

/// A scalar a recording can hold: [`Real`] with its little-endian bytes.
pub trait Wire: Real {
    /// Its size in bytes.
    const BYTES: usize;
    /// Reads one from the first [`Self::BYTES`] of `bytes` (little-endian).
    fn read(bytes: &[u8]) -> Self;
    /// Its little-endian bytes, appended to `out`.
    #[cfg(feature = "std")]
    fn write(self, out: &mut Vec<u8>);
}

impl Wire for f64 {
    const BYTES: usize = 8;
    fn read(bytes: &[u8]) -> Self {
        let mut b = [0; 8];
        b.copy_from_slice(&bytes[..8]);
        f64::from_le_bytes(b)
    }
    #[cfg(feature = "std")]
    fn write(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

impl Wire for f32 {
    const BYTES: usize = 4;
    fn read(bytes: &[u8]) -> Self {
        let mut b = [0; 4];
        b.copy_from_slice(&bytes[..4]);
        f32::from_le_bytes(b)
    }
    #[cfg(feature = "std")]
    fn write(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

/// One input of the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event<S> {
    /// An IMU sample, for [`crate::Onboard::sense`].
    Imu {
        /// s.
        time: S,
        /// Body rates, rad/s.
        gyro: [S; 3],
        /// Specific force along body z, m/s².
        accel_z: S,
        /// Cart angle (rad), rate (rad/s), acceleration (rad/s²).
        cart: [S; 3],
    },
    /// A control tick, for [`crate::Onboard::control`].
    Control {
        /// s.
        time: S,
        /// Position of the body origin, m.
        position: [S; 3],
        /// Its velocity, m/s.
        velocity: [S; 3],
        /// Attitude `[w, x, y, z]`, body to world.
        attitude: [S; 4],
        /// Body rates, rad/s.
        omega: [S; 3],
        /// Cart angle (rad), rate (rad/s), acceleration (rad/s²).
        cart: [S; 3],
        /// The command the motors got from this tick on, normalised rotor
        /// speeds (module docs).
        applied: [S; 4],
    },
}

impl<S: Real> Event<S> {
    /// The event's time, s.
    #[must_use]
    pub fn time(&self) -> S {
        match *self {
            Self::Imu { time, .. } | Self::Control { time, .. } => time,
        }
    }

    /// The cart's kinematics given with the event.
    #[must_use]
    pub fn cart(&self) -> CartKinematics<S> {
        let (Self::Imu { cart, .. } | Self::Control { cart, .. }) = *self;
        CartKinematics {
            angle: cart[0],
            rate: cart[1],
            acceleration: cart[2],
        }
    }

    /// The event with every number rounded to `T` (exact when `T` is at
    /// least as wide): an `f32` recording's inputs for an `f64` loop.
    #[must_use]
    pub fn cast<T: Real>(&self) -> Event<T> {
        let (kind, values) = self.record();
        Event::from_values(kind, &cast_all(values))
    }

    /// The event's kind (0 IMU, 1 control) and its numbers as the recording
    /// stores them (module docs), zeros after an IMU sample's.
    fn record(&self) -> (u32, [S; EVENT_SCALARS]) {
        let mut v = [S::zero(); EVENT_SCALARS];
        let (kind, parts): (u32, [&[S]; 7]) = match self {
            Self::Imu {
                time,
                gyro,
                accel_z,
                cart,
            } => (
                0,
                [
                    core::slice::from_ref(time),
                    gyro,
                    core::slice::from_ref(accel_z),
                    cart,
                    &[],
                    &[],
                    &[],
                ],
            ),
            Self::Control {
                time,
                position,
                velocity,
                attitude,
                omega,
                cart,
                applied,
            } => (
                1,
                [
                    core::slice::from_ref(time),
                    position,
                    velocity,
                    attitude,
                    omega,
                    cart,
                    applied,
                ],
            ),
        };
        let mut at = 0;
        for part in parts {
            v[at..at + part.len()].copy_from_slice(part);
            at += part.len();
        }
        (kind, v)
    }

    /// The event of a kind known to be 0 (IMU) or anything else (control)
    /// and its numbers.
    fn from_values(kind: u32, v: &[S; EVENT_SCALARS]) -> Self {
        let three = |i: usize| [v[i], v[i + 1], v[i + 2]];
        if kind == 0 {
            Self::Imu {
                time: v[0],
                gyro: three(1),
                accel_z: v[4],
                cart: three(5),
            }
        } else {
            Self::Control {
                time: v[0],
                position: three(1),
                velocity: three(4),
                attitude: [v[7], v[8], v[9], v[10]],
                omega: three(11),
                cart: three(14),
                applied: [v[17], v[18], v[19], v[20]],
            }
        }
    }

    /// What the loop takes from the event: an IMU sample's body rates and
    /// specific force, or a control tick's navigation solution and the
    /// command the motors got.
    #[must_use]
    pub fn input(&self) -> Input<S> {
        match *self {
            Self::Imu { gyro, accel_z, .. } => Input::Imu {
                gyro: gyro.into(),
                accel_z,
            },
            Self::Control {
                position,
                velocity,
                attitude,
                omega,
                applied,
                ..
            } => Input::Control {
                observation: Observation {
                    position: position.into(),
                    velocity: velocity.into(),
                    attitude: Quaternion::from_vector(&attitude.into()),
                    omega: omega.into(),
                },
                applied: applied.into(),
            },
        }
    }
}

/// An [`Event`] as the loop takes it ([`Event::input`]); the time and the
/// cart are [`Event::time`] and [`Event::cart`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Input<S: Real> {
    /// For [`crate::Onboard::sense`].
    Imu {
        /// Body rates, rad/s.
        gyro: Vector3<S>,
        /// Specific force along body z, m/s².
        accel_z: S,
    },
    /// For [`crate::Onboard::control`], then [`crate::Onboard::hold`].
    Control {
        /// The navigation solution (position m, velocity m/s, attitude,
        /// body rates rad/s).
        observation: Observation<S>,
        /// The command the motors got, normalised rotor speeds.
        applied: Vector4<S>,
    },
}

impl<S: Wire> Event<S> {
    fn from_record(kind: u32, v: &[S; EVENT_SCALARS]) -> Result<Self, OnboardError> {
        match kind {
            0 | 1 => Ok(Self::from_values(kind, v)),
            _ => Err(malformed("an event kind other than 0 (IMU) or 1 (control)")),
        }
    }
}

fn malformed(reason: &'static str) -> OnboardError {
    OnboardError::Recording { reason }
}

fn u32_at(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
}

/// A recording read in place from its bytes.
#[derive(Debug, Clone, Copy)]
pub struct Recording<'a, S> {
    degree: usize,
    yaw_coefficients: usize,
    setup: Setup<S>,
    segments: &'a [u8],
    segment_count: usize,
    events: &'a [u8],
    event_count: usize,
    scalar: core::marker::PhantomData<S>,
}

impl<'a, S: Wire> Recording<'a, S> {
    /// Checks the header and the length of `bytes` (module docs).
    ///
    /// # Errors
    /// [`OnboardError::Recording`] for a wrong magic, version or scalar size,
    /// or a length that does not match the header.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, OnboardError> {
        if bytes.len() < COUNTS_BYTES || &bytes[..4] != MAGIC {
            return Err(malformed(
                "not a quadcart onboard recording (no QCRC header)",
            ));
        }
        if u16::from_le_bytes([bytes[4], bytes[5]]) != VERSION {
            return Err(malformed("a recording version other than 2"));
        }
        if usize::from(u16::from_le_bytes([bytes[6], bytes[7]])) != S::BYTES {
            return Err(malformed("its scalar size is not this loop's"));
        }
        let field = |k: usize| u32_at(bytes, 8 + 4 * k) as usize;
        let (degree, yaw_coefficients, segment_count, event_count) =
            (field(0), field(1), field(2), field(3));
        let segment_bytes = (1 + 3 * (degree + 1) + yaw_coefficients) * S::BYTES;
        let event_bytes = 4 + EVENT_SCALARS * S::BYTES;
        let header = COUNTS_BYTES + SETUP_SCALARS * S::BYTES;
        let segments_end = header + segment_count * segment_bytes;
        if bytes.len() != segments_end + event_count * event_bytes {
            return Err(malformed("its length does not match its header"));
        }
        let setup = Setup::from_array(&core::array::from_fn(|k| {
            S::read(&bytes[COUNTS_BYTES + k * S::BYTES..])
        }));
        Ok(Self {
            degree,
            yaw_coefficients,
            setup,
            segments: &bytes[header..segments_end],
            segment_count,
            events: &bytes[segments_end..],
            event_count,
            scalar: core::marker::PhantomData,
        })
    }

    /// How the loop was set up.
    #[must_use]
    pub fn setup(&self) -> &Setup<S> {
        &self.setup
    }

    /// The number of events.
    #[must_use]
    pub fn len(&self) -> usize {
        self.event_count
    }

    /// Whether there are no events.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.event_count == 0
    }

    /// The events in order.
    pub fn events(&self) -> impl Iterator<Item = Result<Event<S>, OnboardError>> + 'a {
        self.events
            .chunks_exact(4 + EVENT_SCALARS * S::BYTES)
            .map(|record| {
                let values = core::array::from_fn(|k| S::read(&record[4 + k * S::BYTES..]));
                Event::from_record(u32_at(record, 0), &values)
            })
    }
}

impl<S: Wire> Recording<'_, S> {
    /// The uploaded reference, in fixed storage of `N` segments.
    ///
    /// # Errors
    /// [`OnboardError::Reference`] as [`Reference::push`] (too many segments,
    /// a degree above `C − 1`, a bad duration or coefficient).
    pub fn reference<const N: usize, const C: usize>(
        &self,
    ) -> Result<Reference<N, S, C>, OnboardError> {
        let yaw_degree = self.yaw_coefficients.checked_sub(1);
        let mut reference =
            Reference::new(self.degree, yaw_degree).map_err(OnboardError::Reference)?;
        let n = self.degree + 1;
        let per_segment = 1 + 3 * n + self.yaw_coefficients;
        for segment in self.segments.chunks_exact(per_segment * S::BYTES) {
            let value = |k: usize| S::read(&segment[k * S::BYTES..]);
            let mut axes = [[S::zero(); C]; 3];
            for (axis, row) in axes.iter_mut().enumerate() {
                for (j, c) in row.iter_mut().take(n).enumerate() {
                    *c = value(1 + axis * n + j);
                }
            }
            let mut yaw = [S::zero(); C];
            for (j, c) in yaw.iter_mut().take(self.yaw_coefficients).enumerate() {
                *c = value(1 + 3 * n + j);
            }
            let n = n.min(C);
            reference
                .push(
                    value(0),
                    [&axes[0][..n], &axes[1][..n], &axes[2][..n]],
                    &yaw[..self.yaw_coefficients.min(C)],
                )
                .map_err(OnboardError::Reference)?;
        }
        debug_assert_eq!(reference.segment_count(), self.segment_count);
        Ok(reference)
    }
}

/// A recording of `setup`, the reference (as [`Reference::from_parts`] takes
/// it: the position degree, the yaw degree, the durations, and the position
/// and yaw coefficients flat) and `events`, in the scalar `S`.
#[cfg(feature = "std")]
#[must_use]
#[allow(clippy::cast_possible_truncation, reason = "counts checked below u32")]
pub fn encode<S: Wire>(
    setup: &Setup<f64>,
    degree: usize,
    yaw_degree: Option<usize>,
    durations: &[f64],
    position: &[f64],
    yaw: &[f64],
    events: &[Event<f64>],
) -> Vec<u8> {
    let yaw_coefficients = yaw_degree.map_or(0, |d| d + 1);
    let n = degree + 1;
    let mut out = Vec::new();
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&(S::BYTES as u16).to_le_bytes());
    for count in [degree, yaw_coefficients, durations.len(), events.len()] {
        out.extend_from_slice(&u32::try_from(count).unwrap_or(u32::MAX).to_le_bytes());
    }
    for value in setup.to_array() {
        S::lit(value).write(&mut out);
    }
    for (i, duration) in durations.iter().enumerate() {
        S::lit(*duration).write(&mut out);
        for c in &position[i * 3 * n..(i + 1) * 3 * n] {
            S::lit(*c).write(&mut out);
        }
        for c in &yaw[i * yaw_coefficients..(i + 1) * yaw_coefficients] {
            S::lit(*c).write(&mut out);
        }
    }
    for event in events {
        let (kind, values) = event.record();
        out.extend_from_slice(&kind.to_le_bytes());
        for value in values {
            S::lit(value).write(&mut out);
        }
    }
    out
}
