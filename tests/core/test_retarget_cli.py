"""Retargeting as users run it: the ``retarget`` command, ``-w rig=FILE`` on convert, the
library call, mapping files, rigs read from glTF and USD files without animation, bad
input, and the outputs as three.js plays them."""

from __future__ import annotations

import json

import numpy as np
import pytest

import motionconv
from motionconv import humanoid, ops
from motionconv.cli import main
from motionconv.retarget import retarget

from ..clients import threejs_positions
from ..conftest import CORPUS
from .test_retarget import BONES, CMU, EXAMPLE, MIXAMO_NAMED, bone_angles, first_frames, read

BVH_RIG = MIXAMO_NAMED  # Mixamo's names, 19 joints (no toes)


def test_the_retarget_command_writes_the_rig_with_the_sources_motion(tmp_path, capsys):
    out = tmp_path / "walk_on_mixamo.bvh"
    assert main(["retarget", str(EXAMPLE), str(BVH_RIG), str(out)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    report = next(line for line in err if line.startswith("retarget:"))
    assert "19 of 21 roles mapped" in report and "target names: Mixamo" in report
    assert "not mapped:" in report and "leftToes" in report
    assert err[-1].startswith(f"{out}: 19 joints")
    written, rig, source = read(out), read(BVH_RIG), read(EXAMPLE)
    assert written.skeleton.names == rig.skeleton.names
    # the bones' offsets (a root with position channels is written at OFFSET 0)
    assert np.allclose(written.skeleton.rest_translations[1:], rig.skeleton.rest_translations[1:])
    assert written.frame_count == source.frame_count
    assert np.allclose(written.frame_times(), source.frame_times())
    angles = bone_angles(source, written)
    assert len(angles) >= 11 and max(angles.values()) < 2.0, angles


def test_convert_with_a_rig_write_option_and_the_library(tmp_path, capsys):
    a, b, c = tmp_path / "a.glb", tmp_path / "b.usda", tmp_path / "c.bvh"
    assert main(["convert", str(CMU), str(a), "-w", f"rig={BVH_RIG}"]) == 0
    assert "retarget: 19 of 21 roles mapped" in capsys.readouterr().err
    motion = first_frames(read(CMU), 50)
    motionconv.write(motion, b, rig=str(BVH_RIG))
    on_rig = motionconv.retarget(motion, BVH_RIG)
    assert on_rig.meta["retarget:report"].startswith("retarget: 19 of 21")
    motionconv.write(on_rig, c)
    names = read(BVH_RIG).skeleton.names
    for path in (a, b, c):
        got = read(path)
        assert set(got.skeleton.names) == set(names)
    first = ops.forward_kinematics(on_rig)[0]
    for path in (b, c):
        got = read(path)
        order = [got.skeleton.index(n) for n in on_rig.skeleton.names]
        assert np.abs(ops.forward_kinematics(got)[0][:, order] - first).max() < 1e-4


def test_the_rig_may_be_a_gltf_or_usd_file_without_animation(tmp_path):
    rig = read(BVH_RIG)
    gltf, usda = tmp_path / "rig.gltf", tmp_path / "rig.usda"
    motionconv.write(rig, gltf)
    motionconv.write(rig, usda)
    doc = json.loads(gltf.read_text())
    del doc["animations"]  # a character as exported: skin and nodes, no clip
    gltf.write_text(json.dumps(doc))
    text = usda.read_text()
    start = text.index("        def SkelAnimation")
    end = text.index("\n        }\n", start) + len("\n        }\n")
    text = text[:start] + text[end:]
    text = "\n".join(line for line in text.splitlines() if "skel:animationSource" not in line)
    usda.write_text(text)
    motion = first_frames(read(CMU), 100)
    for path in (gltf, usda):
        skeleton = read(path).skeleton  # glTF keeps no End Sites: compare like with like
        assert read(path).frame_count == 1
        out = retarget(motion, path)
        assert set(out.skeleton.names) == set(rig.skeleton.names)
        want = ops.forward_kinematics(retarget(motion, skeleton))[0]
        assert np.abs(ops.forward_kinematics(out)[0] - want).max() < 1e-9
        angles = bone_angles(motion, out)
        assert len(angles) >= 11 and max(angles.values()) < 2.0, angles


def test_a_mapping_file_names_the_joints_of_an_unknown_rig(tmp_path, capsys):
    """A rig named in a house style (``bn_*``): no table knows it; a mapping file does."""
    rig = read(BVH_RIG).skeleton
    house = {n: f"bn_{i:02d}" for i, n in enumerate(rig.names)}
    unknown = rig.replace(names=tuple(house[n] for n in rig.names))
    roles = humanoid.match_roles(rig).roles
    lines = ["# role = joint, as the rig's author named them"]
    lines += [f"{role} = {unknown.names[j]}" for role, j in sorted(roles.items())]
    mapping = tmp_path / "house.map"
    mapping.write_text("\n".join(lines) + "\n")
    motion = first_frames(read(CMU), 200)
    known = ops.forward_kinematics(retarget(motion, rig))[0]
    mapped = retarget(motion, unknown, mapping)
    assert np.abs(ops.forward_kinematics(mapped)[0] - known).max() < 1e-9
    assert "house.map" in mapped.meta["retarget:report"]
    # the same as JSON, and a source joint paired straight with a target joint
    as_json = tmp_path / "house.json"
    pairs = {role: unknown.names[j] for role, j in roles.items()}
    pairs.pop("leftHand")
    pairs["LeftHand"] = unknown.names[roles["leftHand"]]  # a CMU joint name
    as_json.write_text(json.dumps(pairs))
    again = retarget(motion, unknown, as_json)
    assert "1 joint pair(s) from the mapping file" in again.meta["retarget:report"]
    assert np.abs(ops.forward_kinematics(again)[0] - known).max() < 1e-9


@pytest.mark.parametrize(
    "text,message",
    [
        (
            "leftUpperArm = no_such_bone\n",
            "line 1: leftUpperArm names 'no_such_bone', which is not",
        ),
        ("# fine\nNotAJoint = Hips\n", "line 2: 'NotAJoint' is neither a humanoid role"),
        ("LeftHand = no_such_bone\n", "line 1: 'no_such_bone' is not a joint of"),
        ("LeftUpperArm = no_such_bone\n", "line 1: leftUpperArm names 'no_such_bone'"),
        ("hips Hips\n", "line 1: expected ROLE_OR_JOINT = TARGET_JOINT"),
    ],
)
def test_a_mapping_file_naming_missing_joints_is_one_line(tmp_path, capsys, text, message):
    mapping = tmp_path / "bad.map"
    mapping.write_text(text)
    out = tmp_path / "o.bvh"
    argv = ["-q", "retarget", str(CMU), str(BVH_RIG), str(out), "--map", str(mapping)]
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("motionconv: error:")
    assert str(mapping) in err[0] and message in err[0]
    assert not out.exists()


def test_a_rig_with_no_humanoid_roles_is_one_line(tmp_path, capsys):
    rig = CORPUS / "bvh_anim-rust" / "test_simple.bvh"
    out = tmp_path / "o.bvh"
    assert main(["-q", "retarget", str(CMU), str(rig), str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(rig) in err[0] and "no humanoid joints found" in err[0]
    assert "mapping file" in err[0]
    assert main(["-q", "convert", str(CMU), str(out), "-w", f"rig={rig}"]) == 1
    assert "no humanoid joints found" in capsys.readouterr().err
    # a missing rig fails before the source is read
    assert main(["convert", str(CMU), str(out), "-w", "rig=nope.bvh"]) == 1
    assert "nope.bvh: no such file (given as rig)" in capsys.readouterr().err
    with pytest.raises(motionconv.MotionConvError, match="no humanoid joints found"):
        motionconv.retarget(read(CMU), rig)


def test_a_source_with_no_humanoid_roles_is_one_line(tmp_path, capsys):
    source = CORPUS / "fairmotion-writer" / "sinusoidal.bvh"
    assert main(["-q", "retarget", str(source), str(BVH_RIG), str(tmp_path / "o.bvh")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(source) in err[-1] and "no hips joint found" in err[-1]


@pytest.mark.parametrize("suffix", [".bvh", ".glb"])
def test_three_js_plays_the_retargeted_file_in_the_sources_directions(tmp_path, suffix):
    """The web's player, not our reader: every role-chain bone of the file it plays points
    where the source's bone points, every frame."""
    source = first_frames(read(CMU), 240)
    out = tmp_path / f"on_rig{suffix}"
    motionconv.write(source, out, rig=str(BVH_RIG))
    names, got, _ = threejs_positions(out, fps=source.fps)
    rig = read(BVH_RIG).skeleton
    roles_t = humanoid.match_roles(rig).roles
    roles_s = humanoid.match_roles(source.skeleton).roles
    ps = ops.forward_kinematics(source)[0]
    checked = 0
    for a, b in BONES:
        if not all(r in roles_t and r in roles_s for r in (a, b)):
            continue
        ta, tb = names.index(rig.names[roles_t[a]]), names.index(rig.names[roles_t[b]])
        dt = got[:, tb] - got[:, ta]
        ds = ps[:, roles_s[b]] - ps[:, roles_s[a]]
        if np.linalg.norm(ds, axis=-1).min() < 1e-3:
            continue
        cos = np.sum(dt * ds, -1) / np.linalg.norm(dt, axis=-1) / np.linalg.norm(ds, axis=-1)
        assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 2.0, (a, b)
        checked += 1
    assert checked >= 11
