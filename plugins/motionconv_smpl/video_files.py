"""The files video pose estimators write, read to (F, J, 3) landmark arrays: MediaPipe's and
tfjs's JSON (``keypoints3D`` / ``worldLandmarks`` lists, one per frame, or bare nested
arrays), Kinect CSV (one row per frame, x/y/z per joint, a timestamp if present) and
FreeMoCap's output folder. Nothing here decides a layout or an axis: ``video_take`` does.

Frames an estimator lost the person in (empty lists, NaN, a Kinect joint not tracked) come
back as NaN, for ``video_take`` to repair and report.
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from motionconv.plugin_api import ReadError, warn

from .video_layouts import KINECT_JOINTS

# the keys that hold one frame's 3D landmarks (first found wins), and a take's frames
LANDMARK_KEYS = ("keypoints3D", "worldLandmarks", "poseWorldLandmarks", "world_landmarks")
FRAME_KEYS = ("frames", "poses", "results", "landmarks", "keypoints")
BARE_COUNTS = (25, 33)  # landmarks a frame in a bare JSON array of a video estimator's
LARGEST_JSON = 1 << 30  # bytes: a landmark file larger than this is not one
KINECT_TICK = 1e-7  # s: the Kinect SDK's timestamps count 100 ns
# FreeMoCap's output folder: its body landmarks, newest layout first
FREEMOCAP_FILES = (
    "output_data/mediapipe_body_3d_xyz.npy",
    "mediapipe_body_3d_xyz.npy",
    "output_data/mediapipe_skeleton_3d.npy",
    "output_data/raw_data/mediapipe_3dData_numFrames_numTrackedPoints_spatialXYZ.npy",
)


def freemocap_file(folder: Path) -> Path:
    """The body landmarks file in a FreeMoCap session or output folder."""
    for name in FREEMOCAP_FILES:
        if (folder / name).is_file():
            return folder / name
    raise ReadError(
        folder, "a folder without FreeMoCap's output_data/mediapipe_body_3d_xyz.npy in it"
    )


def is_landmark_json(head: bytes) -> bool:
    """A JSON file of landmarks: one of the landmark keys near its start, or bare nested
    arrays of numbers ([[[x, y, z], ...], ...])."""
    text = head.lstrip()
    if text[:1] not in (b"[", b"{"):
        return False
    if any(f'"{key}"'.encode() in head for key in LANDMARK_KEYS):
        return True
    squeezed = b"".join(text.split())
    if squeezed.startswith(b'[[{"'):  # frames of {"x": ..., "y": ..., "z": ...} points
        return b'"x"' in head and b'"z"' in head
    if not (squeezed.startswith(b"[[[") and squeezed[3:4] in b"-0123456789."):
        return False
    # bare [[[x, y, z], ...], ...]: a Kinect's 25 joints or BlazePose's 33 a frame (17
    # triplets are an ARKit recorder's motcap take)
    end = squeezed.find(b"]]", 2)
    return end > 0 and squeezed[2 : end + 1].count(b"[") in BARE_COUNTS


def _loads(data: bytes) -> Any:
    """JSON parsed by orjson (a core dependency: 5x the stdlib's speed on landmark
    files); the stdlib where orjson refuses, for the NaN that Python's json writes for a
    landmark MediaPipe lost (orjson reads no NaN), or where it is missing."""
    try:
        import orjson
    except ImportError:  # pragma: no cover - orjson is a dependency
        return json.loads(data)
    try:
        return orjson.loads(data)
    except orjson.JSONDecodeError:
        return json.loads(data)


def load_landmark_json(path: Path) -> np.ndarray:
    """(F, J, 3) landmarks from a MediaPipe or tfjs JSON file (NaN for lost frames)."""
    if path.stat().st_size > LARGEST_JSON:
        raise ReadError(path, f"is larger than {LARGEST_JSON >> 20} MB: not a landmark file")
    try:
        data = _loads(path.read_bytes())
    except (ValueError, RecursionError) as exc:  # orjson's JSONDecodeError is a ValueError
        raise ReadError(path, f"is not valid JSON: {exc}") from None
    frames = _frame_list(data)
    if frames is None or not frames:
        raise ReadError(
            path,
            "holds no landmark frames: expected a list of frames, each a list of [x, y, z] "
            f"or a pose with one of {', '.join(LANDMARK_KEYS)}",
        )
    people = 0
    points: list[Any] = []
    for frame in frames:
        frame, others = _one_pose(frame)
        people = max(people, others)
        points.append(frame)
    if people:
        warn(f"frames hold up to {people + 1} people: the first of each is read", path)
    width = max((len(p) for p in points), default=0)
    if not width:
        raise ReadError(path, "holds no landmarks in any frame (the person was never found)")
    whole = _as_array(points, width)
    if whole is not None:  # every frame [x, y, z, ...] numbers: one conversion, no loop
        return whole
    out = np.full((len(points), width, 3), np.nan)
    for k, frame in enumerate(points):
        if not frame:
            continue  # the person lost: repaired later
        if len(frame) != width:
            raise ReadError(path, f"has {len(frame)} landmarks, not {width}", frame=k)
        out[k] = [_xyz(p, path, k) for p in frame]
    return out


def _as_array(points: list, width: int) -> np.ndarray | None:
    """(F, J, 3) at once when every frame holds ``width`` lists of 3 or 4 numbers (tfjs's
    bare arrays, a list-of-lists dump); None otherwise (dicts, lost frames, damage), for
    the frame-by-frame read that names what is wrong where."""
    try:
        array = np.asarray(points, dtype=np.float64)
    except (ValueError, TypeError):
        return None
    if array.ndim != 3 or array.shape[1] != width or array.shape[2] not in (3, 4):
        return None
    return np.ascontiguousarray(array[..., :3])


def _frame_list(data: Any) -> list | None:
    if isinstance(data, dict):
        for key in (*LANDMARK_KEYS, *FRAME_KEYS):
            if key in data:
                return _frame_list(data[key]) if key in FRAME_KEYS else [data]
        return None
    return data if isinstance(data, list) else None


def _one_pose(frame: Any) -> tuple[list, int]:
    """One frame's landmarks (a list) and how many other people it holds."""
    others = 0
    if isinstance(frame, list) and frame and isinstance(frame[0], dict):
        poses = [f for f in frame if any(k in f for k in LANDMARK_KEYS)]
        if poses:
            frame, others = poses[0], len(poses) - 1
    if isinstance(frame, dict):
        for key in LANDMARK_KEYS:
            if key in frame:
                return list(frame[key] or []), others
        return [], others
    return (list(frame) if isinstance(frame, list) else []), others


def _xyz(point: Any, path: Path, frame: int) -> tuple[float, float, float]:
    try:
        if isinstance(point, dict):
            return float(point["x"]), float(point["y"]), float(point["z"])
        return float(point[0]), float(point[1]), float(point[2])
    except (KeyError, IndexError, TypeError, ValueError):
        raise ReadError(
            path, f"a landmark is not [x, y, z]: {str(point)[:60]}", frame=frame
        ) from None


# ---- Kinect CSV -------------------------------------------------------------------------------


def is_kinect_csv(head: bytes) -> bool:
    """A Kinect CSV: a header naming Kinect joints, or rows of 75 to 101 numbers."""
    first = head.split(b"\n", 1)[0].decode("latin1").strip().rstrip(",")
    if "spinebase" in first.lower().replace("_", "").replace(" ", ""):
        return True
    fields = first.split(",")
    if len(fields) not in (75, 76, 100, 101):
        return False
    try:
        [float(f) for f in fields]
    except ValueError:
        return False
    return True


def load_kinect_csv(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """(F, 25, 3) joint positions (NaN where a joint is not tracked) and the frames' times
    (s, from the first; None without a timestamp column)."""
    text = path.read_text(encoding="utf-8-sig", errors="replace")
    lines = [line.strip().rstrip(",") for line in text.splitlines()]
    lines = [line for line in lines if line]
    if not lines:
        raise ReadError(path, "holds no rows")
    header: list[str] | None = None
    try:
        [float(f) for f in lines[0].split(",")]
    except ValueError:
        header, lines = lines[0].split(","), lines[1:]
    if not lines:
        raise ReadError(path, "holds a header and no rows")
    counts = np.array([line.count(",") + 1 for line in lines])
    wrong = np.flatnonzero(counts != counts[0])
    if len(wrong):
        row = int(wrong[0])
        raise ReadError(
            path,
            f"has {counts[row]} columns where the first row has {counts[0]}",
            line=row + 1 + (header is not None),
        )
    try:
        table = np.loadtxt(io.StringIO("\n".join(lines)), delimiter=",", ndmin=2)
    except ValueError as exc:
        raise ReadError(path, f"a value is not a number: {exc}") from None
    xyz, stamp, state = _kinect_columns(header, table.shape[1], path)
    positions = table[:, xyz].reshape(len(table), 25, 3)
    if state is not None:
        lost = table[:, state] == 0
        positions[lost] = np.nan
    times = None
    if stamp is not None:
        times = (table[:, stamp] - table[0, stamp]) * KINECT_TICK
        if not np.all(np.diff(times) > 0):
            bad = int(np.argmax(np.diff(times) <= 0)) + 1
            raise ReadError(path, "its timestamps do not increase", frame=bad)
    return positions, times


def _kinect_columns(header: list[str] | None, width: int, path: Path):
    """The x/y/z columns (75,) in Kinect's joint order, the timestamp's and the tracking
    states' (25,), from the header or the row width."""
    if header is None:
        layouts = {101: (1, 4, 0), 100: (0, 4, None), 76: (1, 3, 0), 75: (0, 3, None)}
        if width not in layouts:
            raise ReadError(
                path,
                f"has {width} columns: expected a timestamp and 25 joints of x, y, z (and "
                "a tracking state)",
            )
        start, step, stamp = layouts[width]
        base = start + step * np.arange(25)
        xyz = (base[:, None] + np.arange(3)).ravel()
        return xyz, stamp, (base + 3 if step == 4 else None)
    keys = [h.strip().lower().replace("_", "").replace(" ", "").replace(".", "") for h in header]
    xyz, states = [], []
    for joint in KINECT_JOINTS:
        name = joint.lower()
        for axis in "xyz":
            found = [k for k, h in enumerate(keys) if h in (name + axis, axis + name)]
            if not found:
                raise ReadError(path, f"has no column for {joint}'s {axis.upper()}", line=1)
            xyz.append(found[0])
        tracked = [k for k, h in enumerate(keys) if h.startswith(name) and "stat" in h]
        states.append(tracked[0] if tracked else -1)
    stamp = next((k for k, h in enumerate(keys) if "time" in h), None)
    state = np.array(states) if min(states) >= 0 else None
    return np.array(xyz), stamp, state
