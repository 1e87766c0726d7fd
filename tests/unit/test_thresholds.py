"""The one set of still-foot thresholds (ground/feet/stillness.Thresholds): every margin
grows with the take's own jitter by the share it names, on synthetic arrays."""

from __future__ import annotations

import numpy as np

from motionconv.ground.feet import hold, stillness
from motionconv.ground.feet.stillness import STILL

NOISE = 0.01


def test_a_sole_is_down_within_its_margin_and_the_jitter_s_share():
    frames = 12
    margin = hold.LIFT + STILL.height_share * NOISE
    sole = np.full(frames, margin - 0.001)
    sole[6:] = margin + 0.001
    contact = np.zeros(frames, dtype=bool)
    contact[:3] = True
    found = hold.stances(sole, np.zeros(frames), contact, np.zeros(frames, bool), NOISE)
    assert found == [(0, 6)]


def test_a_leap_is_a_cut_past_its_length_and_the_jitter_s_share():
    limit = STILL.leap + STILL.leap_share * NOISE
    points = np.zeros((6, 3))
    points[3:, 0] = limit + 0.001
    assert stillness.leaps(points, NOISE).tolist() == [False, False, True, True, False, False]
    points[3:, 0] = limit - 0.001
    assert not stillness.leaps(points, NOISE).any()


def test_the_still_speed_grows_with_the_jitter():
    assert STILL.limit(NOISE) == STILL.speed + STILL.jitter_share * NOISE
    assert STILL.limit(0.0) == STILL.speed


def test_a_pop_of_two_frames_does_not_split_a_still_foot():
    """A phone's pop moves a planted foot 8 cm for two frames and back (a leap, were it
    not back so soon): the foot is still throughout (its pace is read with the pop taken
    out), while a foot that truly steps away is not, and a leap that stays is a cut."""
    frames, fps = 48, 24.0
    ankle = np.zeros((frames, 3))
    ankle[20:22, 0] = 0.08
    found = stillness.pace_of(ankle, ankle.copy(), fps, 0.002)
    assert found.still.all()
    stepping = np.zeros((frames, 3))
    stepping[20:, 0] = np.minimum(np.arange(28) * 0.05, 0.4)  # 1.2 m/s, then stands again
    moved = stillness.pace_of(stepping, stepping.copy(), fps, 0.002)
    assert not moved.still[22:26].any() and moved.still[:18].all() and moved.still[-10:].all()
    cut = np.zeros((frames, 3))
    cut[30:, 0] = 1.0
    assert stillness.pace_of(cut, cut.copy(), fps, 0.002).cut[29:31].all()
