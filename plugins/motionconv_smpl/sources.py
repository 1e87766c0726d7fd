"""What a joints file holds, by its content: a research container (``.npy``, ``.npz``,
MDM's pickled dict: ``containers``), a landmark JSON or a Kinect CSV (``video_files``), or
a FreeMoCap folder (its body landmarks file). Returned as loaded, with the frames' times
where the file gives them."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from motionconv.plugin_api import read_head

from . import containers, video_files


@dataclass(frozen=True)
class Source:
    """A file's content (an array, or a dict of them) and its frames' times (s) if any."""

    data: Any
    times: np.ndarray | None = None
    read_from: Path | None = None  # the file inside a folder that was read


def load_source(path: Path) -> Source:
    if path.is_dir():
        inner = video_files.freemocap_file(path)
        return Source(containers.load_any(inner), None, inner)
    head = read_head(path)
    if video_files.is_landmark_json(head) or head.lstrip()[:1] in (b"[", b"{"):
        # (a JSON the sniffer did not know, read as one when named: it says what is wrong)
        return Source(video_files.load_landmark_json(path))
    if video_files.is_kinect_csv(head):
        positions, times = video_files.load_kinect_csv(path)
        return Source(positions, times)
    return Source(containers.load_any(path))
