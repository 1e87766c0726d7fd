"""One Euro filter (Casiez, Roussel and Vogel, CHI 2012) on rotations and root position.

A low-pass filter whose cutoff rises with speed: still poses lose their jitter, fast
moves keep their timing. ``min_cutoff`` (Hz) sets the smoothing at rest (lower: smoother),
``beta`` how quickly the cutoff opens with speed (higher: less lag), ``d_cutoff`` (Hz)
filters the speed estimate. The filter is recursive, so it steps through the frames
once, each step vectorised over every joint; it is opt-in (``--smooth``).
"""

from __future__ import annotations

import numpy as np

from motionconv.plugin_api import Motion
from motionconv.plugin_api import rotations as rot


def _alpha(cutoff: np.ndarray, rate: float) -> np.ndarray:
    tau = 1.0 / (2 * np.pi * cutoff)
    return 1.0 / (1.0 + tau * rate)


def one_euro(
    x: np.ndarray, rate: float, min_cutoff: float = 1.0, beta: float = 0.3, d_cutoff: float = 1.0
) -> np.ndarray:
    """Filter (F, N, D) samples along frames; groups of D values share one speed (norm)."""
    out = np.empty_like(x)
    if len(x) == 0:
        return out
    out[0] = x[0]
    dx_hat = np.zeros(x.shape[1:])
    a_d = _alpha(np.asarray(d_cutoff), rate)
    for i in range(1, len(x)):
        dx = (x[i] - out[i - 1]) * rate
        dx_hat = dx_hat + a_d * (dx - dx_hat)
        speed = np.linalg.norm(dx_hat, axis=-1, keepdims=True)
        a = _alpha(min_cutoff + beta * speed, rate)
        out[i] = out[i - 1] + a * (x[i] - out[i - 1])
    return out


SMOOTH_MIN_CUTOFF_HZ = 3.0  # the One Euro filter's cutoff at rest (the option's default)
SMOOTH_BETA = 10.0  # how fast the cutoff opens with speed (the option's default)


def smooth_motion(
    motion: Motion, min_cutoff: float = SMOOTH_MIN_CUTOFF_HZ, beta: float = SMOOTH_BETA
) -> Motion:
    """Smooth every joint's rotation and the roots' positions."""
    q = rot.make_quaternions_continuous(motion.rotations)
    q = rot.normalize(one_euro(q, motion.fps, min_cutoff, beta))
    tr = motion.translations.copy()
    roots = motion.skeleton.roots
    tr[:, roots] = one_euro(tr[:, roots], motion.fps, min_cutoff, beta)
    meta = dict(motion.meta)
    meta["arkit:smoothing"] = f"one-euro min_cutoff={min_cutoff:g} Hz beta={beta:g}"
    return motion.replace(rotations=q, translations=tr, meta=meta)
