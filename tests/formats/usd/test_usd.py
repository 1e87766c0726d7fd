"""USD output checked with usd-core's own UsdSkel evaluation and validators."""

from __future__ import annotations

import subprocess
import zipfile

import numpy as np
import pytest

import motionconv
from motionconv import ops
from motionconv_arkit.synthetic import Performance, timestamps, write_capture

from ...support import (
    assert_read_error,
    assert_same_positions,
    corpus_file,
    require_module,
    with_growing_scales,
    world_positions,
)

pxr = require_module("pxr")
from pxr import Usd, UsdGeom, UsdSkel, UsdValidation  # noqa: E402

BVH_FILES = [
    "cmu-cgspeed/01_01.bvh",
    "mixamo/test_freebvh.bvh",
    "makehuman/walk1.bvh",
    "secondlife-opencollar/tilde-00_trailing_text.bvh",
    "synthetic-quirks/odd_joint_names.bvh",
    "synthetic-quirks/multiple_roots.bvh",
]


@pytest.fixture(scope="module")
def arkit_motion(tmp_path_factory):
    path = write_capture(
        tmp_path_factory.mktemp("usd") / "cap.jsonl", Performance(seed=0), timestamps(1.0, 60.0)
    )
    return motionconv.read(path, origin="world", joints="all")


def usd_world_positions(path, metres_per_unit=None) -> tuple[np.ndarray, list[str]]:
    """Joint world positions at every time code, as usd-core's UsdSkel computes them."""
    stage = Usd.Stage.Open(str(path))
    skel = next(UsdSkel.Skeleton(p) for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton))
    query = UsdSkel.Cache().GetSkelQuery(skel)
    xf_cache = UsdGeom.XformCache()
    codes = range(int(stage.GetStartTimeCode()), int(stage.GetEndTimeCode()) + 1)
    out = []
    for code in codes:
        xf_cache.SetTime(Usd.TimeCode(code))
        world = np.array(query.ComputeJointWorldTransforms(xf_cache))
        out.append(world[:, 3, :3])
    scale = metres_per_unit or UsdGeom.GetStageMetersPerUnit(stage)
    return np.array(out) * scale, [str(j) for j in query.GetJointOrder()]


def validation_errors(path) -> list[str]:
    stage = Usd.Stage.Open(str(path))
    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    errors = UsdValidation.ValidationContext(validators).Validate(stage)
    return [f"{e.GetName()}: {e.GetMessage()}" for e in errors]


@pytest.mark.parametrize("ext", [".usda", ".usdc", ".usdz"])
def test_usdskel_evaluates_arkit_motion_to_the_models_positions(tmp_path, arkit_motion, ext):
    out = tmp_path / f"take{ext}"
    motionconv.write(arkit_motion, out)
    usd_pos, joints = usd_world_positions(out)
    height = ops.skeleton_height(arkit_motion.skeleton)
    assert usd_pos.shape == (arkit_motion.frame_count, 91, 3)
    assert np.abs(usd_pos - world_positions(arkit_motion)).max() < 1e-6 * height
    assert validation_errors(out) == []


@pytest.mark.parametrize("rel", BVH_FILES)
def test_usdskel_evaluates_corpus_bvh_to_the_models_positions(tmp_path, corpus, rel):
    motion = motionconv.read(corpus_file(rel))
    out = tmp_path / "bvh.usdc"
    motionconv.write(motion, out, mesh="on")
    usd_pos, _ = usd_world_positions(out)
    height = ops.skeleton_height(motion.skeleton)
    assert np.abs(usd_pos - world_positions(motion)).max() < 1e-6 * height
    assert validation_errors(out) == []


@pytest.mark.parametrize("rel", BVH_FILES)
def test_bvh_to_usd_to_bvh_keeps_names_frames_fps_positions(tmp_path, corpus, rel):
    motion = motionconv.read(corpus_file(rel))
    motionconv.write(motion, tmp_path / "a.usda")
    via_usd = motionconv.read(tmp_path / "a.usda")
    assert via_usd.fps == motion.fps
    assert_same_positions(motion, via_usd, rel=1e-6)
    assert via_usd.skeleton.tip_parents.tolist() == motion.skeleton.tip_parents.tolist()
    motionconv.write(via_usd, tmp_path / "b.bvh")
    back = motionconv.read(tmp_path / "b.bvh", units="m")
    assert_same_positions(motion, back, rel=1e-6)
    assert back.fps == motion.fps


def test_usd_to_model_to_usd(tmp_path, arkit_motion):
    motionconv.write(arkit_motion, tmp_path / "one.usdc")
    first = motionconv.read(tmp_path / "one.usdc")
    motionconv.write(first, tmp_path / "two.usda")
    second = motionconv.read(tmp_path / "two.usda")
    assert second.skeleton.names == arkit_motion.skeleton.names
    assert second.fps == 60 and second.frame_count == arkit_motion.frame_count
    assert_same_positions(arkit_motion, second, rel=1e-6)


def test_stage_metadata_and_binding(tmp_path, arkit_motion):
    out = tmp_path / "meta.usda"
    motionconv.write(arkit_motion, out)
    stage = Usd.Stage.Open(str(out))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert stage.GetTimeCodesPerSecond() == stage.GetFramesPerSecond() == 60
    assert stage.GetStartTimeCode() == 0
    assert stage.GetEndTimeCode() == arkit_motion.frame_count - 1
    root = stage.GetDefaultPrim()
    assert root.IsA(UsdSkel.Root)
    skel = UsdSkel.Skeleton(root.GetChild("Skeleton"))
    anim_path = UsdSkel.BindingAPI(skel.GetPrim()).GetAnimationSourceRel().GetTargets()[0]
    anim = UsdSkel.Animation(stage.GetPrimAtPath(anim_path))
    for attr in (anim.GetTranslationsAttr(), anim.GetRotationsAttr()):
        assert len(attr.GetTimeSamples()) == arkit_motion.frame_count
    # Scales that never change are authored once, as the default UsdSkel reads at any time.
    scales = anim.GetScalesAttr()
    assert scales.GetTimeSamples() == [] and len(scales.Get()) == arkit_motion.skeleton.joint_count
    query = UsdSkel.Cache().GetSkelQuery(skel)
    assert len(query.GetAnimQuery().GetJointTransformTimeSamples()) == arkit_motion.frame_count
    assert skel.GetRestTransformsAttr().Get() and skel.GetBindTransformsAttr().Get()


def test_invalid_joint_names_become_valid_paths_and_come_back(tmp_path, corpus):
    motion = motionconv.read(corpus / "synthetic-quirks" / "odd_joint_names.bvh")
    out = tmp_path / "names.usda"
    motionconv.write(motion, out)
    stage = Usd.Stage.Open(str(out))
    skel = next(UsdSkel.Skeleton(p) for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton))
    for path in skel.GetJointsAttr().Get():
        for part in str(path).split("/"):
            assert part.replace("_", "a").isalnum() and part.isascii() and not part[0].isdigit()
    assert motionconv.read(out).skeleton.names == motion.skeleton.names
    mixamo = motionconv.read(corpus_file("mixamo/test_freebvh.bvh"))
    motionconv.write(mixamo, tmp_path / "mixamo.usda")
    assert "mixamorig_x003A_Hips" in (tmp_path / "mixamo.usda").read_text()
    assert motionconv.read(tmp_path / "mixamo.usda").skeleton.names == mixamo.skeleton.names


@pytest.mark.parametrize("fps", [30000 / 1001, 24.0, 120.0, 47.3])
def test_frame_rate_is_exact(tmp_path, arkit_motion, fps):
    motion = arkit_motion.replace(fps=fps)
    motionconv.write(motion, tmp_path / "fps.usdc")
    stage = Usd.Stage.Open(str(tmp_path / "fps.usdc"))
    assert stage.GetTimeCodesPerSecond() == fps
    assert motionconv.read(tmp_path / "fps.usdc").fps == fps


def test_units_option_and_z_up_stages(tmp_path, arkit_motion):
    motionconv.write(arkit_motion, tmp_path / "cm.usda", units="cm")
    stage = Usd.Stage.Open(str(tmp_path / "cm.usda"))
    assert UsdGeom.GetStageMetersPerUnit(stage) == 0.01
    usd_pos, _ = usd_world_positions(tmp_path / "cm.usda")
    assert np.abs(usd_pos - world_positions(arkit_motion)).max() < 1e-5
    assert_same_positions(arkit_motion, motionconv.read(tmp_path / "cm.usda"), rel=1e-6)
    # A Z-up stage holding the same performance reads back as the Y-up original.
    z_up = ops.convert_up_axis(arkit_motion, "Y", "Z")
    motionconv.write(z_up, tmp_path / "z.usda")
    stage = Usd.Stage.Open(str(tmp_path / "z.usda"))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    stage.Save()
    back = motionconv.read(tmp_path / "z.usda")
    assert back.meta["usd:up_axis"] == "Z"
    assert np.abs(world_positions(back) - world_positions(arkit_motion)).max() < 1e-6


def test_usdz_is_an_arkit_package_with_a_mesh_that_follows_the_skeleton(tmp_path, arkit_motion):
    out = tmp_path / "figure.usdz"
    motionconv.write(arkit_motion, out)
    with zipfile.ZipFile(out) as zf:
        infos = zf.infolist()
        assert infos[0].filename.endswith(".usdc")
        assert all(i.compress_type == zipfile.ZIP_STORED for i in infos)
    with open(out, "rb") as fh:
        data = fh.read()
    for info in infos:  # Apple's rule: every file's data 64-byte aligned
        name_len = int.from_bytes(data[info.header_offset + 26 : info.header_offset + 28], "little")
        extra_len = int.from_bytes(
            data[info.header_offset + 28 : info.header_offset + 30], "little"
        )
        assert (info.header_offset + 30 + name_len + extra_len) % 64 == 0
    assert validation_errors(out) == []
    stage = Usd.Stage.Open(str(out))
    mesh = next(p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh))
    cache = UsdSkel.Cache()
    root = UsdSkel.Root(stage.GetDefaultPrim())
    cache.Populate(root, Usd.TraverseInstanceProxies())
    skinning = cache.GetSkinningQuery(mesh)
    assert skinning and skinning.HasJointInfluences()
    skel_query = cache.GetSkelQuery(UsdSkel.Skeleton(stage.GetDefaultPrim().GetChild("Skeleton")))
    rest = np.array(UsdGeom.Mesh(mesh).GetPointsAttr().Get())
    indices = np.array(skinning.GetJointIndicesPrimvar().Get())
    frame = arkit_motion.frame_count // 2
    xforms = skel_query.ComputeSkinningTransforms(Usd.TimeCode(frame))
    points = UsdGeom.Mesh(mesh).GetPointsAttr().Get()
    assert skinning.ComputeSkinnedPoints(xforms, points, Usd.TimeCode(frame))
    skinned = np.array(points)
    # Rigid binding: each vertex moves with its joint (world now x inverse of world at rest).
    _, rest_pos = ops.rest_world(arkit_motion.skeleton)
    pos, wrot = ops.forward_kinematics(arkit_motion)
    rest_rot, _ = ops.rest_world(arkit_motion.skeleton)
    rel = motionconv.rotations.quat_multiply(
        wrot[frame, indices], motionconv.rotations.quat_conjugate(rest_rot[indices])
    )
    expected = pos[frame, indices] + motionconv.rotations.quat_apply(rel, rest - rest_pos[indices])
    assert np.abs(skinned - expected).max() < 1e-5
    assert np.ptp(skinned, axis=0).max() > 0.5  # a visible, person-sized figure


def test_mesh_option(tmp_path, arkit_motion):
    motionconv.write(arkit_motion, tmp_path / "no.usdz", mesh="off")
    motionconv.write(arkit_motion, tmp_path / "yes.usda", mesh="on")
    motionconv.write(arkit_motion, tmp_path / "default.usda")
    stages = {
        name: Usd.Stage.Open(str(tmp_path / name))
        for name in ("no.usdz", "yes.usda", "default.usda")
    }
    meshes = {
        name: any(p.IsA(UsdGeom.Mesh) for p in stage.Traverse()) for name, stage in stages.items()
    }
    assert meshes == {"no.usdz": False, "yes.usda": True, "default.usda": False}
    assert validation_errors(tmp_path / "yes.usda") == []


def test_reader_errors(tmp_path):
    assert_read_error(tmp_path / "empty.usda", "#usda 1.0\n", match="no UsdSkel Skeleton")
    assert_read_error(
        tmp_path / "broken.usda", "#usda 1.0\ndef Xform {{{\n", match="usd-core cannot open it"
    )


def test_motion2usd_console_script(tmp_path, corpus):
    from motionconv_usd.cli import main

    out = tmp_path / "walk.usdz"
    assert main([str(corpus / "bvh-toolbox" / "walk01.bvh"), str(out), "-q"]) == 0
    assert validation_errors(out) == []


def test_animated_scales_are_time_sampled_and_read_back(tmp_path, arkit_motion):
    motion = with_growing_scales(arkit_motion)
    frames, grow = motion.frame_count, motion.scales
    out = tmp_path / "scaled.usdc"
    motionconv.write(motion, out)
    stage = Usd.Stage.Open(str(out))
    anim = next(UsdSkel.Animation(p) for p in stage.Traverse() if p.IsA(UsdSkel.Animation))
    assert len(anim.GetScalesAttr().GetTimeSamples()) == frames
    back = motionconv.read(out)
    assert back.scales is not None
    np.testing.assert_allclose(back.scales, grow, atol=2e-3)  # stored as half floats
    assert validation_errors(out) == []


@pytest.fixture
def full_disk(tmp_path):
    """A 64 kB tmpfs: writes of a real take fill it."""
    folder = tmp_path / "tiny"
    folder.mkdir()
    mount = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(folder)], capture_output=True
    )
    if mount.returncode:
        pytest.skip("cannot mount a tmpfs here (needs root)")
    yield folder
    subprocess.run(["umount", str(folder)], check=False)


@pytest.mark.parametrize("ext", [".usdc", ".usda", ".usdz"])
def test_a_full_disk_is_one_line_naming_the_output_and_leaves_nothing(
    full_disk, corpus, ext, capsys
):
    from motionconv.commands.main import main

    out = full_disk / f"take{ext}"
    assert main(["convert", str(corpus / "cmu-cgspeed" / "01_01.bvh"), str(out), "-q"]) == 1
    err = [ln for ln in capsys.readouterr().err.splitlines() if "warning" not in ln]
    assert err == [f"motionconv: error: {out}: cannot write: No space left on device"]
    assert list(full_disk.iterdir()) == []
