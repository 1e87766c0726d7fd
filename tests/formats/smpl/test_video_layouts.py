"""Issue 42: each video estimator's layout (Human3.6M-17, BlazePose-33, Kinect v2-25) made
from a clean studio take with our own forward kinematics (tests/video.py), in the
estimator's own axes and units, its points drifting (bones wobbling by 1.5-3 cm) and
jittering, then read back. Positions, knee and elbow angles, the trunk's lean, rigid limb
bones and no flips are measured against the clean take; a root-relative walk gets its
path back from its planted feet."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import motionconv
from motionconv.body.roles import match_roles

from ...support import EXAMPLE, MIXAMO_NAMED, read, world_positions
from ...video import in_estimator_axes, studio_points, wobbled

FPS = 30.0
TAKES = {"walk01": MIXAMO_NAMED, "walk_turn": EXAMPLE}
SUFFIX = {"h36m": ".npy", "blazepose": ".json", "kinect": ".csv"}
ROLE_POINTS = {  # the file's column of each role joint, from each estimator's own order
    "h36m": {"leftUpperLeg": 4, "rightUpperLeg": 1, "leftLowerLeg": 5, "leftFoot": 6,
             "rightLowerLeg": 2, "rightFoot": 3, "leftUpperArm": 11, "leftLowerArm": 12,
             "leftHand": 13, "rightUpperArm": 14, "rightLowerArm": 15, "rightHand": 16},
    "blazepose": {"leftUpperLeg": 23, "rightUpperLeg": 24, "leftLowerLeg": 25, "leftFoot": 27,
                  "rightLowerLeg": 26, "rightFoot": 28, "leftUpperArm": 11, "leftLowerArm": 13,
                  "leftHand": 15, "rightUpperArm": 12, "rightLowerArm": 14, "rightHand": 16},
    "kinect": {"leftUpperLeg": 12, "rightUpperLeg": 16, "leftLowerLeg": 13, "leftFoot": 14,
               "rightLowerLeg": 17, "rightFoot": 18, "leftUpperArm": 4, "leftLowerArm": 5,
               "leftHand": 6, "rightUpperArm": 8, "rightLowerArm": 9, "rightHand": 10},
}  # fmt: skip
LIMB_BONES = [(f"{s}{a}", f"{s}{b}") for s in ("left", "right")
              for a, b in (("UpperLeg", "LowerLeg"), ("LowerLeg", "Foot"),
                           ("UpperArm", "LowerArm"), ("LowerArm", "Hand"))]  # fmt: skip


def write_as_estimator(points: np.ndarray, layout: str, path) -> None:
    """``points`` (F, P, 3, the estimator's axes) as the estimator's own file: a .npy of
    (F, 17, 3), MediaPipe JSON frames of {x, y, z} landmarks, a Kinect CSV row per frame
    (timestamp in 100 ns ticks, then x, y, z and a tracking state per joint)."""
    if layout == "h36m":
        np.save(path, points.astype(np.float32))
    elif layout == "blazepose":
        frames = [[{"x": x, "y": y, "z": z, "visibility": 0.99} for x, y, z in f] for f in points]
        path.write_text(json.dumps([{"keypoints3D": f} for f in frames]))
    else:
        ticks = (np.arange(len(points)) / FPS * 1e7).astype(np.int64) + 898102936
        rows = [
            ",".join([str(t)] + [f"{x:.6f},{y:.6f},{z:.6f},2" for x, y, z in frame]) + ","
            for t, frame in zip(ticks, points, strict=True)
        ]
        path.write_text("\n".join(rows) + "\n")


def _angle(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    cos = np.sum(u * v, -1) / np.linalg.norm(u, axis=-1) / np.linalg.norm(v, axis=-1)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def _turned_onto(ours: np.ndarray, theirs: np.ndarray) -> np.ndarray:
    """``ours`` (F, P, 3) turned about +Y by the one angle that best lays it on ``theirs``
    (the Kinect faces its sensor: the file's heading is the camera's)."""
    a, b = ours.reshape(-1, 3)[:, [0, 2]], theirs.reshape(-1, 3)[:, [0, 2]]
    h = a.T @ b
    turn = -np.arctan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
    c, s = np.cos(turn), np.sin(turn)
    return ours @ np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]).T


@pytest.fixture(scope="module")
def clean_takes():
    return {name: motionconv.ops.resample(read(path), FPS) for name, path in TAKES.items()}


@pytest.mark.parametrize("layout", list(SUFFIX))
@pytest.mark.parametrize("take", list(TAKES))
def test_a_layout_from_a_studio_take_comes_back_on_a_rig(clean_takes, tmp_path, take, layout):
    clean = studio_points(clean_takes[take], layout)
    noisy = wobbled(clean, seed=3, fps=FPS)
    path = tmp_path / f"{take}{SUFFIX[layout]}"
    write_as_estimator(in_estimator_axes(noisy, layout), layout, path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        motion = motionconv.read(path, fps=FPS) if layout != "kinect" else motionconv.read(path)
    assert motion.meta["joints:layout"] and motion.meta["capture:monocular"]
    assert abs(motion.fps - FPS) < 0.01 and abs(motion.frame_count - len(clean)) <= 1
    roles = match_roles(motion.skeleton).roles  # the names alone make the roles
    columns = ROLE_POINTS[layout]
    assert set(columns) <= set(roles)
    frames = min(motion.frame_count, len(clean))
    ours = world_positions(motion)[:frames, [roles[r] for r in columns]]
    theirs = clean[:frames, list(columns.values())]
    names = list(columns)

    def centred(p):  # from the hips' midpoint
        hips = 0.5 * (p[:, names.index("leftUpperLeg")] + p[:, names.index("rightUpperLeg")])
        return p - hips[:, None]

    ours, theirs = centred(ours), centred(theirs)
    ours = _turned_onto(ours, theirs)
    given = centred(noisy[:frames, list(columns.values())])
    length = {n: np.linalg.norm(theirs[:, names.index(a)] - theirs[:, names.index(b)], axis=-1)
              for n, (a, b) in {"thigh": ("leftUpperLeg", "leftLowerLeg"),
                                "shin": ("leftLowerLeg", "leftFoot"),
                                "upper": ("leftUpperArm", "leftLowerArm"),
                                "fore": ("leftLowerArm", "leftHand")}.items()}  # fmt: skip
    leg = np.mean(length["thigh"] + length["shin"])
    arm = np.mean(length["upper"] + length["fore"])
    limb = np.array([leg if "Leg" in n or "Foot" in n else arm for n in names])
    error = np.linalg.norm(ours - theirs, axis=-1)
    assert np.percentile(error / (0.01 + 0.03 * limb), 95) <= 1.0
    for side in ("left", "right"):
        for a, b, c in (("UpperLeg", "LowerLeg", "Foot"), ("UpperArm", "LowerArm", "Hand")):
            i, j, k = (names.index(f"{side}{p}") for p in (a, b, c))
            bend = [_angle(p[:, i] - p[:, j], p[:, k] - p[:, j]) for p in (ours, theirs, given)]
            off, noise = np.abs(bend[0] - bend[1]), np.abs(bend[2] - bend[1])
            # within 5 degrees at p95 (and 1 of slack), or no farther than the estimator's own
            # points (a nearly straight arm, whose angle their drift alone puts 6 degrees off)
            allowed = max(5.0, np.percentile(noise, 95)) + 1.0
            assert np.median(off) < 3.5 and np.percentile(off, 95) < allowed, (side, b)
    # the limb bones hold one length each, near the take's
    pos = world_positions(motion)
    for a, b in LIMB_BONES:
        bone = np.linalg.norm(pos[:, roles[a]] - pos[:, roles[b]], axis=-1)
        truth = np.linalg.norm(clean[:, columns[a]] - clean[:, columns[b]], axis=-1).mean()
        assert np.ptp(bone) < 0.002 and abs(bone.mean() - truth) < 0.015, (a, b)
    # no flips: no joint turns more than 60 degrees from one frame to the next
    q = motion.rotations
    step = np.degrees(2 * np.arccos(np.clip(np.abs(np.sum(q[1:] * q[:-1], -1)), 0, 1)))
    assert step.max() < 60.0, motion.skeleton.names[int(np.argmax(step.max(axis=0)))]


@pytest.mark.parametrize("layout", ["h36m", "blazepose"])
def test_a_root_relative_walk_walks_again(clean_takes, tmp_path, layout):
    """VideoPose3D's and BlazePose's joints are centred on the hips: a walk made so walks
    on the spot. Its path over the floor comes back from its planted feet."""
    clean_take = clean_takes["walk_turn"]
    clean = studio_points(clean_take, layout)
    noisy = wobbled(clean, seed=4, fps=FPS)
    hips = 0.5 * (
        clean[:, ROLE_POINTS[layout]["leftUpperLeg"]]
        + clean[:, ROLE_POINTS[layout]["rightUpperLeg"]]
    )
    # the estimator's own root is made to stay put: its pelvis joint, BlazePose's hips' centre
    root = noisy[:, 0] if layout == "h36m" else 0.5 * (noisy[:, 23] + noisy[:, 24])
    on_the_spot = noisy - root[:, None] * np.array([1.0, 0.0, 1.0])
    path = tmp_path / f"walk{SUFFIX[layout]}"
    write_as_estimator(in_estimator_axes(on_the_spot, layout), layout, path)
    with pytest.warns(motionconv.MotionConvWarning, match="root-relative"):
        motion = motionconv.read(path, fps=FPS)
    grounded, report = motionconv.ground(motion)  # marked monocular: grounded as one
    assert report.mode == "monocular"
    walked = world_positions(grounded)[:, 0, [0, 2]]
    truth = hips[:, [0, 2]]
    ours_distance = np.linalg.norm(walked[-1] - walked[0])
    true_distance = np.linalg.norm(truth[-1] - truth[0])
    # BlazePose's heels and toes show which point of the foot bears weight; Human3.6M has
    # ankles alone: its toes are put where an adult's are, so the foot rolls onto them
    share = 0.05
    assert abs(ours_distance / true_distance - 1.0) < share, (ours_distance, true_distance)
    kept = motionconv.read(path, fps=FPS, path="off")
    assert np.ptp(world_positions(kept)[:, 0, [0, 2]], axis=0).max() < 0.03  # the rigid fit
