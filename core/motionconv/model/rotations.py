"""Vectorised rotation maths: quaternions (x, y, z, w), 3x3 matrices, Euler angles.

Every function takes arrays of any leading shape ``(...)`` and works on all of them
at once. Euler orders are strings of three distinct axes such as ``"ZXY"``, meaning the
matrix ``Rz(a0) @ Rx(a1) @ Ry(a2)`` (intrinsic rotations, as BVH channel lists are
written); angles are in radians unless a function says otherwise.
"""

from __future__ import annotations

import math

import numpy as np

from .blocks import map_blocks, rows_per_block

EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
_AXIS = {"X": 0, "Y": 1, "Z": 2}


def identity_quaternions(shape: tuple[int, ...] = ()) -> np.ndarray:
    """Unit quaternions (0, 0, 0, 1) of the given leading shape."""
    q = np.zeros((*shape, 4))
    q[..., 3] = 1.0
    return q


def _in_blocks(kernel, tails: tuple[int, ...], *arrays: np.ndarray) -> np.ndarray:
    """``kernel(*arrays)`` over cache-sized blocks of the first broadcast axis (see
    ``motionconv.blocks``). ``tails`` gives each input's number of trailing (per-item)
    axes; inputs that broadcast along the first axis are passed whole."""
    arrays = tuple(np.asarray(a, dtype=np.float64) for a in arrays)
    leads = [a.shape[: a.ndim - t] for a, t in zip(arrays, tails)]
    lead = leads[0] if all(shape == leads[0] for shape in leads) else np.broadcast_shapes(*leads)
    if not lead:
        return kernel(*arrays)
    rows = rows_per_block(math.prod(lead[1:]))
    if lead[0] <= rows:
        return kernel(*arrays)
    whole = tuple(len(shape) != len(lead) or shape[0] == 1 for shape in leads)
    return map_blocks(kernel, *arrays, rows=rows, whole=whole)


def normalize(q: np.ndarray) -> np.ndarray:
    """Scale quaternions to unit length."""
    return _in_blocks(_normalize, (1,), q)


def _normalize(q: np.ndarray) -> np.ndarray:
    return q / np.sqrt(np.einsum("...i,...i->...", q, q))[..., None]


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """The inverse of unit quaternions."""
    out = np.array(q, dtype=np.float64, copy=True)
    out[..., :3] *= -1.0
    return out


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` (apply b first, then a)."""
    return _in_blocks(_quat_multiply, (1, 1), a, b)


def _stack_last(parts: list[np.ndarray]) -> np.ndarray:
    """``np.stack(parts, axis=-1)`` for parts of one shape, without its overhead (these
    kernels run on small arrays many times)."""
    out = np.empty((*np.shape(parts[0]), len(parts)))
    for i, part in enumerate(parts):
        out[..., i] = part
    return out


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` of 3-vectors (..., 3), broadcast, without its overhead."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return _stack_last(np.broadcast_arrays(ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx))


def _quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return _stack_last(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ]
    )


def quat_apply(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v`` (..., 3) by unit quaternions ``q`` (..., 4)."""
    return _in_blocks(_quat_apply, (1, 1), q, v)


def _quat_apply(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    vx, vy, vz = v[..., 0], v[..., 1], v[..., 2]
    tx = 2.0 * (y * vz - z * vy)  # t = 2 u x v;  v' = v + w t + u x t
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return _stack_last(
        [
            vx + w * tx + (y * tz - z * ty),
            vy + w * ty + (z * tx - x * tz),
            vz + w * tz + (x * ty - y * tx),
        ]
    )


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) to rotation matrices (..., 3, 3)."""
    q = np.asarray(q, dtype=np.float64)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    m = _stack_last(
        [
            1 - 2 * (yy + zz),
            2 * (xy - wz),
            2 * (xz + wy),
            2 * (xy + wz),
            1 - 2 * (xx + zz),
            2 * (yz - wx),
            2 * (xz - wy),
            2 * (yz + wx),
            1 - 2 * (xx + yy),
        ]
    )
    return m.reshape(*m.shape[:-1], 3, 3)


def transform_matrices(q: np.ndarray, t: np.ndarray) -> np.ndarray:
    """4x4 matrices (..., 4, 4) of ``T @ R`` (column vectors: translation in the last column).

    Their transposes, flattened, are the column-major 16 numbers of ARKit's simd_float4x4 and
    glTF, and the row-vector matrices USD stores.
    """
    m = np.zeros((*np.shape(q)[:-1], 4, 4))
    m[..., :3, :3] = quat_to_matrix(q)
    m[..., :3, 3] = t
    m[..., 3, 3] = 1.0
    return m


def column_major(q: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``T @ R`` as 16 numbers (..., 16) in column-major order (ARKit, glTF)."""
    m = transform_matrices(q, t)
    return np.swapaxes(m, -1, -2).reshape(*m.shape[:-2], 16)


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) to unit quaternions (w >= 0), stable at every angle.

    Shepperd's method: for each matrix the largest of 4w^2, 4x^2, 4y^2, 4z^2 (from the
    diagonal) picks the row of numerators (that value and three sums or differences of
    off-diagonal entries) which is proportional to the quaternion without a small factor;
    normalising it gives the quaternion. Float32 data (orthonormal to ~1e-7 only) comes out
    unit all the same. Large inputs go in cache-sized blocks.
    """
    m = np.asarray(m, dtype=np.float64)
    shape = m.shape[:-2]
    if shape:
        rows = rows_per_block(int(np.prod(shape[1:], dtype=np.int64)))
        if shape[0] > rows:
            return map_blocks(_matrix_to_quat, m, rows=rows)
    return _matrix_to_quat(m)


def _matrix_to_quat(m: np.ndarray) -> np.ndarray:
    shape = m.shape[:-2]
    m00, m01, m02 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    m10, m11, m12 = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    m20, m21, m22 = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    tw, tx = 1.0 + m00 + m11 + m22, 1.0 + m00 - m11 - m22  # 4w^2, 4x^2
    ty, tz = 1.0 - m00 + m11 - m22, 1.0 - m00 - m11 + m22  # 4y^2, 4z^2
    is_w = (tw >= tx) & (tw >= ty) & (tw >= tz)
    is_x = (tx >= ty) & (tx >= tz)  # where not is_w
    is_y = ty >= tz  # where neither

    def pick(w_row, x_row, y_row, z_row):
        return np.where(is_w, w_row, np.where(is_x, x_row, np.where(is_y, y_row, z_row)))

    d0, d1, d2 = m21 - m12, m02 - m20, m10 - m01  # 4wx, 4wy, 4wz
    s01, s02, s12 = m01 + m10, m02 + m20, m12 + m21  # 4xy, 4xz, 4yz
    parts = (
        pick(d0, tx, s01, s02),
        pick(d1, s01, ty, s12),  # x, y
        pick(d2, s02, s12, tz),
        pick(tw, d0, d1, d2),
    )  # z, w
    norm = np.asarray(parts[0] * parts[0])  # (an array also for a single matrix)
    for part in parts[1:]:
        norm += part * part
    np.sqrt(norm, out=norm)
    np.divide(np.where(parts[3] < 0, -1.0, 1.0), norm, out=norm)  # and the w >= 0 sign
    q = np.empty((*shape, 4))
    for c, part in enumerate(parts):
        np.multiply(part, norm, out=q[..., c])
    return q


def sin_cos(angle: np.ndarray, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Sine and cosine of ``angle * scale`` (radians) from one tangent of its half.

    numpy's float64 ``tan`` is vectorised (SIMD) where ``sin`` and ``cos`` are not, which
    makes ``t = tan(x / 2); sin = 2t / (1 + t^2); cos = 2 / (1 + t^2) - 1`` several times
    faster than the two calls, and as exact (within an ulp or two of ``sin`` / ``cos``, for
    any argument: near the tangent's pole the fractions stay well conditioned).
    """
    return _sin_cos_from_half(np.multiply(angle, 0.5 * scale, dtype=np.float64))


def _sin_cos_from_half(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``sin_cos`` of ``2 t``, overwriting ``t`` (callers batch several angles in one)."""
    np.tan(t, out=t)
    two_over = t * t
    two_over += 1.0
    np.divide(2.0, two_over, out=two_over)  # 2 / (1 + t^2)
    t *= two_over  # sin = 2t / (1 + t^2)
    two_over -= 1.0  # cos = (1 - t^2) / (1 + t^2) = 2 / (1 + t^2) - 1
    return t, two_over


def axis_angle_to_quat(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Quaternions for rotations by ``angle`` (radians) about unit ``axis`` vectors."""
    axis = np.asarray(axis, dtype=np.float64)
    half = 0.5 * np.asarray(angle, dtype=np.float64)[..., None]
    return np.concatenate([axis * np.sin(half), np.cos(half)], axis=-1)


def _check_order(order: str) -> str:
    order = order.upper()
    if len(order) != 3 or set(order) != {"X", "Y", "Z"}:
        raise ValueError(f"rotation order must be one of {', '.join(EULER_ORDERS)}, not {order!r}")
    return order


def axis_rotation_matrices(axis: str, angle: np.ndarray) -> np.ndarray:
    """Matrices (..., 3, 3) of rotations by ``angle`` radians about one named axis."""
    angle = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(angle), np.zeros_like(angle)
    if axis == "X":
        rows = [one, zero, zero, zero, c, -s, zero, s, c]
    elif axis == "Y":
        rows = [c, zero, s, zero, one, zero, -s, zero, c]
    else:
        rows = [c, -s, zero, s, c, zero, zero, zero, one]
    return np.stack(rows, axis=-1).reshape(*angle.shape, 3, 3)


def euler_to_matrix(angles: np.ndarray, order: str) -> np.ndarray:
    """Euler angles (..., 3), radians, listed in ``order``, to matrices (..., 3, 3)."""
    order = _check_order(order)
    angles = np.asarray(angles, dtype=np.float64)
    m = axis_rotation_matrices(order[0], angles[..., 0])
    m = m @ axis_rotation_matrices(order[1], angles[..., 1])
    return m @ axis_rotation_matrices(order[2], angles[..., 2])


def euler_to_quat(angles: np.ndarray, order: str) -> np.ndarray:
    """Euler angles (..., 3), radians, listed in ``order``, to unit quaternions.

    Closed form of ``q_i(a) q_j(b) q_k(c)`` from half-angle sines and cosines (a dozen
    multiplications per rotation instead of two general quaternion products).
    """
    angles = np.asarray(angles, dtype=np.float64)
    return np.stack(euler_to_quat_parts(np.moveaxis(angles, -1, 0) * 0.5, order), axis=-1)


def euler_to_quat_parts(
    half, order: str, *, scale: float = 1.0, out: list[np.ndarray] | None = None
) -> list[np.ndarray]:
    """``euler_to_quat`` on half angles given axis-first (three arrays, or one (3, ...)
    array; each times ``scale`` is in radians, so a reader can pass degrees); returns the
    x, y, z, w components as separate arrays, or writes them into the four arrays ``out``
    (callers place them in strided views without an extra copy)."""
    order = _check_order(order)
    i, j, k = (_AXIS[a] for a in order)
    forward = (j - i) % 3 == 1  # an even permutation of XYZ: eps = +1
    shape = np.broadcast_shapes(*(np.shape(h) for h in half))
    quarter = np.empty((3, *shape))  # the three axes in one array: a third of the calls
    for axis in range(3):
        np.multiply(half[axis], 0.5 * scale, out=quarter[axis])
    (s0, s1, s2), (c0, c1, c2) = _sin_cos_from_half(quarter)
    c1c2, s1s2, s1c2, c1s2 = c0 * c1, s0 * s1, s0 * c1, c0 * s1
    if out is None:
        out = [np.empty_like(c1c2) for _ in range(4)]
    first, second = np.empty_like(c1c2), np.empty_like(c1c2)

    def product_sum(target: np.ndarray, a, b, c, d, plus: bool) -> None:  # a b +- c d
        np.multiply(a, b, out=first)
        np.multiply(c, d, out=second)
        (np.add if plus else np.subtract)(first, second, out=target)  # one pass over target

    product_sum(out[i], c2, s1c2, s2, c1s2, forward)  # c2 s1c2 + eps s2 c1s2
    product_sum(out[j], c2, c1s2, s2, s1c2, not forward)  # c2 c1s2 - eps s2 s1c2
    product_sum(out[k], s2, c1c2, c2, s1s2, forward)  # s2 c1c2 + eps c2 s1s2
    product_sum(out[3], c2, c1c2, s2, s1s2, not forward)  # c2 c1c2 - eps s2 s1s2
    return out


_GIMBAL_EPS = 1e-9


def matrix_to_euler(m: np.ndarray, order: str) -> np.ndarray:
    """Rotation matrices (..., 3, 3) to Euler angles (..., 3) in ``order``, radians.

    The middle angle lies in [-pi/2, pi/2]. At gimbal lock (middle angle at +-90 degrees)
    the first and last angles are not separable: the last is set to 0 and the first
    carries the whole rotation about the shared axis, so the matrix is reproduced exactly.
    """
    order = _check_order(order)
    i, j, k = (_AXIS[a] for a in order)
    sign = 1.0 if (j - i) % 3 == 1 else -1.0  # cyclic orders XYZ, YZX, ZXY
    m = np.asarray(m, dtype=np.float64)
    r_ik = np.clip(sign * m[..., i, k], -1.0, 1.0)
    cos_b = np.hypot(m[..., i, i], m[..., i, j])
    b = np.arctan2(r_ik, cos_b)
    a = np.arctan2(-sign * m[..., j, k], m[..., k, k])
    c = np.arctan2(-sign * m[..., i, j], m[..., i, i])
    locked = cos_b < _GIMBAL_EPS
    if np.any(locked):
        a_locked = np.arctan2(sign * m[..., k, j], m[..., j, j])
        a = np.where(locked, a_locked, a)
        c = np.where(locked, 0.0, c)
    return np.stack([a, b, c], axis=-1)


def _entry(comp: list[np.ndarray], a: int, b: int) -> np.ndarray:
    """One rotation-matrix entry R[a, b] straight from quaternion components x, y, z, w."""
    w = comp[3]
    if a == b:
        o1, o2 = [c for c in range(3) if c != a]
        return 1.0 - 2.0 * (comp[o1] * comp[o1] + comp[o2] * comp[o2])
    c = 3 - a - b
    sign = 1.0 if (b - a) % 3 == 1 else -1.0  # R[0,1] = 2(xy - wz), R[1,0] = 2(xy + wz)
    return 2.0 * (comp[a] * comp[b] - sign * w * comp[c])


def quat_to_euler(q: np.ndarray, order: str) -> np.ndarray:
    """Unit quaternions to Euler angles (radians) in ``order``; see matrix_to_euler.

    Computes only the matrix entries the decomposition reads, from contiguous components.
    """
    q = np.asarray(q, dtype=np.float64)
    return np.stack(quat_to_euler_parts([q[..., n] for n in range(4)], order), axis=-1)


def quat_to_euler_parts(comp: list[np.ndarray], order: str) -> tuple[np.ndarray, ...]:
    """``quat_to_euler`` on the x, y, z, w components as separate arrays; returns the
    three angles as separate arrays (no interleaved copies for callers that scatter)."""
    order = _check_order(order)
    i, j, k = (_AXIS[a] for a in order)
    sign = 1.0 if (j - i) % 3 == 1 else -1.0
    comp = [np.ascontiguousarray(c, dtype=np.float64) for c in comp]
    r_ik = np.clip(sign * _entry(comp, i, k), -1.0, 1.0)
    r_ii, r_ij = _entry(comp, i, i), _entry(comp, i, j)
    cos_b = np.hypot(r_ii, r_ij)
    b = np.arctan2(r_ik, cos_b)
    a = np.arctan2(-sign * _entry(comp, j, k), _entry(comp, k, k))
    c = np.arctan2(-sign * r_ij, r_ii)
    locked = cos_b < _GIMBAL_EPS
    if np.any(locked):
        a_locked = np.arctan2(sign * _entry(comp, k, j), _entry(comp, j, j))
        a = np.where(locked, a_locked, a)
        c = np.where(locked, 0.0, c)
    return a, b, c


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angles folded into [-pi, pi]."""
    return angle - (2 * np.pi) * np.round(angle * (1 / (2 * np.pi)))


def make_euler_continuous(angles: np.ndarray, axis: int = 0) -> np.ndarray:
    """Choose, frame by frame, the Euler solution closest to the previous frame.

    Every Tait-Bryan rotation has two solutions, ``(a, b, c)`` and
    ``(a + pi, pi - b, c + pi)``, each up to full turns. Along ``axis`` (frames) this
    picks the branch that continues the previous frame (a flip decided from pairwise
    distances and accumulated with a cumulative sum, so no Python loop over frames)
    and then adds whole turns, so consecutive frames never jump by a turn.
    """
    angles = np.moveaxis(np.asarray(angles, dtype=np.float64), axis, 0)
    parts = euler_continuous_parts(angles[..., 0], angles[..., 1], angles[..., 2])
    return np.moveaxis(np.stack(parts, axis=-1), 0, axis)


def euler_continuous_parts(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, anchored: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``make_euler_continuous`` on the three angles as separate (frames, ...) arrays.

    ``anchored``: the first frame is an already continuous frame carried over from the
    previous block and is kept exactly, so blocks of one long take join seamlessly.
    """
    if a.shape[0] < 2:
        return (a.copy(), b.copy(), c.copy()) if anchored else (_wrap(a), b.copy(), _wrap(c))
    da = _wrap(np.diff(a, axis=0))
    db = np.diff(b, axis=0)
    dc = _wrap(np.diff(c, axis=0))
    same = np.abs(da) + np.abs(db) + np.abs(dc)
    # Distance from the previous frame to this frame's other solution.
    other = (
        np.abs(_wrap(da + np.pi))
        + np.abs(_wrap(np.pi - b[1:] - b[:-1]))
        + np.abs(_wrap(dc + np.pi))
    )
    branch = np.zeros(a.shape, dtype=bool)
    branch[1:] = (np.cumsum(other < same - 1e-12, axis=0) & 1).astype(bool)
    out = []
    for values, flipped in ((a, a + np.pi), (b, np.pi - b), (c, c + np.pi)):
        chosen = np.where(branch, flipped, values)
        if not anchored:
            chosen[0] = _wrap(chosen[0])  # start within [-pi, pi], then remove full turns
        turns = np.round(np.diff(chosen, axis=0) * (1 / (2 * np.pi)))
        chosen[1:] -= (2 * np.pi) * np.cumsum(turns, axis=0)
        out.append(chosen)
    return out[0], out[1], out[2]


def make_quaternions_continuous(q: np.ndarray, axis: int = 0, dtype=np.float64) -> np.ndarray:
    """Flip signs along ``axis`` so consecutive quaternions lie in the same hemisphere
    (returned as ``dtype``: writers of float32 files get them in the same pass)."""
    q = np.moveaxis(np.asarray(q, dtype=np.float64), axis, 0)
    if q.shape[0] < 2:
        return np.moveaxis(q.astype(dtype), 0, axis)
    flips = np.empty(q.shape[:-1], dtype=np.int8)
    flips[0] = 0
    np.less(np.einsum("...i,...i->...", q[1:], q[:-1]), 0, out=flips[1:], casting="unsafe")
    np.bitwise_xor.accumulate(flips, axis=0, out=flips)  # odd number of flips so far
    sign = 1.0 - 2.0 * flips
    return np.moveaxis(np.multiply(q, sign[..., None], dtype=dtype), 0, axis)


def slerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical interpolation between unit quaternions along the shorter arc."""
    t = np.asarray(t, dtype=np.float64)
    return _in_blocks(_slerp, (1, 1, 0), a, b, t)


def _slerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    dot = np.einsum("...i,...i->...", a, b)
    sign = np.where(dot < 0, -1.0, 1.0)
    dot = np.minimum(np.abs(dot), 1.0)
    theta = np.arccos(dot)
    sin_theta = sin_cos(theta)[0]
    near = sin_theta < 1e-8
    t = np.broadcast_to(t, theta.shape)
    inverse = 1.0 / np.where(near, 1.0, sin_theta)
    wa = np.where(near, 1.0 - t, sin_cos((1.0 - t) * theta)[0] * inverse)
    wb = np.where(near, t, sin_cos(t * theta)[0] * inverse) * sign
    return _normalize(wa[..., None] * a + wb[..., None] * b)


def unit(v: np.ndarray) -> np.ndarray:
    """Vectors (..., 3) scaled to length 1 (zero vectors stay zero)."""
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-300)


def quat_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle (radians) of the rotation taking ``b`` to ``a``."""
    dot = np.abs(np.sum(np.asarray(a) * np.asarray(b), axis=-1))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))


def shortest_arc(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation (..., 4) turning direction ``a`` onto direction ``b`` (half a
    turn about an axis across ``a`` when they are opposite)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    a = a / np.maximum(np.linalg.norm(a, axis=-1, keepdims=True), 1e-300)
    b = b / np.maximum(np.linalg.norm(b, axis=-1, keepdims=True), 1e-300)
    a, b = np.broadcast_arrays(a, b)
    q = np.concatenate([cross(a, b), 1.0 + np.sum(a * b, axis=-1, keepdims=True)], axis=-1)
    opposite = q[..., 3] < 1e-9
    if opposite.any():
        helper = np.where(np.abs(a[..., :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
        across = cross(a, helper)
        across /= np.maximum(np.linalg.norm(across, axis=-1, keepdims=True), 1e-300)
        q[opposite] = np.concatenate([across, np.zeros(a.shape[:-1] + (1,))], axis=-1)[opposite]
    return normalize(q)
