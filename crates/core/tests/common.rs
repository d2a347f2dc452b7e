//! Shared test helpers: reference files and simple vehicles.

use std::path::PathBuf;

use nalgebra::{Matrix3, Vector3, Vector4};
use quadcart_core::Vehicle;
use quadcart_core::dynamics::{Dynamics, Input, State};
use quadcart_core::integrate;
use quadcart_core::vehicle::{Body, Rotor};

/// `../shared/reference/<name>` next to the repository root.
pub fn reference_path(name: &str) -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    root.join("../shared/reference").join(name)
}

/// Reads and parses a reference JSON file.
pub fn reference_json(name: &str) -> serde_json::Value {
    let path = reference_path(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// A plain quad X without a cart (the parts of a `Vehicle` tests vary).
pub fn quad_parts() -> (Body, [Rotor; 4]) {
    let arm = 0.2;
    let rotor = |x: f64, y: f64, direction: f64| Rotor {
        position: Vector3::new(x, y, 0.0),
        axis: Vector3::z(),
        direction,
        max_thrust: 8.0,
        max_torque: 0.12,
        time_constant: 0.03,
    };
    (
        Body {
            mass: 1.2,
            inertia: Matrix3::from_diagonal(&Vector3::new(0.015, 0.016, 0.028)),
            centre_of_mass: Vector3::zeros(),
        },
        [
            rotor(arm, arm, 1.0),
            rotor(arm, -arm, -1.0),
            rotor(-arm, -arm, 1.0),
            rotor(-arm, arm, -1.0),
        ],
    )
}

/// Integrates `steps` RK4 steps of `dt` under a constant input.
pub fn fly(dynamics: &Dynamics, state: &mut State, input: &Input, dt: f64, steps: usize) {
    for _ in 0..steps {
        integrate::step(dynamics, state, input, dt).unwrap();
    }
}

/// Motors off.
pub fn off() -> Vector4<f64> {
    Vector4::zeros()
}

/// The preset vehicle.
pub fn prometheus() -> Vehicle {
    Vehicle::prometheus()
}
