"""Grounding (issue 29, in part): clean takes made monocular by moving their root alone
(floating, bobbing, dipping, jittering, wandering, as iPhone takes do) come back standing on
the floor with their planted feet still; clean studio takes stay where they are; the
command line grounds ARKit captures by default and ``--ground off`` changes nothing."""

from __future__ import annotations

import numpy as np
import pytest

import motionconv
from motionconv.body.roles import match_roles
from motionconv.ground.grounding import MONOCULAR_KEY

from ..monocular import monocular, planted_ankle_runs, resting_level, studio
from ..support import CMU, CORPUS, EXAMPLE, feet, read, threejs_positions, world_positions

WALK01 = CORPUS / "bvh-toolbox" / "walk01.bvh"
PYMO = CORPUS / "pymo-emotion-walk" / "AV_8Walk_Meredith_HVHA_Rep1.bvh"
# Each source, how many contacts grounding must find in it (both feet), how many still
# ankle runs the test must check (a check that finds none fails instead of passing on
# nothing), how far (m) a planted ankle may be from the clean take's (the 95th percentile
# over those runs of each run's largest distance), and the root's height overall (95th
# percentile): what grounding achieves over a dozen seeds, short of issue 29's 1.5 cm for
# the ankles. What is left is the clean take's own creep (a studio foot slides 1-5 cm over
# a long contact, CMU's most) read as the root's wander, and the wander at the take's
# ends, which nothing pins. The PyMO walk's own floor falls and rises by 4 cm along the
# take (its contacts rest 2.5-6.6 cm up), which a monocular take cannot show. Since the one
# root solve (issue 41) this model's slow sway (1-2.5 cm at 0.15 Hz) is kept where no foot
# shows it (the old per-contact creep fit, which took it out here, walked phone-like takes
# 25 cm away): a few millimetres more than before on three of these.
CLEAN = {
    "cmu 01_01": (CMU, 20, 20, 0.045, 0.04),
    "walk01": (WALK01, 6, 1, 0.03, 0.04),
    "the synthetic walk": (EXAMPLE, 4, 4, 0.03, 0.04),
    "the pymo walk": (PYMO, 16, 1, 0.03, 0.045),
}


@pytest.mark.parametrize("name", sorted(CLEAN))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_take_made_monocular_stands_again(name, seed):
    path, *needs = CLEAN[name]
    stands_again(studio(read(path)), seed, *needs)


# The rate iPhone recorder apps' takes come at (``arkit2bvh`` writes 24 fps): fewer frames
# to tell a still foot from the root's jitter. CMU's root overall: a dip that straddles a
# jump's take-off lifts the whole flight, at 24 fps as at 120 (the most for seed 2, 4.3 cm).
AT_24_FPS = {
    "cmu 01_01": (CMU, 20, 20, 0.05, 0.045),
    "the synthetic walk": (EXAMPLE, 4, 4, 0.03, 0.02),
}


@pytest.mark.parametrize("name", sorted(AT_24_FPS))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_take_made_monocular_at_24_fps_stands_again(name, seed):
    path, *needs = AT_24_FPS[name]
    clean = motionconv.ops.resample(studio(read(path)), 24.0)
    assert clean.fps == 24.0
    stands_again(clean, seed, *needs)


def stands_again(
    clean: motionconv.Motion,
    seed: int,
    contacts: int,
    still_runs: int,
    ankle_off: float,
    root_off: float,
) -> None:
    """``clean`` made monocular (``seed``) and grounded comes back to it: at least
    ``contacts`` found, the root's height within ``root_off`` overall and 2 cm at the
    clean take's still-ankle runs (at least ``still_runs`` of them), planted ankles within
    ``ankle_off`` of the clean take's, the rest of the figure's rotations untouched."""
    grounded, report = motionconv.ground(monocular(clean, seed))
    assert report.contacts >= contacts, report
    level = resting_level(clean)
    truth = clean.translations[:, 0, 1] - level  # the clean take, its floor at y = 0
    error = np.abs(grounded.translations[:, 0, 1] - truth)
    assert np.percentile(error, 95) < root_off  # the root's height, overall
    # planted ankles stay with the clean take's, every still run of either foot
    ours, theirs = world_positions(grounded), world_positions(clean) - [0.0, level, 0.0]
    apart, at_contacts = [], np.zeros(clean.frame_count, dtype=bool)
    for side in ("left", "right"):
        ankle = match_roles(clean.skeleton).roles[f"{side}Foot"]
        for a, b in planted_ankle_runs(clean, side):
            apart.append(np.linalg.norm(ours[a:b, ankle] - theirs[a:b, ankle], axis=-1).max())
            at_contacts[a:b] = True
    assert len(apart) >= still_runs
    assert np.percentile(apart, 95) < ankle_off, np.round(apart, 3)
    assert np.percentile(error[at_contacts], 95) < 0.02  # the root's height at contacts
    # everything above the hips keeps its local rotation; only legs near contacts turn
    legs = {
        match_roles(clean.skeleton).roles[f"{s}{p}"]
        for s in ("left", "right")
        for p in ("UpperLeg", "LowerLeg", "Foot")
    }
    others = [j for j in range(clean.skeleton.joint_count) if j not in legs]
    assert np.array_equal(grounded.rotations[:, others], clean.rotations[:, others])
    assert report.legs <= 15.0


@pytest.mark.parametrize("name", sorted(CLEAN))
def test_a_studio_take_stays_where_it_is(name):
    path, contacts, *_ = CLEAN[name]
    clean = studio(read(path))
    grounded, report = motionconv.ground(clean)  # on: not monocular, so its own floor kept
    assert report.contacts >= contacts
    moved = np.linalg.norm(world_positions(grounded) - world_positions(clean), axis=-1)
    assert moved.max() < 0.015


def test_auto_grounds_only_monocular_captures_and_off_nothing():
    clean = read(WALK01)
    kept, report = motionconv.ground(clean, "auto")
    assert kept is clean and report.skipped == "not monocular"
    capture = read(EXAMPLE)
    assert capture.meta[MONOCULAR_KEY] is True
    grounded, report = motionconv.ground(capture, "auto")
    assert grounded is not capture and report.contacts > 0
    assert motionconv.ground(capture, "off")[0] is capture
    with pytest.raises(motionconv.OptionError):
        motionconv.ground(capture, "sometimes")


def test_the_command_line_grounds_captures_and_off_is_byte_for_byte(tmp_path, capsys):
    from motionconv.commands.main import main
    from motionconv_arkit.cli import main as arkit2bvh

    plain = tmp_path / "library.bvh"
    motionconv.write(read(EXAMPLE), plain)  # the library writes what it is given
    off = tmp_path / "off.bvh"
    assert arkit2bvh([str(EXAMPLE), str(off), "--ground", "off"]) == 0
    assert off.read_bytes() == plain.read_bytes()
    assert "grounded" not in capsys.readouterr().err
    on = tmp_path / "on.bvh"
    assert main(["convert", str(EXAMPLE), str(on)]) == 0  # auto: an ARKit capture
    said = capsys.readouterr().err
    assert "grounded (monocular): " in said and " contacts, height corrected by up to " in said
    assert on.read_bytes() != plain.read_bytes()
    lowest = np.minimum(*(f["lowest"] for f in feet(read(on)).values()))
    assert abs(np.median(lowest)) < 0.03  # the lower foot on the floor, not 8 cm above it
    assert main(["convert", str(EXAMPLE), str(tmp_path / "w.bvh"), "-w", "ground=off"]) == 0
    assert (tmp_path / "w.bvh").read_bytes() == plain.read_bytes()


def test_a_grounded_capture_retargets_and_plays_in_three_js(tmp_path, capsys):
    from motionconv.commands.main import main

    out = tmp_path / "on_rig.bvh"
    take = monocular(read(CMU), 3)
    source = tmp_path / "mono.bvh"
    motionconv.write(take, source)
    assert main(["retarget", str(source), str(WALK01), str(out), "--ground", "monocular"]) == 0
    said = capsys.readouterr().err
    assert "grounded (monocular): " in said and "mapped" in said
    on_rig = read(out)
    lowest = np.minimum(*(f["lowest"] for f in feet(on_rig).values()))
    floating = np.minimum(*(f["lowest"] for f in feet(read(source)).values()))
    assert np.median(np.abs(lowest - np.median(lowest))) < 0.5 * np.median(
        np.abs(floating - np.median(floating))
    )  # the float and bob are gone from the target's feet too
    names, played, _ = threejs_positions(out, on_rig.fps)
    ours = world_positions(on_rig)[:, [on_rig.skeleton.index(n) for n in names]]
    unit = motionconv.ops.UNIT_METRES[on_rig.meta["units"]]
    assert np.abs(played * unit - ours).max() < 1e-4 * motionconv.ops.skeleton_height(
        on_rig.skeleton
    )


def test_the_preview_draws_a_dot_under_each_planted_foot(tmp_path):
    """Green dots on the floor line where a foot bears weight, none where none does."""
    from PIL import Image

    from motionconv.commands.main import main
    from motionconv.ground.grounding import planted_feet
    from motionconv.render.preview import PLANT_COLOUR

    green = np.array([int(PLANT_COLOUR[i : i + 2], 16) for i in (1, 3, 5)])

    def dots(path) -> int:
        pixels = np.asarray(Image.open(path).convert("RGB"), dtype=int)
        return int((np.abs(pixels - green).sum(axis=-1) < 30).sum())

    assert main(["preview", str(CMU), "-o", str(tmp_path / "cmu.png")]) == 0
    assert dots(tmp_path / "cmu.png") > 200
    planted = planted_feet(read(CMU))
    assert planted.shape == (read(CMU).frame_count, 2, 3)
    assert 0.3 < np.mean(~np.isnan(planted[..., 0])) < 0.95  # feet planted, and raised
    still = read(CMU).replace(meta={})  # no legs named: nothing to mark
    renamed = still.skeleton.replace(
        names=tuple(f"j{k}" for k in range(still.skeleton.joint_count))
    )
    shown = tmp_path / "nameless.bvh"
    motionconv.write(still.replace(skeleton=renamed), shown)
    assert main(["preview", str(shown), "-o", str(tmp_path / "nameless.png")]) == 0
    assert dots(tmp_path / "nameless.png") == 0


@pytest.mark.parametrize("name", sorted(CLEAN))
def test_the_retarget_finds_the_grounded_sources_contacts(name):
    """Grounded first, a monocular take gives the retarget its plants: as many as the
    grounding found contacts, where the raw take (floating, dipping) has next to none on
    the floor for a plant finder to see."""
    from ..support import plants

    path, contacts, *_ = CLEAN[name]
    raw = monocular(studio(read(path)), 0)
    grounded, report = motionconv.ground(raw)
    on_rig = motionconv.retarget(grounded, WALK01)
    assert on_rig.meta["retarget:feet"]["plants"] == report.contacts >= contacts
    seen = {
        label: sum(len(plants(take, side)) for side in ("left", "right"))
        for label, take in (("raw", raw), ("grounded", grounded))
    }
    assert seen["grounded"] >= max(contacts, 2 * seen["raw"]), seen


def test_every_corpus_file_grounds_or_says_why_not():
    """Grounding any take the corpus holds (no legs, one frame, feet never still, a boxer,
    a trailing-text file) finishes with finite transforms or a reason it did nothing."""
    from ..support import corpus_files

    reasons = set()
    for path in corpus_files():
        if path.name in ("nan_inf_values.bvh", "msvc_nan_tokens.bvh", "zero_frame_time.bvh"):
            continue  # these read only with options of their own
        motion = read(path)
        grounded, report = motionconv.ground(motion, "on")
        assert np.all(np.isfinite(grounded.rotations)) and np.all(
            np.isfinite(grounded.translations)
        )
        assert (report.contacts > 0) != bool(report.skipped), (path.name, report)
        reasons.add(report.skipped)
    assert {"", "fewer than two frames"} <= reasons and any("legs" in r for r in reasons)
