"""Units and up axis: every human skeleton of the corpus stands up, a person's height in
metres, in every output; each guess warns and can be overridden."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import motionconv
from motionconv import MotionConvWarning, ops
from motionconv.commands.main import main

from ...support import CORPUS, corpus_files, require_module


def humans() -> list:
    """Corpus files of whole human figures: a head and at least 15 joints."""
    out = []
    for path in corpus_files():
        text = path.read_text(errors="replace")
        if "head" in text.lower() and text.count("JOINT") >= 14 and "zero_frames" not in path.name:
            out.append(path)
    return out


def head_above_hips(motion: motionconv.Motion) -> float:
    sk = motion.skeleton
    head = next(i for i, n in enumerate(sk.names) if "head" in n.lower())
    pos = ops.rest_world(sk)[1]
    return float(pos[head, 1] - pos[0, 1])


OPTIONS = {
    "nan_inf_values.bvh": {"nan": "interpolate"},
    "msvc_nan_tokens.bvh": {"nan": "interpolate"},
    "zero_frame_time.bvh": {"fps": 30},
}


@pytest.mark.parametrize("ext", [".glb", ".usdc"])
@pytest.mark.parametrize("path", humans(), ids=[f"{p.parent.name}/{p.name}" for p in humans()])
def test_human_skeletons_stand_up_a_persons_height_in_metre_formats(path, ext, tmp_path):
    require_module("pygltflib" if ext == ".glb" else "pxr")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the guesses warn; other tests check that
        out = tmp_path / f"out{ext}"
        motionconv.convert(path, out, read_options=OPTIONS.get(path.name, {}))
        back = motionconv.read(out)
    height = ops.standing_height(back.skeleton)
    assert 1.2 <= height <= 2.1, f"{height:.3f} m"
    assert head_above_hips(back) > 0.3  # standing, +Y up


@pytest.mark.parametrize(
    "rel, unit, metres",
    [
        ("cmu-cgspeed/01_01.bvh", "cmu", 0.0254 / 0.45),
        ("deep-motion-editing/example.bvh", "cmu", 0.0254 / 0.45),
        ("makehuman/walk1.bvh", "dm", 0.1),
    ],
)
def test_unusual_units_are_guessed_with_a_warning_and_can_be_overridden(rel, unit, metres):
    path = CORPUS / rel
    with pytest.warns(MotionConvWarning, match=f"units=auto: read as {unit}"):
        motion = motionconv.read(path)
    assert motion.meta["units"] == unit
    inches = motionconv.read(path, units="in", up="Y")
    same = motionconv.read(path, scale=0.0254, up="Y")
    assert np.allclose(ops.forward_kinematics(inches)[0], ops.forward_kinematics(same)[0])
    ratio = ops.skeleton_height(motionconv.read(path, up="Y").skeleton) / ops.skeleton_height(
        inches.skeleton
    )
    assert abs(ratio - metres / 0.0254) < 1e-9


def test_a_cmu_thigh_measures_about_forty_centimetres():
    motion = motionconv.read(CORPUS / "cmu-cgspeed" / "01_01.bvh")
    thigh = np.linalg.norm(motion.skeleton.rest_translations[motion.skeleton.index("LeftLeg")])
    assert 0.35 < thigh < 0.45


def test_a_z_up_file_is_turned_upright_with_a_warning_and_written_back_z_up(tmp_path):
    path = CORPUS / "makehuman" / "walk1.bvh"
    with pytest.warns(MotionConvWarning, match="stands along \\+Z"):
        motion = motionconv.read(path)
    assert motion.meta["bvh:up_axis"] == "Z" and head_above_hips(motion) > 0.3
    lying = motionconv.read(path, up="Y")
    assert head_above_hips(lying) < 0.05  # read as it is: lying down
    motionconv.write(motion, tmp_path / "kept.bvh")
    kept = motionconv.read(tmp_path / "kept.bvh", up="Y")  # the file itself is Z-up
    assert np.abs(ops.forward_kinematics(kept)[0] - ops.forward_kinematics(lying)[0]).max() < 1e-6
    motionconv.write(motion, tmp_path / "y.bvh", up="Y")
    upright = motionconv.read(tmp_path / "y.bvh", up="Y")
    assert (
        np.abs(ops.forward_kinematics(upright)[0] - ops.forward_kinematics(motion)[0]).max() < 1e-6
    )


def test_additive_position_channels_are_a_warned_guess(tmp_path):
    path = CORPUS / "makehuman" / "walk1.bvh"
    with pytest.warns(MotionConvWarning) as caught:
        guessed = motionconv.read(path)
    lines = [str(w.message) for w in caught if "additive" in str(w.message)]
    assert len(lines) == 1 and str(path) in lines[0]
    assert "-r position_channels=absolute" in lines[0]
    blender = motionconv.read(path, position_channels="absolute")
    root = guessed.skeleton.rest_translations[0]
    moved = ops.forward_kinematics(guessed)[0] - ops.forward_kinematics(blender)[0]
    assert np.allclose(moved[:, 0], root)  # the two readings differ by the root OFFSET


def test_info_reports_the_standing_height_in_metres_and_the_unit(capsys):
    path = CORPUS / "cmu-cgspeed" / "01_01.bvh"
    assert main(["info", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["units"] == "cmu" and 1.2 <= data["height_m"] <= 2.1
    assert "CMU" in data["meta"]["bvh:units_detected"]
    assert main(["info", str(path)]) == 0
    text = capsys.readouterr().out
    assert "height_m:" in text and "units:     cmu" in text


def test_a_write_warns_once_about_what_the_format_cannot_hold(tmp_path):
    from motionconv_arkit.synthetic import Performance, timestamps, write_capture

    capture = write_capture(
        tmp_path / "c.jsonl", Performance(seed=0), timestamps(3.0, 60.0), untracked=(1.0, 2.0)
    )
    with pytest.warns(MotionConvWarning):
        motion = motionconv.read(capture, max_gap=0.1)
    assert not motion.valid.all()
    scaled = motion.replace(
        scales=np.full((motion.frame_count, motion.skeleton.joint_count, 3), 1.5)
    )
    with pytest.warns(MotionConvWarning) as caught:
        motionconv.write(scaled, tmp_path / "out.bvh")
    lost = [str(w.message) for w in caught if "cannot hold" in str(w.message)]
    assert len(lost) == 1 and "per-joint scale" in lost[0] and "tracking flags" in lost[0]
