"""FBX written by us, read back by us and played by three.js's FBXLoader: the same joint
world positions, frame for frame, for BVH (every rotation order, Z-up, joints with
position channels), ARKit and glTF sources, in centimetres and metres, at 24 to 120 fps."""

from __future__ import annotations

import numpy as np
import pytest

import motionconv
from motionconv import ops
from motionconv_fbx.cli import main as motion2fbx

from ...support import (
    CORPUS,
    EXAMPLE,
    assert_same_positions,
    corpus_file,
    figure_distance,
    first_frames,
    posed_figure,
    read,
    threejs_play,
    threejs_positions,
    world_positions,
)

SOURCES = {
    "cmu (ZXY, cmu units)": CORPUS / "cmu-cgspeed" / "01_01.bvh",
    "Boxing_Toes (ZXY, 100 fps)": CORPUS / "assimp-testmodels" / "Boxing_Toes.bvh",
    "makehuman (Z up, decimetres)": CORPUS / "makehuman" / "walk1.bvh",
    "blender export (XYZ)": CORPUS / "blender-export-usdbvhanim" / "test_bvh.bvh",
    "a moving joint under a still root": CORPUS
    / "synthetic-quirks"
    / "blender_dummy_root_channels0.bvh",
    "stretching joints": CORPUS / "deep-motion-editing" / "example.bvh",
    "arkit capture": EXAMPLE,
}


def source(name: str) -> motionconv.Motion:
    motion = first_frames(read(SOURCES[name]), 240)
    if name == "stretching joints":  # every joint's translation moves: channels of its own
        wave = 1 + 0.2 * np.sin(np.arange(motion.frame_count) / 7.0)[:, None, None]
        motion = motion.replace(translations=motion.translations * wave)
    return motion


@pytest.mark.parametrize("name", sorted(SOURCES))
@pytest.mark.parametrize("units", ["cm", "m"])
def test_our_reader_gives_every_position_back(tmp_path, name, units):
    motion = source(name)
    out = tmp_path / "take.fbx"
    motionconv.write(motion, out, units=units)
    back = read(out)
    assert back.fps == motion.fps
    assert back.meta["fbx:unit_scale_factor"] == (1.0 if units == "cm" else 100.0)
    assert_same_positions(motion, back, rel=1e-6)


@pytest.mark.parametrize("fps", [24.0, 25.0, 30.0, 50.0, 60.0, 120.0, 29.97002997002997, 37.5])
def test_frame_rates_and_times_are_exact(tmp_path, fps):
    motion = ops.resample(first_frames(read(SOURCES["cmu (ZXY, cmu units)"]), 120), fps)
    out = tmp_path / "rate.fbx"
    motionconv.write(motion, out, mesh=False)
    back = read(out)
    assert back.fps == pytest.approx(fps, rel=1e-12) and back.frame_count == motion.frame_count
    assert np.allclose(back.frame_times(), motion.frame_times(), atol=1e-9)
    assert_same_positions(motion, back, rel=1e-6)


def test_each_joint_keeps_its_rotation_order(tmp_path):
    motion = source("Boxing_Toes (ZXY, 100 fps)")
    orders = motion.meta["rotation_orders"]
    assert set(orders.values()) == {"ZXY"}
    motionconv.write(motion, tmp_path / "b.fbx")
    back = read(tmp_path / "b.fbx")
    assert back.meta["rotation_orders"] == orders
    motionconv.write(back, tmp_path / "b.bvh")  # and a BVH written from it has them too
    channels = read(tmp_path / "b.bvh").meta["bvh:channels"]
    assert all(c[-3:] == ["Zrotation", "Xrotation", "Yrotation"] for c in channels.values())


def test_a_gltf_source_round_trips(tmp_path):
    motion = source("arkit capture")
    motionconv.write(motion, tmp_path / "a.glb", mesh=False)
    gltf = read(tmp_path / "a.glb")
    motionconv.write(gltf, tmp_path / "a.fbx")
    assert_same_positions(gltf, read(tmp_path / "a.fbx"), rel=1e-6)


@pytest.mark.parametrize("name", sorted(SOURCES))
def test_threejs_plays_what_we_wrote(tmp_path, name):
    motion = source(name)
    out = tmp_path / "play.fbx"
    motionconv.write(motion, out, units="m")
    shown = threejs_play(out, motion.fps, skin=True)
    names, played = shown.names, shown.positions
    # three.js shows the file's own units (here metres) and ignores UnitScaleFactor
    ours = world_positions(motion)[:, [motion.skeleton.index(n) for n in names]]
    assert sorted(names) == sorted(motion.skeleton.names)
    assert len(played) == motion.frame_count
    height = ops.skeleton_height(motion.skeleton)
    assert np.abs(played - ours).max() <= 1e-4 * height
    # and the figure is bound to the joints: three.js deforms it where they carry it
    assert shown.skin_frames, "three.js shows no skinned mesh"
    expected = posed_figure(motion, shown.skin_frames)
    for k in range(len(shown.skin_frames)):
        assert figure_distance(shown.skin_vertices[k], expected[k]) <= 1e-4 * height


def test_the_skeleton_alone_and_the_console_script(tmp_path, capsys):
    out = tmp_path / "walk.fbx"
    assert motion2fbx([str(SOURCES["blender export (XYZ)"]), str(out), "--no-mesh"]) == 0
    assert f"{out}: " in capsys.readouterr().err
    data = out.read_bytes()
    assert data.startswith(b"Kaydara FBX Binary  \x00\x1a\x00") and b"Geometry" not in data
    with_mesh = tmp_path / "figure.fbx"
    assert motion2fbx([str(SOURCES["blender export (XYZ)"]), str(with_mesh)]) == 0
    blob = with_mesh.read_bytes()
    for part in (b"Geometry", b"Cluster", b"BindPose", b"Skin"):
        assert part in blob
    assert read(with_mesh).skeleton.names == read(out).skeleton.names


def test_the_file_ends_as_autodesks_sdk_lays_it_out(tmp_path):
    out = tmp_path / "x.fbx"
    motionconv.write(source("arkit capture"), out, mesh=False)
    data = out.read_bytes()
    assert int.from_bytes(data[23:27], "little") == 7400
    assert data.endswith(bytes.fromhex("f85a8c6adef5d97eece90ce3758f290b"))
    assert data[-140:-136] == (7400).to_bytes(4, "little") and data[-136:-16] == bytes(120)
    code = bytes.fromhex("fabcab09d0c8d466b176fb831cf7267e")
    at = data.rindex(code)
    assert (at + 16 + (16 - (at + 16) % 16 or 16)) % 16 == 0  # padded to 16 bytes
    assert b"1970-01-01 10:00:00:000" in data and bytes.fromhex("28b32aebb624ccc2") in data


def test_fbx_in_batches_previews_and_as_a_rig(tmp_path, capsys):
    from motionconv.commands.main import main

    src = tmp_path / "in"
    src.mkdir()
    for name in ("cmu (ZXY, cmu units)", "blender export (XYZ)"):
        motionconv.write(source(name), src / (name.split()[0] + ".bvh"))
    assert main(["convert", str(src), "--to", "fbx", "--out-dir", str(tmp_path / "out")]) == 0
    outs = sorted((tmp_path / "out").glob("*.fbx"))
    assert [p.stem for p in outs] == ["blender", "cmu"]
    assert main(["preview", str(outs[1]), "-o", str(tmp_path / "cmu.png")]) == 0
    assert (tmp_path / "cmu.png").stat().st_size > 1000
    rig = tmp_path / "rig.fbx"
    motionconv.write(read(CORPUS / "bvh-toolbox" / "walk01.bvh"), rig)
    on_rig = tmp_path / "on_rig.bvh"
    assert main(["convert", str(SOURCES["arkit capture"]), str(on_rig), "-w", f"rig={rig}"]) == 0
    assert read(on_rig).skeleton.names == read(rig).skeleton.names


def test_a_mixamo_bvh_with_its_namespace_plays_in_threejs(tmp_path):
    motion = read(corpus_file("mixamo/test_freebvh.bvh"))  # the shared corpus only
    out = tmp_path / "mixamo.fbx"
    motionconv.write(motion, out)
    assert_same_positions(motion, read(out), rel=1e-6)
    names, played, _ = threejs_positions(out, motion.fps)
    # three.js drops the namespace's colon from node names; the tracks still bind
    by_plain = {n.replace(":", ""): n for n in motion.skeleton.names}
    ours = world_positions(motion)[:, [motion.skeleton.index(by_plain[n]) for n in names]]
    height = ops.skeleton_height(motion.skeleton)
    assert np.abs(played / 100 - ours).max() <= 1e-4 * height  # centimetres in the file
