"""Rotation maths checked against scipy's independent implementation and identities."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from motionconv import rotations as rot

RNG = np.random.default_rng(7)
ORDERS = rot.EULER_ORDERS


def random_quats(n: int) -> np.ndarray:
    q = RNG.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_quat_to_matrix_matches_scipy():
    q = random_quats(500)
    np.testing.assert_allclose(rot.quat_to_matrix(q), Rotation.from_quat(q).as_matrix(), atol=1e-12)


def test_matrix_to_quat_inverts_at_every_angle_including_half_turns():
    q = random_quats(500)
    # Half turns (w = 0) and the identity are the hard cases for matrix -> quaternion.
    q[:3] = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]
    q[3] = [0, 0, 0, 1]
    q[4] = [0.5**0.5, 0.5**0.5, 0, 0]
    back = rot.matrix_to_quat(rot.quat_to_matrix(q))
    assert np.all(np.abs(np.sum(back * q, axis=1)) > 1 - 1e-12)


def test_multiply_and_apply_match_scipy():
    a, b = random_quats(200), random_quats(200)
    v = RNG.normal(size=(200, 3))
    expected = (Rotation.from_quat(a) * Rotation.from_quat(b)).as_quat()
    got = rot.quat_multiply(a, b)
    assert np.all(np.abs(np.sum(expected * got, axis=1)) > 1 - 1e-12)
    np.testing.assert_allclose(rot.quat_apply(a, v), Rotation.from_quat(a).apply(v), atol=1e-12)


@pytest.mark.parametrize("order", ORDERS)
def test_euler_to_matrix_is_intrinsic_like_bvh(order):
    angles = RNG.uniform(-np.pi, np.pi, size=(300, 3))
    # scipy: upper-case axes are intrinsic rotations, exactly BVH's channel order.
    expected = Rotation.from_euler(order, angles).as_matrix()
    np.testing.assert_allclose(rot.euler_to_matrix(angles, order), expected, atol=1e-12)
    q = rot.euler_to_quat(angles, order)
    np.testing.assert_allclose(rot.quat_to_matrix(q), expected, atol=1e-12)


@pytest.mark.parametrize("order", ORDERS)
def test_matrix_to_euler_reproduces_the_rotation(order):
    m = Rotation.from_quat(random_quats(1000)).as_matrix()
    angles = rot.matrix_to_euler(m, order)
    assert np.all(np.abs(angles[:, 1]) <= np.pi / 2 + 1e-12)
    np.testing.assert_allclose(rot.euler_to_matrix(angles, order), m, atol=1e-10)


@pytest.mark.parametrize("order", ORDERS)
def test_gimbal_lock_is_exact(order):
    first = RNG.uniform(-np.pi, np.pi, size=50)
    last = RNG.uniform(-np.pi, np.pi, size=50)
    for middle in (np.pi / 2, -np.pi / 2):
        angles = np.stack([first, np.full(50, middle), last], axis=1)
        m = rot.euler_to_matrix(angles, order)
        back = rot.matrix_to_euler(m, order)
        np.testing.assert_allclose(rot.euler_to_matrix(back, order), m, atol=1e-9)
        np.testing.assert_allclose(np.abs(back[:, 1]), np.pi / 2, atol=1e-6)


@pytest.mark.parametrize("order", ORDERS)
def test_euler_continuity_through_full_turns_and_gimbal_lock(order):
    t = np.linspace(0, 1, 2001)
    # Spins through several full turns and swings the middle angle through +-90 degrees.
    angles = np.stack([6 * np.pi * t, 0.8 * np.pi * np.sin(2 * np.pi * t), -4 * np.pi * t], axis=1)
    m = rot.euler_to_matrix(angles, order)
    continuous = rot.make_euler_continuous(rot.matrix_to_euler(m, order))
    np.testing.assert_allclose(rot.euler_to_matrix(continuous, order), m, atol=1e-8)
    steps = np.abs(np.diff(continuous, axis=0))
    assert steps.max() < np.radians(20), f"a channel jumps by {np.degrees(steps.max()):.1f} deg"


def test_euler_continuity_keeps_channels_close_to_source_curves():
    t = np.linspace(0, 1, 500)
    angles = np.stack([5 * np.pi * t, 0.3 * np.sin(9 * t), np.pi * t], axis=1)
    got = rot.make_euler_continuous(rot.matrix_to_euler(rot.euler_to_matrix(angles, "ZXY"), "ZXY"))
    # The same curves, up to one constant multiple of a full turn per channel.
    offset = got[0] - angles[0]
    np.testing.assert_allclose(np.round(offset / (2 * np.pi)) * 2 * np.pi, offset, atol=1e-9)
    np.testing.assert_allclose(got - offset, angles, atol=1e-9)


def test_quaternion_hemisphere_continuity():
    q = random_quats(1)[0]
    seq = np.array([q, -q, q, -q * 0.999 + 0.001])
    seq /= np.linalg.norm(seq, axis=1, keepdims=True)
    fixed = rot.make_quaternions_continuous(seq)
    assert np.all(np.sum(fixed[1:] * fixed[:-1], axis=1) > 0)
    assert np.all(np.abs(np.sum(fixed * seq, axis=1)) > 0.999)


def test_slerp_matches_scipy_slerp():
    from scipy.spatial.transform import Slerp

    a, b = random_quats(1)[0], random_quats(1)[0]
    t = np.linspace(0, 1, 11)
    expected = Slerp([0, 1], Rotation.from_quat([a, b]))(t).as_quat()
    got = rot.slerp(np.broadcast_to(a, (11, 4)), np.broadcast_to(b, (11, 4)), t)
    assert np.all(np.abs(np.sum(expected * got, axis=1)) > 1 - 1e-10)


def test_sin_cos_from_the_half_tangent_matches_sin_and_cos():
    x = np.concatenate(
        [
            RNG.uniform(-4 * np.pi, 4 * np.pi, 200_000),
            np.array([0.0, -0.0, np.pi, -np.pi, np.pi / 2, 2 * np.pi, 1e-300]),
        ]
    )
    s, c = rot.sin_cos(x)
    # within a few ulp of libm's sin / cos (numpy's tan differs by CPU: SIMD or libm)
    assert np.abs(s - np.sin(x)).max() <= 1e-15
    assert np.abs(c - np.cos(x)).max() <= 1e-15
    s, c = rot.sin_cos(np.array([180.0, 90.0, -720.0]), np.pi / 180)
    np.testing.assert_allclose(s, [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(c, [-1, 0, 1], atol=1e-15)


@pytest.mark.parametrize("order", ORDERS)
def test_euler_parts_write_into_strided_views(order):
    degrees = RNG.uniform(-400, 400, size=(50, 6, 3))
    out = np.full((50, 7, 4), np.nan)
    columns = [degrees[..., k] for k in range(3)]
    rot.euler_to_quat_parts(
        columns, order, scale=np.pi / 360, out=[out[:, 1:, axis] for axis in range(4)]
    )
    assert np.isnan(out[:, 0]).all()
    expected = Rotation.from_euler(order, degrees.reshape(-1, 3), degrees=True).as_quat()
    got = out[:, 1:].reshape(-1, 4)
    assert np.abs(np.sum(expected * got, axis=1)).min() > 1 - 1e-13
    assert np.abs(np.sum(got * got, axis=1) - 1).max() < 1e-14  # unit without normalising


def test_matrix_to_quat_matches_scipy_in_every_branch_and_in_blocks():
    q = random_quats(30_000)  # more than one block
    q[:4] = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]  # each branch exactly
    m = Rotation.from_quat(q).as_matrix().reshape(100, 300, 3, 3)
    got = rot.matrix_to_quat(m).reshape(-1, 4)
    assert np.all(got[:, 3] >= 0)
    assert np.abs(np.abs(np.sum(got * q, axis=1)) - 1).max() < 1e-12
    # float32 matrices (ARKit's) are orthonormal to ~1e-7: the result is unit regardless
    got32 = rot.matrix_to_quat(m.astype(np.float32)).reshape(-1, 4)
    assert np.abs(np.einsum("ij,ij->i", got32, got32) - 1).max() < 1e-14
    assert np.abs(np.abs(np.sum(got32 * q, axis=1)) - 1).max() < 1e-6


@pytest.mark.parametrize(
    "shape_a, shape_b",
    [((20_000, 1), (20_000, 3)), ((), (20_000,)), ((1, 5), (9_000, 5)), ((9_000, 5), (5,))],
)
def test_blocked_quaternion_maths_matches_scipy_under_broadcasting(shape_a, shape_b):
    a = random_quats(int(np.prod(shape_a, dtype=int))).reshape(*shape_a, 4)
    b = random_quats(int(np.prod(shape_b, dtype=int))).reshape(*shape_b, 4)
    v = RNG.normal(size=(*shape_b, 3))
    full = np.broadcast_shapes(shape_a, shape_b)
    ra = Rotation.from_quat(np.broadcast_to(a, (*full, 4)).reshape(-1, 4).copy())
    rb = Rotation.from_quat(np.broadcast_to(b, (*full, 4)).reshape(-1, 4).copy())
    got = rot.quat_multiply(a, b)
    assert got.shape == (*full, 4)
    dots = np.abs(np.sum(got.reshape(-1, 4) * (ra * rb).as_quat(), axis=1))
    assert dots.min() > 1 - 1e-12
    moved = rot.quat_apply(a, v)
    assert moved.shape == (*full, 3)
    np.testing.assert_allclose(
        moved.reshape(-1, 3),
        ra.apply(np.broadcast_to(v, (*full, 3)).reshape(-1, 3).copy()),
        atol=1e-12,
    )
    np.testing.assert_allclose(rot.normalize(3.0 * b), b, atol=1e-15)


def test_matrix_to_quat_of_one_matrix():
    np.testing.assert_allclose(rot.matrix_to_quat(np.eye(3)), [0, 0, 0, 1])
    half_turn = np.diag([1.0, -1.0, -1.0])
    np.testing.assert_allclose(np.abs(rot.matrix_to_quat(half_turn)), [1, 0, 0, 0], atol=1e-15)
