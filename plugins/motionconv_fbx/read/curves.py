"""AnimationCurves evaluated at sample times, vectorised over the samples.

Key times are in ticks of 1/46,186,158,000 s. Each key's interpolation to the next comes
from its KeyAttrFlags entry (shared by KeyAttrRefCount keys): constant (0x2), linear
(0x4) or cubic (0x8), whose slopes (value per second) are the entry's first two
KeyAttrDataFloat numbers, the key's right slope and the next key's left slope.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..facts import CONSTANT, CUBIC


@dataclass
class Curve:
    times: np.ndarray  # (K,) seconds, increasing
    values: np.ndarray  # (K,)
    flags: np.ndarray  # (K,) interpolation flags of each key
    right_slope: np.ndarray  # (K,)
    next_left_slope: np.ndarray  # (K,)

    def at(self, t: np.ndarray) -> np.ndarray:
        """Values at times ``t``; before the first key its value, after the last its."""
        t = np.asarray(t, dtype=np.float64)
        k = len(self.times)
        if k == 1:
            return np.full(t.shape, self.values[0])
        i = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, k - 2)
        t0, t1 = self.times[i], self.times[i + 1]
        span = np.maximum(t1 - t0, 1e-12)
        s = np.clip((t - t0) / span, 0.0, 1.0)
        v0, v1 = self.values[i], self.values[i + 1]
        out = v0 + (v1 - v0) * s
        flags = self.flags[i]
        cubic = (flags & CUBIC) != 0
        if cubic.any():
            s2, s3 = s * s, s * s * s
            h00, h10 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s
            h01, h11 = -2 * s3 + 3 * s2, s3 - s2
            m0, m1 = self.right_slope[i] * span, self.next_left_slope[i] * span
            hermite = h00 * v0 + h10 * m0 + h01 * v1 + h11 * m1
            out = np.where(cubic, hermite, out)
        constant = (flags & CONSTANT) != 0
        out = np.where(constant & (s < 1.0), v0, out)
        out = np.where(t <= self.times[0], self.values[0], out)
        return np.where(t >= self.times[-1], self.values[-1], out)
