"""Arrays of joint positions (HumanML3D's ``new_joints``, KIT-ML's, MDM's ``results.npy``)
to a Motion whose rotations are solved from the positions.

- HumanML3D: (F, 22, 3) metres, Y up, 20 fps, SMPL's first 22 joints; also (1, F, 22, 3)
  and (F, 66), as MoMask, T2M-GPT and MotionGPT save them. KIT-ML: 21 joints, 12.5 fps.
- HumanML3D's feature vectors (``new_joint_vecs``, 263 wide; KIT-ML's 251), recovered to
  positions as HumanML3D's ``recover_from_ric`` does (``features``).
- MDM's ``results.npy``: a pickled dict, ``motion`` (N, 22, 3, F), ``text``, ``lengths``;
  one sample is read (``sample``), trimmed to its length.

The skeleton is the take's own: each bone's length is the middle of its 10th and 90th
percentiles over the frames, and a joint with several children (the pelvis, the chest)
keeps the shape its children make in the take (a rigid fit of every frame's onto the
family's neutral rest). Rest frames lie on the world axes, turned as SMPL's neutral body
stands. The rotations are the ARKit path's solver's (``solve_pose``): every joint lands on
its position where the take is rigid. A generated or estimated take is not: its joints are
first moved to the nearest rigid figure (``rigid``), and each bone's spread over the take
is reported when it passes SPREAD.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from motionconv.plugin_api import (
    HUMANOID_KEY,
    MONOCULAR_KEY,
    Motion,
    ReadError,
    Skeleton,
    solve_pose,
    warn,
)
from motionconv.plugin_api import rotations as rot

from . import sources, video_take
from .features import WIDTHS, joints_from_features
from .isolation import damage_is_a_read_error, read_in_child
from .layout import Layout
from .rigid import nearest_rigid
from .skeletons import BODY, BODY_OFFSETS, BODY_PARENTS, PELVIS_REST, ROLES, sided_roles
from .video_layouts import BLAZEPOSE, H36M, KINECT, VIDEO_LAYOUTS

SPREAD = 0.01  # m: a bone whose length varies more than this over the take is reported
LISTED = 6  # the most changing bones named in that report; the rest are counted
FARTHEST = 1e6  # a joint this far from the origin (in any unit) is damage, not motion
HUMANML3D_FPS = 20.0
KIT_FPS = 12.5

KIT_NAMES = (
    "root", "BP", "BT", "BLN", "BUN",
    "LS", "LE", "LW", "RS", "RE", "RW",
    "LH", "LK", "LA", "LMrot", "LF",
    "RH", "RK", "RA", "RMrot", "RF",
)  # fmt: skip
KIT_PARENTS = (-1, 0, 1, 2, 3, 3, 5, 6, 3, 8, 9, 0, 11, 12, 13, 14, 0, 16, 17, 18, 19)
KIT_DIRECTIONS = (
    (0, 0, 0), (0, 1, 0), (0, 1, 0), (0, 1, 0), (0, 1, 0),
    (1, 0, 0), (0, -1, 0), (0, -1, 0), (-1, 0, 0), (0, -1, 0), (0, -1, 0),
    (1, 0, 0), (0, -1, 0), (0, -1, 0), (0, 0, 1), (0, 0, 1),
    (-1, 0, 0), (0, -1, 0), (0, -1, 0), (0, 0, 1), (0, 0, 1),
)  # fmt: skip
KIT_ROLES = {
    "hips": "root",
    "spine": "BP",
    "chest": "BLN",
    "neck": "BLN",
    "head": "BUN",
    **sided_roles(
        {
            "UpperArm": "S",
            "LowerArm": "E",
            "Hand": "W",
            "UpperLeg": "H",
            "LowerLeg": "K",
            "Foot": "A",
            "Toes": "F",
        },
        "{s}{part}",
    ),
}


HUMANML3D = Layout(
    "HumanML3D",
    BODY,
    BODY_PARENTS,
    np.array([PELVIS_REST, *BODY_OFFSETS[1:]]),
    {k: v for k, v in ROLES.items() if v in BODY},
    HUMANML3D_FPS,
)
KIT = Layout(
    "KIT-ML", KIT_NAMES, KIT_PARENTS, 0.1 * np.array(KIT_DIRECTIONS, float), KIT_ROLES, KIT_FPS
)
LAYOUTS = {22: HUMANML3D, 21: KIT, **VIDEO_LAYOUTS}
BY_NAME = {
    "humanml3d": HUMANML3D,
    "kit": KIT,
    "h36m": H36M,
    "blazepose": BLAZEPOSE,
    "kinect": KINECT,
}
# keys under which an .npz of a video lifter's output holds its (F, J, 3) joints
ARRAY_KEYS = (
    "pose_3d",
    "positions_3d",
    "keypoints_3d",
    "keypoints3d",
    "joints_3d",
    "joints3d",
    "pred_3d",
    "kpts3d",
    "poses_3d",
    "joints",
    "positions",
    "data",
)
FREEMOCAP_WHOLE = 543  # FreeMoCap's body, hands and face: the body's 33 come first


@dataclass(frozen=True)
class Take:
    """Joint positions (F, J, 3, metres) in a layout, with what the file said of them."""

    layout: Layout
    positions: np.ndarray
    fps: float | None
    text: str = ""
    times: np.ndarray | None = None  # (F,) s, where the file gives them (Kinect)


def read_joints(file: Path, **options: Any) -> Motion:
    """Read ``file`` in a child process (``isolation``). The options arrive validated,
    with their defaults, from the plugin's option table (``path`` is ``path_mode`` here)."""
    options["path_mode"] = options.pop("path", "auto")
    return read_in_child("motionconv_smpl.joints:read_joints_here", Path(file), options)


def read_joints_here(
    path: Path,
    *,
    fps: float | None = None,
    sample: int = 0,
    units: str = "auto",
    layout: str = "auto",
    up: str = "auto",
    path_mode: str = "auto",
) -> Motion:
    """The read itself, in this process: what the child runs."""
    path = Path(path)
    with damage_is_a_read_error(path, "joint positions"):
        source = sources.load_source(path)
        data = source.data
        take = take_of(data, path, sample, layout)
        if take.layout.video:
            return _video_motion(take, source, path, fps, units, up, path_mode)
        positions = take.positions * _metres(take.positions, units, path)
        motion = to_motion(Take(take.layout, positions, take.fps, take.text), path, fps)
        if isinstance(data, dict):  # MDM: what else the file holds, for motionconv info
            listed = [f"{k}: {n} frames, {t!r}" for k, (t, n) in enumerate(samples(data))]
            motion.meta["mdm:sample"] = sample
            motion.meta["mdm:samples"] = "; ".join(listed)
        return motion


def _video_motion(take: Take, source, path: Path, fps, units: str, up: str, path_mode: str):
    """A video estimator's take: its landmarks made ready (``video_take``), solved, and
    marked as a one-camera capture (grounded as one, its roles named)."""
    ready = video_take.prepare(
        take.positions,
        take.layout,
        path,
        times=source.times,
        fps=fps,
        units=units,
        up=up,
        keep_path=path_mode == "off",
    )
    motion = to_motion(Take(take.layout, ready.positions, fps or ready.fps), path, fps)
    motion.meta[MONOCULAR_KEY] = True
    motion.meta[HUMANOID_KEY] = dict(take.layout.roles)
    if ready.assumed:
        motion.meta["joints:assumed"] = "; ".join(ready.assumed)
    if source.read_from is not None:
        motion.meta["joints:file"] = str(source.read_from)
    return motion


def take_of(data: Any, path: Path, sample: int = 0, layout: str = "auto") -> Take:
    """The take a loaded file holds: an array of joints, an .npz holding one, or MDM's
    dict of samples."""
    if isinstance(data, dict) and "motion" not in data:
        data = _array_in(data, path)
    if isinstance(data, dict):
        return _mdm_sample(data, path, sample)
    if not isinstance(data, np.ndarray):
        raise ReadError(path, f"holds a {type(data).__name__}, not an array of joint positions")
    return Take(*_layout_of(data, path, layout), None)


def _array_in(data: dict, path: Path) -> np.ndarray:
    """The joints array of an .npz (DigiGait's ``pose_3d``, or its one (F, J, 3) array)."""
    for key in ARRAY_KEYS:
        if key in data and isinstance(data[key], np.ndarray):
            return data[key]
    arrays = [v for v in data.values() if isinstance(v, np.ndarray) and v.ndim == 3]
    if len(arrays) == 1:
        return arrays[0]
    keys = ", ".join(map(str, list(data)[:12]))
    raise ReadError(path, f"holds no array of joint positions (keys: {keys})")


def _layout_of(data: np.ndarray, path: Path, name: str = "auto") -> tuple[Layout, np.ndarray]:
    shape = data.shape
    if data.ndim == 3 and shape[-1] == 4 and shape[1] in VIDEO_LAYOUTS:
        data = data[..., :3]  # MediaPipe's x, y, z and visibility
    if data.ndim == 3 and shape[1] == FREEMOCAP_WHOLE:
        data = data[:, :33]
    if data.ndim == 2 and shape[-1] in (51, 99):
        data = data.reshape(len(data), -1, 3)
    if data.ndim in (3, 4) and shape[0] == 1 and (data.ndim == 4 or shape[-1] != 3):
        data = data[0]  # one sample, as MoMask and T2M-GPT save them: (1, F, ...)
    if data.ndim == 2 and shape[-1] in (66, 63):
        data = data.reshape(len(data), -1, 3)
    if data.ndim == 2 and shape[-1] in WIDTHS:  # HumanML3D's new_joint_vecs
        if not np.isfinite(data).all():
            bad = int(np.argmax(~np.isfinite(data).all(axis=1)))
            raise ReadError(path, "a feature is not a finite number", frame=bad)
        data = joints_from_features(np.asarray(data, dtype=np.float64))
    widths = {layout.file_width: layout for layout in LAYOUTS.values()}
    if data.ndim != 3 or data.shape[-1] != 3 or data.shape[1] not in widths:
        raise ReadError(
            path,
            f"holds an array of shape {shape}: expected joint positions (F, 22, 3) "
            "(HumanML3D), (1, F, 22, 3), (F, 66), KIT-ML's (F, 21, 3), Human3.6M's "
            "(F, 17, 3), BlazePose's (F, 33, 3) or Kinect's (F, 25, 3)",
        )
    layout = widths[data.shape[1]] if name == "auto" else BY_NAME[name]
    if layout.file_width != data.shape[1]:
        raise ReadError(
            path, f"holds {data.shape[1]} joints a frame: {layout.name} has {layout.file_width}"
        )
    positions = np.asarray(data, dtype=np.float64)
    finite = np.isfinite(positions)
    if layout.video:  # a landmark the estimator lost is NaN: repaired, and said
        finite |= np.isnan(positions)
    bad = ~(finite & ~(np.abs(positions) >= FARTHEST)).all(axis=(1, 2))
    if bad.any():
        raise ReadError(
            path,
            f"a joint position is not a finite number within {FARTHEST:g} of the origin",
            frame=int(np.argmax(bad)),
        )
    if len(positions) < 1:
        raise ReadError(path, "holds no frames")
    return layout, positions


def _mdm_sample(data: dict, path: Path, sample: int) -> Take:
    if "motion" not in data:
        keys = ", ".join(map(str, list(data)[:12]))
        raise ReadError(path, f"holds a dict without 'motion' (MDM's results.npy); keys: {keys}")
    motion = np.asarray(data["motion"])
    if motion.ndim != 4 or motion.shape[2] != 3:
        raise ReadError(
            path, f"has shape {motion.shape}, expected (N, 22, 3, F) (MDM)", field="motion"
        )
    count = motion.shape[0]
    if not 0 <= sample < count:
        raise ReadError(path, f"has no sample {sample}: it holds {count} (0 to {count - 1})")
    frames = motion.shape[3]
    lengths = np.asarray(data.get("lengths", [frames] * count)).reshape(-1)
    length = int(lengths[sample]) if sample < len(lengths) else frames
    if not 0 < length <= frames:
        raise ReadError(path, f"sample {sample}'s length {length} is not 1 to {frames}")
    joints = np.moveaxis(motion[sample], -1, 0)[:length]
    layout, positions = _layout_of(joints, path)
    texts = list(np.asarray(data.get("text", []), dtype=object).reshape(-1))
    text = str(texts[sample]) if sample < len(texts) else ""
    return Take(layout, positions, HUMANML3D_FPS, text)


def samples(data: dict) -> list[tuple[str, int]]:
    """MDM's samples: each one's prompt and length (for ``motionconv info``)."""
    motion = np.asarray(data.get("motion"))
    count = motion.shape[0] if motion.ndim == 4 else 0
    texts = list(np.asarray(data.get("text", []), dtype=object).reshape(-1))
    lengths = np.asarray(data.get("lengths", [motion.shape[-1]] * count)).reshape(-1)
    return [(str(texts[k]) if k < len(texts) else "", int(lengths[k])) for k in range(count)]


def _metres(positions: np.ndarray, units: str, path: Path) -> float:
    if units != "auto":
        return {"m": 1.0, "cm": 0.01, "mm": 0.001}[units]
    extent = float(np.median(np.ptp(positions[..., 1], axis=1)))
    if extent > 100:
        warn(f"the figure stands {extent:.0f} units tall: read as millimetres", path)
        return 0.001
    if extent > 10:
        warn(f"the figure stands {extent:.0f} units tall: read as centimetres", path)
        return 0.01
    return 1.0


def to_motion(take: Take, path: Path, fps: float | None) -> Motion:
    """Rotations solved from the take's positions, on the take's own skeleton."""
    layout, positions = take.layout, take.positions
    rate = fps or take.fps
    if rate is None:
        rate = layout.fps
        warn(f"the file gives no frame rate: {layout.name}'s {rate:g} fps assumed", path)
    parents = np.array(layout.parents)
    offsets = rest_offsets(layout, positions)
    short = np.flatnonzero(np.linalg.norm(offsets[1:], axis=1) < 1e-6)
    if len(short):
        name = layout.names[short[0] + 1]
        raise ReadError(path, f"the bone to {name} has no length over most of the take")
    skeleton = Skeleton(
        names=layout.names,
        parents=parents,
        rest_translations=offsets,
        rest_rotations=np.tile([0.0, 0.0, 0.0, 1.0], (len(layout.names), 1)),
    )
    _report_spread(layout, positions, path)
    positions_in = positions
    # the nearest rigid figure first: each length error shared by both ends of its bone
    positions = nearest_rigid(positions, parents, offsets)
    root_children = np.flatnonzero(parents == 0)
    root_q = fit_rotations(offsets[root_children], positions[:, root_children] - positions[:, :1])
    with np.errstate(invalid="ignore", divide="ignore"):
        try:
            local, solved = solve_pose(
                skeleton,
                positions,
                np.arange(len(layout.names)),
                root_q,
                bones_as_recorded=layout.video,
            )
        except np.linalg.LinAlgError:
            local = np.full((len(positions), len(layout.names), 4), np.nan)
            solved = np.full(positions.shape, np.nan)
    bad = ~np.isfinite(local).all(axis=(1, 2))
    if bad.any():  # a bone of no length, or joints piled on one point: no rotation says it
        raise ReadError(
            path,
            "the joints do not make a skeleton here (a bone of no length?)",
            frame=int(np.argmax(bad)),
        )
    translations = np.broadcast_to(offsets, positions.shape).copy()
    translations[:, 0] = positions[:, 0]
    # where a take is not rigid the solved joints stray from the file's: the figure is
    # moved, frame by frame, to where they agree with it best (least squares), which for a
    # rigid take is where it stands already
    translations[:, 0] += (positions_in - solved).mean(axis=1)
    meta: dict[str, Any] = {"units": "m"}
    if layout is KIT:  # HumanML3D's joints are SMPL's, whose names need no table
        meta[HUMANOID_KEY] = dict(layout.roles)
    meta["joints:layout"] = layout.name
    if take.text:
        meta["joints:text"] = take.text
    return Motion(
        skeleton=skeleton, fps=float(rate), rotations=local, translations=translations, meta=meta
    )


def fit_rotations(rest: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """(F, 4) the rotations taking offsets ``rest`` (C, 3) best onto ``seen`` (F, C, 3)
    (Kabsch, every frame at once)."""
    return rot.matrix_to_quat(fit_matrices(rest, seen))


def fit_matrices(rest: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """(..., 3, 3) the rotation matrices taking offsets ``rest`` (..., C, 3) best onto
    ``seen`` (..., C, 3), broadcast over the leading axes (Kabsch: R = V diag(1, 1, d) Uᵀ
    for H = Σ restᵀ seen = U S Vᵀ, d keeping it a rotation)."""
    h = np.swapaxes(rest, -1, -2) @ seen
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(u @ vt))
    vt[..., 2, :] *= np.where(d == 0, 1.0, d)[..., None]
    return np.swapaxes(vt, -1, -2) @ np.swapaxes(u, -1, -2)


def rest_offsets(layout: Layout, positions: np.ndarray) -> np.ndarray:
    """(J, 3) the take's own rest offsets: each bone's length (above) along the neutral
    direction; a joint's several children as the shape they make in the take, turned onto
    the neutral one (joints with as many children solved together)."""
    parents = np.array(layout.parents)
    neutral = layout.neutral
    offsets = neutral.copy()
    bones = positions - positions[:, np.maximum(parents, 0)]
    seen = np.linalg.norm(bones, axis=-1)
    # the middle of the lengths' 10th and 90th percentiles: robust to a few wild frames, and
    # central to the range a generated bone sweeps (a median sits where it lingers)
    lengths = np.percentile(seen, (10, 90), axis=0).mean(axis=0)
    norms = np.maximum(np.linalg.norm(neutral[1:], axis=1), 1e-12)
    offsets[1:] = neutral[1:] / norms[:, None] * lengths[1:, None]
    for kids in _sibling_groups(parents):  # (G, C): G joints with C children each
        shape = offsets[kids]
        seen = np.swapaxes(bones[:, kids], 0, 1)  # (G, F, C, 3)
        for _ in range(2):  # fit each frame onto the shape, then the shape to the frames
            back = seen @ fit_matrices(shape[:, None], seen)  # rows: Rᵀ applied
            mean = np.median(back, axis=1)
            shape = mean @ np.swapaxes(fit_matrices(mean, offsets[kids]), -1, -2)
        offsets[kids] = shape
    return offsets


def _sibling_groups(parents: np.ndarray) -> list[np.ndarray]:
    """The children of every joint that has several, as (G, C) index arrays, one per
    number of children C."""
    by_count: dict[int, list[np.ndarray]] = {}
    for p in range(len(parents)):
        children = np.flatnonzero(parents == p)
        if len(children) >= 2:
            by_count.setdefault(len(children), []).append(children)
    return [np.array(group) for group in by_count.values()]


def _report_spread(layout: Layout, positions: np.ndarray, path: Path) -> None:
    parents = np.array(layout.parents)
    bones = positions[:, 1:] - positions[:, parents[1:]]
    lengths = np.linalg.norm(bones, axis=-1)
    spread = np.percentile(lengths, 99, axis=0) - np.percentile(lengths, 1, axis=0)
    over = np.flatnonzero(spread > SPREAD)
    if not len(over):
        return
    worst = over[np.argsort(-spread[over])]
    listed = ", ".join(
        f"{layout.names[parents[j + 1]]}-{layout.names[j + 1]} {spread[j] * 100:.1f} cm"
        for j in worst[:LISTED]
    )
    if len(worst) > LISTED:
        listed += f", and {len(worst) - LISTED} more of up to {spread[worst[LISTED]] * 100:.1f} cm"
    warn(
        f"{len(over)} bone(s) change length over the take (a generated or estimated take is "
        f"not rigid; each bone takes one length): {listed}",
        path,
    )
