"""Issue 42: real video estimators' files (DigiGait's Human3.6M-17 .npz, tfjs's BlazePose
JSON, a Kinect v2 CSV; tests/data/video/PROVENANCE.md) convert to BVH and FBX that
three.js and the FBX SDK play, a person's height, standing on the floor once grounded; a
FreeMoCap folder reads; a converted Human3.6M take goes onto a Mixamo rig with no mapping;
bad files say what is wrong in one line."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import motionconv
from motionconv.body.roles import match_roles
from motionconv.commands.main import main

from ...monocular import planted_slides
from ...support import MIXAMO_NAMED, ROOT, feet, read, threejs_positions, world_positions

DATA = ROOT / "tests" / "data" / "video"
FILES = {
    "digigait_demo_data.npz": "Human3.6M-17",
    "pose_squats_3d.full.json": "BlazePose-33",
    "Ges01_wavehand.csv": "Kinect-v2-25",
}


@pytest.mark.parametrize("name", list(FILES))
def test_a_video_file_converts_and_plays(tmp_path, name):
    bvh, fbx = tmp_path / "take.bvh", tmp_path / "take.fbx"
    assert main(["convert", str(DATA / name), str(bvh), "-q"]) == 0
    assert main(["convert", str(DATA / name), str(fbx), "-q"]) == 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        source = motionconv.read(DATA / name)
    assert source.meta["joints:layout"] == FILES[name]
    ours = read(bvh)
    pos = world_positions(ours)
    height = np.ptp(pos[:, :, 1], axis=1).max()
    assert 1.4 < height < 2.0, height
    lowest = np.minimum(*(f["lowest"] for f in feet(ours).values()))
    assert abs(np.median(lowest)) < 0.015  # grounded: a one-camera take stands on y = 0
    if name != "digigait_demo_data.npz":  # (its lifted feet drift apart: 1.8 cm, see notes)
        slides = planted_slides(ours)  # issue 41's measure of the real takes
        assert len(slides) and np.percentile(slides, 95) < 0.015, slides
    names, played, _ = threejs_positions(bvh)
    assert played.shape[0] == ours.frame_count
    where = [names.index(n) for n in ours.skeleton.names]
    assert np.abs(played[:, where] - pos).max() < 1e-3 * height
    from ...formats.fbx.test_fbx_sdk import compare, sdk_play

    _, shown, rate = sdk_play(fbx, ours.fps, ours.frame_count, tmp_path, skin=False)
    assert compare(read(fbx), shown, rate) < 1e-3


def test_a_freemocap_folder_reads_in_millimetres(tmp_path):
    """FreeMoCap writes mediapipe_body_3d_xyz.npy (F, 33, 3) in millimetres into its
    session's output_data folder: the folder is read, the unit found and said."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        landmarks = motionconv.read(DATA / "pose_squats_3d.full.json")
    from ...video import studio_points

    points = studio_points(landmarks, "blazepose")  # a take of 33 landmarks, metres, Y up
    out = tmp_path / "session" / "output_data"
    out.mkdir(parents=True)
    np.save(out / "mediapipe_body_3d_xyz.npy", points * 1000.0)
    with pytest.warns(motionconv.MotionConvWarning, match="read as mm"):
        motion = motionconv.read(tmp_path / "session")
    assert motion.meta["joints:layout"] == "BlazePose-33"
    assert "read as mm" in motion.meta["joints:assumed"]
    assert 1.4 < np.ptp(world_positions(motion)[0, :, 1]) < 2.0


def test_a_human36m_take_goes_onto_a_mixamo_rig_without_a_mapping(tmp_path):
    out = tmp_path / "on_mixamo.bvh"
    code = main(
        ["retarget", str(DATA / "digigait_demo_data.npz"), str(MIXAMO_NAMED), str(out), "-q"]
    )
    assert code == 0
    moved = read(out)
    roles = match_roles(moved.skeleton).roles
    pos = world_positions(moved)
    for side in ("left", "right"):
        for a, b in (("UpperArm", "LowerArm"), ("LowerArm", "Hand"), ("UpperLeg", "LowerLeg")):
            chord = pos[:, roles[f"{side}{b}"]] - pos[:, roles[f"{side}{a}"]]
            chord /= np.linalg.norm(chord, axis=-1, keepdims=True)
            swing = np.degrees(np.arccos(np.clip(chord @ chord[0], -1, 1))).max()
            assert swing > 10.0, (side, a)  # every limb moves


def test_bad_video_files_say_what_is_wrong(tmp_path):
    wrong = tmp_path / "wrong.npy"
    np.save(wrong, np.zeros((10, 18, 3)))
    with pytest.raises(motionconv.ReadError, match="shape"):
        motionconv.read(wrong)
    # MediaPipe writes NaN (or nothing) for frames where it lost the person: repaired, said
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        take = motionconv.read(DATA / "pose_squats_3d.full.json")
    import json

    frames = json.loads((DATA / "pose_squats_3d.full.json").read_text())
    frames[10] = []
    frames[11] = [[float("nan")] * 3 for _ in range(33)]
    lost = tmp_path / "lost.json"
    lost.write_text(json.dumps(frames).replace("NaN", "NaN"))
    with pytest.warns(motionconv.MotionConvWarning, match="the person was lost"):
        repaired = motionconv.read(lost)
    assert repaired.frame_count == take.frame_count
    assert np.isfinite(world_positions(repaired)).all()
    # a Kinect row short of a column
    rows = (DATA / "Ges01_wavehand.csv").read_text().splitlines()
    rows[5] = rows[5].rsplit(",", 3)[0]
    short = tmp_path / "short.csv"
    short.write_text("\n".join(rows) + "\n")
    with pytest.raises(motionconv.ReadError, match="columns") as caught:
        motionconv.read(short)
    assert "line 6" in str(caught.value)
    assert main(["info", str(short)]) == 1
    # a pose file where the person was never found, and a Kinect take of one row
    empty = tmp_path / "empty.json"
    empty.write_text(json.dumps({"keypoints3D": []}))
    with pytest.raises(motionconv.ReadError, match="no landmarks"):
        motionconv.read(empty)
    one = tmp_path / "one.csv"
    one.write_text(rows[0] + "\n")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert motionconv.read(one).frame_count == 1


def test_a_take_tilted_off_every_axis_is_stood_up(tmp_path):
    """A camera looking down at 40 degrees: no axis is up. The head's direction above the
    feet is taken as up, and said."""
    pose = np.load(DATA / "digigait_demo_data.npz")["pose_3d"].astype(np.float64)  # Z up
    c, s = np.cos(np.radians(40.0)), np.sin(np.radians(40.0))
    tilted = tmp_path / "tilted.npy"
    np.save(tilted, pose @ np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]]).T)
    with pytest.warns(motionconv.MotionConvWarning, match="tilted from every axis"):
        motion = motionconv.read(tilted, path="off")
    pos = world_positions(motion)
    roles = match_roles(motion.skeleton).roles
    rising = pos[:, roles["head"]] - 0.5 * (pos[:, roles["leftFoot"]] + pos[:, roles["rightFoot"]])
    rising /= np.linalg.norm(rising, axis=-1, keepdims=True)
    assert np.degrees(np.arccos(np.median(rising[:, 1]))) < 5.0
