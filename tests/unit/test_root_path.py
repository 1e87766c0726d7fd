"""The one root solve of a one-camera take (ground/root_path.py), on synthetic arrays:
no step where the planted feet change, a planted foot held, a flight kept on its line."""

from __future__ import annotations

import numpy as np

from motionconv.ground import root_path
from motionconv.model.signals import inside_weights

FPS = 24.0


def _spans(frames: int, *runs: tuple[int, int]) -> np.ndarray:
    out = np.zeros(frames, dtype=bool)
    for a, b in runs:
        out[a:b] = True
    return out


def test_a_change_of_planted_feet_brings_no_step():
    """The left foot holds the root 12 cm to one side, the right foot, landing at frame 48
    as the left lifts, 12 cm to the other, and the root jitters under both: averaging the
    feet frame by frame steps 24 cm at 48; the solve has no step, there or anywhere."""
    rng = np.random.default_rng(7)
    frames, k = 96, 48
    jitter = np.convolve(rng.normal(0, 0.01, frames), np.ones(3) / 3, "same")
    spans = np.stack([_spans(frames, (0, k)), _spans(frames, (k, frames))])
    moves = np.zeros((2, frames, 2))
    moves[0, :, 0], moves[1, :, 0] = 0.12 - jitter, -0.12 - jitter
    root = np.stack([jitter, np.zeros(frames)], -1)
    c, _ = root_path.root_correction(
        root, moves * spans[..., None], root_path.hold_weights(spans, FPS), FPS
    )
    steps = np.linalg.norm(np.diff(root + c, axis=0), axis=-1)
    # the 24 cm the feet disagree by is spread over several frames (the legs take the
    # rest), not jumped in one: never more than a sixth of it a frame
    assert steps.max() < 0.04, steps.max()
    assert (steps > 0.005).sum() >= 5
    assert np.abs(steps[: k - 8]).max() < 0.01 and np.abs(steps[k + 8 :]).max() < 0.01


def test_the_root_takes_a_planted_foot_s_jitter_and_the_leg_little():
    """One foot planted over the whole take while the root jitters (5 mm, correlated over
    three frames) and pops (6 cm for two frames): the correction takes most of it out, so
    that what is left for the leg to reach is a small fraction, and the root is smooth."""
    rng = np.random.default_rng(3)
    frames = 240
    jitter = np.stack(
        [np.convolve(rng.normal(0, 0.005, frames), np.ones(3) / 3, "same") for _ in range(2)], -1
    )
    jitter[100:102, 0] += 0.06
    spans = np.ones((1, frames), dtype=bool)
    moves = (-jitter)[None]  # what holds the foot where it stands
    c, shifts = root_path.root_correction(jitter, moves, root_path.hold_weights(spans, FPS), FPS)
    left = moves[0] + shifts[0] - c  # what the leg must still reach
    assert np.abs(left).max() < 0.4 * np.abs(jitter).max()
    accel = np.linalg.norm(np.diff(jitter + c, 2, axis=0), axis=-1) * FPS**2
    raw = np.linalg.norm(np.diff(jitter, 2, axis=0), axis=-1) * FPS**2
    assert np.percentile(accel, 99) < 0.4 * np.percentile(raw, 99)


def test_a_jump_s_flight_keeps_its_line():
    """A figure leaps forward: it pushes off over 0.25 s with its feet planted, flies 0.5 s
    at 2 m/s, lands and slows over 0.25 s. The flight stays on its straight line (the
    horizontal part of its parabola) within a few millimetres, and nothing needs moving."""
    frames = 96
    t = np.arange(frames) / FPS
    speed = 2.0 * np.clip((t - 0.75) / 0.25, 0, 1) * np.clip((2.0 - t) / 0.25, 0, 1)
    root = np.stack([np.cumsum(speed) / FPS, np.zeros(frames)], -1)
    spans = np.stack([_spans(frames, (0, 24), (36, frames))] * 2)
    moves = np.zeros((2, frames, 2))  # the feet agree with the root where they stand
    c, _ = root_path.root_correction(root, moves, root_path.hold_weights(spans, FPS), FPS)
    path = (root + c)[24:37]
    line = np.polyfit(np.arange(len(path)), path[:, 0], 1)
    assert np.abs(np.polyval(line, np.arange(len(path))) - path[:, 0]).max() < 0.005
    assert np.abs(c).max() < 0.02


def test_a_cut_is_not_smoothed_over():
    """A take that jumps 3 m between two frames (a cut) keeps the jump: the root's
    smoothness is not asked across it."""
    frames = 48
    root = np.zeros((frames, 2))
    root[24:, 0] = 3.0
    spans = np.zeros((1, frames), dtype=bool)
    c, _ = root_path.root_correction(root, np.zeros((1, frames, 2)), spans.astype(float), FPS)
    assert np.abs(c).max() < 1e-6


def test_weights_ease_in_from_each_edge_of_a_run_but_not_at_the_take_s_ends():
    mask = _spans(20, (0, 6), (10, 20))
    w = inside_weights(mask, 3.0)
    assert w[0] == 1.0 and w[-1] == 1.0  # the take's own ends are no edges
    assert 0 < w[10] < w[11] < w[12] == 1.0  # rising in from the run's start
    assert w[5] < w[4] < w[3] == 1.0 and not w[6:10].any()
