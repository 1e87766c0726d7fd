"""Takes of the tyraX iPhone app: the binary ``.tmocap`` file.

Little-endian, no padding (the app's PROTOCOL.md): ``TMCP``, version (u32, 1), flags
(u32), fps (f32, frames / duration), joint count (u32), frame count (u32), duration (f32);
per joint its name (u16 length + UTF-8) and parent (i16, -1 for the root); per joint its
neutral local transform (16 f32, column-major); per frame its time (f32 seconds from the
start), the anchor's world transform and every joint's local transform (16 f32 each).
That is everything the exact path needs, so it becomes a Capture of local transforms.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motionconv.plugin_api import ReadError

from .capture import Capture

MAGIC = b"TMCP"
VERSION = 1
HEADER = np.dtype(
    [
        ("magic", "S4"),
        ("version", "<u4"),
        ("flags", "<u4"),
        ("fps", "<f4"),
        ("joints", "<u4"),
        ("frames", "<u4"),
        ("duration", "<f4"),
    ]
)
_MATRIX_BYTES = 64


def frame_dtype(joints: int) -> np.dtype:
    """One frame: its time, the anchor's world transform, every joint's local transform."""
    return np.dtype([("t", "<f4"), ("anchor", "<f4", 16), ("joints", "<f4", (joints, 16))])


def read_tmocap(path: Path) -> Capture:
    """Parse a .tmocap take; every count is checked against the bytes that exist."""
    data = path.read_bytes()
    if len(data) < HEADER.itemsize:
        raise ReadError(
            path,
            f"a tyraX take starts with a {HEADER.itemsize}-byte header; the "
            f"file has {len(data)} bytes",
            field="header",
        )
    head = np.frombuffer(data, dtype=HEADER, count=1)[0]
    if bytes(head["magic"]) != MAGIC:
        raise ReadError(
            path,
            f"not a tyraX take: magic {bytes(head['magic'])!r}, expected {MAGIC!r}",
            field="magic",
        )
    if int(head["version"]) != VERSION:
        raise ReadError(
            path,
            f"tyraX take version {int(head['version'])} is not supported (reads version {VERSION})",
            field="version",
        )
    joints, frames = int(head["joints"]), int(head["frames"])
    if joints == 0:
        raise ReadError(path, "the take's joint count is 0", field="joints")
    offset = HEADER.itemsize
    names, parents, offset = _joint_table(path, data, offset, joints)
    rest_bytes = joints * _MATRIX_BYTES
    frame_bytes = 4 + _MATRIX_BYTES * (1 + joints)
    have = len(data) - offset - rest_bytes
    if have < 0:
        raise ReadError(
            path,
            f"the file ends inside the rest pose ({joints} joints need {rest_bytes} bytes)",
            field="rest pose",
        )
    if frames == 0:
        raise ReadError(path, "the take holds no frames", field="frames")
    if have != frames * frame_bytes:
        whole = have // frame_bytes
        what = "ends after" if have < frames * frame_bytes else "has bytes beyond"
        raise ReadError(
            path,
            f"the header says {frames} frames of {frame_bytes} bytes, but the "
            f"file {what} {whole} whole frame(s) (truncated or damaged?)",
            field="frames",
        )
    rest = np.frombuffer(data, dtype="<f4", count=joints * 16, offset=offset).reshape(joints, 16)
    body = np.frombuffer(
        data,
        dtype=frame_dtype(joints),
        count=frames,
        offset=offset + rest_bytes,
    )
    times = body["t"].astype(np.float64)
    steps = np.diff(times)
    if not np.isfinite(times).all() or (steps <= 0).any():
        bad = (
            int(np.argmax(~np.isfinite(times)))
            if not np.isfinite(times).all()
            else int(np.argmax(steps <= 0)) + 1
        )
        raise ReadError(
            path,
            f"frame time {times[bad]!r} is not finite or does not increase",
            frame=bad,
            field="t",
        )
    anchors = body["anchor"].astype(np.float64)
    transforms = np.ascontiguousarray(body["joints"])
    finite = np.isfinite(anchors).all(axis=1) & np.isfinite(transforms).all(axis=(1, 2))
    header = {
        "skeleton": {
            "joint_names": names,
            "parent_indices": parents,
            "neutral_local_transforms": rest.astype(np.float64),
        }
    }
    return Capture(
        path=path,
        header=header,
        timestamps=times,
        anchors=anchors,
        transforms=transforms,
        kind="local",
        usable=finite,
        joints_tracked=None,
        scale_factors=np.ones(frames),
        lines=np.arange(frames),
        untracked=0,
        meta={
            "recording": f"tyraX take (version {VERSION})",
            "samples": frames,
            "recorder_fps": round(float(head["fps"]), 3),
        },
    )


def _joint_table(
    path: Path, data: bytes, offset: int, joints: int
) -> tuple[list[str], list[int], int]:
    names: list[str] = []
    parents: list[int] = []
    for j in range(joints):
        if offset + 2 > len(data):
            raise ReadError(
                path,
                f"the file ends inside the joint table ({j} of {joints} joints)",
                field=f"joint {j}",
            )
        size = int.from_bytes(data[offset : offset + 2], "little")
        end = offset + 2 + size
        if end + 2 > len(data):
            raise ReadError(
                path,
                f"the file ends inside the joint table ({j} of {joints} joints)",
                field=f"joint {j}",
            )
        try:
            name = data[offset + 2 : end].decode("utf-8")
        except UnicodeDecodeError:
            raise ReadError(path, "a joint name is not UTF-8", field=f"joint {j}") from None
        parent = int.from_bytes(data[end : end + 2], "little", signed=True)
        if parent < -1 or parent >= j:
            raise ReadError(
                path,
                f"joint {name!r} has parent {parent}; parents must come "
                f"before their children (-1 for the root)",
                field=f"joint {j}",
            )
        names.append(name)
        parents.append(parent)
        offset = end + 2
    return names, parents, offset
