"""The SMPL family's skeletons: SMPL (24 joints), SMPL-H (52: the body's 22 and 15 a
hand) and SMPL-X (55: SMPL-H's with the jaw and the eyes), their names, parents, and a
neutral rest pose.

The rest pose is SMPL's neutral body with every joint frame on the world axes (Y up, the
body facing +Z, its left on +X), as the body model defines it: a motion's local rotations
are then the file's axis-angles themselves.

- The body's rest offsets (joint from parent, metres) are the neutral SMPL model's, as
  EDGE publishes them (github.com/Stanford-TML/EDGE, ``vis.py``, ``smpl_offsets``; MIT).
- The pelvis's rest position is the neutral model's ``J_regressor · v_template`` for joint
  0, (-0.0018, -0.2233, 0.0282): it is what ``trans`` is added to.
- Hands, jaw and eyes are not in that table; their offsets here are a plausible hand (the
  fingers' lengths of an adult's) so that SMPL-H and SMPL-X takes keep every rotation the
  file holds. ``-r model=`` (a later version) gives the file's own body.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionconv.plugin_api import Skeleton

BODY = (
    "Pelvis",
    "L_Hip",
    "R_Hip",
    "Spine1",
    "L_Knee",
    "R_Knee",
    "Spine2",
    "L_Ankle",
    "R_Ankle",
    "Spine3",
    "L_Foot",
    "R_Foot",
    "Neck",
    "L_Collar",
    "R_Collar",
    "Head",
    "L_Shoulder",
    "R_Shoulder",
    "L_Elbow",
    "R_Elbow",
    "L_Wrist",
    "R_Wrist",
)
BODY_PARENTS = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19)
BODY_OFFSETS = (
    (0.0, 0.0, 0.0),
    (0.05858135, -0.08228004, -0.01766408),
    (-0.06030973, -0.09051332, -0.01354254),
    (0.00443945, 0.12440352, -0.03838522),
    (0.04345142, -0.38646945, 0.008037),
    (-0.04325663, -0.38368791, -0.00484304),
    (0.00448844, 0.1379564, 0.02682033),
    (-0.01479032, -0.42687458, -0.037428),
    (0.01905555, -0.4200455, -0.03456167),
    (-0.00226458, 0.05603239, 0.00285505),
    (0.04105436, -0.06028581, 0.12204243),
    (-0.03483987, -0.06210566, 0.13032329),
    (-0.0133902, 0.21163553, -0.03346758),
    (0.07170245, 0.11399969, -0.01889817),
    (-0.08295366, 0.11247234, -0.02370739),
    (0.01011321, 0.08893734, 0.05040987),
    (0.12292141, 0.04520509, -0.019046),
    (-0.11322832, 0.04685326, -0.00847207),
    (0.2553319, -0.01564902, -0.02294649),
    (-0.26012748, -0.01436928, -0.03126873),
    (0.26570925, 0.01269811, -0.00737473),
    (-0.26910836, 0.00679372, -0.00602676),
)
PELVIS_REST = (-0.0018, -0.2233, 0.0282)
# SMPL's two hand joints (palms), from the wrists (EDGE's table)
SMPL_HANDS = (("L_Hand", 20, (0.08669055, -0.01063603, -0.01559429)),)
SMPL_HANDS += (("R_Hand", 21, (-0.0887537, -0.00865157, -0.01010708)),)

# A left hand (the arm along +X): each finger's three joints, first from the wrist, then
# from the joint before (metres). SMPL-H and SMPL-X list index, middle, pinky, ring, thumb.
FINGERS = (
    ("Index", ((0.088, -0.006, 0.026), (0.034, -0.002, 0.0), (0.025, -0.002, 0.0))),
    ("Middle", ((0.095, -0.005, 0.004), (0.037, -0.002, 0.0), (0.027, -0.002, 0.0))),
    ("Pinky", ((0.075, -0.010, -0.040), (0.022, -0.002, -0.003), (0.018, -0.002, -0.002))),
    ("Ring", ((0.087, -0.008, -0.018), (0.033, -0.002, -0.002), (0.025, -0.002, -0.001))),
    ("Thumb", ((0.025, -0.015, 0.030), (0.025, -0.006, 0.022), (0.024, -0.004, 0.016))),
)
FACE = (("Jaw", 15, (0.0, -0.01, 0.03)), ("L_Eye", 15, (0.03, 0.05, 0.08)))
FACE += (("R_Eye", 15, (-0.03, 0.05, 0.08)),)


@dataclass(frozen=True)
class Family:
    """One body model's skeleton: its name, joint names, parents and neutral rest offsets
    (the root's is the pelvis's rest position)."""

    name: str
    names: tuple[str, ...]
    parents: tuple[int, ...]
    offsets: np.ndarray  # (J, 3)

    @property
    def joint_count(self) -> int:
        return len(self.names)

    def skeleton(self, offsets: np.ndarray | None = None) -> Skeleton:
        """The skeleton at rest (every joint frame on the world axes), with ``offsets``
        (J, 3) in place of the neutral ones when given."""
        count = self.joint_count
        return Skeleton(
            names=self.names,
            parents=np.array(self.parents, dtype=np.int64),
            rest_translations=np.array(self.offsets if offsets is None else offsets),
            rest_rotations=np.tile([0.0, 0.0, 0.0, 1.0], (count, 1)),
        )


def _hands() -> tuple[list[str], list[int], list[tuple[float, float, float]]]:
    names, parents, offsets = [], [], []
    for side, wrist, mirror in (("L", 20, 1.0), ("R", 21, -1.0)):
        for finger, bones in FINGERS:
            for k, (x, y, z) in enumerate(bones, start=1):
                parents.append(wrist if k == 1 else BODY_COUNT + len(names) - 1)
                names.append(f"{side}_{finger}{k}")
                offsets.append((mirror * x, y, z))
    return names, parents, offsets


BODY_COUNT = len(BODY)


def _family(name: str, extra: list[tuple[str, int, tuple[float, float, float]]], hands: bool):
    names, parents = list(BODY), list(BODY_PARENTS)
    offsets = [PELVIS_REST, *BODY_OFFSETS[1:]]
    for joint, parent, offset in extra:
        names.append(joint)
        parents.append(parent)
        offsets.append(offset)
    if hands:
        hand_names, hand_parents, hand_offsets = _hands()
        shift = len(names) - BODY_COUNT
        names += hand_names
        parents += [p if p < BODY_COUNT else p + shift for p in hand_parents]
        offsets += hand_offsets
    return Family(name, tuple(names), tuple(parents), np.array(offsets, dtype=np.float64))


SMPL = _family("smpl", list(SMPL_HANDS), hands=False)
BODY22 = _family("smpl-body", [], hands=False)  # HumanML3D's 22 joints: SMPL's without hands
SMPLH = _family("smplh", [], hands=True)
SMPLX = _family("smplx", list(FACE), hands=True)
FAMILIES = {f.name: f for f in (SMPL, SMPLH, SMPLX)}


def sided_roles(parts: dict[str, str], name: str) -> dict[str, str]:
    """The left and right humanoid roles of ``parts`` (role part -> joint part), each
    joint named by ``name`` from the side's letter ``s`` and the ``part``."""
    return {
        f"{side}{role}": name.format(s=s, part=part)
        for side, s in (("left", "L"), ("right", "R"))
        for role, part in parts.items()
    }


# The humanoid roles of the body's joints (the same in every family).
ROLES = {
    "hips": "Pelvis",
    "spine": "Spine1",
    "chest": "Spine3",
    "neck": "Neck",
    "head": "Head",
    **sided_roles(
        {
            "Shoulder": "Collar",
            "UpperArm": "Shoulder",
            "LowerArm": "Elbow",
            "Hand": "Wrist",
            "UpperLeg": "Hip",
            "LowerLeg": "Knee",
            "Foot": "Ankle",
            "Toes": "Foot",
        },
        "{s}_{part}",
    ),
}
