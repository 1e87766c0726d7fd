"""``motionconv check`` (issue 41): on a clean take it reports no slide and the take's own
acceleration; with noise of a known size added, it reports that size (within 10%)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import motionconv
from motionconv.body.roles import match_roles
from motionconv.commands.main import main

from ..monocular import stance_runs_of, studio
from ..support import EXAMPLE, read, world_positions


def checked(motion: motionconv.Motion, tmp_path, capsys, against=None) -> dict:
    path = tmp_path / "take.bvh"
    motionconv.write(motion, path, force=True)
    argv = ["check", str(path), "--json", "-q"]
    if against is not None:
        raw = tmp_path / "raw.bvh"
        motionconv.write(against, raw, force=True)
        argv += ["--against", str(raw)]
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


@pytest.fixture(scope="module")
def clean() -> motionconv.Motion:
    return studio(read(EXAMPLE))


def hips_accel_p99(motion: motionconv.Motion) -> float:
    take = motionconv.ops.resample(motion, 24.0)
    hips = world_positions(take)[:, 0, [0, 2]]
    return float(np.percentile(np.linalg.norm(np.diff(hips, 2, axis=0), axis=-1) * 576, 99))


def test_a_clean_take_slides_nowhere_and_shakes_as_it_does(clean, tmp_path, capsys):
    out = checked(clean, tmp_path, capsys)
    for side in ("left", "right"):
        assert out["feet"][side]["stances"] >= 2
        assert out["feet"][side]["slide_p95"] < 0.005
    assert out["hips_accel_p99_m_s2"] == pytest.approx(hips_accel_p99(clean), rel=0.05, abs=0.05)
    assert out["bone_spread_m"] < 1e-6 and out["pop_frames"] == []


def test_a_drift_shows_as_the_slide_it_makes(clean, tmp_path, capsys):
    """The whole figure drifting at 10 cm/s: each stance slides 10 cm/s times its length
    (less the few millimetres the clean foot's ball rolls back)."""
    speed = 0.10
    moved = clean.translations.copy()
    t = np.arange(clean.frame_count) / clean.fps
    moved[:, 0, 0] += speed * t
    drifting = clean.replace(translations=moved)
    out = checked(drifting, tmp_path, capsys)
    for side in ("left", "right"):  # a flat foot's ankle and ball drift alike
        lengths = [(b - a - 1) / clean.fps for a, b in stance_runs_of(drifting)[side]]
        expected = speed * np.percentile(lengths, 95)
        assert out["feet"][side]["slide_p95"] == pytest.approx(expected, rel=0.1)


def test_a_raised_figure_is_reported_as_raised(clean, tmp_path, capsys):
    base = checked(clean, tmp_path, capsys)
    moved = clean.translations.copy()
    moved[:, 0, 1] += 0.05
    out = checked(clean.replace(translations=moved), tmp_path, capsys)
    for side in ("left", "right"):
        lifted = out["feet"][side]["contact_median"] - base["feet"][side]["contact_median"]
        assert lifted == pytest.approx(0.05, rel=0.1)
    assert out["float_median_m"] - base["float_median_m"] == pytest.approx(0.05, rel=0.1)


def test_a_sway_is_reported_as_its_acceleration(clean, tmp_path, capsys):
    moved = clean.translations.copy()
    t = np.arange(clean.frame_count) / clean.fps
    amplitude, hz = 0.05, 2.0
    moved[:, 0, 2] += amplitude * np.sin(2 * np.pi * hz * t)
    out = checked(clean.replace(translations=moved), tmp_path, capsys)
    assert out["hips_accel_p99_m_s2"] == pytest.approx(amplitude * (2 * np.pi * hz) ** 2, rel=0.1)


def test_a_stretching_bone_a_pop_and_a_turned_thigh_are_found(clean, tmp_path, capsys):
    sk = clean.skeleton
    roles = match_roles(sk).roles
    shin = roles["leftLowerLeg"]
    translations = clean.translations.copy()
    t = np.arange(clean.frame_count) / clean.fps
    translations[:, shin] = sk.rest_translations[shin] * (1 + 0.1 * np.sin(2 * np.pi * t))[:, None]
    translations[40, 0, 0] += 1.0  # the hips 1 m away for one frame
    rotations = clean.rotations.copy()
    thigh = roles["leftUpperLeg"]
    turn = Rotation.from_rotvec([np.radians(10.0), 0.0, 0.0])
    rotations[:, thigh] = (Rotation.from_quat(rotations[:, thigh]) * turn).as_quat()
    out = checked(
        clean.replace(rotations=rotations, translations=translations), tmp_path, capsys, clean
    )
    length = float(np.linalg.norm(sk.rest_translations[shin]))
    assert out["bone_spread_m"] == pytest.approx(0.2 * length, rel=0.1)
    assert out["bone_spread_bone"] == sk.names[shin]
    assert 40 in out["pop_frames"] and 41 in out["pop_frames"] and len(out["pop_frames"]) <= 4
    assert out["against"]["legs_max"] == pytest.approx(10.0, abs=1.5)
    assert out["against"]["upper_max"] < 0.01 and out["against"]["upper_offset"] < 1e-4


def test_the_table_and_a_take_without_legs(clean, tmp_path, capsys):
    path = tmp_path / "take.bvh"
    motionconv.write(clean, path)
    assert main(["check", str(path), "-q"]) == 0
    shown = capsys.readouterr().out
    assert "slide p95" in shown and "hips' acceleration p99 (24 fps)" in shown
    arm = tmp_path / "arm.bvh"
    arm.write_text(
        "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 3 Xrotation Yrotation Zrotation\n"
        " End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n0 0 0\n0 0 0\n"
    )
    assert main(["check", str(arm)]) == 1
    said = capsys.readouterr().err.strip().splitlines()
    assert len(said) == 1 and "no pair of legs" in said[0]


def test_a_take_too_short_for_a_stance_gives_json_with_nothing_measured(clean, tmp_path, capsys):
    short = clean.replace(
        rotations=clean.rotations[:3], translations=clean.translations[:3], times=None, valid=None
    )
    out = checked(short, tmp_path, capsys)  # null, not NaN (which is not JSON)
    assert out["feet"]["left"]["stances"] == 0 and out["feet"]["left"]["slide_p95"] is None


def test_against_another_take_is_one_line_naming_it(clean, tmp_path, capsys):
    take, other = tmp_path / "take.bvh", tmp_path / "other.bvh"
    motionconv.write(clean, take)
    short = clean.replace(
        rotations=clean.rotations[:9], translations=clean.translations[:9], times=None, valid=None
    )
    motionconv.write(short, other)
    assert main(["check", str(take), "--against", str(other), "-q"]) == 1
    said = capsys.readouterr().err.strip().splitlines()
    assert len(said) == 1 and str(other) in said[0] and "same take" in said[0]
