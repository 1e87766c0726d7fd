"""The noise model of a one-camera capture, for the grounding tests: a clean take made
monocular the way an iPhone take (or a video mocap app's) fails, and what is measured
against the clean take. No grounding code is used here."""

from __future__ import annotations

import numpy as np

import motionconv
from motionconv.model.signals import runs
from motionconv.rig.ground import MONOCULAR_KEY
from motionconv.rig.roles import match_roles

from .support import feet, world_positions


def monocular(motion: motionconv.Motion, seed: int) -> motionconv.Motion:
    """``motion`` with only its root moved as a one-camera capture moves it: a float of
    10-35 cm, a bob of 3-6 cm at 0.2-0.7 Hz, a dip of 10-35 cm for 0.2-0.5 s every few
    seconds, 5 mm of jitter up and 6 mm across, and a wander of 1-2.5 cm."""
    rng = np.random.default_rng(seed)
    frames = motion.frame_count
    t = np.arange(frames) / motion.fps
    up = rng.uniform(0.10, 0.35) + rng.uniform(0.03, 0.06) * np.sin(
        2 * np.pi * rng.uniform(0.2, 0.7) * t + rng.uniform(0, 2 * np.pi)
    )
    for _ in range(max(1, int(t[-1] // 4))):
        middle, width = rng.uniform(0.5, max(0.6, t[-1] - 0.5)), rng.uniform(0.2, 0.5)
        up -= rng.uniform(0.10, 0.35) * np.sqrt(np.clip(1 - np.abs(t - middle) / (width / 2), 0, 1))
    up += rng.normal(0, 0.005, frames)
    phase = rng.uniform(0, 2 * np.pi, 2)
    across = rng.normal(0, 0.006, (frames, 2)) + rng.uniform(0.01, 0.025) * np.sin(
        2 * np.pi * 0.15 * t[:, None] + phase
    )
    moved = motion.translations.copy()
    moved[:, 0] += np.stack([across[:, 0], up, across[:, 1]], axis=-1)
    return motion.replace(translations=moved, meta={**motion.meta, MONOCULAR_KEY: True})


def resting_level(motion: motionconv.Motion) -> float:
    """Where a clean take's planted feet rest: its own floor, the median height of each
    foot's lowest point over the runs where its ankle is still (measured here)."""
    heights = [
        f["lowest"][a:b]
        for side, f in feet(motion).items()
        for a, b in planted_ankle_runs(motion, side)
    ]
    return float(np.median(np.concatenate(heights)))


def planted_ankle_runs(motion: motionconv.Motion, side: str) -> list[tuple[int, int]]:
    """Runs of at least 0.2 s where the clean take's ankle is still (under 0.1 m/s)."""
    ankle = world_positions(motion)[:, match_roles(motion.skeleton).roles[f"{side}Foot"]]
    speed = np.linalg.norm(np.diff(ankle, axis=0), axis=-1) * motion.fps
    still = np.concatenate([[False], speed < 0.1])
    return [(a, b) for a, b in runs(still) if b - a >= 0.2 * motion.fps]


def studio(motion: motionconv.Motion) -> motionconv.Motion:
    """``motion`` as a clean take (the synthetic walk is exact, not a phone's guess)."""
    return motion.replace(meta={k: v for k, v in motion.meta.items() if k != MONOCULAR_KEY})


def root_height_errors(clean: motionconv.Motion, grounded: motionconv.Motion) -> tuple[float, float]:
    """How far (m) the grounded root's height is from the clean take's, its floor at
    y = 0: the 95th percentile over the clean take's still-ankle runs, and overall."""
    truth = clean.translations[:, 0, 1] - resting_level(clean)
    error = np.abs(grounded.translations[:, 0, 1] - truth)
    at_contacts = np.zeros(clean.frame_count, dtype=bool)
    for side in ("left", "right"):
        for a, b in planted_ankle_runs(clean, side):
            at_contacts[a:b] = True
    return float(np.percentile(error[at_contacts], 95)), float(np.percentile(error, 95))
