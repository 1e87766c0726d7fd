"""SMPL-family parameters out of the containers research code writes, into one layout.

- AMASS ``.npz``: ``poses`` (F, 72 / 156 / 165: SMPL, SMPL-H, SMPL-X) or the split keys
  ``root_orient``, ``pose_body``, ``pose_hand``, ``pose_jaw``, ``pose_eye``; ``trans``;
  ``betas``; ``gender``; ``mocap_framerate`` (SMPL-H) or ``mocap_frame_rate`` (SMPL-X);
  ``surface_model_type``. Z up.
- AIST++ ``.pkl``: ``smpl_poses`` (F, 72), ``smpl_trans`` and ``smpl_scaling`` (trans /
  scaling is in metres). Y up, 60 fps.
- Pose estimators: ``global_orient``, ``body_pose``, ``transl`` (or ``trans``), ``betas``,
  as axis-angles (F, 3 / 69 / 63) or rotation matrices (F, 1 / 23 / 21, 3, 3); WHAM's
  ``pose_world`` / ``trans_world`` per subject; GVHMR's ``smpl_params_global``. Y up.

Everything is checked as it is taken: a shape that fits no layout, a frame count that
differs between keys, or a value that is not finite is a ReadError naming the key.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from motionconv.plugin_api import ReadError, warn
from motionconv.plugin_api import rotations as rot

from .skeletons import BODY_COUNT, FAMILIES, SMPL, SMPLH, SMPLX, Family

AIST_FPS = 60.0
# the width of AMASS's ``poses`` for each family, and which one it is
POSE_WIDTHS = {72: SMPL, 156: SMPLH, 165: SMPLX, 66: SMPL}
ESTIMATOR_KEYS = ("global_orient", "body_pose")


@dataclass(frozen=True)
class Params:
    """One take's parameters: local rotations (F, J, 4) in the family's joint order, the
    root's ``trans`` (F, 3, metres), ``betas``, the frame rate (None: the file has none),
    the file's up axis, and what the file was (for the report)."""

    family: Family
    rotations: np.ndarray
    trans: np.ndarray
    betas: np.ndarray | None
    gender: str
    fps: float | None
    up: str
    layout: str

    @property
    def frame_count(self) -> int:
        return len(self.rotations)


def from_container(data: Any, path: Path, subject: int = 0) -> Params:
    """The parameters a loaded file holds (``containers.load_any``'s result)."""
    if not isinstance(data, dict):
        raise ReadError(path, f"holds a {type(data).__name__}, not the dict of SMPL parameters")
    if "smpl_params_global" in data and isinstance(data["smpl_params_global"], dict):
        return _estimator(data["smpl_params_global"], path, "GVHMR smpl_params_global")
    if "poses" in data or "root_orient" in data:
        return _amass(data, path)
    if "smpl_poses" in data:
        return _aist(data, path)
    if any(k in data for k in ESTIMATOR_KEYS):
        return _estimator(data, path, "pose estimator")
    frames = [v for v in data.values() if isinstance(v, dict) and "smpl" in v]
    if frames and len(frames) == len(data):  # 4D-Humans (PHALP): one dict per video frame
        return _phalp(frames, path, subject)
    subjects = [k for k, v in data.items() if isinstance(v, dict) and "pose_world" in v]
    if subjects:  # WHAM: one dict per tracked subject
        if not 0 <= subject < len(subjects):
            raise ReadError(path, f"no subject {subject}: the file has {len(subjects)}")
        return _wham(data[subjects[subject]], path)
    raise ReadError(
        path,
        "holds none of the keys of an SMPL parameter file (poses, root_orient, smpl_poses, "
        f"global_orient, pose_world); its keys: {', '.join(map(str, list(data)[:12]))}",
    )


def array(data: dict, key: str, path: Path, shape_tail: tuple[int, ...] | None = None):
    """``data[key]`` as a finite float64 array, checked."""
    try:
        value = np.asarray(data[key], dtype=np.float64)
    except (TypeError, ValueError):
        raise ReadError(path, "is not an array of numbers", field=key) from None
    if shape_tail is not None and value.shape[1:] != shape_tail:
        raise ReadError(path, f"has shape {value.shape}, expected (F, {shape_tail})", field=key)
    if not np.all(np.isfinite(value)):
        bad = int(np.argmax(~np.isfinite(value).reshape(len(value), -1).all(axis=1)))
        raise ReadError(path, "holds a value that is not a finite number", field=key, frame=bad)
    return value


def axis_angles(values: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions of axis-angle vectors (..., 3)."""
    angle = np.linalg.norm(values, axis=-1)
    axis = values / np.where(angle > 0, angle, 1.0)[..., None]
    axis = np.where((angle > 0)[..., None], axis, [1.0, 0.0, 0.0])
    return rot.axis_angle_to_quat(axis, angle)


def rotations_of(value: np.ndarray, joints: int, path: Path, key: str) -> np.ndarray:
    """(F, joints, 4) from axis-angles (F, 3 * joints) / (F, joints, 3) or rotation
    matrices (F, joints, 3, 3) / (F, 3, 3) for one joint."""
    frames = len(value)
    if value.shape[1:] in ((3 * joints,), (joints, 3)):
        return axis_angles(value.reshape(frames, joints, 3))
    if value.shape[1:] in ((joints, 3, 3),) or (joints == 1 and value.shape[1:] == (3, 3)):
        m = value.reshape(frames, joints, 3, 3)
        det = np.linalg.det(m)
        if np.any(np.abs(det - 1.0) > 1e-3):
            raise ReadError(path, "holds a matrix that is not a rotation", field=key)
        return rot.matrix_to_quat(m)
    raise ReadError(
        path,
        f"has shape {value.shape}: expected (F, {3 * joints}) axis-angles or "
        f"(F, {joints}, 3, 3) rotation matrices",
        field=key,
    )


def _same_frames(path: Path, **arrays: np.ndarray) -> int:
    counts = {k: len(v) for k, v in arrays.items()}
    if len(set(counts.values())) > 1:
        listed = ", ".join(f"{k} {n}" for k, n in counts.items())
        raise ReadError(path, f"the keys disagree on the frame count: {listed}")
    return next(iter(counts.values()))


def _text(value: Any) -> str:
    if isinstance(value, np.ndarray):
        value = value.item() if value.size == 1 else value.tolist()
    if isinstance(value, bytes):
        value = value.decode("latin1")
    return str(value)


def _rate(data: dict, keys: tuple[str, ...], path: Path) -> float | None:
    for key in keys:
        if key in data:
            fps = float(np.asarray(data[key], dtype=np.float64).reshape(-1)[0])
            if not np.isfinite(fps) or fps <= 0:
                raise ReadError(path, f"{fps} is not a frame rate", field=key)
            return fps
    return None


def _betas(data: dict, key: str, path: Path) -> np.ndarray | None:
    if key not in data:
        return None
    betas = np.asarray(data[key], dtype=np.float64)
    return betas.reshape(-1, betas.shape[-1])[0] if betas.ndim else None


def _amass(data: dict, path: Path) -> Params:
    if "poses" in data:
        poses = array(data, "poses", path)
        width = poses.shape[1] if poses.ndim == 2 else -1
        if width not in POSE_WIDTHS:
            raise ReadError(
                path,
                f"poses has shape {poses.shape}: expected (F, 72) SMPL, (F, 156) SMPL-H or "
                f"(F, 165) SMPL-X axis-angles",
                field="poses",
            )
        family = POSE_WIDTHS[width]
        model = _text(data.get("surface_model_type", "")).lower()
        if model in FAMILIES and FAMILIES[model].joint_count * 3 == width:
            family = FAMILIES[model]
        pose = np.zeros((len(poses), family.joint_count, 3))
        pose.reshape(len(poses), -1)[:, :width] = poses
    else:
        family, pose = _split_keys(data, path)
    trans = array(data, "trans", path, (3,)) if "trans" in data else np.zeros((len(pose), 3))
    _same_frames(path, poses=pose, trans=trans)
    layout = f"AMASS {family.name.upper().replace('SMPLH', 'SMPL-H').replace('SMPLX', 'SMPL-X')}"
    return Params(
        family,
        axis_angles(pose),
        trans,
        _betas(data, "betas", path),
        _text(data.get("gender", "neutral")),
        _rate(data, ("mocap_framerate", "mocap_frame_rate"), path),
        "Z",
        layout,
    )


SPLIT = (  # key, joints, the first joint it fills, in SMPL-X's order
    ("root_orient", 1, 0),
    ("pose_body", 21, 1),
    ("pose_jaw", 1, 22),
    ("pose_eye", 2, 23),
    ("pose_hand", 30, 25),
)


def _split_keys(data: dict, path: Path) -> tuple[Family, np.ndarray]:
    """AMASS SMPL-X's split keys (and SMPL-H's, which have no jaw or eyes) in one pose."""
    face = "pose_jaw" in data or "pose_eye" in data
    family = SMPLX if face else SMPLH
    root = array(data, "root_orient", path, (3,))
    pose = np.zeros((len(root), family.joint_count, 3))
    for key, joints, first in SPLIT:
        if key not in data:
            continue
        value = array(data, key, path)
        if value.shape[1:] != (3 * joints,):
            raise ReadError(path, f"has shape {value.shape}, expected (F, {3 * joints})", field=key)
        _same_frames(path, **{"root_orient": root, key: value})
        if not face and first >= BODY_COUNT:
            first = BODY_COUNT  # SMPL-H's hands follow the body directly
        pose[:, first : first + joints] = value.reshape(len(value), joints, 3)
    return family, pose


def _aist(data: dict, path: Path) -> Params:
    poses = array(data, "smpl_poses", path)
    rotations = rotations_of(poses, SMPL.joint_count, path, "smpl_poses")
    trans = array(data, "smpl_trans", path, (3,)) if "smpl_trans" in data else None
    if trans is None:
        trans = np.zeros((len(poses), 3))
    scaling = float(np.asarray(data.get("smpl_scaling", 1.0), dtype=np.float64).reshape(-1)[0])
    if not np.isfinite(scaling) or scaling <= 0:
        raise ReadError(path, f"{scaling} is not a scale", field="smpl_scaling")
    _same_frames(path, smpl_poses=poses, smpl_trans=trans)
    return Params(SMPL, rotations, trans / scaling, None, "neutral", AIST_FPS, "Y", "AIST++")


def _estimator(data: dict, path: Path, layout: str) -> Params:
    orient = array(data, "global_orient", path)
    body = array(data, "body_pose", path)
    frames = _same_frames(path, global_orient=orient, body_pose=body)
    root = rotations_of(orient, 1, path, "global_orient")
    # SMPL's 23 body joints, or SMPL-H's and SMPL-X's 21 (the hands then rest)
    joints = 23 if body.reshape(frames, -1).shape[1] in (69, 207) else 21
    family = SMPL
    rotations = np.tile(rot.identity_quaternions(), (frames, family.joint_count, 1))
    rotations[:, :1] = root
    rotations[:, 1 : 1 + joints] = rotations_of(body, joints, path, "body_pose")
    key = "transl" if "transl" in data else "trans" if "trans" in data else None
    trans = array(data, key, path, (3,)) if key else np.zeros((frames, 3))
    _same_frames(path, global_orient=orient, **{key or "trans": trans})
    rate = _rate(data, ("fps", "frame_rate", "mocap_framerate"), path)
    return Params(
        family, rotations, trans, _betas(data, "betas", path), "neutral", rate, "Y", layout
    )


# the camera's axes (x right, y down, z ahead) to ours (y up, z toward the viewer)
CAMERA_TO_Y_UP = np.array([1.0, -1.0, -1.0])


def _phalp(frames: list[dict], path: Path, subject: int) -> Params:
    """4D-Humans' per-frame dicts: each frame's ``smpl`` list (one dict of rotation
    matrices per person), ``tracked_ids`` naming them, ``camera`` their translations.
    The ``subject``-th track (in order of first appearance) is read; frames it is missing
    from hold its last pose. Rotations and translations are in the camera's view: turned
    a half turn about X so that up is +Y."""
    order: list = []
    for frame in frames:
        for tid in _ids(frame):
            if tid not in order:
                order.append(tid)
    if not 0 <= subject < len(order):
        raise ReadError(path, f"no subject {subject}: the file tracks {len(order)}")
    track = order[subject]
    poses, trans, betas, missing = [], [], None, 0
    for k, frame in enumerate(frames):
        ids = _ids(frame)
        if track not in ids:
            if not poses:
                continue
            poses.append(poses[-1])
            trans.append(trans[-1])
            missing += 1
            continue
        at = ids.index(track)
        person = frame["smpl"][at]
        if not isinstance(person, dict):
            raise ReadError(path, "a person's smpl entry is not a dict", frame=k)
        orient = array(person, "global_orient", path).reshape(1, 3, 3)
        body = array(person, "body_pose", path).reshape(23, 3, 3)
        poses.append(np.concatenate([orient, body]))
        camera = np.asarray(frame.get("camera", [[0.0, 0.0, 0.0]] * len(ids)), dtype=float)
        trans.append(camera.reshape(len(ids), 3)[at] if camera.size >= 3 * len(ids) else [0, 0, 0])
        if betas is None and "betas" in person:
            betas = np.asarray(person["betas"], dtype=np.float64).reshape(-1)
    if not poses:
        raise ReadError(path, f"subject {subject} is in no frame")
    if missing:
        warn(f"subject {subject} is not tracked in {missing} frame(s): the last pose held", path)
    matrices = np.array(poses)
    flip = np.diag(CAMERA_TO_Y_UP)
    matrices[:, 0] = flip @ matrices[:, 0]
    rotations = rotations_of(matrices, SMPL.joint_count, path, "smpl")
    moved = np.asarray(trans, dtype=np.float64) * CAMERA_TO_Y_UP
    return Params(SMPL, rotations, moved, betas, "neutral", None, "Y", "4D-Humans (PHALP)")


def _ids(frame: dict) -> list:
    ids = frame.get("tracked_ids", frame.get("tid", []))
    return [int(i) for i in np.asarray(ids).reshape(-1)] if len(ids) else []


def _wham(subject: dict, path: Path) -> Params:
    poses = array(subject, "pose_world", path)
    rotations = rotations_of(poses, SMPL.joint_count, path, "pose_world")
    trans = array(subject, "trans_world", path, (3,))
    _same_frames(path, pose_world=poses, trans_world=trans)
    rate = _rate(subject, ("fps",), path)
    betas = _betas(subject, "betas", path)
    return Params(SMPL, rotations, trans, betas, "neutral", rate, "Y", "WHAM")
