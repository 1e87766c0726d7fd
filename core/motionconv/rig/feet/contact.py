"""Where a source foot is planted: on the floor and still.

Thresholds adapt to the take: a real iPhone take jitters by a centimetre, a studio take
by a millimetre, so the height and speed a still foot may show grow with the jitter
measured in the take itself (how far the ball of the foot strays from its own smoothed
path). Arrays over all frames; the only loops run over filter taps and plants.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...model.signals import closed_runs, runs, smooth, speed, wobble

# A still foot: within this height of the floor and slower than this (before the take's
# own jitter is added), for at least MIN_PLANT seconds; gaps shorter than MIN_GAP close.
HEIGHT = 0.03  # m
SPEED = 0.15  # m/s
DRIFT = 0.02  # m: a plant holds the frames within this of its middle (plus the jitter)
MIN_PLANT = 0.1  # s
MIN_GAP = 0.06  # s
REJOIN = 0.25  # s: plants this close in time, on the same spot, are one
BLEND = 0.15  # s: how long a foot takes to blend into and out of its plant


def _clean(mask: np.ndarray, fps: float) -> np.ndarray:
    """Close short gaps, then drop short plants."""
    return closed_runs(mask, MIN_GAP * fps, MIN_PLANT * fps)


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


@dataclass
class Plants:
    """One foot's plants: ``mask`` (F,) planted frames, ``runs`` [(start, stop)], and
    ``weight`` (F,): 1 on a plant, easing to 0 over BLEND seconds either side."""

    mask: np.ndarray
    runs: list[tuple[int, int]]
    weight: np.ndarray
    nearest: np.ndarray  # (F,) which run each frame blends toward (-1: none)


def jitter(ball: np.ndarray, fps: float) -> float:
    """How far (m) the ball of the foot strays from its smoothed path: the take's noise."""
    return wobble(ball, 0.05 * fps)


def _is_still(path: np.ndarray, fps: float, noise: float) -> np.ndarray:
    """(F,) where a smoothed path (F, 3) moves slower than a still foot may."""
    return speed(path, fps) < SPEED + 10 * noise


def find_plants(height: np.ndarray, ball: np.ndarray, fps: float, noise: float) -> Plants:
    """Plants of one foot from the height (F,) of its lowest point above the floor and
    its ball's path (F, 3), for a take whose jitter is ``noise`` metres."""
    path = smooth(ball, max(1.0, 0.03 * fps))
    low = height < HEIGHT + 3 * noise
    still = _is_still(path, fps, noise)
    mask = _clean(low & still, fps)
    mask = _rejoin(mask, path, fps, 2 * DRIFT + 2 * noise)
    mask = _clean(_near_middle(mask, path, DRIFT + 2 * noise), fps)
    found = runs(mask)
    weight, nearest = _blend(mask, found, fps)
    return Plants(mask, found, weight, nearest)


def keep_runs(plants: Plants, keep: np.ndarray, fps: float) -> Plants:
    """The plants ``keep`` (a flag per plant) picks, their blends made again."""
    if np.all(keep):
        return plants
    found = [r for r, k in zip(plants.runs, keep, strict=True) if k]
    mask = np.zeros(len(plants.mask), dtype=bool)
    for a, b in found:
        mask[a:b] = True
    weight, nearest = _blend(mask, found, fps)
    return Plants(mask, found, weight, nearest)


def _blend(
    mask: np.ndarray, found: list[tuple[int, int]], fps: float
) -> tuple[np.ndarray, np.ndarray]:
    """Weights easing (smoothstep) from 0 to 1 over BLEND seconds before each plant and
    back after it, and the plant each frame eases toward."""
    frames = len(mask)
    if not found:
        return np.zeros(frames), np.full(frames, -1)
    index = np.arange(frames)
    planted = np.flatnonzero(mask)
    run_of = np.cumsum(np.diff(np.concatenate([[0], mask.astype(np.int8)])) == 1) - 1
    i = np.searchsorted(planted, index)  # the first planted frame at or after each
    ahead = planted[np.minimum(i, len(planted) - 1)]
    behind = planted[np.maximum(i - 1, 0)]
    gap_ahead = np.where(i < len(planted), ahead - index, np.inf)
    gap_behind = np.where(i > 0, index - behind, np.inf)
    toward = np.where(gap_ahead <= gap_behind, ahead, behind)
    t = np.clip(1.0 - np.minimum(gap_ahead, gap_behind) / max(1.0, BLEND * fps), 0.0, 1.0)
    weight = t * t * (3 - 2 * t)
    return weight, np.where(weight > 0, run_of[toward], -1)


def floor_height(lowest: np.ndarray, balls: list[np.ndarray], fps: float) -> tuple[float, float]:
    """The floor a take stands on, and the take's jitter: where its feet's lowest points
    rest while they are still (a low percentile of them, if they never are)."""
    noise = float(np.median([jitter(b, fps) for b in balls])) if balls else 0.0
    both = lowest.min(axis=1)
    guess = float(np.percentile(both, 5))
    still = [find_plants(lowest[:, k] - guess, b, fps, noise).mask for k, b in enumerate(balls)]
    resting = np.concatenate([lowest[m, k] for k, m in enumerate(still)])
    return (float(np.median(resting)) if resting.size else guess), noise
