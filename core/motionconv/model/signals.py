"""Signal helpers for any per-frame array: a Gaussian filter along the frames, and the runs
of a mask. Vectorised over frames; loops run over filter taps."""

from __future__ import annotations

import numpy as np


def smooth(values: np.ndarray, sigma_frames: float, ends: str = "hold") -> np.ndarray:
    """A Gaussian filter along the first axis. ``ends``: "hold" (the first and last values
    carried on past the ends) or "mirror" (the values reflected about the ends, so that
    one noisy end sample does not weigh as much as half the window there)."""
    if sigma_frames <= 0 or len(values) < 2:
        return values.copy()
    radius = max(1, int(np.ceil(3 * sigma_frames)))
    taps = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma_frames) ** 2)
    taps /= taps.sum()
    if ends == "mirror" and len(values) > radius:
        before, after = values[radius:0:-1], values[-2 : -radius - 2 : -1]
    else:
        before, after = np.repeat(values[:1], radius, 0), np.repeat(values[-1:], radius, 0)
    padded = np.concatenate([before, values, after])
    if radius > FFT_RADIUS:  # a wide filter: one product of spectra, not a pass per tap
        return _fft_filter(padded.astype(np.float64), taps)[: len(values)]
    out = np.zeros_like(values, dtype=np.float64)
    for k, w in enumerate(taps):
        out += w * padded[k : k + len(values)]
    return out


# taps either side past which a filter is applied through the FFT (a 3-second Gaussian at
# 60 fps has 540 either side: as many passes over the take as taps, the other way)
FFT_RADIUS = 32


def _fft_filter(padded: np.ndarray, taps: np.ndarray) -> np.ndarray:
    """``padded`` (N, ...) filtered along its first axis by ``taps`` (odd length T), as
    the tap loop would: out[i] = sum_k taps[k] * padded[i + k], for i < N - T + 1."""
    n = len(padded) + len(taps) - 1
    size = 1 << (n - 1).bit_length()
    shape = (len(taps),) + (1,) * (padded.ndim - 1)
    kernel = np.fft.rfft(taps[::-1].reshape(shape), size, axis=0)
    full = np.fft.irfft(np.fft.rfft(padded, size, axis=0) * kernel, size, axis=0)
    return full[len(taps) - 1 : len(padded)]


def smooth_runs(values: np.ndarray, mask: np.ndarray, sigma_frames: float) -> np.ndarray:
    """(F,) ``values`` smoothed (``smooth``, ends held) within each run of ``mask`` on its
    own, as if each run were a take of its own; values outside the runs are kept. One pass
    over all the runs, each padded with its own end values so none reaches into the next."""
    found = runs(mask)
    if not found or sigma_frames <= 0:
        return values.astype(np.float64).copy()
    radius = max(1, int(np.ceil(3 * sigma_frames)))
    starts = np.array([a for a, _ in found])
    stops = np.array([b for _, b in found])
    lengths = stops - starts
    # for each run: radius copies of its first frame, its frames, radius of its last
    pieces = [np.full(radius, a) for a in starts]
    index = np.concatenate(
        [
            np.concatenate([pad, np.arange(a, b), np.full(radius, b - 1)])
            for pad, a, b in zip(pieces, starts, stops, strict=True)
        ]
    )
    filtered = smooth(values[index], sigma_frames)
    offsets = np.cumsum(np.r_[0, lengths[:-1] + 2 * radius]) + radius
    inside = np.concatenate([np.arange(o, o + n) for o, n in zip(offsets, lengths, strict=True)])
    out = values.astype(np.float64).copy()
    out[np.concatenate([np.arange(a, b) for a, b in found])] = filtered[inside]
    return out


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of each run of True."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def closed_runs(mask: np.ndarray, shortest_gap: float, shortest_run: float) -> np.ndarray:
    """``mask`` with gaps shorter than ``shortest_gap`` frames (inside it, not at its ends)
    closed, then runs shorter than ``shortest_run`` frames dropped."""
    out = mask.copy()
    for start, stop in runs(~out):
        if 0 < start and stop < len(out) and stop - start < shortest_gap:
            out[start:stop] = True
    for start, stop in runs(out):
        if stop - start < shortest_run:
            out[start:stop] = False
    return out


def speed(path: np.ndarray, fps: float) -> np.ndarray:
    """(F,) how fast a path (F, D) moves, by central differences (the ends take their
    neighbours' speed); zeros for fewer than three frames."""
    out = np.zeros(len(path))
    if len(path) > 2:
        out[1:-1] = np.linalg.norm(path[2:] - path[:-2], axis=-1) * fps / 2
        out[0], out[-1] = out[1], out[-2]
    return out


def wobble(path: np.ndarray, sigma_frames: float) -> float:
    """How far (the median distance) a path (F, D) strays from itself smoothed over
    ``sigma_frames``: its noise; 0 for fewer than three frames."""
    if len(path) < 3:
        return 0.0
    return float(np.median(np.linalg.norm(path - smooth(path, sigma_frames), axis=-1)))


def rolling_median(values: np.ndarray, width: int) -> np.ndarray:
    """(F,) the median of ``values`` over ``width`` frames centred on each (edges held):
    the middle of each window's odd count, found by partition (no mean of two, no sort)."""
    windows = _windows(values, width)
    half = windows.shape[-1] // 2
    return np.partition(np.ascontiguousarray(windows), half, axis=-1)[..., half]


def rolling_max(values: np.ndarray, width: int) -> np.ndarray:
    """(F,) the largest of ``values`` over ``width`` frames centred on each."""
    return _windows(values, width).max(axis=-1)


def _windows(values: np.ndarray, width: int) -> np.ndarray:
    """(F, W) the W (``width``, made odd, at most the take's length) frames centred on
    each, the first and last values held past the ends."""
    width = max(1, min(int(width) | 1, (len(values) - 1) | 1))
    half = width // 2
    padded = np.concatenate([np.repeat(values[:1], half), values, np.repeat(values[-1:], half)])
    return np.lib.stride_tricks.sliding_window_view(padded, width)


def smoothstep(u: np.ndarray) -> np.ndarray:
    """0 at 0 rising to 1 at 1 with no slope at either end (``u`` clipped to [0, 1])."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3 - 2 * u)


def edge_weights(mask: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    """(F,) weights, 1 where ``mask`` holds and falling (``smoothstep``) to 0 over ``width``
    frames either side of it, and (F,) the nearest frame where it holds (-1 where the mask
    never does)."""
    frames = len(mask)
    where = np.flatnonzero(mask)
    if not len(where):
        return np.zeros(frames), np.full(frames, -1)
    index = np.arange(frames)
    i = np.searchsorted(where, index)
    ahead = where[np.minimum(i, len(where) - 1)]
    behind = where[np.maximum(i - 1, 0)]
    gap_ahead = np.where(i < len(where), ahead - index, np.inf)
    gap_behind = np.where(i > 0, index - behind, np.inf)
    nearest = np.where(gap_ahead <= gap_behind, ahead, behind)
    gap = np.minimum(gap_ahead, gap_behind)
    return smoothstep(1.0 - gap / max(1.0, width)), nearest


def inside_weights(mask: np.ndarray, width: float, least: float = 1e-3) -> np.ndarray:
    """(F,) weights, 0 where ``mask`` does not hold and, over each of its runs, rising
    (``smoothstep``) from ``least`` to 1 over ``width`` frames in from each end (a run's
    end at the take's own start or end is no edge): what is said over a run enters and
    leaves without a jump."""
    frames = len(mask)
    index = np.arange(frames)
    outside = np.concatenate([[-np.inf], np.flatnonzero(~mask), [np.inf]])
    i = np.searchsorted(outside, index)
    gap = np.minimum(outside[i] - index, index - outside[i - 1])
    return np.where(mask, np.maximum(smoothstep(gap / max(1.0, width)), least), 0.0)


def edge_ease(values: np.ndarray, mask: np.ndarray, width: float) -> np.ndarray:
    """(F, D) ``values`` where ``mask`` holds and, outside it, the nearest such frame's
    value eased to nothing over ``width`` frames (``edge_weights``): a correction made
    over runs that starts and ends without a jump."""
    weight, nearest = edge_weights(mask, width)
    out = np.where(mask[:, None], values, values[np.maximum(nearest, 0)] * weight[:, None])
    return np.where((nearest >= 0)[:, None], out, 0.0)
