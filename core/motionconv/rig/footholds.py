"""Where each planted foot goes: the floor, which plants are on it, and the spot each
held ball stands on.

The floor is the lower quarter of where the source's still feet rest, scaled by the leg
ratio; a plant well above it is not on the floor, and is left to the source's legs. The
spot is where the source's ball stands over the plant, scaled, shifted by how the target's
ball sits from the source's in the foot's own frame; so one plant lies from the next as the
source's do. A foot that is an ankle alone (an FBX without toe bones) takes its sole and
ball from the source's foot. Arrays over all frames; loops run over the plants.
"""

from __future__ import annotations

import numpy as np

from ..ground.feet import contact
from ..ground.feet import geometry as feet
from .stance import Stance

LOW = 25  # the floor: this percentile of where the source's still feet rest
ON_FLOOR = 0.015  # m: a plant resting higher above the floor (plus the jitter) is not on it


def lowest_of(
    foot: feet.FootPoints, points: np.ndarray, stand: Stance, k: int, scale: float
) -> np.ndarray:
    """(F,) the height of the target foot's lowest point (``points``: (F, P, 3), its
    points placed; ``k``: which of the source's feet it follows). A foot that is an ankle alone
    (a rig's FBX without toe bones or end sites) has no sole of its own to stand on: it
    is taken to be shaped as the source's, its sole below the ankle as far as the source's
    is below its ankle, scaled."""
    if len(foot.offsets) > 1:
        return points[:, :, 1].min(axis=1)
    return points[:, 0, 1] - scale * (stand.ankles[k][:, 1] - stand.lowest[:, k])


def ball_of(
    foot: feet.FootPoints, points: np.ndarray, stand: Stance, k: int, scale: float
) -> np.ndarray:
    """(F, 3) the target's ball of the foot; for a foot that is an ankle alone, where the
    source's ball lies from its ankle, scaled (see ``lowest_of``)."""
    if len(foot.offsets) > 1:
        return points[:, foot.ball]
    return points[:, 0] + scale * (stand.balls[k] - stand.ankles[k])


def standing(
    scale: float, stand: Stance, lowest: list[np.ndarray]
) -> tuple[float, float, list[np.ndarray], list[np.ndarray]]:
    """The target's floor, how far to lift the figure so its feet rest on it, and per
    foot which of the source's plants (a flag per plant) are kept and which of them are
    on the floor. ``lowest``: (F,) per foot, the target's lowest foot point as its legs
    put it.

    The floor is the lower quarter of where the source's still feet rest, scaled. A plant
    resting within ON_FLOOR of it is on the floor: its foot is held in place there. A
    still foot resting higher is not on the floor (a raised floor, a take whose floor
    drifts) and is left to the source's legs, unless the target's legs would put it below
    the floor: then it is kept, only to be lifted onto the floor."""
    found = stand.plants
    levels_s = [
        np.array([np.median(stand.lowest[a:b, k]) for a, b in p.runs]) for k, p in enumerate(found)
    ]
    resting_s = np.concatenate([stand.lowest[p.mask, k] for k, p in enumerate(found)])
    floor_s = float(np.percentile(resting_s, LOW))
    on_floor = [lv - floor_s <= ON_FLOOR + 2 * stand.noise for lv in levels_s]
    floor = scale * floor_s
    resting = np.concatenate([lo[frames_of(p, on)] for lo, p, on in zip(lowest, found, on_floor)])
    lift = float(floor - np.median(resting)) if resting.size else 0.0
    held = [
        on | (np.array([np.median(lo[a:b]) + lift for a, b in p.runs]) < floor) if p.runs else on
        for lo, p, on in zip(lowest, found, on_floor)
    ]
    return floor, lift, held, on_floor


def frames_of(plants: contact.Plants, keep: np.ndarray) -> np.ndarray:
    """(F,) the frames of the plants ``keep`` (a flag per plant) picks."""
    out = np.zeros(len(plants.mask), dtype=bool)
    for (a, b), k in zip(plants.runs, keep, strict=True):
        out[a:b] = k
    return out


def goal(
    ball: np.ndarray,
    lowest: np.ndarray,
    plants: contact.Plants,
    floor: float,
    source_ball: np.ndarray,
    forward: np.ndarray,
    pinned: np.ndarray,
) -> np.ndarray:
    """(F, 3) how far the ankle moves when the foot is fully planted: the foot moved, its
    orientation kept, so its lowest point is on the ``floor`` and its ball where the source's
    stands over the plant (``source_ball``: scaled), shifted as the target's ball sits
    from the source's on average in the foot's own frame (the feet are shaped
    differently): one plant lies from the next as the source's do. ``forward``: (F, 3)
    the way the foot points; ``pinned``: per plant, whether it is on the floor (a plant
    that is not is only lifted onto it)."""
    move = np.zeros_like(ball)
    if plants.runs:
        heading = np.arctan2(forward[:, 0], forward[:, 2])
        cos, sin = np.cos(heading), np.sin(heading)
        apart = ball[:, [0, 2]] - source_ball[:, [0, 2]]  # (x, z) in the world
        local = np.stack(
            [cos * apart[:, 0] - sin * apart[:, 1], sin * apart[:, 0] + cos * apart[:, 1]], 1
        )
        shift = np.median(local[plants.mask], axis=0)  # in the foot's frame, over every plant
        expected = source_ball[:, [0, 2]] + np.stack(
            [cos * shift[0] + sin * shift[1], -sin * shift[0] + cos * shift[1]], 1
        )
        anchors = np.array([np.median(expected[a:b], axis=0) for a, b in plants.runs])
        near = plants.nearest >= 0
        run = plants.nearest[near]
        # a frame easing in or out takes the correction of the plant's edge, and only a
        # little (the square of its weight) of the pull toward where the foot will land:
        # it moves much as the legs move it, and leaves or reaches the plant smoothly
        frames = np.flatnonzero(near)
        starts = np.array([a for a, _ in plants.runs])[run]
        stops = np.array([b for _, b in plants.runs])[run] - 1
        edge = np.clip(frames, starts, stops)
        pull = plants.weight[near] ** 2
        move[np.ix_(near, [0, 2])] = (
            anchors[run]
            - ball[edge][:, [0, 2]]
            + pull[:, None] * (ball[edge] - ball[near])[:, [0, 2]]
        )
        move[near, 1] = floor - lowest[edge] + pull * (lowest[edge] - lowest[near])
        loose = near.copy()  # a foot only lifted onto the floor is not held in place
        loose[near] = ~pinned[run]
        move[np.ix_(loose, [0, 2])] = 0.0
    return move
