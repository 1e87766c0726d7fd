"""The root's path across the floor for a one-camera take: one smooth path over the whole
take that holds every planted foot on its spot, stays near the take's own path, and has no
step where the set of planted feet changes.

Averaging the planted feet's offsets frame by frame steps whenever one foot lifts and the
other lands (12-25 cm in a frame on real phone takes); the legs then bend 20-30 degrees to
reach feet held at the old spot. Instead the correction ``c`` (F, 2) of the root's path
``r`` is solved once, by least squares over all frames (Kovar et al.'s footskate cleanup
adjusts the root smoothly the same way; the legs' IK takes only what is left):

    Σ_k Σ_t w_k(t) |c(t) - m_k(t)|²    each planted foot k held: m_k is the move that holds it
  + A Σ_t |Δ²(r + c)(t)|²              the root's acceleration: no step, no jitter
  + N Σ_t |c(t)|²                      and near the take's own path

``w_k`` is 1 over a foot's hold and eases in and out over EASE seconds at its edges, so a
foot that lands or lifts changes the solve gradually. The weights are set by two time
constants: with a foot planted the path follows the feet within about HELD seconds
(A = (HELD fps)^4, against the planted weight of 1), with none it is smoothed over about
FREE seconds (N = A / (FREE fps)^4), which keeps a jump's flight on its line. The system
is banded (five diagonals), one solve for both floor axes: linear in the take's length.
Second differences across a cut in the take (a leap that does not come back) are left out.
"""

from __future__ import annotations

import numpy as np

from ..model.signals import inside_weights

HELD = 0.06  # s: with a foot planted, the root follows what holds it within about this
FREE = 0.07  # s: with no foot planted, the root's path is smoothed over about this
EASE = 0.04  # s: a planted foot's weight in the solve grows over this from each end of its hold
# a stance's spot may shift from where it was read, at this cost per frame of it against
# holding the foot (as much: the feet chained one to the next move the root a little, a
# foot's own roll or slide cannot walk it away)
SPOT = 1.0
CUT_SPEED = 15.0  # m/s: the root going faster than this for a frame is a cut in the take


def hold_weights(spans: np.ndarray, fps: float) -> np.ndarray:
    """(K, F) each foot's weight in the solve from its held frames ``spans`` (K, F)."""
    return np.stack([inside_weights(span, EASE * fps) for span in spans])


def cuts(root: np.ndarray, fps: float) -> np.ndarray:
    """(F,) the frames either side of a cut in the take: the root (F, 2) leaping across
    the floor faster than CUT_SPEED in one frame (CMU's reference pose on its first frame)."""
    leap = np.linalg.norm(np.diff(root, axis=0), axis=-1) * fps > CUT_SPEED
    out = np.zeros(len(root), dtype=bool)
    out[:-1] |= leap
    out[1:] |= leap
    return out


def root_correction(
    root: np.ndarray, moves: np.ndarray, weights: np.ndarray, fps: float
) -> tuple[np.ndarray, np.ndarray]:
    """(F, 2) what to add to the root's path ``root`` (F, 2, across the floor) so that it
    holds the feet, and (K, F, 2) how far each foot's spot moved from where it was read
    (zero where it is free): ``moves`` (K, F, 2) how far the root would have to go to hold
    foot k at frame t on the spot it was read at, ``weights`` (K, F) how much that counts
    (0 where the foot is free). Each run of a foot's weights is one stance, held on one
    spot that may shift by what the solve finds (at SPOT's cost), so that the feet chain
    the root's slow drift out too. No smoothness is asked across a cut (``cuts``), and no
    foot is held on its frames."""
    frames = len(root)
    if frames < 3:
        return np.zeros((frames, 2)), np.zeros(moves.shape)
    from scipy import sparse  # only grounding a one-camera take needs it
    from scipy.sparse.linalg import spsolve

    accel = (HELD * fps) ** 4
    near = accel / (FREE * fps) ** 4
    cut = cuts(root, fps)
    weights = weights * ~cut
    keep = 1.0 - (cut[:-2] | cut[1:-1] | cut[2:])
    # the unknowns: c (F), then one spot shift per stance (S); rows of the least squares
    held = weights > 0
    starts = held & ~np.concatenate([np.zeros((len(held), 1), bool), held[:, :-1]], axis=1)
    stance = np.cumsum(starts.ravel()).reshape(held.shape) - 1  # (K, F) its stance's index
    count = int(starts.sum())
    foot, frame = np.nonzero(held)
    root_w = np.sqrt(weights[foot, frame])
    planted_rows = np.arange(len(frame))
    rows = [planted_rows, planted_rows]
    cols = [frame, frames + stance[foot, frame]]
    vals = [root_w, -root_w]
    rhs = [root_w[:, None] * moves[foot, frame]]
    second = np.arange(frames - 2)
    base = len(frame)
    scale = np.sqrt(accel * keep)
    for shift, tap in enumerate((1.0, -2.0, 1.0)):
        rows.append(base + second)
        cols.append(second + shift)
        vals.append(scale * tap)
    rhs.append(-scale[:, None] * (root[:-2] - 2 * root[1:-1] + root[2:]))
    base += frames - 2
    rows += [base + np.arange(frames), base + frames + np.arange(count)]
    cols += [np.arange(frames), frames + np.arange(count)]
    lengths = np.bincount(stance[held], weights=weights[held], minlength=count)
    vals += [np.full(frames, np.sqrt(near)), np.sqrt(SPOT * np.maximum(lengths, 1e-9))]
    rhs.append(np.zeros((frames + count, 2)))
    shape = (base + frames + count, frames + count)
    system = sparse.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=shape
    )
    normal = (system.T @ system).tocsc()
    # the normal matrix is symmetric: an ordering of A + Aᵀ keeps its factor sparse
    solved = spsolve(normal, system.T @ np.concatenate(rhs), permc_spec="MMD_AT_PLUS_A")
    solved = np.asarray(solved).reshape(-1, 2)
    shifts = np.zeros(moves.shape)
    shifts[foot, frame] = solved[frames + stance[foot, frame]]
    return solved[:frames], shifts
