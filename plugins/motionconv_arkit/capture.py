"""Stream an ARKit body capture (JSON Lines or JSON, optionally gzip) into arrays.

Only the decoded float arrays grow with the capture: JSON Lines is read line by line,
and the JSON container is walked one frame object at a time with
``JSONDecoder.raw_decode`` over a bounded buffer. A truncated end (a recorder that
died, or a cut gzip stream) keeps every complete frame and warns.
"""

from __future__ import annotations

import gzip
import io
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from motionconv.plugin_api import ReadError, progress, warn

from . import json_stream
from .frames import Frames, add_frame
from .json_stream import Stream, is_gzip, iter_json, iter_jsonl, open_text
from .skeleton import builtin

FORMAT_NAME = "arkit-body-capture"
SUPPORTED_VERSION = 1


@dataclass
class Capture:
    """The capture as arrays; matrices as stored (16 numbers, column-major)."""

    path: Path
    header: dict[str, Any]
    timestamps: np.ndarray  # (F,)
    anchors: np.ndarray  # (F, 16)
    transforms: np.ndarray  # (F, J, 16) float32
    kind: str  # "model", "local" or "solved" (rotations solved from joint positions)
    usable: np.ndarray  # (F,) tracked and fully numeric
    joints_tracked: np.ndarray | None  # (F, J)
    scale_factors: np.ndarray  # (F,)
    lines: np.ndarray  # (F,) line number (JSONL) or frame ordinal (JSON) of each frame
    untracked: int = 0
    null_frames: int = 0
    truncated: bool = False
    notes: list[str] = field(default_factory=list)
    # kind "solved": local rotations (F, J, 4) and translations (F or 1, J, 3), the roots'
    # relative to the anchor, instead of matrices in ``transforms``
    local_rotations: np.ndarray | None = None
    local_translations: np.ndarray | None = None
    nominal_fps: float | None = None  # the recorder's own rate, where it has one
    meta: dict[str, Any] = field(default_factory=dict)  # what the motion's meta adds


def _check_header(path: Path, header: Any, line: int) -> dict[str, Any]:
    if not isinstance(header, dict):
        raise ReadError(path, "the header must be a JSON object", line=line)
    fmt = header.get("format")
    if fmt != FORMAT_NAME:
        raise ReadError(
            path, f"header format must be {FORMAT_NAME!r}, got {fmt!r}", line=line, field="format"
        )
    version = header.get("version")
    if isinstance(version, bool) or not isinstance(version, (int, float)):
        raise ReadError(
            path, f"header version must be a number, got {version!r}", line=line, field="version"
        )
    if int(version) > SUPPORTED_VERSION:
        raise ReadError(
            path,
            f"capture format version {version} is newer than this reader "
            f"(reads version {SUPPORTED_VERSION}); upgrade motionconv",
            line=line,
            field="version",
        )
    return header


def _expected_frames(data_bytes: int, first_line: int, joints: int) -> int:
    """Frames a JSONL body probably holds, from its first frame line's length (10% spare),
    never more than it could hold (a frame takes at least two bytes per number)."""
    estimate = 1.1 * data_bytes / max(first_line, 1)
    most = data_bytes / (2 * 16 * (joints + 1))
    return int(min(estimate, most)) + 16


def read_capture(path: Path, joint_count: int | None = None) -> Capture:
    """Parse ``path``; ``joint_count`` defaults to the header's (or the built-in) count."""
    text = open_text(path)
    # Numbers beyond float32's range become inf as they are stored; _finish reports them.
    with text, np.errstate(over="ignore"):
        try:
            first = text.readline()
        except (EOFError, zlib.error, gzip.BadGzipFile, OSError) as exc:
            raise ReadError(path, f"cannot decompress: {exc}") from None
        except UnicodeDecodeError as exc:
            raise ReadError(path, f"not UTF-8 text ({exc.reason})", line=1) from None
        if not first.strip():
            raise ReadError(path, "empty file; expected an ARKit capture header", line=1)
        header: dict[str, Any] | None = None
        try:
            candidate = json_stream.loads(first)
            if isinstance(candidate, dict) and "format" in candidate:
                header = candidate
        except json_stream.DECODE_ERRORS:
            candidate = None
        if header is not None:
            header = _check_header(path, header, 1)
            joints = joint_count or _header_joint_count(path, header, builtin())
            frames = Frames(joints)
            total = None if is_gzip(path) else path.stat().st_size
            with progress.bar(total, f"reading {path.name}", unit="B", scale=True) as advance:
                done = 0
                for line_no, frame, length in iter_jsonl(path, text, first):
                    if frames.count == 0 and total:  # frame lines are of about one length
                        frames.reserve(_expected_frames(total - len(first), length, joints))
                    add_frame(frames, frame, path, line_no)
                    if line_no % 256 == 0:  # about 4 MB of text between updates
                        advance(text.buffer.tell() - done if total else 256)
                        done = text.buffer.tell() if total else done
            truncated = False
        else:
            text.seek(0)
            frames, header, truncated = _read_json_container(path, text, joint_count)
    return _finish(path, header, frames, truncated)


def _read_json_container(path: Path, text: io.TextIOBase, joint_count: int | None):
    stream = Stream(path, text)
    if stream.peek() != "{":
        raise ReadError(
            path,
            f"not an ARKit body capture: expected a JSON object with a "
            f"header (format {FORMAT_NAME!r})",
            line=1,
        )
    header: dict[str, Any] | None = None
    frames: Frames | None = None
    ordinal = 0
    truncated = False
    try:
        for kind, value in iter_json(path, stream):
            if kind == "header":
                header = _check_header(path, value, 1)
            elif kind == "frame":
                if header is None:
                    raise ReadError(
                        path, "'frames' before 'header': the header must come first", field="header"
                    )
                if frames is None:
                    frames = Frames(joint_count or _header_joint_count(path, header, builtin()))
                ordinal += 1
                add_frame(frames, value, path, ordinal)
    except EOFError:
        truncated = True
    except (zlib.error, gzip.BadGzipFile) as exc:
        truncated = True
        warn(f"the compressed stream ends early ({exc})", path)
    except UnicodeDecodeError as exc:
        raise ReadError(path, f"not UTF-8 text ({exc.reason})") from None
    if header is None:
        raise ReadError(
            path,
            f"not an ARKit body capture: no header with format {FORMAT_NAME!r}",
            line=1,
            field="header",
        )
    if frames is None:
        frames = Frames(joint_count or _header_joint_count(path, header, builtin()))
    if truncated:
        warn(
            f"the file ends inside the frames list (truncated?); kept {frames.count} "
            f"complete frame(s)",
            path,
        )
    return frames, header, truncated


def _header_joint_count(path: Path, header: dict[str, Any], builtin) -> int:
    sk = header.get("skeleton") or {}
    if not isinstance(sk, dict):
        raise ReadError(path, "header skeleton must be an object", line=1, field="skeleton")
    names = sk.get("joint_names")
    if names is not None:
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise ReadError(
                path,
                "skeleton.joint_names must be a list of strings",
                line=1,
                field="skeleton.joint_names",
            )
        return len(names)
    return len(builtin.names)


def _finish(path: Path, header: dict[str, Any], frames: Frames, truncated: bool) -> Capture:
    n = frames.count
    if n == 0:
        raise ReadError(path, "the capture holds no frames", field="frames")
    usable = frames.usable[:n].copy()
    finite = np.isfinite(frames.anchor[:n]).all(axis=1) & np.isfinite(frames.tf[:n]).all(
        axis=(1, 2)
    )
    bad = usable & ~finite
    if bad.any():
        warn(
            f"{int(bad.sum())} frame(s) hold numbers that are not finite or beyond float32's "
            f"range (matrices are float32 on the device); they are gaps",
            path,
            line=int(frames.line[np.argmax(bad)]),
        )
    usable &= finite
    return Capture(
        path=path,
        header=header,
        timestamps=frames.t[:n].copy(),
        anchors=frames.anchor[:n],
        transforms=frames.tf[:n],
        kind=frames.kind or "model",
        usable=usable,
        joints_tracked=frames.jt[:n] if frames.any_joint_flags else None,
        scale_factors=frames.scale[:n].copy(),
        lines=frames.line[:n].copy(),
        untracked=int((~usable & ~bad).sum()),
        null_frames=frames.null_frames,
        truncated=truncated,
    )
