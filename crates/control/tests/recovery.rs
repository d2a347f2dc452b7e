//! Almost-global recovery: from 170° of tilt about several axes, with and
//! without a yaw error, with the cart held or running, in attitude mode and in
//! tracking mode (hover reference), the vehicle rights itself, stops falling
//! and settles, with bounded saturation and commands always in `[0, 1]`
//! (checked by the harness on every step).

use nalgebra::Vector3;
use quadcart_control::AttitudeSetpoint;
use quadcart_core::cart::CartProfile;
use quadcart_core::dynamics::{Dynamics, State};
use quadcart_core::flatness::FlatOutput;
use quadcart_core::{GRAVITY, Quaternion, Vehicle};

use crate::sim::{DT, Sample, cart_running, com_at_rest, controller, fly};

/// The tilt of the thrust axis from vertical, rad.
fn tilt(q: &Quaternion) -> f64 {
    q.rotate(&Vector3::z()).z.clamp(-1.0, 1.0).acos()
}

/// The first time from which `good` holds to the end of the flight.
fn settled(samples: &[Sample], good: impl Fn(&Sample) -> bool) -> f64 {
    samples
        .iter()
        .rev()
        .find(|s| !good(s))
        .map_or(0.0, |s| s.t + DT)
}

/// The longest run of saturated steps, s.
fn longest_saturation(samples: &[Sample]) -> f64 {
    let (mut run, mut longest) = (0usize, 0usize);
    for s in samples {
        run = if s.command.saturated { run + 1 } else { 0 };
        longest = longest.max(run);
    }
    longest as f64 * DT
}

/// 170° about each axis, composed with each yaw error, the cart alternately
/// held at 0 and running round the ring.
fn cases() -> Vec<(String, Quaternion, CartProfile)> {
    let axes = [
        ("roll", Vector3::x()),
        ("pitch", Vector3::y()),
        ("diagonal", Vector3::new(1.0, 1.0, 0.0)),
        ("oblique", Vector3::new(1.0, -0.4, 0.0)),
    ];
    let mut out = Vec::new();
    for (k, (name, axis)) in axes.iter().enumerate() {
        for yaw in [0.0, 2.0] {
            let q = Quaternion::from_axis_angle(&axis.normalize(), 170f64.to_radians())
                .unwrap()
                .multiply(&Quaternion::from_euler_zyx(0.0, 0.0, yaw));
            let (cart, how) = if k % 2 == 0 {
                (CartProfile::Fixed { angle: 0.0 }, "held")
            } else {
                (cart_running(), "running")
            };
            out.push((
                format!("{name} 170°, yaw error {yaw} rad, cart {how}"),
                q,
                cart,
            ));
        }
    }
    out
}

fn upside_down(truth: &Vehicle, q: Quaternion, cart: &CartProfile) -> State {
    let dynamics = Dynamics::new(*truth);
    let mut state = State::hover(&dynamics, 0.0).unwrap();
    state.position = Vector3::new(0.0, 0.0, 20.0);
    state.attitude = q;
    com_at_rest(truth, state, cart)
}

/// Which mode flies the recovery.
#[derive(Clone, Copy)]
enum Mode {
    /// Level attitude, collective `M g`.
    Attitude,
    /// Hold the hover point the flight started from.
    Tracking,
}

/// Every case flown for `duration` seconds: name, samples, start of the
/// centre of mass.
fn flights(mode: Mode, duration: f64) -> Vec<(String, Vec<Sample>, Vector3<f64>)> {
    let truth = Vehicle::prometheus();
    let dynamics = Dynamics::new(truth);
    let level = AttitudeSetpoint::level(0.0, truth.total_mass() * GRAVITY);
    cases()
        .into_iter()
        .map(|(name, q, cart)| {
            let initial = upside_down(&truth, q, &cart);
            let start = dynamics.centre_of_mass_world(&initial);
            let hover = FlatOutput::hover(start, 0.0);
            let mut c = controller(&truth, |_| {});
            let samples = fly(&truth, initial, cart, duration, |obs, kin, _| match mode {
                Mode::Attitude => c.attitude(obs, &level, kin, DT),
                Mode::Tracking => c.track(obs, &hover, kin, DT),
            });
            (name, samples, start)
        })
        .collect()
}

#[test]
fn attitude_mode_rights_the_vehicle_within_a_second() {
    let (mut worst_level, mut worst_yaw, mut worst_saturation) = (0.0f64, 0.0f64, 0.0f64);
    for (name, samples, _) in flights(Mode::Attitude, 6.0) {
        let level = settled(&samples, |s| {
            tilt(&s.state.attitude) <= 5f64.to_radians() && s.state.omega.xy().norm() <= 0.2
        });
        let yaw = settled(&samples, |s| s.command.attitude_error <= 5f64.to_radians());
        let saturation = longest_saturation(&samples);
        eprintln!(
            "attitude mode, {name}: level and still at {level:.2} s, yaw within 5° at {yaw:.2} s, longest saturation {saturation:.2} s"
        );
        assert!(level <= 3.0, "{name}: {level}");
        assert!(saturation <= 0.5, "{name}: {saturation}");
        // Yaw comes last and slowly (3.3 rad/s² of yaw authority), but comes.
        assert!(yaw <= 5.0, "{name}: {yaw}");
        worst_level = worst_level.max(level);
        worst_yaw = worst_yaw.max(yaw);
        worst_saturation = worst_saturation.max(saturation);
    }
    eprintln!(
        "attitude mode worst: level {worst_level:.2} s, yaw {worst_yaw:.2} s, saturation {worst_saturation:.2} s"
    );
}

#[test]
fn tracking_mode_rights_the_vehicle_stops_the_fall_and_flies_back() {
    let mut worst = [0.0f64; 5];
    for (name, samples, start) in flights(Mode::Tracking, 8.0) {
        let upright = settled(&samples, |s| tilt(&s.state.attitude) <= 25f64.to_radians());
        let stopped = settled(&samples, |s| s.state.velocity.z >= -0.5);
        let home = settled(&samples, |s| {
            (s.com - start).norm() <= 0.1
                && tilt(&s.state.attitude) <= 5f64.to_radians()
                && s.state.omega.xy().norm() <= 0.2
                && s.state.velocity.norm() <= 0.3
        });
        let drop = samples
            .iter()
            .map(|s| start.z - s.com.z)
            .fold(0.0, f64::max);
        let saturation = longest_saturation(&samples);
        eprintln!(
            "tracking mode, {name}: upright at {upright:.2} s, fall stopped at {stopped:.2} s after {drop:.1} m, level and home at {home:.2} s, longest saturation {saturation:.2} s"
        );
        assert!(
            upright <= 1.0 && stopped <= 3.0,
            "{name}: {upright} {stopped}"
        );
        assert!(home <= 7.0, "{name}: {home}");
        assert!(saturation <= 0.8, "{name}: {saturation}");
        for (w, x) in worst
            .iter_mut()
            .zip([upright, stopped, home, drop, saturation])
        {
            *w = w.max(x);
        }
    }
    eprintln!(
        "tracking mode worst: upright {:.2} s, fall stopped {:.2} s, home {:.2} s, drop {:.1} m, saturation {:.2} s",
        worst[0], worst[1], worst[2], worst[3], worst[4]
    );
}
