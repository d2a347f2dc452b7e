"""The vectorised quaternion helpers against independent numpy formulas."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from reference_math import euler_matrix, hamilton, random_quaternions, rotate

import quadcart

N = 200


def test_product_matches_independent_hamilton_product(rng: np.random.Generator) -> None:
    p = rng.normal(size=(N, 4))
    q = rng.normal(size=(N, 4))
    out = quadcart.quat_multiply(p, q)
    assert out.shape == (N, 4)
    assert out.dtype == np.float64
    np.testing.assert_allclose(out, hamilton(p, q), rtol=0, atol=1e-14)


def test_product_basis_elements() -> None:
    # i j = k, j k = i, k i = j, i i = -1 (Hamilton, not the JPL convention).
    one, i, j, k = np.eye(4)
    np.testing.assert_array_equal(quadcart.quat_multiply(i, j), k)
    np.testing.assert_array_equal(quadcart.quat_multiply(j, k), i)
    np.testing.assert_array_equal(quadcart.quat_multiply(k, i), j)
    np.testing.assert_array_equal(quadcart.quat_multiply(i, i), -one)


def test_product_broadcasts_a_single_quaternion(rng: np.random.Generator) -> None:
    p = rng.normal(size=4)
    q = rng.normal(size=(N, 4))
    left = quadcart.quat_multiply(p, q)
    right = quadcart.quat_multiply(q, p)
    assert left.shape == right.shape == (N, 4)
    np.testing.assert_allclose(left, hamilton(np.tile(p, (N, 1)), q), atol=1e-14)
    np.testing.assert_allclose(right, hamilton(q, np.tile(p, (N, 1))), atol=1e-14)
    single = quadcart.quat_multiply(p, q[0])
    assert single.shape == (4,)
    np.testing.assert_allclose(single, hamilton(p, q[0])[0], atol=1e-14)


def test_product_accepts_lists_ints_and_strided_views(rng: np.random.Generator) -> None:
    assert quadcart.quat_multiply([1, 0, 0, 0], [[0, 1, 0, 0]]).tolist() == [[0.0, 1.0, 0.0, 0.0]]
    big = rng.normal(size=(N, 8))
    view = big[:, ::2]  # not contiguous
    np.testing.assert_allclose(quadcart.quat_multiply(view, view), hamilton(view, view), atol=1e-14)
    empty = quadcart.quat_multiply(np.zeros((0, 4)), np.zeros((0, 4)))
    assert empty.shape == (0, 4)


def test_rotation_matrices_are_proper_orthonormal(rng: np.random.Generator) -> None:
    r = quadcart.quat_to_rotation_matrix(random_quaternions(rng, N))
    assert r.shape == (N, 3, 3)
    eye = np.broadcast_to(np.eye(3), r.shape)
    np.testing.assert_allclose(r @ np.swapaxes(r, 1, 2), eye, atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-14)


def test_rotation_matrix_maps_body_to_world_like_the_sandwich_product(
    rng: np.random.Generator,
) -> None:
    q = random_quaternions(rng, N)
    v = rng.normal(size=(N, 3))
    r = quadcart.quat_to_rotation_matrix(q)
    expected = np.array([rotate(q[n], v[n])[0] for n in range(N)])
    np.testing.assert_allclose(np.einsum("nij,nj->ni", r, v), expected, atol=1e-13)


def test_rotation_matrix_of_a_yaw_turn() -> None:
    # 90 degrees about world z: body x points along world y.
    half = math.pi / 4
    r = quadcart.quat_to_rotation_matrix([math.cos(half), 0, 0, math.sin(half)])
    assert r.shape == (3, 3)
    np.testing.assert_allclose(r @ [1, 0, 0], [0, 1, 0], atol=1e-15)


def test_rotation_matrices_compose_like_the_product(rng: np.random.Generator) -> None:
    p = random_quaternions(rng, N)
    q = random_quaternions(rng, N)
    lhs = quadcart.quat_to_rotation_matrix(quadcart.quat_multiply(p, q))
    rhs = quadcart.quat_to_rotation_matrix(p) @ quadcart.quat_to_rotation_matrix(q)
    np.testing.assert_allclose(lhs, rhs, atol=1e-13)


def test_rotation_matrix_normalises_and_ignores_the_sign(rng: np.random.Generator) -> None:
    q = random_quaternions(rng, N)
    r = quadcart.quat_to_rotation_matrix(q)
    np.testing.assert_allclose(quadcart.quat_to_rotation_matrix(3.5 * q), r, atol=1e-14)
    np.testing.assert_allclose(quadcart.quat_to_rotation_matrix(-q), r, atol=1e-14)


def test_euler_to_quat_matches_the_zyx_matrix(rng: np.random.Generator) -> None:
    euler = rng.uniform(-math.pi, math.pi, size=(N, 3))
    euler[:, 1] /= 2
    q = quadcart.euler_to_quat(euler)
    assert q.shape == (N, 4)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-15)
    expected = np.array([euler_matrix(*e) for e in euler])
    np.testing.assert_allclose(quadcart.quat_to_rotation_matrix(q), expected, atol=1e-14)


def test_euler_of_a_single_axis_turn() -> None:
    yaw = 0.7
    np.testing.assert_allclose(
        quadcart.euler_to_quat([0, 0, yaw]), [math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)], atol=1e-16
    )
    roll = -0.4
    np.testing.assert_allclose(
        quadcart.euler_to_quat([roll, 0, 0]),
        [math.cos(roll / 2), math.sin(roll / 2), 0, 0],
        atol=1e-16,
    )


def test_euler_round_trip_away_from_gimbal_lock(rng: np.random.Generator) -> None:
    euler = np.column_stack(
        [
            rng.uniform(-math.pi, math.pi, N),
            rng.uniform(-1.5, 1.5, N),
            rng.uniform(-math.pi, math.pi, N),
        ]
    )
    back = quadcart.quat_to_euler(quadcart.euler_to_quat(euler))
    assert back.shape == (N, 3)
    np.testing.assert_allclose(back, euler, atol=1e-12)


def test_quat_to_euler_inverts_euler_to_quat_for_any_quaternion(
    rng: np.random.Generator,
) -> None:
    q = random_quaternions(rng, N)
    euler = quadcart.quat_to_euler(q)
    assert np.all(np.abs(euler[:, 1]) <= math.pi / 2)
    assert np.all(np.abs(euler[:, [0, 2]]) <= math.pi)
    np.testing.assert_allclose(
        quadcart.quat_to_rotation_matrix(quadcart.euler_to_quat(euler)),
        quadcart.quat_to_rotation_matrix(q),
        atol=1e-12,
    )
    np.testing.assert_allclose(quadcart.quat_to_euler(-q), euler, atol=1e-12)


@pytest.mark.parametrize("pitch", [math.pi / 2, -math.pi / 2])
def test_euler_at_gimbal_lock_reproduces_the_rotation(pitch: float) -> None:
    q = quadcart.euler_to_quat([0.3, pitch, -1.1])
    euler = quadcart.quat_to_euler(q)
    assert euler.shape == (3,)
    assert euler[1] == pytest.approx(pitch, abs=1e-12)
    np.testing.assert_allclose(
        quadcart.quat_to_rotation_matrix(quadcart.euler_to_quat(euler)),
        quadcart.quat_to_rotation_matrix(q),
        atol=1e-12,
    )


@pytest.mark.parametrize(
    ("function", "argument", "bad", "message"),
    [
        (quadcart.quat_to_rotation_matrix, "q", np.eye(3), "`q`: expected shape (4,) or (N, 4), got (3, 3)"),
        (quadcart.quat_to_euler, "q", np.zeros((2, 4, 1)), "`q`: expected shape (4,) or (N, 4), got (2, 4, 1)"),
        (quadcart.quat_to_euler, "q", 1.0, "`q`: expected shape (4,) or (N, 4), got ()"),
        (quadcart.euler_to_quat, "euler", np.zeros(4), "`euler`: expected shape (3,) or (N, 3), got (4,)"),
        (quadcart.euler_to_quat, "euler", [[0, 0, np.nan]], "`euler`: values must be finite"),
        (quadcart.quat_to_rotation_matrix, "q", [1, 0, np.inf, 0], "`q`: values must be finite"),
        (quadcart.quat_to_rotation_matrix, "q", [[1, 0, 0, 0], [0, 0, 0, 0]], "`q[1]`: quaternion has zero norm"),
        (quadcart.quat_to_euler, "q", [0, 0, 0, 0], "`q`: quaternion has zero norm"),
        (quadcart.quat_to_euler, "q", "wxyz", "`q`: expected real numbers (floats or integers), got strings or bytes"),
        (quadcart.quat_to_euler, "q", [[1, 0, 0, 0], [1, 0]], "`q`: expected an array of numbers"),
    ],
)
def test_bad_inputs_raise_quadcart_error(
    function: object, argument: str, bad: object, message: str
) -> None:
    with pytest.raises(quadcart.QuadcartError) as info:
        function(bad)  # type: ignore[operator]
    assert isinstance(info.value, ValueError)
    assert message in str(info.value)


def test_product_shape_errors_name_the_argument() -> None:
    with pytest.raises(quadcart.QuadcartError, match=r"`p`: expected shape \(4,\) or \(N, 4\), got \(3,\)"):
        quadcart.quat_multiply([1, 0, 0], [1, 0, 0, 0])
    with pytest.raises(quadcart.QuadcartError, match=r"`q`: values must be finite, got \[nan, 0.0, 0.0, 0.0\] \(row 1\)"):
        quadcart.quat_multiply([1, 0, 0, 0], [[1, 0, 0, 0], [np.nan, 0, 0, 0]])
    with pytest.raises(quadcart.QuadcartError, match="row counts differ: 2 and 3"):
        quadcart.quat_multiply(np.ones((2, 4)), np.ones((3, 4)))


@pytest.mark.parametrize("scale", [1e300, -1e300, 1e-300, 5e-324])
def test_rotation_matrices_of_extreme_scales_equal_the_unit_ones(scale: float) -> None:
    unit = np.array([0.5, 0.5, 0.5, 0.5])
    half = np.array([1.0, 1.0, 0.0, 0.0]) / math.sqrt(2.0)
    for q in (unit, half):
        expected = quadcart.quat_to_rotation_matrix(q)
        scaled = q * scale if scale != 5e-324 else np.where(q != 0.0, scale, 0.0)
        np.testing.assert_allclose(quadcart.quat_to_rotation_matrix(scaled), expected, atol=1e-15)
        np.testing.assert_allclose(quadcart.quat_to_euler(scaled), quadcart.quat_to_euler(q), atol=1e-15)
    # [1e300, 1e300, 0, 0] is a quarter turn about x, not the zero matrix.
    np.testing.assert_allclose(
        quadcart.quat_to_rotation_matrix([1e300, 1e300, 0.0, 0.0]),
        [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]],
        atol=1e-15,
    )


def test_products_of_scaled_quaternions_are_the_scaled_product() -> None:
    p = np.array([0.5, -0.5, 0.5, 0.5])
    q = np.array([0.0, 0.6, 0.0, 0.8])
    pq = quadcart.quat_multiply(p, q)
    for a, b in [(1e300, 1e-300), (1e200, 1e100), (1e154, 1e154), (-1e-200, 1e-100)]:
        np.testing.assert_allclose(quadcart.quat_multiply(a * p, b * q), a * b * pq, rtol=1e-15, atol=0.0)


def test_a_product_beyond_the_largest_float_is_an_error() -> None:
    big = [1e300, 1e300, 0.0, 0.0]
    with pytest.raises(quadcart.QuadcartError, match=r"`p` and `q`: the product overflows"):
        quadcart.quat_multiply(big, big)
    with pytest.raises(quadcart.QuadcartError, match=r"the product overflows.*\(row 1\)"):
        quadcart.quat_multiply(big, [[1e-300, 0, 0, 0], [1e300, 0, 0, 0]])


@pytest.mark.parametrize(
    "q, what",
    [
        (np.array(["1", "0", "0", "0"]), "strings or bytes"),
        (["1", 0, 0, 0], "strings or bytes"),
        ([b"1", 0, 0, 0], "strings or bytes"),
        (np.array([1, 0, 0, 0], dtype=complex), "complex numbers"),
        ([True, False, False, False], "booleans"),
        (np.array([1, 0, 0, 0], dtype=bool), "booleans"),
    ],
)
def test_strings_booleans_and_complex_numbers_are_refused_not_converted(q: Any, what: str) -> None:
    # numpy converted all of these silently ("1" to 1.0, True to 1.0, 1+0j to 1.0).
    with pytest.raises(quadcart.QuadcartError, match=f"`q`: expected real numbers .*got {what}"):
        quadcart.quat_to_rotation_matrix(q)


def test_integer_arrays_and_lists_are_real_numbers() -> None:
    expected = np.eye(3)
    for q in ([1, 0, 0, 0], np.array([1, 0, 0, 0], dtype=np.int8), np.array([1, 0, 0, 0], dtype=np.uint64), (1.0, 0, 0, 0)):
        np.testing.assert_array_equal(quadcart.quat_to_rotation_matrix(q), expected)
