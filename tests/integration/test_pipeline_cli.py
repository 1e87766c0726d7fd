"""The command line in scripted batch work: reruns, format names or extensions, silence,
progress bars, schedulers that do not answer, and the details users trip on."""

from __future__ import annotations

import io
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

import motionconv
from motionconv.commands.main import main
from motionconv_arkit.synthetic import Performance, timestamps, write_capture

from ..support import CORPUS, ROOT, require_module


@pytest.fixture
def library(tmp_path) -> Path:
    folder = tmp_path / "library"
    folder.mkdir()
    for rel in (
        "bvh-toolbox/walk01.bvh",
        "biovision-example-bvhio/example.bvh",
        "pfnn-fairmotion/pfnn_hierarchy.bvh",
    ):
        shutil.copy(CORPUS / rel, folder)
    return folder


def readme_batch_lines() -> list[str]:
    text = (ROOT / "README.md").read_text()
    return [
        ln.split("#")[0].strip()
        for ln in text.splitlines()
        if ln.startswith("motionconv convert library/")
    ]


def test_the_readme_batch_example_works_as_pasted(library, capsys, monkeypatch):
    monkeypatch.chdir(library.parent)
    lines = readme_batch_lines()
    assert lines, "the README shows a batch example"
    for line in lines:
        words = line.split()[1:]
        assert not Path(words[words.index("--out-dir") + 1]).exists()  # it gets created
        assert main(words) == 0, capsys.readouterr().err
    assert len(list(Path("usd").glob("*.usd*"))) == 3


def test_a_rerun_with_skip_existing_keeps_the_outputs_and_exits_0(library, tmp_path, capsys):
    out = tmp_path / "bvh"
    args = ["convert", str(library), "--to", "bvh", "--out-dir", str(out), "-j", "1"]
    assert main(args) == 0
    before = {p: p.stat().st_mtime_ns for p in out.iterdir()}
    capsys.readouterr()
    assert main(args) == 1  # without --skip-existing every existing output is a failure
    assert main([*args, "--skip-existing"]) == 0
    summary = capsys.readouterr().err.strip().splitlines()[-1]
    assert "converted 0 of 0" in summary and "kept 3 that already existed" in summary
    assert {p: p.stat().st_mtime_ns for p in out.iterdir()} == before


@pytest.mark.parametrize(
    "to, ext",
    [
        ("glb", ".glb"),
        ("usdz", ".usdz"),
        ("usda", ".usda"),
        ("gltf", ".glb"),
        (".gltf", ".gltf"),
        (".bvh", ".bvh"),
        ("usd", ".usda"),
    ],
)
def test_to_takes_a_format_name_or_an_extension(library, tmp_path, to, ext):
    require_module("pxr" if to.startswith("usd") else "pygltflib" if "gl" in to else "numpy")
    out = tmp_path / "out"
    assert (
        main(
            [
                "convert",
                str(library / "walk01.bvh"),
                str(library / "example.bvh"),
                "--to",
                to,
                "--out-dir",
                str(out),
                "-q",
            ]
        )
        == 0
    )
    assert sorted(p.name for p in out.iterdir() if not p.name.endswith(".bin")) == sorted(
        ["walk01" + ext, "example" + ext]
    )
    single = tmp_path / f"one{ext}"
    assert main(["convert", str(library / "walk01.bvh"), str(single), "--to", to, "-q"]) == 0
    assert motionconv.read(single).frame_count == 101


def test_quiet_prints_nothing_on_success_and_errors_still_go_to_stderr(library, tmp_path, capsys):
    out = tmp_path / "q"
    assert main(["convert", str(library), "--to", "bvh", "--out-dir", str(out), "-q"]) == 0
    assert main(["convert", str(library / "walk01.bvh"), str(tmp_path / "a.bvh"), "-q"]) == 0
    assert main(["-q", "convert", str(library / "walk01.bvh"), str(tmp_path / "b.bvh")]) == 0
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""
    (library / "broken.bvh").write_text("HIERARCHY\nROOT a\n{\nOFFSET 0 0\n}\n")
    assert (
        main(
            ["convert", str(library), "--to", "bvh", "--out-dir", str(out), "-q", "--skip-existing"]
        )
        == 1
    )
    err = capsys.readouterr().err
    assert "broken.bvh" in err and "error" in err


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_per_file_lines_are_printed_above_the_progress_bar(library, tmp_path, monkeypatch):
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    monkeypatch.setenv("MOTIONCONV_PROGRESS_DELAY", "0")
    assert (
        main(["convert", str(library), "--to", "bvh", "--out-dir", str(tmp_path / "o"), "-j", "1"])
        == 0
    )
    text = terminal.getvalue()
    assert "file/s" in text or "it/s" in text or "files" in text  # a bar was drawn
    for name in ("walk01.bvh", "example.bvh", "pfnn_hierarchy.bvh"):
        output = str(tmp_path / "o" / name)
        line = next(ln for ln in re.split(r"[\r\n]", text) if output + ":" in ln)
        # the per-file line stands on its own: it starts with its path, no bar glued to it
        assert line.lstrip().startswith(str(tmp_path / "o")), line
        assert "|" not in line


def test_an_unreachable_scheduler_fails_fast_and_says_what_it_tried(library, tmp_path):
    require_module("distributed")
    start = time.perf_counter()
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "motionconv",
            "convert",
            str(library),
            "--to",
            "bvh",
            "--out-dir",
            str(tmp_path / "o"),
            "--dask-scheduler",
            "tcp://127.0.0.1:9",
            "--dask-timeout",
            "1",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    elapsed = time.perf_counter() - start
    assert run.returncode == 1 and elapsed < 20
    assert "connecting to the Dask scheduler at tcp://127.0.0.1:9 (up to 1 s)" in run.stderr
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9 within 1 s" in run.stderr
    assert "Traceback" not in run.stderr


def test_debug_and_quiet_work_after_the_subcommand(library, tmp_path, capsys):
    src = library / "walk01.bvh"
    assert main(["convert", str(src), str(tmp_path / "a.bvh"), "--debug", "-q"]) == 0
    assert main(["info", str(src), "--quiet"]) == 0
    assert main(["convert", str(src), str(tmp_path / "b.bvh"), "--quiet", "--debug"]) == 0
    assert capsys.readouterr().err == ""


def test_a_usage_error_prints_the_subcommands_usage(library, tmp_path):
    run = subprocess.run(
        [sys.executable, "-m", "motionconv", "convert", "a", "b", "c"],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 2 and run.stderr.startswith("usage: motionconv convert")
    run = subprocess.run(
        [sys.executable, "-m", "motionconv", "info"], capture_output=True, text=True
    )
    assert run.returncode == 2 and run.stderr.startswith("usage: motionconv info")


SCRIPTS = ["motionconv", "arkit2bvh", "motion2bvh", "motion2usd", "motion2gltf"]


def _help(argv: list[str]) -> str:
    run = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys\nfrom motionconv.commands.main import main\n"
            "from motionconv_arkit.cli import main as arkit2bvh\n"
            "from motionconv_bvh.cli import main as motion2bvh\n"
            "from motionconv_usd.cli import main as motion2usd\n"
            "from motionconv_gltf.cli import main as motion2gltf\n"
            f"sys.exit({argv[0]}({argv[1:]!r}))",
        ],
        capture_output=True,
        text=True,
    )
    return run.stdout


@pytest.mark.parametrize(
    "argv",
    [
        ["main", "convert", "-h"],
        ["main", "info", "-h"],
        ["main", "preview", "-h"],
        ["main", "formats", "-h"],
        ["arkit2bvh", "-h"],
        ["motion2bvh", "-h"],
        ["motion2usd", "-h"],
        ["motion2gltf", "-h"],
    ],
)
def test_every_flag_has_help_and_none_shows_a_default_of_none(argv):
    text = _help(argv)
    assert "usage:" in text
    assert "(default: None)" not in text
    for flag in ("-r KEY=VALUE", "-w KEY=VALUE", "--from F", "--json"):
        for line in text.splitlines():
            if line.strip().startswith(flag):
                assert len(line.strip()) > len(flag) + 2, f"{flag} has no help in {argv}"


def test_choices_ignore_case_where_case_means_nothing(library, tmp_path):
    from motionconv_bvh.cli import main as motion2bvh

    out = tmp_path / "z.bvh"
    assert (
        motion2bvh(
            [
                str(library / "walk01.bvh"),
                str(out),
                "--rotation-order",
                "zxy",
                "--units",
                "CM",
                "-q",
            ]
        )
        == 0
    )
    assert "Zrotation Xrotation Yrotation" in out.read_text()
    assert (
        main(
            [
                "convert",
                str(library / "walk01.bvh"),
                str(tmp_path / "y.bvh"),
                "-w",
                "rotation_order=yxz",
                "-r",
                "up=y",
                "-q",
            ]
        )
        == 0
    )


def test_a_folder_as_output_says_to_use_out_dir(library, tmp_path, capsys):
    folder = tmp_path / "somedir"
    folder.mkdir()
    assert main(["convert", str(library / "walk01.bvh"), str(folder) + "/"]) == 1
    err = capsys.readouterr().err
    assert "is a folder" in err and "--out-dir" in err


def test_one_default_joint_set_whichever_command_reads_a_capture(tmp_path, capsys):
    from motionconv_arkit.cli import main as arkit2bvh

    capture = write_capture(tmp_path / "c.jsonl", Performance(seed=0), timestamps(0.5, 60.0))
    assert arkit2bvh([str(capture), str(tmp_path / "a.bvh")]) == 0
    assert main(["convert", str(capture), str(tmp_path / "b.bvh")]) == 0
    motionconv.convert(capture, tmp_path / "c.bvh")
    texts = [(tmp_path / n).read_text() for n in ("a.bvh", "b.bvh", "c.bvh")]
    assert texts[0] == texts[1] == texts[2] and texts[0].count("JOINT") == 27
    err = capsys.readouterr().err
    assert err.count("28 joints (tracked joint set)") == 2
    assert main(["info", str(capture)]) == 0
    assert re.search(r"^joint_set:\s+tracked$", capsys.readouterr().out, re.MULTILINE)


def test_cli_messages_name_flags_and_the_library_names_keywords(tmp_path, capsys):
    odd = tmp_path / "a.weird"
    odd.write_text("x")
    assert main(["info", str(odd)]) == 1
    assert "--from" in capsys.readouterr().err
    with pytest.raises(motionconv.UnknownFormatError, match="format= .read."):
        motionconv.read(odd)
    assert os.environ.get("MOTIONCONV_NO_SUCH") is None
