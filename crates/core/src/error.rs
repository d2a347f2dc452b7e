//! The one error type of `quadcart-core`.
//!
//! A small `Copy` enum so that it works without an allocator: every variant names
//! the offending field (as it is spelled in the vehicle TOML schema) and carries
//! the value that was rejected. Its `Display` text is the message users see, also
//! from Python, where it becomes `quadcart.QuadcartError`. Numbers in messages
//! go through [`Sig`], so `1e300` reads `1e300`, not three hundred digits.

use core::fmt;

/// An `f64` shown as C's `%.6g` shows it: six significant digits, trailing
/// zeros dropped, scientific notation (Rust's `1.5e-7`, `1e300`) below `1e-4`
/// and from `1e6`; `NaN`, `inf` and `-0` as Rust prints them. Every message that
/// echoes a user's number uses it, in every quadcart crate.
///
/// ```
/// use quadcart_core::error::Sig;
/// assert_eq!(Sig(1e300).to_string(), "1e300");
/// assert_eq!(Sig(-0.25).to_string(), "-0.25");
/// assert_eq!(Sig(123456.7).to_string(), "123457");
/// assert_eq!(Sig(1234567.0).to_string(), "1.23457e6");
/// assert_eq!(Sig(1.0 / 3.0).to_string(), "0.333333");
/// assert_eq!(Sig(1.5e-7).to_string(), "1.5e-7");
/// assert_eq!(Sig(f64::NAN).to_string(), "NaN");
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sig(pub f64);

/// Significant digits [`Sig`] shows.
const SIG_DIGITS: i32 = 6;

/// A stack buffer that `write!` can fill (no allocator in `no_std`).
struct Buffer {
    bytes: [u8; 40],
    len: usize,
}

impl Buffer {
    fn new() -> Self {
        Self {
            bytes: [0; 40],
            len: 0,
        }
    }

    fn as_str(&self) -> &str {
        core::str::from_utf8(&self.bytes[..self.len]).unwrap_or("")
    }
}

impl fmt::Write for Buffer {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let end = self.len + s.len();
        let slot = self.bytes.get_mut(self.len..end).ok_or(fmt::Error)?;
        slot.copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}

/// `digits` without the trailing zeros of its fraction (and a bare point).
fn trim_fraction(digits: &str) -> &str {
    if digits.contains('.') {
        digits.trim_end_matches('0').trim_end_matches('.')
    } else {
        digits
    }
}

impl fmt::Display for Sig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use fmt::Write;
        let x = self.0;
        if !x.is_finite() || x == 0.0 {
            return write!(f, "{x}");
        }
        let mut scientific = Buffer::new();
        write!(scientific, "{:.*e}", (SIG_DIGITS - 1) as usize, x)?;
        let (mantissa, exponent) = scientific.as_str().split_once('e').ok_or(fmt::Error)?;
        let exponent: i32 = exponent.parse().map_err(|_| fmt::Error)?;
        if !(-4..SIG_DIGITS).contains(&exponent) {
            return write!(f, "{}e{exponent}", trim_fraction(mantissa));
        }
        let mut fixed = Buffer::new();
        write!(fixed, "{:.*}", (SIG_DIGITS - 1 - exponent) as usize, x)?;
        f.write_str(trim_fraction(fixed.as_str()))
    }
}

/// A field of the vehicle schema, e.g. `body.mass` or `rotor[2].axis`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// Dotted path without the index, e.g. `rotor.axis`.
    pub path: &'static str,
    /// Index into the array named by the path up to its last segment, if any:
    /// `rotor.axis` with index 2 is `rotor[2].axis`,
    /// `cart.inertia_table.inertia` with index 1 is `cart.inertia_table[1].inertia`.
    pub index: Option<usize>,
}

impl Field {
    /// A field outside any array, e.g. `Field::new("body.mass")`.
    #[must_use]
    pub const fn new(path: &'static str) -> Self {
        Self { path, index: None }
    }

    /// A field of the `index`-th element of an array, e.g. `Field::indexed("rotor.axis", 2)`
    /// which reads `rotor[2].axis` (the array is the last segment's parent).
    #[must_use]
    pub const fn indexed(path: &'static str, index: usize) -> Self {
        Self {
            path,
            index: Some(index),
        }
    }
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.index, self.path.rsplit_once('.')) {
            (Some(i), Some((head, tail))) => write!(f, "{head}[{i}].{tail}"),
            (Some(i), None) => write!(f, "{}[{i}]", self.path),
            (None, _) => f.write_str(self.path),
        }
    }
}

/// Everything that can go wrong in `quadcart-core`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum CoreError {
    /// A number that must be finite is NaN or infinite.
    NonFinite {
        /// The field, e.g. `body.mass` or `rotor[2].position`.
        field: Field,
    },
    /// A number that must be strictly positive is not.
    NonPositive {
        /// The field.
        field: Field,
        /// The rejected value.
        value: f64,
    },
    /// A number that must not be negative is.
    Negative {
        /// The field.
        field: Field,
        /// The rejected value.
        value: f64,
    },
    /// A finite input is so large (or so small) that a quantity derived from it
    /// overflows, e.g. a cart radius of `1e300` and the combined inertia.
    Overflow {
        /// The input field that makes it overflow.
        field: Field,
        /// The derived quantity, e.g. `the combined inertia`.
        quantity: &'static str,
    },
    /// A finite input is so large that a quantity derived from it is lost in
    /// rounding, e.g. a cart radius of `1e9` m and the smallest principal
    /// moment of the combined inertia.
    IllConditioned {
        /// The input field that makes it so.
        field: Field,
        /// The quantity lost.
        quantity: &'static str,
    },
    /// An inertia matrix is not symmetric.
    InertiaNotSymmetric {
        /// The field.
        field: Field,
    },
    /// An inertia matrix is not positive definite (or violates the triangle inequality
    /// of principal moments, which no physical body does).
    InertiaNotPositiveDefinite {
        /// The field.
        field: Field,
    },
    /// A rotor axis has zero length.
    ZeroAxis {
        /// Rotor index, from 0.
        rotor: usize,
    },
    /// A rotor axis is not a unit vector (tolerance 1e-6).
    NonUnitAxis {
        /// Rotor index, from 0.
        rotor: usize,
        /// Its norm.
        norm: f64,
    },
    /// A rotor's reaction-torque direction is not `+1` or `-1`.
    InvalidDirection {
        /// Rotor index, from 0.
        rotor: usize,
        /// The rejected value.
        value: f64,
    },
    /// The vehicle does not have the number of rotors this crate models.
    RotorCount {
        /// Rotors the model needs.
        expected: usize,
        /// Rotors given.
        got: usize,
    },
    /// The rotors cannot produce collective thrust plus three independent torques.
    RotorsNotControllable,
    /// The cart's ring axes are not an orthonormal pair.
    RingAxesNotOrthonormal,
    /// A tabulated inertia `I(γ)` is malformed (too few or too many rows, angles not
    /// strictly increasing within one turn).
    InvalidInertiaTable,
    /// A quaternion of zero norm was inverted or normalised.
    ZeroQuaternion,
    /// The vehicle cannot hover level: a rotor would need a thrust outside `[0, max_thrust]`.
    HoverInfeasible {
        /// Rotor index, from 0.
        rotor: usize,
        /// The thrust it would need, N.
        thrust: f64,
        /// Its maximum thrust, N.
        max_thrust: f64,
    },
    /// Tilted rotors leave a horizontal force at level hover.
    NotLevelHoverable {
        /// The horizontal residual force, N.
        residual: f64,
    },
    /// A motor command is NaN or infinite.
    NonFiniteCommand {
        /// Rotor index, from 0.
        rotor: usize,
    },
    /// A time step is not finite and positive.
    InvalidTimeStep {
        /// The rejected step, s.
        dt: f64,
    },
    /// A cart sweep has equal end angles or a non-positive rate.
    InvalidCartProfile {
        /// What is wrong.
        reason: &'static str,
    },
    /// A profile or vehicle needs a cart but the vehicle has none.
    NoCart,
    /// The state became non-finite during integration.
    StateNotFinite,
    /// The differential-flatness map has no unique answer for these flat outputs
    /// (free fall, or the thrust direction along the heading).
    FlatnessSingular {
        /// Which singularity.
        reason: &'static str,
    },
    /// A trajectory has more segments than the onboard
    /// [`Reference`](crate::reference::Reference) holds.
    TooManySegments {
        /// Segments given (at least; one more than fits when pushed one by one).
        segments: usize,
        /// The reference's capacity.
        capacity: usize,
    },
    /// A polynomial degree above what the reference stores.
    DegreeTooHigh {
        /// `reference.degree` or `reference.yaw_degree`.
        field: Field,
        /// The rejected degree.
        degree: usize,
        /// The highest degree that fits.
        max: usize,
    },
    /// A list of coefficients or times of the wrong length.
    WrongLength {
        /// The list, e.g. `reference.segment[3].yaw`.
        field: Field,
        /// The length it must have.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A segment of a reference ends no later than it starts: its duration
    /// is lost in rounding against its start time, so the knot times would
    /// not increase.
    NonIncreasingTime {
        /// Segment index, from 0.
        segment: usize,
        /// Its start time, s.
        start: f64,
        /// Its end time, start plus duration, s.
        end: f64,
    },
    /// A reference without segments was evaluated.
    EmptyReference,
}

impl CoreError {
    /// The input this error is about, where it names one: a vehicle field
    /// (`body.mass`, `rotor[2].axis`, `cart`), the argument `u_in[i]` or
    /// `dt` of a step, a part of an onboard reference (`reference.degree`,
    /// `reference.segment[3].duration`) or the time `t` it is evaluated at. `None` for errors about the vehicle as a whole
    /// (it cannot hover, the state became non-finite, ...).
    ///
    /// ```
    /// use quadcart_core::{CoreError, error::Field};
    /// let e = CoreError::ZeroAxis { rotor: 2 };
    /// assert_eq!(e.field(), Some(Field::indexed("rotor.axis", 2)));
    /// assert_eq!(format!("`{}`: {}", e.field().unwrap(), e.reason()), e.to_string());
    /// ```
    #[must_use]
    pub const fn field(&self) -> Option<Field> {
        match *self {
            Self::NonFinite { field }
            | Self::NonPositive { field, .. }
            | Self::Negative { field, .. }
            | Self::Overflow { field, .. }
            | Self::IllConditioned { field, .. }
            | Self::InertiaNotSymmetric { field }
            | Self::InertiaNotPositiveDefinite { field } => Some(field),
            Self::ZeroAxis { rotor } | Self::NonUnitAxis { rotor, .. } => {
                Some(Field::indexed("rotor.axis", rotor))
            }
            Self::InvalidDirection { rotor, .. } => Some(Field::indexed("rotor.direction", rotor)),
            Self::RotorCount { .. } | Self::RotorsNotControllable => Some(Field::new("rotor")),
            Self::RingAxesNotOrthonormal => Some(Field::new("cart.ring_axes")),
            Self::InvalidInertiaTable => Some(Field::new("cart.inertia_table")),
            Self::NonFiniteCommand { rotor } => Some(Field::indexed("u_in", rotor)),
            Self::InvalidTimeStep { .. } => Some(Field::new("dt")),
            Self::InvalidCartProfile { .. } | Self::NoCart => Some(Field::new("cart")),
            Self::DegreeTooHigh { field, .. } | Self::WrongLength { field, .. } => Some(field),
            Self::TooManySegments { .. } | Self::EmptyReference => {
                Some(Field::new("reference.segments"))
            }
            Self::NonIncreasingTime { segment, .. } => {
                Some(Field::indexed("reference.segment.duration", segment))
            }
            Self::ZeroQuaternion
            | Self::HoverInfeasible { .. }
            | Self::NotLevelHoverable { .. }
            | Self::StateNotFinite
            | Self::FlatnessSingular { .. } => None,
        }
    }

    /// What is wrong, without the field: the message reads
    /// `` `field`: reason `` where [`Self::field`] names one, and `reason` alone
    /// where it does not.
    #[must_use]
    pub const fn reason(&self) -> Reason<'_> {
        Reason(self)
    }
}

/// The reason of a [`CoreError`], without its field ([`CoreError::reason`]).
#[derive(Debug, Clone, Copy)]
pub struct Reason<'a>(&'a CoreError);

impl fmt::Display for Reason<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self.0 {
            CoreError::NonFinite { .. } => write!(f, "must be finite"),
            CoreError::NonPositive { value, .. } => {
                write!(f, "must be positive, got {}", Sig(value))
            }
            CoreError::Negative { value, .. } => {
                write!(f, "must not be negative, got {}", Sig(value))
            }
            CoreError::Overflow { quantity, .. } => {
                write!(f, "out of range: {quantity} overflows")
            }
            CoreError::IllConditioned { quantity, .. } => {
                write!(f, "out of range: {quantity} is lost in rounding")
            }
            CoreError::InertiaNotSymmetric { .. } => write!(f, "inertia matrix must be symmetric"),
            CoreError::InertiaNotPositiveDefinite { .. } => write!(
                f,
                "inertia matrix must be positive definite with principal moments obeying the triangle inequality"
            ),
            CoreError::ZeroAxis { .. } => write!(f, "must not be zero"),
            CoreError::NonUnitAxis { norm, .. } => {
                write!(f, "must be a unit vector, got norm {}", Sig(norm))
            }
            CoreError::InvalidDirection { value, .. } => {
                write!(f, "must be 1 or -1, got {}", Sig(value))
            }
            CoreError::RotorCount { expected, got } => {
                write!(f, "expected {expected} rotors, got {got}")
            }
            CoreError::RotorsNotControllable => write!(
                f,
                "the rotors cannot produce collective thrust plus three independent torques"
            ),
            CoreError::RingAxesNotOrthonormal => write!(f, "must be two orthonormal vectors"),
            CoreError::InvalidInertiaTable => write!(
                f,
                "needs 2 to 32 rows with strictly increasing angles within one turn"
            ),
            CoreError::ZeroQuaternion => write!(f, "quaternion has zero norm"),
            CoreError::HoverInfeasible {
                rotor,
                thrust,
                max_thrust,
            } => write!(
                f,
                "cannot hover: rotor {rotor} would need {} N, outside [0, {}] N",
                Sig(thrust),
                Sig(max_thrust)
            ),
            CoreError::NotLevelHoverable { residual } => write!(
                f,
                "cannot hover level: the rotors leave a horizontal force of {} N",
                Sig(residual)
            ),
            CoreError::NonFiniteCommand { .. } => write!(f, "motor command must be finite"),
            CoreError::InvalidTimeStep { dt } => {
                write!(f, "time step must be finite and positive, got {}", Sig(dt))
            }
            CoreError::InvalidCartProfile { reason } => f.write_str(reason),
            CoreError::NoCart => write!(f, "the vehicle has no cart"),
            CoreError::StateNotFinite => {
                write!(f, "the state became non-finite during integration")
            }
            CoreError::FlatnessSingular { reason } => {
                write!(f, "flatness map is singular: {reason}")
            }
            CoreError::TooManySegments { segments, capacity } => write!(
                f,
                "{segments} segments do not fit a reference of {capacity}"
            ),
            CoreError::DegreeTooHigh { degree, max, .. } => {
                write!(
                    f,
                    "degree {degree} is above the reference's maximum of {max}"
                )
            }
            CoreError::WrongLength { expected, got, .. } => {
                write!(f, "expected {expected} values, got {got}")
            }
            CoreError::NonIncreasingTime { start, end, .. } => write!(
                f,
                "is lost in rounding: the segment starting at {} s ends at {} s",
                Sig(start),
                Sig(end)
            ),
            CoreError::EmptyReference => write!(f, "the reference has no segments"),
        }
    }
}

impl fmt::Display for CoreError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(field) = self.field() {
            write!(f, "`{field}`: ")?;
        }
        self.reason().fmt(f)
    }
}

impl core::error::Error for CoreError {}
