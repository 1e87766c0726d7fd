"""Issue 42 (issue 36's short bound): the joints write's bones point where the source's do.
The written file is read with numpy alone; each role chord (hips to spine, spine to chest,
chest to neck, neck to head, the limbs) is compared with the source's at the same frame,
after the one turn about +Y the writer's normalisation makes (HumanML3D faces +Z)."""

from __future__ import annotations

import numpy as np
import pytest

import motionconv
from motionconv.body.roles import match_roles

from ...support import CMU, CORPUS, EXAMPLE, MIXAMO_NAMED, first_frames, read, world_positions

SOURCES = {
    "cmu 01_01": CMU,
    "walk01": MIXAMO_NAMED,
    "makehuman walk1": CORPUS / "makehuman" / "walk1.bvh",
    "the synthetic walk": EXAMPLE,
}
# the role joints' columns in HumanML3D's 22 (SMPL's order)
COLUMN = {"hips": 0, "spine": 3, "chest": 9, "neck": 12, "head": 15}
SIDED = {"UpperLeg": 1, "LowerLeg": 4, "Foot": 7, "UpperArm": 16, "LowerArm": 18, "Hand": 20}
for _side, _first in (("left", 0), ("right", 1)):
    COLUMN.update({f"{_side}{part}": column + _first for part, column in SIDED.items()})
LIMBS = (("UpperArm", "LowerArm"), ("LowerArm", "Hand"), ("UpperLeg", "LowerLeg"))
LIMBS += (("LowerLeg", "Foot"),)
CHORDS = [("hips", "spine"), ("spine", "chest"), ("chest", "neck"), ("neck", "head")] + [
    (f"{s}{a}", f"{s}{b}") for s in ("left", "right") for a, b in LIMBS
]


@pytest.mark.parametrize("name", list(SOURCES))
def test_the_joints_write_keeps_every_role_chord(tmp_path, name):
    source = motionconv.ops.resample(first_frames(read(SOURCES[name]), 400), 20.0)
    out = tmp_path / "take.npy"
    motionconv.write(source, out)
    written = np.load(out)
    assert written.shape == (source.frame_count, 22, 3)
    roles = match_roles(source.skeleton).roles
    ours = world_positions(source)
    pairs = []
    for a, b in CHORDS:
        if a in roles and b in roles:
            theirs = ours[:, roles[b]] - ours[:, roles[a]]
            if np.linalg.norm(theirs, axis=-1).min() > 1e-3:  # CMU's LowerBack has no length
                pairs.append((f"{a}->{b}", theirs, written[:, COLUMN[b]] - written[:, COLUMN[a]]))
    assert len(pairs) >= 10
    src = np.concatenate([p[1] for p in pairs])[:, [0, 2]]
    dst = np.concatenate([p[2] for p in pairs])[:, [0, 2]]
    h = src.T @ dst
    turn = -np.arctan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
    c, s = np.cos(turn), np.sin(turn)
    yaw = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    for label, theirs, mine in pairs:
        turned = theirs @ yaw.T
        cos = (
            np.sum(turned * mine, -1)
            / np.linalg.norm(turned, axis=-1)
            / np.linalg.norm(mine, axis=-1)
        )
        off = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
        assert off.max() < 2.0, (label, off.max())
