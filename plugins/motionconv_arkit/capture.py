"""Stream an ARKit body capture (JSON Lines or JSON, optionally gzip) into arrays.

Only the decoded float arrays grow with the capture: JSON Lines is read line by line,
and the JSON container is walked one frame object at a time with
``JSONDecoder.raw_decode`` over a bounded buffer. A truncated end (a recorder that
died, or a cut gzip stream) keeps every complete frame and warns.
"""

from __future__ import annotations

import gzip
import io
import json
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from motionconv.plugin_api import ReadError, progress, warn

FORMAT_NAME = "arkit-body-capture"
SUPPORTED_VERSION = 1
_CHUNK = 1 << 20
_MAX_VALUE = 64 << 20  # characters one JSON value may span before it is called malformed

try:  # orjson (a dependency) parses lines about 4x faster; the stdlib is the fallback
    import orjson as _orjson

    def _loads(text: str) -> Any:
        return _orjson.loads(text)

    _DECODE_ERRORS: tuple[type[Exception], ...] = (_orjson.JSONDecodeError, ValueError)
except ImportError:  # pragma: no cover - exercised where orjson is absent
    _loads = json.loads
    _DECODE_ERRORS = (json.JSONDecodeError, ValueError)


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


class _Frames:
    """Growing arrays for frames, doubled as needed (no per-frame Python objects kept)."""

    def __init__(self, joints: int) -> None:
        self.joints = joints
        self.count = 0
        cap = 256
        self.t = np.empty(cap)
        self.anchor = np.empty((cap, 16))
        # ARKit's matrices are float32 (simd_float4x4) and the JSON text carries no more:
        # float32 keeps them at half the memory of a long take.
        self.tf = np.empty((cap, joints, 16), dtype=np.float32)
        self.usable = np.empty(cap, dtype=bool)
        self.jt = np.ones((cap, joints), dtype=bool)
        self.scale = np.ones(cap)
        self.line = np.empty(cap, dtype=np.int64)
        self.kind: str | None = None
        self.any_joint_flags = False
        self.null_frames = 0

    def _grow(self, capacity: int | None = None) -> None:
        for name in ("t", "anchor", "tf", "usable", "jt", "scale", "line"):
            old = getattr(self, name)
            new = np.empty((capacity or old.shape[0] * 2, *old.shape[1:]), dtype=old.dtype)
            new[: old.shape[0]] = old
            if name in ("jt", "scale"):
                new[old.shape[0] :] = 1
            setattr(self, name, new)

    def reserve(self, frames: int) -> None:
        """Make room for ``frames`` in one step (pages are only touched as frames arrive),
        so a long take is not copied by repeated doubling."""
        while self.t.shape[0] < frames:
            self._grow(frames)

    def slot(self) -> int:
        if self.count == self.t.shape[0]:
            self._grow()
        self.count += 1
        return self.count - 1


def _matrix_list(
    value: Any, what: str, path: Path, line: int, joints: int | None
) -> np.ndarray | None:
    """A float array of 16 numbers (or J x 16); None when it holds nulls (unfilled frame)."""
    if value is None:
        return None
    try:
        arr = np.array(value)
    except (ValueError, TypeError):
        arr = None
    if arr is None or arr.dtype == object:
        # Ragged lists, or nulls inside: nulls mean an unfilled frame, anything else is bad.
        if _contains_only_numbers_or_null(value):
            shape_ok = _regular_shape(value, joints)
            if shape_ok and _has_null(value):
                return None
        raise ReadError(path, f"{what} must be {_expected(joints)}", line=line, field=what)
    if arr.dtype.kind not in "fiu" or arr.dtype == bool:
        raise ReadError(
            path, f"{what} must hold numbers, got {arr.dtype.name} values", line=line, field=what
        )
    expected_shape = (16,) if joints is None else (joints, 16)
    if arr.shape != expected_shape:
        got = (
            f"{arr.shape[0]} matrices of {arr.shape[1]} numbers"
            if arr.ndim == 2
            else f"{arr.size} numbers"
        )
        raise ReadError(
            path, f"{what} must be {_expected(joints)}, got {got}", line=line, field=what
        )
    return arr.astype(np.float64, copy=False)


def _expected(joints: int | None) -> str:
    return (
        "16 numbers (a column-major 4x4 matrix)"
        if joints is None
        else f"{joints} matrices of 16 numbers"
    )


def _has_null(value: Any) -> bool:
    if value is None:
        return True
    if isinstance(value, list):
        return any(_has_null(v) for v in value)
    return False


def _contains_only_numbers_or_null(value: Any) -> bool:
    if value is None or (isinstance(value, (int, float)) and not isinstance(value, bool)):
        return True
    if isinstance(value, list):
        return all(_contains_only_numbers_or_null(v) for v in value)
    return False


def _regular_shape(value: Any, joints: int | None) -> bool:
    if joints is None:
        return isinstance(value, list) and len(value) == 16
    return (
        isinstance(value, list)
        and len(value) == joints
        and all(v is None or (isinstance(v, list) and len(v) == 16) for v in value)
    )


def _number(value: Any, what: str, path: Path, line: int) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ReadError(
            path,
            f"{what} must be a number, got {type(value).__name__} {str(value)[:20]!r}",
            line=line,
            field=what,
        )
    return float(value)


def _add_frame(frames: _Frames, frame: Any, path: Path, line: int) -> None:
    if frame is None:
        frames.null_frames += 1
        return
    if not isinstance(frame, dict):
        raise ReadError(
            path, f"a frame must be a JSON object, got {type(frame).__name__}", line=line
        )
    if "timestamp" not in frame:
        raise ReadError(path, "frame without 'timestamp'", line=line, field="timestamp")
    if "anchor_transform" not in frame:
        raise ReadError(
            path, "frame without 'anchor_transform'", line=line, field="anchor_transform"
        )
    if "joint_model_transforms" in frame:
        key, kind = "joint_model_transforms", "model"
    elif "joint_local_transforms" in frame:
        key, kind = "joint_local_transforms", "local"
    else:
        raise ReadError(
            path, "frame needs 'joint_model_transforms' or 'joint_local_transforms'", line=line
        )
    if frames.kind is None:
        frames.kind = kind
    elif frames.kind != kind:
        raise ReadError(
            path,
            f"frame has {key} but earlier frames had joint_{frames.kind}_transforms",
            line=line,
            field=key,
        )
    timestamp = _number(frame["timestamp"], "timestamp", path, line)
    anchor_value, transforms_value = frame["anchor_transform"], frame[key]
    both = None
    if (
        isinstance(anchor_value, list)
        and isinstance(transforms_value, list)
        and len(transforms_value) == frames.joints
    ):
        try:  # the common case in one conversion: 1 + J rows of 16 numbers
            both = np.array([anchor_value, *transforms_value])
        except (ValueError, TypeError):
            both = None
    if both is not None and both.dtype.kind in "fi" and both.shape == (frames.joints + 1, 16):
        anchor, transforms = both[0], both[1:]
    else:  # precise checks and messages (nulls, ragged lists, wrong counts, strings)
        anchor = _matrix_list(anchor_value, "anchor_transform", path, line, None)
        transforms = _matrix_list(transforms_value, key, path, line, frames.joints)
    tracked = frame.get("is_tracked", True)
    if not isinstance(tracked, bool):
        raise ReadError(
            path,
            f"is_tracked must be true or false, got {tracked!r}",
            line=line,
            field="is_tracked",
        )
    scale = frame.get("estimated_scale_factor", 1.0)
    scale = 1.0 if scale is None else _number(scale, "estimated_scale_factor", path, line)
    i = frames.slot()
    frames.t[i] = timestamp
    frames.line[i] = line
    frames.scale[i] = scale
    # Non-finite numbers (json's NaN) are found for all frames at once in _finish.
    frames.usable[i] = tracked and anchor is not None and transforms is not None
    frames.anchor[i] = anchor if anchor is not None else np.nan
    frames.tf[i] = transforms if transforms is not None else np.nan
    flags = frame.get("joints_tracked")
    if flags is not None:
        if (
            not isinstance(flags, list)
            or len(flags) != frames.joints
            or not all(isinstance(f, bool) for f in flags)
        ):
            raise ReadError(
                path,
                f"joints_tracked must be {frames.joints} true/false values",
                line=line,
                field="joints_tracked",
            )
        frames.jt[i] = flags
        frames.any_joint_flags = True


def _is_gzip(path: Path) -> bool:
    with open(path, "rb") as fh:
        return fh.read(2) == b"\x1f\x8b"


def _open_text(path: Path) -> io.TextIOBase:
    with open(path, "rb") as fh:
        magic = fh.read(2)
    if magic == b"\x1f\x8b":
        return io.TextIOWrapper(gzip.open(path, "rb"), encoding="utf-8")
    if path.name.lower().endswith(".gz"):
        raise ReadError(path, "named .gz but is not gzip-compressed")
    return open(path, encoding="utf-8-sig")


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


def _iter_jsonl(path: Path, text: io.TextIOBase, first: str) -> Iterator[tuple[int, Any, int]]:
    """(line number, decoded frame, line length) for every frame line; stops at a
    truncated end."""
    pending_error: tuple[int, str] | None = None
    line_no = 1
    try:
        for line_no, line in enumerate(text, start=2):
            if pending_error is not None:
                raise ReadError(path, f"not valid JSON: {pending_error[1]}", line=pending_error[0])
            if not line.strip():
                continue
            try:
                yield line_no, _loads(line), len(line)
            except _DECODE_ERRORS as exc:
                pending_error = (line_no, str(exc)[:80])
    except (EOFError, zlib.error, gzip.BadGzipFile) as exc:
        warn(f"the compressed stream ends early ({exc}); kept every complete frame", path)
        return
    except UnicodeDecodeError as exc:
        raise ReadError(path, f"not UTF-8 text ({exc.reason})", line=line_no + 1) from None
    if pending_error is not None:
        warn(
            "the last line is incomplete (a recorder that stopped mid-write?); kept every "
            "complete frame",
            path,
            line=pending_error[0],
        )


class _Stream:
    """A bounded text buffer over a file, for raw_decode one value at a time."""

    def __init__(self, path: Path, text: io.TextIOBase) -> None:
        self.path, self.text = path, text
        self.buf, self.pos, self.eof = "", 0, False
        self.decoder = json.JSONDecoder()

    def _more(self) -> bool:
        if self.eof:
            return False
        chunk = self.text.read(_CHUNK)
        if not chunk:
            self.eof = True
            return False
        self.buf = self.buf[self.pos :] + chunk
        self.pos = 0
        return True

    def peek(self) -> str:
        while True:
            while self.pos < len(self.buf) and self.buf[self.pos] in " \t\r\n":
                self.pos += 1
            if self.pos < len(self.buf):
                return self.buf[self.pos]
            if not self._more():
                return ""

    def expect(self, char: str, what: str) -> None:
        got = self.peek()
        if got != char:
            if got == "":
                raise EOFError(what)
            raise ReadError(self.path, f"expected {char!r} {what}, got {got!r}")
        self.pos += 1

    def value(self) -> Any:
        self.peek()
        while True:
            try:
                value, end = self.decoder.raw_decode(self.buf, self.pos)
                if end == len(self.buf) and not self.eof and self.buf[self.pos] in "-0123456789":
                    raise json.JSONDecodeError("number may continue", self.buf, end)
                self.pos = end
                return value
            except json.JSONDecodeError:
                if len(self.buf) - self.pos > _MAX_VALUE:
                    raise ReadError(self.path, "malformed JSON value") from None
                if not self._more():
                    raise EOFError("inside a value") from None


def _iter_json(path: Path, stream: _Stream) -> Iterator[tuple[str, Any]]:
    """Walk the top-level object: ("header", value) and ("frame", value) events."""
    if stream.peek() != "{":
        raise ReadError(
            path,
            f"not an ARKit body capture: expected a JSON object with a "
            f"header (format {FORMAT_NAME!r})",
            line=1,
        )
    stream.expect("{", "at the start of the file")
    first = True
    while True:
        c = stream.peek()
        if c == "}":
            return
        if not first:
            stream.expect(",", "between top-level fields")
        first = False
        key = stream.value()
        stream.expect(":", f"after {key!r}")
        if key != "frames":
            yield key, stream.value()
            continue
        stream.expect("[", "at the start of 'frames'")
        if stream.peek() == "]":
            stream.pos += 1
            continue
        while True:
            yield "frame", stream.value()
            c = stream.peek()
            if c == "]":
                stream.pos += 1
                break
            stream.expect(",", "between frames")


def read_capture(path: Path, joint_count: int | None = None) -> Capture:
    """Parse ``path``; ``joint_count`` defaults to the header's (or the built-in) count."""
    from .skeleton import builtin

    text = _open_text(path)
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
            candidate = _loads(first)
            if isinstance(candidate, dict) and "format" in candidate:
                header = candidate
        except _DECODE_ERRORS:
            candidate = None
        if header is not None:
            header = _check_header(path, header, 1)
            joints = joint_count or _header_joint_count(path, header, builtin())
            frames = _Frames(joints)
            total = None if _is_gzip(path) else path.stat().st_size
            with progress.bar(total, f"reading {path.name}", unit="B", scale=True) as advance:
                done = 0
                for line_no, frame, length in _iter_jsonl(path, text, first):
                    if frames.count == 0 and total:  # frame lines are of about one length
                        frames.reserve(_expected_frames(total - len(first), length, joints))
                    _add_frame(frames, frame, path, line_no)
                    if line_no % 256 == 0:  # about 4 MB of text between updates
                        advance(text.buffer.tell() - done if total else 256)
                        done = text.buffer.tell() if total else done
            truncated = False
        else:
            text.seek(0)
            frames, header, truncated = _read_json_container(path, text, joint_count)
    return _finish(path, header, frames, truncated)


def _read_json_container(path: Path, text: io.TextIOBase, joint_count: int | None):
    from .skeleton import builtin

    stream = _Stream(path, text)
    header: dict[str, Any] | None = None
    frames: _Frames | None = None
    ordinal = 0
    truncated = False
    try:
        for kind, value in _iter_json(path, stream):
            if kind == "header":
                header = _check_header(path, value, 1)
            elif kind == "frame":
                if header is None:
                    raise ReadError(
                        path, "'frames' before 'header': the header must come first", field="header"
                    )
                if frames is None:
                    frames = _Frames(joint_count or _header_joint_count(path, header, builtin()))
                ordinal += 1
                _add_frame(frames, value, path, ordinal)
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
        frames = _Frames(joint_count or _header_joint_count(path, header, builtin()))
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


def _finish(path: Path, header: dict[str, Any], frames: _Frames, truncated: bool) -> Capture:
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
