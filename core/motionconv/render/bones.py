"""A simple bone-visualisation mesh for writers whose viewers need geometry (USD, glTF).

One six-sided solid per bone, built with trimesh, which is imported only when called.
"""

from __future__ import annotations

import numpy as np

from ..model import Skeleton, ops
from ..model import rotations as rot


def _template():
    """A six-sided solid of radius 1 from z = 0 to z = 1 (made by trimesh, once)."""
    import trimesh  # lazy: optional (usd and gltf extras), and every plugin imports this

    solid = trimesh.creation.cylinder(radius=1.0, segment=[[0, 0, 0], [0, 0, 1]], sections=6)
    return np.asarray(solid.vertices, dtype=np.float64), np.asarray(solid.faces)


def _rotation_from_z(direction: np.ndarray) -> np.ndarray:
    """Quaternions (B, 4) turning +Z onto each unit direction (B, 3)."""
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(np.broadcast_to(z, direction.shape), direction)
    w = 1.0 + direction @ z
    q = np.concatenate([axis, w[:, None]], axis=1)
    opposite = w < 1e-9  # pointing along -Z: half a turn about X
    q[opposite] = [1.0, 0.0, 0.0, 0.0]
    return rot.normalize(q)


def bone_mesh(
    skeleton: Skeleton, rest_world: tuple[np.ndarray, np.ndarray] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices (V, 3) in the rest pose's world space, triangles (T, 3), and the joint each
    vertex is rigidly bound to (V,). A bone runs from a joint to each child and tip; its
    width is a tenth of its length (at least a thousandth of the skeleton's height).
    ``rest_world`` is ``ops.rest_world(skeleton)`` when the caller has it already."""
    rest_rot, rest_pos = rest_world if rest_world is not None else ops.rest_world(skeleton)
    child = np.flatnonzero(skeleton.parents >= 0)
    owner = np.concatenate([skeleton.parents[child], skeleton.tip_parents]).astype(np.int64)
    start = rest_pos[owner]
    tips = rest_pos[skeleton.tip_parents] + rot.quat_apply(
        rest_rot[skeleton.tip_parents], skeleton.tip_offsets
    )
    end = np.concatenate([rest_pos[child], tips])
    height = max(float(np.max(np.ptp(np.concatenate([rest_pos, tips]), axis=0))), 1e-6)
    length = np.linalg.norm(end - start, axis=1)
    keep = length >= 1e-6 * height
    template_v, template_f = _template()
    if not keep.any():  # a single joint (or only zero-length bones): a small cube-like solid
        owner = np.zeros(1, dtype=np.int64)
        start = rest_pos[:1] - [0.0, 0.0, 0.025 * height]
        end, length, keep = (
            start + [0.0, 0.0, 0.05 * height],
            np.array([0.05 * height]),
            np.array([True]),
        )
    owner, start, end, length = owner[keep], start[keep], end[keep], length[keep]
    radius = np.maximum(0.05 * length, 5e-4 * height)
    q = _rotation_from_z((end - start) / length[:, None])
    local = template_v[None] * np.stack([radius, radius, length], axis=1)[:, None, :]
    vertices = start[:, None, :] + rot.quat_apply(q[:, None, :], local)
    count = len(template_v)
    faces = template_f[None] + (np.arange(len(owner)) * count)[:, None, None]
    return (vertices.reshape(-1, 3), faces.reshape(-1, 3), np.repeat(owner, count))
