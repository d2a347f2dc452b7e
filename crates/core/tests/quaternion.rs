//! Tests of `quadcart_core::quaternion`: the algebra of thesis (2.1)-(2.19) with the
//! project convention (Hamilton, scalar first, `q` body to world), checked against
//! nalgebra, finite differences, RK4 and the printed equations where they hold.

use core::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Matrix3, Matrix4, Rotation3, UnitQuaternion, Vector3, Vector4};
use proptest::prelude::*;
use quadcart_core::{CoreError, Quaternion, math::wrap_angle, quaternion::skew};

// ---------------------------------------------------------------- strategies --

/// A unit quaternion, uniform enough over the sphere (both signs of `w`).
fn unit_quaternion() -> impl Strategy<Value = Quaternion> {
    nonzero_quaternion().prop_filter_map("not normalisable", |q| q.normalize().ok())
}

/// Any quaternion with components in `[-2, 2]`, zero allowed.
fn any_quaternion() -> impl Strategy<Value = Quaternion> {
    (-2.0..2.0f64, -2.0..2.0f64, -2.0..2.0f64, -2.0..2.0f64)
        .prop_map(|(w, x, y, z)| Quaternion::new(w, x, y, z))
}

/// A quaternion with components in `[-2, 2]` and norm at least 0.1.
fn nonzero_quaternion() -> impl Strategy<Value = Quaternion> {
    any_quaternion().prop_filter("norm too small", |q| q.norm() >= 0.1)
}

/// A vector with components in `[-bound, bound]`.
fn vector3(bound: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-bound..bound, -bound..bound, -bound..bound).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

/// A unit vector.
fn unit_vector() -> impl Strategy<Value = Vector3<f64>> {
    vector3(1.0)
        .prop_filter("too short", |v| v.norm() > 0.1)
        .prop_map(|v| v.normalize())
}

/// An angle in `[-π, π)`.
fn angle() -> impl Strategy<Value = f64> {
    -PI..PI
}

// ------------------------------------------------------------------- helpers --

/// The same rotation as nalgebra's unit quaternion.
fn to_nalgebra(q: &Quaternion) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z))
}

/// Distance between two quaternions as rotations: `min(|a - b|, |a + b|)`.
fn rotation_distance(a: &Quaternion, b: &Quaternion) -> f64 {
    (a - b).norm().min((a + b).norm())
}

/// Difference of two angles, wrapped into `(-π, π]`.
fn angle_difference(a: f64, b: f64) -> f64 {
    wrap_angle(a - b)
}

/// `diag(1, m)`, the 4×4 block matrix of (2.13).
fn block_diagonal(m: &Matrix3<f64>) -> Matrix4<f64> {
    let mut out = Matrix4::zeros();
    out[(0, 0)] = 1.0;
    out.fixed_view_mut::<3, 3>(1, 1).copy_from(m);
    out
}

/// The elementary rotations about x, y, z (body to world).
fn rot_x(a: f64) -> Matrix3<f64> {
    Matrix3::new(1.0, 0.0, 0.0, 0.0, a.cos(), -a.sin(), 0.0, a.sin(), a.cos())
}
fn rot_y(a: f64) -> Matrix3<f64> {
    Matrix3::new(a.cos(), 0.0, a.sin(), 0.0, 1.0, 0.0, -a.sin(), 0.0, a.cos())
}
fn rot_z(a: f64) -> Matrix3<f64> {
    Matrix3::new(a.cos(), -a.sin(), 0.0, a.sin(), a.cos(), 0.0, 0.0, 0.0, 1.0)
}

/// The matrix exactly as printed in thesis (2.14).
fn printed_2_14(q: &Quaternion) -> Matrix3<f64> {
    let (q0, q1, q2, q3) = (q.w, q.x, q.y, q.z);
    Matrix3::new(
        q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3,
        2.0 * q1 * q2 + 2.0 * q0 * q3,
        2.0 * q1 * q3 - 2.0 * q0 * q2,
        2.0 * q1 * q2 - 2.0 * q0 * q3,
        q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3,
        2.0 * q2 * q3 + 2.0 * q0 * q1,
        2.0 * q1 * q3 + 2.0 * q0 * q2,
        2.0 * q2 * q3 - 2.0 * q0 * q1,
        q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3,
    )
}

/// Euler angles exactly as printed in thesis (2.19) (valid away from gimbal lock).
fn printed_2_19(q: &Quaternion) -> Vector3<f64> {
    let (q0, q1, q2, q3) = (q.w, q.x, q.y, q.z);
    Vector3::new(
        (2.0 * (q0 * q1 + q2 * q3)).atan2(q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3),
        (2.0 * (q0 * q2 - q3 * q1)).asin(),
        (2.0 * (q0 * q3 + q1 * q2)).atan2(q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3),
    )
}

/// One RK4 step of `q̇ = ½ q ⊗ [0, ω]` with constant body rate.
fn rk4_step(q: &Quaternion, omega: &Vector3<f64>, h: f64) -> Quaternion {
    let f = |q: &Quaternion| q.derivative_from_body_rate(omega);
    let k1 = f(q);
    let k2 = f(&(q + k1 * (0.5 * h)));
    let k3 = f(&(q + k2 * (0.5 * h)));
    let k4 = f(&(q + k3 * h));
    q + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

// ----------------------------------------------------------- product (2.2-4) --

proptest! {
    #[test]
    fn product_matches_nalgebra_hamilton_product(p in any_quaternion(), q in any_quaternion()) {
        let ours = p.multiply(&q);
        let theirs = nalgebra::Quaternion::from(p) * nalgebra::Quaternion::from(q);
        let theirs = Vector4::new(theirs.w, theirs.i, theirs.j, theirs.k);
        prop_assert!((ours.to_vector() - theirs).norm() < 1e-12);
    }

    #[test]
    fn product_equals_left_and_right_matrix_forms(p in any_quaternion(), q in any_quaternion()) {
        let pq = p.multiply(&q).to_vector();
        prop_assert!((p.left_matrix() * q.to_vector() - pq).norm() < 1e-12);
        prop_assert!((q.right_matrix() * p.to_vector() - pq).norm() < 1e-12);
    }

    #[test]
    fn operators_match_named_methods(p in any_quaternion(), q in any_quaternion(), s in -3.0..3.0f64) {
        let pq = p.multiply(&q);
        prop_assert_eq!(p * q, pq);
        prop_assert_eq!(core::ops::Mul::mul(&p, &q), pq);
        prop_assert_eq!(core::ops::Mul::mul(p, &q), pq);
        prop_assert_eq!(core::ops::Mul::mul(&p, q), pq);
        prop_assert_eq!(p + q, p.add(&q));
        prop_assert_eq!(core::ops::Add::add(&p, &q), p.add(&q));
        prop_assert_eq!(p - q, Quaternion::new(p.w - q.w, p.x - q.x, p.y - q.y, p.z - q.z));
        prop_assert_eq!(core::ops::Sub::sub(&p, q), p - q);
        prop_assert_eq!(-p, Quaternion::new(-p.w, -p.x, -p.y, -p.z));
        prop_assert_eq!(-&p, -p);
        prop_assert_eq!(p * s, p.scale(s));
        prop_assert_eq!(s * p, p.scale(s));
        prop_assert!((p.dot(&q) - p.to_vector().dot(&q.to_vector())).abs() < 1e-14);
    }

    #[test]
    fn product_is_associative(p in any_quaternion(), q in any_quaternion(), r in any_quaternion()) {
        prop_assert!(((p * q) * r - p * (q * r)).norm() < 1e-11);
    }

    #[test]
    fn conjugate_of_product_reverses_order(p in any_quaternion(), q in any_quaternion()) {
        prop_assert!(((p * q).conjugate() - q.conjugate() * p.conjugate()).norm() < 1e-12);
    }

    #[test]
    fn norm_is_multiplicative(p in any_quaternion(), q in any_quaternion()) {
        prop_assert!(((p * q).norm() - p.norm() * q.norm()).abs() < 1e-12);
        prop_assert!((p.norm_squared() - p.norm() * p.norm()).abs() < 1e-12);
    }

    #[test]
    fn inverse_is_two_sided_for_any_nonzero_quaternion(q in nonzero_quaternion()) {
        let inv = q.inverse().map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!((q * inv - Quaternion::IDENTITY).norm() < 1e-12);
        prop_assert!((inv * q - Quaternion::IDENTITY).norm() < 1e-12);
        prop_assert!((inv.norm() * q.norm() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn inverse_of_unit_quaternion_is_its_conjugate(q in unit_quaternion()) {
        let inv = q.inverse().map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!((inv - q.conjugate()).norm() < 1e-15);
    }

    #[test]
    fn normalize_gives_unit_norm_in_the_same_direction(q in nonzero_quaternion()) {
        let u = q.normalize().map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!((u.norm() - 1.0).abs() < 1e-15);
        prop_assert!((u.scale(q.norm()) - q).norm() < 1e-14);
    }

    #[test]
    fn vector_conversions_round_trip(q in any_quaternion()) {
        prop_assert_eq!(Quaternion::from_vector(&q.to_vector()), q);
        prop_assert_eq!(q.to_vector(), Vector4::new(q.w, q.x, q.y, q.z));
        prop_assert_eq!(q.scalar(), q.w);
        prop_assert_eq!(q.vector(), Vector3::new(q.x, q.y, q.z));
        prop_assert_eq!(Quaternion::pure(&q.vector()), Quaternion::new(0.0, q.x, q.y, q.z));
        let na: nalgebra::Quaternion<f64> = q.into();
        prop_assert_eq!((na.w, na.i, na.j, na.k), (q.w, q.x, q.y, q.z));
    }

    #[test]
    fn conversion_from_nalgebra_unit_quaternion_keeps_components(q in unit_quaternion()) {
        let back = Quaternion::from(to_nalgebra(&q));
        prop_assert!((back - q).norm() < 1e-15);
    }
}

#[test]
fn body_rate_derivative_of_huge_components_is_the_rescaled_product() {
    // Where the direct formula overflows it falls back on the general product
    // (rescaled, or the IEEE answer): the same bits, NaN and infinities included.
    let bits = |q: Quaternion| q.to_vector().map(f64::to_bits);
    for (q, omega) in [
        (
            Quaternion::new(0.0, 1e300, 1e300, 0.0),
            Vector3::new(1e10, -1e10, 0.0),
        ),
        (
            Quaternion::new(1e300, -1e300, 0.5e300, 0.0),
            Vector3::new(1e7, -2e7, 3e6),
        ),
        (
            Quaternion::new(f64::INFINITY, 1.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
        ),
        (
            Quaternion::new(1.0, f64::NAN, 0.0, 0.0),
            Vector3::new(1.0, 2.0, 3.0),
        ),
    ] {
        let direct = q.derivative_from_body_rate(&omega);
        let product = q.multiply(&Quaternion::pure(&omega)).scale(0.5);
        assert_eq!(bits(direct), bits(product), "{q:?} {omega:?}");
    }
}

#[test]
fn basis_products_follow_hamilton_rules() {
    let one = Quaternion::IDENTITY;
    let i = Quaternion::new(0.0, 1.0, 0.0, 0.0);
    let j = Quaternion::new(0.0, 0.0, 1.0, 0.0);
    let k = Quaternion::new(0.0, 0.0, 0.0, 1.0);
    assert_eq!(i * j, k);
    assert_eq!(j * k, i);
    assert_eq!(k * i, j);
    assert_eq!(j * i, -k);
    assert_eq!(i * i, -one);
    assert_eq!(i * j * k, -one);
}

#[test]
fn default_is_identity() {
    assert_eq!(Quaternion::default(), Quaternion::IDENTITY);
    assert_eq!(Quaternion::IDENTITY, Quaternion::new(1.0, 0.0, 0.0, 0.0));
    assert_eq!(Quaternion::IDENTITY.rotation_matrix(), Matrix3::identity());
}

#[test]
fn inverse_of_zero_quaternion_is_an_error() {
    let zero = Quaternion::new(0.0, 0.0, 0.0, 0.0);
    assert_eq!(zero.inverse(), Err(CoreError::ZeroQuaternion));
}

#[test]
fn normalize_of_zero_quaternion_is_an_error() {
    let zero = Quaternion::new(0.0, 0.0, 0.0, 0.0);
    assert_eq!(zero.normalize(), Err(CoreError::ZeroQuaternion));
}

#[test]
fn from_axis_angle_with_zero_axis_is_an_error() {
    assert_eq!(
        Quaternion::from_axis_angle(&Vector3::zeros(), 1.0),
        Err(CoreError::ZeroQuaternion)
    );
}

// ----------------------------------------------------- rotation (2.10-2.17) --

proptest! {
    #[test]
    fn rotate_matches_nalgebra_transform_vector(q in unit_quaternion(), v in vector3(10.0)) {
        let theirs = to_nalgebra(&q).transform_vector(&v);
        prop_assert!((q.rotate(&v) - theirs).norm() < 1e-13);
        let back = to_nalgebra(&q).inverse_transform_vector(&v);
        prop_assert!((q.inverse_rotate(&v) - back).norm() < 1e-13);
    }

    #[test]
    fn rotate_equals_the_sandwich_product(q in unit_quaternion(), v in vector3(10.0)) {
        let sandwich = q * Quaternion::pure(&v) * q.conjugate();
        prop_assert!(sandwich.w.abs() < 1e-13);
        prop_assert!((q.rotate(&v) - sandwich.vector()).norm() < 1e-13);
        let back = q.conjugate() * Quaternion::pure(&v) * q;
        prop_assert!((q.inverse_rotate(&v) - back.vector()).norm() < 1e-13);
    }

    #[test]
    fn rotation_matrix_matches_rotate_and_nalgebra(q in unit_quaternion(), v in vector3(10.0)) {
        let r = q.rotation_matrix();
        prop_assert!((r * v - q.rotate(&v)).norm() < 1e-13);
        let theirs = to_nalgebra(&q).to_rotation_matrix().into_inner();
        prop_assert!((r - theirs).norm() < 1e-14);
    }

    #[test]
    fn rotation_matrix_is_proper_orthonormal(q in unit_quaternion()) {
        let r = q.rotation_matrix();
        prop_assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-14);
        prop_assert!((r.determinant() - 1.0).abs() < 1e-14);
    }

    #[test]
    fn world_to_body_matrix_is_transpose_and_undoes_rotation(q in unit_quaternion(), v in vector3(10.0)) {
        let r = q.rotation_matrix();
        let w = q.world_to_body_matrix();
        prop_assert_eq!(w, r.transpose());
        prop_assert!((w * r - Matrix3::identity()).norm() < 1e-14);
        prop_assert!((q.inverse_rotate(&v) - w * v).norm() < 1e-13);
        prop_assert!((q.inverse_rotate(&q.rotate(&v)) - v).norm() < 1e-13);
    }

    #[test]
    fn printed_2_14_is_the_world_to_body_matrix(q in unit_quaternion()) {
        prop_assert!((printed_2_14(&q) - q.world_to_body_matrix()).norm() < 1e-15);
    }

    #[test]
    fn sandwich_matrices_are_block_rotations_2_12_2_13(q in unit_quaternion()) {
        // Q̄(q)ᵀ Q(q) is q ⊗ [·] ⊗ q* (body to world), Q(q)ᵀ Q̄(q) is q* ⊗ [·] ⊗ q.
        let to_world = q.right_matrix().transpose() * q.left_matrix();
        prop_assert!((to_world - block_diagonal(&q.rotation_matrix())).norm() < 1e-14);
        let to_body = q.left_matrix().transpose() * q.right_matrix();
        prop_assert!((to_body - block_diagonal(&q.world_to_body_matrix())).norm() < 1e-14);
    }

    #[test]
    fn rotation_matrix_of_product_composes_2_17(q in unit_quaternion(), p in unit_quaternion()) {
        let qp = q * p;
        prop_assert!((qp.rotation_matrix() - q.rotation_matrix() * p.rotation_matrix()).norm() < 1e-13);
        // The world-to-body matrices of the printed (2.14) compose in reverse order.
        let reversed = p.world_to_body_matrix() * q.world_to_body_matrix();
        prop_assert!((qp.world_to_body_matrix() - reversed).norm() < 1e-13);
    }

    #[test]
    fn negated_quaternion_is_the_same_rotation(q in unit_quaternion(), v in vector3(10.0)) {
        prop_assert!(((-q).rotate(&v) - q.rotate(&v)).norm() < 1e-13);
        prop_assert_eq!((-q).rotation_matrix(), q.rotation_matrix());
    }

    #[test]
    fn from_axis_angle_matches_nalgebra(axis in vector3(2.0), angle in -7.0..7.0f64) {
        prop_assume!(axis.norm() > 1e-3);
        let ours = Quaternion::from_axis_angle(&axis, angle)
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        let theirs = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle);
        prop_assert!((ours - Quaternion::from(theirs)).norm() < 1e-14);
        prop_assert!((ours.norm() - 1.0).abs() < 1e-15);
    }
}

// -------------------------------------------------- rotation matrix → quaternion --

proptest! {
    #[test]
    fn from_rotation_matrix_round_trip(q in unit_quaternion()) {
        let back = Quaternion::from_rotation_matrix(&q.rotation_matrix());
        prop_assert!(back.w >= 0.0);
        prop_assert!((back.norm() - 1.0).abs() < 1e-15);
        prop_assert!(rotation_distance(&back, &q) < 1e-14);
    }

    #[test]
    fn from_rotation_matrix_reproduces_nalgebra_rotations(
        roll in angle(), pitch in -FRAC_PI_2..FRAC_PI_2, yaw in angle()
    ) {
        let m = Rotation3::from_euler_angles(roll, pitch, yaw).into_inner();
        let q = Quaternion::from_rotation_matrix(&m);
        prop_assert!((q.rotation_matrix() - m).norm() < 1e-14);
    }
}

#[test]
fn from_rotation_matrix_handles_half_turns_about_every_axis() {
    let s2 = 0.5f64.sqrt();
    let s3 = (1.0f64 / 3.0).sqrt();
    let axes = [
        Vector3::x(),
        Vector3::y(),
        Vector3::z(),
        Vector3::new(s2, s2, 0.0),
        Vector3::new(0.0, -s2, s2),
        Vector3::new(s3, -s3, s3),
    ];
    for axis in axes {
        for angle in [PI, PI - 1e-9, -PI + 1e-6, 1e-9, 0.0] {
            let q = Quaternion::from_axis_angle(&axis, angle).unwrap();
            let back = Quaternion::from_rotation_matrix(&q.rotation_matrix());
            assert!(back.w >= 0.0, "{axis:?} {angle}: {back:?}");
            assert!(
                rotation_distance(&back, &q) < 1e-15,
                "{axis:?} {angle}: {back:?} vs {q:?}"
            );
        }
    }
}

// ------------------------------------------------------- Euler (2.18-2.19) --

proptest! {
    #[test]
    fn euler_round_trip_away_from_gimbal_lock(
        roll in angle(), pitch in -(FRAC_PI_2 - 1e-4)..(FRAC_PI_2 - 1e-4), yaw in angle()
    ) {
        let rpy = Quaternion::from_euler_zyx(roll, pitch, yaw).to_euler_zyx();
        prop_assert!(angle_difference(rpy.x, roll).abs() < 1e-9, "roll {} vs {}", rpy.x, roll);
        prop_assert!((rpy.y - pitch).abs() < 1e-12, "pitch {} vs {}", rpy.y, pitch);
        prop_assert!(angle_difference(rpy.z, yaw).abs() < 1e-9, "yaw {} vs {}", rpy.z, yaw);
    }

    #[test]
    fn euler_of_any_attitude_reproduces_it(q in unit_quaternion()) {
        let rpy = q.to_euler_zyx();
        prop_assert!(rpy.x > -PI && rpy.x <= PI);
        prop_assert!((-FRAC_PI_2..=FRAC_PI_2).contains(&rpy.y));
        prop_assert!(rpy.z > -PI && rpy.z <= PI);
        let back = Quaternion::from_euler_zyx(rpy.x, rpy.y, rpy.z);
        prop_assert!(rotation_distance(&back, &q) < 1e-14);
    }

    #[test]
    fn euler_is_sign_and_scale_invariant(q in unit_quaternion(), s in 0.1..10.0f64) {
        let rpy = q.to_euler_zyx();
        prop_assert!(((-q).to_euler_zyx() - rpy).map(wrap_angle).norm() < 1e-13);
        prop_assert!((q.scale(s).to_euler_zyx() - rpy).map(wrap_angle).norm() < 1e-13);
    }

    #[test]
    fn euler_round_trip_exactly_at_gimbal_lock(roll in angle(), yaw in angle(), up in any::<bool>()) {
        let pitch = if up { FRAC_PI_2 } else { -FRAC_PI_2 };
        let q = Quaternion::from_euler_zyx(roll, pitch, yaw);
        let rpy = q.to_euler_zyx();
        prop_assert_eq!(rpy.x, 0.0);
        prop_assert_eq!(rpy.y, pitch);
        // Only yaw - roll (pitch up) or yaw + roll (pitch down) is defined.
        let expected_yaw = if up { yaw - roll } else { yaw + roll };
        prop_assert!(angle_difference(rpy.z, expected_yaw).abs() < 1e-12);
        let back = Quaternion::from_euler_zyx(rpy.x, rpy.y, rpy.z);
        prop_assert!(rotation_distance(&back, &q) < 1e-15);
    }

    #[test]
    fn euler_near_gimbal_lock_reproduces_the_rotation(
        roll in angle(), yaw in angle(), exponent in -15.0..-4.0f64, up in any::<bool>()
    ) {
        let offset = 10f64.powf(exponent);
        let pitch = if up { FRAC_PI_2 - offset } else { -FRAC_PI_2 + offset };
        let q = Quaternion::from_euler_zyx(roll, pitch, yaw);
        let rpy = q.to_euler_zyx();
        let back = Quaternion::from_euler_zyx(rpy.x, rpy.y, rpy.z);
        prop_assert!(rotation_distance(&back, &q) < 1e-9, "{}", rotation_distance(&back, &q));
        prop_assert!((rpy.y - pitch).abs() < 1e-9);
    }

    #[test]
    fn from_euler_matches_nalgebra_from_euler_angles(roll in angle(), pitch in angle(), yaw in angle()) {
        let ours = Quaternion::from_euler_zyx(roll, pitch, yaw);
        let theirs = Quaternion::from(UnitQuaternion::from_euler_angles(roll, pitch, yaw));
        prop_assert!((ours - theirs).norm() < 1e-15);
    }

    #[test]
    fn to_euler_matches_nalgebra_euler_angles(q in unit_quaternion()) {
        let rpy = q.to_euler_zyx();
        prop_assume!(rpy.y.abs() < 1.5);
        let (roll, pitch, yaw) = to_nalgebra(&q).euler_angles();
        prop_assert!(angle_difference(rpy.x, roll).abs() < 1e-12);
        prop_assert!((rpy.y - pitch).abs() < 1e-12);
        prop_assert!(angle_difference(rpy.z, yaw).abs() < 1e-12);
    }

    #[test]
    fn to_euler_matches_printed_2_19_away_from_gimbal_lock(q in unit_quaternion()) {
        let rpy = q.to_euler_zyx();
        prop_assume!(rpy.y.abs() < 1.5);
        let printed = printed_2_19(&q);
        prop_assert!(angle_difference(rpy.x, printed.x).abs() < 1e-12);
        prop_assert!((rpy.y - printed.y).abs() < 1e-12);
        prop_assert!(angle_difference(rpy.z, printed.z).abs() < 1e-12);
    }

    #[test]
    fn euler_is_intrinsic_zyx(roll in angle(), pitch in angle(), yaw in angle()) {
        let q = Quaternion::from_euler_zyx(roll, pitch, yaw);
        let r = rot_z(yaw) * rot_y(pitch) * rot_x(roll);
        prop_assert!((q.rotation_matrix() - r).norm() < 1e-14);
        let composed = Quaternion::from_axis_angle(&Vector3::z(), yaw).unwrap()
            * Quaternion::from_axis_angle(&Vector3::y(), pitch).unwrap()
            * Quaternion::from_axis_angle(&Vector3::x(), roll).unwrap();
        prop_assert!((q - composed).norm() < 1e-15);
        // nalgebra's convention is the same: R_z(yaw) R_y(pitch) R_x(roll).
        let na = Rotation3::from_euler_angles(roll, pitch, yaw).into_inner();
        prop_assert!((na - r).norm() < 1e-14);
    }
}

// ------------------------------------------------------ rate kinematics (2.8-9) --

proptest! {
    #[test]
    fn body_rate_matches_central_difference(
        q0 in unit_quaternion(), omega in vector3(5.0), t0 in -1.0..1.0f64
    ) {
        // q(t) = q0 ⊗ exp(ω t) solves q̇ = ½ q ⊗ [0, ω_body] with constant ω_body.
        let at = |t: f64| q0 * Quaternion::from_rotation_vector(&(omega * t));
        let h = 1e-5;
        let q_dot = (at(t0 + h) - at(t0 - h)) * (0.5 / h);
        let q = at(t0);
        prop_assert!((q.body_rate_from_derivative(&q_dot) - omega).norm() < 1e-7);
        prop_assert!((q.derivative_from_body_rate(&omega) - q_dot).norm() < 1e-7);
        // The same motion seen in the world frame.
        let omega_world = q.rotate(&omega);
        prop_assert!((q.world_rate_from_derivative(&q_dot) - omega_world).norm() < 1e-7);
    }

    #[test]
    fn world_rate_matches_central_difference(
        q0 in unit_quaternion(), omega in vector3(5.0), t0 in -1.0..1.0f64
    ) {
        // q(t) = exp(ω t) ⊗ q0 solves q̇ = ½ [0, ω_world] ⊗ q with constant ω_world.
        let at = |t: f64| Quaternion::from_rotation_vector(&(omega * t)) * q0;
        let h = 1e-5;
        let q_dot = (at(t0 + h) - at(t0 - h)) * (0.5 / h);
        let q = at(t0);
        prop_assert!((q.world_rate_from_derivative(&q_dot) - omega).norm() < 1e-7);
        prop_assert!((q.derivative_from_world_rate(&omega) - q_dot).norm() < 1e-7);
        prop_assert!((q.body_rate_from_derivative(&q_dot) - q.inverse_rotate(&omega)).norm() < 1e-7);
    }

    #[test]
    fn rate_maps_invert_each_other(q in unit_quaternion(), omega in vector3(10.0)) {
        let from_body = q.derivative_from_body_rate(&omega);
        prop_assert!((q.body_rate_from_derivative(&from_body) - omega).norm() < 1e-13);
        prop_assert!((q.world_rate_from_derivative(&from_body) - q.rotate(&omega)).norm() < 1e-13);
        let from_world = q.derivative_from_world_rate(&omega);
        prop_assert!((q.world_rate_from_derivative(&from_world) - omega).norm() < 1e-13);
        // Body and world forms agree when ω_world = R(q) ω_body.
        let same = q.derivative_from_world_rate(&q.rotate(&omega));
        prop_assert!((same - from_body).norm() < 1e-13);
        // The matrix forms printed in (2.8)/(2.9).
        let pure = Quaternion::pure(&omega).to_vector();
        prop_assert!((q.left_matrix() * pure * 0.5 - from_body.to_vector()).norm() < 1e-13);
        prop_assert!((q.right_matrix() * pure * 0.5 - from_world.to_vector()).norm() < 1e-13);
    }

    #[test]
    fn body_rate_derivative_is_half_the_product_with_the_pure_quaternion_bit_for_bit(
        q in any_quaternion(), omega in vector3(10.0)
    ) {
        // The direct formula drops the products with the zero scalar, which
        // only add signed zeros: the same numbers as the general product.
        let direct = q.derivative_from_body_rate(&omega);
        let product = q.multiply(&Quaternion::pure(&omega)).scale(0.5);
        prop_assert!(direct.to_vector().iter().zip(product.to_vector().iter()).all(|(a, b)| a == b));
    }

    #[test]
    fn quaternion_rate_is_tangent_to_the_unit_sphere(q in unit_quaternion(), omega in vector3(10.0)) {
        prop_assert!(q.dot(&q.derivative_from_body_rate(&omega)).abs() < 1e-14);
        prop_assert!(q.dot(&q.derivative_from_world_rate(&omega)).abs() < 1e-14);
    }

    #[test]
    fn rotation_matrix_rate_is_r_times_skew_of_body_rate(
        q0 in unit_quaternion(), omega in vector3(3.0)
    ) {
        // Ṙ = R skew(ω_body) = skew(ω_world) R.
        let at = |t: f64| q0.integrate_body_rate(&omega, t).rotation_matrix();
        let h = 1e-5;
        let r_dot = (at(h) - at(-h)) * (0.5 / h);
        let r = q0.rotation_matrix();
        prop_assert!((r_dot - r * skew(&omega)).norm() < 1e-8);
        prop_assert!((r_dot - skew(&q0.rotate(&omega)) * r).norm() < 1e-8);
    }
}

// ------------------------------------------------------------- exp and log --

proptest! {
    #[test]
    fn exp_log_round_trip_for_unit_quaternions(q in unit_quaternion()) {
        let l = q.log();
        prop_assert!(l.w.abs() < 1e-15);
        prop_assert!(l.vector().norm() <= PI);
        prop_assert!((l.exp() - q).norm() < 1e-14);
    }

    #[test]
    fn log_exp_round_trip_below_pi(v in vector3(1.8), w in -2.0..2.0f64) {
        prop_assume!(v.norm() < PI - 1e-3);
        let p = Quaternion::new(w, v.x, v.y, v.z);
        prop_assert!((p.exp().log() - p).norm() < 1e-12);
    }

    #[test]
    fn exp_and_log_match_nalgebra(q in nonzero_quaternion()) {
        let na = nalgebra::Quaternion::from(q);
        let e = na.exp();
        prop_assert!((q.exp() - Quaternion::new(e.w, e.i, e.j, e.k)).norm() < 1e-13);
        let l = na.ln();
        prop_assert!((q.log() - Quaternion::new(l.w, l.i, l.j, l.k)).norm() < 1e-12);
    }

    #[test]
    fn exp_of_commuting_sum_is_product(
        w in -1.0..1.0f64, axis in unit_vector(), a in -2.0..2.0f64, b in -2.0..2.0f64
    ) {
        let p = Quaternion::new(w, 0.0, 0.0, 0.0) + Quaternion::pure(&(axis * a));
        let q = Quaternion::pure(&(axis * b));
        prop_assert!(((p + q).exp() - p.exp() * q.exp()).norm() < 1e-13);
    }

    #[test]
    fn exp_of_half_rotation_vector_is_the_rotation(theta in vector3(4.0)) {
        let half = Quaternion::pure(&(theta * 0.5));
        prop_assert!((half.exp() - Quaternion::from_rotation_vector(&theta)).norm() < 1e-15);
    }
}

#[test]
fn exp_and_log_of_real_quaternions() {
    let e = Quaternion::new(2.0, 0.0, 0.0, 0.0).exp();
    assert!((e - Quaternion::new(2f64.exp(), 0.0, 0.0, 0.0)).norm() < 1e-14);
    assert_eq!(
        Quaternion::IDENTITY.log(),
        Quaternion::new(0.0, 0.0, 0.0, 0.0)
    );
    // -1 is a half turn about an undefined axis; log still inverts exp.
    let minus_one = Quaternion::new(-1.0, 0.0, 0.0, 0.0);
    assert!((minus_one.log().exp() - minus_one).norm() < 1e-15);
    assert_eq!(
        Quaternion::new(0.0, 0.0, 0.0, 0.0).exp(),
        Quaternion::IDENTITY
    );
}

// ------------------------------------------------------------ rotation vector --

proptest! {
    #[test]
    fn rotation_vector_round_trip(axis in unit_vector(), angle in 0.0..(PI - 1e-6)) {
        let theta = axis * angle;
        let q = Quaternion::from_rotation_vector(&theta);
        prop_assert!((q.norm() - 1.0).abs() < 1e-15);
        prop_assert!((q.to_rotation_vector() - theta).norm() < 1e-14);
    }

    #[test]
    fn rotation_vector_matches_nalgebra_scaled_axis(theta in vector3(4.0)) {
        let theirs = Quaternion::from(UnitQuaternion::from_scaled_axis(theta));
        prop_assert!((Quaternion::from_rotation_vector(&theta) - theirs).norm() < 1e-15);
        prop_assert!((theirs.rotate(&Vector3::x())
            - Quaternion::from_rotation_vector(&theta).rotate(&Vector3::x())).norm() < 1e-14);
    }

    #[test]
    fn rotation_vector_round_trip_for_tiny_angles(axis in unit_vector(), exponent in -300.0..-5.0f64) {
        let theta = axis * 10f64.powf(exponent);
        let q = Quaternion::from_rotation_vector(&theta);
        let back = q.to_rotation_vector();
        prop_assert!((back - theta).norm() <= 1e-15 * theta.norm(), "{back:?} vs {theta:?}");
    }

    #[test]
    fn rotation_vector_round_trip_near_pi(axis in unit_vector(), exponent in -15.0..-2.0f64) {
        let angle = PI - 10f64.powf(exponent);
        let theta = axis * angle;
        let back = Quaternion::from_rotation_vector(&theta).to_rotation_vector();
        prop_assert!((back - theta).norm() < 1e-14, "{back:?} vs {theta:?}");
    }

    #[test]
    fn rotation_vector_is_shortest_and_sign_invariant(q in unit_quaternion()) {
        let theta = q.to_rotation_vector();
        prop_assert!(theta.norm() <= PI);
        prop_assert!(((-q).to_rotation_vector() - theta).norm() < 1e-14 || q.w.abs() < 1e-12);
        prop_assert!(rotation_distance(&Quaternion::from_rotation_vector(&theta), &q) < 1e-14);
    }

    #[test]
    fn rotation_vector_beyond_pi_wraps_to_the_short_way(axis in unit_vector(), excess in 1e-6..PI) {
        let theta = axis * (PI + excess);
        let back = Quaternion::from_rotation_vector(&theta).to_rotation_vector();
        prop_assert!((back + axis * (PI - excess)).norm() < 1e-13);
    }
}

#[test]
fn rotation_vector_of_zero_and_of_half_turn() {
    assert_eq!(
        Quaternion::from_rotation_vector(&Vector3::zeros()),
        Quaternion::IDENTITY
    );
    assert_eq!(Quaternion::IDENTITY.to_rotation_vector(), Vector3::zeros());
    let half_turn = Quaternion::new(0.0, 0.0, 1.0, 0.0);
    assert!((half_turn.to_rotation_vector() - Vector3::new(0.0, PI, 0.0)).norm() < 1e-15);
    let theta = Vector3::new(0.0, 0.0, PI);
    let back = Quaternion::from_rotation_vector(&theta).to_rotation_vector();
    assert!((back - theta).norm() < 1e-15);
}

// --------------------------------------------------------------- integration --

proptest! {
    #[test]
    fn integrate_body_rate_matches_rk4(q0 in unit_quaternion(), omega in vector3(4.0), dt in 0.01..0.5f64) {
        let steps = 1000;
        let h = dt / f64::from(steps);
        let mut q = q0;
        for _ in 0..steps {
            q = rk4_step(&q, &omega, h);
        }
        let exact = q0.integrate_body_rate(&omega, dt);
        prop_assert!((exact - q).norm() < 1e-12, "{}", (exact - q).norm());
        prop_assert!((exact.norm() - 1.0).abs() < 1e-14);
    }

    #[test]
    fn integrate_body_rate_composes_over_steps(
        q0 in unit_quaternion(), omega in vector3(4.0), a in -1.0..1.0f64, b in -1.0..1.0f64
    ) {
        let two_steps = q0.integrate_body_rate(&omega, a).integrate_body_rate(&omega, b);
        prop_assert!((two_steps - q0.integrate_body_rate(&omega, a + b)).norm() < 1e-14);
    }

    #[test]
    fn integrate_body_rate_rotates_about_the_body_axis(
        q0 in unit_quaternion(), omega in vector3(4.0), dt in 0.0..1.0f64
    ) {
        // The rotation axis, fixed in the body, does not move in the world.
        let q = q0.integrate_body_rate(&omega, dt);
        prop_assert!((q.rotate(&omega) - q0.rotate(&omega)).norm() < 1e-13);
        // Turned by |ω| dt, which angle_to folds into [0, π].
        let turned = (omega.norm() * dt).rem_euclid(2.0 * PI);
        let expected = turned.min(2.0 * PI - turned);
        prop_assert!((q0.angle_to(&q) - expected).abs() < 1e-12);
    }
}

// ------------------------------------------------------------------- angle_to --

proptest! {
    #[test]
    fn angle_to_is_sign_invariant_symmetric_and_bounded(q in unit_quaternion(), p in unit_quaternion()) {
        let a = q.angle_to(&p);
        prop_assert!((0.0..=PI).contains(&a));
        prop_assert!((p.angle_to(&q) - a).abs() < 1e-14);
        prop_assert!(((-q).angle_to(&p) - a).abs() < 1e-14);
        prop_assert!((q.angle_to(&-p) - a).abs() < 1e-14);
        prop_assert!(q.angle_to(&q) < 1e-15);
    }

    #[test]
    fn angle_to_matches_nalgebra_and_rotation_vector(q in unit_quaternion(), p in unit_quaternion()) {
        let a = q.angle_to(&p);
        prop_assert!((a - to_nalgebra(&q).angle_to(&to_nalgebra(&p))).abs() < 1e-7);
        prop_assert!((a - (q.conjugate() * p).to_rotation_vector().norm()).abs() < 1e-13);
    }

    #[test]
    fn angle_to_is_accurate_for_tiny_angles(
        q in unit_quaternion(), axis in unit_vector(), exponent in -12.0..-3.0f64
    ) {
        let angle = 10f64.powf(exponent);
        let p = q * Quaternion::from_rotation_vector(&(axis * angle));
        prop_assert!((q.angle_to(&p) - angle).abs() < 1e-15 + 1e-6 * angle);
    }
}

// ----------------------------------------------------------------------- skew --

proptest! {
    #[test]
    fn skew_matches_cross_product(a in vector3(10.0), b in vector3(10.0)) {
        prop_assert!((skew(&a) * b - a.cross(&b)).norm() < 1e-12);
        prop_assert_eq!(skew(&a).transpose(), -skew(&a));
    }

    #[test]
    fn skew_is_conjugated_by_rotations(q in unit_quaternion(), a in vector3(10.0)) {
        // R skew(a) Rᵀ = skew(R a).
        let r = q.rotation_matrix();
        prop_assert!((r * skew(&a) * r.transpose() - skew(&q.rotate(&a))).norm() < 1e-12);
    }
}

// ------------------------------------------------- extreme magnitudes (#15) --

/// Scales far outside `[1e-154, 1e154]`, where `|q|²` over- or underflows.
const EXTREME_SCALES: [f64; 6] = [1e300, -1e300, 1e-300, 3.7e-305, 1.5e200, 1e-200];

/// The largest absolute difference of two quaternions relative to the size `scale`.
fn relative_difference(a: &Quaternion, b: &Quaternion, scale: f64) -> f64 {
    (a.to_vector() - b.to_vector()).amax() / scale.abs()
}

proptest! {
    #[test]
    fn extreme_scales_give_the_unit_rotation_matrix(q in unit_quaternion(), v in vector3(10.0)) {
        let r = q.rotation_matrix();
        for s in EXTREME_SCALES {
            let scaled = q.scale(s);
            let n = scaled.norm();
            prop_assert!((n / s.abs() - 1.0).abs() < 1e-15, "|{s} q| = {n}");
            let unit = scaled.normalize().unwrap();
            prop_assert!((unit.rotation_matrix() - r).amax() < 1e-15, "scale {s}");
            let error = (scaled.rotate_non_unit(&v) - q.rotate(&v)).amax();
            prop_assert!(error < 1e-14 * v.norm().max(1.0), "scale {s}: {error}");
            let inverse = scaled.inverse().unwrap();
            prop_assert!(
                relative_difference(&inverse, &q.conjugate().scale(1.0 / s), 1.0 / s) < 1e-15,
                "1/({s} q) = {inverse:?}"
            );
        }
    }

    #[test]
    fn products_of_scaled_quaternions_are_the_scaled_product(
        p in unit_quaternion(), q in unit_quaternion()
    ) {
        let pq = p.multiply(&q);
        for (a, b) in [(1e300, 1e-300), (1e200, 1e100), (1e154, 1e154), (-1e-200, 1e-100), (1e300, 1.0)] {
            let product = p.scale(a).multiply(&q.scale(b));
            prop_assert!(product.is_finite(), "({a} p)(  {b} q) = {product:?}");
            prop_assert!(
                relative_difference(&product, &pq.scale(a * b), a * b) < 1e-15,
                "({a} p) ({b} q) = {product:?}, expected {:?}", pq.scale(a * b)
            );
        }
    }

    #[test]
    fn rescaling_by_powers_of_two_is_exact(p in any_quaternion(), q in any_quaternion()) {
        // The direct formula does not overflow here, so the fallback must agree bit
        // for bit after scaling by 2^±600 (which the direct formula could not take).
        let (up, down) = (2f64.powi(600), 2f64.powi(-600));
        prop_assert_eq!(p.scale(up).multiply(&q.scale(up)), p.multiply(&q).scale(up).scale(up));
        prop_assert_eq!(p.scale(down).multiply(&q.scale(up)), p.multiply(&q));
    }
}

#[test]
fn products_overflow_only_where_the_true_product_does() {
    let p = Quaternion::new(1e300, 1e300, 0.0, 0.0);
    // |p ⊗ p| = 2e600: not representable, but its zero components stay zero (not NaN).
    let pp = p.multiply(&p);
    assert_eq!(pp, Quaternion::new(0.0, f64::INFINITY, 0.0, 0.0));
    // w = k² (0.75 + 0.75 - 0.8): its first two terms sum to 2.16e308, beyond
    // f64::MAX, yet w itself is 1.008e308; y and z, 1.55 k², truly overflow.
    let k: f64 = 1.2e154;
    let a = Quaternion::new(1.0, 1.0, 1.0, 0.0).scale(k);
    let b = Quaternion::new(0.75, -0.75, 0.8, 0.0).scale(k);
    let ab = a.multiply(&b);
    assert!((ab.w / (0.7 * 1.44e308) - 1.0).abs() < 1e-15, "{ab:?}");
    assert_eq!((ab.x, ab.y, ab.z), (0.0, f64::INFINITY, f64::INFINITY));
    // A subnormal quaternion still normalises.
    let tiny = Quaternion::new(0.0, 5e-324, 0.0, 0.0);
    assert_eq!(
        tiny.normalize().unwrap(),
        Quaternion::new(0.0, 1.0, 0.0, 0.0)
    );
    assert_eq!(tiny.norm(), 5e-324);
    // Non-finite components still propagate.
    assert!(Quaternion::new(f64::NAN, 0.0, 0.0, 0.0).norm().is_nan());
    assert_eq!(
        Quaternion::new(f64::INFINITY, 0.0, 0.0, 0.0).norm(),
        f64::INFINITY
    );
}
