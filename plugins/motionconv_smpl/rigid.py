"""The nearest rigid figure to a take's joints: a generated or estimated take's bones change
length from frame to frame, and a rig's cannot. Solving rotations straight onto such joints
puts every length error on the child (a wrist carries its arm's, an ankle its leg's);
projecting the joints first onto the skeleton's lengths (each bone, and the span between
siblings that keeps a pelvis or a chest one shape) shares each error between both ends,
so each joint lands nearer where the file has it.

Position-based constraint projection (Jacobi: every constraint at once, each joint moved by
the mean of its corrections), vectorised over frames and constraints; the loop runs over a
fixed number of rounds.
"""

from __future__ import annotations

import numpy as np

ROUNDS = 12  # projections: lengths then agree within a few mm (the solve makes them exact)
OVER = 1.8  # each round steps this far past the mean correction: as near in a third the rounds


def constraints(
    parents: np.ndarray, offsets: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pairs of joints (C,), (C,) whose distance the skeleton fixes, and that distance:
    every bone, and every two children of one joint (their rest offsets' difference)."""
    first, second, length = [], [], []
    for j in range(1, len(parents)):
        first.append(int(parents[j]))
        second.append(j)
        length.append(float(np.linalg.norm(offsets[j])))
    for p in range(len(parents)):
        kids = np.flatnonzero(parents == p)
        for a in range(len(kids)):
            for b in range(a + 1, len(kids)):
                first.append(int(kids[a]))
                second.append(int(kids[b]))
                length.append(float(np.linalg.norm(offsets[kids[a]] - offsets[kids[b]])))
    return np.array(first), np.array(second), np.array(length)


def nearest_rigid(positions: np.ndarray, parents: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(F, J, 3) ``positions`` moved as little as the constraints let them so that every
    bone has its rest length and every joint's children keep their rest shape."""
    first, second, length = constraints(np.asarray(parents), offsets)
    if not len(first):
        return positions.copy()
    joints = positions.shape[1]
    # (J, C): how each constraint's correction moves each joint, over the joint's count
    spread = np.zeros((joints, len(first)))
    spread[first, np.arange(len(first))] = 0.5
    spread[second, np.arange(len(first))] = -0.5
    spread /= np.maximum(np.abs(spread).sum(axis=1, keepdims=True) * 2.0, 1.0)
    # (C, J): each constraint's span as a product, second joint less first
    span = np.zeros((len(first), joints))
    span[np.arange(len(first)), second] = 1.0
    span[np.arange(len(first)), first] = -1.0
    spread *= OVER
    frames = len(positions)
    x = np.ascontiguousarray(np.swapaxes(positions, 0, 1)).reshape(joints, -1)  # (J, F*3)
    want = length[:, None, None]
    for _ in range(ROUNDS):  # two matrix products a round, over all frames at once
        d = (span @ x).reshape(len(first), frames, 3)
        size = np.sqrt(np.einsum("cfi,cfi->cf", d, d))[..., None]
        x += spread @ (d * (1.0 - want / np.maximum(size, 1e-12))).reshape(len(first), -1)
    return np.swapaxes(x.reshape(joints, frames, 3), 0, 1).copy()
