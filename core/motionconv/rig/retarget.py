"""Retargeting: a motion put on another skeleton, bone directions matched in world space.

Each joint that plays a humanoid role in both skeletons (a *pair*) turns, in the world, as
the source's joint turns from its rest pose: ``W = D_source * B * W0_target``, where
``D_source`` is the source joint's world rotation relative to its rest and ``B`` the
pair's rest alignment (``plan.RetargetPlan``).

Joints between two pairs (Mixamo's Spine1 between spine and chest, a twist bone) take
the source's rotations spread along the chain, matched by length; the chain is then
turned so that its far end lies where the source's bone points. Every other joint keeps
its rest pose relative to its parent. The hips follow the source's hip joints, scaled by
the ratio of leg lengths. A foot keeps its tilt from standing flat (``feet``); where the
source's feet are planted, the target's stay planted (``legs``: the floor, leg IK, the
hips' height); without IK the take is raised or lowered once so the feet meet the floor
where the source's did.

Three steps with explicit inputs and outputs: ``pair_skeletons`` (which joint follows
which), ``RetargetPlan`` (the rest poses' alignment) and ``solve`` (every frame at once:
loops run over joints, legs and plants only). No file is read here: the API turns a path
into a rig.
"""

from __future__ import annotations

import numpy as np

from ..body.pose import WorldPose, place
from ..body.schemes import HUMANOID_KEY
from ..model import Motion, Skeleton, ops
from ..model import rotations as rot
from . import legs
from .pairing import MappingLike, pair_skeletons
from .plan import RetargetPlan
from .source_world import SourceWorld


def retarget(
    motion: Motion,
    target: Skeleton | Motion,
    mapping: MappingLike = None,
    *,
    target_name: str | None = None,
    ik: bool = True,
) -> Motion:
    """``motion`` on the target's skeleton: a Skeleton, or a Motion (a rig file's) whose
    skeleton and declared humanoid roles are used.

    The result has the target's joints, names, hierarchy, rest pose and bone lengths, and
    the source's motion, times, rate and tracking flags;
    ``result.meta["retarget:report"]`` says which roles were mapped.
    """
    rig_meta = target.meta if isinstance(target, Motion) else {}
    skeleton = target.skeleton if isinstance(target, Motion) else target
    name = target_name or str(rig_meta.get("source_path", "the target rig"))
    source_name = str(motion.meta.get("source_path", "the source"))
    declared = (motion.meta.get(HUMANOID_KEY), rig_meta.get(HUMANOID_KEY))
    pairing = pair_skeletons(motion.skeleton, skeleton, mapping, name, source_name, declared)
    out = solve(RetargetPlan(motion.skeleton, skeleton, pairing), motion, ik)
    names = set(motion.skeleton.names)
    meta = {k: v for k, v in motion.meta.items() if not ops.is_per_joint(v, names)}
    meta.pop("joint_set", None)
    meta.pop(HUMANOID_KEY, None)
    if HUMANOID_KEY in rig_meta:  # the target's declared roles name its joints: still true
        meta[HUMANOID_KEY] = rig_meta[HUMANOID_KEY]
    if "retarget:feet" in out.meta:
        meta["retarget:feet"] = out.meta["retarget:feet"]
    meta["retarget:report"] = pairing.report() + _feet_report(out.meta.get("retarget:feet"), ik)
    return out.replace(meta=meta)


def solve(plan: RetargetPlan, motion: Motion, ik: bool = True) -> Motion:
    """Every frame of ``motion`` on the plan's target: world rotations of the pairs and
    the joints between them, the floor and the planted feet (``ik``), then joint-local
    transforms."""
    source = SourceWorld(motion, plan)
    two_legs = legs.legs_of(plan)
    stand = legs.stance(plan, two_legs, motion, source)
    if stand is not None:
        source = source.standing(stand.tilts)
    target = plan.target
    world_rot: dict[int, np.ndarray] = {}
    world_pos: dict[int, np.ndarray] = {}
    owner = {j: t for t, path in plan.interior.items() for j in path}
    for j in sorted(set(plan.s_of) | set(owner)):
        if j in plan.s_of:
            base = rot.quat_multiply(plan.align[j], plan.r0t[j])
            world_rot[j] = rot.quat_multiply(source.delta(plan.s_of[j]), base)
        else:
            world_rot[j] = _interior_rotation(plan, source, j, owner[j], world_rot)
        if j == plan.hips:
            world_pos[j] = plan.scale * source.position(plan.s_of[j])
        else:
            p = int(target.parents[j])
            world_pos[j] = place(target, j, world_rot[p], world_pos[p])
        if j in plan.swings:
            _swing(plan, source, j, world_rot)
        if j in plan.parent_pair:
            _straighten(plan, source, j, world_rot, world_pos)
    posed = _seat(plan, source, WorldPose(world_rot, world_pos))
    planting = None
    if ik and stand is not None:
        posed, planting = legs.plant_feet(plan, two_legs, stand, motion.fps, posed)
    out = _locals(plan, motion, posed)
    if planting is None or not planting.plants:
        out = _meet_floor(plan, motion, out)
    if planting is not None:
        out.meta["retarget:feet"] = {
            "plants": planting.plants,
            "largest_leg_correction_deg": round(planting.degrees, 2),
        }
    return out


def _feet_report(feet: dict | None, ik: bool) -> str:
    """The report's words on the feet."""
    if not ik:
        return "; feet: IK off"
    if feet is None:
        return ""
    if not feet["plants"]:
        return "; feet: no plants found"
    return (
        f"; feet: {feet['plants']} plant(s) kept, legs turned up to "
        f"{feet['largest_leg_correction_deg']:.1f} degrees"
    )


def _seat(plan: RetargetPlan, source: SourceWorld, posed: WorldPose) -> WorldPose:
    """``posed`` with the hips moved so the target's hip joints are where the source's
    are, scaled: the legs then reach the floor as the source's do, however the two pelvises
    differ in shape (the legs' tops sit at different depths below the hips joint)."""
    legs = plan.legs()
    if not legs:
        return posed
    mid_s = np.mean([source.position(s) for s, _ in legs], axis=0)
    mid_t = np.mean([posed.pos[t] for _, t in legs], axis=0)
    return posed.with_positions({plan.hips: posed.pos[plan.hips] + (plan.scale * mid_s - mid_t)})


def _swing(plan: RetargetPlan, source: SourceWorld, a: int, world_rot: dict) -> None:
    """Turn fork ``a`` (the hips, the chest) so that its chord to its primary child pair
    points where the source's does. The chord is rigid with ``a`` (nothing of a length
    between), but the source's need not be: CMU's LowerBack turns on its Hips."""
    b = plan.swings[a]
    want = source.position(plan.s_of[b]) - source.position(plan.s_of[a])
    if np.linalg.norm(want, axis=-1).min() <= plan.eps_s:
        return
    rest_chord = rot.quat_apply(rot.quat_conjugate(plan.r0t[a]), plan.p0t[b] - plan.p0t[a])
    chord = rot.quat_apply(world_rot[a], rest_chord)
    world_rot[a] = rot.quat_multiply(rot.shortest_arc(chord, want), world_rot[a])


def _interior_rotation(
    plan: RetargetPlan, source: SourceWorld, j: int, b: int, world_rot: dict
) -> np.ndarray:
    """A joint between pairs ``a`` and ``b``: the source chain's rotation at the same
    fraction of the chain's length; rigid with ``a`` on a fork's side branch or where
    two chains share it, rigid with its parent where it has no length."""
    a = plan.parent_pair[b]
    if plan.sits_on_parent(j):
        p = int(plan.target.parents[j])
        rest = rot.quat_multiply(rot.quat_conjugate(plan.r0t[p]), plan.r0t[j])
        return rot.quat_multiply(world_rot[p], rest)
    base = rot.quat_multiply(plan.align[a], plan.r0t[j])
    if j in plan.shared or not plan.bends(b):
        return rot.quat_multiply(source.delta(plan.s_of[a]), base)
    t_path = [a] + plan.interior[b] + [b]
    s_path = plan.source.path(plan.s_of[a], plan.s_of[b])
    if s_path is None or len(s_path) < 2:  # not in one line: the two ends alone
        s_path = [plan.s_of[a], plan.s_of[b]]
    u = _midpoints(plan.target, t_path)[t_path.index(j)]
    mids = _midpoints(plan.source, s_path)[:-1]
    governing = s_path[:-1]
    lengths = np.linalg.norm(plan.source.rest_translations[s_path[1:]], axis=1)
    spans = lengths > plan.eps_s  # a source joint of no length governs no bone
    if spans.any() and not spans.all():
        mids, governing = mids[spans], [g for g, keep in zip(governing, spans) if keep]
    k = int(np.searchsorted(mids, u, side="right")) - 1
    if k < 0:
        d = source.delta(governing[0])
    elif k >= len(governing) - 1:
        d = source.delta(governing[-1])
    else:
        w = (u - mids[k]) / max(mids[k + 1] - mids[k], 1e-12)
        d = rot.slerp(source.delta(governing[k]), source.delta(governing[k + 1]), np.asarray(w))
    return rot.quat_multiply(d, base)


def _straighten(
    plan: RetargetPlan, source: SourceWorld, b: int, world_rot: dict, world_pos: dict
) -> None:
    """Turn the chain from pair ``a`` to pair ``b`` so ``b`` lies where the source's
    bone a -> b points. The turn pivots at ``a``, or, when ``a`` is a fork (the hips
    toward the chest), at the chain's first joint of its own, so the fork's other
    bones stay."""
    a = plan.parent_pair[b]
    path = plan.interior[b]
    pivot = plan.pivots.get(b)
    if pivot is None or plan.chords(a, b) is None:
        return
    turned = [pivot] + path[path.index(pivot) + 1 :] if pivot != a else [a] + path
    want = source.position(plan.s_of[b]) - source.position(plan.s_of[a])
    want = want / np.maximum(np.linalg.norm(want, axis=-1, keepdims=True), 1e-300)
    origin, centre, end = world_pos[a], world_pos[pivot], world_pos[b]
    radius = np.linalg.norm(end - centre, axis=-1)
    if pivot == a:
        reach = radius
    else:  # where the ray from a meets the sphere the end can reach about the pivot
        w = centre - origin
        along = np.sum(want * w, axis=-1)
        disc = along**2 - np.sum(w * w, axis=-1) + radius**2
        reach = along + np.sqrt(np.maximum(disc, 0.0))
    goal = origin + reach[:, None] * want
    turn = rot.shortest_arc(end - centre, goal - centre)
    for j in turned:
        world_rot[j] = rot.quat_multiply(turn, world_rot[j])
    for j in turned[1:] + [b]:
        world_pos[j] = centre + rot.quat_apply(turn, world_pos[j] - centre)


def _meet_floor(plan: RetargetPlan, motion: Motion, out: Motion) -> Motion:
    """Raise or lower the whole take once, so the target's feet meet the floor at the
    source's floor height (scaled): two rigs' feet are shaped differently (CMU's
    ankle sits lower in its foot than Mixamo's), which scaling alone cannot absorb.
    The floor of a take is where its feet (foot joints, toes, their end sites) are
    lowest over the take: the feet, not a knee on the ground, carry a standing take."""
    feet = [(plan.s_of[t], t) for t in map(plan.joint_of, ("leftFoot", "rightFoot")) if t]
    feet = feet if len(feet) == 2 else plan.legs()
    if not feet or out.frame_count == 0:
        return out
    floor_s = ops.lowest_under(motion, [s for s, _ in feet]).min()
    floor_t = ops.lowest_under(out, [t for _, t in feet]).min()
    lift = np.array([0.0, plan.scale * floor_s - floor_t, 0.0])
    parent = int(plan.target.parents[plan.hips])
    if parent >= 0:
        lift = rot.quat_apply(rot.quat_conjugate(plan.r0t[parent]), lift)
    translations = out.translations.copy()
    translations[:, plan.hips] += lift
    return out.replace(translations=translations)


def _locals(plan: RetargetPlan, motion: Motion, posed: WorldPose) -> Motion:
    """Joint-local rotations and translations; undriven joints keep their rest."""
    world_rot, world_pos = posed.rot, posed.pos
    target, frames = plan.target, motion.frame_count
    count = target.joint_count
    local_rot = np.broadcast_to(target.rest_rotations, (frames, count, 4)).copy()
    local_tr = np.broadcast_to(target.rest_translations, (frames, count, 3)).copy()
    full: dict[int, np.ndarray] = {}
    for j in range(count):
        p = int(target.parents[j])
        if j in world_rot:
            parent = full.get(p) if p >= 0 else None
            if parent is None:
                parent = plan.r0t[p] if p >= 0 else rot.identity_quaternions()
            inv = rot.quat_conjugate(parent)
            local_rot[:, j] = rot.normalize(rot.quat_multiply(inv, world_rot[j]))
            full[j] = world_rot[j]
            if j == plan.hips:
                origin = plan.p0t[p] if p >= 0 else np.zeros(3)
                local_tr[:, j] = rot.quat_apply(inv, world_pos[j] - origin)
    valid = None
    if motion.valid is not None:
        valid = np.ones((frames, count), dtype=bool)
        for t, s in plan.s_of.items():
            valid[:, t] = motion.valid[:, s]
    return Motion(
        skeleton=target,
        fps=motion.fps,
        rotations=local_rot,
        translations=local_tr,
        times=motion.times,
        valid=valid,
        meta={},
    )


def _midpoints(skeleton: Skeleton, path: list[int]) -> np.ndarray:
    """Where along the chain (0 to 1, by rest length) the bone each joint starts lies."""
    lengths = np.linalg.norm(skeleton.rest_translations[path[1:]], axis=1)
    if lengths.sum() <= 0:
        lengths = np.ones(len(path) - 1)
    ends = np.concatenate([[0.0], np.cumsum(lengths)]) / lengths.sum()
    return np.concatenate([(ends[:-1] + ends[1:]) / 2, [1.0]])
