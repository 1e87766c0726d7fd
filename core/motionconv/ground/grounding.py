"""Ground one motion: the figure stands on the floor (y = 0) where a foot bears weight, and
a planted foot stays where it landed.

The take is analysed once (``feet.support``, read off the one still-foot analysis,
``feet.stillness``: contacts, jitter, flight; the root's vertical correction), then
solved: the root moves up or down per frame, and across the floor a studio take's root
moves where its planted feet agree, a one-camera take's along one smooth path over the
whole take (``root_path``) that holds its feet over their whole stances (``feet.hold``);
what is left each planted leg reaches with two-bone IK (``leg_ik``), eased at the
contacts' edges, never turning a thigh or shin more than LEGS_AT_MOST. Every joint above
the hips keeps its local rotation; only the root's translation and, near contacts, the
thighs, shins and feet change. Arrays over all frames; loops run over the two legs and the
contacts.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..body.pose import WorldPose
from ..body.roles import SIDES, leg_chain, match_roles
from ..body.schemes import HUMANOID_KEY
from ..errors import ModelError, warn
from ..model import Motion, Skeleton, ops
from ..model import rotations as rot
from ..model.signals import edge_ease
from . import feet_path, leg_ik, root_path, upright
from .feet import hold, stillness, support
from .held import held_feet
from .leaf_tips import leaf_tips

BLEND = stillness.STILL.blend  # s: a planted leg eases into and out of its spot over this
MONOCULAR_KEY = "capture:monocular"  # meta a reader sets on one-camera captures
GROUND_REPORT_KEY = "ground:report"  # meta: the report's line, for the command line
STUDIO_SLIDE = 0.025  # m: a studio take's planted foot moving less than this is left alone
# degrees: holding a foot never turns a thigh or a shin farther than this from the take's
LEGS_AT_MOST = 12.0


@dataclass(frozen=True)
class GroundReport:
    """What grounding did: the mode it ran in (``monocular``: the floor at y = 0, the
    root's height per frame and its path across it; ``studio``: the take's own floor kept), the
    contacts found, the largest height correction (m), the largest slide removed (m) and
    the largest leg change (degrees); ``skipped`` says why nothing was done."""

    contacts: int = 0
    lift: float = 0.0
    slide: float = 0.0
    legs: float = 0.0
    skipped: str = ""
    mode: str = ""

    def line(self) -> str:
        if self.skipped:
            return f"not grounded: {self.skipped}"
        return (
            f"grounded ({self.mode}): {self.contacts} contacts, height corrected by up to "
            f"{self.lift * 100:.1f} cm, slides of up to {self.slide * 100:.1f} cm removed, "
            f"legs turned by up to {self.legs:.1f} degrees"
        )


@dataclass(frozen=True)
class LegPath:
    """One leg's joints (upper leg, lower leg, foot: one joint each) and its foot's points,
    as the take moves them."""

    upper: int
    lower: int
    foot: int
    lowest: np.ndarray  # (F,) the foot's lowest point's height (joints and end sites)
    ankle: np.ndarray  # (F, 3)
    ball: np.ndarray  # (F, 3)


def _leg_joints(motion: Motion) -> list[tuple[int, int, int, int | None]]:
    """(upper leg, lower leg, foot, toes) per side, from the humanoid roles; [] without
    both legs."""
    roles = match_roles(motion.skeleton, motion.meta.get(HUMANOID_KEY)).roles
    out = []
    for side in SIDES:
        chain = leg_chain(roles.get, side)
        if chain is None:
            return []
        out.append((*chain, roles.get(f"{side}Toes")))
    return out


def _pose(motion: Motion, joints: list[tuple[int, int, int, int | None]]) -> WorldPose:
    """The world transforms of the legs (feet with everything under them) and their
    ancestors, composing only those chains (a 91-joint capture has 20 such joints)."""
    sk = motion.skeleton
    needed = set(np.flatnonzero(ops.subtree_mask(sk, [j[2] for j in joints])).tolist())
    needed |= {int(p) for leg in joints for p in sk.parents[list(leg[:3])] if p >= 0}
    chain, sub_parents, remap = ops.joint_chain(sk.parents, sorted(needed))
    world_rot, world_pos = ops.compose_world(
        sub_parents, motion.rotations[:, chain], motion.translations[:, chain]
    )
    return WorldPose(
        {j: world_rot[:, remap[j]] for j in needed}, {j: world_pos[:, remap[j]] for j in needed}
    )


def _legs(motion: Motion, posed: WorldPose, joints) -> list[LegPath]:
    sk = motion.skeleton
    ends = leaf_tips(sk, motion.meta.get(HUMANOID_KEY))
    out = []
    for upper, lower, foot, toes in joints:
        under = np.flatnonzero(ops.subtree_mask(sk, [foot]))
        points = [np.stack([posed.pos[j] for j in under], axis=1)]
        tips = np.flatnonzero(np.isin(sk.tip_parents, under)) if len(sk.tip_parents) else []
        parents, offsets = list(sk.tip_parents[tips]), list(sk.tip_offsets[tips])
        for joint, offset in ends.items():  # leaves with no end of their own: as written
            if joint in under:
                parents.append(joint)
                offsets.append(offset)
        if parents:
            turned = rot.quat_apply(np.stack([posed.rot[p] for p in parents], 1), np.array(offsets))
            points.append(np.stack([posed.pos[p] for p in parents], 1) + turned)
        cloud = np.concatenate(points, axis=1)
        ankle = posed.pos[foot]
        if toes is not None:
            ball = posed.pos[toes]
        else:  # the foot's point farthest from the ankle: its tip, or the ankle alone
            reach = np.linalg.norm(cloud[0] - ankle[0], axis=-1)
            ball = cloud[:, int(np.argmax(reach))]
        out.append(LegPath(upper, lower, foot, cloud[..., 1].min(axis=1), ankle, ball))
    return out


def _root_of(motion: Motion, joint: int) -> int:
    parents = motion.skeleton.parents
    while parents[joint] >= 0:
        joint = int(parents[joint])
    return joint


def _slides(legs: list[LegPath], found: support.Support) -> np.ndarray:
    """Per leg (K, F, 2) how far its pinned point is from where it stands over its contact
    (the median), zero elsewhere."""
    off = np.zeros((len(legs), len(legs[0].ankle), 2))
    for k, (leg, foot) in enumerate(zip(legs, found.feet, strict=True)):
        path = foot.pinned_path(leg.ankle, leg.ball)
        for start, stop in foot.runs:
            off[k, start:stop] = np.median(path[start:stop], axis=0) - path[start:stop]
    return off


def planted_feet(motion: Motion) -> np.ndarray:
    """(F, 2, 3) where each foot's ankle stands while the foot bears weight (NaN while it
    does not), for drawing: the frames grounding held it, when the motion is grounding's,
    else its contacts found afresh; (F, 0, 3) when the motion has no pair of legs."""
    empty = np.zeros((motion.frame_count, 0, 3))
    if motion.frame_count < 2:
        return empty
    joints = _leg_joints(motion)
    if not joints:
        return empty
    legs = _legs(motion, _pose(motion, joints), joints)
    ankles = np.stack([leg.ankle for leg in legs], axis=1)
    held = held_feet(motion, [leg.foot for leg in legs])
    if held is not None:  # what grounding held, as it held it: not analysed again
        planted = np.stack(held, axis=1)
    else:
        planted = _support(legs, motion.fps).contacts.T
    return np.where(planted[..., None], ankles, np.nan)


def _holds(
    legs: list[LegPath], found: support.Support, height: np.ndarray, fps: float
) -> list[hold.FootHold]:
    """Each foot's hold over its whole stances, from its points as the corrected take puts
    them (``height`` added)."""
    up = np.stack([np.zeros_like(height), height, np.zeros_like(height)], -1)
    return [
        hold.hold_foot(
            leg.ankle + up,
            leg.ball + up,
            leg.lowest + height,
            foot.contact,
            found.flight,
            found.noise,
            fps,
        )
        for leg, foot in zip(legs, found.feet, strict=True)
    ]


def _support(legs: list[LegPath], fps: float) -> support.Support:
    return support.find_support(
        np.stack([leg.lowest for leg in legs], 1),
        np.stack([leg.ankle for leg in legs], 1),
        np.stack([leg.ball for leg in legs], 1),
        fps,
    )


def ground(motion: Motion, floor: float | None = 0.0) -> tuple[Motion, GroundReport]:
    """``motion`` standing on its floor, and what was done. ``floor``: the height planted
    soles go to (None: the level they typically rest at, so a studio take keeps its own
    floor and only what strays past the dead band is corrected)."""
    if motion.frame_count < 2:
        return motion, GroundReport(skipped="fewer than two frames")
    joints = _leg_joints(motion)
    if not joints:
        return motion, GroundReport(skipped="no pair of legs found (upper leg, lower leg, foot)")
    axis = upright.up_axis(motion.skeleton, motion.meta.get(HUMANOID_KEY))
    if axis not in (None, "+Y"):  # grounded along its own up axis, turned Y-up
        warn(
            f"the rest pose stands along {axis} (its head above its feet): turned Y-up to "
            "be grounded",
            motion.meta.get("source_path"),
        )
        motion = upright.stood_up(motion, axis)
    posed = _pose(motion, joints)
    legs = _legs(motion, posed, joints)
    if floor is not None and _walks_on_the_spot(motion, legs):
        motion = _walked(motion, legs)  # a root-relative take: its path from its feet
        posed = _pose(motion, joints)
        legs = _legs(motion, posed, joints)
    fps = motion.fps
    lowest = np.stack([leg.lowest for leg in legs], axis=1)
    found = _support(legs, fps)
    if not found.count:
        return motion, GroundReport(skipped="no foot bears weight anywhere in the take")
    height = support.lift(lowest, found, fps, floor)
    root = _root_of(motion, legs[0].upper)
    holds: list[hold.FootHold] = []
    planted = found.contacts
    if floor is not None:  # a monocular take: no foot through the floor, one smooth root
        height = support.above_floor(height, lowest, found.noise, fps, floor)
        holds = _holds(legs, found, height, fps)
        off = np.stack([h.move[:, [0, 2]] for h in holds]) * planted[..., None]
        across, shifts = _held_root(motion.translations[:, root][:, [0, 2]], holds, fps)
    else:  # a studio take's planted feet pivot and roll a little: left so
        off = _slides(legs, found)
        size = np.linalg.norm(off, axis=-1, keepdims=True)
        off = off * (support.dead_band(size, STUDIO_SLIDE) / np.maximum(size, 1e-12))
        count = planted.sum(axis=0)
        frames = np.flatnonzero(count)
        agreed = (off * planted[..., None]).sum(axis=0)[frames] / count[frames, None]
        across = support.fill_between(frames, agreed, motion.frame_count, fps)
    move = np.stack([across[:, 0], height, across[:, 1]], -1)
    translations = motion.translations.copy()
    translations[:, root] += move
    rotations = motion.rotations.copy()
    changed: list[int] = []
    turned = 0.0
    for k, leg in enumerate(legs):
        if holds:  # held over its whole stance, whole while flat
            left = holds[k].move - np.stack([across[:, 0], np.zeros(len(across)), across[:, 1]], -1)
            left[:, [0, 2]] += shifts[k]  # the spot where the solve holds the foot
            residual, yaw = hold.eased(holds[k], left, fps)
        else:
            own = np.where(planted[k][:, None], off[k] - across, 0.0)
            flat = edge_ease(own, planted[k], BLEND * fps)
            residual = np.stack([flat[:, 0], np.zeros(len(flat)), flat[:, 1]], -1)
            yaw = np.zeros(len(flat))
        if not np.any(residual) and not np.any(yaw):
            continue
        hip, knee, ankle = (posed.pos[j] + move for j in (leg.upper, leg.lower, leg.foot))
        turns = _reach_within(hip, knee, ankle, residual)
        for joint, local in _turned_leg(motion.skeleton, posed, leg, turns, yaw).items():
            rotations[:, joint] = local
            changed.append(joint)
        turned = max(
            turned, float(_turn_degrees(turns.thigh).max()), float(_turn_degrees(turns.shin).max())
        )
    slide = float(np.linalg.norm(off, axis=-1).max())
    mode = "studio" if floor is None else "monocular"
    report = GroundReport(found.count, float(np.abs(height).max()), slide, turned, mode=mode)
    held = {
        motion.skeleton.names[leg.foot]: (holds[k].span if holds else planted[k]).copy()
        for k, leg in enumerate(legs)
    }
    meta = {**motion.meta, GROUND_REPORT_KEY: report.line(), stillness.HELD_KEY: held}
    return _with_legs(motion, rotations, translations, meta, changed), report


def _walks_on_the_spot(motion: Motion, legs: list[LegPath]) -> bool:
    """Whether the take's root never moves across the floor while its feet sweep over it
    (a video lifter's hips-centred joints, cxk.bvh's dancer)."""
    root = motion.translations[:, _root_of(motion, legs[0].upper)]
    return feet_path.root_never_moves(root, np.stack([leg.ankle for leg in legs], axis=1))


def _walked(motion: Motion, legs: list[LegPath]) -> Motion:
    """``motion`` with its root moved over the floor against its planted feet
    (``feet_path``), said in a warning."""
    points = np.stack([p for leg in legs for p in (leg.ankle, leg.ball)], axis=1)
    across = feet_path.path_from_feet(points, motion.fps)
    warn(
        "the root never moves across the floor (root-relative): its path is recovered from "
        "the planted feet",
        motion.meta.get("source_path"),
    )
    translations = motion.translations.copy()
    root = _root_of(motion, legs[0].upper)
    translations[:, root, 0] += across[:, 0]
    translations[:, root, 2] += across[:, 1]
    return motion.replace(translations=translations)


def _held_root(
    path: np.ndarray, holds: list[hold.FootHold], fps: float
) -> tuple[np.ndarray, np.ndarray]:
    """(F, 2) the root's correction across the floor that holds the feet over their
    stances, and (K, F, 2) how far each foot's spot moved (``root_path``): one smooth
    solve over the take, from the root's ``path`` (F, 2) and each foot's hold."""
    spans = np.stack([h.span for h in holds])
    moves = np.stack([h.move[:, [0, 2]] for h in holds])
    weights = root_path.hold_weights(spans, fps)
    return root_path.root_correction(path, moves, weights, fps)


def _with_legs(
    motion: Motion, rotations: np.ndarray, translations: np.ndarray, meta: dict, changed: list
) -> Motion:
    """``motion`` with its new rotations and translations: only the leg joints grounding
    turned (``changed``) are checked (finite, renormalised), the rest being the validated
    take's own, so a 10-minute take is not checked joint by joint again."""
    if changed:
        legs = rotations[:, changed]
        if not np.isfinite(legs).all():
            raise ModelError("grounding turned a leg to a non-finite rotation")
        rotations[:, changed] = rot.normalize(legs)
    fields = {f.name: getattr(motion, f.name) for f in dataclasses.fields(motion)}
    fields.update(rotations=rotations, translations=translations, meta=meta)
    return Motion.with_unit_rotations(**fields)


def _bone_turns(turns: leg_ik.LegTurns) -> np.ndarray:
    """(F,) the larger of the angles (degrees) the thigh and the shin turn through by
    ``turns`` (the thigh's turn, and the shin's after it: what bounds how far each bone's
    direction moves)."""
    shin = rot.quat_multiply(turns.shin, turns.thigh)
    return np.maximum(_turn_degrees(turns.thigh), _turn_degrees(shin))


def _turn_degrees(turn: np.ndarray) -> np.ndarray:
    """(F,) the angle (degrees) of each turn (F, 4)."""
    return np.degrees(2 * np.arccos(np.clip(np.abs(turn[:, 3]), 0.0, 1.0)))


def _reach_within(hip, knee, ankle, residual: np.ndarray) -> leg_ik.LegTurns:
    """The leg's IK toward ``ankle + residual``, where that would turn the thigh or the
    shin more than LEGS_AT_MOST from the take's (a foot the take slides far while both
    feet are planted, an estimator's feet drifting apart), only as far as that: the leg
    keeps the take's pose within it, and the foot gives way a little instead."""
    turns = leg_ik.reach(hip, knee, ankle, ankle + residual)
    turned = _bone_turns(turns)
    over = turned > LEGS_AT_MOST
    if not over.any():
        return turns
    scale = np.where(over, LEGS_AT_MOST / np.maximum(turned, 1e-9), 1.0)
    return leg_ik.reach(hip, knee, ankle, ankle + residual * scale[:, None])


def _turned_leg(
    skeleton: Skeleton, posed: WorldPose, leg: LegPath, turns: leg_ik.LegTurns, yaw: np.ndarray
) -> dict[int, np.ndarray]:
    """The leg's new local rotations (F, 4) by joint: the upper leg turned by
    ``turns.thigh`` about the hip (with any twist joint under it), the lower leg by
    ``turns.shin`` after it, the foot keeping its world rotation but for a turn of ``yaw``
    (F,, radians) about the vertical."""
    heading = rot.axis_angle_to_quat(np.array([0.0, 1.0, 0.0]), yaw)
    shin_turn = rot.quat_multiply(turns.shin, turns.thigh)
    above_lower = int(skeleton.parents[leg.lower])
    above_foot = int(skeleton.parents[leg.foot])
    turned = posed.with_rotations(
        {
            leg.upper: rot.quat_multiply(turns.thigh, posed.rot[leg.upper]),
            above_lower: rot.quat_multiply(turns.thigh, posed.rot[above_lower]),
            above_foot: rot.quat_multiply(shin_turn, posed.rot[above_foot]),
            leg.lower: rot.quat_multiply(shin_turn, posed.rot[leg.lower]),
            leg.foot: rot.quat_multiply(heading, posed.rot[leg.foot]),
        }
    )
    return {j: turned.local(skeleton, j) for j in (leg.upper, leg.lower, leg.foot)}
