"""glTF output checked with the Khronos glTF-Validator and by reading it back."""

from __future__ import annotations

import json
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

import motionconv
from motionconv import ops
from motionconv_arkit.synthetic import Performance, timestamps, write_capture

from ...support import (
    NODE_DIR,
    assert_read_error,
    assert_same_positions,
    corpus_files,
    require,
    require_module,
    with_growing_scales,
)

pygltflib = require_module("pygltflib")


def validate(paths: list[Path]) -> list[dict]:
    """Khronos glTF-Validator reports, one per file (one Node.js run for all)."""
    node = require("gltf-validator")
    out = subprocess.run(
        [node, str(NODE_DIR / "validate.mjs"), *map(str, paths)],
        capture_output=True,
        text=True,
        check=True,
        timeout=300,
    )
    return json.loads(out.stdout)


def problems(report: dict) -> list[str]:
    issues = report["issues"]
    return [
        f"{m['code']} {m.get('pointer', '')}: {m['message']}"
        for m in issues["messages"]
        if m["severity"] <= 1
    ]  # 0 error, 1 warning


@pytest.fixture(scope="module")
def arkit_motion(tmp_path_factory):
    path = write_capture(
        tmp_path_factory.mktemp("gltf") / "cap.jsonl",
        Performance(seed=0),
        timestamps(1.0, 60.0, jitter=0.002),
    )
    return motionconv.read(path, origin="world", joints="all")


def test_arkit_outputs_pass_the_validator_and_read_back(tmp_path, arkit_motion):
    outs = [
        tmp_path / "a.glb",
        tmp_path / "a.gltf",
        tmp_path / "embedded.gltf",
        tmp_path / "nomesh.glb",
    ]
    motionconv.write(arkit_motion, outs[0])
    motionconv.write(arkit_motion, outs[1])
    motionconv.write(arkit_motion, outs[2], embed=True)
    motionconv.write(arkit_motion, outs[3], mesh=False)
    assert (tmp_path / "a.bin").is_file() and not (tmp_path / "embedded.bin").exists()
    for out, report in zip(outs, validate(outs)):
        assert problems(report) == [], out.name
        back = motionconv.read(out)
        assert back.fps == arkit_motion.fps
        assert_same_positions(arkit_motion, back, rel=1e-6)
    assert not list(tmp_path.glob(".*"))  # no temporary files left


def test_corpus_bvh_outputs_pass_the_validator_and_keep_positions(tmp_path):
    outs, sources = [], []
    for i, path in enumerate(corpus_files()):
        options = {"nan": "interpolate"} if "nan" in path.name else {}
        if path.name == "zero_frame_time.bvh":
            options = {"fps": 30}
        motion = motionconv.read(path, **options)
        out = tmp_path / f"{i:02d}_{path.stem}.glb"
        motionconv.write(motion, out)
        outs.append(out)
        sources.append(motion)
    for out, motion, report in zip(outs, sources, validate(outs)):
        assert problems(report) == [], out.name
        assert report["info"]["hasSkins"] and report["info"]["animationCount"] == (
            1 if motion.frame_count else 0
        )
        back = motionconv.read(out)
        assert back.fps == motion.fps
        assert_same_positions(motion, back, rel=1e-6)


def load(path: Path):
    gltf = pygltflib.GLTF2().load(str(path))
    blob = gltf.binary_blob()

    def accessor(i):
        acc = gltf.accessors[i]
        view = gltf.bufferViews[acc.bufferView]
        width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[acc.type]
        data = np.frombuffer(
            blob,
            dtype=np.float32,
            count=acc.count * width,
            offset=view.byteOffset + (acc.byteOffset or 0),
        )
        return data.reshape(acc.count, width)

    return gltf, accessor


def test_document_structure(tmp_path, arkit_motion):
    out = tmp_path / "s.glb"
    motionconv.write(arkit_motion, out)
    gltf, accessor = load(out)
    anim = gltf.animations[0]
    frames = arkit_motion.frame_count
    # Times start at 0 and are exactly k / fps (as float32).
    times = accessor(anim.samplers[0].input)[:, 0]
    np.testing.assert_array_equal(times, (np.arange(frames) / 60).astype(np.float32))
    assert {s.interpolation for s in anim.samplers} == {"LINEAR"}
    animated = {c.target.node for c in anim.channels}
    assert all(gltf.nodes[n].matrix is None for n in animated)
    paths = [(c.target.node, c.target.path) for c in anim.channels]
    assert sum(p == "rotation" for _, p in paths) == 91
    assert [n for n, p in paths if p == "translation"] == [0]  # only the root moves
    assert not any(p == "scale" for _, p in paths)
    rotations = accessor(anim.samplers[0].output)
    np.testing.assert_allclose(np.linalg.norm(rotations, axis=1), 1, atol=1e-6)
    assert (np.sum(rotations[1:] * rotations[:-1], axis=1) > 0).all()
    # The skinned mesh is at the scene root, not under a joint.
    mesh_node = next(i for i, n in enumerate(gltf.nodes) if n.mesh is not None)
    assert mesh_node in gltf.scenes[0].nodes and gltf.nodes[mesh_node].skin == 0
    assert all(mesh_node not in (n.children or []) for n in gltf.nodes)
    # Inverse bind matrices invert the rest pose's world matrices.
    ibm = accessor(gltf.skins[0].inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
    rest_r, rest_p = ops.rest_world(arkit_motion.skeleton)
    world = np.zeros((91, 4, 4))
    world[:, :3, :3] = motionconv.rotations.quat_to_matrix(rest_r)
    world[:, :3, 3] = rest_p
    world[:, 3, 3] = 1
    np.testing.assert_allclose(ibm @ world, np.broadcast_to(np.eye(4), (91, 4, 4)), atol=1e-5)
    assert gltf.extras["motionconv"]["fps"] == 60
    assert [n.name for n in gltf.nodes[:91]] == list(arkit_motion.skeleton.names)


def test_names_are_kept_verbatim(tmp_path, corpus):
    motion = motionconv.read(corpus / "synthetic-quirks" / "odd_joint_names.bvh")
    motionconv.write(motion, tmp_path / "n.gltf")
    assert motionconv.read(tmp_path / "n.gltf").skeleton.names == motion.skeleton.names


def _rewrite(path: Path, out: Path, edit) -> None:
    gltf = pygltflib.GLTF2().load(str(path))
    blob = gltf.binary_blob()
    edit(gltf)
    gltf.set_binary_blob(blob)
    gltf.save_binary(str(out))


def test_fps_is_inferred_without_our_extras(tmp_path, arkit_motion):
    motionconv.write(arkit_motion, tmp_path / "x.glb")

    def drop_extras(g):
        g.extras = {}

    _rewrite(tmp_path / "x.glb", tmp_path / "plain.glb", drop_extras)
    back = motionconv.read(tmp_path / "plain.glb")
    assert back.fps == 60
    assert_same_positions(arkit_motion, back, rel=1e-6)


def test_step_samplers(tmp_path, arkit_motion):
    motionconv.write(arkit_motion, tmp_path / "x.glb")

    def to_step(g):
        for s in g.animations[0].samplers:
            s.interpolation = "STEP"

    _rewrite(tmp_path / "x.glb", tmp_path / "step.glb", to_step)
    back = motionconv.read(tmp_path / "step.glb")
    assert_same_positions(arkit_motion, back, rel=1e-6)  # keys sit exactly on the frames


def test_cubicspline_samplers_are_read_at_their_keys(tmp_path, arkit_motion):
    motionconv.write(arkit_motion, tmp_path / "x.glb")
    gltf = pygltflib.GLTF2().load(str(tmp_path / "x.glb"))
    blob = bytearray(gltf.binary_blob())
    for sampler in gltf.animations[0].samplers:
        acc = gltf.accessors[sampler.output]
        view = gltf.bufferViews[acc.bufferView]
        width = 4 if acc.type == "VEC4" else 3
        values = np.frombuffer(bytes(blob), np.float32, acc.count * width, view.byteOffset).reshape(
            -1, width
        )
        spline = np.stack([np.zeros_like(values), values, np.zeros_like(values)], 1)
        raw = spline.astype(np.float32).tobytes()
        offset = len(blob)
        blob += raw
        gltf.bufferViews.append(
            pygltflib.BufferView(buffer=0, byteOffset=offset, byteLength=len(raw))
        )
        gltf.accessors.append(
            pygltflib.Accessor(
                bufferView=len(gltf.bufferViews) - 1,
                componentType=5126,
                count=acc.count * 3,
                type=acc.type,
            )
        )
        sampler.output = len(gltf.accessors) - 1
        sampler.interpolation = "CUBICSPLINE"
    gltf.buffers[0].byteLength = len(blob)
    gltf.set_binary_blob(bytes(blob))
    gltf.save_binary(str(tmp_path / "cubic.glb"))
    with pytest.warns(motionconv.MotionConvWarning, match="CUBICSPLINE"):
        back = motionconv.read(tmp_path / "cubic.glb")
    assert_same_positions(arkit_motion, back, rel=1e-6)


def test_glb_container_layout(tmp_path, arkit_motion):
    out = tmp_path / "c.glb"
    motionconv.write(arkit_motion, out)
    data = out.read_bytes()
    magic, version, length = struct.unpack("<4sII", data[:12])
    assert magic == b"glTF" and version == 2 and length == len(data)


def test_bad_gltf_is_a_read_error(tmp_path):
    assert_read_error(tmp_path / "bad.glb", b"glTF\x02\x00\x00\x00garbage")
    assert_read_error(
        tmp_path / "empty.gltf",
        '{"asset": {"version": "2.0"}}',
        match="no skin and no animated node|has no nodes",
    )


def test_motion2gltf_console_script(tmp_path, corpus):
    from motionconv_gltf.cli import main

    out = tmp_path / "walk.gltf"
    assert main([str(corpus / "bvh-toolbox" / "walk01.bvh"), str(out), "-q", "--embed"]) == 0
    assert problems(validate([out])[0]) == []
    assert_same_positions(
        motionconv.read(corpus / "bvh-toolbox" / "walk01.bvh"), motionconv.read(out), rel=1e-6
    )


def test_animated_scales_and_moving_joints_get_their_own_tracks(tmp_path, arkit_motion):
    motion = with_growing_scales(arkit_motion)
    joints, grow = motion.skeleton.joint_count, motion.scales
    out = tmp_path / "scaled.glb"
    motionconv.write(motion, out)
    assert problems(validate([out])[0]) == []
    back = motionconv.read(out)
    np.testing.assert_allclose(back.scales, grow, atol=1e-6)
    assert_same_positions(motion, back, rel=1e-6)
    gltf = pygltflib.GLTF2().load(str(out))
    paths = [(c.target.node, c.target.path) for c in gltf.animations[0].channels]
    moving = np.flatnonzero(ops.translation_deviation(motion) > 1e-7)
    assert sorted(n for n, p in paths if p == "translation") == moving.tolist()
    assert len([p for _, p in paths if p == "scale"]) == joints


@pytest.mark.parametrize(
    "uri, match",
    [
        ("/etc/passwd", "absolute path or URL"),
        ("/dev/zero", "absolute path or URL"),
        ("../outside.bin", "leaves the glTF's folder"),
        ("sub/../../outside.bin", "leaves the glTF's folder"),
        ("file:///etc/passwd", "absolute path or URL"),
        ("C:%5Cx.bin", "absolute path or URL"),
        ("data:application/octet-stream;base64", "data: URI that does not decode"),
        ("data:application/octet-stream;base64,@@@", "data: URI that does not decode"),
    ],
)
def test_buffer_uris_outside_the_folder_are_refused(tmp_path, arkit_motion, uri, match):
    folder = tmp_path / "take"
    folder.mkdir()
    out = folder / "t.gltf"
    motionconv.write(arkit_motion, out)
    (tmp_path / "outside.bin").write_bytes((folder / "t.bin").read_bytes())
    doc = json.loads(out.read_text())
    doc["buffers"][0]["uri"] = uri
    out.write_text(json.dumps(doc))
    with pytest.raises(motionconv.ReadError, match=match) as caught:
        motionconv.read(out)
    assert "buffers[0].uri" in str(caught.value)


def test_buffer_files_in_the_folder_and_data_uris_stay_fine(tmp_path, arkit_motion):
    out = tmp_path / "t.gltf"
    motionconv.write(arkit_motion, out)
    (tmp_path / "sub").mkdir()
    (tmp_path / "t.bin").rename(tmp_path / "sub" / "my data.bin")
    doc = json.loads(out.read_text())
    doc["buffers"][0]["uri"] = "sub/my%20data.bin"
    out.write_text(json.dumps(doc))
    assert_same_positions(arkit_motion, motionconv.read(out), rel=1e-5)
    embedded = tmp_path / "e.gltf"
    motionconv.write(arkit_motion, embedded, embed=True)
    assert_same_positions(arkit_motion, motionconv.read(embedded), rel=1e-5)
