"""What a joint layout is: a table of joint names, parents and neutral rest offsets, the
humanoid roles of its joints, and how a file's columns make its joints (a BlazePose hips
centre is the mean of its two hip landmarks). One dataclass, shared by the research
layouts (HumanML3D, KIT-ML: ``joints``) and the video estimators' (``video_layouts``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Layout:
    """A joint layout: names, parents (parents before children), the neutral rest offsets
    (each bone's direction and rough length, metres, Y up, facing +Z, the figure's left on
    +X), roles, and its dataset's frame rate.

    ``columns`` (one tuple per joint, None: joint k is the file's column k) says which of
    the file's ``width`` columns make each joint (their mean). ``video``: a one-camera
    estimator's layout, whose up axis, units, handedness and path are read from the data
    (``video_take``); ``ahead`` pairs (from, to) of joints that point the way the figure
    faces (heel to toe), which tell a mirrored file."""

    name: str
    names: tuple[str, ...]
    parents: tuple[int, ...]
    neutral: np.ndarray
    roles: dict[str, str]
    fps: float
    columns: tuple[tuple[int, ...], ...] | None = None
    width: int = 0
    video: bool = False
    ahead: tuple[tuple[str, str], ...] = ()

    @property
    def file_width(self) -> int:
        """How many joints a file of this layout holds per frame."""
        return self.width or len(self.names)

    def joints_of(self, columns: np.ndarray) -> np.ndarray:
        """(F, J, 3) this layout's joints from a file's (F, width, 3) columns."""
        if self.columns is None:
            return columns
        return np.stack([columns[:, list(c)].mean(axis=1) for c in self.columns], axis=1)

    def index(self, name: str) -> int:
        return self.names.index(name)
