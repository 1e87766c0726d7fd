"""The world transforms of some of a skeleton's joints, frame by frame, as one immutable
pose: each step of a solve (the retarget's seat, its planted legs, its toes) turns or
moves joints into a new pose and hands it on, never changing one in place. And the one
place a joint is put where its parent carries it."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from ..model import Skeleton
from ..model import rotations as rot


def place(skeleton: Skeleton, joint: int, parent_rot: np.ndarray, parent_pos: np.ndarray):
    """(F, 3) where ``joint`` stands when its parent has world rotation ``parent_rot``
    (F, 4) and position ``parent_pos`` (F, 3): its rest bone carried by the parent."""
    return parent_pos + rot.quat_apply(parent_rot, skeleton.rest_translations[joint])


@dataclass(frozen=True)
class WorldPose:
    """World rotations (F, 4) and positions (F, 3) by joint index, read-only: ``rot``
    holds every joint the solve drives, ``pos`` those placed so far."""

    rot: Mapping[int, np.ndarray]
    pos: Mapping[int, np.ndarray]

    def __post_init__(self) -> None:
        object.__setattr__(self, "rot", MappingProxyType(dict(self.rot)))
        object.__setattr__(self, "pos", MappingProxyType(dict(self.pos)))

    def with_rotations(self, rotations: Mapping[int, np.ndarray]) -> WorldPose:
        """This pose, the joints given taking the world rotations given."""
        return WorldPose({**self.rot, **rotations}, self.pos)

    def with_positions(self, positions: Mapping[int, np.ndarray]) -> WorldPose:
        """This pose, the joints given standing at the world positions given."""
        return WorldPose(self.rot, {**self.pos, **positions})

    def turned(self, joints: Iterable[int], turn: np.ndarray) -> WorldPose:
        """This pose, each of ``joints`` turned by ``turn`` (F, 4) in the world (where
        they stand is for ``placed`` to say)."""
        return self.with_rotations({j: rot.quat_multiply(turn, self.rot[j]) for j in joints})

    def lifted(self, dy: float | np.ndarray) -> WorldPose:
        """The whole figure moved up by ``dy`` (a number, or one per frame)."""
        lift = np.zeros(3) + np.asarray(dy)[..., None] * np.array([0.0, 1.0, 0.0])
        return WorldPose(self.rot, {j: p + lift for j, p in self.pos.items()})

    def local(self, skeleton: Skeleton, joint: int) -> np.ndarray:
        """(F, 4) ``joint``'s rotation relative to its parent (both in this pose): what a
        motion's channel holds."""
        parent = self.rot[int(skeleton.parents[joint])]
        return rot.normalize(rot.quat_multiply(rot.quat_conjugate(parent), self.rot[joint]))

    def placed(self, skeleton: Skeleton, joints: Iterable[int]) -> WorldPose:
        """This pose, ``joints`` (parents before children) put where their parents
        carry them."""
        positions = dict(self.pos)
        for j in joints:
            p = int(skeleton.parents[j])
            positions[j] = place(skeleton, j, self.rot[p], positions[p])
        return WorldPose(self.rot, positions)
