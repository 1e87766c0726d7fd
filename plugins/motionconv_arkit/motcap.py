"""Takes of the "Blender Motion Capture" iPhone app (Jardin Labs): the ``motcap`` file.

The app stores, per sample, 17 triplets: the model-space positions of 15 ARKit joints,
the anchor's world position and the anchor's rotation as an Euler triplet
``[pitch, yaw, roll]`` of the *conjugate* quaternion (its recorder builds the quaternion
with the off-diagonal differences reversed). Version 1.3 is a JSON array ``[N][17][3]``
of floats (metres, radians) with one sample per 1/24 s; version 1.4 is
``{"moto": [N][17][3], "frame": [N][1][1]}`` of integers (positions x 100000, angles
x 100) keeping every ARKit update, with ``frame = floor(elapsed * 24)``. No timestamps.

Rotations are solved from the positions (``motionconv.solve``); the result is a Capture
of kind "solved" that goes through the same conversion as our own captures.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from motionconv.plugin_api import ReadError, solve_rotations, warn
from motionconv.plugin_api import rotations as rot

from .capture import Capture
from .json_stream import loads as _loads
from .skeleton import builtin

RATE = 24.0  # the recorder's frame rate (its 1/24 s clock)
TRIPLETS = 17
LANDMARK_COUNTS = (25, 33)  # a Kinect's joints, BlazePose's landmarks: the joints format's
JOINTS = (3, 4, 8, 9, 18, 19, 20, 21, 22, 47, 51, 63, 64, 65, 66)  # ARKit indices, triplets 0-14
ANCHOR_POSITION, ANCHOR_ANGLES = 15, 16
POSITION_SCALE_14, ANGLE_SCALE_14 = 1e-5, 1e-2  # version 1.4's integers to metres, radians
MAX_JUMP = int(RATE * 3600)  # frame indices further apart than an hour are damaged
SNAP_WINDOW = 9  # samples around each one whose median heading it is compared with
SNAP_DEGREES = 15.0  # farther than this from that median (and back): a glitch, a gap

_V13 = re.compile(rb"\A\s*\[\s*\[\s*\[\s*-?[\d.]")
_V14 = re.compile(rb'\A\s*\{\s*"(moto|frame)"\s*:\s*\[\s*\[\s*\[\s*-?\d')


_BACKWARDS = (
    "frame index {index} is less than the one before ({before}); frame indices must not go back"
)
_JUMP = (
    "frame index jumps from {before} to {index} (over an hour without a sample): a damaged index?"
)


def sniff(head: bytes) -> bool:
    """A motcap take by its layout: version 1.4's object whose first key is "moto" or
    "frame", or an array of samples of 17 number triplets (version 1.3; a video
    estimator's 25 or 33 landmarks a frame are not one; any other count is a damaged
    sample, which the reader names)."""
    if _V14.match(head):
        return True
    return bool(_V13.match(head)) and first_sample_size(head) not in LANDMARK_COUNTS


def first_sample_size(head: bytes) -> int | None:
    """How many triplets the first sample of ``[[[x, y, z], ...], ...]`` holds (None when
    the head ends before it does)."""
    squeezed = b"".join(head.split())
    end = squeezed.find(b"]]", 2)
    if end < 0:
        return None
    return squeezed[2 : end + 1].count(b"[")


def joint_label(index: int) -> str:
    """What triplet ``index`` of a sample holds, for messages."""
    if index < len(JOINTS):
        return builtin().names[JOINTS[index]]
    return "anchor position" if index == ANCHOR_POSITION else "anchor rotation"


def read_motcap(path: Path) -> Capture:
    """Parse a motcap take and solve its rotations into a Capture."""
    data = _parse(path)
    if isinstance(data, list):
        version, samples, frame_index = "1.3", data, None
    elif isinstance(data, dict) and "moto" in data:
        version, samples = "1.4", data["moto"]
        if "frame" not in data:
            raise ReadError(path, "a version 1.4 take needs 'frame' beside 'moto'", field="frame")
        frame_index = data["frame"]
    else:
        raise ReadError(
            path,
            "not a motcap take: expected a JSON array of samples or an "
            "object with 'moto' and 'frame'",
        )
    values = _samples(path, samples, "moto" if version == "1.4" else None)
    if version == "1.4":
        frames = _frame_indices(path, frame_index, len(values))
        values = values.astype(np.float64)
        values[:, :ANCHOR_ANGLES] *= POSITION_SCALE_14
        values[:, ANCHOR_ANGLES] *= ANGLE_SCALE_14
        times = _spread_times(frames)
        update_rate = len(frames) * RATE / (frames[-1] + 1 - frames[0])
    else:
        times = np.arange(len(values)) / RATE
        update_rate = RATE
    capture = _capture(path, version, values, times)
    capture.meta["capture_rate_hz"] = float(update_rate)  # the updates the app kept, per s
    return capture


def _parse(path: Path) -> Any:
    text = path.read_bytes()
    try:
        return _loads(text)
    except ValueError as exc:
        where = _where_it_breaks(text, exc)
        raise ReadError(
            path, f"not valid JSON ({str(exc)[:60]}); the take is cut or damaged{where}"
        ) from None


def _where_it_breaks(text: bytes, exc: ValueError) -> str:
    """' in sample K, triplet I' for a parse error inside the sample array, else ''."""
    found = re.search(r"char (\d+)", str(exc))
    end = int(found.group(1)) if found else len(text)
    head = np.frombuffer(text[:end], dtype=np.uint8)
    start = text.find(b'"moto"')
    base = 1
    if text.lstrip()[:1] == b"{":
        if start < 0 or start > end:
            return ""
        head = head[start:]
        base = 2
    step = (head == ord("[")).astype(np.int64) - (head == ord("]"))
    depth = np.cumsum(step)
    closes = head == ord("]")
    samples = int(np.count_nonzero(closes & (depth == base)))
    last_sample_end = np.flatnonzero(closes & (depth == base))
    since = last_sample_end[-1] + 1 if last_sample_end.size else 0
    triplets = int(np.count_nonzero(closes[since:] & (depth[since:] == base + 1)))
    return f" in sample {samples}, triplet {triplets}"


def _samples(path: Path, samples: Any, key: str | None) -> np.ndarray:
    """The samples as an (N, 17, 3) array; a precise error where they are not."""
    where = f"{key}, " if key else ""
    if not isinstance(samples, list):
        raise ReadError(path, f"{where}the samples must be a JSON array", field=key)
    if not samples:
        raise ReadError(path, "the take holds no samples", field=key)
    try:
        values = np.array(samples)
    except (ValueError, TypeError):
        values = None
    if values is None or values.dtype.kind not in "iuf" or values.shape[1:] != (TRIPLETS, 3):
        _explain(path, samples, where)
        raise ReadError(path, f"{where}samples must be {TRIPLETS} triplets of 3 numbers")
    return values


def _explain(path: Path, samples: list, where: str) -> None:
    """Raise the error naming the first sample and triplet that is not 3 numbers."""
    for k, sample in enumerate(samples):
        field = f"{where}sample {k}"
        if not isinstance(sample, list):
            raise ReadError(
                path,
                f"a sample must be an array of {TRIPLETS} triplets, got {type(sample).__name__}",
                field=field,
            )
        if len(sample) != TRIPLETS:
            raise ReadError(
                path, f"a sample must hold {TRIPLETS} triplets, got {len(sample)}", field=field
            )
        for i, triplet in enumerate(sample):
            label = f"{field}, triplet {i} ({joint_label(i)})"
            if not isinstance(triplet, list) or len(triplet) != 3:
                size = len(triplet) if isinstance(triplet, list) else type(triplet).__name__
                raise ReadError(path, f"expected 3 numbers, got {size}", field=label)
            for value in triplet:
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise ReadError(
                        path,
                        f"expected numbers, got {type(value).__name__} {str(value)[:20]!r}",
                        field=label,
                    )


def _frame_indices(path: Path, frame_index: Any, count: int) -> np.ndarray:
    if not isinstance(frame_index, list) or len(frame_index) != count:
        got = len(frame_index) if isinstance(frame_index, list) else type(frame_index).__name__
        raise ReadError(
            path, f"'frame' must hold one index per sample ({count}), got {got}", field="frame"
        )
    try:
        frames = np.array(frame_index).reshape(count, -1)
    except (ValueError, TypeError):
        frames = None
    if frames is None or frames.shape[1] != 1 or frames.dtype.kind not in "iu":
        for k, value in enumerate(frame_index):
            inner = value
            while isinstance(inner, list) and len(inner) == 1:
                inner = inner[0]
            if isinstance(inner, bool) or not isinstance(inner, int):
                raise ReadError(
                    path,
                    f"a frame index must be one whole number, got {str(value)[:20]}",
                    field=f"frame, sample {k}",
                )
        raise ReadError(path, "frame indices must be whole numbers", field="frame")
    frames = frames[:, 0].astype(np.int64)
    steps = np.diff(frames)
    for wrong, says in ((steps < 0, _BACKWARDS), (steps > MAX_JUMP, _JUMP)):
        if wrong.any():
            k = int(np.argmax(wrong)) + 1
            message = says.format(index=frames[k], before=frames[k - 1])
            raise ReadError(path, message, field=f"frame, sample {k}")
    if frames[0] < 0:
        raise ReadError(path, f"frame index {frames[0]} is negative", field="frame, sample 0")
    return frames


def _spread_times(frames: np.ndarray) -> np.ndarray:
    """Times of samples that share frame indices. The first of frame k's n samples is the
    update nearest the frame's start and sits at exactly k / 24, so a 24 fps grid lands on
    it; the others fill the frame at (k + i / n) / 24, for resampling to other rates."""
    first = np.searchsorted(frames, frames, side="left")
    count = np.searchsorted(frames, frames, side="right") - first
    within = np.arange(len(frames)) - first
    return (frames + within / count) / RATE


def anchor_rotations(angles: np.ndarray) -> np.ndarray:
    """The anchor's rotations (N, 4) from the recorder's [pitch, yaw, roll] triplets: the
    conjugate of qz(yaw) qy(pitch) qx(roll)."""
    pitch, yaw, roll = angles[:, 0], angles[:, 1], angles[:, 2]
    stored = rot.quat_multiply(
        rot.quat_multiply(
            rot.axis_angle_to_quat(np.array([0.0, 0.0, 1.0]), yaw),
            rot.axis_angle_to_quat(np.array([0.0, 1.0, 0.0]), pitch),
        ),
        rot.axis_angle_to_quat(np.array([1.0, 0.0, 0.0]), roll),
    )
    return rot.quat_conjugate(stored)


def _glitches(rotations: np.ndarray, usable: np.ndarray) -> np.ndarray:
    """Samples whose anchor rotation leaves its neighbours and comes back: heading snaps,
    and the recorder's Euler formula failing near a half turn (garbage, or NaN written as
    0). Judged against the median heading and up direction of the samples around."""
    idx = np.flatnonzero(usable)
    bad = np.zeros(len(rotations), dtype=bool)
    if idx.size < 3:
        return bad
    m = rot.quat_to_matrix(rotations[idx])
    forward, up = m[:, :, 2], m[:, :, 1]
    heading = np.unwrap(np.arctan2(forward[:, 0], forward[:, 2]))
    half = SNAP_WINDOW // 2
    window = np.lib.stride_tricks.sliding_window_view
    near_heading = np.median(window(np.pad(heading, half, mode="edge"), SNAP_WINDOW), axis=-1)
    near_up = np.median(
        window(np.pad(up, ((half, half), (0, 0)), mode="edge"), SNAP_WINDOW, axis=0), axis=-1
    )
    near_up /= np.maximum(np.linalg.norm(near_up, axis=-1, keepdims=True), 1e-12)
    limit = np.radians(SNAP_DEGREES)
    tilt = np.arccos(np.clip(np.einsum("fi,fi->f", up, near_up), -1.0, 1.0))
    bad[idx] = (np.abs(heading - near_heading) > limit) | (tilt > limit)
    return bad


def _capture(path: Path, version: str, values: np.ndarray, times: np.ndarray) -> Capture:
    base = builtin()
    count = len(values)
    joints = values[:, : len(JOINTS)]
    finite = np.isfinite(values).all(axis=(1, 2))
    zeroed = (joints == 0).all(axis=2).any(axis=1) | (values[:, ANCHOR_POSITION] == 0).all(axis=1)
    usable = finite & ~zeroed
    if zeroed.any():
        warn(
            f"{int(zeroed.sum())} sample(s) hold a joint at exactly 0, 0, 0 (the recorder "
            f"writes NaN as 0), the first at sample {int(np.argmax(zeroed))}; they are gaps",
            path,
        )
    anchor_q = anchor_rotations(
        np.where(np.isfinite(values[:, ANCHOR_ANGLES]), values[:, ANCHOR_ANGLES], 0.0)
    )
    glitch = _glitches(anchor_q, usable)
    if glitch.any():
        warn(
            f"{int(glitch.sum())} sample(s) whose body heading jumps away and back (a "
            f"tracking snap, or the recorder's angle formula failing near a half turn) are "
            f"gaps",
            path,
            frame=int(np.argmax(glitch)),
        )
    usable &= ~glitch
    if not usable.any():
        raise ReadError(path, "no sample is usable (every one holds zeros or glitches)")
    solved = np.flatnonzero(usable)
    recorded = [0, *JOINTS]
    positions = np.zeros((solved.size, len(base.names), 3))
    positions[:, list(JOINTS)] = joints[solved]
    skeleton = base.skeleton()
    local = np.tile(rot.identity_quaternions(), (count, len(base.names), 1))
    local[solved] = solve_rotations(
        skeleton, positions, recorded, rot.identity_quaternions((solved.size,))
    )
    translations = skeleton.rest_translations[None].copy()
    translations[:, 0] = 0.0
    anchors = rot.column_major(anchor_q, values[:, ANCHOR_POSITION])
    _check_bone_lengths(path, skeleton, positions)
    return Capture(
        path=path,
        header={},
        timestamps=times,
        anchors=anchors,
        transforms=np.empty((count, 0, 16), dtype=np.float32),
        kind="solved",
        usable=usable,
        joints_tracked=None,
        scale_factors=np.ones(count),
        lines=np.arange(count),
        local_rotations=local,
        local_translations=translations,
        nominal_fps=RATE,
        meta={
            "recording": f"Blender Motion Capture {version} (motcap)",
            "samples": count,
            "recorder_fps": RATE,
            "solved": f"rotations from {len(JOINTS)} joint positions",
        },
    )


def _check_bone_lengths(path: Path, skeleton, positions: np.ndarray) -> None:
    """Warn when the recorded bones are not the built-in skeleton's: the solver keeps the
    skeleton's lengths, so recorded joints then land only near their positions."""
    parents = skeleton.parents
    pairs = [(j, int(parents[j])) for j in JOINTS if int(parents[j]) in JOINTS]
    if not pairs:
        return
    got = np.median(
        np.linalg.norm(
            np.stack([positions[:, a] - positions[:, b] for a, b in pairs], axis=1), axis=-1
        ),
        axis=0,
    )
    want = np.linalg.norm(skeleton.rest_translations[[a for a, _ in pairs]], axis=-1)
    off = np.abs(got - want)
    if off.max() > 1e-3:
        worst = int(np.argmax(off))
        warn(
            f"recorded bone lengths differ from ARKit's skeleton by up to "
            f"{off[worst] * 1000:.1f} mm ({skeleton.names[pairs[worst][0]]}); joints land "
            f"within about that of their recorded positions",
            path,
        )
