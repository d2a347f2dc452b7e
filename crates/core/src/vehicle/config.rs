//! The vehicle TOML schema as serde types (`std` only), documented in `docs/vehicle.md`.
//!
//! [`VehicleConfig`] mirrors the file one to one; converting it into a
//! [`Vehicle`] validates it. Unknown fields are rejected so that a typo never
//! silently falls back to a default.

use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::ROTOR_COUNT;
use crate::cart::{Cart, InertiaTable};
use crate::error::{CoreError, Sig};
use crate::vehicle::{Body, Rotor, Vehicle};

/// `[body]`: the frame without the cart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyConfig {
    /// kg, without the cart.
    pub mass: f64,
    /// kg·m², about the body's own centre of mass, rows of a symmetric matrix.
    pub inertia: [[f64; 3]; 3],
    /// m, body frame; defaults to the origin.
    #[serde(default)]
    pub centre_of_mass: [f64; 3],
}

/// `[[rotor]]`: one table per rotor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotorConfig {
    /// m, body frame.
    pub position: [f64; 3],
    /// Unit thrust direction; defaults to body `+z`.
    #[serde(default = "default_axis")]
    pub axis: [f64; 3],
    /// `1` or `-1`: reaction torque is `direction · max_torque · u²` along `+axis`.
    pub direction: f64,
    /// N, thrust at full speed.
    pub max_thrust: f64,
    /// N·m, reaction torque at full speed.
    pub max_torque: f64,
    /// s, motor lag.
    pub time_constant: f64,
}

fn default_axis() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

/// One row of `cart.inertia_table`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InertiaRowConfig {
    /// Cart angle, rad, in `[0, 2π)`.
    pub angle: f64,
    /// kg·m², whole vehicle about the combined centre of mass.
    pub inertia: [[f64; 3]; 3],
}

/// `[cart]`: the moving cart and its ring.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CartConfig {
    /// kg.
    pub mass: f64,
    /// kg·m², about the cart's own centre of mass at angle 0; point mass if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia: Option<[[f64; 3]; 3]>,
    /// m, body frame; defaults to the origin.
    #[serde(default)]
    pub ring_centre: [f64; 3],
    /// Orthonormal pair spanning the ring's plane; angle 0 is along the first.
    pub ring_axes: [[f64; 3]; 2],
    /// m.
    pub radius: f64,
    /// Optional CAD inertias `I(γ)` replacing the parallel-axis inertia.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia_table: Option<Vec<InertiaRowConfig>>,
}

/// A whole vehicle file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleConfig {
    /// The frame.
    pub body: BodyConfig,
    /// The rotors, in order.
    #[serde(rename = "rotor")]
    pub rotors: Vec<RotorConfig>,
    /// The cart, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cart: Option<CartConfig>,
}

/// Why a vehicle file could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum VehicleFileError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Not valid TOML or not the schema (the message has the line and the field).
    #[error("{origin}: {message}")]
    Parse {
        /// File name or `<string>`.
        origin: String,
        /// The parser's message.
        message: String,
    },
    /// Parsed but physically invalid.
    #[error("{origin}: {error}")]
    Invalid {
        /// File name or `<string>`.
        origin: String,
        /// The validation error.
        error: CoreError,
    },
}

/// A TOML parse error as one line, `line 3, column 7: <what is wrong>` (with
/// `` `field`: `` before what is wrong when the caller knows the field), the
/// position computed from the error's span in `text` (the parser's own
/// `Display` quotes the source over several lines). Shared by the vehicle and
/// scenario files so that every error message is a single line.
#[must_use]
pub fn toml_error_line(error: &toml::de::Error, text: &str, field: Option<&str>) -> String {
    let message = shorten_floats(
        &error
            .message()
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" "),
    );
    let message = match field {
        Some(field) => format!("`{field}`: {message}"),
        None => message,
    };
    match error.span() {
        Some(span) => {
            let before = text.get(..span.start).unwrap_or(text);
            let line = before.matches('\n').count() + 1;
            let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            format!("line {line}, column {column}: {message}")
        }
        None => message,
    }
}

/// serde's "invalid type: floating point `…`" with the number in [`Sig`]'s six
/// digits: serde prints every digit, 301 of them for `1e300`.
fn shorten_floats(message: &str) -> String {
    const PREFIX: &str = "floating point `";
    let Some((head, rest)) = message.split_once(PREFIX) else {
        return message.to_owned();
    };
    match rest.split_once('`') {
        Some((number, tail)) => match number.parse::<f64>() {
            Ok(x) => format!("{head}{PREFIX}{}`{tail}", Sig(x)),
            Err(_) => message.to_owned(),
        },
        None => message.to_owned(),
    }
}

fn matrix(rows: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| rows[i][j])
}

fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    core::array::from_fn(|i| core::array::from_fn(|j| m[(i, j)]))
}

impl TryFrom<&VehicleConfig> for Vehicle {
    type Error = CoreError;

    fn try_from(c: &VehicleConfig) -> Result<Self, CoreError> {
        let rotors: [Rotor; ROTOR_COUNT] = c
            .rotors
            .iter()
            .map(|r| Rotor {
                position: Vector3::from(r.position),
                axis: Vector3::from(r.axis),
                direction: r.direction,
                max_thrust: r.max_thrust,
                max_torque: r.max_torque,
                time_constant: r.time_constant,
            })
            .collect::<Vec<_>>()
            .try_into()
            .map_err(|_| CoreError::RotorCount {
                expected: ROTOR_COUNT,
                got: c.rotors.len(),
            })?;
        let cart = match &c.cart {
            None => None,
            Some(k) => {
                let inertia_table = match &k.inertia_table {
                    None => None,
                    Some(table) => {
                        let entries: Vec<(f64, Matrix3<f64>)> = table
                            .iter()
                            .map(|row| (row.angle, matrix(&row.inertia)))
                            .collect();
                        Some(InertiaTable::new(&entries)?)
                    }
                };
                Some(Cart {
                    mass: k.mass,
                    inertia: k.inertia.as_ref().map_or(Matrix3::zeros(), matrix),
                    ring_centre: Vector3::from(k.ring_centre),
                    ring_axes: [Vector3::from(k.ring_axes[0]), Vector3::from(k.ring_axes[1])],
                    radius: k.radius,
                    inertia_table,
                })
            }
        };
        Vehicle::new(
            Body {
                mass: c.body.mass,
                inertia: matrix(&c.body.inertia),
                centre_of_mass: Vector3::from(c.body.centre_of_mass),
            },
            rotors,
            cart,
        )
    }
}

impl From<&Vehicle> for VehicleConfig {
    fn from(v: &Vehicle) -> Self {
        let body = v.body();
        Self {
            body: BodyConfig {
                mass: body.mass,
                inertia: rows(&body.inertia),
                centre_of_mass: body.centre_of_mass.into(),
            },
            rotors: v
                .rotors()
                .iter()
                .map(|r| RotorConfig {
                    position: r.position.into(),
                    axis: r.axis.into(),
                    direction: r.direction,
                    max_thrust: r.max_thrust,
                    max_torque: r.max_torque,
                    time_constant: r.time_constant,
                })
                .collect(),
            cart: v.cart().map(|k| CartConfig {
                mass: k.mass,
                inertia: (k.inertia != Matrix3::zeros()).then(|| rows(&k.inertia)),
                ring_centre: k.ring_centre.into(),
                ring_axes: [k.ring_axes[0].into(), k.ring_axes[1].into()],
                radius: k.radius,
                inertia_table: k.inertia_table.as_ref().map(|t| {
                    t.rows()
                        .map(|(angle, inertia)| InertiaRowConfig {
                            angle,
                            inertia: rows(&inertia),
                        })
                        .collect()
                }),
            }),
        }
    }
}

impl Vehicle {
    /// Parses and validates a vehicle from TOML text; `origin` names it in errors.
    ///
    /// # Errors
    /// [`VehicleFileError::Parse`] for bad TOML, unknown fields or wrong types,
    /// [`VehicleFileError::Invalid`] for physically invalid values.
    ///
    /// ```
    /// let text = quadcart_core::Vehicle::prometheus().to_toml_string()?;
    /// let v = quadcart_core::Vehicle::from_toml_str(&text, "<string>")?;
    /// assert_eq!(v, quadcart_core::Vehicle::prometheus());
    /// # Ok::<(), quadcart_core::vehicle::VehicleFileError>(())
    /// ```
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, VehicleFileError> {
        let config: VehicleConfig = toml::from_str(text).map_err(|e| VehicleFileError::Parse {
            origin: origin.to_owned(),
            message: toml_error_line(&e, text, None),
        })?;
        Self::try_from(&config).map_err(|error| VehicleFileError::Invalid {
            origin: origin.to_owned(),
            error,
        })
    }

    /// Reads, parses and validates a vehicle TOML file.
    ///
    /// # Errors
    /// [`VehicleFileError::Io`] if the file cannot be read, else as [`Self::from_toml_str`].
    pub fn from_toml_file(path: impl AsRef<Path>) -> Result<Self, VehicleFileError> {
        let path = path.as_ref();
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| VehicleFileError::Io {
            path: origin.clone(),
            source,
        })?;
        Self::from_toml_str(&text, &origin)
    }

    /// The vehicle as TOML in the schema of `docs/vehicle.md`.
    ///
    /// # Errors
    /// [`VehicleFileError::Parse`] if the serializer fails (it does not for valid vehicles).
    pub fn to_toml_string(&self) -> Result<String, VehicleFileError> {
        toml::to_string(&VehicleConfig::from(self)).map_err(|e| VehicleFileError::Parse {
            origin: "<serializer>".to_owned(),
            message: e.to_string(),
        })
    }
}
