"""``motionconv view IN [IN2 ...]``: the takes in the browser, side by side on one clock,
until Ctrl-C. Every input is read (and grounded as the other commands would write it)
before any server starts, so a bad file is the usual one line and exit 1."""

from __future__ import annotations

import argparse
import signal
import socket
import sys
import warnings
import webbrowser
from pathlib import Path
from typing import Any

from ..api import ground, read
from ..errors import MotionConvError, MotionConvWarning, OptionError
from ..ground.grounding import planted_feet
from ..io.install import pip_install
from .common import add_ground_flag, add_reading_flags, parse_pairs
from .info import describe

DEFAULT_PORT = 8080


def add_command(sub: Any, common: argparse.ArgumentParser) -> None:
    view = sub.add_parser(
        "view", help="look at takes in the browser: scrub, play, compare", parents=[common]
    )
    view.add_argument("inputs", nargs="+", metavar="IN", help="one or more takes, side by side")
    view.add_argument(
        "--port", type=int, default=DEFAULT_PORT, help="local port (8080; 0: any free one)"
    )
    view.add_argument(
        "--no-browser", action="store_true", help="print the address only, open no browser"
    )
    view.add_argument("--frame", type=int, help="start paused at this frame")
    add_reading_flags(view)
    add_ground_flag(view)
    view.set_defaults(func=run_view)


def _info(path: Path, motion, said: list[str]) -> str:
    data = describe(motion, motion.meta.get("source_format", "?"))
    lines = [
        f"**{path.name}**",
        f"- format: {data['format']}, {data['joints']} joints",
        f"- {data['frames']} frames at {data['fps']:g} fps, {data['duration_s']:.2f} s",
        f"- units: {data['units']}, {data['height_m']:.2f} m tall",
    ]
    lines += [f"- warning: {w}" for w in said]
    return "\n".join(lines)


def _figures(args: argparse.Namespace) -> list:
    from ..render.viewer import figure

    out = []
    for name in args.inputs:
        path = Path(name)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", MotionConvWarning)
            motion = read(path, args.from_format, **parse_pairs(args.read_option, "-r"))
            motion, _ = ground(motion, args.ground)
        said = [str(w.message) for w in caught if issubclass(w.category, MotionConvWarning)]
        for text in said:
            print(f"motionconv: warning: {text}", file=sys.stderr)
        if motion.frame_count == 0:
            raise MotionConvError(f"{path}: holds no frames to show")
        feet = planted_feet(motion)
        out.append(figure(motion, path.name, feet, _info(path, motion, said)))
    return out


def _check_port(port: int) -> None:
    if not 0 <= port < 65536:
        raise OptionError(f"--port {port}: not a port (0 to 65535; 0: any free one)")
    if port == 0:
        return
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        try:
            probe.bind(("127.0.0.1", port))
        except OSError:
            raise OptionError(
                f"port {port} is in use on 127.0.0.1: give another with --port"
            ) from None


def run_view(args: argparse.Namespace) -> int:
    _check_port(args.port)
    figures = _figures(args)  # every input read before any server starts
    try:
        from ..render.viewer import Viewer

        viewer = Viewer(figures, args.port, args.frame)
    except ImportError as exc:
        raise MotionConvError(
            f"motionconv view needs the {exc.name or 'viser'} module: {pip_install('view')}"
        ) from None
    url = f"http://127.0.0.1:{viewer.port}"  # the port bound, not the one asked for
    print(url, flush=True)
    if not args.no_browser:
        webbrowser.open(url)
    previous = signal.signal(signal.SIGINT, lambda *_: viewer._stop.set())
    try:
        viewer.run()
    finally:
        signal.signal(signal.SIGINT, previous)
        viewer.stop()
    return 0
