//! The one error type of `quadcart-core`.
//!
//! A small `Copy` enum so that it works without an allocator: every variant names
//! the offending field (as it is spelled in the vehicle TOML schema) and carries
//! the value that was rejected. Its `Display` text is the message users see, also
//! from Python, where it becomes `quadcart.QuadcartError`.

use core::fmt;

/// A field of the vehicle schema, e.g. `body.mass` or `rotor[2].axis`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// Dotted path without the index, e.g. `rotor.axis`.
    pub path: &'static str,
    /// Index into the array named by the first path segment, if any.
    pub index: Option<usize>,
}

impl Field {
    /// A field outside any array, e.g. `Field::new("body.mass")`.
    #[must_use]
    pub const fn new(path: &'static str) -> Self {
        Self { path, index: None }
    }

    /// A field of the `index`-th element of an array, e.g. `Field::indexed("rotor.axis", 2)`
    /// which reads `rotor[2].axis`.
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
        match (self.index, self.path.split_once('.')) {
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
}

impl fmt::Display for CoreError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::NonFinite { field } => write!(f, "`{field}`: must be finite"),
            Self::NonPositive { field, value } => {
                write!(f, "`{field}`: must be positive, got {value}")
            }
            Self::Negative { field, value } => {
                write!(f, "`{field}`: must not be negative, got {value}")
            }
            Self::Overflow { field, quantity } => {
                write!(f, "`{field}`: out of range: {quantity} overflows")
            }
            Self::InertiaNotSymmetric { field } => {
                write!(f, "`{field}`: inertia matrix must be symmetric")
            }
            Self::InertiaNotPositiveDefinite { field } => write!(
                f,
                "`{field}`: inertia matrix must be positive definite with principal moments obeying the triangle inequality"
            ),
            Self::ZeroAxis { rotor } => write!(f, "`rotor[{rotor}].axis`: must not be zero"),
            Self::NonUnitAxis { rotor, norm } => {
                write!(
                    f,
                    "`rotor[{rotor}].axis`: must be a unit vector, got norm {norm}"
                )
            }
            Self::InvalidDirection { rotor, value } => {
                write!(
                    f,
                    "`rotor[{rotor}].direction`: must be 1 or -1, got {value}"
                )
            }
            Self::RotorCount { expected, got } => {
                write!(f, "`rotor`: expected {expected} rotors, got {got}")
            }
            Self::RotorsNotControllable => write!(
                f,
                "`rotor`: the rotors cannot produce collective thrust plus three independent torques"
            ),
            Self::RingAxesNotOrthonormal => {
                write!(f, "`cart.ring_axes`: must be two orthonormal vectors")
            }
            Self::InvalidInertiaTable => write!(
                f,
                "`cart.inertia_table`: needs 2 to 32 rows with strictly increasing angles within one turn"
            ),
            Self::ZeroQuaternion => write!(f, "quaternion has zero norm"),
            Self::HoverInfeasible {
                rotor,
                thrust,
                max_thrust,
            } => write!(
                f,
                "cannot hover: rotor {rotor} would need {thrust} N, outside [0, {max_thrust}] N"
            ),
            Self::NotLevelHoverable { residual } => write!(
                f,
                "cannot hover level: the rotors leave a horizontal force of {residual} N"
            ),
            Self::NonFiniteCommand { rotor } => {
                write!(f, "`u_in[{rotor}]`: motor command must be finite")
            }
            Self::InvalidTimeStep { dt } => {
                write!(f, "`dt`: time step must be finite and positive, got {dt}")
            }
            Self::InvalidCartProfile { reason } => write!(f, "`cart profile`: {reason}"),
            Self::NoCart => write!(f, "`cart`: the vehicle has no cart"),
            Self::StateNotFinite => write!(f, "the state became non-finite during integration"),
            Self::FlatnessSingular { reason } => write!(f, "flatness map is singular: {reason}"),
        }
    }
}

impl core::error::Error for CoreError {}
