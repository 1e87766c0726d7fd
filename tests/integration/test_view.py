"""Issue 37: ``motionconv view`` in a real browser. The command serves the page; headless
Chromium (the system's, with software WebGL, driven by Playwright) loads it; the tests
look at the pixels: the figure in its colour where our forward kinematics, projected with
the page's camera, puts the joints; a later frame with the legs elsewhere; two inputs as
two figures; a steady paused frame. Bad input is one line, with no server started."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ..support import CMU, CORPUS, EXAMPLE, ROOT, read, require_module, world_positions

WALK01 = CORPUS / "bvh-toolbox" / "walk01.bvh"
SIZE = {"width": 1000, "height": 700}
ORANGE, BLUE = (255, 80, 0), (0, 110, 255)  # the first figure's colour, the second's
CHROMIUM_ARGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox"]


def chromium() -> str:
    """The system's Chromium; else skip (fail under CI, which installs it)."""
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if not found:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed (apt-get install chromium)")
        pytest.skip("chromium not installed: apt-get install chromium")
    return found


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def viewing(*args: str, port: int | None = None):
    """``motionconv view ARGS --no-browser --port P`` running (a free port, or ``port``):
    yields the address it printed; then Ctrl-C (SIGINT), which must end it with exit 0.
    With ``port=0`` (any free one) the address names the port the server bound."""
    asked = free_port() if port is None else port
    port = asked
    run = subprocess.Popen(
        [sys.executable, "-m", "motionconv", "view", *args, "--no-browser", "--port", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = run.stdout.readline().strip()
        if asked == 0:
            port = int(line.rpartition(":")[2]) if line.startswith("http://127.0.0.1:") else 0
            assert port > 0, line
        assert line == f"http://127.0.0.1:{port}", (line, run.stderr.read() if run.poll() else "")
        yield line
    finally:
        run.send_signal(signal.SIGINT)
        try:
            code = run.wait(timeout=20)
        except subprocess.TimeoutExpired:
            run.kill()
            raise
        assert code == 0, run.stderr.read()[-2000:]


@pytest.fixture(scope="module")
def browser():
    require_module("viser")
    playwright = require_module("playwright.sync_api")
    executable = chromium()
    with playwright.sync_playwright() as p:
        launched = p.chromium.launch(executable_path=executable, headless=True, args=CHROMIUM_ARGS)
        yield launched
        launched.close()


def shoot(browser, url: str, shown: str, path: Path | None = None, frame: int = 0) -> np.ndarray:
    """(H, W, 3) the page once its scene has arrived: the info panel names ``shown``, the
    timeline's clock says ``frame``, and two shots a moment apart agree."""
    page = browser.new_page(viewport=SIZE)
    try:
        page.goto(url)
        page.get_by_text(shown).first.wait_for(timeout=60_000)
        page.wait_for_function(
            "t => [...document.querySelectorAll('input')].some(i => i.value.startsWith(t))",
            arg=f"frame {frame} of",
            timeout=60_000,
        )
        before = None
        for _ in range(40):
            time.sleep(0.5)
            shot = page.screenshot()
            if shot == before:
                break
            before = shot
        if path is not None:
            path.write_bytes(shot)
    finally:
        page.close()
    import io

    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(shot)).convert("RGB")).astype(int)


# the page's own widgets, which no figure is drawn under in these tests: the software
# WebGL notice (an orange bar, top left), the axes gizmo (bottom left), the GUI panel
CHROME = (
    (slice(0, 170), slice(0, 330)),
    (slice(620, 700), slice(0, 80)),
    (slice(0, 370), slice(650, 1000)),
)


def coloured(image: np.ndarray, colour: tuple[int, int, int], within: int = 60) -> np.ndarray:
    """Where the scene shows ``colour`` (the page's widgets left out)."""
    mask = np.abs(image - np.array(colour)).max(axis=-1) <= within
    for rows, cols in CHROME:
        mask[rows, cols] = False
    return mask


def projected(points: np.ndarray, position, look_at, fov: float) -> np.ndarray:
    """(N, 2) pixel positions of world points (N, 3) through a pinhole camera at
    ``position`` looking at ``look_at`` (up +Y, vertical field of view ``fov``), as
    three.js's perspective camera draws them in a SIZE viewport."""
    forward = np.asarray(look_at, float) - np.asarray(position, float)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = points - np.asarray(position, float)
    depth = rel @ forward
    half = np.tan(fov / 2)
    aspect = SIZE["width"] / SIZE["height"]
    x = (rel @ right) / (depth * half * aspect)
    y = (rel @ up) / (depth * half)
    return np.stack([(x + 1) / 2 * SIZE["width"], (1 - y) / 2 * SIZE["height"]], axis=1)


def near(mask: np.ndarray, pixels: np.ndarray, radius: int = 5) -> np.ndarray:
    """Per pixel position, whether ``mask`` holds within ``radius`` of it."""
    out = []
    for x, y in np.round(pixels).astype(int):
        x0, y0 = max(x - radius, 0), max(y - radius, 0)
        out.append(bool(mask[y0 : y + radius + 1, x0 : x + radius + 1].any()))
    return np.array(out)


def test_walk01_stands_on_its_floor_where_our_kinematics_puts_it(browser, tmp_path):
    from motionconv.render.viewer import camera, figure, side_by_side

    with viewing(str(WALK01), "--frame", "0") as url:
        shot = tmp_path / "view.png"
        image = shoot(browser, url, "walk01.bvh", shot)
        again = shoot(browser, url, "walk01.bvh")
    assert np.array_equal(image, again)  # a paused frame is steady
    figure_pixels = coloured(image, ORANGE)
    floor_pixels = coloured(image, (150, 150, 150), within=25)
    assert figure_pixels.sum() > 200 and floor_pixels.sum() > 2000
    # the joints, where the page's camera sees them: on the figure's pixels
    motion = read(WALK01)
    shown = figure(motion, "walk01.bvh", np.zeros((motion.frame_count, 0, 3)), "")
    view = camera([shown], side_by_side([shown]))
    joints = projected(world_positions(motion)[0], view.position, view.look_at, view.fov)
    hits = near(figure_pixels, joints)
    assert hits.mean() > 0.9, joints[~hits]
    # and not where they are not: the same points a figure's width aside miss (the
    # camera is framed on the figure, so mirrored about the image they would not)
    width = np.ptp(joints[:, 0])
    aside = joints + [1.2 * width, 0.0]
    assert near(figure_pixels, aside).mean() < 0.3
    # the docs' picture is this one (docs/view.md)
    if os.environ.get("MOTIONCONV_DOCS_SHOTS"):
        shutil.copy(shot, ROOT / "docs" / "view.png")


def test_a_later_frame_shows_the_legs_moved(browser):
    """Frame 40 (1.7 s in, mid-stride) against frame 0 (standing): the figure's lower
    half, its legs, lies elsewhere."""
    masks = {}
    for frame in ("0", "40"):
        with viewing(str(WALK01), "--frame", frame) as url:
            masks[frame] = coloured(shoot(browser, url, "walk01.bvh", frame=int(frame)), ORANGE)

    def legs(mask: np.ndarray) -> np.ndarray:
        rows = np.flatnonzero(mask.any(axis=1))
        out = np.zeros_like(mask)
        middle = (rows.min() + rows.max()) // 2
        out[middle:] = mask[middle:]
        return out

    before, after = legs(masks["0"]), legs(masks["40"])
    assert before.sum() > 50 and after.sum() > 50
    overlap = (before & after).sum() / min(before.sum(), after.sum())
    assert overlap < 0.5, overlap


def test_a_capture_and_its_fbx_show_two_figures(browser, tmp_path):
    """``motionconv view capture.jsonl take.fbx``: the capture and the FBX written from it,
    side by side, one orange and one blue."""
    import motionconv

    fbx = tmp_path / "take.fbx"
    motionconv.write(read(EXAMPLE), fbx)
    with viewing(str(EXAMPLE), str(fbx), "--frame", "0") as url:
        image = shoot(browser, url, "take.fbx")
    assert coloured(image, ORANGE).sum() > 200 and coloured(image, BLUE).sum() > 200


@pytest.mark.parametrize(
    "path",
    [CMU, ROOT / "tests" / "data" / "fbx" / "maya_kenney_character_7700_binary.fbx"],
    ids=["bvh", "fbx"],
)
def test_other_formats_open_with_a_figure(browser, path):
    with viewing(str(path), "--frame", "0") as url:
        image = shoot(browser, url, path.name)
    assert coloured(image, ORANGE).sum() > 100


def test_a_bad_file_is_one_line_and_no_server(tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n")
    port = free_port()
    run = subprocess.run(
        [sys.executable, "-m", "motionconv", "view", str(bad), "--no-browser", "--port", str(port)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    lines = run.stderr.strip().splitlines()
    assert run.returncode == 1 and len(lines) == 1 and str(bad) in lines[0], run.stderr
    assert run.stdout == ""  # no address: nothing was served
    with socket.socket() as s:
        s.bind(("127.0.0.1", port))  # and the port is free


def test_a_port_in_use_is_one_line_naming_it():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        run = subprocess.run(
            [sys.executable, "-m", "motionconv", "view", str(WALK01), "--no-browser"]
            + ["--port", str(port)],
            capture_output=True,
            text=True,
            timeout=60,
        )
    lines = run.stderr.strip().splitlines()
    assert run.returncode == 1 and len(lines) == 1 and f"port {port}" in lines[0], run.stderr


def made(kind: str, folder: Path) -> Path:
    """An example file of each reader we have no file of in the tests' data, made here:
    the ARKit example as glTF and USD, synthetic motcap and tyraX takes, a VRM avatar."""
    import motionconv

    if kind in ("glb", "usda"):
        path = folder / f"walk_turn.{kind}"
        motionconv.write(read(EXAMPLE), path)
        return path
    from motionconv_arkit.synthetic import Performance
    from motionconv_arkit.synthetic_takes import update_times, write_motcap, write_tmocap

    perf = Performance(seed=0)
    if kind == "motcap":
        path = folder / "motcap.json"
        write_motcap(path, perf, 2.0)
        return path
    if kind == "tmocap":
        path = folder / "take.tmocap"
        write_tmocap(path, perf, update_times(2.0, start=perf.start))
        return path
    from ..formats.vmc.test_vmc_rig import avatar

    path = folder / "avatar.vrm"
    avatar(path)
    return path


@pytest.mark.parametrize("kind", ["glb", "usda", "motcap", "tmocap", "vrm"])
def test_every_readers_example_opens_with_a_figure(browser, tmp_path, kind):
    if kind == "usda":
        require_module("pxr")
    path = made(kind, tmp_path)
    with viewing(str(path), "--frame", "0") as url:
        image = shoot(browser, url, path.name)
    assert coloured(image, ORANGE).sum() > 100


def test_a_clicked_joint_is_named(browser):
    """A click on a joint, where the page's camera puts it, names it in the panel."""
    from motionconv.render.viewer import camera, figure, side_by_side

    motion = read(WALK01)
    shown = figure(motion, "walk01.bvh", np.zeros((motion.frame_count, 0, 3)), "")
    view = camera([shown], side_by_side([shown]))
    head = motion.skeleton.names.index("Head")
    x, y = projected(world_positions(motion)[0][[head]], view.position, view.look_at, view.fov)[0]
    with viewing(str(WALK01), "--frame", "0") as url:
        page = browser.new_page(viewport=SIZE)
        try:
            page.goto(url)
            page.get_by_text("walk01.bvh").first.wait_for(timeout=60_000)
            time.sleep(2)
            page.mouse.click(float(x), float(y))
            page.wait_for_function(
                "t => [...document.querySelectorAll('input')].some(i => i.value === t)",
                arg="walk01.bvh: Head",
                timeout=20_000,
            )
        finally:
            page.close()


def frame_text(page) -> str:
    """What the timeline's clock says ("frame N of M, S s")."""
    values = page.eval_on_selector_all("input", "els => els.map(e => e.value)")
    return next(v for v in values if v.startswith("frame "))


def screenshot(page) -> np.ndarray:
    import io

    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB")).astype(int)


def test_play_in_the_page_advances_the_frame_and_pause_holds_it(browser):
    """Pressed in the page (the play box), the clock runs: the frame number advances and
    two screenshots a second apart differ; pressed again, it holds: the number and the
    picture stay. The server was asked for any free port (0) and printed the one bound."""
    with viewing(str(WALK01), "--frame", "0", port=0) as url:
        page = browser.new_page(viewport=SIZE)
        try:
            page.goto(url)
            page.get_by_text("walk01.bvh").first.wait_for(timeout=60_000)
            page.wait_for_function(
                "() => [...document.querySelectorAll('input')].some(i => i.value.startsWith("
                "'frame 0 of'))",
                timeout=60_000,
            )
            time.sleep(1)
            assert frame_text(page).startswith("frame 0 of")
            page.get_by_label("play").first.click()
            time.sleep(0.5)
            first, shot = frame_text(page), screenshot(page)
            time.sleep(1.0)
            second, later = frame_text(page), screenshot(page)
            started = int(first.split()[1])
            assert 0 < started < int(second.split()[1]), (first, second)
            assert (np.abs(shot - later).max(axis=-1) > 60).sum() > 200  # the figure moved
            page.get_by_label("play").first.click()  # pause
            time.sleep(0.5)
            held, shot = frame_text(page), screenshot(page)
            time.sleep(1.0)
            assert frame_text(page) == held
            assert np.array_equal(screenshot(page), shot)
        finally:
            page.close()


def test_the_camera_frames_the_figure_not_its_path(browser):
    """walk01 walks a few metres: the page's camera is framed on the figure as it
    stands, which fills a good part of the view's height (on the whole path it was a
    speck)."""
    with viewing(str(WALK01), "--frame", "0") as url:
        mask = coloured(shoot(browser, url, "walk01.bvh"), ORANGE)
    rows = np.flatnonzero(mask.any(axis=1))
    assert rows.max() - rows.min() > 0.45 * SIZE["height"], (rows.min(), rows.max())


def test_without_viser_the_command_names_the_install_line(tmp_path, capsys, monkeypatch):
    from motionconv.commands.main import main

    monkeypatch.setitem(sys.modules, "viser", None)  # import viser now fails
    code = main(["view", str(WALK01), "--no-browser", "--port", str(free_port())])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1 and "viser" in err[0] and "[view]" in err[0], err
