"""The frames of a capture as they are read: growing arrays (no per-frame Python objects
kept) and the checks every frame's values pass on the way in."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from motionconv.plugin_api import ReadError


class Frames:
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


def add_frame(frames: Frames, frame: Any, path: Path, line: int) -> None:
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
