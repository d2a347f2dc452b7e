//! `../shared/reference/dynamics_cases.json`: open-loop flights of a 0.5 kg quadrotor
//! integrated by an independent adaptive solver (DOP853, rtol 1e-11), reproduced by
//! our RK4 at dt = 1 ms to 1e-6 in every state component.

use nalgebra::{Matrix3, Vector3, Vector4};
use quadcart_core::dynamics::{Dynamics, Input, State};
use quadcart_core::vehicle::{Body, Rotor};
use quadcart_core::{Quaternion, Vehicle};
use serde_json::Value;

use crate::common::{fly, reference_json};

fn vec3(v: &Value) -> Vector3<f64> {
    Vector3::new(
        v[0].as_f64().unwrap(),
        v[1].as_f64().unwrap(),
        v[2].as_f64().unwrap(),
    )
}

fn vec4(v: &Value) -> Vector4<f64> {
    Vector4::new(
        v[0].as_f64().unwrap(),
        v[1].as_f64().unwrap(),
        v[2].as_f64().unwrap(),
        v[3].as_f64().unwrap(),
    )
}

/// The reference vehicle in the thesis' parametrisation.
fn reference_vehicle(p: &Value) -> Vehicle {
    let d = &p["derived"];
    let max_thrust = d["A_F_times_Omega_max_sq_N"].as_f64().unwrap();
    let max_torque = d["B_F_times_Omega_max_sq_Nm"].as_f64().unwrap();
    let tau = p["tau_m"].as_f64().unwrap();
    let f = |k: &str| p[k].as_f64().unwrap();
    let inertia = Matrix3::new(
        f("Ixx"),
        f("Ixy"),
        f("Ixz"),
        f("Ixy"),
        f("Iyy"),
        f("Iyz"),
        f("Ixz"),
        f("Iyz"),
        f("Izz"),
    );
    let dirs = p["rotor_directions"].as_array().unwrap();
    let rotors: [Rotor; 4] = core::array::from_fn(|i| Rotor {
        position: vec3(&p["rotor_pos"][format!("r{}", i + 1)]),
        axis: Vector3::z(),
        direction: dirs[i].as_f64().unwrap(),
        max_thrust,
        max_torque,
        time_constant: tau,
    });
    let body = Body {
        mass: f("mass"),
        inertia,
        centre_of_mass: Vector3::zeros(),
    };
    Vehicle::new(body, rotors, None).unwrap()
}

#[test]
fn all_four_open_loop_cases_match_the_adaptive_reference_to_1e_6() {
    let data = reference_json("dynamics_cases.json");
    let params = &data["vehicle_params_hummingbird"];
    let vehicle = reference_vehicle(params);
    let omega_max = params["derived"]["Omega_max_rad_s"].as_f64().unwrap();
    let dynamics = Dynamics::new(vehicle);
    let cases = data["open_loop"].as_array().unwrap();
    assert_eq!(cases.len(), 4);
    let dt = 1e-3;
    for case in cases {
        assert!(!case["aero"].as_bool().unwrap());
        let name = case["name"].as_str().unwrap();
        let init = &case["initial_state"];
        let qi = vec4(&init["q"]); // scalar last
        let mut state = State {
            time: 0.0,
            position: vec3(&init["x"]),
            velocity: vec3(&init["v"]),
            attitude: Quaternion::new(qi[3], qi[0], qi[1], qi[2]),
            omega: vec3(&init["w"]),
            motor: vec4(&init["rotor_speeds"]) / omega_max,
            cart_angle: 0.0,
        };
        let input = Input::held(vec4(&case["cmd_u_normalised"]));
        let t_end = case["T_s"].as_f64().unwrap();
        let traj = &case["trajectory"];
        let times = traj["t"].as_array().unwrap();
        let mut worst: f64 = 0.0;
        let mut step = 0usize;
        for (k, t) in times.iter().enumerate() {
            let target = (t.as_f64().unwrap() / dt).round() as usize;
            fly(&dynamics, &mut state, &input, dt, target - step);
            step = target;
            let q_ref = vec4(&traj["q_wxyz"][k]);
            let q = state.attitude.to_vector();
            let q_err = (q - q_ref).amax().min((q + q_ref).amax());
            let errors = [
                (state.position - vec3(&traj["x"][k])).amax(),
                (state.velocity - vec3(&traj["v"][k])).amax(),
                q_err,
                (state.omega - vec3(&traj["w_body"][k])).amax(),
                (state.motor - vec4(&traj["rotor_speeds"][k]) / omega_max).amax(),
            ];
            for e in errors {
                worst = worst.max(e);
            }
        }
        assert!(
            (step as f64 * dt - t_end).abs() < 1e-12,
            "{name}: ends at T_s"
        );
        let fin = &case["final"];
        assert!(
            (state.position - vec3(&fin["x"])).amax() < 1e-6,
            "{name} final position"
        );
        assert!(worst < 1e-6, "{name}: worst component error {worst:e}");
    }
}
