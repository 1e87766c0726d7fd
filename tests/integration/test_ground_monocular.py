"""Issue 35: ``--ground monocular`` grounds any file as a one-camera capture. A video mocap
app's BVH or FBX says nothing of how it was made, so no reader marks it monocular: ``on``
keeps its floor (a studio take's treatment) and its float and bob stay. ``monocular`` gives
it what ``auto`` gives an ARKit take."""

from __future__ import annotations

import numpy as np
import pytest

import motionconv
from motionconv.model import ops

from ..monocular import (
    heading_drifts,
    hold_drifts,
    phone_take,
    planted_lowest,
    root_height_errors,
    studio,
)
from ..support import (
    CMU,
    CORPUS,
    EXAMPLE,
    LEG_CHORDS,
    MIXAMO_NAMED,
    chord_angles,
    first_frames,
    read,
)

WALK01 = CORPUS / "bvh-toolbox" / "walk01.bvh"
SOURCES = {"cmu 01_01": CMU, "walk01": WALK01, "the synthetic walk": EXAMPLE}


def noisy_file(tmp_path, name: str, seed: int, fps: float | None = None):
    """A clean take (at ``fps``, else its own rate) made to fail as a phone's does (its
    feet and its root) and written as a BVH file: the mark is lost, as it is in every
    video mocap export."""
    clean = studio(read(SOURCES[name]))
    if fps is not None:
        clean = ops.resample(clean, fps)
    path = tmp_path / "noisy.bvh"
    motionconv.write(phone_take(clean, seed), path)
    assert motionconv.ground(read(path), "auto")[1].skipped == "not monocular"
    return clean, path


# CMU 01_01 at 24 fps: in its three longest still runs the clean ankle itself creeps
# 1.8-3.1 cm (a foot settling before a jump, slower than 0.1 m/s), and the hold keeps
# the foot where it stands; the bound there is what that creep leaves (measured 1.6 cm).
DRIFT = {("cmu 01_01", 24): 0.018}


@pytest.mark.parametrize("fps", [None, 24], ids=["source rate", "24 fps"])
@pytest.mark.parametrize("name", sorted(SOURCES))
def test_convert_with_ground_monocular_stands_a_one_camera_file_on_the_floor(
    tmp_path, capsys, name, fps
):
    from motionconv.commands.main import main

    clean, noisy = noisy_file(tmp_path, name, 4, fps)
    out = tmp_path / "out.bvh"
    assert main(["convert", str(noisy), str(out), "--ground", "monocular"]) == 0
    assert "grounded (monocular): " in capsys.readouterr().err
    grounded = read(out)
    at_contacts, overall = root_height_errors(clean, grounded)
    assert at_contacts < 0.02 and overall < 0.04, (at_contacts, overall)
    # the clean take's still ankles stay still: the drags, the jumps and the wander are
    # held out, over the frames where the clean ankle is still (issue 35's definition)
    drifts = hold_drifts(clean, grounded)
    assert len(drifts) and np.percentile(drifts, 95) < DRIFT.get((name, fps), 0.015)
    assert np.percentile(hold_drifts(clean, read(noisy)), 95) > 0.04  # what was held out
    # and no planted foot goes through the floor
    assert np.percentile(planted_lowest(clean, grounded), 5) > -0.015
    # the studio mode leaves such a file floating: it keeps the take's own floor
    studio_out = tmp_path / "studio.bvh"
    assert main(["convert", str(noisy), str(studio_out), "--ground", "on"]) == 0
    assert "grounded (studio): " in capsys.readouterr().err
    assert root_height_errors(clean, read(studio_out))[1] > 0.05


def test_a_flat_foot_keeps_its_heading_through_the_phone_s_wobble():
    """The synthetic walk turns no foot while it stands: the phone's 1-10 degree wobble of
    its feet over a stance is held out."""
    clean = studio(read(EXAMPLE))
    noisy = [phone_take(clean, seed) for seed in (1, 2, 3, 4)]
    before = np.concatenate([heading_drifts(clean, take) for take in noisy])
    after = np.concatenate(
        [heading_drifts(clean, motionconv.ground(take, "monocular")[0]) for take in noisy]
    )
    assert np.percentile(before, 95) > 5.0
    assert after.max() < 2.5, after


def test_every_way_of_asking_gives_the_same_file(tmp_path):
    from motionconv.commands.main import main
    from motionconv_bvh.cli import main as motion2bvh

    _, noisy = noisy_file(tmp_path, "walk01", 0)
    outs = [tmp_path / f"{k}.bvh" for k in range(4)]
    assert main(["convert", str(noisy), str(outs[0]), "--ground", "monocular", "-q"]) == 0
    assert main(["convert", str(noisy), str(outs[1]), "-w", "ground=monocular", "-q"]) == 0
    assert motion2bvh([str(noisy), str(outs[2]), "--ground", "monocular", "-q"]) == 0
    motionconv.write(motionconv.ground(read(noisy), "monocular")[0], outs[3])
    assert len({o.read_bytes() for o in outs}) == 1
    assert outs[0].read_bytes() != noisy.read_bytes()


def test_the_report_says_which_mode_ran():
    clean = studio(read(WALK01))
    assert motionconv.ground(clean, "on")[1].line().startswith("grounded (studio): ")
    assert motionconv.ground(clean, "monocular")[1].line().startswith("grounded (monocular): ")
    assert motionconv.ground(read(EXAMPLE), "on")[1].mode == "monocular"  # marked by its reader


def test_the_retarget_plants_the_feet_grounding_held_and_no_others():
    """Grounding a one-camera take marks, per foot, the frames it held on the floor; the
    retarget that follows plants inside those frames only (a foot grounding left in the
    air is not pulled to the floor), and away from them the target's legs are the
    source's."""
    from motionconv.ground.feet.stillness import HELD_KEY

    source = phone_take(first_frames(read(CMU), 1200), 1)
    grounded, _ = motionconv.ground(source, "monocular")
    held = grounded.meta[HELD_KEY]
    assert sorted(held) == ["LeftFoot", "RightFoot"]
    assert all(m.shape == (grounded.frame_count,) and 0.3 < m.mean() < 0.95 for m in held.values())
    rig = read(MIXAMO_NAMED).skeleton
    out = motionconv.retarget(grounded, rig)
    assert out.meta["retarget:feet"]["plants"] >= 8
    # grounding holding nothing: the retarget plants nothing
    let_go = {name: np.zeros_like(mask) for name, mask in held.items()}
    loose = motionconv.retarget(grounded.replace(meta={**grounded.meta, HELD_KEY: let_go}), rig)
    assert loose.meta["retarget:feet"]["plants"] == 0
    for name, angle in chord_angles(grounded, loose).items():
        if name.split("->")[0] in LEG_CHORDS:
            assert angle.max() < 0.01, name
