"""When each foot bears weight, and how far the figure must move to stand on its floor:
for one motion whose root may float, bob, dip, jitter and wander (a monocular capture).

Everything here is measured so that moving the root alone changes nothing: a foot bears
weight where it is still across the floor (its ankle or its ball), no higher than the
other foot, and not in flight; flight is the lower foot rising well above the level its
neighbourhood rests at (a rolling median over RESTING seconds, which short dips and jumps
do not move). Where a foot touches (a contact, or the lower foot sliding on the floor) the
sole belongs on the floor (y = 0): that sets the root's vertical correction there, its
jitter taken out frame by frame and the rest eased (a studio take keeps its own floor, less
a dead band for its centimetre of step-to-step variation); between contacts it is
interpolated. The root's path across the floor is ``root_path``'s.
Thresholds grow with the take's own jitter. Arrays over all frames; loops run over the two
feet and the contacts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...model.signals import (
    rolling_max,
    rolling_median,
    runs,
    smooth,
    smooth_runs,
    smoothstep,
)
from . import stillness

TOUCH_SPEED = 0.8  # m/s: the lower foot sliding slower (pivoting, pushing off) still touches
LOWER_BY = 0.04  # m: a foot this much above the other one is raised, not bearing weight
RISE = 0.08  # m: the lower foot this far above its neighbourhood's resting level is in flight
RESTING = 1.2  # s: the rolling median's window for that level
DEAD_BAND = 0.01  # m: vertical corrections this small are a studio take's variation: left
# s: the corrections are smoothed over this (a Gaussian's sigma); little, since a planted
# foot's jitter is the root's, and following it takes it out
EASE = 0.02
RAMP = stillness.STILL.blend  # s: a sole's say in the height grows over this from each end
SHAKE = 0.05  # s: what a planted sole's height does faster than this is the root's jitter
STUDIO_TREND = 4.0  # s: a studio take's floor follows only the median of its contacts over this
# m: a foot point further below the floor than this (and the jitter) shows a dip where no
# foot touches (in a jump's flight): the figure is lifted to within this of the floor
BELOW_FLOOR = 0.015


@dataclass(frozen=True)
class FootSupport:
    """One foot's contacts: ``contact`` (F,) the frames it bears weight (still, low, not in
    flight), ``runs`` their (start, stop), ``touch`` (F,) the frames it is on the floor
    (still or sliding), and per run whether it is pinned at its ball (else its ankle): the
    point of the foot that stays put over the contact, chosen once, from the take as read."""

    contact: np.ndarray
    runs: tuple[tuple[int, int], ...]
    touch: np.ndarray
    ball_pinned: tuple[bool, ...]

    def pinned_path(self, ankle: np.ndarray, ball: np.ndarray) -> np.ndarray:
        """(F, 2) the path across the floor of the pinned point over each contact (from the
        foot's ankle and ball paths (F, 3), moved or not), zero elsewhere."""
        out = np.zeros((len(ankle), 2))
        for (start, stop), at_ball in zip(self.runs, self.ball_pinned, strict=True):
            out[start:stop] = (ball if at_ball else ankle)[start:stop][:, [0, 2]]
        return out


@dataclass(frozen=True)
class Support:
    """The analysis of one take's feet: one record per foot, the take's jitter (m), and
    (F,) flight frames (the lower foot well off the floor)."""

    feet: tuple[FootSupport, ...]
    noise: float
    flight: np.ndarray

    @property
    def count(self) -> int:
        return sum(len(f.runs) for f in self.feet)

    @property
    def contacts(self) -> np.ndarray:
        """(K, F) every foot's contact mask."""
        return np.stack([f.contact for f in self.feet])

    @property
    def any_contact(self) -> np.ndarray:
        """(F,) the frames where some foot bears weight."""
        return self.contacts.any(axis=0)


def pinned_at_ball(ankle: np.ndarray, ball: np.ndarray) -> bool:
    """Whether a foot over one contact (its ankle and ball paths (N, 3)) stays put at its
    ball rather than at its ankle: the one that strays less from where it stands (a foot
    rolling onto its toes keeps its ball, a flat foot both)."""
    spread = [
        np.linalg.norm(p[:, [0, 2]] - np.median(p[:, [0, 2]], axis=0), axis=-1).max()
        for p in (ankle, ball)
    ]
    return bool(spread[1] < spread[0])


def find_support(lowest: np.ndarray, ankles: np.ndarray, balls: np.ndarray, fps: float) -> Support:
    """Contacts from each foot's lowest point height (F, K), ankle and ball paths
    (F, K, 3), for K feet (two legs; one works too), read off the one stillness analysis."""
    still = stillness.analyse(ankles, balls, fps)
    noise = still.noise
    lower = lowest.min(axis=1)
    resting = rolling_median(lower, round(RESTING * fps))
    share = stillness.STILL.height_share * noise
    flight = lower - resting > RISE + share
    records = []
    for k, foot in enumerate(still.feet):
        low = lowest[:, k] - lower < LOWER_BY + share
        mask = stillness.clean(foot.still & low & ~flight, fps)
        found = tuple(runs(mask))
        lowest_foot = lowest[:, k] - lower < share + 1e-9
        touch = mask | stillness.clean((foot.pace < TOUCH_SPEED) & lowest_foot & ~flight, fps)
        pins = tuple(pinned_at_ball(ankles[a:b, k], balls[a:b, k]) for a, b in found)
        records.append(FootSupport(mask, found, touch, pins))
    return Support(tuple(records), noise, flight)


def above_floor(
    height: np.ndarray, lowest: np.ndarray, noise: float, fps: float, floor: float = 0.0
) -> np.ndarray:
    """(F,) the root's vertical correction ``height``, raised where it would put the
    lowest foot point (``lowest``: (F, K) per foot, before the correction) through the
    ``floor`` by more than BELOW_FLOOR (and the jitter): a dip where no foot touches,
    which nothing else sees, costs no more than that."""
    under = floor - (lowest.min(axis=1) + height)
    under -= BELOW_FLOOR + stillness.STILL.height_share * noise
    width = max(1, round(EASE * fps))
    deficit = np.maximum(under, 0.0)
    held = rolling_max(deficit, 2 * width + 1)
    return height + np.maximum(smooth(held, EASE * fps), deficit)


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
    masks = np.stack([f.touch for f in support.feet], axis=1)  # (F, K)
    planted = masks.any(axis=1)
    frames = np.flatnonzero(planted)
    if not len(frames):
        return np.zeros(len(lowest))
    weights = _weights(masks, fps)[frames]
    heights = (weights * lowest[frames]).sum(axis=1) / weights.sum(axis=1)
    typical = float(np.median(heights))
    if floor is None:  # a studio take: its floor kept, only a drift of it corrected
        drift = rolling_median(typical - heights, round(STUDIO_TREND * fps))
        kept = dead_band(drift, DEAD_BAND)
    else:  # a monocular take: every contact on the floor, its jitter taken out exactly
        shake = _shake(lowest, support, fps)
        eased = fill_between(frames, floor - heights - shake[frames], len(lowest), fps)
        return eased + shake
    return fill_between(frames, kept, len(lowest), fps)


def _weights(masks: np.ndarray, fps: float) -> np.ndarray:
    """(F, K) how much each foot's sole counts where it touches: rising from nearly
    nothing to 1 over RAMP seconds in from each end of its run, so that a foot coming down
    beside another (its sole a little higher or lower) brings no step."""
    out = np.zeros(masks.shape)
    width = max(1.0, RAMP * fps)
    for k in range(masks.shape[1]):
        for start, stop in runs(masks[:, k]):
            index = np.arange(start, stop)
            u = np.minimum(index - start + 1, stop - index) / width
            out[start:stop, k] = np.maximum(smoothstep(u), 1e-3)
    return out


def _shake(lowest: np.ndarray, support: Support, fps: float) -> np.ndarray:
    """(F,) the root's frame-to-frame jitter up and down, seen at the contacts: the planted
    soles' common stray from their own smoothed heights over each contact (so a change of
    which feet are planted brings no step), zero off the contacts."""
    total, count = np.zeros(len(lowest)), np.zeros(len(lowest))
    for k, mask in enumerate(f.touch for f in support.feet):
        stray = lowest[:, k] - smooth_runs(lowest[:, k], mask, SHAKE * fps)
        total += np.where(mask, stray, 0.0)
        count += mask
    return -np.where(count > 0, total / np.maximum(count, 1), 0.0)
