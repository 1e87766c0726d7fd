"""How the source stands: the floor under it, where its feet are planted, and how each
foot rests on the floor while planted.

A rig's rest pose need not hold its feet the way they stand on the floor: CMU 01_01's
rest feet are rolled about 15 degrees from the way its take's planted feet stand. A foot's
"flat" is therefore learnt from the take: its mean tilt (pitch and roll, heading taken
out) from its rest over its planted frames with the heel down. The retarget carries the
source foot's turn from that standing tilt (``SourceWorld.stand``), so a foot that stands
as the take's feet stand stands as the target's rest foot does: flat.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..ground.feet import contact, stillness
from ..ground.feet import geometry as feet
from ..ground.feet import toes as toes_
from ..ground.held import held_feet
from ..model import Motion, ops
from ..model import rotations as rot
from .source_world import SourceWorld

# A rest pose is taken to stand its feet flat unless the take's feet stand, heel down,
# more than MIN_TILT from it (CMU's, 15 degrees); a planted foot tilted more than MAX_TILT
# from it is not standing flat.
MIN_TILT = np.radians(5.0)
MAX_TILT = np.radians(25.0)
HEEL_UP = 0.01  # m: an ankle this much above its lowest while planted has its heel up
MIN_STANDING = 0.1  # s: the least planted time a standing tilt is learnt from


@dataclass
class Stance:
    """The source's floor height and jitter (m), per foot its lowest point's height
    (F, 2), ball path and plants, and per source foot or toes joint the tilt (a
    quaternion) it stands with, relative to its rest."""

    floor: float
    noise: float
    lowest: np.ndarray
    balls: list[np.ndarray]
    plants: list[contact.Plants]
    ankles: list[np.ndarray]  # (F, 3) per foot: the foot joint
    tilts: dict[int, np.ndarray] = field(default_factory=dict)


def find_stance(motion: Motion, source: SourceWorld, source_feet: list[int]) -> Stance:
    """The floor and each foot's plants, for the source's two foot joints."""
    fps = motion.fps
    lowest = np.stack([ops.lowest_under(motion, [f]) for f in source_feet], axis=1)
    balls = [source_ball(motion, source, f) for f in source_feet]
    ankles = [source.position(f) for f in source_feet]
    still = stillness.analyse(np.stack(ankles, axis=1), np.stack(balls, axis=1), fps)
    held = held_feet(motion, source_feet)
    if held is None:
        floor = contact.floor_height(lowest, balls, still, fps)
        held = [None] * len(source_feet)
    else:
        floor = contact.held_floor(lowest, held)
    plants = [
        contact.find_plants(lowest[:, k] - floor, balls[k], still.feet[k], fps, still.noise, h)
        for k, h in enumerate(held)
    ]
    return Stance(floor, still.noise, lowest, balls, plants, ankles)


def source_ball(motion: Motion, source: SourceWorld, foot: int) -> np.ndarray:
    """(F, 3) the source's ball of the foot: its toes joint, else its foot's farthest
    point ahead (an end site). A boxer pivots on the ball while the toe tip sweeps."""
    sk = motion.skeleton
    toes = toes_.toe_joint(sk, foot, None)
    if toes is not None:
        chain, sub_parents, at = ops.joint_chain(sk.parents, [toes])
        _, wp = ops.compose_world(
            sub_parents, motion.rotations[:, chain], motion.translations[:, chain]
        )
        return wp[:, at[toes]]
    points = feet.foot_points(sk, foot, None, {foot})
    return source.position(foot) + rot.quat_apply(
        source.rotation(foot), points.offsets[points.ball]
    )


def heel_down(ankle: np.ndarray, planted: np.ndarray, noise: float) -> np.ndarray:
    """(F,) the planted frames where the heel is down too: the ankle (F, 3) within
    HEEL_UP (plus the jitter) of the lowest it gets while planted. A foot standing on
    its ball, as a boxer's does, is planted with its heel up."""
    if not planted.any():
        return planted
    height = ankle[:, 1]
    lowest = np.percentile(height[planted], 5)
    return planted & (height <= lowest + HEEL_UP + stillness.STILL.drift_share * noise)


def standing_tilt(
    delta: np.ndarray, forward: np.ndarray, frames: np.ndarray, fps: float
) -> np.ndarray | None:
    """The mean tilt (a quaternion, heading taken out) of a joint whose world turn from
    its rest is ``delta`` (F, 4), over the ``frames`` (F,) it stands on the floor;
    ``forward``: the foot's horizontal rest direction. None when the rest stands as the
    take does (within MIN_TILT), or too few frames stand within MAX_TILT of the rest."""
    if frames.sum() < max(2, MIN_STANDING * fps):
        return None
    d = delta[frames]
    ahead = rot.quat_apply(d, forward)
    heading = np.arctan2(
        np.cross(forward, ahead)[:, 1], np.sum(forward[[0, 2]] * ahead[:, [0, 2]], axis=-1)
    )
    turn = rot.axis_angle_to_quat(feet.UP, heading)
    tilt = rot.quat_multiply(rot.quat_conjugate(turn), d)
    tilt = np.where(tilt[:, 3:] < 0, -tilt, tilt)
    tilt = tilt[2 * np.arccos(np.clip(tilt[:, 3], -1.0, 1.0)) <= MAX_TILT]
    if len(tilt) < max(2, MIN_STANDING * fps):
        return None
    mean = rot.normalize(tilt.mean(axis=0))
    return mean if 2 * np.arccos(min(1.0, abs(float(mean[3])))) > MIN_TILT else None
