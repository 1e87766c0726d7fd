"""The measures a user needs to trust a take (``motionconv check``): how still its planted
feet are, where they stand against the floor, how the figure floats, how its hips shake,
how its bones stretch, where a joint moves faster than a person can, and, against the take
it was made from, how far its legs and upper body were turned.

Stances are found the way the real phone takes were measured, with no grounding code: runs
of STANCE_FRAMES or more where an ankle moves slower than STANCE_SPEED and is no more than
STANCE_ABOVE above the other ankle. Heights are the foot's lowest point (its joints and End
Sites) against y = 0. Arrays over all frames; loops run over the two feet and the stances.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..body.roles import SIDES, leg_chain, match_roles
from ..body.schemes import HUMANOID_KEY
from ..errors import ReadError
from ..model import Motion, ops
from ..model import rotations as rot
from ..model.signals import runs

STANCE_SPEED = 0.25  # m/s: an ankle slower than this (frame to frame, in 3D) may be planted
STANCE_ABOVE = 0.05  # m: and no more than this above the other ankle
STANCE_FRAMES = 5  # frames: the shortest stance
ACCEL_FPS = 24.0  # the hips' acceleration is measured at the rate phone takes are kept at
HIPS_POP_SPEED = 12.0  # m/s: hips faster than this (a sprinter's) are a pop, not a person
JOINT_POP_SPEED = 30.0  # m/s: any other joint faster than this (a pitcher's hand's) too


@dataclass(frozen=True)
class FootMeasures:
    """One foot over its stances: how far it slides (m, the 95th percentile over stances
    of each stance's largest distance across the floor between two positions of its still
    point, the ankle or the ball) and where its lowest point stands (m: median, 5th and
    95th percentiles)."""

    stances: int
    slide_p95: float
    contact_median: float
    contact_p5: float
    contact_p95: float


@dataclass(frozen=True)
class Against:
    """How far the take's legs and upper body turned from another take's (degrees, over
    frames and bones: the largest and the 99th percentile), and how far the upper body's
    joints moved relative to the hips (m, the largest)."""

    legs_max: float
    legs_p99: float
    upper_max: float
    upper_offset: float


@dataclass(frozen=True)
class TakeMeasures:
    feet: dict[str, FootMeasures]
    float_median: float  # m: the lower foot's lowest point over the take (its median)
    hips_accel_p99: float  # m/s²: across the floor, at ACCEL_FPS
    bone_spread: float  # m: the bone whose length changes most, its 99th minus 1st percentile
    bone_spread_name: str
    pops: list[int] = field(default_factory=list)  # frames where a joint moves too fast
    against: Against | None = None

    def as_dict(self) -> dict:
        """Plain data for JSON: a measure with nothing to measure (a foot with no stance)
        is None, not NaN (which JSON does not have)."""
        out = {
            "feet": {side: _plain(vars(foot)) for side, foot in self.feet.items()},
            "float_median_m": self.float_median,
            "hips_accel_p99_m_s2": self.hips_accel_p99,
            "bone_spread_m": self.bone_spread,
            "bone_spread_bone": self.bone_spread_name,
            "pop_frames": self.pops,
        }
        if self.against is not None:
            out["against"] = vars(self.against)
        return out


def _plain(values: dict) -> dict:
    return {k: None if isinstance(v, float) and v != v else v for k, v in values.items()}


def _legs(motion: Motion) -> dict[str, tuple[int, int, int]]:
    roles = match_roles(motion.skeleton, motion.meta.get(HUMANOID_KEY)).roles
    legs = {side: leg_chain(roles.get, side) for side in SIDES}
    found = {side: leg for side, leg in legs.items() if leg is not None}
    if len(found) < 2:
        raise ReadError(
            motion.meta.get("source_path"),
            "no pair of legs found (upper leg, lower leg, foot): nothing to check",
        )
    return found  # type: ignore[return-value]


def stance_runs(ankles: dict[str, np.ndarray], fps: float) -> dict[str, list[tuple[int, int]]]:
    """Per side, its stances (start, stop) from both ankles' paths (F, 3)."""
    out = {}
    for side, other in zip(SIDES, reversed(SIDES), strict=True):
        ankle = ankles[side]
        step = np.linalg.norm(np.diff(ankle, axis=0), axis=-1) * fps
        slow = np.concatenate([[False], step < STANCE_SPEED])
        low = ankle[:, 1] - ankles[other][:, 1] <= STANCE_ABOVE
        out[side] = [(a, b) for a, b in runs(slow & low) if b - a >= STANCE_FRAMES]
    return out


def _extent(path: np.ndarray) -> float:
    """The largest distance across the floor between two points of ``path`` (N, 3)."""
    across = path[:, [0, 2]]
    return float(np.linalg.norm(across[:, None] - across[None], axis=-1).max())


def _foot(
    ankle: np.ndarray, ball: np.ndarray, lowest: np.ndarray, stances: list[tuple[int, int]]
) -> FootMeasures:
    """A foot's measures; a stance's slide is its still point's (the ankle's or the
    ball's, whichever moves less: a foot rolling onto its toes keeps its ball still)."""
    if not stances:
        return FootMeasures(0, float("nan"), float("nan"), float("nan"), float("nan"))
    slides = [min(_extent(ankle[a:b]), _extent(ball[a:b])) for a, b in stances]
    heights = np.concatenate([lowest[a:b] for a, b in stances])
    return FootMeasures(
        len(stances),
        float(np.percentile(slides, 95)),
        float(np.median(heights)),
        float(np.percentile(heights, 5)),
        float(np.percentile(heights, 95)),
    )


def _ball(
    motion: Motion, posed: tuple[np.ndarray, np.ndarray], roles: dict, side: str, foot: int
) -> np.ndarray:
    """(F, 3) the ball of a foot: its toes joint, else its End Site, else its ankle."""
    positions, world_rot = posed[0], posed[1][:, foot]
    toes = roles.get(f"{side}Toes")
    if toes is not None:
        return positions[:, toes]
    sk = motion.skeleton
    tips = np.flatnonzero(sk.tip_parents == foot)
    if not len(tips):
        return positions[:, foot]
    return positions[:, foot] + rot.quat_apply(world_rot, sk.tip_offsets[tips[0]])


def _hips_accel(motion: Motion, hips: int) -> float:
    take = ops.resample(motion, ACCEL_FPS) if motion.fps != ACCEL_FPS else motion
    if take.frame_count < 3:
        return 0.0
    path = ops.forward_kinematics(take)[0][:, hips][:, [0, 2]]
    accel = np.linalg.norm(np.diff(path, 2, axis=0), axis=-1) * ACCEL_FPS**2
    return float(np.percentile(accel, 99))


def _bone_spread(motion: Motion, positions: np.ndarray) -> tuple[float, str]:
    parents = motion.skeleton.parents
    bones = np.flatnonzero(parents >= 0)
    if not len(bones) or motion.frame_count < 2:
        return 0.0, ""
    lengths = np.linalg.norm(positions[:, bones] - positions[:, parents[bones]], axis=-1)
    spread = np.percentile(lengths, 99, axis=0) - np.percentile(lengths, 1, axis=0)
    worst = int(np.argmax(spread))
    return float(spread[worst]), motion.skeleton.names[bones[worst]]


def _pops(motion: Motion, positions: np.ndarray, hips: int) -> list[int]:
    if motion.frame_count < 2:
        return []
    speed = np.linalg.norm(np.diff(positions, axis=0), axis=-1) * motion.fps  # (F-1, J)
    limit = np.full(positions.shape[1], JOINT_POP_SPEED)
    limit[hips] = HIPS_POP_SPEED
    roots = motion.skeleton.parents < 0
    limit[roots & (np.arange(len(limit)) != hips)] = np.inf  # a floor-level root may jump
    return (np.flatnonzero((speed > limit).any(axis=1)) + 1).tolist()


def _angles(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    cos = np.sum(u * v, -1) / np.maximum(
        np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1), 1e-12
    )
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def _against(
    motion: Motion,
    posed: tuple[np.ndarray, np.ndarray],
    raw: Motion,
    legs: dict[str, tuple[int, int, int]],
    hips: int,
) -> Against:
    if raw.frame_count != motion.frame_count:
        raise ReadError(
            raw.meta.get("source_path"),
            f"has {raw.frame_count} frames where the take checked against it has "
            f"{motion.frame_count}: --against needs the same take",
        )
    missing = [n for n in motion.skeleton.names if n not in raw.skeleton.names]
    if missing:
        raise ReadError(
            raw.meta.get("source_path"),
            f"has no joint {missing[0]!r}: --against needs the same take's skeleton",
        )
    order = np.array([raw.skeleton.index(n) for n in motion.skeleton.names])
    ours, world_rot = posed
    theirs_all, their_rot = ops.forward_kinematics(raw)
    theirs, their_rot = theirs_all[:, order], their_rot[:, order]
    leg_angles = []
    for upper, lower, foot in legs.values():
        for a, b in ((upper, lower), (lower, foot)):
            leg_angles.append(_angles(ours[:, b] - ours[:, a], theirs[:, b] - theirs[:, a]))
    leg = np.stack(leg_angles, axis=1)
    below = set()
    for upper, _, _ in legs.values():
        below |= set(np.flatnonzero(ops.subtree_mask(motion.skeleton, [upper])).tolist())
    above = [j for j in np.flatnonzero(ops.subtree_mask(motion.skeleton, [hips])) if j not in below]
    above = [j for j in above if j != hips]
    if not above:
        return Against(float(leg.max()), float(np.percentile(leg, 99)), 0.0, 0.0)
    inv_ours = rot.quat_conjugate(world_rot[:, hips])[:, None]
    inv_theirs = rot.quat_conjugate(their_rot[:, hips])[:, None]
    rel_ours = rot.quat_apply(inv_ours, ours[:, above] - ours[:, hips : hips + 1])
    rel_theirs = rot.quat_apply(inv_theirs, theirs[:, above] - theirs[:, hips : hips + 1])
    # each upper-body bone (a joint and its parent, both above the hips) in the hips' frame
    where = {j: k for k, j in enumerate(above)}
    pairs = [(k, where[int(p)]) for k, p in enumerate(motion.skeleton.parents[above]) if p in where]
    upper_angles = [
        _angles(rel_ours[:, k] - rel_ours[:, q], rel_theirs[:, k] - rel_theirs[:, q])
        for k, q in pairs
    ]
    upper = np.stack(upper_angles, axis=1) if upper_angles else np.zeros((1, 1))
    offset = float(np.linalg.norm(rel_ours - rel_theirs, axis=-1).max())
    return Against(float(leg.max()), float(np.percentile(leg, 99)), float(upper.max()), offset)


def measure(motion: Motion, against: Motion | None = None) -> TakeMeasures:
    """The measures of ``motion`` (and, with ``against``, how it differs from that take:
    the same take before a clean-up)."""
    legs = _legs(motion)
    roles = match_roles(motion.skeleton, motion.meta.get(HUMANOID_KEY)).roles
    hips = roles.get("hips", int(np.flatnonzero(motion.skeleton.parents < 0)[0]))
    posed = ops.forward_kinematics(motion)  # once: positions and rotations
    positions = posed[0]
    ankles = {side: positions[:, leg[2]] for side, leg in legs.items()}
    lowest = {side: ops.lowest_under(motion, [leg[2]]) for side, leg in legs.items()}
    stances = stance_runs(ankles, motion.fps)
    balls = {side: _ball(motion, posed, roles, side, leg[2]) for side, leg in legs.items()}
    feet = {side: _foot(ankles[side], balls[side], lowest[side], stances[side]) for side in legs}
    lower = np.minimum(*lowest.values())
    spread, bone = _bone_spread(motion, positions)
    return TakeMeasures(
        feet=feet,
        float_median=float(np.median(lower)),
        hips_accel_p99=_hips_accel(motion, hips),
        bone_spread=spread,
        bone_spread_name=bone,
        pops=_pops(motion, positions, hips),
        against=None if against is None else _against(motion, posed, against, legs, hips),
    )
