"""A simple bone-visualisation mesh for writers whose viewers need geometry (USD, glTF).

One six-sided solid per bone, built with trimesh, which is imported only when called.
"""

from __future__ import annotations

import numpy as np

from . import ops
from . import rotations as rot
from .model import Skeleton


def bone_mesh(skeleton: Skeleton) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices (V, 3) in the rest pose's world space, triangles (T, 3), and the joint each
    vertex is rigidly bound to (V,). A bone runs from a joint to each child and tip; its
    width is a tenth of its length (at least a millimetre)."""
    import trimesh

    rest_rot, rest_pos = ops.rest_world(skeleton)
    segments: list[tuple[int, np.ndarray, np.ndarray]] = []
    for j, p in enumerate(skeleton.parents):
        if p >= 0:
            segments.append((int(p), rest_pos[p], rest_pos[j]))
    for p, off in zip(skeleton.tip_parents, skeleton.tip_offsets):
        segments.append((int(p), rest_pos[p], rest_pos[p] + rot.quat_apply(rest_rot[p], off)))
    height = max(ops.skeleton_height(skeleton), 1e-6)
    meshes, owners = [], []
    for joint, a, b in segments:
        length = float(np.linalg.norm(b - a))
        if length < 1e-6 * height:
            continue
        solid = trimesh.creation.cylinder(radius=max(0.1 * length, 1e-3 * height) / 2,
                                          segment=[a, b], sections=6)
        meshes.append(solid)
        owners.append(np.full(len(solid.vertices), joint, dtype=np.int64))
    if not meshes:  # a single joint: a small box at it
        solid = trimesh.creation.box(extents=[0.05 * height or 0.05] * 3)
        solid.apply_translation(rest_pos[0])
        meshes, owners = [solid], [np.zeros(len(solid.vertices), dtype=np.int64)]
    merged = trimesh.util.concatenate(meshes)
    return (np.asarray(merged.vertices, dtype=np.float64), np.asarray(merged.faces),
            np.concatenate(owners))
