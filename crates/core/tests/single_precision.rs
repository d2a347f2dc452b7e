//! The model in `f32`, as a flight controller runs it: each test compares an
//! `f32` computation with its `f64` twin (or with an identity) against a bound
//! that counts the roundings involved, in units of `f32::EPSILON` (`EPS`,
//! `1.19e-7`; one rounding is off by at most `EPS / 2` relative). The bounds
//! are worst cases, up to orders above what rounding does on average, and
//! still far below what a wrong formula or a dropped term would give.

use core::f32::consts::{FRAC_PI_2, PI};

use nalgebra::{Matrix3, Vector3, Vector4};
use quadcart_core::cart::CartProfile;
use quadcart_core::dynamics::{Dynamics, Input, State};
use quadcart_core::flatness::{FlatOutput, flat_attitude};
use quadcart_core::polynomial::falling;
use quadcart_core::reference::Reference;
use quadcart_core::vehicle::{Body, Rotor};
use quadcart_core::{CoreError, GRAVITY, Quaternion, Real, Vehicle, integrate};

use crate::common::prometheus;

const EPS: f32 = f32::EPSILON;

/// Cart angles spread over a turn (exact `f32` values, so that both widths
/// see the same angle).
const CART_ANGLES: [f32; 6] = [0.0, 0.7, FRAC_PI_2, 2.5, PI, 4.0];

/// A deterministic spread of numbers in `[-1, 1]` (no RNG dependency).
fn spread(k: usize) -> f32 {
    let k = u16::try_from(k % 997).unwrap();
    (f32::from(k) * 0.618_034).fract() * 2.0 - 1.0
}

/// A unit quaternion in `f32` from four spread numbers.
fn unit(k: usize) -> Quaternion<f32> {
    Quaternion::new(
        spread(4 * k) + 1.5,
        spread(4 * k + 1),
        spread(4 * k + 2),
        spread(4 * k + 3),
    )
    .normalize()
    .unwrap()
}

#[test]
fn the_f32_hover_command_holds_the_vehicle_still() {
    let d64 = Dynamics::new(prometheus());
    let d32 = d64.cast::<f32>();
    let (steps, dt) = (500, 1e-3_f32);
    let t = 0.5_f32;
    for angle in CART_ANGLES {
        // The command itself: an LU solve of the 4×4 effectiveness and a square
        // root, a few dozen roundings of O(1) numbers; 64 EPS bounds its error.
        let command = d32.hover_command(angle).unwrap();
        let command_f64 = d64.hover_command(f64::from(angle)).unwrap();
        let du = (command.map(f64::from) - command_f64).amax();
        assert!(
            du <= f64::from(64.0 * EPS),
            "γ = {angle}: command off by {du:e}"
        );

        // Flying it: a thrust off by δ = 128 EPS (the command's error, doubled by
        // u²) accelerates by g δ and drifts ½ g δ t² in t; the torque it leaves,
        // at most δ · 9 N · 0.18 m, over I = 0.021 kg·m² gives α, a rate α t
        // and a tilt α t²/2 that adds g α t⁴/24: 5e-5 m and 6e-4 rad/s at
        // t = 0.5 s. A wrong torque balance (the cart's shift of the centre of
        // mass ignored, 0.68 N·m) spins the vehicle at 30 rad/s² and fails both
        // by orders, a collective 1 % off drifts 1.2 cm.
        let mut state = State::hover(&d32, angle).unwrap();
        let input = Input::new(state.motor, CartProfile::Fixed { angle });
        for _ in 0..steps {
            integrate::step(&d32, &mut state, &input, dt).unwrap();
        }
        assert!(
            (state.time - t).abs() <= 1e3 * EPS,
            "γ = {angle}: t = {}",
            state.time
        );
        let delta = 128.0 * EPS;
        let alpha = delta * 9.0 * 0.18 / 0.021;
        let drift = 0.5 * 9.81 * delta * t * t + 9.81 * alpha * t.powi(4) / 24.0;
        assert!(
            state.position.norm() <= drift,
            "γ = {angle}: drifted {:e} m",
            state.position.norm()
        );
        assert!(
            state.omega.norm() <= alpha * t,
            "γ = {angle}: spins {:e} rad/s",
            state.omega.norm()
        );
        // Unit after every step's renormalisation: 4 EPS.
        assert!((state.attitude.norm() - 1.0).abs() <= 4.0 * EPS);
    }
}

#[test]
fn f32_free_fall_matches_the_closed_form() {
    // Motors off, no rates: v = -g t exactly in the model; RK4 is exact for a
    // constant acceleration, so the only error is rounding in the 1000 time
    // and velocity sums, each within EPS/2 of |v| ≤ 9.81 m/s: 1000 EPS |v|.
    let d32 = Dynamics::new(prometheus().cast::<f32>());
    let mut state = State::at_rest(Vector4::zeros(), 0.0_f32);
    let input = Input::held(Vector4::zeros());
    for _ in 0..1000 {
        integrate::step(&d32, &mut state, &input, 1e-3).unwrap();
    }
    let v = -9.81 * state.time;
    assert!(
        (state.velocity.z - v).abs() <= 1e3 * EPS * v.abs(),
        "{} vs {v}",
        state.velocity.z
    );
    let z = 0.5 * v * state.time;
    assert!((state.position.z - z).abs() <= 1e3 * EPS * z.abs());
}

#[test]
fn f32_unit_quaternions_stay_unit_through_many_products() {
    // Each Hamilton product rounds every component of a sum of four products:
    // relative error at most 4 EPS of |p| |q| per component, so |p ⊗ q| is
    // within 4 EPS of |p| |q|, and n products (norms near 1) within 4 n EPS
    // of 1. A sign error in one term of the product breaks |p ⊗ q| = |p| |q|
    // by O(1).
    let n = 1000;
    let mut q = Quaternion::<f32>::identity();
    let mut q64 = Quaternion::<f64>::identity();
    for k in 0..n {
        let p = unit(k);
        q = q * p;
        q64 = q64 * p.cast::<f64>();
    }
    let bound = 4.0 * EPS * f32::from(u16::try_from(n).unwrap());
    assert!((q.norm() - 1.0).abs() <= bound, "|q| = {}", q.norm());
    // The same 1000 rotations composed in f64: f32 stays within the same 4 n
    // EPS per component (q is not re-normalised, so this includes the norm).
    let diff = (q.cast::<f64>().to_vector() - q64.to_vector()).amax();
    assert!(diff <= f64::from(bound), "f32 vs f64 composition: {diff:e}");
}

#[test]
fn f32_rotations_invert_and_their_matrices_are_orthonormal() {
    for k in 0..200 {
        let q = unit(k);
        let v = Vector3::new(spread(3 * k), spread(3 * k + 1), spread(3 * k + 2)) * 10.0;
        // rotate: t = 2 u × v, v + w t + u × t, with |u|, |w| ≤ 1: each
        // component a handful of roundings of terms up to 2 |v|; 8 EPS |v| per
        // rotation, twice for the round trip, 16 EPS.
        let back = q.inverse_rotate(&q.rotate(&v));
        assert!(
            (back - v).norm() <= 16.0 * EPS * v.norm(),
            "k {k}: {:e}",
            (back - v).norm()
        );
        // The matrix agrees with the sandwich product to the same 8 EPS each.
        // RᵀR is |q|⁴ 1 exactly for the rounded q, and q is unit to 5 EPS (a
        // square root, a division and a product per component), which |q|⁴
        // doubles; the entries of R are within 4 EPS and each entry of RᵀR
        // sums three products of them: 10 + 12 + 2 EPS, 32 EPS with margin.
        let r = q.rotation_matrix();
        assert!((r * v - q.rotate(&v)).norm() <= 16.0 * EPS * v.norm());
        let orthonormal = (r.transpose() * r - Matrix3::identity()).amax();
        assert!(orthonormal <= 32.0 * EPS, "k {k}: {orthonormal:e}");
        // The rotation vector round trip: q₂ is within 3 u per component of
        // each map (u = EPS/2), the product q* ⊗ q₂ adds 4 u, so its vector
        // part is within 10 u of zero per component and the angle, twice its
        // length, within 2 √3 · 10 u ≈ 17 EPS: 24 EPS.
        let theta = q.to_rotation_vector();
        let q2 = Quaternion::from_rotation_vector(&theta);
        assert!(
            q.angle_to(&q2) <= 24.0 * EPS,
            "k {k}: {:e}",
            q.angle_to(&q2)
        );
    }
}

#[test]
fn f32_norms_rescale_by_powers_of_two_without_overflow_or_underflow() {
    // |q|² of 1e30 components is 2e60, beyond f32::MAX (3.4e38); of 1e-30 it is
    // 2e-60, below the smallest subnormal: both rescale exactly by a power of
    // two (Real::pow2 and Real::exponent from the f32 bits), so |q| and q/|q|
    // are as accurate as for O(1) components: within 2 EPS. So is q/|q| of a
    // subnormal q (1e-40), whose norm is itself subnormal and so not checked.
    let h = core::f32::consts::FRAC_1_SQRT_2;
    for scale in [1e30_f32, 1e-30, 1e-40, f32::MAX / 4.0] {
        let q = Quaternion::new(scale, scale, 0.0, 0.0);
        let n = q.normalize().unwrap();
        assert!(
            (n.w - h).abs() <= 2.0 * EPS && (n.x - h).abs() <= 2.0 * EPS,
            "{scale}: {n:?}"
        );
        if scale < f32::MIN_POSITIVE {
            continue;
        }
        let norm = q.norm();
        assert!(
            (f64::from(norm) / (f64::from(scale) * 2.0_f64.sqrt()) - 1.0).abs()
                <= f64::from(2.0 * EPS),
            "{scale}: |q| = {norm:e}"
        );
    }
    // A product whose direct formula overflows: 1e30 · 1e-30 in every term.
    let p = Quaternion::new(1e30_f32, 1e30, 0.0, 0.0);
    let q = Quaternion::new(1e-30_f32, 0.0, -1e-30, 0.0);
    let pq = p.multiply(&q);
    let expected = Quaternion::new(1.0_f32, 1.0, -1.0, -1.0);
    // 1e30 and 1e-30 are not exact in f32: each factor within EPS/2, the
    // product within 2 EPS.
    assert!((pq - expected).to_vector().amax() <= 2.0 * EPS, "{pq:?}");
    assert!(p.multiply(&p.conjugate()).w.is_infinite());
    // The exponents those rescalings use, at the ends of f32's range.
    let tiny = f32::from_bits(1);
    assert_eq!(tiny.exponent(), -149);
    assert_eq!(f32::MIN_POSITIVE.exponent(), -126);
    assert_eq!(1.5_f32.exponent(), 0);
    assert_eq!(f32::MAX.exponent(), 127);
    assert_eq!(f32::pow2(-126), f32::MIN_POSITIVE);
    assert_eq!(f32::pow2(127), 2.0_f32.powi(127));
    assert_eq!(f64::pow2(-1022), f64::MIN_POSITIVE);
    assert_eq!(f64::from_bits(1).exponent(), -1074);
}

#[test]
fn f32_mass_properties_agree_with_f64() {
    // The cast rounds every input once (EPS/2); the combined mass, centre of
    // mass and inertia then take a sine and a cosine (within an ulp) and a
    // few products and sums: at most about a dozen roundings, each relative
    // to the size of the quantity's largest term. 16 EPS of that size bounds
    // the difference; the cart's contribution alone (0.2 kg at 0.35 m) is
    // 1e5 times larger, so a term lost or doubled fails.
    let v64 = prometheus();
    let v32 = v64.cast::<f32>();
    let bound = f64::from(16.0 * EPS);
    for k in 0..64 {
        let angle = f32::from(u8::try_from(k).unwrap()) * (2.0 * PI / 64.0);
        let m32 = v32.mass_properties(angle);
        let m64 = v64.mass_properties(f64::from(angle));
        let rel = |a: f64, b: f64, size: f64| (a - b).abs() / size;
        assert!(rel(f64::from(m32.mass), m64.mass, m64.mass) <= bound);
        // The centre of mass moves on a circle of radius r m_c / M = 0.042 m.
        let com_size = 0.35 * 0.2 / m64.mass;
        let com = (m32.centre_of_mass.map(f64::from) - m64.centre_of_mass).amax();
        assert!(
            com / com_size <= bound,
            "γ = {angle}: centre of mass off by {com:e} m"
        );
        let inertia_size = m64.inertia.amax();
        let inertia = (m32.inertia.map(f64::from) - m64.inertia).amax();
        assert!(
            inertia / inertia_size <= bound,
            "γ = {angle}: inertia off by {:e} of its size",
            inertia / inertia_size
        );
        // The effectiveness matrix, its inverse's input: entries are sums of
        // arm × axis products, 8 EPS of the largest entry (1).
        let b =
            (v32.effectiveness(angle).map(f64::from) - v64.effectiveness(f64::from(angle))).amax();
        assert!(
            b <= f64::from(8.0 * EPS),
            "γ = {angle}: effectiveness off by {b:e}"
        );
    }
}

#[test]
fn an_f32_vehicle_validates_in_f32_and_reports_f64_values() {
    let v64 = prometheus();
    let v32 = v64.cast::<f32>();
    // Casting to f64 is exact, so f64 → f64 and f32 → f64 → f32 are identities.
    assert_eq!(v64.cast::<f64>(), v64);
    assert_eq!(v32.cast::<f64>().cast::<f32>(), v32);
    let rotors: [Rotor<f32>; 4] = v64.rotors().map(|r| r.cast());
    let built = Vehicle::new(*v32.body(), rotors, v32.cart().copied()).unwrap();
    // Built in f32 or rounded from f64, the same vehicle to the rounding of
    // the rotor matrices (one product: EPS/2 of 1.6 N·m), and exact elsewhere.
    assert_eq!(built.body(), v32.body());
    let (a, b) = built.rotor_wrench_matrices();
    let (a32, b32) = v32.rotor_wrench_matrices();
    assert!((a - a32).amax() <= EPS * 9.0 && (b - b32).amax() <= EPS * 2.0);
    // Errors keep their f64 fields: -1.5 kg is exact in both.
    let bad = Body {
        mass: -1.5_f32,
        ..*v32.body()
    };
    assert!(matches!(
        Vehicle::new(bad, rotors, None),
        Err(CoreError::NonPositive { value, .. }) if value == -1.5
    ));
    // A mass representable in f64 but beyond f32 is infinite once cast.
    let huge = Body {
        mass: 1e39_f64,
        ..*v64.body()
    }
    .cast::<f32>();
    assert!(matches!(
        Vehicle::new(huge, rotors, None),
        Err(CoreError::NonFinite { .. })
    ));
}

#[test]
fn f32_flat_attitude_agrees_with_f64() {
    // A banked, accelerating turn. The map normalises f = p̈ + g e₃ and takes
    // cross products of unit vectors: attitude within 8 EPS rad. Body rates
    // and angular acceleration divide jerk and snap by |f| ≈ 11 m/s² and add
    // products of rates: relative 32 EPS of their size.
    let flat64 = FlatOutput {
        acceleration: Vector3::new(3.0, -1.5, 2.0),
        jerk: Vector3::new(0.5, 2.0, -1.0),
        snap: Vector3::new(-3.0, 1.0, 4.0),
        yaw: 0.8,
        yaw_rate: 0.4,
        yaw_acceleration: -0.3,
        ..FlatOutput::default()
    };
    let flat32 = flat64.cast::<f32>();
    // Both widths from the same (f32-rounded) inputs.
    let g32: f32 = GRAVITY.cast();
    let a64 = flat_attitude(f64::from(g32), &flat32.cast::<f64>()).unwrap();
    let a32 = flat_attitude(g32, &flat32).unwrap();
    let angle = a32.attitude.cast::<f64>().angle_to(&a64.attitude);
    assert!(
        angle <= f64::from(8.0 * EPS),
        "attitude off by {angle:e} rad"
    );
    let bound = |size: f64| f64::from(32.0 * EPS) * size;
    let omega = (a32.omega.map(f64::from) - a64.omega).norm();
    assert!(omega <= bound(a64.omega.norm()), "rates off by {omega:e}");
    let omega_dot = (a32.omega_dot.map(f64::from) - a64.omega_dot).norm();
    assert!(
        omega_dot <= bound(a64.omega_dot.norm()),
        "angular acceleration off by {omega_dot:e}"
    );
    let thrust = (f64::from(a32.specific_thrust) - a64.specific_thrust).abs();
    assert!(thrust <= bound(a64.specific_thrust));
}

/// Position coefficients of a degree-7 segment with digits beyond `f32`'s.
fn segment(k: usize) -> [[f64; 8]; 3] {
    core::array::from_fn(|axis| {
        core::array::from_fn(|j| {
            let x = f64::from(u8::try_from(7 * k + 3 * axis + j).unwrap());
            (x * 0.37).sin() / f64::from(u8::try_from(j + 1).unwrap())
        })
    })
}

#[test]
fn an_f32_reference_evaluates_within_horner_error_of_the_f64_one() {
    // Durations with dyadic values, so that the start times and the sample
    // times are exact in both widths and the local time s is the same.
    let durations = [1.0, 1.5, 0.75, 2.0];
    let mut r64 = Reference::<4, f64, 8>::new(7, Some(3)).unwrap();
    for (k, d) in durations.iter().enumerate() {
        let p = segment(k);
        let yaw = [0.1 * f64::from(u8::try_from(k).unwrap()), 0.3, -0.05, 0.01];
        r64.push(*d, [&p[0], &p[1], &p[2]], &yaw).unwrap();
    }
    assert_eq!(r64.cast::<f64>().unwrap(), r64, "the f64 cast is exact");
    let r32 = r64.cast::<f32>().unwrap();
    assert_eq!(r32.start_times(), &[0.0, 1.0, 2.5, 3.25]);
    for i in 0..=84 {
        let t = f32::from(u8::try_from(i).unwrap()) / 16.0;
        let f32_flat = r32.evaluate(t).unwrap();
        let f64_flat = r64.evaluate(f64::from(t)).unwrap();
        let (segment_index, s) = r64.locate(f64::from(t)).unwrap();
        let p = segment(segment_index);
        // Horner's bound (Higham, Accuracy and Stability, 5.1), for repeated
        // synthetic division: c_j reaches the r-th derivative along C(j, r)
        // paths of j − r multiply-adds and r additions, so with the cast of c_j
        // and the final factorial at most 2n + 2 roundings of u = EPS/2 each:
        // |error| ≤ (2n + 2) u Σ_j falling(j, r) |c_j| |s|^(j−r), 8 EPS for
        // n = 7; 9 EPS covers the f64 side's own rounding.
        let horner = |c: &[f64; 8], r: usize| {
            (r..8)
                .map(|j| falling::<f64>(j, r) * c[j].abs() * s.powi(i32::try_from(j - r).unwrap()))
                .sum::<f64>()
                * f64::from(9.0 * EPS)
        };
        let got = [
            f32_flat.position,
            f32_flat.velocity,
            f32_flat.acceleration,
            f32_flat.jerk,
            f32_flat.snap,
        ];
        let want = [
            f64_flat.position,
            f64_flat.velocity,
            f64_flat.acceleration,
            f64_flat.jerk,
            f64_flat.snap,
        ];
        for r in 0..5 {
            for axis in 0..3 {
                let err = (f64::from(got[r][axis]) - want[r][axis]).abs();
                let bound = horner(&p[axis], r);
                assert!(
                    err <= bound,
                    "t {t}, derivative {r}, axis {axis}: {err:e} > {bound:e}"
                );
            }
        }
        let yaw_err = (f64::from(f32_flat.yaw) - f64_flat.yaw).abs();
        assert!(
            yaw_err <= f64::from(8.0 * EPS) * (0.3 + 0.3 * s + 0.05 * s * s + 0.01 * s.powi(3))
        );
    }
}
