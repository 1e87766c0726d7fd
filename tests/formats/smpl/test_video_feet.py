"""A Human3.6M foot has its ankle alone: the toes it rolls onto are put where an adult's are
(video_take._foot_points), on synthetic arrays: a foot rolling over its toes keeps them
still, a foot coming down has them in the air."""

from __future__ import annotations

import numpy as np

from motionconv_smpl.video_layouts import H36M
from motionconv_smpl.video_take import FOOT, _foot_points

FPS = 30.0


def figure(ankle: np.ndarray) -> np.ndarray:
    """(F, 17, 3) a Human3.6M figure facing +Z whose left ankle follows ``ankle`` (F, 3)."""
    frames = len(ankle)
    joints = np.zeros((frames, 17, 3))
    joints[:, H36M.index("LHip")] = [0.1, 0.9, 0.0]
    joints[:, H36M.index("RHip")] = [-0.1, 0.9, 0.0]
    joints[:, H36M.index("LAnkle")] = ankle
    joints[:, H36M.index("RAnkle")] = [-0.1, FOOT[0], 0.0]
    return joints


def test_a_foot_rolling_onto_its_toes_keeps_them_still():
    reach = np.hypot(*FOOT)
    tilt = np.linspace(0.0, 0.6, 30)  # the heel rising: the foot turns about its toes
    start = np.arctan2(FOOT[0], FOOT[1])
    toes = np.array([0.1, 0.0, 0.3])
    ankle = toes - reach * np.stack(
        [np.zeros_like(tilt), -np.sin(start + tilt), np.cos(start + tilt)], axis=1
    )
    flat = np.repeat(ankle[:1], 10, axis=0)
    points = _foot_points(figure(np.concatenate([flat, ankle])), H36M, "left", FPS)
    seen = points[:, 1]
    assert np.abs(seen[:, [0, 2]] - toes[[0, 2]]).max() < 0.005  # still across the floor
    assert np.abs(seen[:, 1] - seen[0, 1]).max() < 1e-9  # on the floor
    assert np.ptp(points[:, 0, 2]) > 0.05  # while the ankle rolls forward over them


def test_a_foot_coming_down_has_its_toes_in_the_air():
    ankle = np.stack([np.full(20, 0.1), np.linspace(0.2, FOOT[0], 20), np.linspace(0, 0.3, 20)], 1)
    ankle = np.concatenate([ankle, np.repeat(ankle[-1:], 10, axis=0)])
    points = _foot_points(figure(ankle), H36M, "left", FPS)
    landing = slice(3, 17)
    assert np.allclose(points[landing, 1, 1], ankle[landing, 1])  # at the ankle's height
    assert np.all(points[-5:, 1, 1] < ankle[-5:, 1] - 0.5 * FOOT[0])  # flat: on the floor
