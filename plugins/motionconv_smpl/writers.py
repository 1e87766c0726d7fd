"""Any humanoid motion out as research data: HumanML3D's joint positions (``joints``) or
AMASS's SMPL-H parameters (``smpl``).

Both retarget the motion onto the family's neutral skeleton first (``motionconv.retarget``,
bone directions alone: no planted-foot IK, which would turn the legs away from the
source's), so an iPhone take or a Mixamo clip goes straight into a research pipeline.

- ``joints``: (F, 22, 3) float32 positions of SMPL's first 22 joints, metres, Y up, at
  ``fps`` (HumanML3D's 20 by default), the floor (the take's lowest joint) at y = 0, the
  first frame's pelvis at x = z = 0 and facing +Z (HumanML3D's own normalisation).
- ``smpl``: an AMASS ``.npz``: ``poses`` (F, 156) axis-angles (the rest frames on the world
  axes make the local rotations SMPL's own), ``trans`` (the pelvis less its rest joint),
  ``betas`` (zeros: the neutral body), ``gender`` "neutral", ``mocap_framerate``,
  ``surface_model_type`` "smplh". Z up, as AMASS is: the turn is applied to the root alone.
"""

from __future__ import annotations

import numpy as np

import motionconv
from motionconv.plugin_api import Motion, ops
from motionconv.plugin_api import rotations as rot

from .skeletons import BODY22, BODY_COUNT, SMPL, SMPLH

# Y up to AMASS's Z up: a quarter turn about +X ((x, y, z) -> (x, -z, y))
Y_TO_Z = rot.axis_angle_to_quat(np.array([1.0, 0.0, 0.0]), np.array(np.pi / 2))


def _on(motion: Motion, skeleton, fps: float | None) -> Motion:
    """``motion`` retargeted onto ``skeleton``, at ``fps`` (None: its own rate)."""
    out = motionconv.retarget(motion, skeleton, ik=False)
    if fps is not None and abs(fps - out.fps) > 1e-9:
        out = ops.resample(out, fps)
    return out


def prepare_joints(motion: Motion, *, fps: float) -> Motion:
    """The motion ``write_joints`` writes: on SMPL's 22-joint body, at ``fps``."""
    return _on(motion, BODY22.skeleton(), fps)


def prepare_smpl(motion: Motion, *, fps: float | None) -> Motion:
    """The motion ``write_smpl`` writes: on SMPL-H's skeleton, at ``fps`` (or its own)."""
    return _on(motion, SMPLH.skeleton(), fps)


def write_joints(motion: Motion, out, *, fps: float) -> None:
    """Write ``motion`` (``prepare_joints``'s) to ``out.path`` as HumanML3D-style joint
    positions (see above)."""
    moved = motion
    positions = ops.forward_kinematics(moved)[0][:, :BODY_COUNT]  # the model's metres
    positions = _normalised(positions)
    with open(out.path, "wb") as fh:  # a handle: np.save would add .npy to the name
        np.save(fh, positions.astype(np.float32), allow_pickle=False)


def _normalised(positions: np.ndarray) -> np.ndarray:
    """HumanML3D's normalisation: floor at y = 0, first pelvis at x = z = 0, facing +Z
    (the first frame's forward, square to its hips and shoulders)."""
    names = SMPL.names
    out = positions.copy()
    out[..., 1] -= out[..., 1].min()
    out[..., [0, 2]] -= out[0, 0, [0, 2]]
    first = out[0]
    across = sum(
        first[names.index(f"R_{j}")] - first[names.index(f"L_{j}")] for j in ("Hip", "Shoulder")
    )
    forward = np.cross([0.0, 1.0, 0.0], across)
    angle = np.arctan2(forward[0], forward[2])  # from +Z toward +X
    turn = rot.axis_angle_to_quat(np.array([0.0, 1.0, 0.0]), np.array(-angle))
    return rot.quat_apply(turn, out)


def write_smpl(motion: Motion, out, *, fps: float | None) -> None:
    """Write ``motion`` (``prepare_smpl``'s) to ``out.path`` as an AMASS SMPL-H ``.npz``
    (see above)."""
    moved = motion
    local = rot.normalize(moved.rotations.copy())
    local[:, 0] = rot.quat_multiply(np.broadcast_to(Y_TO_Z, local[:, 0].shape), local[:, 0])
    pelvis = moved.translations[:, 0]  # the model's metres
    trans = rot.quat_apply(Y_TO_Z, pelvis) - SMPLH.offsets[0]
    with open(out.path, "wb") as fh:  # a handle: np.savez would add .npz to the name
        np.savez(
            fh,
            poses=rotation_vectors(local).reshape(len(local), -1),
            trans=trans,
            betas=np.zeros(16),
            gender=np.array("neutral"),
            mocap_framerate=np.array(float(moved.fps)),
            surface_model_type=np.array("smplh"),
        )


def rotation_vectors(q: np.ndarray) -> np.ndarray:
    """(..., 3) axis-angles of unit quaternions (..., 4), angles within [0, pi]."""
    q = np.where(q[..., 3:] < 0, -q, q)
    sin_half = np.linalg.norm(q[..., :3], axis=-1)
    angle = 2 * np.arctan2(sin_half, q[..., 3])
    scale = np.where(sin_half > 1e-12, angle / np.maximum(sin_half, 1e-12), 2.0)
    return q[..., :3] * scale[..., None]
