"""Planted feet stay planted: the floor, the plants and two-bone leg IK.

Where a source foot is planted (``contact``), the target's ball of the foot is held in one
place (where the source's stands, scaled, shifted by how the two feet differ) with the
foot's orientation kept, its lowest point on the floor (or, for a plant resting above it,
where the legs put it), and the leg reaches it with analytic two-bone IK: the knee stays
in the plane the leg bends in, and each plant blends in and out over ``contact.BLEND``
seconds by the correction its edge needs. The hips come down where a planted foot would
otherwise need a straight knee, and the toes bend where they would pass through the floor
(``toes``). Away from plants the legs are untouched. Arrays over all frames; loops run
over the two legs and the plants.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..body.pose import WorldPose
from ..body.roles import SIDES, leg_chain
from ..ground import leg_ik
from ..ground.feet import contact
from ..ground.feet import geometry as feet
from ..ground.feet import toes as toes_
from ..ground.leg_ik import REACH
from ..model import Motion
from ..model import rotations as rot
from ..model.signals import rolling_max, smooth
from . import footholds
from . import stance as stance_
from .plan import RetargetPlan
from .source_world import SourceWorld


@dataclass
class Leg:
    """One leg's target pairs, the joints between them and the foot's points."""

    upper: int
    lower: int
    foot: int
    thigh: list[int]  # target joints between the upper and the lower leg (twist bones)
    shin: list[int]
    points: feet.FootPoints
    source_foot: int
    toes: int | None  # the target's toes joint, paired or not
    ahead: np.ndarray  # (3,) the way the foot points, in the foot joint's own frame


@dataclass
class Planting:
    """What planting did: plants kept (both feet) and the largest leg correction."""

    plants: int
    degrees: float


def legs_of(plan: RetargetPlan) -> list[Leg]:
    """Both legs, when the upper legs, lower legs and feet are paired one below the other."""
    out = []
    driven = set(plan.s_of) | {j for path in plan.interior.values() for j in path}
    for side in SIDES:
        chain = leg_chain(plan.joint_of, side)
        if chain is None:
            return []
        upper, lower, foot = chain
        if plan.parent_pair.get(lower) != upper or plan.parent_pair.get(foot) != lower:
            return []
        toes = toes_.toe_joint(plan.target, foot, plan.joint_of(f"{side}Toes"))
        points = feet.foot_points(plan.target, foot, toes, driven)
        out.append(
            Leg(
                upper,
                lower,
                foot,
                plan.interior[lower],
                plan.interior[foot],
                points,
                plan.s_of[foot],
                toes,
                _ahead(plan, foot),
            )
        )
    return out


def _ahead(plan: RetargetPlan, foot: int) -> np.ndarray:
    """The way a target foot points at rest (toward its farthest point; for a foot with
    nothing ahead of its ankle, a rig's FBX without toes, the way the rest pose faces),
    in the foot joint's frame."""
    forward = feet.forward(plan.target, foot)
    if forward is None:
        (_, left), (_, right) = plan.legs()
        forward = rot.unit(np.cross(plan.p0t[left] - plan.p0t[right], feet.UP))
    return rot.quat_apply(rot.quat_conjugate(plan.r0t[foot]), forward)


def _heading(leg: Leg, posed: WorldPose) -> np.ndarray:
    """(F, 3) the horizontal way the foot points, frame by frame."""
    ahead = rot.quat_apply(posed.rot[leg.foot], leg.ahead)
    ahead[:, 1] = 0.0
    return rot.unit(ahead)


def placed(plan: RetargetPlan, posed: WorldPose) -> WorldPose:
    """``posed`` with every driven joint from the hips down where its parent carries it."""
    return posed.placed(plan.target, [j for j in sorted(posed.rot) if j != plan.hips])


def stance(
    plan: RetargetPlan, legs: list[Leg], motion: Motion, source: SourceWorld
) -> stance_.Stance | None:
    """How the source stands (its floor, its plants), and the standing tilt of each source
    foot and toes joint whose target foot keeps its tilt from standing flat; None when
    the target has no pair of legs (``legs_of``) or the take is a single frame."""
    if not legs or motion.frame_count < 2:
        return None
    found = stance_.find_stance(motion, source, [leg.source_foot for leg in legs])
    tilts: dict[int, np.ndarray] = {}
    for leg, plants in zip(legs, found.plants, strict=True):
        forward = feet.forward(plan.source, leg.source_foot)
        if forward is None or feet.forward(plan.target, leg.foot) is None:
            continue
        if feet.same_shape(plan.source, leg.source_foot, plan.target, leg.foot, plan.scale):
            continue  # a copy's rest foot stands as the source's does
        side = plan.label[leg.foot].removesuffix("Foot")
        toes = plan.joint_of(f"{side}Toes")
        under = [toes] if toes is not None and plan.parent_pair.get(toes) == leg.foot else []
        flat = stance_.heel_down(source.position(leg.source_foot), plants.mask, found.noise)
        for t in [leg.foot, *under]:
            s = plan.s_of[t]
            tilt = stance_.standing_tilt(source.delta(s), forward, flat, motion.fps)
            if tilt is not None:
                tilts[s] = tilt
    return replace(found, tilts=tilts)


@dataclass(frozen=True)
class FootPlant:
    """One target foot's state while planting: its leg, its points and lowest point as the
    figure moves (F, 3) and (F,), the source's plants it keeps, the way it points (its
    heading, kept by the IK), whether its plants rest on the floor, and its ankle's goal."""

    leg: Leg
    points: np.ndarray
    lowest: np.ndarray
    plants: contact.Plants
    on_floor: np.ndarray
    heading: np.ndarray
    goal: np.ndarray | None = None


def plant_feet(
    plan: RetargetPlan, legs: list[Leg], stand: stance_.Stance, fps: float, posed: WorldPose
) -> tuple[WorldPose, Planting]:
    """The target ``posed`` put on the floor (the source's, scaled) with its planted feet
    kept planted, as the source's ``stand`` says they are, and its toes bent at the floor;
    and what that did."""
    if not any(p.runs for p in stand.plants):
        return posed, Planting(0, 0.0)
    posed = placed(plan, posed)
    points = [feet.place(leg.points, posed) for leg in legs]
    lowest = [
        footholds.lowest_of(leg.points, pts, stand, k, plan.scale)
        for k, (leg, pts) in enumerate(zip(legs, points))
    ]
    floor, lift, held, on_floor = footholds.standing(plan.scale, stand, lowest)
    posed = posed.lifted(lift)
    planted = [
        FootPlant(
            leg,
            points[k] + np.array([0.0, lift, 0.0]),  # lift: one height for the take
            lowest[k] + lift,  # the feet moved with the figure
            contact.keep_runs(stand.plants[k], held[k], fps),
            on_floor[k][held[k]],  # of the plants kept, those on the floor
            _heading(leg, posed),  # the IK keeps the feet's turn
        )
        for k, leg in enumerate(legs)
    ]
    planted = [
        replace(
            foot,
            goal=posed.pos[foot.leg.foot]
            + footholds.goal(
                footholds.ball_of(foot.leg.points, foot.points, stand, k, plan.scale),
                foot.lowest,
                foot.plants,
                floor,
                plan.scale * stand.balls[k],
                foot.heading,
                foot.on_floor,
            ),
        )
        for k, foot in enumerate(planted)
    ]
    posed = posed.lifted(_hips_follow(planted, posed, fps))
    posed = posed.lifted(-_hips_drop(planted, posed, fps))
    degrees = 0.0
    for foot in planted:
        posed, turned = _reach(foot.leg, foot.goal, foot.plants.weight, foot.heading, posed)
        degrees = max(degrees, turned)
    for leg in legs:
        if leg.toes is not None:
            posed = toes_.keep_above(plan.target, leg.foot, leg.toes, floor, posed)
    planting = Planting(sum(len(foot.plants.runs) for foot in planted), degrees)
    return placed(plan, posed), planting


def _hips_follow(planted: list[FootPlant], posed: WorldPose, fps: float) -> np.ndarray:
    """(F,) how far the hips move up or down so the planted legs keep the length the
    source's pose gives them (a straight leg stays straight): the figure moves, not the
    knees. Weighted by the plants' blends; a tenth of a second of smoothing."""
    frames = len(planted[0].goal)
    total, weights = np.zeros(frames), np.zeros(frames)
    for foot in planted:
        hip, ankle = posed.pos[foot.leg.upper], posed.pos[foot.leg.foot]
        height = _hip_height(hip, foot.goal, np.linalg.norm(ankle - hip, axis=-1))
        total += foot.plants.weight * (foot.goal[:, 1] + height - hip[:, 1])
        weights += foot.plants.weight
    follow = np.where(weights > 0, total / np.maximum(weights, 1e-12), 0.0) * np.minimum(weights, 1)
    return smooth(follow, max(1.0, 0.05 * fps))


def _hips_drop(planted: list[FootPlant], posed: WorldPose, fps: float) -> np.ndarray:
    """(F,) how far the hips come down so no planted leg stretches past REACH: the most
    either leg needs, spread over a tenth of a second either side so nothing pops. Only a
    foot on its plant counts: one blending in or out reaches as far as it can, rather
    than pull the hips (and the other, planted, leg) down with it at a stiff heel strike."""
    need = np.zeros(len(planted[0].goal))
    for foot in planted:
        leg, plants = foot.leg, foot.plants
        hip, knee, ankle = (posed.pos[j] for j in (leg.upper, leg.lower, leg.foot))
        reach = REACH * (
            np.linalg.norm(knee - hip, axis=-1) + np.linalg.norm(ankle - knee, axis=-1)
        )
        target = ankle + plants.weight[:, None] * (foot.goal - ankle)
        lower = hip[:, 1] - target[:, 1] - _hip_height(hip, target, reach)
        need = np.maximum(need, np.where(plants.mask, np.maximum(lower, 0.0), 0.0))
    if not need.any():
        return need
    radius = max(1, round(0.1 * fps))
    return smooth(rolling_max(need, 2 * radius + 1), radius / 2)


def _hip_height(hip: np.ndarray, ankle: np.ndarray, length: np.ndarray) -> np.ndarray:
    """(F,) how high above ``ankle`` a hip sits, where it is now across the floor, for a
    leg reaching ``length`` from one to the other (0 where the leg cannot reach across)."""
    across = np.sum((ankle - hip)[:, [0, 2]] ** 2, axis=-1)
    return np.sqrt(np.maximum(length**2 - across, 0.0))


def _reach(
    leg: Leg, goal: np.ndarray, weight: np.ndarray, forward: np.ndarray, posed: WorldPose
) -> tuple[WorldPose, float]:
    """Two-bone IK (``ground.leg_ik``) toward ``goal`` blended by ``weight``: the thigh and
    shin (and the joints between) turn, the foot keeps its world orientation. ``forward``
    (F, 3): the way the foot points, for a straight leg's bend plane. A blending foot
    reaches as far as the leg goes (the hips keep planted legs within REACH). Returns the
    pose so turned and the largest turn of the thigh's or the shin's chord, in degrees."""
    hip, knee, ankle = (posed.pos[j] for j in (leg.upper, leg.lower, leg.foot))
    target = ankle + weight[:, None] * (goal - ankle)
    turns = leg_ik.reach(hip, knee, ankle, target, forward, straightest=1 - 1e-9)
    active = weight > 0
    identity = rot.identity_quaternions((len(weight),))
    swing_thigh = np.where(active[:, None], turns.thigh, identity)
    swing_shin = np.where(active[:, None], rot.quat_multiply(turns.shin, turns.thigh), identity)
    posed = posed.turned([leg.upper, *leg.thigh], swing_thigh)
    posed = posed.turned([leg.lower, *leg.shin], swing_shin)
    turned = [
        _angle(knee - hip, turns.knee - hip),
        _angle(ankle - knee, turns.ankle - turns.knee),
    ]
    return posed, float(max(np.where(active, t, 0.0).max() for t in turned))


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cos = np.sum(rot.unit(a) * rot.unit(b), axis=-1)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
