"""Where a source foot is planted for the retarget: on the floor and still.

Stillness is read off the one analysis grounding's contacts come from (``stillness``: its
speed, jitter, smoothing and clean-up); a plant adds its height (within HEIGHT of the
floor, plus the jitter's share), joins plants a pivot splits, and keeps to the frames
whose ball stays near where it stands. Arrays over all frames; the only loops run over
plants.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...model.signals import edge_weights, runs, smooth
from . import stillness

# A planted foot: within HEIGHT of the floor (before the take's jitter is added), still
# (``stillness``), and near its plant's middle.
HEIGHT = 0.03  # m
DRIFT = 0.02  # m: a plant holds the frames within this of its middle (plus the jitter)
REJOIN = 0.25  # s: plants this close in time, on the same spot, are one
BLEND = 0.15  # s: how long a foot takes to blend into and out of its plant


def _rejoin(mask: np.ndarray, path: np.ndarray, fps: float, radius: float) -> np.ndarray:
    """Plants less than REJOIN seconds apart whose balls stand within ``radius`` of each
    other (on the floor) made one: a foot that pivots on its ball, or shuffles a couple of
    centimetres (a boxer's), is held on one spot."""
    out = mask.copy()
    found = runs(mask)
    for (a0, b0), (a1, b1) in zip(found, found[1:]):
        if a1 - b0 > REJOIN * fps:
            continue
        here = np.median(path[a0:b0][:, [0, 2]], axis=0)
        there = np.median(path[a1:b1][:, [0, 2]], axis=0)
        if np.linalg.norm(there - here) <= radius:
            out[b0:a1] = True
    return out


def _near_middle(mask: np.ndarray, path: np.ndarray, radius: float) -> np.ndarray:
    """Each plant cut to the frames whose ball stays within ``radius`` (on the floor) of
    where it stands in the plant's middle: a foot that creeps is not planted."""
    out = mask.copy()
    for start, stop in runs(mask):
        ground = path[start:stop][:, [0, 2]]
        middle = np.median(ground, axis=0)
        out[start:stop] = np.linalg.norm(ground - middle, axis=1) <= radius
    return out


@dataclass(frozen=True)
class Plants:
    """One foot's plants: ``mask`` (F,) planted frames, ``runs`` [(start, stop)], and
    ``weight`` (F,): 1 on a plant, easing to 0 over BLEND seconds either side."""

    mask: np.ndarray
    runs: list[tuple[int, int]]
    weight: np.ndarray
    nearest: np.ndarray  # (F,) which run each frame blends toward (-1: none)


def find_plants(
    height: np.ndarray,
    ball: np.ndarray,
    foot: stillness.FootStillness,
    fps: float,
    noise: float,
    held: np.ndarray | None = None,
) -> Plants:
    """Plants of one foot from the height (F,) of its lowest point above the floor, its
    ball's path (F, 3) and its stillness, for a take whose jitter is ``noise`` metres.
    ``held`` (F,): the frames grounding held the foot on the floor, when it did; plants
    keep to them, and as grounding took the jitter out there none is allowed for in the
    height (a foot it left standing in the air is not pulled down to the floor)."""
    path = smooth(ball, max(1.0, stillness.STILL.smoothing * fps))
    low = (
        height < HEIGHT + stillness.STILL.height_share * noise
        if held is None
        else held & (height < HEIGHT)
    )
    mask = stillness.clean(low & foot.ball_still, fps)
    mask = _rejoin(mask, path, fps, 2 * DRIFT + stillness.STILL.drift_share * noise)
    if held is not None:
        mask &= held  # a foot grounding let go between two plants lifted there
    mask = stillness.clean(
        _near_middle(mask, path, DRIFT + stillness.STILL.drift_share * noise), fps
    )
    return _planted(mask, fps)


def held_floor(lowest: np.ndarray, held: list[np.ndarray]) -> float:
    """The floor a grounded take stands on: where its held feet's lowest points (F, K)
    rest (the take's lowest 5th percentile if none is held)."""
    resting = np.concatenate([lowest[m, k] for k, m in enumerate(held)])
    return float(np.median(resting)) if resting.size else float(np.percentile(lowest, 5))


def keep_runs(plants: Plants, keep: np.ndarray, fps: float) -> Plants:
    """The plants ``keep`` (a flag per plant) picks, their blends made again."""
    if np.all(keep):
        return plants
    mask = np.zeros(len(plants.mask), dtype=bool)
    for (a, b), k in zip(plants.runs, keep, strict=True):
        mask[a:b] = k
    return _planted(mask, fps)


def _planted(mask: np.ndarray, fps: float) -> Plants:
    """The plants of a mask: its runs, and weights easing (``smoothstep``) from 0 to 1 over
    BLEND seconds before each plant and back after it, with the plant each frame eases
    toward."""
    weight, nearest = edge_weights(mask, BLEND * fps)
    run_of = np.cumsum(np.diff(np.concatenate([[0], mask.astype(np.int8)])) == 1) - 1
    toward = np.where(nearest >= 0, run_of[np.maximum(nearest, 0)], -1)
    return Plants(mask, runs(mask), weight, np.where(weight > 0, toward, -1))


def floor_height(
    lowest: np.ndarray, balls: list[np.ndarray], still: stillness.Stillness, fps: float
) -> float:
    """The floor a take stands on: where its feet's lowest points (F, K) rest while they
    are still (a low percentile of them, if they never are)."""
    both = lowest.min(axis=1)
    guess = float(np.percentile(both, 5))
    planted = [
        find_plants(lowest[:, k] - guess, b, still.feet[k], fps, still.noise).mask
        for k, b in enumerate(balls)
    ]
    resting = np.concatenate([lowest[m, k] for k, m in enumerate(planted)])
    return float(np.median(resting)) if resting.size else guess
