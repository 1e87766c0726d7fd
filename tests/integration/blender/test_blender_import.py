"""Opt-in: Blender's own BVH importer opens our files at the original joint positions.

Needs a Python with Blender's module (``pip install bpy==5.0.1`` on Python 3.11); run
with ``MOTIONCONV_BLENDER_PYTHON=/path/to/that/python pytest tests/integration/blender``.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import motionconv
from motionconv import ops

from ...support import corpus_file, corpus_files

BLENDER_PYTHON = os.environ.get("MOTIONCONV_BLENDER_PYTHON")
pytestmark = [
    pytest.mark.blender,
    pytest.mark.skipif(not BLENDER_PYTHON, reason="set MOTIONCONV_BLENDER_PYTHON"),
]
SCRIPT = Path(__file__).with_name("bone_heads.py")
ALL_CORPUS = [f"{p.parent.name}/{p.name}" for p in corpus_files()]
OPTIONS = {
    "nan_inf_values.bvh": {"nan": "interpolate"},
    "msvc_nan_tokens.bvh": {"nan": "interpolate"},
    "zero_frame_time.bvh": {"fps": 30},
}


def blender_bone_heads(
    bvh: Path, tmp_path: Path, up: str = "Y"
) -> tuple[list[str], np.ndarray, float]:
    out = tmp_path / "heads.npz"
    subprocess.run(
        [BLENDER_PYTHON, str(SCRIPT), str(bvh), str(out), "", up],
        check=True,
        capture_output=True,
        timeout=300,
    )
    data = np.load(out)
    return list(data["names"]), data["heads"], float(data["fps"])


def blender_axes(p: np.ndarray) -> np.ndarray:
    """Our +Y-up positions as Blender's importer places them (+Z up)."""
    return np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)


def compare(source: motionconv.Motion, bvh: Path, tmp_path: Path, units: str) -> float:
    # A Z-up source is written Z-up: imported with Blender's up-axis setting for such
    # files, its bones land where a Y-up file's would after the default conversion.
    names, heads, fps = blender_bone_heads(bvh, tmp_path, source.meta.get("bvh:up_axis", "Y"))
    ours = blender_axes(ops.forward_kinematics(source)[0] / ops.UNIT_METRES[units])
    # Blender turns spaces in bone names into underscores.
    ours_names = [n.replace(" ", "_") for n in source.skeleton.names]
    idx = [ours_names.index(n) for n in names]
    frames = min(len(heads), source.frame_count)
    assert frames >= min(source.frame_count, 250)
    assert abs(fps - source.fps) < 1e-3 * source.fps
    height = ops.skeleton_height(source.skeleton) / ops.UNIT_METRES[units]
    return float(np.abs(heads[:frames] - ours[:frames][:, idx]).max() / height)


@pytest.mark.parametrize(
    "rel",
    ALL_CORPUS
    or [
        "bvh-toolbox/walk01.bvh",
        "mixamo/test_freebvh.bvh",
        "makehuman/walk1.bvh",
        "secondlife-opencollar/StiffNeck.bvh",
        "cmu-cgspeed/01_01.bvh",
    ],
)
def test_blender_opens_converted_corpus_files_at_the_original_positions(rel, corpus, tmp_path):
    source = motionconv.read(corpus_file(rel), **OPTIONS.get(Path(rel).name, {}))
    if source.frame_count == 0:
        pytest.skip("no frames to compare")
    out = tmp_path / "out.bvh"
    motionconv.write(source, out)
    assert compare(source, out, tmp_path, source.meta["units"]) < 1e-5


def test_blender_plays_an_arkit_conversion_at_the_true_positions(tmp_path):
    from motionconv_arkit.synthetic import Performance, timestamps, write_capture

    perf = Performance(seed=0)
    times = timestamps(2.0, 60.0)
    capture = write_capture(tmp_path / "cap.jsonl", perf, times)
    out = tmp_path / "arkit.bvh"
    motionconv.convert(capture, out, read_options={"origin": "world", "joints": "tracked"})
    names, heads, fps = blender_bone_heads(out, tmp_path)
    assert fps == 60
    motion = motionconv.read(out)
    grid = times[0] + np.arange(motion.frame_count) / 60
    truth = perf.world_positions(grid)
    idx = [perf.names.index(n) for n in names]
    frames = min(len(heads), len(grid))
    err = np.abs(heads[:frames] - blender_axes(truth[:frames][:, idx])).max()
    assert err < 1e-4  # metres: a tenth of a millimetre, with Blender's float32


@pytest.mark.parametrize("ext", [".usdc", ".usdz"])
def test_blender_plays_our_usd_armature(tmp_path, corpus, ext):
    pytest.importorskip("pxr")
    source = motionconv.read(corpus / "bvh-toolbox" / "walk01.bvh")
    out = tmp_path / f"walk{ext}"
    motionconv.write(source, out)
    names, heads, _ = blender_bone_heads(out, tmp_path)
    ours = blender_axes(ops.forward_kinematics(source)[0])
    idx = [source.skeleton.names.index(n) for n in names]
    assert len(heads) >= source.frame_count
    height = ops.skeleton_height(source.skeleton)
    assert np.abs(heads[: source.frame_count] - ours[:, idx]).max() < 1e-5 * height


@pytest.mark.parametrize("ext", [".glb", ".gltf"])
def test_blender_builds_an_armature_from_our_gltf_following_the_true_positions(tmp_path, ext):
    pytest.importorskip("pygltflib")
    from motionconv_arkit.synthetic import Performance, timestamps, write_capture

    perf = Performance(seed=0)
    times = timestamps(2.0, 60.0)
    capture = write_capture(tmp_path / "cap.jsonl", perf, times)
    out = tmp_path / f"take{ext}"
    motionconv.convert(capture, out, read_options={"origin": "world"})
    data = tmp_path / "heads.npz"
    subprocess.run(
        [BLENDER_PYTHON, str(SCRIPT), str(out), str(data), "60"],
        check=True,
        capture_output=True,
        timeout=300,
    )
    result = np.load(data)
    names, heads = list(result["names"]), result["heads"]
    truth = blender_axes(perf.world_positions(times))
    idx = [perf.names.index(n) for n in names]
    assert len(heads) == len(times)
    assert np.abs(heads - truth[:, idx]).max() < 1e-4


def rigid_fit_residuals(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances (N,) from points ``a`` to ``b`` (N, 3) after one best rotation and shift."""
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return np.linalg.norm((a - ca) @ r.T + cb - b, axis=1)


@pytest.mark.parametrize("version", ["1.3", "1.4"])
def test_blender_puts_a_motcap_takes_recorded_joints_on_their_positions(tmp_path, version):
    """``arkit2bvh motcap.json take.bvh --ground off`` (floor origin, 28 joints): in
    Blender the 15 recorded joints lie on the recorded world positions after one rigid
    alignment of the whole take."""
    from motionconv_arkit.cli import main as arkit2bvh
    from motionconv_arkit.synthetic import Performance
    from motionconv_arkit.synthetic_takes import write_motcap

    from ...support import RECORDED, first_of_each_frame, recorded_world

    take_path = tmp_path / "motcap.json"
    take = write_motcap(
        take_path, Performance(seed=0, hips_still=True, hinges=True), 20.0, version=version
    )
    out = tmp_path / "take.bvh"
    # as the app recorded it: grounding (the default) would move the figure
    assert arkit2bvh([str(take_path), str(out), "--ground", "off"]) == 0
    names, heads, fps = blender_bone_heads(out, tmp_path)
    assert fps == 24
    count = len(take.times) if take.frames is None else take.frames[-1] + 1
    assert len(heads) >= count  # the importer's scene range may end one frame later
    heads = heads[:count]
    samples = np.arange(count) if take.frames is None else first_of_each_frame(take.frames, count)
    recorded = blender_axes(recorded_world(take_path)[samples])
    ours = heads[:, [names.index(n) for n in RECORDED]]
    err = rigid_fit_residuals(ours.reshape(-1, 3), recorded.reshape(-1, 3))
    print(
        f"motcap {version}: median {np.median(err) * 1000:.4f} mm, p99 "
        f"{np.percentile(err, 99) * 1000:.4f} mm, max {err.max() * 1000:.4f} mm"
    )
    assert np.median(err) < 1e-3 and np.percentile(err, 99) < 5e-3, (
        f"median {np.median(err) * 1000:.3f} mm, p99 {np.percentile(err, 99) * 1000:.3f} mm"
    )


@pytest.mark.parametrize("rel", ALL_CORPUS or ["bvh-toolbox/walk01.bvh"])
def test_blender_plays_corpus_files_converted_to_gltf_at_our_positions(rel, corpus, tmp_path):
    """The same check as three.js's (tests/core/test_threejs.py), in Blender's glTF importer."""
    pytest.importorskip("pygltflib")
    source = motionconv.read(corpus_file(rel), **OPTIONS.get(Path(rel).name, {}))
    if source.frame_count < 2:
        pytest.skip("Blender imports no animation from fewer than two frames")
    out = tmp_path / "out.glb"
    motionconv.write(source, out)
    data = tmp_path / "heads.npz"
    subprocess.run(
        [BLENDER_PYTHON, str(SCRIPT), str(out), str(data), repr(source.fps)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    result = np.load(data)
    names, heads = list(result["names"]), result["heads"]
    ours = blender_axes(ops.forward_kinematics(source)[0])
    idx = [source.skeleton.names.index(n) for n in names]
    assert len(heads) >= source.frame_count
    height = ops.skeleton_height(source.skeleton)
    err = np.abs(heads[: source.frame_count] - ours[:, idx]).max()
    assert err < 1e-4 * height, f"{err:.3g} m"


@pytest.mark.parametrize("source_rel", ["arkit", "cmu-cgspeed/01_01.bvh"])
def test_blender_plays_a_retargeted_take_in_the_sources_bone_directions(source_rel, tmp_path):
    """Retarget onto the Mixamo rig; Blender's importer, not our reader, opens the result:
    every role-chain bone points where the source's does (2 degrees), every frame."""
    from ...support import EXAMPLE, MIXAMO_SHARED, first_frames, played_bone_angles, read

    rig = corpus_file(MIXAMO_SHARED)
    if source_rel == "arkit":
        source = read(EXAMPLE)
    else:
        source = first_frames(read(corpus_file(source_rel)), 600)
    out = tmp_path / "on_mixamo.bvh"
    motionconv.write(source, out, rig=str(rig), ik=False)  # bone directions alone
    names, heads, _ = blender_bone_heads(out, tmp_path)
    assert len(heads) >= source.frame_count
    ours = np.stack([heads[..., 0], heads[..., 2], -heads[..., 1]], axis=-1)  # Blender's Z-up
    angles = played_bone_angles(source, read(rig).skeleton, names, ours)
    assert len(angles) >= 11 and max(angles.values()) < 2.0, angles


@pytest.mark.parametrize(
    "source_rel", ["assimp-testmodels/Boxing_Toes.bvh", "cmu-cgspeed/01_01.bvh"]
)
def test_blender_plays_planted_feet_where_we_put_them(source_rel, tmp_path):
    """Retarget with planted feet (leg IK) onto the Mixamo-named rig: Blender's importer
    puts every bone head, the feet included, where our forward kinematics does."""
    from ...support import MIXAMO_NAMED, first_frames, plant_slides, read

    source = first_frames(read(corpus_file(source_rel)), 600)
    out = tmp_path / "planted.bvh"
    motionconv.write(source, out, rig=str(MIXAMO_NAMED))
    ours = motionconv.read(out)
    assert compare(ours, out, tmp_path, ours.meta["units"]) < 1e-5
    assert len(plant_slides(source, ours)) > 0  # there were plants to keep


def test_blender_plays_a_grounded_capture_with_its_feet_where_we_put_them(tmp_path):
    """The example capture, grounded (the command line's default): Blender's importer puts
    every bone head, the planted feet included, where our forward kinematics does."""
    from motionconv.commands.main import main

    from ...support import EXAMPLE

    out = tmp_path / "grounded.bvh"
    assert main(["-q", "convert", str(EXAMPLE), str(out), "--ground", "on"]) == 0
    ours = motionconv.read(out)
    assert motionconv.ground(motionconv.read(EXAMPLE))[1].contacts > 0
    assert compare(ours, out, tmp_path, ours.meta["units"]) < 1e-5
