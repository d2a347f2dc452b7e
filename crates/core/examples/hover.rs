//! Simulates the Prometheus vehicle hovering open loop, first with the cart held
//! still and then with the cart sweeping the ring while the motor commands
//! follow the cart-aware hover command, and prints what happened.
//!
//! Run with `cargo run --release -p quadcart-core --example hover`.

use core::f64::consts::PI;

use quadcart_core::cart::CartProfile;
use quadcart_core::dynamics::{CartCoupling, Dynamics, Input, State};
use quadcart_core::{CoreError, Vehicle, integrate};

fn main() -> Result<(), CoreError> {
    let vehicle = Vehicle::prometheus();
    let dt = 1e-3;
    println!(
        "Prometheus: {:.2} kg with cart, 4 rotors of {:.1} N",
        vehicle.total_mass(),
        vehicle.rotors()[0].max_thrust
    );
    println!("\nHover commands u_in with the cart held at angle γ:");
    println!(
        "{:>8}  {:>28}  {:>22}",
        "γ (deg)", "u_in", "centre of mass (mm)"
    );
    let dynamics = Dynamics::new(vehicle);
    for deg in [0.0_f64, 45.0, 90.0, 180.0, 270.0] {
        let angle = deg.to_radians();
        let u = dynamics.hover_command(angle)?;
        let c = vehicle.mass_properties(angle).centre_of_mass * 1e3;
        println!(
            "{deg:>8.0}  [{:.4}, {:.4}, {:.4}, {:.4}]  [{:6.1}, {:6.1}, {:6.1}]",
            u[0], u[1], u[2], u[3], c.x, c.y, c.z
        );
    }

    println!("\n10 s open loop, cart held at 90°:");
    let angle = PI / 2.0;
    let mut state = State::hover(&dynamics, angle)?;
    let input = Input::new(state.motor, CartProfile::Fixed { angle });
    for _ in 0..10_000 {
        integrate::step(&dynamics, &mut state, &input, dt)?;
    }
    println!(
        "  drift {:.3e} m, rate {:.3e} rad/s",
        state.position.norm(),
        state.omega.norm()
    );

    println!(
        "\n2 s open loop, cart sweeping 0°..180° at up to 90°/s, commands tracking the hover command:"
    );
    let sweep = CartProfile::Sweep {
        from: 0.0,
        to: PI,
        rate: PI / 2.0,
    };
    for coupling in [CartCoupling::QuasiStatic, CartCoupling::Full] {
        let model = dynamics.with_coupling(coupling);
        let mut state = State::hover(&model, 0.0)?;
        let mut saturated = 0;
        for _ in 0..2_000 {
            let u = model.hover_command(sweep.angle(state.time))?;
            if integrate::step(&model, &mut state, &Input::new(u, sweep), dt)?.any_saturated() {
                saturated += 1;
            }
        }
        let (roll, pitch, _) = {
            let e = state.attitude.to_euler_zyx();
            (e.x, e.y, e.z)
        };
        println!(
            "  {coupling:?}: body origin moved {:.1} mm, tilt roll {:.2}° pitch {:.2}°, {saturated} saturated steps",
            state.position.norm() * 1e3,
            roll.to_degrees(),
            pitch.to_degrees()
        );
    }
    println!(
        "\nThe moving cart pushes the body (Full coupling): a controller must close the loop."
    );
    Ok(())
}
