//! Is an estimate physically possible? Every final estimate is checked, and
//! one that is not possible is flagged with the reason, never returned as if
//! it were fine.
//!
//! | parameter | plausible | why |
//! | --- | --- | --- |
//! | `max_thrust_over_mass` | `g / n` to `20 g / n` (n rotors) | a vehicle that hovered lifts at least its weight at full thrust, and thrust-to-weight ratios beyond 20 are not built |
//! | `max_thrust_over_ixx`, `iyy` | radius of gyration `√(β_m / β_x)` from 0.05 to 2 arm lengths | the mass of a multirotor sits between its centre and its rotors |
//! | `max_thrust_over_izz` | the same, 0.05 to 2.5 arm lengths | |
//! | `max_torque_over_izz` | `β_ψ / β_z` (the rotor's torque over thrust) from 0.001 to 0.2 m | propellers have `CA_ROTORn_KM` of 0.01-0.06 m |
//! | `cog_offset_x`, `y` | within a quarter of the arm | a vehicle that balanced on its rotors |
//! | `motor_time_constant` | 5 ms to 0.5 s | brushless motors with propellers |

use quadcart_core::{GRAVITY, Vehicle};
use quadcart_estimator::{Estimates, Identification, PARAMETER_NAMES};

use crate::geometry::Geometry;
use crate::identifiability::Assessment;

/// The verdict on one final estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    /// The parameter.
    pub name: &'static str,
    /// The final estimate (the guess when not identifiable).
    pub value: f64,
    /// The quantity checked: the value itself, or the radius of gyration
    /// (m) for the inertia ratios and the rotor's torque over thrust (m) for
    /// `max_torque_over_izz`.
    pub quantity: f64,
    /// The plausible range of `quantity`.
    pub range: (f64, f64),
    /// Whether it lies inside.
    pub plausible: bool,
    /// The rule, or why it fails, in words.
    pub reason: String,
}

/// Checks every final estimate of `estimates` for a vehicle of `geometry`.
#[must_use]
pub fn check(
    estimates: &Identification,
    assessment: &Assessment,
    geometry: &Geometry,
    vehicle: &Vehicle,
) -> Vec<Check> {
    let e: &Estimates = &estimates.final_estimate;
    let n = vehicle.rotors().len() as f64;
    let arm = geometry.arm_length();
    let beta_m = e.max_thrust_over_mass.value;
    let radius = |beta: f64| (beta_m / beta).sqrt();
    let mut out = Vec::with_capacity(PARAMETER_NAMES.len());
    for (name, estimate) in e.iter() {
        let value = estimate.value;
        let (quantity, range, rule): (f64, (f64, f64), String) = match name {
            "max_thrust_over_mass" => (
                value,
                (GRAVITY / n, 20.0 * GRAVITY / n),
                format!(
                    "at full thrust the {n} rotors lift between 1 and 20 times the weight \
                     ({:.2} to {:.1} m/s² per rotor)",
                    GRAVITY / n,
                    20.0 * GRAVITY / n
                ),
            ),
            "max_thrust_over_ixx" | "max_thrust_over_iyy" | "max_thrust_over_izz" => {
                let top = if name == "max_thrust_over_izz" {
                    2.5
                } else {
                    2.0
                };
                (
                    radius(value),
                    (0.05 * arm, top * arm),
                    format!(
                        "radius of gyration √(max_thrust_over_mass / {name}) between 0.05 and \
                         {top} arm lengths ({:.3} to {:.3} m)",
                        0.05 * arm,
                        top * arm
                    ),
                )
            }
            "max_torque_over_izz" => (
                value / e.max_thrust_over_izz.value,
                (0.001, 0.2),
                "torque over thrust of a rotor (max_torque_over_izz / max_thrust_over_izz) \
                 between 0.001 and 0.2 m"
                    .to_owned(),
            ),
            "cog_offset_x" | "cog_offset_y" => (
                value,
                (-0.25 * arm, 0.25 * arm),
                format!("within a quarter of the arm ({:.3} m)", 0.25 * arm),
            ),
            _ => (value, (0.005, 0.5), "between 5 ms and 0.5 s".to_owned()),
        };
        let plausible = quantity.is_finite() && quantity >= range.0 && quantity <= range.1;
        let identified = assessment.is_identifiable(name);
        let reason = if plausible {
            rule
        } else if identified {
            format!("implausible: {quantity:.4} is outside the range; the rule: {rule}")
        } else {
            format!("the guess is implausible ({quantity:.4}); the rule: {rule}")
        };
        out.push(Check {
            name,
            value,
            quantity,
            range,
            plausible,
            reason,
        });
    }
    out
}
