//! A flight simulated by quadcart, written as a PX4 log with the commands at
//! the controller's rate, and identified by `quadcart-px4` with no vehicle
//! file: the identifiability gate opens when the data support it, and every
//! parameter is identified within the bounds of the identification tests.

use std::path::Path;

use quadcart_core::cart::CartProfile;
use quadcart_estimator::{CommandTiming, Parameters};
use quadcart_px4::{FieldKind, IdentifyOptions, UlogWriter, identify};
use quadcart_sim::{Scenario, Simulation};

/// Writes `sim`'s flight as a ULog: `sensor_combined` (FRD) at the IMU rate,
/// `actuator_motors` (PX4's motor order, `THR_MDL_FAC = 0`) stamped when each
/// command was issued, the rotor geometry as `CA_ROTOR*` and the IMU's
/// position as `EKF2_IMU_POS_*`. quadcart's rotor `i` is PX4's `Motor{i+1}`.
fn write_ulog(sim: &Simulation, path: &Path) {
    let (flight, _) = sim.run().unwrap();
    let vehicle = sim.vehicle();
    let mut w = UlogWriter::new(1_000_000);
    w.info("sys_name", "quadcart")
        .info_u32("ver_sw_release", 0x010F_00FF)
        .parameter_i32("SYS_AUTOSTART", 4001)
        .parameter_i32("CA_ROTOR_COUNT", 4)
        .parameter_f32("THR_MDL_FAC", 0.0);
    for (j, r) in vehicle.rotors().iter().enumerate() {
        let km = -r.direction * r.max_torque / r.max_thrust;
        for (suffix, value) in [
            ("PX", r.position.x),
            ("PY", -r.position.y),
            ("PZ", -r.position.z),
            ("AX", r.axis.x),
            ("AY", -r.axis.y),
            ("AZ", -r.axis.z),
            ("KM", km),
        ] {
            w.parameter_f32(&format!("CA_ROTOR{j}_{suffix}"), value as f32);
        }
    }
    let (config, _) = sim.estimator_setup().unwrap();
    let p = config.imu_position;
    for (axis, value) in [("X", p.x), ("Y", -p.y), ("Z", -p.z)] {
        w.parameter_f32(&format!("EKF2_IMU_POS_{axis}"), value as f32);
    }
    let imu = w
        .topic(
            "sensor_combined",
            0,
            &[
                ("gyro_rad", FieldKind::F32, 3),
                ("accelerometer_m_s2", FieldKind::F32, 3),
            ],
        )
        .unwrap();
    let motors = w
        .topic("actuator_motors", 0, &[("control", FieldKind::F32, 12)])
        .unwrap();
    let mut last = None;
    for s in &flight.samples {
        let us = 1_000_000 + (s.imu.time * 1e6).round() as u64;
        if last != Some(us) {
            let (g, a) = (s.imu.gyro, s.imu.accel);
            w.push(imu, us, &[g.x, -g.y, -g.z, a.x, -a.y, -a.z])
                .unwrap();
            last = Some(us);
        }
        let mut control = [f64::NAN; 12];
        for (c, u) in control.iter_mut().zip(s.command.u_in.iter()) {
            *c = *u;
        }
        w.push(motors, us, &control).unwrap();
    }
    w.write(path).unwrap();
}

#[test]
fn a_high_rate_log_of_a_simulated_flight_identifies_every_parameter() {
    // PX4 logs no cart: hold it still.
    let scenario = Scenario {
        cart: CartProfile::Fixed { angle: 0.0 },
        ..Scenario::default_mission().unwrap()
    };
    let sim = Simulation::new(&scenario).unwrap();
    let dir = std::env::temp_dir().join(format!("quadcart-px4-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("high_rate.ulg");
    write_ulog(&sim, &path);

    let options = IdentifyOptions {
        commands: CommandTiming::Issued,
        ..IdentifyOptions::default()
    };
    let result = identify(&path, &options).unwrap();
    println!("{result}");
    let a = &result.assessment;
    assert!(a.commands_resolve, "{a:?}");
    let truth = Parameters::from_vehicle(sim.vehicle(), 0.0);
    let arm = result.log.geometry.arm_length();
    for (i, (name, estimate)) in result.estimates.final_estimate.iter().enumerate() {
        let true_value = truth.get(name).unwrap();
        let error = estimate.value - true_value;
        let z = error / estimate.std;
        println!(
            "{name:22} {:.5} ± {:.2e} truth {true_value:.5} ({z:+.1}σ)",
            estimate.value, estimate.std
        );
        assert!(a.identifiable[i], "{name}: {}", a.reasons[i]);
        assert!(
            result.checks[i].plausible,
            "{name}: {}",
            result.checks[i].reason
        );
        assert!(z.abs() <= 3.0, "{name}: {z:+.1}σ");
        // The bounds of the identification tests (`identification.rs`, #13).
        let bound = match name {
            "cog_offset_x" | "cog_offset_y" => 0.002 / arm,
            "max_thrust_over_izz" => 0.2,
            _ => 0.02,
        };
        let relative = if name.starts_with("cog_offset") {
            error / arm
        } else {
            error / true_value
        };
        assert!(relative.abs() <= bound, "{name}: {relative:+.4}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
