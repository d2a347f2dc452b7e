//! The rotor geometry of the logged vehicle, in quadcart's body frame.
//!
//! PX4 1.13 and later log the control-allocation geometry: `CA_ROTOR_COUNT`
//! and per rotor `CA_ROTORn_PX/PY/PZ` (position, body FRD, m),
//! `CA_ROTORn_AX/AY/AZ` (thrust axis, FRD, default `(0, 0, −1)`),
//! `CA_ROTORn_KM` (moment over thrust, m; positive is counter-clockwise) and
//! `CA_ROTORn_CT`. Older logs have only the airframe (`SYS_AUTOSTART`, or
//! `CA_AIRFRAME` without rotors), whose standard layout gives the bearings and
//! spins but not the arm length.
//!
//! PX4's motor order for its standard quadrotors (the `quad_x`, `quad_h` and
//! `quad_+` mixers and the default control allocation):
//!
//! | motor | quad X | quad H | quad + |
//! | --- | --- | --- | --- |
//! | 1 | front right, CCW | front right, CW | right, CCW |
//! | 2 | rear left, CCW | rear left, CW | left, CCW |
//! | 3 | front left, CW | front left, CCW | front, CW |
//! | 4 | rear right, CW | rear right, CCW | rear, CW |
//!
//! A counter-clockwise rotor (seen from above) pushes the body clockwise, so
//! its reaction torque points down and quadcart's `direction` is `−1`:
//! `direction = −sign(KM)`.

use std::fmt;

use nalgebra::Vector3;

use crate::error::Px4Error;
use crate::ulog::Ulog;

/// Arm length assumed when the log has no rotor positions, m (a 450-class
/// frame); the report says so and nothing that scales with it is identified.
pub const ASSUMED_ARM_LENGTH: f64 = 0.225;

/// PX4's default `CA_ROTORn_KM`, m: the reaction torque over the thrust.
pub const DEFAULT_MOMENT_RATIO: f64 = 0.05;

/// The standard quadrotor layouts of PX4's airframes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Frame {
    /// Quadrotor X (`SYS_AUTOSTART` 4000-4999 and the wide quads 10000-10999).
    QuadX,
    /// Quadrotor H (X bearings, spins reversed).
    QuadH,
    /// Quadrotor + (`SYS_AUTOSTART` 5000-5999).
    QuadPlus,
}

impl Frame {
    /// `"quad X"`, `"quad H"` or `"quad +"`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::QuadX => "quad X",
            Self::QuadH => "quad H",
            Self::QuadPlus => "quad +",
        }
    }

    /// The frame called `name` (`"x"`, `"h"` or `"+"`/`"plus"`, any case).
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        match name.to_ascii_lowercase().as_str() {
            "x" | "quad x" | "quad_x" => Some(Self::QuadX),
            "h" | "quad h" | "quad_h" => Some(Self::QuadH),
            "+" | "plus" | "quad +" | "quad_+" | "quad_plus" => Some(Self::QuadPlus),
            _ => None,
        }
    }

    /// The frame of a `SYS_AUTOSTART` airframe, if it is a standard quadrotor.
    #[must_use]
    pub fn from_autostart(autostart: i64) -> Option<Self> {
        match autostart {
            // Generic quad X family, the SITL/HIL quads (1001, 1011, 1100-1199)
            // and the "wide" quads (10015 TBS Discovery, 10016 Iris, 10017 SITL Iris).
            4000..=4999 | 1001 | 1011 | 1100..=1199 | 10000..=10999 => Some(Self::QuadX),
            5000..=5999 => Some(Self::QuadPlus),
            _ => None,
        }
    }

    /// Unit bearing (FLU, x forward, y left) and quadcart `direction` of PX4's
    /// motors 1-4 in this layout.
    fn motors(self) -> [([f64; 2], f64); 4] {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        // CCW rotors have direction -1, CW +1.
        match self {
            Self::QuadX => [
                ([h, -h], -1.0),
                ([-h, h], -1.0),
                ([h, h], 1.0),
                ([-h, -h], 1.0),
            ],
            Self::QuadH => [
                ([h, -h], 1.0),
                ([-h, h], 1.0),
                ([h, h], -1.0),
                ([-h, -h], -1.0),
            ],
            Self::QuadPlus => [
                ([0.0, -1.0], -1.0),
                ([0.0, 1.0], -1.0),
                ([1.0, 0.0], 1.0),
                ([-1.0, 0.0], 1.0),
            ],
        }
    }
}

/// Where the geometry came from.
#[derive(Debug, Clone, PartialEq)]
pub enum GeometrySource {
    /// `CA_ROTOR*`: positions, axes and spins as PX4 allocated them.
    ControlAllocation,
    /// A standard layout with an assumed arm length: the airframe of
    /// `SYS_AUTOSTART` (or the layout the caller named).
    Standard {
        /// The layout.
        frame: Frame,
        /// `SYS_AUTOSTART`, if the layout came from it.
        autostart: Option<i64>,
    },
}

impl fmt::Display for GeometrySource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ControlAllocation => f.write_str("CA_ROTOR* (control allocation)"),
            Self::Standard {
                frame,
                autostart: Some(a),
            } => write!(
                f,
                "the standard {} layout of SYS_AUTOSTART {a}, arm length assumed {ASSUMED_ARM_LENGTH} m",
                frame.name()
            ),
            Self::Standard {
                frame,
                autostart: None,
            } => write!(
                f,
                "the standard {} layout, arm length assumed {ASSUMED_ARM_LENGTH} m",
                frame.name()
            ),
        }
    }
}

/// One rotor as PX4 knows it, in quadcart's body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorGeometry {
    /// Hub position, body FLU, m.
    pub position: Vector3<f64>,
    /// Unit thrust axis, body FLU.
    pub axis: Vector3<f64>,
    /// quadcart's `direction` (`−sign(KM)`).
    pub direction: f64,
    /// `|CA_ROTORn_KM|`: reaction torque over thrust, m.
    pub moment_ratio: f64,
}

/// PX4's rotors in its motor order (rotor `j` is `Motor{j+1}`).
#[derive(Debug, Clone, PartialEq)]
pub struct Geometry {
    /// The rotors, PX4's order.
    pub rotors: Vec<RotorGeometry>,
    /// Where they came from.
    pub source: GeometrySource,
}

impl Geometry {
    /// Whether the positions are the vehicle's own (not an assumed layout).
    #[must_use]
    pub fn is_measured(&self) -> bool {
        self.source == GeometrySource::ControlAllocation
    }

    /// The largest horizontal distance of a rotor from the body origin, m.
    #[must_use]
    pub fn arm_length(&self) -> f64 {
        self.rotors
            .iter()
            .map(|r| r.position.x.hypot(r.position.y))
            .fold(0.0, f64::max)
    }

    /// The standard layout these rotors form in PX4's motor order (bearings
    /// within 15° of it, the same spins), if any: the vehicle type the report
    /// names.
    #[must_use]
    pub fn layout(&self) -> Option<Frame> {
        if let GeometrySource::Standard { frame, .. } = self.source {
            return Some(frame);
        }
        let tolerance = 15.0_f64.to_radians().cos();
        [Frame::QuadX, Frame::QuadH, Frame::QuadPlus]
            .into_iter()
            .find(|frame| {
                self.rotors.len() == 4
                    && self
                        .rotors
                        .iter()
                        .zip(frame.motors())
                        .all(|(r, ([x, y], d))| {
                            let reach = r.position.x.hypot(r.position.y);
                            reach > 0.0
                                && (r.position.x * x + r.position.y * y) / reach >= tolerance
                                && r.direction == d
                        })
            })
    }

    /// Whether any rotor's thrust axis is tilted from body z by more than 1°.
    #[must_use]
    pub fn has_tilted_rotors(&self) -> bool {
        self.rotors
            .iter()
            .any(|r| r.axis.z < (1.0_f64.to_radians()).cos())
    }

    /// The geometry of a log: `CA_ROTOR*` when it has them, else the standard
    /// layout of `frame` (when given) or of `SYS_AUTOSTART`.
    ///
    /// # Errors
    /// [`Px4Error::Missing`] when neither is available, or the log's vehicle
    /// is not a quadrotor (quadcart models four rotors);
    /// [`Px4Error::Parameter`] for unusable `CA_ROTOR*` values.
    pub fn of_log(log: &Ulog, frame: Option<Frame>) -> Result<Self, Px4Error> {
        if let Some(count) = log.parameter("CA_ROTOR_COUNT")
            && count > 0.0
            && frame.is_none()
        {
            return Self::from_control_allocation(log, count);
        }
        let autostart = log.parameter("SYS_AUTOSTART").map(|a| a.round() as i64);
        let (frame, autostart) = match (frame, autostart.and_then(Frame::from_autostart)) {
            (Some(frame), _) => (frame, None),
            (None, Some(found)) => (found, autostart),
            (None, None) => {
                return Err(Px4Error::Missing {
                    what: format!(
                        "the log has no rotor geometry (CA_ROTOR*) and its airframe (SYS_AUTOSTART {}) \
                         is not a standard quadrotor; pass a vehicle or frame=\"x\", \"h\" or \"+\"",
                        autostart.map_or_else(|| "absent".to_owned(), |a| a.to_string())
                    ),
                });
            }
        };
        Ok(Self::standard(frame, autostart))
    }

    /// The standard `frame` layout with the assumed arm length.
    #[must_use]
    pub fn standard(frame: Frame, autostart: Option<i64>) -> Self {
        let rotors = frame
            .motors()
            .iter()
            .map(|&([x, y], direction)| RotorGeometry {
                position: Vector3::new(x, y, 0.0) * ASSUMED_ARM_LENGTH,
                axis: Vector3::z(),
                direction,
                moment_ratio: DEFAULT_MOMENT_RATIO,
            })
            .collect();
        Self {
            rotors,
            source: GeometrySource::Standard { frame, autostart },
        }
    }

    fn from_control_allocation(log: &Ulog, count: f64) -> Result<Self, Px4Error> {
        let count = count.round() as usize;
        if count != quadcart_core::ROTOR_COUNT {
            return Err(Px4Error::Missing {
                what: format!(
                    "the log's vehicle has {count} rotors (CA_ROTOR_COUNT); quadcart models quadrotors"
                ),
            });
        }
        let mut rotors = Vec::with_capacity(count);
        for j in 0..count {
            let get = |suffix: &str, default: f64| {
                log.parameter(&format!("CA_ROTOR{j}_{suffix}"))
                    .unwrap_or(default)
            };
            let frd_position = Vector3::new(get("PX", 0.0), get("PY", 0.0), get("PZ", 0.0));
            let frd_axis = Vector3::new(get("AX", 0.0), get("AY", 0.0), get("AZ", -1.0));
            let km = get("KM", DEFAULT_MOMENT_RATIO);
            let values = [frd_position.x, frd_position.y, frd_position.z, km];
            if values.iter().any(|v| !v.is_finite()) {
                return Err(Px4Error::Parameter {
                    name: format!("CA_ROTOR{j}_P*/KM"),
                    reason: "not finite".to_owned(),
                });
            }
            let norm = frd_axis.norm();
            if !(norm.is_finite() && norm > 0.0) {
                return Err(Px4Error::Parameter {
                    name: format!("CA_ROTOR{j}_AX/AY/AZ"),
                    reason: format!("the thrust axis {frd_axis:?} has no direction"),
                });
            }
            if frd_position.x.hypot(frd_position.y) == 0.0 {
                return Err(Px4Error::Parameter {
                    name: format!("CA_ROTOR{j}_PX/PY"),
                    reason: "the rotor sits on the body z axis (0, 0)".to_owned(),
                });
            }
            rotors.push(RotorGeometry {
                position: frd_to_flu(&frd_position),
                // PX4's axis is the thrust direction in FRD (up is -z).
                axis: frd_to_flu(&(frd_axis / norm)),
                direction: if km > 0.0 { -1.0 } else { 1.0 },
                moment_ratio: if km == 0.0 {
                    DEFAULT_MOMENT_RATIO
                } else {
                    km.abs()
                },
            });
        }
        Ok(Self {
            rotors,
            source: GeometrySource::ControlAllocation,
        })
    }
}

/// A vector in PX4's body FRD as quadcart's FLU, `(x, −y, −z)` (no `−0.0`).
#[must_use]
pub fn frd_to_flu(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, -v.y, -v.z) + Vector3::zeros()
}
