"""Ground one motion: the figure stands on the floor (y = 0) where a foot bears weight, and
a planted foot stays where it landed.

The take is analysed once (``feet.support``: contacts, jitter, flight; the root's vertical
correction), then solved: the root moves (up or down per frame; across the floor where
the planted feet agree), and where they disagree each planted leg reaches its spot with
two-bone IK (``feet.leg_ik``), blended over BLEND seconds at each contact's edges. Every
joint above the hips keeps its local rotation; only the root's translation and, near
contacts, the thighs, shins and feet change. Arrays over all frames; loops run over the two
legs and the contacts.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..model import Motion, ops
from ..model import rotations as rot
from .feet import hold, leg_ik, support
from .roles import match_roles
from .schemes import HUMANOID_KEY

BLEND = 0.1  # s: a planted leg eases into and out of its spot over this
MONOCULAR_KEY = "capture:monocular"  # meta a reader sets on one-camera captures
GROUND_REPORT_KEY = "ground:report"  # meta: the report's line, for the command line
STUDIO_SLIDE = 0.025  # m: a studio take's planted foot moving less than this is left alone


@dataclass(frozen=True)
class GroundReport:
    """What grounding did: the mode it ran in (``monocular``: the floor at y = 0, the
    root's height per frame and its wander; ``studio``: the take's own floor kept), the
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
class Leg:
    """One leg's joints and its foot's points, as the take moves them."""

    thigh: int
    shin: int
    foot: int
    lowest: np.ndarray  # (F,) the foot's lowest point's height (joints and end sites)
    ankle: np.ndarray  # (F, 3)
    ball: np.ndarray  # (F, 3)


@dataclass(frozen=True)
class Posed:
    """World positions and rotations (F, ., 3 / 4) of the joints the legs need and their
    ancestors, composed once (a 91-joint capture has 20 such joints): ``pos(j)``,
    ``rot(j)`` by the skeleton's joint index (or an array of them)."""

    remap: np.ndarray
    world_pos: np.ndarray
    world_rot: np.ndarray

    def pos(self, joints) -> np.ndarray:
        return self.world_pos[:, self.remap[joints]]

    def rot(self, joints) -> np.ndarray:
        return self.world_rot[:, self.remap[joints]]


def _leg_joints(motion: Motion) -> list[tuple[int, int, int, int | None]]:
    """(thigh, shin, foot, toes) per side, from the humanoid roles; [] without both legs."""
    roles = match_roles(motion.skeleton, motion.meta.get(HUMANOID_KEY)).roles
    out = []
    for side in ("left", "right"):
        joints = [roles.get(f"{side}{part}") for part in ("UpperLeg", "LowerLeg", "Foot")]
        if None in joints:
            return []
        out.append((joints[0], joints[1], joints[2], roles.get(f"{side}Toes")))
    return out


def _pose(motion: Motion, joints: list[tuple[int, int, int, int | None]]) -> Posed:
    """The world transforms of the legs (feet with everything under them) and their
    ancestors, composing only those chains."""
    sk = motion.skeleton
    needed = set(np.flatnonzero(ops.subtree_mask(sk, [j[2] for j in joints])).tolist())
    needed |= {int(p) for leg in joints for p in sk.parents[list(leg[:3])] if p >= 0}
    chain, sub_parents, remap = ops.joint_chain(sk.parents, sorted(needed))
    world_rot, world_pos = ops.compose_world(
        sub_parents, motion.rotations[:, chain], motion.translations[:, chain]
    )
    return Posed(remap, world_pos, world_rot)


def _legs(motion: Motion, posed: Posed, joints) -> list[Leg]:
    sk = motion.skeleton
    out = []
    for thigh, shin, foot, toes in joints:
        under = np.flatnonzero(ops.subtree_mask(sk, [foot]))
        points = [posed.pos(under)]
        tips = np.flatnonzero(np.isin(sk.tip_parents, under)) if len(sk.tip_parents) else []
        if len(tips):
            parents = sk.tip_parents[tips]
            ends = rot.quat_apply(posed.rot(parents), sk.tip_offsets[tips])
            points.append(posed.pos(parents) + ends)
        cloud = np.concatenate(points, axis=1)
        ankle = posed.pos(foot)
        if toes is not None:
            ball = posed.pos(toes)
        else:  # the foot's point farthest from the ankle: its tip, or the ankle alone
            reach = np.linalg.norm(cloud[0] - ankle[0], axis=-1)
            ball = cloud[:, int(np.argmax(reach))]
        out.append(Leg(thigh, shin, foot, cloud[..., 1].min(axis=1), ankle, ball))
    return out


def _root_of(motion: Motion, joint: int) -> int:
    parents = motion.skeleton.parents
    while parents[joint] >= 0:
        joint = int(parents[joint])
    return joint


def _pinned(leg: Leg, start: int, stop: int) -> np.ndarray:
    """(stop - start, 2) the path across the floor of the foot's point that stays put over
    a contact: the ankle (heel down), or the ball (a foot rolling onto its toes)."""
    ankle, ball = leg.ankle[start:stop][:, [0, 2]], leg.ball[start:stop][:, [0, 2]]
    spread = [np.linalg.norm(p - np.median(p, axis=0), axis=-1).max() for p in (ankle, ball)]
    return ankle if spread[0] <= spread[1] else ball


def _pinned_paths(legs: list[Leg], found: support.Support) -> list[np.ndarray]:
    """Per leg (F, 2) the path across the floor of its planted point over each contact
    (zero elsewhere)."""
    out = []
    for k, leg in enumerate(legs):
        path = np.zeros((len(leg.ankle), 2))
        for start, stop in found.runs[k]:
            path[start:stop] = _pinned(leg, start, stop)
        out.append(path)
    return out


def _shifted(leg: Leg, across: np.ndarray) -> Leg:
    """``leg`` with its ankle and ball moved across the floor by ``across`` (F, 2)."""
    move = np.stack([across[:, 0], np.zeros(len(across)), across[:, 1]], axis=-1)
    return replace(leg, ankle=leg.ankle + move, ball=leg.ball + move)


def _slides(legs: list[Leg], found: support.Support) -> tuple[np.ndarray, np.ndarray]:
    """Per leg (K, F, 2) how far its planted point is from where it stands over its contact
    (the median), zero elsewhere, and (K, F) whether it is planted."""
    frames = len(legs[0].ankle)
    off = np.zeros((len(legs), frames, 2))
    for k, leg in enumerate(legs):
        for start, stop in found.runs[k]:
            path = _pinned(leg, start, stop)
            off[k, start:stop] = np.median(path, axis=0) - path
    return off, np.stack(found.contact)


def _eased(off: np.ndarray, contact_runs, frames: int, fps: float) -> np.ndarray:
    """(F, 2) one leg's residual slide, eased from its contact's edge value to nothing over
    BLEND seconds outside the contact."""
    out = off.copy()
    width = max(1, round(BLEND * fps))
    ramp = np.arange(1, width + 1) / (width + 1)
    ease = 1 - ramp * ramp * (3 - 2 * ramp)  # 1 at the edge, falling to 0
    for start, stop in contact_runs:
        before = np.arange(start - width, start)
        after = np.arange(stop, stop + width)
        for where, edge, weights in ((before, start, ease[::-1]), (after, stop - 1, ease)):
            keep = (where >= 0) & (where < frames)
            free = keep.copy()
            free[keep] = np.all(out[where[keep]] == 0, axis=-1)
            out[where[free]] = off[edge] * weights[free][:, None]
    return out


def planted_feet(motion: Motion) -> np.ndarray:
    """(F, 2, 3) where each foot's ankle stands while the foot bears weight (NaN while it
    does not), for drawing; (F, 0, 3) when the motion has no pair of legs."""
    empty = np.zeros((motion.frame_count, 0, 3))
    if motion.frame_count < 2:
        return empty
    joints = _leg_joints(motion)
    if not joints:
        return empty
    legs = _legs(motion, _pose(motion, joints), joints)
    found = _support(legs, motion.fps)
    ankles = np.stack([leg.ankle for leg in legs], axis=1)
    return np.where(np.stack(found.contact, axis=1)[..., None], ankles, np.nan)


def _holds(
    legs: list[Leg], found: support.Support, height: np.ndarray, fps: float
) -> list[hold.FootHold]:
    """Each foot's hold over its whole stances, from its points as the corrected take puts
    them (its wander taken out, ``height`` added)."""
    up = np.stack([np.zeros_like(height), height, np.zeros_like(height)], -1)
    return [
        hold.hold_foot(
            leg.ankle + up,
            leg.ball + up,
            leg.lowest + height,
            found.contact[k],
            found.flight,
            found.noise,
            fps,
        )
        for k, leg in enumerate(legs)
    ]


def _support(legs: list[Leg], fps: float) -> support.Support:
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
    posed = _pose(motion, joints)
    legs = _legs(motion, posed, joints)
    fps = motion.fps
    lowest = np.stack([leg.lowest for leg in legs], axis=1)
    found = _support(legs, fps)
    if not found.count:
        return motion, GroundReport(skipped="no foot bears weight anywhere in the take")
    height = support.lift(lowest, found, fps, floor)
    drift = np.zeros((motion.frame_count, 2))
    holds: list[hold.FootHold] = []
    if floor is not None:  # a monocular take: no foot through the floor; its wander taken out
        height = support.above_floor(height, lowest, found.noise, fps, floor)
        headings = [(leg.ball - leg.ankle)[:, [0, 2]] for leg in legs]
        drift = support.wander(_pinned_paths(legs, found), found.runs, fps, headings)
        legs = [_shifted(leg, drift) for leg in legs]
        holds = _holds(legs, found, height, fps)
        planted = np.stack(found.contact)
        off = np.stack([h.move[:, [0, 2]] for h in holds]) * planted[..., None]
    else:  # a studio take's planted feet pivot and roll a little: left so
        off, planted = _slides(legs, found)
        size = np.linalg.norm(off, axis=-1, keepdims=True)
        off = off * (support.dead_band(size, STUDIO_SLIDE) / np.maximum(size, 1e-12))
    count = planted.sum(axis=0)
    frames = np.flatnonzero(count)
    agreed = (off * planted[..., None]).sum(axis=0)[frames] / count[frames, None]
    across = support.fill_between(frames, agreed, motion.frame_count, fps)
    move = np.stack([across[:, 0] + drift[:, 0], height, across[:, 1] + drift[:, 1]], -1)
    root = _root_of(motion, legs[0].thigh)
    translations = motion.translations.copy()
    translations[:, root] += move
    rotations = motion.rotations.copy()
    turned = 0.0
    for k, leg in enumerate(legs):
        if holds:  # held over its whole stance, whole while flat
            left = holds[k].move - np.stack([across[:, 0], np.zeros(len(across)), across[:, 1]], -1)
            residual, yaw = hold.eased(holds[k], left, fps)
        else:
            own = np.where(planted[k][:, None], off[k] - across, 0.0)
            flat = _eased(own, found.runs[k], motion.frame_count, fps)
            residual = np.stack([flat[:, 0], np.zeros(len(flat)), flat[:, 1]], -1)
            yaw = np.zeros(len(flat))
        if not np.any(residual) and not np.any(yaw):
            continue
        hip, knee, ankle = (posed.pos(j) + move for j in (leg.thigh, leg.shin, leg.foot))
        turns = leg_ik.reach(hip, knee, ankle, ankle + residual)
        for joint, local in _turned_leg(motion, posed, leg, turns, yaw).items():
            rotations[:, joint] = local
        turned = max(turned, _degrees(turns.thigh), _degrees(turns.shin))
    slide = float(np.linalg.norm(off, axis=-1).max())
    mode = "studio" if floor is None else "monocular"
    report = GroundReport(found.count, float(np.abs(height).max()), slide, turned, mode=mode)
    meta = {**motion.meta, GROUND_REPORT_KEY: report.line()}
    return motion.replace(rotations=rotations, translations=translations, meta=meta), report


def _degrees(turn: np.ndarray) -> float:
    """The largest angle (degrees) of per-frame turns (F, 4)."""
    return float(np.degrees(2 * np.arccos(np.clip(np.abs(turn[:, 3]), 0.0, 1.0))).max())


def _turned_leg(
    motion: Motion, posed: Posed, leg: Leg, turns, yaw: np.ndarray
) -> dict[int, np.ndarray]:
    """The leg's new local rotations (F, 4) by joint: the thigh turned by ``turns.thigh``
    about the hip, the shin by ``turns.shin`` after it, the foot keeping its world
    rotation but for a turn of ``yaw`` (F,, radians) about the vertical."""
    parents = motion.skeleton.parents
    thigh_turn, shin_turn = turns.thigh, rot.quat_multiply(turns.shin, turns.thigh)
    heading = rot.axis_angle_to_quat(np.array([0.0, 1.0, 0.0]), yaw)

    def local(joint: int, new_world: np.ndarray, parent_turn) -> np.ndarray:
        parent = posed.rot(parents[joint])
        if parent_turn is not None:
            parent = rot.quat_multiply(parent_turn, parent)
        return rot.normalize(rot.quat_multiply(rot.quat_conjugate(parent), new_world))

    # The shin hangs from the thigh (or a twist joint under it), the foot from the shin.
    return {
        leg.thigh: local(leg.thigh, rot.quat_multiply(thigh_turn, posed.rot(leg.thigh)), None),
        leg.shin: local(leg.shin, rot.quat_multiply(shin_turn, posed.rot(leg.shin)), thigh_turn),
        leg.foot: local(leg.foot, rot.quat_multiply(heading, posed.rot(leg.foot)), shin_turn),
    }
