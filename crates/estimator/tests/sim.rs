//! The test harness: flies a `quadcart_core` vehicle at 222 Hz under a simple
//! stabilising loop with excitation, records the IMU, and runs the filter
//! over the recording.
//!
//! Physics: [`quadcart_test_support::plant`] (RK4, full cart coupling, five
//! substeps per control tick), so the substeps line up exactly with the IMU
//! samples and the commands are held over whole ticks (ZOH).
//! Control: PD on roll, pitch and yaw (small-angle errors, torque through the
//! model inertia at the current cart angle) and on altitude, allocated to the
//! rotors with the inverse of `Vehicle::effectiveness`. Excitation: doublets
//! on the roll, pitch and yaw setpoints and on the collective thrust, in a
//! 4-second cycle whose sign alternates.

use nalgebra::{Matrix3, Vector3, Vector4};
use quadcart_core::cart::CartProfile;
use quadcart_core::dynamics::{Dynamics, State};
use quadcart_core::sensors::{Imu, ImuConfig};
use quadcart_core::vehicle::{Body, Rotor};
use quadcart_core::{GRAVITY, Quaternion, Vehicle, math};
use quadcart_estimator::{EkfConfig, Identification, Parameters, Recording, identify};
pub use quadcart_test_support::plant::RATE;
use quadcart_test_support::plant::{DT, Plant, SUBSTEPS, ticks};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What to fly.
#[derive(Debug, Clone, Copy)]
pub struct FlightSpec {
    /// IMU noise seed.
    pub seed: u64,
    /// Duration, s.
    pub duration: f64,
    /// How the cart moves.
    pub cart: CartProfile,
    /// The IMU.
    pub imu: ImuConfig,
    /// Scale of the excitation (1 = the default doublets).
    pub excitation: f64,
    /// A violent start: for this long (s) rotors 0 and 1 are commanded to
    /// zero, and the recording claims the motors had settled at those
    /// commands (their true initial state, hover, is unknown to the filter).
    pub violent_start: f64,
}

impl FlightSpec {
    /// 15 s with the cart fixed at 0 and the default IMU.
    pub fn new(seed: u64) -> Self {
        Self {
            seed,
            duration: 15.0,
            cart: CartProfile::Fixed { angle: 0.0 },
            imu: ImuConfig::default(),
            excitation: 1.0,
            violent_start: 0.0,
        }
    }

    /// As [`Self::new`], the cart sweeping ±1.2 rad at 0.6 rad/s.
    pub fn sweeping(seed: u64) -> Self {
        Self {
            cart: CartProfile::Sweep {
                from: -1.2,
                to: 1.2,
                rate: 0.6,
            },
            ..Self::new(seed)
        }
    }
}

/// A recorded flight in the filter's convention: `u_in[k]` was held over the
/// interval ending at `t[k]`.
#[derive(Debug, Clone, Default)]
pub struct Flight {
    pub t: Vec<f64>,
    pub gyro: Vec<[f64; 3]>,
    pub accel_z: Vec<f64>,
    pub u_in: Vec<[f64; 4]>,
    pub cart_angle: Vec<f64>,
    pub cart_rate: Vec<f64>,
    pub cart_acceleration: Vec<f64>,
    /// True body rates at each sample.
    pub omega: Vec<[f64; 3]>,
}

impl Flight {
    pub fn recording(&self, with_cart: bool) -> Recording<'_> {
        Recording {
            cart_angle: with_cart.then_some(&self.cart_angle[..]),
            cart_rate: with_cart.then_some(&self.cart_rate[..]),
            cart_acceleration: with_cart.then_some(&self.cart_acceleration[..]),
            ..Recording::new(&self.t, &self.gyro, &self.accel_z, &self.u_in)
        }
    }
}

/// A doublet: +1 over `[start, start + half)`, −1 over the next `half`.
fn doublet(t: f64, start: f64, half: f64) -> f64 {
    if t >= start && t < start + half {
        1.0
    } else if t >= start + half && t < start + 2.0 * half {
        -1.0
    } else {
        0.0
    }
}

/// Setpoints `[roll, pitch, yaw]` (rad) and the collective factor at time `t`.
fn excitation(t: f64, scale: f64) -> (Vector3<f64>, f64) {
    let cycle = 4.0;
    let k = math::floor(t / cycle);
    let sign = if (k as i64) % 2 == 0 { 1.0 } else { -1.0 };
    let tc = t - k * cycle;
    let roll = 0.15 * doublet(tc, 0.2, 0.35);
    let pitch = 0.15 * doublet(tc, 1.1, 0.35);
    let yaw = 0.3 * doublet(tc, 2.0, 0.5);
    let collective = 0.15 * doublet(tc, 3.1, 0.3);
    (
        Vector3::new(roll, pitch, yaw) * (sign * scale),
        1.0 + collective * sign * scale,
    )
}

/// The stabilising loop: motor commands for `state` at time `t`.
fn control(dynamics: &Dynamics, state: &State, t: f64, scale: f64) -> Vector4<f64> {
    let vehicle = &dynamics.vehicle;
    let mp = vehicle.mass_properties(state.cart_angle);
    let (setpoint, collective) = excitation(t, scale);
    // The attitude error as a rotation vector in the body frame (the Euler
    // differences for small angles), so that the loop also recovers from a
    // large upset.
    let desired = Quaternion::from_euler_zyx(setpoint.x, setpoint.y, setpoint.z);
    let q = desired.conjugate().multiply(&state.attitude);
    let error = q.vector() * (if q.w < 0.0 { 2.0 } else { -2.0 });
    let kp = Vector3::new(60.0, 60.0, 16.0);
    let kd = Vector3::new(14.0, 14.0, 8.0);
    let alpha = kp.component_mul(&error) - kd.component_mul(&state.omega);
    let torque = mp.inertia * alpha + state.omega.cross(&(mp.inertia * state.omega));
    let up = state.attitude.rotate(&Vector3::z()).z;
    let tilt = up.max(0.5);
    let accel_z = (GRAVITY - 4.0 * state.position.z - 4.0 * state.velocity.z)
        .clamp(0.7 * GRAVITY, 1.3 * GRAVITY);
    let force = mp.mass * accel_z / tilt * collective;
    let wrench = Vector4::new(force, torque.x, torque.y, torque.z);
    let thrusts = vehicle
        .effectiveness(state.cart_angle)
        .lu()
        .solve(&wrench)
        .unwrap_or_else(Vector4::zeros);
    let rotors = vehicle.rotors();
    Vector4::from_fn(|i, _| rotors[i].speed_for_thrust(thrusts[i]).clamp(0.0, 1.0))
}

/// One IMU sample with what the filter needs.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    pub t: f64,
    pub gyro: Vector3<f64>,
    pub accel_z: f64,
    /// The command held over the interval that ended at `t`.
    pub u_in: Vector4<f64>,
    pub cart_angle: f64,
    pub cart_rate: f64,
    pub cart_acceleration: f64,
    /// True body rates.
    pub omega: Vector3<f64>,
}

/// The simulator as a stream of samples.
pub struct Simulator {
    plant: Plant,
    imu: Imu,
    rng: ChaCha8Rng,
    held: Vector4<f64>,
    spec: FlightSpec,
    k: u64,
}

impl Simulator {
    /// Starts `vehicle` at hover, with `substeps` physics steps per tick.
    pub fn new(vehicle: &Vehicle, spec: &FlightSpec, substeps: usize) -> Self {
        let plant = Plant::hover(vehicle, spec.cart).with_substeps(substeps);
        Self {
            imu: Imu::new(spec.imu).unwrap(),
            rng: ChaCha8Rng::seed_from_u64(spec.seed),
            held: plant.state.motor,
            plant,
            spec: *spec,
            k: 0,
        }
    }

    /// Samples the IMU at the current tick, then flies to the next one.
    pub fn next_sample(&mut self) -> Sample {
        let t = self.k as f64 * DT;
        self.k += 1;
        let spec = &self.spec;
        let plant = &mut self.plant;
        plant.state.time = t;
        plant.state.cart_angle = spec.cart.angle(t);
        let frame = plant.dynamics().frame(&spec.cart.at(t));
        let s = self
            .imu
            .sample(plant.dynamics(), &plant.state, &frame, &mut self.rng);
        let sample = Sample {
            t,
            gyro: s.gyro,
            accel_z: s.accel.z,
            u_in: self.held,
            cart_angle: plant.state.cart_angle,
            cart_rate: spec.cart.rate(t),
            cart_acceleration: spec.cart.acceleration(t),
            omega: plant.state.omega,
        };
        let mut u = control(plant.dynamics(), &plant.state, t, spec.excitation);
        if t < spec.violent_start {
            u[0] = 0.0;
            u[1] = 0.0;
        }
        plant.hold(&u);
        self.held = u;
        sample
    }
}

/// Flies `vehicle` as `spec` says.
pub fn fly(vehicle: &Vehicle, spec: &FlightSpec) -> Flight {
    let mut sim = Simulator::new(vehicle, spec, SUBSTEPS);
    let n = ticks(spec.duration) + 1;
    let mut flight = Flight::default();
    let violent = spec.violent_start > 0.0;
    for _ in 0..n {
        let s = sim.next_sample();
        flight.t.push(s.t);
        flight.gyro.push(s.gyro.into());
        flight.accel_z.push(s.accel_z);
        flight.u_in.push(s.u_in.into());
        if violent && flight.u_in.len() == 1 {
            flight.u_in[0][0] = 0.0;
            flight.u_in[0][1] = 0.0;
        }
        flight.cart_angle.push(s.cart_angle);
        flight.cart_rate.push(s.cart_rate);
        flight.cart_acceleration.push(s.cart_acceleration);
        flight.omega.push(s.omega.into());
    }
    flight
}

/// The default filter configuration with the IMU position of the simulated IMU.
pub fn config() -> EkfConfig {
    EkfConfig {
        imu_position: ImuConfig::default().position,
        ..EkfConfig::default()
    }
}

/// Runs the filter over `flight`.
pub fn run(
    flight: &Flight,
    vehicle: &Vehicle,
    config: &EkfConfig,
    initial: &Parameters,
) -> Identification {
    identify(
        &flight.recording(config.cart_aware),
        vehicle,
        config,
        Some(initial),
    )
    .unwrap()
}

/// Guesses off by the factors `factors` (multiplying the positive
/// parameters), offsets shifted by `offset_shift` m.
pub fn guesses(truth: &Parameters, factors: [f64; 5], offset_shift: [f64; 2]) -> Parameters {
    Parameters {
        max_thrust_over_mass: truth.max_thrust_over_mass * factors[0],
        max_thrust_over_ixx: truth.max_thrust_over_ixx * factors[1],
        max_thrust_over_iyy: truth.max_thrust_over_iyy * factors[2],
        max_torque_over_izz: truth.max_torque_over_izz * factors[3],
        cog_offset_x: truth.cog_offset_x + offset_shift[0],
        cog_offset_y: truth.cog_offset_y + offset_shift[1],
        motor_time_constant: truth.motor_time_constant * factors[4],
        max_thrust_over_izz: truth.max_thrust_over_izz,
    }
}

/// The tolerances of the issue: relative for the positive parameters,
/// absolute (m) for the offsets.
pub fn tolerance(name: &str) -> (f64, bool) {
    match name {
        "max_thrust_over_mass" | "max_thrust_over_ixx" | "max_thrust_over_iyy" => (0.03, true),
        "max_torque_over_izz" | "motor_time_constant" => (0.10, true),
        "cog_offset_x" | "cog_offset_y" => (0.005, false),
        _ => (0.03, true),
    }
}

/// The error of `value` against `truth` in the tolerance's measure.
pub fn error(name: &str, value: f64, truth: f64) -> f64 {
    let (_, relative) = tolerance(name);
    if relative {
        (value / truth - 1.0).abs()
    } else {
        (value - truth).abs()
    }
}

/// Time after which each parameter stays within its tolerance (`None` if it
/// is outside at the end).
pub fn convergence_times(id: &Identification, t: &[f64], truth: &Parameters) -> Vec<Option<f64>> {
    let p = id.names.len();
    (0..p)
        .map(|j| {
            let name = id.names[j];
            let target = truth.get(name).unwrap();
            let (tol, _) = tolerance(name);
            let mut since = None;
            for (k, tk) in t.iter().enumerate() {
                let ok = error(name, id.parameters_at(k)[j], target) <= tol;
                match (ok, since) {
                    (true, None) => since = Some(*tk),
                    (false, _) => since = None,
                    _ => {}
                }
            }
            since
        })
        .collect()
}

/// A quad X like the Prometheus without a cart, every rotor tilted by `tilt`
/// rad about its arm in the same sense (the horizontal forces of opposite
/// rotors cancel), so that thrust makes a yaw torque proportional to the
/// collective, distinct from the reaction torques `∝ Σ d f`. (Tilts that
/// alternate with the spin direction make both `∝ Σ d f`, and only
/// `β_ψ + β_z |p| sin(tilt)` would be identifiable.)
pub fn tilted_vehicle(tilt: f64) -> Vehicle {
    let arm = 0.177;
    let rotor = |x: f64, y: f64, direction: f64, sign: f64| {
        let radial = Vector3::new(x, y, 0.0).normalize();
        let tangential = Vector3::z().cross(&radial);
        let axis =
            (Vector3::z() * math::cos(tilt) + tangential * (sign * math::sin(tilt))).normalize();
        Rotor {
            position: Vector3::new(x, y, 0.0),
            axis,
            direction,
            max_thrust: 9.0,
            max_torque: 0.14,
            time_constant: 0.04,
        }
    };
    Vehicle::new(
        Body {
            mass: 1.5,
            inertia: Matrix3::from_diagonal(&Vector3::new(0.022, 0.025, 0.04)),
            centre_of_mass: Vector3::new(0.0, 0.0, -0.02),
        },
        [
            rotor(arm, arm, 1.0, 1.0),
            rotor(arm, -arm, -1.0, 1.0),
            rotor(-arm, -arm, 1.0, 1.0),
            rotor(-arm, arm, -1.0, 1.0),
        ],
        None,
    )
    .unwrap()
}
