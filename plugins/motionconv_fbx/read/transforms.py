"""The whole FBX transform chain, for every frame at once.

A node's local transform is ``T * Roff * Rp * Rpre * R * Rpost^-1 * Rp^-1 * Soff * Sp * S *
Sp^-1`` (translation, rotation offset and pivot, pre-rotation, the animated rotation in the
node's RotationOrder, post-rotation, scaling offset and pivot, scaling). Its parent's
scale reaches it as its InheritType says: RrSs (0) scales after rotating, RSrs (1) is the
plain product, Rrs (2) ignores the parent's own local scale. These are the rules of the
FBX SDK, which three.js's FBXLoader follows too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionconv.plugin_api import rotations as rot

from ..facts import AXIS, rotation_order


@dataclass
class NodeChannels:
    """One node's transform inputs: (F, 3) or (1, 3) arrays of translation, Euler degrees
    and scale, and its static offsets, pivots, pre/post-rotations, order and inheritance."""

    translation: np.ndarray
    rotation: np.ndarray
    scaling: np.ndarray
    pre_rotation: np.ndarray
    post_rotation: np.ndarray
    rotation_offset: np.ndarray
    rotation_pivot: np.ndarray
    scaling_offset: np.ndarray
    scaling_pivot: np.ndarray
    order: int = 0
    inherit: int = 0


def euler_matrices(degrees: np.ndarray, order: int) -> np.ndarray:
    """(..., 3, 3) matrices of FBX Euler angles (degrees by axis X, Y, Z) in ``order``:
    the first axis of the order is applied first, so it stands last in the product."""
    axes = rotation_order(order)
    radians = np.radians(np.asarray(degrees, dtype=np.float64))
    reordered = np.stack([radians[..., AXIS[a]] for a in axes[::-1]], axis=-1)
    return rot.euler_to_matrix(reordered, axes[::-1])


def world_transforms(
    parents: np.ndarray, nodes: list[NodeChannels], frames: int
) -> tuple[np.ndarray, np.ndarray]:
    """World linear parts (F, J, 3, 3) and positions (F, J, 3) of every node, parents
    first. Loops run over nodes; every step is one expression over all frames."""
    count = len(nodes)
    linear = np.empty((frames, count, 3, 3))
    position = np.empty((frames, count, 3))
    local_scale = np.empty((frames, count, 3))
    uniform = np.zeros(count, dtype=bool)  # world linear part is a rotation times a scale
    for j, n in enumerate(nodes):
        turn = (
            euler_matrices(n.pre_rotation, 0)
            @ euler_matrices(n.rotation, n.order)
            @ np.linalg.inv(euler_matrices(n.post_rotation, 0))
        )
        turn = np.broadcast_to(turn, (frames, 3, 3))
        scale = np.broadcast_to(n.scaling, (frames, 3))
        local_scale[:, j] = scale
        # The local translation with every pivot and offset (the matrix applied to 0).
        inner = n.scaling_offset + n.scaling_pivot - scale * n.scaling_pivot - n.rotation_pivot
        moved = n.translation + n.rotation_offset + n.rotation_pivot
        local_t = moved + np.einsum("fij,fj->fi", turn, inner)
        p = int(parents[j])
        even = bool(np.all(np.abs(scale - scale[:, :1]) <= 1e-9 * np.abs(scale[:, :1])))
        if p < 0:
            linear[:, j] = turn * scale[:, None, :]
            position[:, j] = np.broadcast_to(local_t, (frames, 3))
            uniform[j] = even
            continue
        parent = linear[:, p]
        uniform[j] = uniform[p] and even
        if uniform[p] or n.inherit == 1:
            # A parent scaled alike on every axis: the three rules agree but for Rrs,
            # which takes the parent's own scale back out.
            rs = parent @ turn
            if n.inherit == 2 and uniform[p]:
                own = local_scale[:, p, :1]
                rs = rs / np.where(np.abs(own) > 1e-300, own, 1.0)[:, :, None]
        else:
            norms = np.linalg.norm(parent, axis=1, keepdims=True)
            parent_turn = parent / np.maximum(norms, 1e-300)
            stretch = np.swapaxes(parent_turn, 1, 2) @ parent  # rotation^-1 * linear
            if n.inherit == 2:  # the parent's own local scale is not inherited
                own = np.where(np.abs(local_scale[:, p]) > 1e-300, local_scale[:, p], 1.0)
                stretch = stretch / own[:, None, :]
            rs = parent_turn @ turn @ stretch
        linear[:, j] = rs * scale[:, None, :]
        position[:, j] = position[:, p] + np.einsum("fij,fj->fi", parent, local_t)
    return linear, position


def euler_quaternions(degrees: np.ndarray, order: int) -> np.ndarray:
    """(..., 4) quaternions of FBX Euler angles, as ``euler_matrices``."""
    axes = rotation_order(order)
    radians = np.radians(np.asarray(degrees, dtype=np.float64))
    reordered = np.stack([radians[..., AXIS[a]] for a in axes[::-1]], axis=-1)
    flat = np.ascontiguousarray(reordered.reshape(-1, 3))
    return rot.euler_to_quat(flat, axes[::-1]).reshape(*reordered.shape[:-1], 4)


def evenly_scaled(nodes: list[NodeChannels]) -> bool:
    """Whether every node scales alike on its three axes (in every frame), so that world
    transforms are a rotation, a scale and a position: the common case, done with
    quaternions."""
    return all(
        np.all(np.abs(n.scaling - n.scaling[:, :1]) <= 1e-9 * np.abs(n.scaling[:, :1]))
        for n in nodes
    )


def local_quaternions(
    parents: np.ndarray, nodes: list[NodeChannels], frames: int
) -> tuple[np.ndarray, np.ndarray]:
    """For evenly scaled nodes, the model's joint-local rotations (F, J, 4) and
    translations (F, J, 3) straight from the chain: each node's pre-rotation, rotation and
    inverse post-rotation, its translation with pivots and offsets, times the scale its
    parent passes down (FBX's scale is baked into the offsets; the model has none). No
    world transform is composed: the same world results as ``world_transforms``."""
    count = len(nodes)
    passed = [np.ones(1)] * count  # the scale each node passes to its children (F,) or (1,)
    rotations, translations = [], []
    for j, n in enumerate(nodes):
        q = euler_quaternions(n.rotation, n.order)
        if np.any(n.pre_rotation):
            q = rot.quat_multiply(euler_quaternions(n.pre_rotation, 0), q)
        if np.any(n.post_rotation):
            q = rot.quat_multiply(q, rot.quat_conjugate(euler_quaternions(n.post_rotation, 0)))
        scale = n.scaling[:, 0]
        t = n.translation + n.rotation_offset + n.rotation_pivot
        inner = n.scaling_offset + n.scaling_pivot - scale[:, None] * n.scaling_pivot
        inner = inner - n.rotation_pivot
        if np.any(inner):
            t = t + rot.quat_apply(q, np.broadcast_to(inner, (len(q), 3)))
        p = int(parents[j])
        above = passed[p] if p >= 0 else np.ones(1)
        # The translation lies in the parent's space, its whole scale included, whatever
        # the inheritance: Rrs (Maya's segment scale compensation) takes the parent's own
        # local scale out of what the node passes down, not out of where it stands.
        moved_by = above
        if p >= 0 and n.inherit == 2:
            own = nodes[p].scaling[:, 0]
            above = above / np.where(np.abs(own) > 1e-300, own, 1.0)
        passed[j] = above * scale
        rotations.append(np.broadcast_to(q, (frames, 4)))
        translations.append(np.broadcast_to(t * moved_by[:, None], (frames, 3)))
    return np.stack(rotations, axis=1), np.stack(translations, axis=1)
