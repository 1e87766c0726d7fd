"""Takes from real iPhone recorder apps (motcap 1.3 / 1.4, tyraX .tmocap) to BVH, against
the synthetic performer's truth and the positions the files themselves record."""

from __future__ import annotations

import json

import numpy as np
import pytest

import motionconv
from motionconv import MotionConvWarning, ops
from motionconv import rotations as rot
from motionconv.commands.main import main as motionconv_main
from motionconv_arkit.cli import main as arkit2bvh
from motionconv_arkit.skeleton import builtin
from motionconv_arkit.synthetic import Performance
from motionconv_arkit.synthetic_takes import update_times, write_motcap, write_tmocap

from ...support import RECORDED, first_of_each_frame, recorded_world, world_positions


@pytest.fixture(scope="module")
def perf():
    return Performance(seed=0, hips_still=True)


def convert(tmp_path, take, *args: str) -> motionconv.Motion:
    out = tmp_path / "take.bvh"
    assert arkit2bvh([str(take), str(out), "--force", *args]) == 0
    return motionconv.read(out)


def positions_of(motion: motionconv.Motion, names: list[str]) -> np.ndarray:
    return world_positions(motion)[:, [motion.skeleton.index(n) for n in names]]


@pytest.mark.parametrize("version", ["1.3", "1.4"])
def test_recorded_joints_land_on_the_recorded_world_positions(tmp_path, perf, version):
    path = tmp_path / "motcap.json"
    take = write_motcap(path, perf, 6.0, version=version)
    # what the app recorded, as it recorded it: grounding (the default) moves the figure
    motion = convert(tmp_path, path, "--origin", "world", "--ground", "off")
    assert motion.fps == 24
    samples = (
        np.arange(motion.frame_count)
        if take.frames is None
        else first_of_each_frame(take.frames, motion.frame_count)
    )
    assert motion.frame_count == (len(take.times) if take.frames is None else take.frames[-1] + 1)
    ours = positions_of(motion, RECORDED)
    err = np.linalg.norm(ours - recorded_world(path)[samples], axis=-1)
    assert err.max() < 5e-5, f"{err.max() * 1000:.4f} mm from the recorded positions"
    truth = take.world[samples][:, [builtin().names.index(n) for n in RECORDED]]
    # Version 1.4 rounds angles to 0.01 rad: the body ends up a few mm from the truth.
    limit = 5e-5 if version == "1.3" else 0.01
    assert np.linalg.norm(ours - truth, axis=-1).max() < limit


def test_plain_arkit2bvh_gives_28_joints_at_24_fps_on_the_floor(tmp_path, perf):
    path = tmp_path / "motcap"  # as the app mails it: no extension
    take = write_motcap(path, perf, 4.0, version="1.4")
    motion = convert(tmp_path, path)
    assert motion.skeleton.joint_count == 28 and motion.fps == 24
    assert motion.frame_count == take.frames[-1] + 1
    # The floor is where the lowest toe of the take touches it (toes are End Sites here).
    whole = convert(tmp_path, path, "--joints", "all")
    feet = positions_of(whole, [n for n in whole.skeleton.names if "foot" in n or "toes" in n])
    assert abs(feet[..., 1].min()) < 1e-6
    assert np.abs(positions_of(whole, RECORDED) - positions_of(motion, RECORDED)).max() < 1e-7


def test_info_names_the_recorder_version_samples_rate_and_duration(tmp_path, perf, capsys):
    path = tmp_path / "motcap.json"
    take = write_motcap(path, perf, 3.0, version="1.4")
    assert motionconv_main(["info", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["format"] == "arkit"
    assert data["meta"]["arkit:recording"] == "Blender Motion Capture 1.4 (motcap)"
    assert data["meta"]["arkit:samples"] == len(take.times)
    assert data["fps"] == 24
    assert abs(data["duration_s"] - take.frames[-1] / 24) < 1e-9


def test_reader_options_apply_to_takes(tmp_path):
    perf = Performance(seed=0, hips_still=True, amplitude=0.4)
    path = tmp_path / "motcap.json"
    take = write_motcap(path, perf, 6.0, version="1.4", broken_angles=(60, 61, 62, 63))
    names = [builtin().names.index(n) for n in RECORDED]
    sixty = motionconv.read(path, origin="world", fps=60, joints="tracked")
    last = take.frames[-1]
    shared = int((take.frames == last).sum())  # the last index's samples fill its 1/24 s
    assert sixty.fps == 60
    assert sixty.frame_count == int((last + (shared - 1) / shared) / 24 * 60 + 1e-3) + 1
    grid = take.times[0] + np.arange(sixty.frame_count) / 60
    err = np.linalg.norm(
        positions_of(sixty, RECORDED) - perf.world_positions(grid)[:, names], axis=-1
    )
    assert np.median(err) < 0.01  # between samples, within the 1/60 s the times are known to
    smooth = motionconv.read(path, origin="world", smooth=True, joints="tracked")
    plain = motionconv.read(path, origin="world", joints="tracked")
    shake = [np.abs(np.diff(positions_of(m, RECORDED), 2, axis=0)).mean() for m in (smooth, plain)]
    assert shake[0] < shake[1]
    with pytest.warns(MotionConvWarning, match="longer than max_gap=0.01 s held"):
        motionconv.read(path, origin="world", max_gap=0.01)
    floor = motionconv.read(path, joints="tracked")
    assert abs(positions_of(floor, RECORDED)[0, :, 1].min()) > 0.01  # moved onto the floor
    assert np.abs(positions_of(floor, RECORDED) - positions_of(plain, RECORDED)).max() > 0.1


def test_the_euler_branch_changes_of_a_turning_body_never_show(tmp_path, perf):
    path = tmp_path / "motcap.json"
    write_motcap(path, perf, 6.0, version="1.3")
    angles = np.asarray(json.loads(path.read_text()))[:, 16]
    assert np.abs(np.diff(angles[:, 1])).max() > 3.0  # yaw jumps to the other branch
    motion = convert(tmp_path, path, "--origin", "world")
    hips = ops.forward_kinematics(motion)[1][:, motion.skeleton.index("hips_joint")]
    step = np.degrees(rot.quat_angle(hips[1:], hips[:-1]))
    assert step.max() < 10.0


def test_glitches_of_real_takes_are_gaps_and_reported(tmp_path):
    perf = Performance(seed=0, hips_still=True, amplitude=0.5)
    path = tmp_path / "motcap.json"
    take = write_motcap(
        path,
        perf,
        6.0,
        version="1.3",
        snaps=((40, 3, 30.0),),
        zero_joints=((70, 4), (71, 10)),
        broken_angles=(100, 101, 120),
    )
    with pytest.warns(MotionConvWarning) as caught:
        motion = motionconv.read(path, origin="world", joints="tracked")
    text = " ".join(str(w.message) for w in caught)
    assert "2 sample(s) hold a joint at exactly 0, 0, 0" in text
    assert "6 sample(s) whose body heading jumps" in text
    ours = positions_of(motion, RECORDED)
    truth = take.world[:, [builtin().names.index(n) for n in RECORDED]]
    err = np.linalg.norm(ours - truth[: motion.frame_count], axis=-1).max(axis=1)
    assert err[~take.gaps[: motion.frame_count]].max() < 5e-5
    assert err[take.gaps[: motion.frame_count]].max() < 0.1  # interpolated across the gap


def test_no_limb_spins_about_itself(tmp_path):
    """Knees and elbows that bend one way, as real ones, straighten and over-straighten a
    little: the thigh, shin, upper arm and forearm turn as the truth does whenever the limb
    is clearly bent, and never spin while it is straight."""
    hinged = Performance(seed=2, hips_still=True, hinges=True)
    path = tmp_path / "motcap.json"
    take = write_motcap(path, hinged, 20.0, version="1.3")
    motion = convert(tmp_path, path, "--origin", "world")
    world_rot = ops.forward_kinematics(motion)[1]
    times = take.times[: motion.frame_count]
    anchor_q, _ = hinged.anchor(times)
    # The BVH's rest orientations are identity: its world rotations are ARKit's times the
    # inverse of the rest pose's world rotations.
    rest_world = ops.rest_world(builtin().skeleton())[0]
    true_rot = rot.quat_multiply(
        rot.quat_multiply(anchor_q[:, None], hinged.model(times)[0]), rot.quat_conjugate(rest_world)
    )
    names = builtin().names
    for upper, lower in (
        ("left_upLeg_joint", "left_leg_joint"),
        ("right_arm_joint", "right_forearm_joint"),
    ):
        j = names.index(lower)
        bend = np.abs(hinged.local(times)[0][:, j, 2])  # sin(half the knee's angle)
        clear = bend > np.sin(np.radians(20.0) / 2)
        straight = bend < np.sin(np.radians(3.0) / 2)
        assert clear.sum() > 50 and straight.sum() > 5  # both happen in this take
        for name in (upper, lower):
            ours = world_rot[:, motion.skeleton.index(name)]
            true = true_rot[:, names.index(name)]
            err = np.degrees(rot.quat_angle(ours, true))
            assert err[clear].max() < 0.5, name
            assert err.max() < 90.0, name  # never the half turn of a spin
            step = np.degrees(rot.quat_angle(ours[1:], ours[:-1]))
            true_step = np.degrees(rot.quat_angle(true[1:], true[:-1]))
            assert step.max() < true_step.max() + 15.0, name


@pytest.mark.parametrize(
    "content, match",
    [
        ("[[[1,2,3]]]", "sample 0: a sample must hold 17 triplets, got 1"),
        (
            json.dumps([[[0.1, 0.2, 0.3]] * 17, [[0.1, 0.2, 0.3]] * 16 + [[1, 2]]]),
            "sample 1, triplet 16 .anchor rotation.: expected 3 numbers, got 2",
        ),
        (
            json.dumps([[[0.1, 0.2, 0.3]] * 5 + [[0.1, "x", 0.3]] + [[0.1, 0.2, 0.3]] * 11]),
            r"sample 0, triplet 5 \(left_shoulder_1_joint\): expected numbers, got str",
        ),
        (
            json.dumps({"moto": [[[1, 2, 3]] * 17] * 3, "frame": [[[0]], [[1]]]}),
            "'frame' must hold one index per sample",
        ),
        (
            json.dumps({"moto": [[[1, 2, 3]] * 17] * 3, "frame": [[[0]], [[2]], [[1]]]}),
            "frame, sample 2: frame index 1 is less than the one before",
        ),
        (
            json.dumps({"moto": [[[1, 2, 3]] * 17] * 3, "frame": [[[0]], [[1]], [[10**15]]]}),
            "frame, sample 2: frame index jumps from 1 to 1000000000000000",
        ),
        (
            json.dumps({"moto": [[[1, 2, 3]] * 17] * 2, "frame": [[[0]], [[1.5]]]}),
            "frame, sample 1: a frame index must be one whole number",
        ),
    ],
)
def test_bad_takes_get_one_line_naming_the_sample_and_triplet(tmp_path, content, match, capsys):
    path = tmp_path / "motcap.json"
    path.write_text(content)
    with pytest.raises(motionconv.ReadError, match=match):
        motionconv.read(path)
    assert arkit2bvh([str(path), str(tmp_path / "o.bvh")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "motcap.json" in err[0]
    assert not (tmp_path / "o.bvh").exists()


def test_a_truncated_take_names_the_sample_and_triplet_it_ends_in(tmp_path, perf):
    path = tmp_path / "motcap.json"
    write_motcap(path, perf, 1.0, version="1.3")
    text = path.read_text()
    cut = text.index("[[", 1)  # start of sample 0
    for _ in range(3):
        cut = text.index("[[", cut + 2)  # start of sample 3
    cut = text.index("],[", cut) + 3  # into triplet 1 of sample 3
    path.write_text(text[: cut + 4])
    with pytest.raises(motionconv.ReadError, match="in sample 3, triplet 1"):
        motionconv.read(path)


# -- tyraX ------------------------------------------------------------------------------

LAST_FRAME = 4 + 64 * 92  # bytes of one frame of a 91-joint take


def test_tmocap_takes_convert_exactly(tmp_path):
    perf = Performance(seed=1)
    times = update_times(3.0, start=perf.start, jitter=0.0)
    path = write_tmocap(tmp_path / "take.tmocap", perf, times)
    motion = convert(tmp_path, path, "--origin", "world", "--joints", "all")
    assert motion.fps == 60 and motion.frame_count == len(times)
    truth = perf.world_positions(times)
    order = [motion.skeleton.index(n) for n in perf.names]
    assert np.abs(world_positions(motion)[:, order] - truth).max() < 5e-4


@pytest.mark.parametrize(
    "damage, match",
    [
        (lambda d: b"TMCQ" + d[4:], "not a tyraX take: magic"),
        (lambda d: d[:4] + (2).to_bytes(4, "little") + d[8:], "version 2 is not supported"),
        (
            lambda d: d[:16] + (99999).to_bytes(4, "little") + d[20:],
            "joint table|rest pose|frames|parent",
        ),
        (lambda d: d[:20] + (1000).to_bytes(4, "little") + d[24:], "says 1000 frames"),
        (lambda d: d[:-100], "ends after"),
        (lambda d: d[:20], "28-byte header"),
        (
            lambda d: d[:-LAST_FRAME] + np.float32(1e9).tobytes() + d[-LAST_FRAME + 4 :],
            "timestamps span 1e\\+09 s",
        ),
    ],
)
def test_bad_tmocap_takes_are_refused_in_one_line(tmp_path, damage, match):
    perf = Performance(seed=1)
    path = write_tmocap(tmp_path / "take.tmocap", perf, update_times(0.5, start=perf.start))
    path.write_bytes(damage(path.read_bytes()))
    with pytest.raises(motionconv.ReadError, match=match):
        motionconv.read(path)
