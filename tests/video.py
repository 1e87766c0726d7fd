"""Video estimators' files made from a clean studio take, for the joints reader's tests
(issue 42): each layout's points (Human3.6M-17, BlazePose-33, Kinect v2-25) placed on the
studio take with our own forward kinematics (a joint's position, or a point riding rigidly
on a joint, such as a heel on the foot), then put in the estimator's axes and units, with
the bones' lengths wobbling by 1-3 cm and a few millimetres of jitter. Nothing of the
reader's is used here: the tables below are written from the estimators' documentation.
"""

from __future__ import annotations

import numpy as np

import motionconv
from motionconv.body.roles import match_roles

from .support import rest_pose, world_positions

# A point: ("at", role) a role joint's position; ("on", role, (left, up, forward)) a point
# riding on a role joint, that far from it in the body's axes at rest (metres; "left" is
# toward the figure's own side for sided roles); ("mid", a, b) the middle of two points.
Spec = tuple

H36M_POINTS: list[Spec] = [
    ("at", "hips"),
    ("at", "rightUpperLeg"), ("at", "rightLowerLeg"), ("at", "rightFoot"),
    ("at", "leftUpperLeg"), ("at", "leftLowerLeg"), ("at", "leftFoot"),
    ("on", "chest", (0.0, -0.12, 0.0)),  # spine: the middle of the back
    ("on", "chest", (0.0, 0.12, 0.0)),  # thorax: between the shoulders
    ("on", "head", (0.0, 0.04, 0.10)),  # neck/nose
    ("on", "head", (0.0, 0.14, 0.0)),  # the head's top
    ("at", "leftUpperArm"), ("at", "leftLowerArm"), ("at", "leftHand"),
    ("at", "rightUpperArm"), ("at", "rightLowerArm"), ("at", "rightHand"),
]  # fmt: skip

_FACE = [
    ("on", "head", (0.0, 0.03, 0.10)),  # nose
    *[("on", "head", (x, 0.06, 0.085)) for x in (0.015, 0.03, 0.045, -0.015, -0.03, -0.045)],
    ("on", "head", (0.075, 0.04, 0.0)), ("on", "head", (-0.075, 0.04, 0.0)),  # ears
    ("on", "head", (0.025, -0.01, 0.09)), ("on", "head", (-0.025, -0.01, 0.09)),  # mouth
]  # fmt: skip
BLAZEPOSE_POINTS: list[Spec] = (
    _FACE
    + [
        p
        for part in (
            [("at", "{s}UpperArm")],
            [("at", "{s}LowerArm")],
            [("at", "{s}Hand")],
            [("on", "{s}Hand", (0.08, 0.0, -0.03))],  # pinky
            [("on", "{s}Hand", (0.09, 0.0, 0.02))],  # index
            [("on", "{s}Hand", (0.04, -0.01, 0.05))],  # thumb
            [("at", "{s}UpperLeg")],
            [("at", "{s}LowerLeg")],
            [("at", "{s}Foot")],
            [("on", "{s}Foot", (0.0, -0.07, -0.05))],  # heel
            [("on", "{s}Foot", (0.0, -0.08, 0.15))],  # foot index
        )
        for side in ("left", "right")
        for p in [(part[0][0], part[0][1].format(s=side), *part[0][2:])]
    ]
)
# (MediaPipe's order interleaves the sides: 11 left shoulder, 12 right, ... 31, 32)

KINECT_POINTS: list[Spec] = [
    ("at", "hips"),  # SpineBase
    ("on", "chest", (0.0, -0.12, 0.0)),  # SpineMid
    ("on", "neck", (0.0, 0.06, 0.0)),  # Neck
    ("on", "head", (0.0, 0.08, 0.0)),  # Head
]
for _side in ("left", "right"):
    KINECT_POINTS += [
        ("at", f"{_side}UpperArm"),
        ("at", f"{_side}LowerArm"),
        ("at", f"{_side}Hand"),
        ("on", f"{_side}Hand", (0.07, 0.0, 0.0)),  # HandLeft
    ]
for _side in ("left", "right"):
    KINECT_POINTS += [
        ("at", f"{_side}UpperLeg"),
        ("at", f"{_side}LowerLeg"),
        ("at", f"{_side}Foot"),
        ("on", f"{_side}Foot", (0.0, -0.05, 0.13)),  # FootLeft
    ]
KINECT_POINTS += [("on", "chest", (0.0, 0.12, 0.0))]  # SpineShoulder
for _side in ("left", "right"):
    KINECT_POINTS += [
        ("on", f"{_side}Hand", (0.15, 0.0, 0.0)),  # HandTip
        ("on", f"{_side}Hand", (0.04, -0.01, 0.05)),  # Thumb
    ]

POINTS = {"h36m": H36M_POINTS, "blazepose": BLAZEPOSE_POINTS, "kinect": KINECT_POINTS}


def _rest_axes(motion: motionconv.Motion) -> np.ndarray:
    """(3, 3) the body's axes at rest as columns: its left, up and forward."""
    pos = world_positions(rest_pose(motion.skeleton))[0]
    roles = match_roles(motion.skeleton).roles
    left = pos[roles["leftUpperLeg"]] - pos[roles["rightUpperLeg"]]
    left[1] = 0.0
    left /= np.linalg.norm(left)
    up = np.array([0.0, 1.0, 0.0])
    return np.stack([left, up, np.cross(left, up)], axis=1)


def studio_points(motion: motionconv.Motion, layout: str) -> np.ndarray:
    """(F, P, 3) the layout's points on ``motion`` (metres, Y up), rigid on its joints."""
    roles = match_roles(motion.skeleton).roles
    pos, world = motionconv.ops.forward_kinematics(motion)
    rest_world = motionconv.ops.forward_kinematics(rest_pose(motion.skeleton))[1][0]
    axes = _rest_axes(motion)
    out = []
    for spec in POINTS[layout]:
        joint = roles[spec[1]]
        if spec[0] == "at":
            out.append(pos[:, joint])
            continue
        offset = np.array(spec[2], dtype=float)
        if spec[1].startswith("right"):
            offset[0] = -offset[0]
        at_rest = axes @ offset  # world, at rest
        local = motionconv.rotations.quat_apply(
            motionconv.rotations.quat_conjugate(rest_world[joint]), at_rest
        )
        out.append(pos[:, joint] + motionconv.rotations.quat_apply(world[:, joint], local))
    return np.stack(out, axis=1)


def wobbled(points: np.ndarray, seed: int, fps: float) -> np.ndarray:
    """``points`` (F, P, 3) as an estimator guesses them, each point on its own: a slow
    drift of 0.3-0.8 cm a point on each axis (the bones' lengths wobble by 1.5-3 cm) and 2-4 mm of
    jitter correlated over a couple of frames."""
    rng = np.random.default_rng(seed)
    frames, count = points.shape[:2]
    t = np.arange(frames) / fps
    rate = rng.uniform(0.2, 1.0, (count, 3))
    phase = rng.uniform(0.0, 2 * np.pi, (count, 3))
    size = rng.uniform(0.003, 0.008, (count, 1))
    drift = size * np.sin(2 * np.pi * rate * t[:, None, None] + phase)
    jitter = rng.normal(0.0, 1.0, points.shape)
    jitter = 0.5 * (jitter + np.roll(jitter, 1, axis=0))
    return points + drift + rng.uniform(0.002, 0.004) * jitter


def in_estimator_axes(points: np.ndarray, layout: str) -> np.ndarray:
    """Y-up metres to the estimator's own: Human3.6M Z up (VideoPose3D's world), BlazePose
    Y down about the hips' centre (world landmarks), Kinect camera space in metres (Y up,
    the sensor looking along +Z at a person 2.5 m away, facing it)."""
    if layout == "h36m":
        return points @ np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]]).T  # (x, -z, y)
    if layout == "blazepose":
        centre = 0.5 * (points[:, 23:24] + points[:, 24:25])
        return (points - centre) * np.array([1.0, -1.0, -1.0])
    facing = points * np.array([-1.0, 1.0, -1.0])  # half a turn: the figure faces the sensor
    return facing + np.array([0.0, 0.0, 2.5])
