"""Previews (real images with content), progress bars on a terminal only, batches in
parallel processes and on a Dask cluster."""

from __future__ import annotations

import fcntl
import os
import pty
import select
import struct
import subprocess
import sys
import termios
from pathlib import Path

import numpy as np
import pytest

import motionconv
from motionconv.commands.main import main
from motionconv_arkit.synthetic import Performance, timestamps, write_capture

from ..support import CORPUS, ROOT, require_module

PIL = require_module("PIL.Image")
require_module("matplotlib")


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> dict[str, Path]:
    """The same kind of motion in every readable format."""
    folder = tmp_path_factory.mktemp("preview")
    capture = write_capture(folder / "take.jsonl", Performance(seed=0), timestamps(1.0, 30.0))
    bvh = CORPUS / "bvh-toolbox" / "walk01.bvh"
    out = {"arkit": capture, "bvh": bvh}
    motion = motionconv.read(bvh)
    if _has("pxr"):
        out["usd"] = motionconv.write(motion, folder / "walk.usda")
    if _has("pygltflib"):
        out["gltf"] = motionconv.write(motion, folder / "walk.glb")
    return out


def _has(module: str) -> bool:
    try:
        __import__(module)
        return True
    except ImportError:
        return False


def figure_pixels(image) -> int:
    """Pixels in the stick figure's colour (orange-brown lines)."""
    rgb = np.asarray(image.convert("RGB")).astype(int)
    return int(
        ((rgb[..., 0] > 150) & (rgb[..., 1] > 60) & (rgb[..., 1] < 140) & (rgb[..., 2] < 90)).sum()
    )


@pytest.mark.parametrize("fmt", ["arkit", "bvh", "usd", "gltf"])
def test_png_contact_sheet_for_every_format(tmp_path, inputs, fmt):
    if fmt not in inputs:
        pytest.skip(f"{fmt} library not installed")
    out = tmp_path / "sheet.png"
    assert main(["preview", str(inputs[fmt]), "-o", str(out), "-q"]) == 0
    image = PIL.open(out)
    assert image.format == "PNG" and image.size == (1600, 800)
    assert figure_pixels(image) > 2000  # eight frames, two views of a stick figure
    rgb = np.asarray(image.convert("RGB"))
    assert rgb.std() > 5  # not blank


def test_png_size_option_and_minimum(tmp_path, inputs, capsys):
    out = tmp_path / "big.png"
    assert (
        main(
            [
                "preview",
                str(inputs["bvh"]),
                "-o",
                str(out),
                "--size",
                "2000x900",
                "--frames",
                "5",
                "-q",
            ]
        )
        == 0
    )
    assert PIL.open(out).size == (2000, 900)
    assert (
        main(
            [
                "preview",
                str(inputs["bvh"]),
                "-o",
                str(tmp_path / "t.png"),
                "--size",
                "256x256",
                "-q",
            ]
        )
        == 0
    )  # a thumbnail
    assert PIL.open(tmp_path / "t.png").size == (256, 256)
    assert (
        main(["preview", str(inputs["bvh"]), "-o", str(tmp_path / "s.png"), "--size", "200x400"])
        == 1
    )
    assert "at least 256x256" in capsys.readouterr().err
    assert not (tmp_path / "s.png").exists()


def test_gif_animation_at_the_requested_rate(tmp_path, inputs):
    out = tmp_path / "anim.gif"
    assert (
        main(
            [
                "preview",
                str(inputs["arkit"]),
                "-o",
                str(out),
                "--fps",
                "10",
                "--size",
                "480x270",
                "-q",
            ]
        )
        == 0
    )
    image = PIL.open(out)
    assert image.size == (480, 270)
    motion = motionconv.read(inputs["arkit"])
    assert image.n_frames == len(range(0, motion.frame_count, 3))  # 30 fps shown at 10
    assert image.info["duration"] == 100
    image.seek(image.n_frames // 2)
    assert figure_pixels(image) > 200


def test_mp4_animation(tmp_path, inputs):
    imageio_ffmpeg = require_module("imageio_ffmpeg")
    out = tmp_path / "anim.mp4"
    assert main(["preview", str(inputs["bvh"]), "-o", str(out), "--size", "640x360", "-q"]) == 0
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert frames == motionconv.read(inputs["bvh"]).frame_count


def test_preview_does_not_load_matplotlib_for_other_commands():
    code = (
        "import sys; from motionconv.commands.main import main; main(['formats']); "
        "print('matplotlib' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.strip().endswith("False")


# -- progress -------------------------------------------------------------------------


def run_on_terminal(args: list[str]) -> str:
    """Run a console command with stderr on a pseudo-terminal; return what it showed."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # 100 columns
    env = dict(os.environ, MOTIONCONV_PROGRESS_DELAY="0")
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=slave, env=env)
    os.close(slave)
    chunks = []
    while True:
        ready, _, _ = select.select([master], [], [], 30)
        if not ready:
            break
        try:
            data = os.read(master, 4096)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    proc.wait(timeout=60)
    os.close(master)
    return b"".join(chunks).decode(errors="replace")


def test_progress_bar_on_a_terminal_only(tmp_path):
    capture = write_capture(tmp_path / "long.jsonl", Performance(seed=0), timestamps(20.0, 60.0))
    script = [
        sys.executable,
        "-c",
        "import sys; from motionconv_arkit.cli import main; sys.exit(main())",
    ]
    shown = run_on_terminal(script + [str(capture), str(tmp_path / "a.bvh")])
    assert "reading long.jsonl" in shown and "%|" in shown
    quiet = run_on_terminal(script + [str(capture), str(tmp_path / "b.bvh"), "-q"])
    assert "%|" not in quiet
    piped = subprocess.run(
        script + [str(capture), str(tmp_path / "c.bvh")],
        capture_output=True,
        text=True,
        env=dict(os.environ, MOTIONCONV_PROGRESS_DELAY="0"),
    )
    assert piped.returncode == 0 and "%|" not in piped.stderr


# -- batches --------------------------------------------------------------------------


@pytest.fixture
def library(tmp_path) -> Path:
    folder = tmp_path / "library"
    (folder / "walks").mkdir(parents=True)
    for rel in ("bvh-toolbox/walk01.bvh", "biovision-example-bvhio/example.bvh"):
        (folder / Path(rel).name).write_bytes((CORPUS / rel).read_bytes())
    (folder / "walks" / "pfnn.bvh").write_bytes(
        (CORPUS / "pfnn-fairmotion" / "pfnn_hierarchy.bvh").read_bytes()
    )
    (folder / "broken.bvh").write_text("HIERARCHY\nROOT a\n{\nOFFSET 0 0\n}\n")
    return folder


def test_batch_converts_the_rest_and_names_the_failures(tmp_path, library, capsys):
    out = tmp_path / "out"
    out.mkdir()
    code = main(
        ["convert", str(library), "--to", "bvh", "--out-dir", str(out), "-j", "2", "-w", "units=m"]
    )
    err = capsys.readouterr().err
    assert code == 1
    assert "converted 3 of 4 file(s); 1 failed" in err and str(library / "broken.bvh") in err
    assert "OFFSET expects 3 numbers" in err
    for rel in ("walk01.bvh", "example.bvh", "walks/pfnn.bvh"):
        back = motionconv.read(out / rel, units="m")
        source = motionconv.read(library / rel)
        np.testing.assert_allclose(
            motionconv.ops.forward_kinematics(back)[0],
            motionconv.ops.forward_kinematics(source)[0],
            atol=1e-6,
        )
    assert not (out / "broken.bvh").exists()


def test_batch_with_globs_and_a_format_extension(tmp_path, library, capsys):
    require_module("pygltflib")
    out = tmp_path / "glb"
    out.mkdir()
    assert (
        main(
            [
                "convert",
                str(library / "*.bvh"),
                "--to",
                "gltf",
                "--out-dir",
                str(out),
                "-j",
                "1",
                "-q",
            ]
        )
        == 1
    )
    assert sorted(p.name for p in out.iterdir()) == ["example.glb", "walk01.glb"]


def test_batch_needs_an_output_folder_and_format(tmp_path, library, capsys):
    for paths in (
        [library / "walk01.bvh"],
        [library / "walk01.bvh", library / "example.bvh", tmp_path / "x.bvh"],
    ):
        with pytest.raises(SystemExit) as info:
            main(["convert", *map(str, paths)])
        assert info.value.code == 2
    assert main(["convert", str(library), "--out-dir", str(tmp_path), "-q"]) == 1
    assert "need --out-dir DIR and --to FORMAT" in capsys.readouterr().err


def test_dask_cluster_gives_the_same_outputs(tmp_path, library):
    distributed = require_module("distributed")
    local, remote = tmp_path / "local", tmp_path / "dask"
    local.mkdir()
    remote.mkdir()
    assert main(["convert", str(library), "--to", "bvh", "--out-dir", str(local), "-q"]) == 1
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        code = main(
            [
                "convert",
                str(library),
                "--to",
                "bvh",
                "--out-dir",
                str(remote),
                "--dask-scheduler",
                cluster.scheduler_address,
                "-q",
            ]
        )
    assert code == 1  # the broken file fails the same way
    names = sorted(str(p.relative_to(local)) for p in local.rglob("*.bvh"))
    assert names == sorted(str(p.relative_to(remote)) for p in remote.rglob("*.bvh"))
    assert len(names) == 3
    for name in names:
        assert (local / name).read_bytes() == (remote / name).read_bytes()


def test_info_for_many_files(library, capsys):
    files = [str(library / "walk01.bvh"), str(library / "example.bvh"), str(library / "broken.bvh")]
    assert main(["info", *files]) == 1
    captured = capsys.readouterr()
    lines = captured.out.strip().splitlines()
    assert len(lines) == 2 and "19 joints, 101 frames at 24 fps" in lines[0]
    assert "1 of 3 file(s) could not be read" in captured.err
    assert main(["info", *files[:2], "--tree"]) == 0
    assert "  Hips" in capsys.readouterr().out


def test_batch_docs_exist():
    text = (ROOT / "docs" / "batch.md").read_text()
    assert "--dask-scheduler" in text and "LocalCluster" in text


def test_a_second_motion_beside_the_first(tmp_path, inputs, capsys):
    """``--beside``: the retargeted result drawn below its source, same frames: twice the
    figure pixels of one sheet's rows, in a taller picture."""
    rig = CORPUS / "bvh-toolbox" / "walk01.bvh"
    result = tmp_path / "on_rig.bvh"
    assert main(["-q", "retarget", str(inputs["bvh"]), str(rig), str(result)]) == 0
    one, two = tmp_path / "one.png", tmp_path / "two.png"
    assert main(["preview", str(inputs["bvh"]), "-o", str(one), "-q"]) == 0
    assert main(["preview", str(inputs["bvh"]), "--beside", str(result), "-o", str(two)]) == 0
    image = PIL.open(two)
    assert image.size == (1600, 1400)
    rgb = np.asarray(image.convert("RGB"))
    top, bottom = rgb[: rgb.shape[0] // 2], rgb[rgb.shape[0] // 2 :]
    for half in (top, bottom):
        assert figure_pixels(PIL.fromarray(half)) > 1000
    assert main(["preview", str(inputs["bvh"]), "--beside", str(result), "-o", "x.gif"]) == 1
    assert "--beside draws on a .png contact sheet only" in capsys.readouterr().err
