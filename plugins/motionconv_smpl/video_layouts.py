"""The joint layouts video pose estimators write, each a table of joints in one place:

- **Human3.6M-17**, in VideoPose3D's and MotionBERT's order (0 pelvis, 1-3 right hip, knee,
  ankle, 4-6 left, 7 spine, 8 thorax, 9 neck/nose, 10 head, 11-13 left shoulder, elbow,
  wrist, 14-16 right): VideoPose3D, MotionBERT, MHFormer, PoseFormer, DigiGait.
- **BlazePose-33**: MediaPipe Pose's world landmarks (and tfjs's ``keypoints3D``,
  FreeMoCap's ``mediapipe_body_3d_xyz.npy``): the face, shoulders to the hands' pinky,
  index and thumb, hips to the heels and foot indices. It has no pelvis, spine or chest:
  they are made from the landmarks (the hips' centre, the trunk's, the shoulders'), and
  the head is the ears' centre. The heel and the foot index under each ankle fix the foot's
  twist, the pinky, index and thumb the wrist's, the shoulders and the head the chest's.
- **Kinect v2-25**: the SDK's JointType order (SpineBase ... ThumbRight).

Each row: the joint's name, its parent's, its neutral offset from the parent (metres, a
T-pose, Y up, facing +Z, the figure's left on +X: only directions matter where the take
gives the length) and the file's columns that make it (their mean). Knees and elbows rest a
little bent the way they bend (the ankle behind the knee's line, the wrist ahead of the
elbow's), which gives each its bend plane's sense: a limb never twists the other way.
"""

from __future__ import annotations

import numpy as np

from .layout import Layout

Row = tuple[str, str | None, tuple[float, float, float], tuple[int, ...]]


def _layout(name: str, rows: list[Row], roles: dict[str, str], width: int, **extra) -> Layout:
    names = tuple(r[0] for r in rows)
    parents = tuple(-1 if r[1] is None else names.index(r[1]) for r in rows)
    assert all(p < k for k, p in enumerate(parents)), name  # parents first
    return Layout(
        name,
        names,
        parents,
        np.array([r[2] for r in rows], dtype=np.float64),
        roles,
        30.0,
        columns=tuple(r[3] for r in rows),
        width=width,
        video=True,
        **extra,
    )


def _sides(rows: list[tuple[str, str | None, tuple[float, float, float], int, int]]) -> list[Row]:
    """Left and right rows from one: ``{s}`` in the names stands for the side, x mirrors."""
    out: list[Row] = []
    for side, k, mirror in (("L", 0, 1.0), ("R", 1, -1.0)):
        for name, parent, (x, y, z), left, right in rows:
            column = (left, right)[k]
            out.append(
                (
                    name.format(s=side, side=("left", "right")[k]),
                    None if parent is None else parent.format(s=side, side=("left", "right")[k]),
                    (mirror * x, y, z),
                    (column,),
                )
            )
    return out


def _ordered(rows: list[Row]) -> list[Row]:
    """The rows depth first from the root, each joint's children in the table's order:
    every parent before its children, and a file's tree printed as it branches."""
    out: list[Row] = []

    def visit(parent: str | None) -> None:
        for row in rows:
            if row[1] == parent:
                out.append(row)
                visit(row[0])

    visit(None)
    return out


LIMB_ROLES = ("UpperLeg", "LowerLeg", "Foot", "UpperArm", "LowerArm", "Hand")


def _limb_roles(joints: tuple[str, ...], name: str) -> dict[str, str]:
    """The limbs' roles, both sides: ``joints`` the joint part of each of LIMB_ROLES, named
    by ``name`` with {side} (left), {Side} (Left) or {S} (L) for the side."""
    return {
        f"{side}{role}": name.format(side=side, Side=side.title(), S=side[0].upper(), joint=joint)
        for side in ("left", "right")
        for role, joint in zip(LIMB_ROLES, joints, strict=True)
    }


# ---- Human3.6M-17 -------------------------------------------------------------------------

H36M_ROWS: list[Row] = [
    ("Pelvis", None, (0.0, 0.95, 0.0), (0,)),
    ("RHip", "Pelvis", (-0.13, 0.0, 0.0), (1,)),
    ("RKnee", "RHip", (0.0, -0.44, 0.0), (2,)),
    ("RAnkle", "RKnee", (0.0, -0.44, -0.03), (3,)),
    ("LHip", "Pelvis", (0.13, 0.0, 0.0), (4,)),
    ("LKnee", "LHip", (0.0, -0.44, 0.0), (5,)),
    ("LAnkle", "LKnee", (0.0, -0.44, -0.03), (6,)),
    ("Spine", "Pelvis", (0.0, 0.23, 0.0), (7,)),
    ("Thorax", "Spine", (0.0, 0.25, 0.0), (8,)),
    ("Nose", "Thorax", (0.0, 0.1, 0.06), (9,)),
    ("Head", "Nose", (0.0, 0.11, -0.03), (10,)),
    ("LShoulder", "Thorax", (0.14, -0.02, 0.0), (11,)),
    ("LElbow", "LShoulder", (0.28, 0.0, 0.0), (12,)),
    ("LWrist", "LElbow", (0.25, 0.0, 0.03), (13,)),
    ("RShoulder", "Thorax", (-0.14, -0.02, 0.0), (14,)),
    ("RElbow", "RShoulder", (-0.28, 0.0, 0.0), (15,)),
    ("RWrist", "RElbow", (-0.25, 0.0, 0.03), (16,)),
]
H36M_ROLES = {
    "hips": "Pelvis",
    "spine": "Spine",
    "chest": "Thorax",
    "neck": "Nose",
    "head": "Head",
    **_limb_roles(("Hip", "Knee", "Ankle", "Shoulder", "Elbow", "Wrist"), "{S}{joint}"),
}
H36M = _layout(
    "Human3.6M-17",
    _ordered(H36M_ROWS),
    H36M_ROLES,
    17,
    ahead=(("Thorax", "Nose"),),
)

# ---- BlazePose-33 ---------------------------------------------------------------------------

BLAZEPOSE_LANDMARKS = (
    "nose", "left_eye_inner", "left_eye", "left_eye_outer", "right_eye_inner", "right_eye",
    "right_eye_outer", "left_ear", "right_ear", "mouth_left", "mouth_right",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist",
    "right_wrist", "left_pinky", "right_pinky", "left_index", "right_index", "left_thumb",
    "right_thumb", "left_hip", "right_hip", "left_knee", "right_knee", "left_ankle",
    "right_ankle", "left_heel", "right_heel", "left_foot_index", "right_foot_index",
)  # fmt: skip
_BP = {n: k for k, n in enumerate(BLAZEPOSE_LANDMARKS)}
BLAZEPOSE_ROWS: list[Row] = [
    ("hips_centre", None, (0.0, 0.95, 0.0), (_BP["left_hip"], _BP["right_hip"])),
    ("left_hip", "hips_centre", (0.09, 0.0, 0.0), (_BP["left_hip"],)),
    ("right_hip", "hips_centre", (-0.09, 0.0, 0.0), (_BP["right_hip"],)),
    (
        "trunk_centre",
        "hips_centre",
        (0.0, 0.25, 0.0),
        tuple(_BP[n] for n in ("left_hip", "right_hip", "left_shoulder", "right_shoulder")),
    ),  # fmt: skip
    (
        "shoulders_centre",
        "trunk_centre",
        (0.0, 0.25, 0.0),
        (_BP["left_shoulder"], _BP["right_shoulder"]),
    ),  # fmt: skip
    ("head_centre", "shoulders_centre", (0.0, 0.2, 0.0), (_BP["left_ear"], _BP["right_ear"])),
    ("nose", "head_centre", (0.0, -0.01, 0.1), (_BP["nose"],)),
]
BLAZEPOSE_ROWS += [
    (name, "head_centre", offset, (_BP[name],))
    for name, offset in (
        ("left_eye_inner", (0.015, 0.03, 0.09)),
        ("left_eye", (0.03, 0.03, 0.085)),
        ("left_eye_outer", (0.045, 0.03, 0.08)),
        ("right_eye_inner", (-0.015, 0.03, 0.09)),
        ("right_eye", (-0.03, 0.03, 0.085)),
        ("right_eye_outer", (-0.045, 0.03, 0.08)),
        ("left_ear", (0.075, 0.0, 0.0)),
        ("right_ear", (-0.075, 0.0, 0.0)),
        ("mouth_left", (0.025, -0.04, 0.09)),
        ("mouth_right", (-0.025, -0.04, 0.09)),
    )
]
BLAZEPOSE_ROWS += _sides(
    [
        ("{side}_shoulder", "shoulders_centre", (0.17, 0.0, 0.0), _BP["left_shoulder"], 12),
        ("{side}_elbow", "{side}_shoulder", (0.27, 0.0, 0.0), 13, 14),
        ("{side}_wrist", "{side}_elbow", (0.25, 0.0, 0.03), 15, 16),
        ("{side}_pinky", "{side}_wrist", (0.08, 0.0, -0.03), 17, 18),
        ("{side}_index", "{side}_wrist", (0.09, 0.0, 0.02), 19, 20),
        ("{side}_thumb", "{side}_wrist", (0.04, 0.0, 0.05), 21, 22),
        ("{side}_knee", "{side}_hip", (0.0, -0.42, 0.0), 25, 26),
        ("{side}_ankle", "{side}_knee", (0.0, -0.42, -0.03), 27, 28),
        ("{side}_heel", "{side}_ankle", (0.0, -0.06, -0.05), 29, 30),
        ("{side}_foot_index", "{side}_ankle", (0.0, -0.07, 0.15), 31, 32),
    ]
)
BLAZEPOSE_ROWS = _ordered(BLAZEPOSE_ROWS)


BLAZEPOSE_ROLES = {
    "hips": "hips_centre",
    "spine": "trunk_centre",
    "chest": "shoulders_centre",
    "head": "head_centre",
    **_limb_roles(("hip", "knee", "ankle", "shoulder", "elbow", "wrist"), "{side}_{joint}"),
}
BLAZEPOSE = _layout(
    "BlazePose-33",
    BLAZEPOSE_ROWS,
    BLAZEPOSE_ROLES,
    33,
    ahead=(("left_heel", "left_foot_index"), ("right_heel", "right_foot_index")),
)

# ---- Kinect v2-25 ---------------------------------------------------------------------------

KINECT_JOINTS = (
    "SpineBase", "SpineMid", "Neck", "Head", "ShoulderLeft", "ElbowLeft", "WristLeft",
    "HandLeft", "ShoulderRight", "ElbowRight", "WristRight", "HandRight", "HipLeft",
    "KneeLeft", "AnkleLeft", "FootLeft", "HipRight", "KneeRight", "AnkleRight", "FootRight",
    "SpineShoulder", "HandTipLeft", "ThumbLeft", "HandTipRight", "ThumbRight",
)  # fmt: skip
_K = {n: k for k, n in enumerate(KINECT_JOINTS)}
KINECT_ROWS: list[Row] = [
    ("SpineBase", None, (0.0, 0.95, 0.0), (_K["SpineBase"],)),
    ("SpineMid", "SpineBase", (0.0, 0.3, 0.0), (_K["SpineMid"],)),
    ("SpineShoulder", "SpineMid", (0.0, 0.22, 0.0), (_K["SpineShoulder"],)),
    ("Neck", "SpineShoulder", (0.0, 0.07, 0.0), (_K["Neck"],)),
    ("Head", "Neck", (0.0, 0.14, 0.0), (_K["Head"],)),
]
for _side, _s in (("Left", 1.0), ("Right", -1.0)):
    KINECT_ROWS += [
        (
            f"{n}{_side}",
            f"{p}{_side}" if p != "SpineShoulder" and p != "SpineBase" else p,
            (_s * x, y, z),
            (_K[f"{n}{_side}"],),
        )  # fmt: skip
        for n, p, (x, y, z) in (
            ("Shoulder", "SpineShoulder", (0.17, -0.04, 0.0)),
            ("Elbow", "Shoulder", (0.27, 0.0, 0.0)),
            ("Wrist", "Elbow", (0.25, 0.0, 0.03)),
            ("Hand", "Wrist", (0.07, 0.0, 0.0)),
            ("HandTip", "Hand", (0.08, 0.0, 0.0)),
            ("Thumb", "Wrist", (0.04, 0.0, 0.05)),
            ("Hip", "SpineBase", (0.08, -0.05, 0.0)),
            ("Knee", "Hip", (0.0, -0.42, 0.0)),
            ("Ankle", "Knee", (0.0, -0.42, -0.03)),
            ("Foot", "Ankle", (0.0, -0.06, 0.12)),
        )
    ]
KINECT_ROWS = _ordered(KINECT_ROWS)
KINECT_ROLES = {
    "hips": "SpineBase",
    "spine": "SpineMid",
    "chest": "SpineShoulder",
    "neck": "Neck",
    "head": "Head",
    **_limb_roles(("Hip", "Knee", "Ankle", "Shoulder", "Elbow", "Wrist"), "{joint}{Side}"),
}
KINECT = _layout(
    "Kinect-v2-25",
    KINECT_ROWS,
    KINECT_ROLES,
    25,
    ahead=(("AnkleLeft", "FootLeft"), ("AnkleRight", "FootRight")),
)

VIDEO_LAYOUTS = {17: H36M, 33: BLAZEPOSE, 25: KINECT}
