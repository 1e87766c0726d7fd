"""AnimationCurves evaluated at sample times as the FBX SDK evaluates them, vectorised over
the samples.

Each key's interpolation to the next comes from its KeyAttrFlags entry (shared by
KeyAttrRefCount keys): constant (0x2), linear (0x4) or cubic (0x8). A cubic span is a
Bezier curve in (time, value): its inner control points stand a weight's share of the span
after the key and before the next one, along the key's right slope and the next key's left
slope (the entry's first two KeyAttrDataFloat numbers, value per second). The weights are
the entry's third number, two int16 (right, next left) in ten-thousandths, in force where
the weighted flags are set; otherwise a third, which makes the span the cubic Hermite.
Blender and three.js ignore the weights; we follow the SDK.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..facts import CONSTANT, CUBIC, DEFAULT_WEIGHT

_NEWTON_STEPS = 12
_BISECTION_STEPS = 50


@dataclass
class Curve:
    times: np.ndarray  # (K,) seconds, increasing
    values: np.ndarray  # (K,)
    flags: np.ndarray  # (K,) interpolation flags of each key
    right_slope: np.ndarray  # (K,)
    next_left_slope: np.ndarray  # (K,)
    right_weight: np.ndarray | None = None  # (K,) shares of the span; None: a third
    next_left_weight: np.ndarray | None = None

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
            out = np.where(cubic, self._cubic(i, s, span, v0, v1), out)
        constant = (flags & CONSTANT) != 0
        out = np.where(constant & (s < 1.0), v0, out)
        out = np.where(t <= self.times[0], self.values[0], out)
        return np.where(t >= self.times[-1], self.values[-1], out)

    def _cubic(self, i, s, span, v0, v1) -> np.ndarray:
        """The Bezier span's value at the share ``s`` of its time."""
        third = np.full(s.shape, DEFAULT_WEIGHT)
        a = third if self.right_weight is None else self.right_weight[i]
        b = third if self.next_left_weight is None else self.next_left_weight[i]
        y1 = v0 + a * span * self.right_slope[i]
        y2 = v1 - b * span * self.next_left_slope[i]
        u = bezier_parameter(s, a, 1.0 - b)
        w = 1.0 - u
        return w**3 * v0 + 3 * w * w * u * y1 + 3 * w * u * u * y2 + u**3 * v1


def bezier_parameter(s: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """The parameter u where the Bezier with x control points 0, x1, x2, 1 (each within
    [0, 1], so x(u) rises) reaches ``s``: u = s where x1 and x2 are a third and two thirds;
    Newton's steps elsewhere, bisection where they do not settle."""
    s, x1, x2 = np.broadcast_arrays(s, x1, x2)
    u = s.astype(np.float64, copy=True)
    bent = (np.abs(x1 - DEFAULT_WEIGHT) > 1e-12) | (np.abs(x2 - 2 * DEFAULT_WEIGHT) > 1e-12)
    if not bent.any():
        return u
    sb, a, b = s[bent], x1[bent], x2[bent]
    ub = sb.copy()
    for _ in range(_NEWTON_STEPS):
        w = 1.0 - ub
        x = 3 * w * w * ub * a + 3 * w * ub * ub * b + ub**3
        dx = 3 * w * w * a + 6 * w * ub * (b - a) + 3 * ub * ub * (1.0 - b)
        ub = np.clip(ub - (x - sb) / np.maximum(dx, 1e-9), 0.0, 1.0)
    w = 1.0 - ub
    loose = np.abs(3 * w * w * ub * a + 3 * w * ub * ub * b + ub**3 - sb) > 1e-12
    if loose.any():
        lo, hi = np.zeros(loose.sum()), np.ones(loose.sum())
        sl, al, bl = sb[loose], a[loose], b[loose]
        for _ in range(_BISECTION_STEPS):
            mid = 0.5 * (lo + hi)
            w = 1.0 - mid
            below = 3 * w * w * mid * al + 3 * w * mid * mid * bl + mid**3 < sl
            lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
        ub[loose] = 0.5 * (lo + hi)
    u[bent] = ub
    return u
