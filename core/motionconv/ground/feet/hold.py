"""How a planted foot is held in a one-camera take: from the moment it comes down until it
truly leaves the floor, whole while flat, by its ball while the heel is up.

A phone's foot does not stop dead between steps: at a stance's edges it drags a few
centimetres along the floor at 0.15-0.25 m/s, still at the height it stands at; over a
stance its heading wanders by a few degrees (the ankle swinging round the ball); and now
and then an ankle jumps for a frame and comes back. The contacts (``support``) are the
stance's still core; the hold stretches each to the whole stance, decided by the foot's
height and speed over it, against thresholds scaled to the take's jitter:

- a stance lasts while the foot's lowest point stays within LIFT (and the jitter) of the
  floor and it moves slower than DRAG_SPEED (a drag: held), and its held point stays
  within REACH of its spot; a foot that rises, swings or truly slides (a dance's slide,
  faster or farther) is let go;
- while the heel is down too (the ankle within HEEL_UP of where it stands), the foot is
  held whole: its ankle on one spot and its heading on one heading (the core's medians);
  with the heel up (rolling onto the toes, pivoting), its ball stays on its spot and the
  foot turns about it as it turns in the take;
- no point of a held foot goes more than SINK below the floor.

Positions come in already corrected (the root's height taken out), so the
floor is y = 0. Outside its stance the correction eases out over BLEND seconds, so nothing
pops as the foot lifts. Arrays over all frames; loops run over the stances.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...model.signals import edge_ease, runs, wobble
from .stillness import STILL, despiked, floor_speed, leaps

LIFT = 0.015  # m above the floor (and 3x the jitter): a foot's lowest point higher has left it
DRAG_SPEED = 0.6  # m/s across the floor (and 10x the jitter): slower, a drag; faster, a swing
REACH = 0.10  # m: a held point dragged farther than this from its spot is sliding
HEEL_UP = 0.005  # m: a heel this far above where it stands over the ball (and 3x its
# own jitter, over HEEL_SHAKE seconds) is up
HEEL_SHAKE = 0.05
STANDING = 1.0  # s: a stance longer than this is someone standing, not a step
ROLL = 0.015  # m: a standing foot whose ankle stays this near its spot is flat throughout
TURN = np.radians(10.0)  # a foot turned farther than this from its held heading is pivoting
SINK = 0.005  # m: a held foot's lowest point is kept no lower than this below the floor
BLEND = STILL.blend  # s: the correction eases in and out over this outside a stance


@dataclass(frozen=True)
class FootHold:
    """One foot's hold: ``span`` (F,) the frames it is held (its stances), ``runs`` their
    (start, stop), ``flat`` (F,) the held frames with the heel down too, and over the span
    ``move`` (F, 3) how far its ankle goes and ``yaw`` (F,) how far (radians, about +Y) the
    foot turns to be held (zero elsewhere: ``eased`` eases them out)."""

    span: np.ndarray
    runs: tuple[tuple[int, int], ...]
    flat: np.ndarray
    move: np.ndarray
    yaw: np.ndarray
    cut: np.ndarray  # (F,) the frames either side of a cut in the take: nothing eases across


def heading(ankle: np.ndarray, ball: np.ndarray) -> np.ndarray:
    """(F,) the way the foot points across the floor (radians from +Z toward +X)."""
    ahead = ball - ankle
    return np.arctan2(ahead[:, 0], ahead[:, 2])


def turned(vectors: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(F, 2) floor vectors (x, z) turned by ``angle`` (F,) about +Y."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack(
        [c * vectors[:, 0] + s * vectors[:, 1], c * vectors[:, 1] - s * vectors[:, 0]], -1
    )


def wrapped(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2 * np.pi) - np.pi


def stances(
    sole: np.ndarray, pace: np.ndarray, contact: np.ndarray, flight: np.ndarray, noise: float
) -> list[tuple[int, int]]:
    """The stances (start, stop) around each contact: the frames on either side of it
    where the foot stays on the floor (``sole``: its lowest point's height over it, (F,))
    and slower than a drag may be (``pace``, (F,) m/s), not in flight."""
    down = (sole < LIFT + STILL.height_share * noise) & (
        pace < DRAG_SPEED + STILL.jitter_share * noise
    )
    down &= ~flight
    down |= contact
    return [(a, b) for a, b in runs(down) if contact[a:b].any()]


def hold_foot(
    ankle: np.ndarray,
    ball: np.ndarray,
    sole: np.ndarray,
    contact: np.ndarray,
    flight: np.ndarray,
    noise: float,
    fps: float,
) -> FootHold:
    """The hold of one foot from its ankle and ball paths (F, 3) and the height of its
    lowest point (F,), all corrected (the floor at y = 0), its contacts (F,) and the
    take's flight frames (F,) and jitter (m)."""
    frames = len(ankle)
    path_a, path_b = despiked(ankle), despiked(ball)
    pace = np.minimum(floor_speed(path_a, fps), floor_speed(path_b, fps))
    # a leap that does not come back (a cut in the take: CMU's reference pose on its
    # first frame) is no stance; a frame or two that does is gone from the paths
    cut = leaps(path_a, noise)
    pace = np.where(cut, np.inf, pace)
    facing = heading(path_a, path_b)
    span = np.zeros(frames, dtype=bool)
    flat = np.zeros(frames, dtype=bool)
    goal = np.zeros((frames, 2))
    yaw = np.zeros(frames)
    found = []
    for start, stop in stances(sole, pace, contact, flight, noise):
        held = _stance(path_a, path_b, facing, contact, noise, fps, start, stop)
        if held is None:
            continue
        a, b, flat_run, goal_run, yaw_run = held
        span[a:b], flat[a:b], goal[a:b], yaw[a:b] = True, flat_run, goal_run, yaw_run
        found.append((a, b))
    move = np.zeros((frames, 3))
    move[:, 0] = np.where(span, goal[:, 0] - ankle[:, 0], 0.0)
    move[:, 2] = np.where(span, goal[:, 1] - ankle[:, 2], 0.0)
    move[:, 1] = np.where(span, np.maximum(-SINK - sole, 0.0), 0.0)
    return FootHold(span, tuple(found), flat, move, yaw, cut)


def eased(hold: FootHold, move: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """``move`` (F, 3: what is left of the hold's move for the leg to do, the root having
    done its part) and the hold's yaw, both eased out over BLEND seconds around each
    stance, zero beyond."""
    both = np.concatenate([move, hold.yaw[:, None]], axis=1) * hold.span[:, None]
    out = edge_ease(both, hold.span, max(1.0, BLEND * fps)) * ~hold.cut[:, None]
    return out[:, :3], out[:, 3]


def _stance(path_a, path_b, facing, contact, noise, fps, start, stop):
    """One stance's hold: (start, stop) cut where the held point strays past REACH, and
    over it the flat frames, the ankle's goal across the floor (x, z) and the foot's
    turn; None when too little of it is left."""
    core = np.flatnonzero(contact[start:stop]) + start
    # the heel's height over the ball: the root's bob and jitter move both alike
    rise = path_a[:, 1] - path_b[:, 1]
    shake = wobble(rise[start:stop, None], HEEL_SHAKE * fps)
    heel_down = rise[start:stop] <= np.percentile(rise[core], 10) + HEEL_UP + 3 * shake
    # a long stance whose ankle never leaves its spot never rolled onto the ball: its ankle
    # only bobbed up and down over a still foot (a Kinect's wobble 7 cm on a person standing)
    stands = np.median(path_a[core][:, [0, 2]], axis=0)
    roll = np.linalg.norm(path_a[start:stop][:, [0, 2]] - stands, axis=-1)
    standing = stop - start > STANDING * fps
    if standing and roll.max() < ROLL:
        heel_down = np.ones(stop - start, dtype=bool)
    ahead = (path_b - path_a)[start:stop][:, [0, 2]]
    facing = facing[start:stop]
    settled = heel_down & contact[start:stop]
    if not settled.any():
        settled = contact[start:stop]
    toward = _median_angle(facing[settled])
    yaw, near = held_heading(wrapped(facing - toward))
    flat = heel_down & near
    spot = np.median(path_a[start:stop][settled][:, [0, 2]], axis=0)
    ball_spot = np.median(spot + turned(ahead[settled], yaw[settled]), axis=0)
    if not (heel_down & contact[start:stop]).any():  # on its toes throughout: a boxer's
        ball_spot = np.median(path_b[core][:, [0, 2]], axis=0)
    goal = np.where(flat[:, None], spot, ball_spot - turned(ahead, yaw))
    held_at = np.where(flat[:, None], path_a[start:stop][:, [0, 2]], path_b[start:stop][:, [0, 2]])
    aim = np.where(flat[:, None], goal, ball_spot)
    strays = np.linalg.norm(held_at - aim, axis=-1) > REACH + STILL.height_share * noise
    strays &= ~contact[start:stop]
    first, last = core[0] - start, core[-1] - start
    before = np.flatnonzero(strays[:first])
    after = np.flatnonzero(strays[last:]) + last
    a = before[-1] + 1 if len(before) else 0
    b = after[0] if len(after) else stop - start
    if b - a < 2:
        return None
    return start + a, start + b, flat[a:b], goal[a:b], yaw[a:b]


def held_heading(off: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The turn (F,, radians) that holds a foot on its heading, for a foot ``off`` (F,)
    from it, and (F,) where it is near (within TURN): a phone's wobble of a few degrees
    is taken out; a foot turned farther is pivoting for real and is let go, the
    correction fading from TURN to nothing as it turns on to twice that, so the foot
    never lags a real turn by more than TURN nor turns back when its stance ends."""
    size = np.abs(off)
    fading = -np.sign(off) * TURN * np.clip(2.0 - size / TURN, 0.0, 1.0)
    return np.where(size <= TURN, -off, fading), size <= TURN


def _median_angle(angles: np.ndarray) -> float:
    """The median of angles (radians) near each other, across the +-pi seam."""
    first = float(angles[0])
    return first + float(np.median(wrapped(angles - first)))
