"""When each foot bears weight, and how far the figure must move to stand on its floor:
for one motion whose root may float, bob, dip and jitter (a monocular capture).

Everything here is measured so that moving the root alone changes nothing: a foot bears
weight where it is still across the floor (its ankle or its ball), no higher than the
other foot, and not in flight; flight is the lower foot rising well above the level its
neighbourhood rests at (a rolling median over RESTING seconds, which short dips and jumps
do not move). At such a contact the sole belongs on the floor (y = 0): that sets the
root's vertical correction there, less a dead band that leaves a studio take's centimetre
of step-to-step variation alone; between contacts the correction is interpolated. Thresholds
grow with the take's own jitter. Arrays over all frames; loops run over the two feet and
the contacts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...model.signals import closed_runs, runs, smooth, speed, wobble

SPEED = 0.15  # m/s across the floor: a foot slower than this (plus the jitter's share) is still
LOWER_BY = 0.04  # m: a foot this much above the other one is raised, not bearing weight
RISE = 0.08  # m: the lower foot this far above its neighbourhood's resting level is in flight
RESTING = 1.2  # s: the rolling median's window for that level
MIN_CONTACT = 0.1  # s
MIN_GAP = 0.06  # s
DEAD_BAND = 0.01  # m: vertical corrections this small are a studio take's variation: left
# s: the corrections are smoothed over this (a Gaussian's sigma); little, since a planted
# foot's jitter is the root's, and following it takes it out
EASE = 0.02
STUDIO_TREND = 4.0  # s: a studio take's floor follows only the median of its contacts over this


@dataclass(frozen=True)
class Support:
    """The analysis of one take's feet: per foot (F,) contact masks and their runs, the
    take's jitter (m), and (F,) flight frames (the lower foot well off the floor)."""

    contact: tuple[np.ndarray, ...]
    runs: tuple[tuple[tuple[int, int], ...], ...]
    noise: float
    flight: np.ndarray

    @property
    def count(self) -> int:
        return sum(len(r) for r in self.runs)

    @property
    def any_contact(self) -> np.ndarray:
        return np.any(np.stack(self.contact), axis=0)


def jitter(points: np.ndarray, fps: float) -> float:
    """How far (m) points (F, 3) stray from their own smoothed path: the take's noise."""
    return wobble(points, 0.05 * fps)


def floor_speed(points: np.ndarray, fps: float) -> np.ndarray:
    """(F,) speed across the floor (x, z) of a smoothed path (F, 3)."""
    return speed(smooth(points[:, [0, 2]], max(1.0, 0.03 * fps)), fps)


def rolling_median(values: np.ndarray, width: int) -> np.ndarray:
    """(F,) the median of ``values`` over ``width`` frames centred on each (edges held)."""
    width = max(1, min(int(width) | 1, (len(values) - 1) | 1))
    half = width // 2
    padded = np.concatenate([np.repeat(values[:1], half), values, np.repeat(values[-1:], half)])
    windows = np.lib.stride_tricks.sliding_window_view(padded, width)
    return np.median(windows, axis=-1)


def clean(mask: np.ndarray, fps: float) -> np.ndarray:
    """Gaps shorter than MIN_GAP closed, then contacts shorter than MIN_CONTACT dropped."""
    return closed_runs(mask, MIN_GAP * fps, MIN_CONTACT * fps)


def find_support(lowest: np.ndarray, ankles: np.ndarray, balls: np.ndarray, fps: float) -> Support:
    """Contacts from each foot's lowest point height (F, K), ankle and ball paths
    (F, K, 3), for K feet (two legs; one works too)."""
    noise = float(np.median([jitter(ankles[:, k], fps) for k in range(ankles.shape[1])]))
    lower = lowest.min(axis=1)
    resting = rolling_median(lower, round(RESTING * fps))
    flight = lower - resting > RISE + 3 * noise
    limit = SPEED + 10 * noise
    masks, found = [], []
    for k in range(lowest.shape[1]):
        still = np.minimum(floor_speed(ankles[:, k], fps), floor_speed(balls[:, k], fps)) < limit
        low = lowest[:, k] - lower < LOWER_BY + 3 * noise
        mask = clean(still & low & ~flight, fps)
        masks.append(mask)
        found.append(tuple(runs(mask)))
    return Support(tuple(masks), tuple(found), noise, flight)


def dead_band(values: np.ndarray, band: float) -> np.ndarray:
    """``values`` with every part within ``band`` of zero taken out (a soft threshold)."""
    return np.sign(values) * np.maximum(np.abs(values) - band, 0.0)


def fill_between(frames: np.ndarray, values: np.ndarray, count: int, fps: float) -> np.ndarray:
    """(count, ...) ``values`` known at ``frames``, interpolated between them and held
    past the ends, then eased (EASE): a correction that never jumps."""
    if len(frames) == 0:
        return np.zeros((count,) + values.shape[1:])
    index = np.arange(count)
    flat = values.reshape(len(frames), -1)
    filled = np.stack([np.interp(index, frames, flat[:, c]) for c in range(flat.shape[1])], -1)
    return smooth(filled, EASE * fps).reshape((count,) + values.shape[1:])


def lift(lowest: np.ndarray, support: Support, fps: float, floor: float | None = 0.0) -> np.ndarray:
    """(F,) the root's vertical correction: at contacts, what puts the planted soles at
    ``floor`` (their mean; None: the level they typically rest at, a studio take's own
    floor), less the dead band around the take's typical correction; interpolated between
    contacts (swing, flight), so a jump keeps its height."""
    masks = np.stack(support.contact, axis=1)  # (F, K)
    planted = masks.any(axis=1)
    frames = np.flatnonzero(planted)
    if not len(frames):
        return np.zeros(len(lowest))
    heights = np.where(masks, lowest, 0.0).sum(axis=1)[frames] / masks[frames].sum(axis=1)
    typical = float(np.median(heights))
    if floor is None:  # a studio take: its floor kept, only a drift of it corrected
        drift = rolling_median(typical - heights, round(STUDIO_TREND * fps))
        kept = dead_band(drift, DEAD_BAND)
    else:  # a monocular take: every contact on the floor, the jitter eased out
        kept = floor - heights
    return fill_between(frames, kept, len(lowest), fps)
