"""Operations on a Motion: forward kinematics, rest rebasing, joint subsets, units,
axes and resampling. Each is vectorised over all frames; loops run over skeleton
depth levels and cache-sized blocks of frames (``motionconv.blocks``), never over frames.
"""

from __future__ import annotations

import functools
import weakref

import numpy as np

from ..errors import ModelError
from . import rotations as rot
from .blocks import map_blocks, rows_per_block
from .motion import Motion, Skeleton
from .sampling import weights

# Length units a file may use, in metres. "cmu": the CMU motion database's ASF unit
# (1/0.45 inch), kept by its widely used BVH conversions.
UNIT_METRES = {"m": 1.0, "dm": 0.1, "cm": 0.01, "mm": 0.001, "in": 0.0254, "cmu": 0.0254 / 0.45}


def _depth_levels(parents: np.ndarray) -> list[np.ndarray]:
    """Joint indices grouped by depth, roots first (parents precede children)."""
    depth = np.zeros(len(parents), dtype=np.int64)
    for j, p in enumerate(parents):
        if p >= 0:
            depth[j] = depth[p] + 1
    order = np.argsort(depth, kind="stable")
    bounds = np.flatnonzero(np.diff(depth[order])) + 1
    return np.split(order, bounds)


def compose_world(
    parents: np.ndarray, local_rot: np.ndarray, local_pos: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World rotations and positions from local ones (joint axis is -2 / -2).

    Many frames (a leading axis) are composed in blocks of frames: each depth level
    gathers its parents' world transforms, and on a long take whole-array gathers would
    stream through main memory once per level.
    """
    local_rot = np.asarray(local_rot, dtype=np.float64)
    local_pos = np.asarray(local_pos, dtype=np.float64)
    compose = functools.partial(_compose_levels, parents, _depth_levels(parents))
    if local_rot.ndim == 3 and local_rot.shape[:2] == local_pos.shape[:2]:
        return map_blocks(compose, local_rot, local_pos, rows=rows_per_block(local_rot.shape[1]))
    return compose(local_rot, local_pos)


def _compose_levels(
    parents: np.ndarray, levels: list[np.ndarray], local_rot: np.ndarray, local_pos: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    world_rot = np.empty_like(local_rot)
    world_pos = np.empty_like(local_pos)
    for level in levels:
        par = parents[level]
        if par[0] < 0:  # the depth-0 level holds exactly the roots
            world_rot[..., level, :] = local_rot[..., level, :]
            world_pos[..., level, :] = local_pos[..., level, :]
            continue
        pr = world_rot[..., par, :]
        world_pos[..., level, :] = world_pos[..., par, :] + rot.quat_apply(
            pr, local_pos[..., level, :]
        )
        world_rot[..., level, :] = rot.quat_multiply(pr, local_rot[..., level, :])
    return world_rot, world_pos


def local_from_world(
    parents: np.ndarray, world_rot: np.ndarray, world_pos: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Local rotations and translations from world ones: inverse(parent) x joint."""
    parents = np.asarray(parents)
    has_parent = parents >= 0
    safe = np.where(has_parent, parents, 0)
    parent_rot = np.where(has_parent[:, None], world_rot[..., safe, :], rot.identity_quaternions())
    parent_pos = np.where(has_parent[:, None], world_pos[..., safe, :], 0.0)
    inv = rot.quat_conjugate(parent_rot)
    local_rot = rot.normalize(rot.quat_multiply(inv, world_rot))
    local_pos = rot.quat_apply(inv, world_pos - parent_pos)
    return local_rot, local_pos


_REST_WORLD: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def rest_world(skeleton: Skeleton) -> tuple[np.ndarray, np.ndarray]:
    """World rotations (J, 4) and positions (J, 3) of the rest pose (read-only arrays,
    composed once per skeleton: a skeleton never changes, and a retarget asks often)."""
    found = _REST_WORLD.get(skeleton)
    if found is None:
        found = compose_world(skeleton.parents, skeleton.rest_rotations, skeleton.rest_translations)
        for array in found:
            array.setflags(write=False)
        _REST_WORLD[skeleton] = found
    return found


def forward_kinematics(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """World positions (F, J, 3) and rotations (F, J, 4) of every joint at every frame."""
    world_rot, world_pos = compose_world(
        motion.skeleton.parents, motion.rotations, motion.translations
    )
    return world_pos, world_rot


def world_positions_of(
    parents: np.ndarray, rotations: np.ndarray, translations: np.ndarray, joints: list[int]
) -> np.ndarray:
    """World positions (F, len(joints), 3) of some joints, composing only their chains."""
    chain, sub_parents, remap = joint_chain(parents, joints)
    _, pos = compose_world(sub_parents, rotations[:, chain], translations[:, chain])
    return pos[:, remap[np.asarray(joints, dtype=np.int64)]]


def joint_chain(parents: np.ndarray, joints) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The joints and all their ancestors (sorted, so parents come first), their parents
    within that chain, and each original joint's index in it (-1 if not in it)."""
    needed: set[int] = set()
    for j in joints:
        j = int(j)
        while j >= 0 and j not in needed:
            needed.add(j)
            j = int(parents[j])
    chain = np.array(sorted(needed), dtype=np.int64)
    remap = np.full(len(parents), -1, dtype=np.int64)
    remap[chain] = np.arange(chain.size)
    sub_parents = np.where(parents[chain] >= 0, remap[np.maximum(parents[chain], 0)], -1)
    return chain, sub_parents, remap


def tip_world_positions(motion: Motion, world_pos: np.ndarray, world_rot: np.ndarray) -> np.ndarray:
    """World positions (F, K, 3) of the skeleton's tips (End Sites)."""
    sk = motion.skeleton
    return world_pos[:, sk.tip_parents] + rot.quat_apply(
        world_rot[:, sk.tip_parents], sk.tip_offsets
    )


def _rest_points(skeleton: Skeleton) -> np.ndarray:
    """World positions of every joint and tip (End Site) in the rest pose."""
    wr, wp = rest_world(skeleton)
    if not skeleton.tip_parents.size:
        return wp
    tips = wp[skeleton.tip_parents] + rot.quat_apply(wr[skeleton.tip_parents], skeleton.tip_offsets)
    return np.concatenate([wp, tips])


def skeleton_height(skeleton: Skeleton) -> float:
    """The largest extent of the rest pose (joints and tips), in the model's units."""
    return float(np.max(np.ptp(_rest_points(skeleton), axis=0)))


def standing_height(skeleton: Skeleton) -> float:
    """The rest pose's extent along +Y (joints and tips), in the model's units: how tall
    the figure stands when its rest pose stands."""
    return float(np.ptp(_rest_points(skeleton)[:, 1]))


def figure_height(motion: Motion, most_frames: int = 512) -> float:
    """How tall the figure stands as it moves: the median over frames of its extent along
    +Y (joints and tips), so a rig whose rest pose lies down or folds up (Rokoko's) still
    measures its performer. Up to ``most_frames`` frames, evenly spread, are measured; a
    motion without frames measures its rest pose."""
    if motion.frame_count == 0:
        return standing_height(motion.skeleton)
    sk = motion.skeleton
    pick = np.unique(np.linspace(0, motion.frame_count - 1, most_frames).astype(np.int64))
    wrot, pos = compose_world(sk.parents, motion.rotations[pick], motion.translations[pick])
    heights = pos[..., 1]
    if sk.tip_parents.size:
        tips = pos[:, sk.tip_parents] + rot.quat_apply(wrot[:, sk.tip_parents], sk.tip_offsets)
        heights = np.concatenate([heights, tips[..., 1]], axis=1)
    return float(np.median(np.ptp(heights, axis=1)))


def subtree_mask(skeleton: Skeleton, joints) -> np.ndarray:
    """(J,) True for ``joints`` and every joint below them."""
    below = np.zeros(skeleton.joint_count, dtype=bool)
    below[joints] = True
    for j, p in enumerate(skeleton.parents):  # parents first: one pass marks the subtrees
        if p >= 0 and below[p]:
            below[j] = True
    return below


def lowest_under(motion: Motion, joints: list[int]) -> np.ndarray:
    """(F,) the height of the lowest point (joint or end site) at or under ``joints``, per
    frame, composing only the chains that lead there."""
    sk = motion.skeleton
    below = subtree_mask(sk, joints)
    marked = list(np.flatnonzero(below))
    tips = [k for k, p in enumerate(sk.tip_parents) if below[p]]
    needed = sorted(set(marked) | {int(sk.tip_parents[k]) for k in tips})
    chain, sub_parents, remap = joint_chain(sk.parents, needed)
    world_rot, world_pos = compose_world(
        sub_parents, motion.rotations[:, chain], motion.translations[:, chain]
    )
    heights = [world_pos[:, remap[marked], 1]]
    if tips:
        at = remap[sk.tip_parents[tips]]
        ends = world_pos[:, at] + rot.quat_apply(world_rot[:, at], sk.tip_offsets[tips])
        heights.append(ends[..., 1])
    return np.concatenate(heights, axis=1).min(axis=1)


def translation_deviation(motion: Motion) -> np.ndarray:
    """(J,) the largest distance, on any axis and frame, of each joint's local translation
    from its rest translation (min / max over frames: two cheap reductions)."""
    sk = motion.skeleton
    if motion.frame_count == 0:
        return np.zeros(sk.joint_count)
    flat = motion.translations.reshape(motion.frame_count, -1)
    rest = sk.rest_translations.ravel()
    dev = np.maximum(np.abs(flat.max(axis=0) - rest), np.abs(flat.min(axis=0) - rest))
    return dev.reshape(sk.joint_count, 3).max(axis=1)


def has_identity_rest(skeleton: Skeleton, tolerance: float = 1e-9) -> bool:
    """True when every rest rotation is the identity (what BVH can express)."""
    return bool(np.all(1.0 - np.abs(skeleton.rest_rotations[:, 3]) < tolerance))


def rebase_rest(motion: Motion) -> Motion:
    """Re-express the motion on a rest pose whose orientations are identity in world axes.

    For joint j with parent p and rest world rotations W0: ``Q_j = W0_p L_j W0_j^T``;
    translations (and tips) are rotated into the parent's (joint's) rest world axes.
    Every world position is unchanged; only the joints' frames turn.
    """
    sk = motion.skeleton
    w0, _ = rest_world(sk)
    has_parent = sk.parents >= 0
    w0_parent = np.where(
        has_parent[:, None], w0[np.where(has_parent, sk.parents, 0)], rot.identity_quaternions()
    )
    new_rot = rot.quat_multiply(
        rot.quat_multiply(w0_parent, motion.rotations), rot.quat_conjugate(w0)
    )
    new_rot = rot.make_quaternions_continuous(rot.normalize(new_rot))
    new_trans = rot.quat_apply(w0_parent, motion.translations)
    rest_t = rot.quat_apply(w0_parent, sk.rest_translations)
    tips = (
        rot.quat_apply(w0[sk.tip_parents], sk.tip_offsets)
        if sk.tip_parents.size
        else sk.tip_offsets
    )
    skeleton = sk.replace(
        rest_translations=rest_t,
        rest_rotations=rot.identity_quaternions((sk.joint_count,)),
        tip_offsets=tips,
    )
    return motion.replace(skeleton=skeleton, rotations=new_rot, translations=new_trans)


def subset(
    motion: Motion, keep: list[int] | list[str] | np.ndarray, *, tips_for_dropped: bool = True
) -> Motion:
    """Keep only some joints; dropped joints' transforms fold into their kept descendants.

    Every kept joint keeps its world position and rotation at every frame. A kept joint
    that loses all its descendants gets a tip (End Site) at its farthest dropped
    descendant's rest position, so the bone still points along the removed chain.
    """
    sk = motion.skeleton
    idx = np.array([sk.index(k) if isinstance(k, str) else int(k) for k in keep], dtype=np.int64)
    idx = np.unique(idx)
    if idx.size == 0:
        raise ModelError("a joint subset must keep at least one joint")
    kept = np.zeros(sk.joint_count, dtype=bool)
    kept[idx] = True
    # Nearest kept ancestor of every joint (-1 if none); parents precede children.
    nearest = np.full(sk.joint_count, -1, dtype=np.int64)
    for j, p in enumerate(sk.parents):
        if p >= 0:
            nearest[j] = p if kept[p] else nearest[p]
    remap = np.full(sk.joint_count, -1, dtype=np.int64)
    remap[idx] = np.arange(idx.size)
    new_parents = np.where(nearest[idx] >= 0, remap[np.maximum(nearest[idx], 0)], -1)

    # Forward kinematics of the kept joints' chains only (not of every dropped leaf).
    chain, chain_parents, in_chain = joint_chain(sk.parents, idx)
    world_rot, world_pos = compose_world(
        chain_parents, motion.rotations[:, chain], motion.translations[:, chain]
    )
    at = in_chain[idx]
    loc_rot, loc_pos = local_from_world(new_parents, world_rot[:, at], world_pos[:, at])
    rest_wr, rest_wp = rest_world(sk)
    rest_rot, rest_pos = local_from_world(new_parents, rest_wr[idx], rest_wp[idx])

    tip_parents = [int(remap[p]) for p in sk.tip_parents if kept[p]]
    tip_offsets = [o for p, o in zip(sk.tip_parents, sk.tip_offsets) if kept[p]]
    if tips_for_dropped:
        tips_world = rest_wp[sk.tip_parents] + rot.quat_apply(
            rest_wr[sk.tip_parents], sk.tip_offsets
        )
        has_kept_child = np.zeros(sk.joint_count, dtype=bool)
        has_kept_child[nearest[idx][nearest[idx] >= 0]] = True
        has_own_tip = np.zeros(sk.joint_count, dtype=bool)
        has_own_tip[sk.tip_parents] = True
        for j in idx:
            if has_kept_child[j] or has_own_tip[j]:
                continue
            points = np.concatenate(
                [
                    rest_wp[~kept & (nearest == j)],
                    tips_world[~kept[sk.tip_parents] & (nearest[sk.tip_parents] == j)],
                ]
            )
            if not len(points):
                continue
            far = points[np.argmax(np.linalg.norm(points - rest_wp[j], axis=1))]
            tip_parents.append(int(remap[j]))
            tip_offsets.append(rot.quat_apply(rot.quat_conjugate(rest_wr[j]), far - rest_wp[j]))
    skeleton = Skeleton(
        names=tuple(sk.names[i] for i in idx),
        parents=new_parents,
        rest_translations=rest_pos,
        rest_rotations=rest_rot,
        tip_parents=np.array(tip_parents, dtype=np.int64),
        tip_offsets=np.array(tip_offsets, dtype=np.float64).reshape(-1, 3),
    )
    meta = _per_joint_meta(motion.meta, sk.names, skeleton.names)
    return motion.replace(
        skeleton=skeleton,
        rotations=loc_rot,
        translations=loc_pos,
        scales=None if motion.scales is None else motion.scales[:, idx],
        valid=None if motion.valid is None else motion.valid[:, idx],
        meta=meta,
    )


def is_per_joint(value, names) -> bool:
    """Whether a meta entry is per joint: a dict keyed by (some of) these joint names, as a
    format's channel layouts are."""
    return isinstance(value, dict) and bool(value) and set(value) <= set(names)


def _per_joint_meta(meta: dict, names: tuple[str, ...], kept: tuple[str, ...]) -> dict:
    """``meta`` with every per-joint entry (a dict keyed by joint names) cut to the kept
    joints, whichever format put it there."""
    all_names, keep = set(names), set(kept)
    out = dict(meta)
    for key, value in meta.items():
        if is_per_joint(value, all_names):
            out[key] = {n: v for n, v in value.items() if n in keep}
    return out


def depth_first_order(skeleton: Skeleton) -> np.ndarray:
    """Joint indices in depth-first order (each subtree contiguous), roots in their order."""
    children: list[list[int]] = [[] for _ in range(skeleton.joint_count)]
    for j, p in enumerate(skeleton.parents):
        if p >= 0:
            children[int(p)].append(j)
    order: list[int] = []
    stack = list(reversed(skeleton.roots))
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(children[j]))
    return np.array(order, dtype=np.int64)


def reorder(motion: Motion, order: np.ndarray) -> Motion:
    """The same motion with its joints listed in ``order`` (parents must still come first)."""
    sk = motion.skeleton
    order = np.asarray(order, dtype=np.int64)
    if np.array_equal(order, np.arange(sk.joint_count)):
        return motion
    position = np.empty_like(order)
    position[order] = np.arange(len(order))
    parents = np.where(sk.parents[order] >= 0, position[np.maximum(sk.parents[order], 0)], -1)
    skeleton = Skeleton(
        names=tuple(sk.names[i] for i in order),
        parents=parents,
        rest_translations=sk.rest_translations[order],
        rest_rotations=sk.rest_rotations[order],
        tip_parents=position[sk.tip_parents],
        tip_offsets=sk.tip_offsets,
    )
    return motion.replace(
        skeleton=skeleton,
        rotations=motion.rotations[:, order],
        translations=motion.translations[:, order],
        scales=None if motion.scales is None else motion.scales[:, order],
        valid=None if motion.valid is None else motion.valid[:, order],
    )


def scale_units(motion: Motion, factor: float) -> Motion:
    """Multiply every length (translations, rest pose, tips) by ``factor``."""
    sk = motion.skeleton
    skeleton = sk.replace(
        rest_translations=sk.rest_translations * factor, tip_offsets=sk.tip_offsets * factor
    )
    return motion.replace(skeleton=skeleton, translations=motion.translations * factor)


_UP_AXIS_CHANGE = {
    # Rotation taking coordinates of the first convention into the second.
    ("Z", "Y"): rot.axis_angle_to_quat(np.array([1.0, 0.0, 0.0]), -np.pi / 2),
    ("Y", "Z"): rot.axis_angle_to_quat(np.array([1.0, 0.0, 0.0]), np.pi / 2),
}


def convert_up_axis(motion: Motion, source: str, target: str) -> Motion:
    """Change of basis between Y-up and Z-up (right-handed both): ``C L C^T`` per joint.

    World positions become ``C p``; rest orientations that were identity stay identity.
    """
    source, target = source.upper(), target.upper()
    if source == target:
        return motion
    try:
        c = _UP_AXIS_CHANGE[(source, target)]
    except KeyError:
        raise ModelError(f"up axis must be Y or Z, got {source!r} -> {target!r}") from None
    ci = rot.quat_conjugate(c)

    def conj(q: np.ndarray) -> np.ndarray:
        return rot.normalize(rot.quat_multiply(rot.quat_multiply(c, q), ci))

    sk = motion.skeleton
    skeleton = sk.replace(
        rest_translations=rot.quat_apply(c, sk.rest_translations),
        rest_rotations=conj(sk.rest_rotations),
        tip_offsets=rot.quat_apply(c, sk.tip_offsets),
    )
    return motion.replace(
        skeleton=skeleton,
        rotations=conj(motion.rotations),
        translations=rot.quat_apply(c, motion.translations),
    )


def sample_at(motion: Motion, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotations (slerp) and translations (linear) at arbitrary times, clamped to the ends."""
    source = motion.frame_times()
    times = np.asarray(times, dtype=np.float64)
    if motion.frame_count == 1:
        return (
            np.repeat(motion.rotations, len(times), axis=0),
            np.repeat(motion.translations, len(times), axis=0),
        )
    at = weights(source, times)
    rots = rot.make_quaternions_continuous(motion.rotations)
    new_rot = rot.slerp(rots[at.lo], rots[at.hi], at.w[:, None])
    trans = motion.translations
    new_trans = trans[at.lo] + (trans[at.hi] - trans[at.lo]) * at.w[:, None, None]
    return new_rot, new_trans


def resample(motion: Motion, fps: float, start: float | None = None) -> Motion:
    """Resample onto the exact grid ``start + k / fps`` covering the motion's time span."""
    if not np.isfinite(fps) or fps <= 0:
        raise ModelError(f"resample fps must be positive, got {fps!r}")
    source = motion.frame_times()
    if motion.frame_count == 0:
        return motion.replace(fps=fps, times=None)
    start = float(source[0]) if start is None else float(start)
    count = int(np.floor((source[-1] - start) * fps + 1e-3)) + 1  # rounded stamps
    grid = start + np.arange(max(count, 1)) / fps
    new_rot, new_trans = sample_at(motion, grid)
    valid = None
    if motion.valid is not None:
        nearest = np.clip(
            np.rint(np.interp(grid, source, np.arange(len(source)))), 0, len(source) - 1
        ).astype(np.int64)
        valid = motion.valid[nearest]
    scales = None
    if motion.scales is not None:
        idx = np.interp(grid, source, np.arange(len(source)))
        lo = np.floor(idx).astype(np.int64)
        hi = np.minimum(lo + 1, len(source) - 1)
        w = (idx - lo)[:, None, None]
        scales = motion.scales[lo] * (1 - w) + motion.scales[hi] * w
    meta = dict(motion.meta)
    meta["time_offset"] = start
    return motion.replace(
        fps=float(fps),
        rotations=new_rot,
        translations=new_trans,
        times=None,
        valid=valid,
        scales=scales,
        meta=meta,
    )
