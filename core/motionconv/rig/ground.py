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

from dataclasses import dataclass

import numpy as np

from ..model import Motion, ops
from ..model import rotations as rot
from .feet import leg_ik, support
from .roles import match_roles
from .schemes import HUMANOID_KEY

BLEND = 0.1  # s: a planted leg eases into and out of its spot over this
MONOCULAR_KEY = "capture:monocular"  # meta a reader sets on one-camera captures
GROUND_REPORT_KEY = "ground:report"  # meta: the report's line, for the command line
STUDIO_SLIDE = 0.025  # m: a studio take's planted foot moving less than this is left alone


@dataclass(frozen=True)
class GroundReport:
    """What grounding did: contacts found, the largest height correction (m), the largest
    slide removed (m) and the largest leg change (degrees); ``skipped`` says why nothing
    was done."""

    contacts: int = 0
    lift: float = 0.0
    slide: float = 0.0
    legs: float = 0.0
    skipped: str = ""

    def line(self) -> str:
        if self.skipped:
            return f"not grounded: {self.skipped}"
        return (
            f"grounded: {self.contacts} contacts, height corrected by up to "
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


def _legs(motion: Motion, pos: np.ndarray, rots: np.ndarray) -> list[Leg]:
    sk = motion.skeleton
    roles = match_roles(sk, motion.meta.get(HUMANOID_KEY)).roles
    out = []
    for side in ("left", "right"):
        joints = [roles.get(f"{side}{part}") for part in ("UpperLeg", "LowerLeg", "Foot")]
        if None in joints:
            return []
        foot = joints[2]
        under = ops.subtree_mask(sk, [foot])
        points = [pos[:, under]]
        tips = np.flatnonzero(under[sk.tip_parents]) if len(sk.tip_parents) else []
        if len(tips):
            parents = sk.tip_parents[tips]
            points.append(pos[:, parents] + rot.quat_apply(rots[:, parents], sk.tip_offsets[tips]))
        cloud = np.concatenate(points, axis=1)
        toes = roles.get(f"{side}Toes")
        if toes is not None:
            ball = pos[:, toes]
        else:  # the foot's point farthest from the ankle: its tip, or the ankle alone
            reach = np.linalg.norm(cloud[0] - pos[0, foot], axis=-1)
            ball = cloud[:, int(np.argmax(reach))]
        out.append(Leg(joints[0], joints[1], foot, cloud[..., 1].min(axis=1), pos[:, foot], ball))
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
    pos, rots = ops.forward_kinematics(motion)
    legs = _legs(motion, pos, rots)
    if not legs:
        return empty
    found = _support(legs, motion.fps)
    ankles = np.stack([leg.ankle for leg in legs], axis=1)
    return np.where(np.stack(found.contact, axis=1)[..., None], ankles, np.nan)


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
    pos, rots = ops.forward_kinematics(motion)
    legs = _legs(motion, pos, rots)
    if not legs:
        return motion, GroundReport(skipped="no pair of legs found (upper leg, lower leg, foot)")
    fps = motion.fps
    lowest = np.stack([leg.lowest for leg in legs], axis=1)
    found = _support(legs, fps)
    if not found.count:
        return motion, GroundReport(skipped="no foot bears weight anywhere in the take")
    height = support.lift(lowest, found, fps, floor)
    off, planted = _slides(legs, found)
    if floor is None:  # a studio take's planted feet pivot and roll a little: left so
        size = np.linalg.norm(off, axis=-1, keepdims=True)
        off = off * (support.dead_band(size, STUDIO_SLIDE) / np.maximum(size, 1e-12))
    count = planted.sum(axis=0)
    frames = np.flatnonzero(count)
    agreed = (off * planted[..., None]).sum(axis=0)[frames] / count[frames, None]
    across = support.fill_between(frames, agreed, motion.frame_count, fps)
    move = np.stack([across[:, 0], height, across[:, 1]], axis=-1)  # (F, 3)
    root = _root_of(motion, legs[0].thigh)
    translations = motion.translations.copy()
    translations[:, root] += move
    rotations = motion.rotations.copy()
    turned = 0.0
    for k, leg in enumerate(legs):
        own = np.where(planted[k][:, None], off[k] - across, 0.0)
        residual = _eased(own, found.runs[k], motion.frame_count, fps)
        if not np.any(residual):
            continue
        shifted = pos + move[:, None]
        goal = shifted[:, leg.foot].copy()
        goal[:, [0, 2]] += residual
        turns = leg_ik.reach(
            shifted[:, leg.thigh], shifted[:, leg.shin], shifted[:, leg.foot], goal
        )
        _turn_leg(motion, rots, rotations, leg, turns)
        turned = max(turned, _degrees(turns.thigh), _degrees(turns.shin))
    slide = float(np.linalg.norm(off, axis=-1).max())
    report = GroundReport(found.count, float(np.abs(height).max()), slide, turned)
    meta = {**motion.meta, GROUND_REPORT_KEY: report.line()}
    return motion.replace(rotations=rotations, translations=translations, meta=meta), report


def _degrees(turn: np.ndarray) -> float:
    """The largest angle (degrees) of per-frame turns (F, 4)."""
    return float(np.degrees(2 * np.arccos(np.clip(np.abs(turn[:, 3]), 0.0, 1.0))).max())


def _turn_leg(motion: Motion, world: np.ndarray, out: np.ndarray, leg: Leg, turns) -> None:
    """``out`` (F, J, 4) local rotations: the thigh turned by ``turns.thigh`` about the hip,
    the shin by ``turns.shin`` after it, the foot keeping its world rotation."""
    parents = motion.skeleton.parents
    thigh_turn, shin_turn = turns.thigh, rot.quat_multiply(turns.shin, turns.thigh)

    def local(joint: int, new_world: np.ndarray, parent_turn) -> np.ndarray:
        parent = world[:, parents[joint]]
        if parent_turn is not None:
            parent = rot.quat_multiply(parent_turn, parent)
        return rot.normalize(rot.quat_multiply(rot.quat_conjugate(parent), new_world))

    out[:, leg.thigh] = local(leg.thigh, rot.quat_multiply(thigh_turn, world[:, leg.thigh]), None)
    # The shin hangs from the thigh (or a twist joint under it), the foot from the shin.
    shin_world = rot.quat_multiply(shin_turn, world[:, leg.shin])
    out[:, leg.shin] = local(leg.shin, shin_world, thigh_turn)
    out[:, leg.foot] = local(leg.foot, world[:, leg.foot], shin_turn)
