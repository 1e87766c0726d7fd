"""The model's signal helpers on made-up arrays: runs of a mask, and the Gaussian filter
(a constant and a ramp come back as they are, noise comes back smaller, edges are held)."""

from __future__ import annotations

import numpy as np

from motionconv.model.signals import runs, smooth, smooth_runs


def test_runs_of_a_mask():
    mask = np.array([1, 1, 0, 0, 1, 0, 1, 1, 1], dtype=bool)
    assert runs(mask) == [(0, 2), (4, 5), (6, 9)]
    assert runs(np.zeros(4, dtype=bool)) == []
    assert runs(np.ones(3, dtype=bool)) == [(0, 3)]


def test_smoothing_keeps_constants_and_ramps_and_calms_noise():
    frames = np.arange(200, dtype=float)
    ramp = np.stack([frames * 0.01, np.full(200, 2.0)], axis=1)
    out = smooth(ramp, 3.0)
    assert out.shape == ramp.shape
    assert np.allclose(out[20:-20], ramp[20:-20], atol=1e-12)  # linear inside: unchanged
    assert np.allclose(out[:, 1], 2.0)
    noise = np.random.default_rng(0).normal(size=(2000, 3))
    assert smooth(noise, 4.0).std() < 0.3 * noise.std()
    assert np.array_equal(smooth(noise, 0.0), noise)  # no width: a copy


def test_short_gaps_close_and_short_runs_drop():
    from motionconv.model.signals import closed_runs

    mask = np.array([0, 1, 1, 0, 1, 1, 1, 0, 0, 0, 1, 0], dtype=bool)
    # the one-frame gap closes; the lone frame at the end is too short; the start's gap
    # and the three-frame gap stay
    assert closed_runs(mask, 2, 2).astype(int).tolist() == [0, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0]


def test_speed_and_wobble_of_a_path():
    from motionconv.model.signals import speed, wobble

    t = np.arange(100) / 50.0
    path = np.stack([1.5 * t, np.zeros_like(t), np.zeros_like(t)], axis=-1)  # 1.5 m/s
    assert np.allclose(speed(path, 50.0), 1.5)
    assert wobble(path, 3.0) < 1e-3  # a straight line does not stray from itself
    noisy = path + np.random.default_rng(1).normal(0, 0.01, path.shape)
    assert 0.005 < wobble(noisy, 3.0) < 0.03  # about the noise's size
    assert speed(path[:2], 50.0).tolist() == [0.0, 0.0] and wobble(path[:2], 3.0) == 0.0


def test_mirrored_ends_do_not_lean_on_one_noisy_end_sample():
    """Held ends weigh the first sample as half the window at the first frame, so one
    noisy sample moves the start; mirrored ends average the frames after it."""
    rng = np.random.default_rng(1)
    trials = rng.normal(scale=0.01, size=(500, 60))  # 500 still paths with 1 cm noise
    held = np.array([smooth(t, 4.0)[0] for t in trials])
    mirrored = np.array([smooth(t, 4.0, ends="mirror")[0] for t in trials])
    assert np.std(mirrored) < 0.7 * np.std(held)
    # and a ramp keeps its slope up to the mirrored end (held ends flatten it)
    ramp = np.arange(40, dtype=float)
    assert abs(np.diff(smooth(ramp, 3.0, ends="mirror"))[0]) < abs(np.diff(ramp))[0]
    assert np.allclose(smooth(ramp, 3.0, ends="mirror")[15:-15], ramp[15:-15])


def test_a_wide_filter_through_the_fft_is_the_tap_loop():
    rng = np.random.default_rng(2)
    values = rng.normal(size=(500, 2))
    wide = smooth(values, 40.0)  # 120 taps either side: through the FFT
    radius = 120
    taps = np.exp(-0.5 * (np.arange(-radius, radius + 1) / 40.0) ** 2)
    taps /= taps.sum()
    padded = np.concatenate(
        [np.repeat(values[:1], radius, 0), values, np.repeat(values[-1:], radius, 0)]
    )
    by_taps = sum(w * padded[k : k + len(values)] for k, w in enumerate(taps))
    assert np.abs(wide - by_taps).max() < 1e-12


def test_each_run_is_smoothed_on_its_own():
    rng = np.random.default_rng(3)
    values = rng.normal(size=200)
    mask = np.zeros(200, dtype=bool)
    mask[10:60] = mask[62:63] = mask[65:140] = True
    out = smooth_runs(values, mask, 3.0)
    for a, b in ((10, 60), (62, 63), (65, 140)):
        assert np.allclose(out[a:b], smooth(values[a:b], 3.0), atol=1e-12)
    assert np.array_equal(out[~mask], values[~mask])
