"""A path over the floor for a take whose root never moves: the hips-centred landmarks of
video lifters (VideoPose3D, MotionBERT, BlazePose's world landmarks), a dancer or a walker
kept on the spot. A planted foot stays where it landed, so while a foot bears weight the
root moves against that foot's motion: the root's velocity across the floor is minus the
weighted velocity of the feet, each weighted by how surely it is the one bearing weight
(the lower foot, and the one still over the floor on the path found so far: a few
rounds, from the lower and slower foot), then integrated. Grounding's root solve
(``root_path``) then holds each planted foot on its spot.

Arrays over all frames; the one loop runs over the feet.
"""

from __future__ import annotations

import numpy as np

from ..model.signals import smooth

SETTLE = 0.005  # m: a point this much lower than another bears (nearly) all the weight
SWING_SPEED = 1.5  # m/s across the floor: a foot moving this fast relative to the hips swings
STILL_ROOT = 0.01  # m: a root that moves less than this across the floor never moves
MOVING_FEET = 0.10  # m: ... while a foot sweeps this far across it: the take is root-relative
SMOOTH = 0.0  # s: the feet's paths smoothed over this first (a Gaussian's sigma): none, as
# a reader's joints come smoothed already, and 0.03 s more blurred the hand-over from one
# foot to the other (a BlazePose walk came out 3-7% short; 0-5% with none)
STILL_SPEED = 0.4  # m/s over the floor: a foot slower than this is (nearly) still
ROUNDS = 4  # times the weights are found again from the path found so far


def root_never_moves(root: np.ndarray, feet: np.ndarray) -> bool:
    """Whether a take is root-relative: its root (F, 3, Y up) stays put across the floor
    while its feet (F, K, 3) sweep across it."""
    if len(root) < 2:
        return False
    still = float(np.linalg.norm(np.ptp(root[:, [0, 2]], axis=0))) < STILL_ROOT
    sweep = float(np.linalg.norm(np.ptp(feet[..., [0, 2]], axis=0), axis=-1).max())
    return still and sweep > MOVING_FEET


def path_from_feet(points: np.ndarray, fps: float) -> np.ndarray:
    """(F, 2) the root's path across the floor (x, z; zero at the first frame) that keeps
    the weight-bearing point of the feet still: ``points`` (F, N, 3) every point of both
    feet (ankles, heels, toes), Y up. The point that bears weight is the lowest one and the
    one still over the floor: a heel at the strike, the toes as the heel rises."""
    frames = len(points)
    if frames < 2:
        return np.zeros((frames, 2))
    across = smooth(points[..., [0, 2]], SMOOTH * fps)
    velocity = np.gradient(across, axis=0) * fps  # (F, N, 2)
    speed = np.linalg.norm(velocity, axis=-1)
    heights = smooth(points[..., 1], SMOOTH * fps)
    low = np.exp(-(heights - heights.min(axis=1, keepdims=True)) / SETTLE)
    weight = low / (1.0 + (speed / SWING_SPEED) ** 4)
    root_velocity = np.zeros((frames, 2))
    for _ in range(ROUNDS):  # the point that bears weight is the one still over the floor
        weight /= np.maximum(weight.sum(axis=1, keepdims=True), 1e-300)
        root_velocity = -(weight[..., None] * velocity).sum(axis=1)
        over_floor = np.linalg.norm(velocity + root_velocity[:, None], axis=-1)
        weight = low * np.exp(-((over_floor / STILL_SPEED) ** 2)) + 1e-12 * low
    steps = 0.5 * (root_velocity[1:] + root_velocity[:-1]) / fps
    return np.concatenate([np.zeros((1, 2)), np.cumsum(steps, axis=0)])
