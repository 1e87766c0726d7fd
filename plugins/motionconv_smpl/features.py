"""HumanML3D's feature vectors (``new_joint_vecs``: 263 wide for its 22 joints, 251 for
KIT-ML's 21) back to joint positions, as HumanML3D's ``recover_from_ric`` does.

A row holds, for one frame: the root's turn about +Y to the next frame (as half an angle,
the sine of a quaternion's y), its velocity across the floor in its own heading, its
height, then every other joint's position relative to the root, in the root's heading
(rotation-invariant coordinates). The rotations, velocities and foot contacts that
follow are not needed for positions. Headings and the root's path are integrated from
the first frame, which faces +Z at the origin.
"""

from __future__ import annotations

import numpy as np

WIDTHS = {263: 22, 251: 21}  # feature width -> joints


def joints_from_features(data: np.ndarray) -> np.ndarray:
    """(F, J, 3) joint positions from feature rows (F, 263 or 251)."""
    joints = WIDTHS[data.shape[-1]]
    frames = len(data)
    half = np.zeros(frames)
    half[1:] = np.cumsum(data[:-1, 0])  # the heading's half-angle at each frame
    # quaternion (cos h, 0, sin h, 0) turns by 2h about +Y; its inverse is applied below
    cos2, sin2 = np.cos(2 * half), np.sin(2 * half)
    step = np.zeros((frames, 2))
    step[1:] = data[:-1, 1:3]  # (x, z) velocity in the root's heading
    root = np.zeros((frames, 3))
    root[:, 0] = np.cumsum(cos2 * step[:, 0] - sin2 * step[:, 1])
    root[:, 2] = np.cumsum(sin2 * step[:, 0] + cos2 * step[:, 1])
    root[:, 1] = data[:, 3]
    local = data[:, 4 : 4 + (joints - 1) * 3].reshape(frames, joints - 1, 3)
    world = np.empty_like(local)
    world[..., 0] = cos2[:, None] * local[..., 0] - sin2[:, None] * local[..., 2] + root[:, None, 0]
    world[..., 1] = local[..., 1]
    world[..., 2] = sin2[:, None] * local[..., 0] + cos2[:, None] * local[..., 2] + root[:, None, 2]
    return np.concatenate([root[:, None], world], axis=1)
