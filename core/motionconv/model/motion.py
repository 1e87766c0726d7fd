"""The neutral model: a Skeleton and a Motion made of arrays only.

Conventions everywhere inside the model: metres, right-handed, +Y up, quaternions
``(x, y, z, w)`` of unit length, a joint's local transform is ``T @ R`` (rotate, then
translate, in the parent's frame), float64 arrays. Readers convert into these, writers
out of them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ModelError

_UNIT_TOLERANCE = 1e-3


def _as_float_array(name: str, value: Any, shape_tail: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"{name} must be numeric: {exc}") from None
    if arr.ndim < len(shape_tail) or arr.shape[arr.ndim - len(shape_tail) :] != shape_tail:
        raise ModelError(
            f"{name} must have shape (..., {', '.join(map(str, shape_tail))}), got {arr.shape}"
        )
    return arr


def all_finite(arr: np.ndarray) -> bool:
    """Whether every value is finite. A sum is finite when every term is, so one fast
    reduction decides the usual case; only an overflowing sum or a real nan / inf takes
    the element-wise look."""
    if arr.size == 0:
        return True
    with np.errstate(over="ignore", invalid="ignore"):
        if np.isfinite(np.add.reduce(arr, axis=None)):
            return True
    return bool(np.isfinite(arr).all())


def _check_finite(name: str, arr: np.ndarray) -> None:
    if all_finite(arr):
        return
    bad = ~np.isfinite(arr)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ModelError(f"{name} holds a non-finite value at index {index}")


def _check_unit(name: str, q: np.ndarray) -> np.ndarray:
    """Reject quaternions far from unit length; renormalise float rounding away."""
    squared = np.einsum("...i,...i->...", q, q)
    drift = np.abs(squared - 1.0)
    if drift.size and drift.max() <= 1e-14:  # unit to float rounding already
        return q
    bad = drift > 2 * _UNIT_TOLERANCE
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ModelError(
            f"{name} at index {index} is not a unit quaternion "
            f"(length {np.sqrt(squared[index]):.6g})"
        )
    return q / np.sqrt(squared)[..., None]


@dataclass(frozen=True, eq=False)
class Skeleton:
    """Joint names, parents and the rest (bind) pose as joint-local transforms.

    ``tip_parents`` / ``tip_offsets`` are optional end points of leaves (BVH End Sites):
    each tip is an offset in its joint's local frame.
    """

    names: tuple[str, ...]
    parents: np.ndarray
    rest_translations: np.ndarray
    rest_rotations: np.ndarray
    tip_parents: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    tip_offsets: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    def __post_init__(self) -> None:
        names = tuple(str(n) for n in self.names)
        object.__setattr__(self, "names", names)
        count = len(names)
        if count == 0:
            raise ModelError("a skeleton needs at least one joint")
        parents = np.asarray(self.parents)
        if parents.shape != (count,) or not np.issubdtype(parents.dtype, np.integer):
            raise ModelError(f"parents must be {count} integers, got shape {parents.shape}")
        parents = parents.astype(np.int64)
        indices = np.arange(count)
        bad = (parents >= indices) | (parents < -1)
        if bad.any():
            j = int(np.argmax(bad))
            raise ModelError(
                f"joint {j} ({names[j]!r}) has parent {parents[j]}: every parent "
                f"must come before its children (or be -1 for a root)"
            )
        if len(set(names)) != count:
            seen: set[str] = set()
            dup = next(n for n in names if n in seen or seen.add(n))
            raise ModelError(f"joint name {dup!r} occurs more than once")
        rest_t = _as_float_array("rest_translations", self.rest_translations, (3,))
        rest_r = _as_float_array("rest_rotations", self.rest_rotations, (4,))
        if rest_t.shape != (count, 3) or rest_r.shape != (count, 4):
            raise ModelError(
                f"rest pose must be ({count}, 3) and ({count}, 4), got "
                f"{rest_t.shape} and {rest_r.shape}"
            )
        _check_finite("rest_translations", rest_t)
        _check_finite("rest_rotations", rest_r)
        rest_r = _check_unit("rest_rotations", rest_r)
        tip_parents = np.asarray(self.tip_parents, dtype=np.int64).reshape(-1)
        tip_offsets = _as_float_array("tip_offsets", self.tip_offsets, (3,)).reshape(-1, 3)
        if tip_offsets.shape[0] != tip_parents.shape[0]:
            raise ModelError("tip_parents and tip_offsets must have the same length")
        if tip_parents.size and ((tip_parents < 0) | (tip_parents >= count)).any():
            raise ModelError("tip_parents must index joints")
        _check_finite("tip_offsets", tip_offsets)
        for name, value in (
            ("parents", parents),
            ("rest_translations", rest_t),
            ("rest_rotations", rest_r),
            ("tip_parents", tip_parents),
            ("tip_offsets", tip_offsets),
        ):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def joint_count(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """The index of a joint by name (KeyError naming the joint if absent)."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"no joint named {name!r}") from None

    def children(self, joint: int) -> list[int]:
        return [int(c) for c in np.flatnonzero(self.parents == joint)]

    @property
    def roots(self) -> list[int]:
        return [int(r) for r in np.flatnonzero(self.parents < 0)]

    def ancestors(self, joint: int) -> list[int]:
        """The joint and every joint above it, the joint first and its root last."""
        out = []
        while joint >= 0:
            out.append(int(joint))
            joint = int(self.parents[joint])
        return out

    def path(self, top: int, bottom: int) -> list[int] | None:
        """The joints from ``top`` down to ``bottom``, both included; None when ``top``
        is not ``bottom`` or above it."""
        chain = self.ancestors(bottom)
        if top not in chain:
            return None
        return chain[: chain.index(top) + 1][::-1]

    def depth(self) -> np.ndarray:
        """Depth of every joint (roots 0), computed in one pass over the parent order."""
        depth = np.zeros(self.joint_count, dtype=np.int64)
        for j, p in enumerate(self.parents):
            if p >= 0:
                depth[j] = depth[p] + 1
        return depth

    def replace(self, **changes: Any) -> Skeleton:
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True, eq=False)
class Motion:
    """A skeleton animated over F frames: joint-local rotations and translations.

    ``times`` keeps the original (possibly non-uniform) timestamps in seconds; ``valid``
    (F, J) marks tracked samples; ``meta`` carries what readers found (source format,
    units, per-joint BVH channel layouts, device information) for faithful round trips.
    """

    skeleton: Skeleton
    fps: float
    rotations: np.ndarray
    translations: np.ndarray
    scales: np.ndarray | None = None
    times: np.ndarray | None = None
    valid: np.ndarray | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def with_unit_rotations(cls, **fields: Any) -> Motion:
        """A Motion whose rotations are unit (hence finite) by construction: closed-form
        conversions of finite angles, as the BVH reader makes them. Every check but those
        of the rotations' values, which would cost passes over all frames and joints to
        find nothing; shapes and everything else are checked."""
        motion = cls.__new__(cls)
        for f in dataclasses.fields(cls):
            value = (
                fields.pop(f.name)
                if f.name in fields
                else (
                    f.default_factory()
                    if f.default_factory is not dataclasses.MISSING
                    else f.default
                )
            )
            if value is dataclasses.MISSING:
                raise TypeError(f"Motion.with_unit_rotations() needs {f.name}")
            object.__setattr__(motion, f.name, value)
        if fields:
            raise TypeError(f"unknown Motion field(s): {', '.join(fields)}")
        motion._validate(unit_rotations=True)
        return motion

    def __post_init__(self) -> None:
        self._validate(unit_rotations=False)

    def _validate(self, unit_rotations: bool) -> None:
        if not isinstance(self.skeleton, Skeleton):
            raise ModelError("skeleton must be a Skeleton")
        try:
            fps = float(self.fps)
        except (TypeError, ValueError):
            raise ModelError(f"fps must be a number, got {self.fps!r}") from None
        if not np.isfinite(fps) or fps <= 0:
            raise ModelError(f"fps must be a positive number, got {self.fps!r}")
        object.__setattr__(self, "fps", fps)
        count = self.skeleton.joint_count
        rot = _as_float_array("rotations", self.rotations, (4,))
        trans = _as_float_array("translations", self.translations, (3,))
        if rot.ndim != 3 or rot.shape[1] != count:
            raise ModelError(f"rotations must be (frames, {count}, 4), got {rot.shape}")
        frames = rot.shape[0]
        if trans.shape != (frames, count, 3):
            raise ModelError(f"translations must be ({frames}, {count}, 3), got {trans.shape}")
        _check_finite("translations", trans)
        if not unit_rotations:
            _check_finite("rotations", rot)
            rot = _check_unit("rotations", rot)
        object.__setattr__(self, "rotations", rot)
        object.__setattr__(self, "translations", trans)
        if self.scales is not None:
            scales = _as_float_array("scales", self.scales, (3,))
            if scales.shape != (frames, count, 3):
                raise ModelError(f"scales must be ({frames}, {count}, 3), got {scales.shape}")
            _check_finite("scales", scales)
            object.__setattr__(self, "scales", scales)
        if self.times is not None:
            times = np.asarray(self.times, dtype=np.float64)
            if times.shape != (frames,):
                raise ModelError(f"times must be ({frames},), got {times.shape}")
            _check_finite("times", times)
            if frames > 1 and np.any(np.diff(times) <= 0):
                raise ModelError("times must increase strictly")
            object.__setattr__(self, "times", times)
        if self.valid is not None:
            valid = np.asarray(self.valid, dtype=bool)
            if valid.shape != (frames, count):
                raise ModelError(f"valid must be ({frames}, {count}), got {valid.shape}")
            object.__setattr__(self, "valid", valid)
        object.__setattr__(self, "meta", dict(self.meta))

    @property
    def frame_count(self) -> int:
        return int(self.rotations.shape[0])

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame."""
        return max(self.frame_count - 1, 0) / self.fps

    def frame_times(self) -> np.ndarray:
        """Timestamps of the frames: ``times`` if known, else ``k / fps``."""
        if self.times is not None:
            return self.times
        return np.arange(self.frame_count) / self.fps

    def replace(self, **changes: Any) -> Motion:
        return dataclasses.replace(self, **changes)
