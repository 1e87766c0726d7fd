"""ARKit's built-in 91-joint body skeleton (ARSkeletonDefinition.defaultBody3D).

The data file is package data copied from the project's shared material; see
data/PROVENANCE.md for its sources and how sure each part is.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

import numpy as np

from motionconv.plugin_api import Skeleton

_FINGER_WORDS = ("Index", "Mid", "Pinky", "Ring", "Thumb")
_FACE_WORDS = ("jaw", "chin", "eye", "nose")
FOOT_WORDS = ("foot", "toes")


@dataclass(frozen=True)
class BuiltinSkeleton:
    names: tuple[str, ...]
    parents: np.ndarray
    tracked: np.ndarray
    rest_translations: np.ndarray
    rest_rotations: np.ndarray

    def skeleton(self) -> Skeleton:
        return Skeleton(
            names=self.names,
            parents=self.parents,
            rest_translations=self.rest_translations,
            rest_rotations=self.rest_rotations,
        )


@lru_cache(maxsize=1)
def builtin() -> BuiltinSkeleton:
    """The built-in skeleton, loaded once from package data."""
    text = resources.files("motionconv_arkit").joinpath("data/skeleton.json").read_text("utf-8")
    data = json.loads(text)
    rot = np.asarray(data["rest_local_rotations_xyzw"], dtype=np.float64)
    return BuiltinSkeleton(
        names=tuple(data["names"]),
        parents=np.asarray(data["parents"], dtype=np.int64),
        tracked=np.asarray(data["tracked"], dtype=bool),
        rest_translations=np.asarray(data["rest_local_translations_m"], dtype=np.float64),
        rest_rotations=rot / np.linalg.norm(rot, axis=1, keepdims=True),
    )


def is_finger(name: str) -> bool:
    return "_hand" in name and any(w in name for w in _FINGER_WORDS)


def is_face(name: str) -> bool:
    return any(name.startswith(("left_" + w, "right_" + w, w)) for w in _FACE_WORDS)


def joint_set(names: tuple[str, ...], which: str) -> list[int]:
    """Indices of the joints kept by ``--joints all|body|tracked``."""
    if which == "all":
        return list(range(len(names)))
    if which == "body":
        return [i for i, n in enumerate(names) if not is_finger(n) and not is_face(n)]
    tracked_names = {n for n, t in zip(builtin().names, builtin().tracked) if t}
    return [i for i, n in enumerate(names) if n in tracked_names]
