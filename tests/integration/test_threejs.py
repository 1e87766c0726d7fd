"""three.js, the web's player, shows the motion our own forward kinematics gives: every
joint, every frame, within 1e-4 of the skeleton's height, for BVH and glTF outputs of the
BVH corpus and of ARKit captures."""

from __future__ import annotations

import numpy as np
import pytest

import motionconv
from motionconv import ops
from motionconv_arkit.synthetic import Performance, timestamps, write_capture

from ..support import corpus_file, corpus_files, require_module, threejs_positions

OPTIONS = {
    "nan_inf_values.bvh": {"nan": "interpolate"},
    "msvc_nan_tokens.bvh": {"nan": "interpolate"},
    "zero_frame_time.bvh": {"fps": 30},
}


def corpus_ids(files):
    return [f"{p.parent.name}/{p.name}" for p in files]


def extent(motion: motionconv.Motion) -> float:
    """The skeleton's height, or the take's extent when its rest pose is flat."""
    height = ops.skeleton_height(motion.skeleton)
    if motion.frame_count:
        pos = ops.forward_kinematics(motion)[0]
        height = max(height, float(np.ptp(pos[..., 1], axis=1).max()))
    return max(height, 1e-6)


def assert_three_plays(motion: motionconv.Motion, path, unit: float = 1.0, skip_names=()) -> None:
    """three.js positions of ``path`` (in file units: ``unit`` metres each) are ours."""
    names, got, _ = threejs_positions(path, fps=motion.fps)
    order = ops.depth_first_order(motion.skeleton)
    assert len(names) == len(order)
    ours = ops.forward_kinematics(motion)[0][:, order] / unit
    if str(path).endswith(".bvh") and motion.meta.get("bvh:up_axis") == "Z":
        ours = np.stack([ours[..., 0], -ours[..., 2], ours[..., 1]], axis=-1)  # kept Z-up
    frames = min(len(got), motion.frame_count)
    assert frames == motion.frame_count
    keep = [i for i, j in enumerate(order) if motion.skeleton.names[j] not in skip_names]
    err = np.abs(got[:frames, keep] - ours[:frames, keep]).max()
    assert err <= 1e-4 * extent(motion) / unit, f"{err:.3g} file units off"


@pytest.mark.parametrize("path", corpus_files(), ids=corpus_ids(corpus_files()))
def test_corpus_converted_to_bvh_plays_the_same_in_threejs(path, tmp_path):
    motion = motionconv.read(path, **OPTIONS.get(path.name, {}))
    if motion.frame_count == 0:
        pytest.skip("no frames")
    if len(motion.skeleton.roots) > 1:
        pytest.skip("three.js's BVHLoader reads one ROOT (docs/formats.md)")
    out = tmp_path / "out.bvh"
    motionconv.write(motion, out, safe_names=True)
    assert_three_plays(motion, out, ops.UNIT_METRES[motion.meta["units"]])


@pytest.mark.parametrize("path", corpus_files(), ids=corpus_ids(corpus_files()))
def test_corpus_converted_to_gltf_plays_the_same_in_threejs(path, tmp_path):
    require_module("pygltflib")
    motion = motionconv.read(path, **OPTIONS.get(path.name, {}))
    if motion.frame_count == 0:
        pytest.skip("no frames")
    out = tmp_path / "out.glb"
    motionconv.write(motion, out)
    assert_three_plays(motion, out)


@pytest.mark.parametrize("ext", [".bvh", ".glb"])
def test_arkit_captures_play_the_same_in_threejs(tmp_path, ext):
    if ext == ".glb":
        require_module("pygltflib")
    perf = Performance(seed=0)
    capture = write_capture(tmp_path / "c.jsonl", perf, timestamps(2.0, 60.0, jitter=0.002))
    motion = motionconv.read(capture, joints="tracked")
    out = tmp_path / f"take{ext}"
    motionconv.write(motion, out)
    assert_three_plays(motion, out)


def test_colon_names_stay_at_rest_in_threejs_unless_made_safe(tmp_path, corpus):
    """three.js cannot bind BVH tracks to names with a colon (``mixamorig:Hips``): those
    joints stay in their rest pose there. ``-w safe_names=true`` writes ``mixamorig_Hips``."""
    motion = motionconv.read(corpus_file("mixamo/test_freebvh.bvh"))
    unit = ops.UNIT_METRES[motion.meta["units"]]
    plain = tmp_path / "plain.bvh"
    motionconv.write(motion, plain)
    names, got, _ = threejs_positions(plain)
    assert all(":" in n for n in names)
    rest = ops.rest_world(motion.skeleton)[1][ops.depth_first_order(motion.skeleton)]
    # the root keeps its rest place (OFFSET 0), every joint its rest pose, in every frame
    assert np.abs(got - (rest - rest[0]) / unit).max() < 1e-3
    safe = tmp_path / "safe.bvh"
    motionconv.write(motion, safe, safe_names=True)
    assert "mixamorig_Hips" in safe.read_text()
    assert_three_plays(motion, safe, unit)
    assert motionconv.read(safe).skeleton.names[0] == "mixamorig_Hips"
