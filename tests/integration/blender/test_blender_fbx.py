"""Opt-in: Blender's own FBX importer opens real FBX files as our reader does, and our
FBX files at the source's joint positions, every frame.

Run with ``MOTIONCONV_BLENDER_PYTHON=/path/to/python-with-bpy pytest tests/integration/blender``.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import motionconv
from motionconv import ops

from ...support import CMU, EXAMPLE, ROOT, corpus_file, read

BLENDER_PYTHON = os.environ.get("MOTIONCONV_BLENDER_PYTHON")
pytestmark = [
    pytest.mark.blender,
    pytest.mark.skipif(not BLENDER_PYTHON, reason="set MOTIONCONV_BLENDER_PYTHON"),
]
SCRIPT = Path(__file__).with_name("bone_heads.py")
FBX = ROOT / "tests" / "data" / "fbx"


def blender_heads(path: Path, tmp_path: Path, fps: float) -> tuple[list[str], np.ndarray]:
    out = tmp_path / "heads.npz"
    subprocess.run(
        [BLENDER_PYTHON, str(SCRIPT), str(path), str(out), str(fps)],
        check=True,
        capture_output=True,
        timeout=600,
    )
    data = np.load(out)
    return list(data["names"]), data["heads"]


def blender_error(motion: motionconv.Motion, path: Path, tmp_path: Path) -> float:
    """Largest distance, over bones and frames, between Blender's bone heads and our
    joints (metres: Blender applies the file's unit), over the figure's height."""
    names, heads = blender_heads(path, tmp_path, motion.fps)
    p = ops.forward_kinematics(motion)[0]
    ours = np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)  # Blender's +Z up
    assert sorted(names) == sorted(n for n in motion.skeleton.names if n in names)
    assert len(heads) == motion.frame_count
    idx = [motion.skeleton.index(n) for n in names]
    return float(np.abs(heads - ours[:, idx]).max() / ops.standing_height(motion.skeleton))


@pytest.mark.parametrize(
    "name",
    [
        "walk01_blender500.fbx",
        "maya_kenney_character_7700_binary.fbx",
        "maya_character_7500_binary.fbx",
        "blender_279_bone_radius_7400_binary.fbx",
    ],
)
def test_real_files_read_as_blender_imports_them(tmp_path, name):
    motion = read(FBX / name)
    assert blender_error(motion, FBX / name, tmp_path) < 1e-3


@pytest.mark.parametrize("units", ["cm", "m"])
@pytest.mark.parametrize("source", ["arkit", "cmu", "mixamo"])
def test_blender_plays_our_fbx_at_the_sources_positions(tmp_path, source, units):
    path = {"arkit": EXAMPLE, "cmu": CMU, "mixamo": None}[source]
    if path is None:
        path = corpus_file("mixamo/test_freebvh.bvh")
    motion = read(path)
    out = tmp_path / "take.fbx"
    motionconv.write(motion, out, units=units)
    assert blender_error(motion, out, tmp_path) < 1e-4
