"""Retargeting as users run it: the ``retarget`` command, ``-w rig=FILE`` on convert, the
library call, mapping files, rigs read from glTF and USD files without animation, bad
input, and the outputs as three.js plays them."""

from __future__ import annotations

import json

import numpy as np
import pytest

import motionconv
from motionconv import ops, retarget
from motionconv.body.roles import match_roles
from motionconv.commands.main import main

from ..support import (
    CMU,
    CORPUS,
    EXAMPLE,
    MIXAMO_NAMED,
    bone_angles,
    first_frames,
    played_bone_angles,
    read,
    rest_pose,
    threejs_positions,
)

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
    # The capture is grounded first (--ground auto); its planted legs may bend by the leg
    # IK near plants (test_retarget_feet holds them to it), every other bone is exact.
    angles = bone_angles(motionconv.ground(source)[0], written)
    legs = {k: v for k, v in angles.items() if "Leg" in k.split("->")[0] or "Foot" in k}
    assert len(angles) >= 11 and legs, angles
    assert max(a for k, a in angles.items() if k not in legs) < 2.0, angles
    assert max(legs.values()) < 15.0, legs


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
        out = retarget(motion, path, ik=False)
        assert set(out.skeleton.names) == set(rig.skeleton.names)
        want = ops.forward_kinematics(retarget(motion, skeleton, ik=False))[0]
        assert np.abs(ops.forward_kinematics(out)[0] - want).max() < 1e-9
        angles = bone_angles(motion, out)
        assert len(angles) >= 11 and max(angles.values()) < 2.0, angles


def test_a_mapping_file_names_the_joints_of_an_unknown_rig(tmp_path, capsys):
    """A rig named in a house style (``bn_*``): no table knows it; a mapping file does."""
    rig = read(BVH_RIG).skeleton
    house = {n: f"bn_{i:02d}" for i, n in enumerate(rig.names)}
    unknown = rig.replace(names=tuple(house[n] for n in rig.names))
    roles = match_roles(rig).roles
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
        ("hips = Hips\nspine = Hips\n", "line 2: 'Hips' is already given to hips"),
        ('["hips", "Hips"]', "line 1: expected ROLE_OR_JOINT = TARGET_JOINT"),
        ('{"hips": 3}', "expected a JSON object of names"),
        ('{"hips": "Hips",', "line 1: not valid JSON"),
        (b"\xff\xfe\x00garbage", "cannot read the mapping file"),
    ],
)
def test_a_mapping_file_naming_missing_joints_is_one_line(tmp_path, capsys, text, message):
    mapping = tmp_path / "bad.map"
    if isinstance(text, bytes):
        mapping.write_bytes(text)
    else:
        mapping.write_text(text)
    out = tmp_path / "o.bvh"
    argv = ["-q", "retarget", str(CMU), str(BVH_RIG), str(out), "--map", str(mapping)]
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("motionconv: error:")
    assert str(mapping) in err[0] and message in err[0]
    assert not out.exists()


def test_the_rig_is_an_input_never_overwritten(tmp_path, capsys):
    rig = tmp_path / "rig.bvh"
    rig.write_bytes(BVH_RIG.read_bytes())
    for argv in (
        ["convert", str(CMU), str(rig), "-w", f"rig={rig}", "--force"],
        ["retarget", str(CMU), str(rig), str(rig), "--force"],
    ):
        assert main(["-q", *argv]) == 1
        assert "input" in capsys.readouterr().err
        assert rig.read_bytes() == BVH_RIG.read_bytes()
    with pytest.raises(motionconv.MotionConvError):
        motionconv.write(read(CMU), rig, rig=str(rig), force=True)
    assert rig.read_bytes() == BVH_RIG.read_bytes()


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
    assert main(["convert", str(CMU), str(out), "-w", f"rig={tmp_path}"]) == 1
    assert "is a folder, not a file (given as rig)" in capsys.readouterr().err
    assert not out.exists()
    with pytest.raises(motionconv.MotionConvError, match="no humanoid joints found"):
        motionconv.retarget(read(CMU), rig)
    # the command's own mistakes, named by its arguments
    for argv, message in (
        (
            [str(CMU), str(BVH_RIG), str(out), "--map", "nope.map"],
            "nope.map: no such file (given as --map)",
        ),
        ([str(CMU), "nope.glb", str(out)], "nope.glb: no such file (given as TARGET_RIG)"),
        ([str(CMU), str(BVH_RIG), str(tmp_path)], "is a folder: name an output file"),
        ([str(CMU), str(BVH_RIG), str(out), "-w", f"rig={BVH_RIG}"], "not -w"),
    ):
        assert main(["-q", "retarget", *argv]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], err
    assert not out.exists()


def test_a_source_with_no_humanoid_roles_is_one_line(tmp_path, capsys):
    source = CORPUS / "fairmotion-writer" / "sinusoidal.bvh"
    assert main(["-q", "retarget", str(source), str(BVH_RIG), str(tmp_path / "o.bvh")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(source) in err[-1] and "no humanoid joints found" in err[-1]
    assert "SOURCE_JOINT = TARGET_JOINT" in err[-1]


@pytest.mark.parametrize("suffix", [".bvh", ".glb"])
def test_three_js_plays_the_retargeted_file_in_the_sources_directions(tmp_path, suffix):
    """The web's player, not our reader: every role-chain bone of the file it plays points
    where the source's bone points, every frame."""
    source = first_frames(read(CMU), 240)
    out = tmp_path / f"on_rig{suffix}"
    motionconv.write(source, out, rig=str(BVH_RIG), ik=False)  # bone directions alone
    names, got, _ = threejs_positions(out, fps=source.fps)
    assert len(got) >= source.frame_count
    angles = played_bone_angles(source, read(BVH_RIG).skeleton, names, got)
    assert len(angles) >= 11 and max(angles.values()) < 2.0, angles


# ---- VRM avatars: the roles their files declare ---------------------------------------


def glb_json(path) -> tuple[dict, bytes]:
    """A .glb's JSON document and its binary chunk."""
    import struct

    data = path.read_bytes()
    length = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20 : 20 + length])
    rest = data[20 + length :]
    bin_length = struct.unpack_from("<I", rest, 0)[0]
    return doc, rest[8 : 8 + bin_length]


def write_glb(path, doc: dict, blob: bytes) -> None:
    import struct

    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    blob += b"\0" * (-len(blob) % 4)
    body = struct.pack("<II", len(text), 0x4E4F534A) + text
    body += struct.pack("<II", len(blob), 0x004E4942) + blob
    path.write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)


def avatar(tmp_path, version: int):
    """A rig whose joints have no names any table knows (``bn_00`` ...), resting facing
    away (-Z, as VRM 0.x avatars do), its roles declared in a VRM extension, in a .vrm."""
    from ..support import reshaped

    rig = read(BVH_RIG).skeleton
    roles = match_roles(rig).roles
    turned = reshaped(rig, seed=7, facing=180.0 if version == 0 else 0.0)
    plain = turned.replace(names=tuple(f"bn_{i:02d}" for i in range(rig.joint_count)))
    glb = tmp_path / "plain.glb"
    motionconv.write(rest_pose(plain), glb)
    doc, blob = glb_json(glb)
    doc.pop("animations", None)
    node = {n["name"]: i for i, n in enumerate(doc["nodes"]) if "name" in n}
    vrm_names = {r: r for r in roles}
    vrm_names["chest"] = "upperChest"  # Mixamo's Spine2 is VRM's upper chest
    spine1 = node[plain.names[rig.index("Spine1")]]
    bones = {vrm_names[r]: node[plain.names[j]] for r, j in roles.items()}
    bones["chest"] = spine1  # and its Spine1 the chest below it
    if version == 0:
        doc["extensions"] = {
            "VRM": {"humanoid": {"humanBones": [{"bone": b, "node": n} for b, n in bones.items()]}}
        }
    else:
        doc["extensions"] = {
            "VRMC_vrm": {"humanoid": {"humanBones": {b: {"node": n} for b, n in bones.items()}}}
        }
    doc["extensionsUsed"] = list(doc["extensions"])
    out = tmp_path / f"avatar{version}.vrm"
    write_glb(out, doc, blob)
    return out, plain, rig


@pytest.mark.parametrize("version", [0, 1])
def test_a_vrm_avatar_is_driven_through_the_roles_it_declares(tmp_path, capsys, version):
    path, plain, rig = avatar(tmp_path, version)
    motion = first_frames(read(CMU), 300)
    out = tmp_path / "on_avatar.bvh"
    assert main(["retarget", str(CMU), str(path), str(out)]) == 0
    assert "target names: VRM humanoid bones" in capsys.readouterr().err
    on_avatar = retarget(motion, path)
    assert on_avatar.skeleton.names == plain.names
    # the same motion as on the named rig (glTF keeps no End Sites: nor does it here),
    # whichever way the avatar rested
    no_tips = rig.replace(tip_parents=np.zeros(0, dtype=np.int64), tip_offsets=np.zeros((0, 3)))
    named = ops.forward_kinematics(retarget(motion, no_tips))[0]
    got = ops.forward_kinematics(on_avatar)[0]
    assert np.abs(got - named).max() < 1e-6
    assert not match_roles(plain).roles  # the table alone finds nothing


def test_an_armature_node_scale_and_turn_are_part_of_the_rig(tmp_path):
    """Blender exports a rig made in centimetres under an armature node scaled 0.01 (and a
    Z-up one turned): the rig read from the glTF is the figure in metres, standing."""
    rig = read(BVH_RIG).skeleton
    in_cm = rig.replace(rest_translations=rig.rest_translations * 100)
    glb = tmp_path / "cm.glb"
    motionconv.write(rest_pose(in_cm), glb)
    doc, blob = glb_json(glb)
    roots = [n for n in doc["scenes"][0]["nodes"] if doc["nodes"][n].get("name") in rig.names]
    half = np.sqrt(0.5)
    doc["nodes"].append(
        {"name": "Armature", "children": roots, "scale": [0.01] * 3, "rotation": [0, half, 0, half]}
    )
    doc["scenes"][0]["nodes"] = [n for n in doc["scenes"][0]["nodes"] if n not in roots]
    doc["scenes"][0]["nodes"].append(len(doc["nodes"]) - 1)
    wrapped = tmp_path / "wrapped.glb"
    write_glb(wrapped, doc, blob)
    got = read(wrapped)
    assert got.skeleton.names == rig.names
    turn = np.array([0, half, 0, half])
    want = motionconv.rotations.quat_apply(turn, ops.rest_world(rig)[1])
    assert np.abs(ops.rest_world(got.skeleton)[1] - want).max() < 1e-9
    assert np.abs(ops.forward_kinematics(got)[0][0] - want).max() < 1e-9


def test_info_shows_the_roles_retarget_would_map(capsys):
    assert main(["info", "--json", str(BVH_RIG)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["humanoid"]["names"] == "Mixamo"
    assert data["humanoid"]["roles"]["leftUpperArm"] == "LeftArm"
    assert data["humanoid"]["roles"]["chest"] == "Spine1"  # where the arms branch off
    assert main(["info", str(BVH_RIG)]) == 0
    assert "humanoid:  19 of 21 roles (Mixamo names)" in capsys.readouterr().out


def test_an_upper_body_rig_keeps_the_sources_hip_height_by_its_torso(tmp_path):
    """A rig without legs (a desk avatar): the hips are scaled by the torso's length, not
    by a standing height the rig does not have."""
    rig = read(BVH_RIG)
    upper = ops.subset(rig, [n for n in rig.skeleton.names if "Leg" not in n and "Foot" not in n])
    motion = first_frames(read(CMU), 200)
    out = retarget(motion, upper.skeleton)
    assert "leftUpperLeg (no target joint)" in out.meta["retarget:report"]
    _, p_rig = ops.rest_world(rig.skeleton)
    _, p_src = ops.rest_world(motion.skeleton)
    roles_t = match_roles(rig.skeleton).roles
    roles_s = match_roles(motion.skeleton).roles
    torso = np.linalg.norm(p_rig[roles_t["head"]] - p_rig[roles_t["hips"]]) / np.linalg.norm(
        p_src[roles_s["head"]] - p_src[roles_s["hips"]]
    )
    hips_t = ops.forward_kinematics(out)[0][:, upper.skeleton.index("Hips")]
    hips_s = ops.forward_kinematics(motion)[0][:, roles_s["hips"]]
    assert np.abs(hips_t - torso * hips_s).max() < 1e-9
    angles = bone_angles(motion, out)
    assert len(angles) >= 8 and max(angles.values()) < 2.0, angles


def test_a_source_no_table_knows_is_paired_joint_by_joint(tmp_path):
    """A suit's own names (``s_00`` ...): a mapping file pairs its joints with the rig's,
    and the rig's roles do the rest."""
    motion = first_frames(read(CMU), 200)
    renamed = motion.skeleton.replace(
        names=tuple(f"s_{i:02d}" for i in range(motion.skeleton.joint_count))
    )
    unknown = motion.replace(skeleton=renamed, meta={})
    rig = read(BVH_RIG).skeleton
    roles_s = match_roles(motion.skeleton).roles
    roles_t = match_roles(rig).roles
    lines = [
        f"{renamed.names[roles_s[r]]} = {rig.names[j]}" for r, j in roles_t.items() if r in roles_s
    ]
    mapping = tmp_path / "suit.map"
    mapping.write_text("\n".join(lines) + "\n")
    with pytest.raises(motionconv.MotionConvError, match="no humanoid joints found"):
        retarget(unknown, rig)
    out = retarget(unknown, rig, mapping)
    want = ops.forward_kinematics(retarget(motion, rig))[0]
    assert np.abs(ops.forward_kinematics(out)[0] - want).max() < 1e-9


def test_the_rigs_reader_takes_its_own_options(tmp_path):
    """``-R`` reads TARGET_RIG with reader options (a rig whose unit is guessed wrong)."""
    plain, big = tmp_path / "plain.bvh", tmp_path / "big.bvh"
    assert main(["-q", "retarget", str(CMU), str(BVH_RIG), str(plain)]) == 0
    assert main(["-q", "retarget", str(CMU), str(BVH_RIG), str(big), "-R", "units=m"]) == 0
    a, b = read(plain), read(big, units="m")  # each file in the unit its rig was read in
    ratio = np.linalg.norm(b.skeleton.rest_translations[1:], axis=1) / np.linalg.norm(
        a.skeleton.rest_translations[1:], axis=1
    )
    assert np.allclose(ratio[np.isfinite(ratio)], 100.0)


def test_a_batch_puts_every_file_on_the_rig(tmp_path, capsys):
    sources = [CMU, CORPUS / "makehuman" / "walk1.bvh"]
    out = tmp_path / "out"
    argv = ["-q", "convert", *map(str, sources), "--to", "glb", "--out-dir", str(out)]
    assert main([*argv, "-w", f"rig={BVH_RIG}", "-j", "2"]) == 0
    names = read(BVH_RIG).skeleton.names
    for src in sources:
        got = read(out / f"{src.stem}.glb")
        assert set(got.skeleton.names) == set(names)
        assert got.frame_count == read(src).frame_count


def test_the_output_keeps_the_rigs_layout_and_the_sources_timing(tmp_path, capsys):
    # The rig's file says how it is laid out (channel orders, units); its frame time is
    # its own take's. The result is laid out as the rig and timed as the source.
    rig_file, out = tmp_path / "rig.bvh", tmp_path / "out.bvh"
    rig = read(BVH_RIG)
    assert rig.fps == 24
    motionconv.write(rig, rig_file, rotation_order="YXZ", units="cm")
    source = read(EXAMPLE)
    assert source.fps == 60
    on_rig = motionconv.retarget(source, rig_file)
    assert "bvh:frame_time" not in on_rig.meta and on_rig.fps == 60
    assert main(["retarget", str(EXAMPLE), str(rig_file), str(out)]) == 0
    written = read(out)
    assert written.fps == 60 and written.meta["units"] == "cm"
    assert abs(float(written.meta["bvh:frame_time"]) - 1 / 60) < 1e-12
    for joint, channels in written.meta["bvh:channels"].items():
        assert channels[-3:] == ["Yrotation", "Xrotation", "Zrotation"], joint
