"""ARKit capture -> BVH -> read back, against the synthetic performer's true positions."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

import motionconv
from motionconv import MotionConvWarning, ops
from motionconv.io.plugins import registry
from motionconv_arkit.synthetic import Performance, timestamps, write_capture

from ...support import world_positions

TENTH_MM = 1e-4


@pytest.fixture(scope="module")
def perf():
    return Performance(seed=0)


def to_bvh_and_back(tmp_path, capture, name="out.bvh", read=None, write=None):
    read = {"origin": "world", "joints": "all", **(read or {})}
    out = tmp_path / name
    motionconv.convert(capture, out, read_options=read, write_options=write or {}, force=True)
    return motionconv.read(out)


def grid_times(start, motion):
    return start + np.arange(motion.frame_count) / motion.fps


@pytest.mark.parametrize("kind", ["model", "local"])
@pytest.mark.parametrize("name", ["cap.jsonl", "cap.json", "cap.jsonl.gz", "cap.json.gz"])
def test_every_joint_matches_the_truth_within_a_tenth_of_a_millimetre(tmp_path, perf, kind, name):
    times = timestamps(2.0, 60.0)
    capture = write_capture(tmp_path / name, perf, times, kind=kind)
    motion = to_bvh_and_back(tmp_path, capture)
    assert motion.skeleton.joint_count == 91
    assert motion.fps == 60 and motion.frame_count == len(times)
    truth = perf.world_positions(times)
    err = np.abs(world_positions(motion) - truth).max()
    assert err < TENTH_MM, f"{err * 1000:.4f} mm"


def test_jitter_drops_and_tracking_loss_are_no_worse_than_plain_slerp(tmp_path, perf):
    times = timestamps(3.0, 60.0, jitter=0.003, drop_every=7)
    capture = write_capture(tmp_path / "j.jsonl", perf, times, untracked=(1.0, 1.1))
    with pytest.warns(MotionConvWarning) as caught:
        motion = to_bvh_and_back(tmp_path, capture)
    messages = " ".join(str(w.message) for w in caught)
    assert "not tracked" in messages
    assert f"about {len(timestamps(3.0, 60.0)) - len(times)} frame(s) missing" in messages
    assert motion.fps == 60
    grid = grid_times(times[0], motion)
    assert motion.frame_count == int(np.floor((times[-1] - times[0]) * 60 + 1e-3)) + 1
    truth = perf.world_positions(grid)
    ours = np.abs(world_positions(motion) - truth).max(axis=(1, 2))

    # Baseline, computed independently: scipy slerp of each joint's recorded local rotation
    # and linear root position over the tracked recorded frames, then forward kinematics.
    s = times - times[0]
    kept = times[~((s >= 1.0) & (s <= 1.1))]
    q, t = perf.local(kept)
    aq, ap = perf.anchor(kept)
    q[:, 0], t[:, 0] = aq, ap
    base_q = np.stack(
        [Slerp(kept, Rotation.from_quat(q[:, j]))(grid).as_quat() for j in range(q.shape[1])],
        axis=1,
    )
    base_t = np.stack(
        [[np.interp(grid, kept, t[:, j, a]) for a in range(3)] for j in range(t.shape[1])], axis=0
    ).transpose(2, 0, 1)
    base = ops.compose_world(perf.parents, base_q, base_t)[1]
    baseline = np.abs(base - truth).max(axis=(1, 2))
    assert np.all(ours <= baseline + 2e-5)
    assert ours.max() < 0.05  # the interpolated tracking loss stays within 5 cm here


def test_tracked_export_keeps_those_joints_positions(tmp_path, perf):
    times = timestamps(2.0, 60.0)
    capture = write_capture(tmp_path / "t.jsonl", perf, times)
    motion = to_bvh_and_back(tmp_path, capture, read={"joints": "tracked"})
    assert motion.skeleton.joint_count == 28
    truth = perf.world_positions(times)
    idx = [perf.names.index(n) for n in motion.skeleton.names]
    assert np.abs(world_positions(motion) - truth[:, idx]).max() < TENTH_MM
    # Dropped fingers, toes and face leave End Sites along the removed chains.
    sk = motion.skeleton
    for leaf in ("left_hand_joint", "right_hand_joint", "head_joint", "left_foot_joint"):
        assert sk.index(leaf) in sk.tip_parents


def test_body_joints(tmp_path, perf):
    capture = write_capture(tmp_path / "b.jsonl", perf, timestamps(1.0, 60.0))
    motion = to_bvh_and_back(tmp_path, capture, read={"joints": "body"})
    assert motion.skeleton.joint_count == 32
    assert not any("Index" in n or "eye" in n for n in motion.skeleton.names)


def test_euler_channels_never_jump_a_full_turn_through_long_turning_takes(tmp_path):
    perf = Performance(seed=3, amplitude=2.5)  # large swings reach gimbal lock
    times = timestamps(12.0, 60.0)
    capture = write_capture(tmp_path / "spin.jsonl", perf, times)
    out = tmp_path / "spin.bvh"
    motionconv.convert(capture, out, read_options={"origin": "world", "joints": "all"})
    text = out.read_text()
    data = np.loadtxt(text.split("Frame Time:")[1].split("\n", 1)[1].splitlines())
    channels = [ln.split()[2:] for ln in text.splitlines() if "CHANNELS" in ln]
    kinds = [c for chans in channels for c in chans]
    rot_cols = [i for i, c in enumerate(kinds) if c.endswith("rotation")]
    steps = np.abs(np.diff(data[:, rot_cols], axis=0))
    assert steps.max() < 90, f"a channel jumps {steps.max():.1f} degrees between frames"
    # The take really turns more than a full turn, so the root's Y (middle) channel passes
    # gimbal lock at +-90 degrees several times.
    forward = motionconv.rotations.quat_apply(perf.anchor(times)[0], [0, 0, 1])
    heading = np.unwrap(np.arctan2(forward[:, 0], forward[:, 2]))
    assert np.ptp(heading) > 2 * np.pi
    assert np.abs(data[:, rot_cols[1]]).max() > 80
    back = motionconv.read(out)
    assert np.abs(world_positions(back) - perf.world_positions(times)).max() < TENTH_MM


def test_truncated_capture_keeps_its_complete_frames(tmp_path, perf):
    times = timestamps(1.0, 60.0)
    for name in ("cut.jsonl", "cut.json"):
        capture = write_capture(tmp_path / name, perf, times, truncate=True)
        with pytest.warns(MotionConvWarning, match="complete frame"):
            motion = motionconv.read(capture, joints="all", origin="world")
        assert motion.frame_count == len(times) - 1
        truth = perf.world_positions(times[:-1])
        assert np.abs(world_positions(motion) - truth).max() < TENTH_MM


def test_truncated_gzip_capture_keeps_its_complete_frames(tmp_path, perf):
    times = timestamps(1.0, 60.0)
    capture = write_capture(tmp_path / "cut.jsonl.gz", perf, times)
    data = capture.read_bytes()
    capture.write_bytes(data[: int(len(data) * 0.7)])
    with pytest.warns(MotionConvWarning, match="ends early"):
        motion = motionconv.read(capture, joints="all", origin="world")
    assert 10 < motion.frame_count < len(times)
    truth = perf.world_positions(times[: motion.frame_count])
    assert np.abs(world_positions(motion) - truth).max() < TENTH_MM


def test_fps_option_resamples_onto_an_exact_grid(tmp_path, perf):
    times = timestamps(2.0, 60.0, jitter=0.002)
    capture = write_capture(tmp_path / "f.jsonl", perf, times)
    motion = to_bvh_and_back(tmp_path, capture, read={"fps": 30})
    assert motion.fps == 30 and motion.frame_count == 61
    truth = perf.world_positions(grid_times(times[0], motion))
    assert np.abs(world_positions(motion) - truth).max() < 0.01


def test_nominal_rate_snaps_jittery_timestamps(tmp_path, perf):
    times = timestamps(2.0, 30.0, jitter=0.004)
    capture = write_capture(tmp_path / "n.jsonl", perf, times)
    assert motionconv.read(capture).fps == 30


def test_long_gaps_are_held_and_reported_short_ones_interpolated(tmp_path, perf):
    times = timestamps(3.0, 60.0)
    capture = write_capture(tmp_path / "g.jsonl", perf, times, untracked=(1.0, 1.5))
    with pytest.warns(MotionConvWarning, match="longer than max_gap=0.25 s held"):
        held = motionconv.read(capture, joints="all", origin="world")
    k = np.arange(held.frame_count)
    inside = (k / 60 > 0.99) & (k / 60 < 1.51)  # untracked frames 1.0 s ... 1.5 s
    pos = world_positions(held)
    # Held: every frame inside the gap repeats the last tracked pose.
    assert np.abs(np.diff(pos[inside], axis=0)).max() < 1e-12
    assert not held.valid[inside].any() and held.valid[~inside].all()
    interpolated = motionconv.read(capture, joints="all", origin="world", max_gap=1.0)
    assert np.abs(np.diff(world_positions(interpolated)[inside], axis=0)).max() > 1e-4


def test_origin_floor_first_frame_and_world(tmp_path, perf):
    times = timestamps(2.0, 60.0)
    capture = write_capture(tmp_path / "o.jsonl", perf, times)
    floor = motionconv.read(capture, joints="all")  # the default origin
    p = world_positions(floor)
    root = floor.skeleton.index("root")
    np.testing.assert_allclose(p[0, root, [0, 2]], 0, atol=1e-9)
    forward = motionconv.rotations.quat_apply(floor.rotations[0, root], [0, 0, 1])
    assert abs(forward[0]) < 1e-9 and forward[2] > 0
    feet = [i for i, n in enumerate(floor.skeleton.names) if "foot" in n or "toes" in n]
    assert abs(p[:, feet, 1].min()) < 1e-9
    first = motionconv.read(capture, joints="all", origin="first-frame")
    np.testing.assert_allclose(world_positions(first)[0, root], 0, atol=1e-9)
    world = motionconv.read(capture, joints="all", origin="world")
    assert np.abs(world_positions(world) - perf.world_positions(times)).max() < TENTH_MM
    # The three differ by one rigid motion: distances between joints are the same.
    d = np.linalg.norm(p[:, 5] - p[:, 50], axis=-1)
    np.testing.assert_allclose(
        d,
        np.linalg.norm(world_positions(world)[:, 5] - world_positions(world)[:, 50], axis=-1),
        atol=1e-9,
    )


def test_rotation_order_and_units_options(tmp_path, perf):
    capture = write_capture(tmp_path / "u.jsonl", perf, timestamps(1.0, 60.0))
    out = tmp_path / "zxy_cm.bvh"
    motionconv.convert(
        capture,
        out,
        read_options={"origin": "world", "joints": "all"},
        write_options={"rotation_order": "ZXY", "units": "cm"},
    )
    text = out.read_text()
    assert text.count("Zrotation Xrotation Yrotation") == 91
    leg = text.split("JOINT left_leg_joint")[1].split("OFFSET")[1].split("\n")[0]
    expected = np.array(builtin_offsets()["left_leg_joint"]) * 100  # centimetres
    np.testing.assert_allclose([float(v) for v in leg.split()], expected, atol=1e-3)
    back = motionconv.read(out, units="cm")
    assert (
        np.abs(world_positions(back) - perf.world_positions(timestamps(1.0, 60.0))).max() < TENTH_MM
    )


def builtin_offsets():
    import json
    from importlib import resources

    data = json.loads(
        resources.files("motionconv_arkit").joinpath("data/skeleton.json").read_text()
    )
    return dict(zip(data["names"], data["bvh_offsets_m"]))


def test_smoothing_reduces_jitter(tmp_path):
    perf = Performance(seed=0, amplitude=0.3)  # everyday speeds
    times = timestamps(4.0, 60.0)
    capture = write_capture(tmp_path / "noisy.jsonl", perf, times, rotation_noise=0.02)
    truth = perf.world_positions(times)
    raw = motionconv.read(capture, joints="all", origin="world")
    smooth = motionconv.read(capture, joints="all", origin="world", smooth=True)
    assert "one-euro" in smooth.meta["arkit:smoothing"]

    def jitter(p):  # RMS of the second difference: frame-to-frame shake
        return float(np.sqrt(np.mean(np.diff(p, 2, axis=0) ** 2)))

    def rms(p):
        return float(np.sqrt(np.mean((p - truth) ** 2)))

    assert jitter(world_positions(raw)) > 3 * jitter(truth)
    assert jitter(world_positions(smooth)) < 0.4 * jitter(world_positions(raw))
    # Closer to the performance than the noisy capture: lag costs less than noise.
    assert rms(world_positions(smooth)) < 0.9 * rms(world_positions(raw))


def test_estimated_scale_factor_scales_the_bones(tmp_path, perf):
    times = timestamps(1.0, 60.0)
    capture = write_capture(tmp_path / "s.jsonl", perf, times, scale_factor=1.1)
    motion = motionconv.read(capture, joints="all", origin="world")
    assert motion.meta["arkit:estimated_scale_factor"] == pytest.approx(1.1)
    assert np.abs(world_positions(motion) - perf.world_positions(times, 1.1)).max() < TENTH_MM
    ignored = motionconv.read(capture, joints="all", origin="world", scale_factor="ignore")
    assert np.abs(world_positions(ignored) - perf.world_positions(times)).max() < TENTH_MM


def test_header_skeleton_overrides_the_builtin_rest_pose(tmp_path):
    base = Performance(seed=0)
    turned = Rotation.from_quat(base.rest_rotations) * Rotation.from_euler("y", 10, degrees=True)
    perf = Performance(seed=0, rest_rotations=turned.as_quat())
    times = timestamps(1.0, 60.0)
    capture = write_capture(tmp_path / "h.jsonl", perf, times, header_skeleton=True)
    motion = motionconv.read(capture, joints="all", origin="world")
    dots = np.abs(np.sum(motion.skeleton.rest_rotations * perf.rest_rotations, axis=1))
    assert dots.min() > 1 - 1e-9
    assert np.abs(world_positions(motion) - perf.world_positions(times)).max() < TENTH_MM


def test_bone_lengths_are_validated_and_the_capture_wins(tmp_path):
    perf = Performance(seed=0, bone_scale=1.05)
    times = timestamps(1.0, 60.0)
    capture = write_capture(tmp_path / "long.jsonl", perf, times)
    with pytest.warns(MotionConvWarning, match="bone length.*differ.*using the capture's"):
        motion = motionconv.read(capture, joints="all", origin="world")
    assert np.abs(world_positions(motion) - perf.world_positions(times)).max() < TENTH_MM


def test_null_frames_and_per_joint_flags(tmp_path, perf):
    times = timestamps(1.0, 60.0)
    capture = write_capture(
        tmp_path / "null.jsonl", perf, times, null_frames=(10, 11), joint_flags=True
    )
    with pytest.warns(MotionConvWarning, match="not tracked or not filled"):
        motion = motionconv.read(capture, joints="all", origin="world")
    assert motion.frame_count == len(times)
    err = np.abs(world_positions(motion) - perf.world_positions(times)).max(axis=(1, 2))
    assert err[[10, 11]].max() < 0.01  # interpolated over the two null frames
    assert np.delete(err, [10, 11]).max() < TENTH_MM
    finger = motion.skeleton.index("left_handIndex_1_joint")
    assert not motion.valid[:, finger].any() and motion.valid[:, 0].all()


def test_a_93_joint_layout_is_read_with_its_own_names(tmp_path, perf):
    times = timestamps(0.5, 60.0)
    capture = write_capture(tmp_path / "h93.jsonl", perf, times, header_skeleton=True)
    lines = capture.read_text().split("\n")
    import json

    header = json.loads(lines[0])
    header["skeleton"]["joint_names"][5] = "left_toes_joint_beta"
    lines[0] = json.dumps(header)
    capture.write_text("\n".join(lines))
    with pytest.warns(MotionConvWarning, match="differs from ARKit's built-in"):
        motion = motionconv.read(capture, joints="all", origin="world")
    assert "left_toes_joint_beta" in motion.skeleton.names


def test_library_convert_and_arkit2bvh_give_the_same_file(tmp_path, perf):
    from motionconv.commands.main import main
    from motionconv_arkit.cli import main as arkit2bvh

    capture = write_capture(tmp_path / "same.jsonl", perf, timestamps(1.0, 60.0, jitter=0.002))
    assert (
        arkit2bvh(
            [str(capture), str(tmp_path / "a.bvh"), "--fps", "30", "--origin", "first-frame", "-q"]
        )
        == 0
    )
    assert (
        main(
            [
                "convert",
                str(capture),
                str(tmp_path / "b.bvh"),
                "-r",
                "joints=tracked",
                "-r",
                "fps=30",
                "-r",
                "origin=first-frame",
                "-q",
            ]
        )
        == 0
    )
    motionconv.convert(
        capture,
        tmp_path / "c.bvh",
        read_options={"joints": "tracked", "fps": 30, "origin": "first-frame"},
    )
    a = (tmp_path / "a.bvh").read_text()
    assert a == (tmp_path / "b.bvh").read_text() == (tmp_path / "c.bvh").read_text()
    assert a.count("JOINT") == 27  # 28 tracked joints: root + 27


def test_a_json_capture_is_recognised_by_content(tmp_path, perf):
    capture = write_capture(tmp_path / "capture.json", perf, timestamps(0.5, 60.0))
    assert registry().for_reading(capture).name == "arkit"
    other = tmp_path / "other.json"
    other.write_text('{"hello": "world"}')
    with pytest.raises(motionconv.UnknownFormatError):
        motionconv.read(other)


def test_smoothing_has_one_set_of_defaults(tmp_path, perf):
    from motionconv_arkit.smoothing import smooth_motion

    capture = write_capture(tmp_path / "c.jsonl", perf, timestamps(1.0, 60.0), rotation_noise=0.02)
    by_option = motionconv.read(capture, smooth=True)
    by_function = smooth_motion(motionconv.read(capture))
    assert np.abs(world_positions(by_option) - world_positions(by_function)).max() < 1e-12
