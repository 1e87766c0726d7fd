"""The command line: exit codes, one-line errors, atomic output, --force, info, formats."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from scipy.spatial.transform import Rotation

import motionconv
from motionconv import ops
from motionconv.commands.main import main

from ..support import ROOT, assert_same_positions


@pytest.fixture
def simple(corpus):
    return corpus / "biovision-example-bvhio" / "example.bvh"


def test_convert_succeeds_and_prints_a_summary(tmp_path, simple, capsys):
    out = tmp_path / "out.bvh"
    assert main(["convert", str(simple), str(out)]) == 0
    assert "18 joints, 2 frames at 30 fps" in capsys.readouterr().err
    assert out.stat().st_mode & 0o644 == 0o644  # readable like any other file, not 0600
    assert_same_positions(motionconv.read(simple), motionconv.read(out))


def test_bad_input_is_one_line_naming_file_and_line_exit_1(tmp_path, capsys):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n}\nMOTION\nFrames: 0\nFrame Time: 0.1\n")
    out = tmp_path / "out.bvh"
    assert main(["convert", str(bad), str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert str(bad) in err[0] and "line 4" in err[0] and "OFFSET expects 3 numbers" in err[0]
    assert "Traceback" not in err[0]
    assert not out.exists() and list(tmp_path.iterdir()) == [bad]


def test_debug_shows_the_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\n")
    assert main(["--debug", "convert", str(bad), str(tmp_path / "o.bvh")]) == 1
    assert "Traceback" in capsys.readouterr().err


def test_usage_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["convert", "only-one-argument"])
    assert info.value.code == 2
    assert main([]) == 2


def test_existing_output_is_kept_without_force(tmp_path, simple, capsys):
    out = tmp_path / "out.bvh"
    out.write_text("keep me")
    assert main(["convert", str(simple), str(out)]) == 1
    assert "already exists (--force replaces it)" in capsys.readouterr().err
    assert out.read_text() == "keep me"
    assert main(["convert", str(simple), str(out), "--force"]) == 0
    assert out.read_text().startswith("HIERARCHY")


def test_the_library_keeps_existing_outputs_too_and_names_its_keyword(tmp_path, simple):
    out = tmp_path / "out.bvh"
    out.write_text("keep me")
    motion = motionconv.read(simple)
    for attempt in (lambda: motionconv.write(motion, out), lambda: motionconv.convert(simple, out)):
        with pytest.raises(
            motionconv.WriteError,
            match=r"already exists \(force=True "
            r"replaces it\)",
        ):
            attempt()
    assert out.read_text() == "keep me"
    motionconv.write(motion, out, force=True)
    assert out.read_text().startswith("HIERARCHY")
    with pytest.raises(motionconv.UnknownFormatError, match="to_format="):
        motionconv.convert(simple, tmp_path / "x.weird")


def test_the_input_is_never_overwritten(tmp_path, simple, capsys):
    copy = tmp_path / "in.bvh"
    copy.write_bytes(simple.read_bytes())
    before = copy.read_bytes()
    assert main(["convert", str(copy), str(copy), "--force"]) == 1
    assert "is the input file" in capsys.readouterr().err
    assert copy.read_bytes() == before


def test_missing_output_folder_is_a_clear_error(tmp_path, simple, capsys):
    assert main(["convert", str(simple), str(tmp_path / "nope" / "o.bvh")]) == 1
    assert "does not exist" in capsys.readouterr().err


def test_missing_input_and_unknown_option(tmp_path, simple, capsys):
    assert main(["convert", str(tmp_path / "missing.bvh"), str(tmp_path / "o.bvh")]) == 1
    assert "no such file" in capsys.readouterr().err
    assert main(["convert", str(simple), str(tmp_path / "o.bvh"), "-r", "colour=red"]) == 1
    assert "unknown bvh read option 'colour'" in capsys.readouterr().err
    assert main(["convert", str(simple), str(tmp_path / "o.bvh"), "-w", "precision=abc"]) == 1
    assert "expects int" in capsys.readouterr().err


def test_failed_write_leaves_no_partial_file(tmp_path, simple, monkeypatch, capsys):
    import motionconv_bvh.writer as writer

    def broken(motion, out, **options):
        out.path.write_text("HIERARCHY\npartial")
        out.sidecar("o.extra").write_text("partial too")
        raise motionconv.WriteError(out.path, "disk full (simulated)")

    monkeypatch.setattr(writer, "write_bvh", broken)
    out = tmp_path / "o.bvh"
    assert main(["convert", str(simple), str(out)]) == 1
    assert "disk full" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_reader_options_pass_through(tmp_path, corpus, capsys):
    src = corpus / "synthetic-quirks" / "nan_inf_values.bvh"
    out = tmp_path / "o.bvh"
    assert main(["convert", str(src), str(out)]) == 1
    assert main(["convert", str(src), str(out), "-r", "nan=interpolate"]) == 0
    assert "interpolated" in capsys.readouterr().err  # warnings go to stderr


def test_info_text_and_json(corpus, capsys):
    path = corpus / "makehuman" / "walk1.bvh"
    assert main(["info", str(path)]) == 0
    text = capsys.readouterr().out
    for needle in (
        "format:    bvh",
        "joints:    75",
        "frames:    14",
        "fps:       24",
        "position_channels: additive",
        "units:",
        "tree:",
        "    Spine1",
    ):
        assert needle in text
    assert main(["info", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["joints"] == 75 and data["frames"] == 14 and data["fps"] == 24
    assert data["meta"]["bvh:position_channels"] == "additive"
    assert data["tree"][1] == {"name": "Spine1", "parent": "Root"}
    assert abs(data["duration_s"] - 13 / 24) < 1e-12


def test_formats_text_and_json(capsys):
    assert main(["formats"]) == 0
    assert "bvh" in capsys.readouterr().out
    assert main(["formats", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    bvh = next(r for r in rows if r["name"] == "bvh")
    assert bvh["read"] and bvh["write"] and ".bvh" in bvh["extensions"]
    assert {o["name"] for o in bvh["read_options"]} >= {"units", "position_channels", "nan"}


def test_motion2bvh_console_script_with_flags(tmp_path, corpus):
    src = corpus / "bvh-toolbox" / "walk01.bvh"
    out = tmp_path / "o.bvh"
    run = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys; from motionconv_bvh.cli import main; sys.exit(main())",
            str(src),
            str(out),
            "--rotation-order",
            "ZYX",
            "--units",
            "m",
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    text = out.read_text()
    assert "Zrotation Yrotation Xrotation" in text and "OFFSET -0.10781300 -0.03445210" in text
    assert_same_positions(motionconv.read(src), motionconv.read(out, units="m"))


def test_library_errors_are_exceptions_not_exits(tmp_path):
    with pytest.raises(motionconv.ReadError):
        motionconv.read(tmp_path / "missing.bvh")


@pytest.mark.parametrize(
    "argv",
    [
        ["motion2bvh", "IN", "OUT/out.glb"],
        ["motionconv", "convert", "IN", "OUT/x.glb", "--to", "bvh"],
        ["motion2gltf", "IN", "OUT/out.usda"],
        ["motion2usd", "IN", "OUT/out.bvh"],
    ],
)
def test_a_writer_refuses_an_extension_not_its_own_before_reading(tmp_path, argv, capsys):
    from motionconv_bvh.cli import main as motion2bvh
    from motionconv_gltf.cli import main as motion2gltf
    from motionconv_usd.cli import main as motion2usd

    scripts = {
        "motion2bvh": motion2bvh,
        "motionconv": main,
        "motion2gltf": motion2gltf,
        "motion2usd": motion2usd,
    }
    missing = tmp_path / "never-read.bvh"  # refused before the input is even looked at
    args = [a.replace("IN", str(missing)).replace("OUT", str(tmp_path)) for a in argv[1:]]
    assert scripts[argv[0]](args) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and args[-1 if argv[0] != "motionconv" else 2] in err[0]
    assert "not ." in err[0] and "never-read" not in err[0]
    assert list(tmp_path.iterdir()) == []


def test_errors_name_the_output_not_the_temporary_file(tmp_path, corpus, capsys):
    src = corpus / "bvh-toolbox" / "walk01.bvh"
    out = tmp_path / "take.png"
    assert main(["preview", str(src), "-o", str(out), "--size", "10x10"]) == 1
    err = capsys.readouterr().err
    assert f"{out}: preview size must be at least" in err and ".tmp" not in err
    motion = motionconv.read(src)
    bad = motion.replace(
        skeleton=motion.skeleton.replace(names=("bad\nname", *motion.skeleton.names[1:]))
    )
    with pytest.raises(motionconv.WriteError) as caught:
        motionconv.write(bad, tmp_path / "w.bvh")
    assert caught.value.path == str(tmp_path / "w.bvh") and ".tmp" not in str(caught.value)
    with pytest.raises(motionconv.OptionError, match="precision.*<= 17; got 99"):
        motionconv.write(motion, tmp_path / "w.bvh", precision=99)  # checked by its Option
    assert list(tmp_path.iterdir()) == []


def test_the_version_has_one_source(capsys):
    from importlib import metadata

    assert motionconv.__version__ == metadata.version("motionconv")
    with pytest.raises(SystemExit):
        main(["--version"])
    assert capsys.readouterr().out.strip() == f"motionconv {metadata.version('motionconv')}"
    assert motionconv.__version__ in (ROOT / "pyproject.toml").read_text()


def test_info_measures_the_figure_as_it_stands_not_its_rest_pose(tmp_path, capsys):
    # The example walk on a copy of its skeleton whose rest pose is folded up (every joint
    # frame turned at random): the frames, and so the performer, are the same.
    walk = motionconv.read(ROOT / "examples" / "walk_turn.jsonl")
    folded = walk.skeleton.replace(
        rest_rotations=Rotation.random(walk.skeleton.joint_count, random_state=4).as_quat()
    )
    standing = ops.standing_height(walk.skeleton)  # the T-pose rest stands: the true height
    assert abs(ops.standing_height(folded) - standing) > 0.2  # the folded rest does not
    heights = []
    for name, skeleton in (("folded.glb", folded), ("standing.glb", walk.skeleton)):
        motionconv.write(walk.replace(skeleton=skeleton), tmp_path / name, mesh=False)
        assert main(["info", str(tmp_path / name), "--json"]) == 0
        heights.append(json.loads(capsys.readouterr().out)["height_m"])
    # the frames alone decide it, and a walking figure stands a little below its T-pose
    assert abs(heights[0] - heights[1]) < 1e-3
    assert 0.85 * standing < heights[0] <= standing
