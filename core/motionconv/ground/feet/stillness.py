"""When a foot is still: the one analysis of the feet that grounding's contacts
(``support``) and the retarget's plants (``contact``) are both read from, so the two can
never drift apart.

A foot is still where it moves across the floor slower than a still foot may: SPEED, plus
JITTER_SHARE times the take's own jitter (a real iPhone take jitters by a centimetre, a
studio take by a millimetre). Its pace is the slower of its ankle's and its ball's (a foot
rolling onto its toes keeps its ball still, one rocking on its heel its ankle), each path
smoothed over SMOOTHING seconds with the take's ends mirrored, so a foot standing still as
the take begins or ends reads still there too. A leap across the floor in one frame is a
cut in the take (CMU's reference pose on its first frame), never a still foot. Masks are
cleaned the same way everywhere: gaps under MIN_GAP closed, runs under MIN_RUN dropped.
Arrays over all frames; the only loop runs over the feet.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...model.signals import closed_runs, rolling_median, smooth, speed, wobble

# meta: {foot joint name: (F,) bool} the frames grounding holds each foot on its floor, so
# a retarget that follows plants the feet grounding planted and no others (a foot that
# stands still in the air is not pulled down to a floor it is not on)
HELD_KEY = "ground:held"
POP_FRAMES = 5  # frames: a rolling median this wide takes out a frame or two of a jump
POP = 0.06  # s: a pop across the floor this short (two frames at 24 fps) is no motion
POP_SIZE = 0.015  # m: and a frame this far off its neighbours' median is in a pop


@dataclass(frozen=True)
class Thresholds:
    """The still-foot thresholds, in one place: speeds in m/s, lengths in m, times in s."""

    speed: float = 0.15  # across the floor, before the jitter's share is added
    jitter_share: float = 10.0  # the jitter (m) times this is added to ``speed``
    smoothing: float = 0.03  # a foot's path is smoothed over this before its pace is read
    jitter_window: float = 0.05  # the jitter: how far a path strays from itself smoothed so
    min_run: float = 0.1  # a still run shorter than this is not one
    min_gap: float = 0.06  # a gap shorter than this inside a still run is closed
    leap: float = 0.05  # a foot jumping this far (and 6x the jitter) in one frame: a cut
    leap_share: float = 6.0  # the jitter times this is added to ``leap``
    # every height and length margin (a sole on the floor, a foot in flight, a held point
    # strayed) grows by the jitter times this; a drift or a heel's rise by twice the jitter
    height_share: float = 3.0
    drift_share: float = 2.0
    blend: float = 0.1  # a correction made over contacts eases in and out over this

    def limit(self, noise: float) -> float:
        """The speed (m/s) a still foot stays under in a take whose jitter is ``noise``."""
        return self.speed + self.jitter_share * noise


STILL = Thresholds()


def jitter(points: np.ndarray, fps: float) -> float:
    """How far (m) points (F, 3) stray from their own smoothed path: the take's noise."""
    return wobble(points, STILL.jitter_window * fps)


def floor_speed(points: np.ndarray, fps: float) -> np.ndarray:
    """(F,) speed across the floor (x, z) of a path (F, 3), smoothed over SMOOTHING seconds
    with the take's ends mirrored."""
    return path_speed(points[:, [0, 2]], fps)


def path_speed(points: np.ndarray, fps: float) -> np.ndarray:
    """(F,) speed of a path (F, D), smoothed over SMOOTHING seconds with the ends mirrored."""
    return speed(smooth(points, max(1.0, STILL.smoothing * fps), ends="mirror"), fps)


def leaps(points: np.ndarray, noise: float) -> np.ndarray:
    """(F,) the frames either side of a leap of ``points`` (F, 3) across the floor farther
    than LEAP (plus the jitter's share) in one frame: a cut, which smoothing would hide."""
    step = (
        np.linalg.norm(np.diff(points[:, [0, 2]], axis=0), axis=-1)
        > STILL.leap + STILL.leap_share * noise
    )
    out = np.zeros(len(points), dtype=bool)
    out[:-1] |= step
    out[1:] |= step
    return out


def clean(mask: np.ndarray, fps: float) -> np.ndarray:
    """Gaps shorter than MIN_GAP closed, then runs shorter than MIN_RUN dropped."""
    return closed_runs(mask, STILL.min_gap * fps, STILL.min_run * fps)


@dataclass(frozen=True)
class FootStillness:
    """One foot's stillness: ``pace`` (F,) m/s across the floor (the slower of its ankle and
    ball; infinite at a cut), ``cut`` (F,) the frames either side of a cut, ``still`` (F,)
    where it is slower than a still foot may be, and ``ball_still`` (F,) where its ball
    alone is (what holds a foot by its ball needs; a heel rocking on a still ankle moves
    it). Neither is cleaned yet: a caller adds its own height test first."""

    pace: np.ndarray
    cut: np.ndarray
    still: np.ndarray
    ball_still: np.ndarray


@dataclass(frozen=True)
class Stillness:
    """The take's jitter (m, its ankles' median) and each foot's stillness."""

    noise: float
    feet: tuple[FootStillness, ...]


def pace_of(ankle: np.ndarray, ball: np.ndarray, fps: float, noise: float) -> FootStillness:
    """One foot's stillness from its ankle and ball paths (F, 3). Its pace and its cuts
    are read off the paths with a pop across the floor taken out (``steady``: a phone's
    pop moves a planted foot for a couple of frames, and would split its contact); a leap
    that does not come back is a cut."""
    ankle, ball = steady(ankle, fps), steady(ball, fps)
    cut = leaps(ankle, noise)
    pace = np.where(cut, np.inf, np.minimum(floor_speed(ankle, fps), floor_speed(ball, fps)))
    limit = STILL.limit(noise)
    ball_still = (path_speed(ball, fps) < limit) & ~cut
    return FootStillness(pace, cut, pace < limit, ball_still)


def despiked(
    points: np.ndarray, columns: tuple[int, ...] | None = None, width: int = POP_FRAMES
) -> np.ndarray:
    """(F, D) ``points`` with a frame or two that jumps away and comes back taken out: a
    rolling median of ``width`` frames of each of ``columns`` (all by default); smooth
    motion passes (nearly) unchanged. A jump at the take's first or last frame stays (the
    edges are held): a cut there is kept."""
    if len(points) < width:
        return points.copy()
    out = points.copy()
    for axis in range(points.shape[1]) if columns is None else columns:
        out[:, axis] = rolling_median(points[:, axis], width)
    return out


def steady(points: np.ndarray, fps: float) -> np.ndarray:
    """(F, 3) ``points`` with a pop across the floor of up to POP seconds taken out: the
    frames that stray more than POP_SIZE from their rolling median (``despiked`` floor
    coordinates) take its value; the rest, and the height, are kept exactly (a jump's
    take-off is real, and so is a foot's slow drift near the still-foot speed)."""
    median = despiked(points, (0, 2), 2 * max(2, round(POP * fps)) + 1)
    stray = np.linalg.norm((points - median)[:, [0, 2]], axis=-1) > POP_SIZE
    return np.where(stray[:, None], median, points)


def analyse(ankles: np.ndarray, balls: np.ndarray, fps: float) -> Stillness:
    """The stillness of K feet from their ankle and ball paths (F, K, 3)."""
    noise = float(np.median([jitter(ankles[:, k], fps) for k in range(ankles.shape[1])]))
    return Stillness(
        noise,
        tuple(pace_of(ankles[:, k], balls[:, k], fps, noise) for k in range(ankles.shape[1])),
    )
