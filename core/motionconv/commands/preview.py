"""``motionconv preview IN -o OUT``: a PNG contact sheet, or a GIF / MP4 animation."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..api import ground, read
from ..errors import WriteError
from ..ground.grounding import MONOCULAR_KEY, planted_feet
from ..io.atomic import atomic_path, check_output
from ..render.preview import Feet, preview
from .common import add_ground_flag, add_reading_flags, parse_pairs


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = text.lower().split("x")
        return int(w), int(h)
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must be WIDTHxHEIGHT, got {text!r}") from None


def add_command(sub: Any, common: argparse.ArgumentParser) -> None:
    prev = sub.add_parser(
        "preview", help="a PNG contact sheet or a GIF / MP4 animation", parents=[common]
    )
    prev.add_argument("input", metavar="IN")
    prev.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="OUT",
        help=".png (contact sheet), .gif or .mp4 (animation)",
    )
    add_reading_flags(prev)
    prev.add_argument("--fps", type=float, help="animation rate (default: the motion's)")
    prev.add_argument(
        "--size",
        type=_size,
        metavar="WxH",
        help="pixels, 256x256 and up (default 1600x800 for .png, 960x540 for animations)",
    )
    prev.add_argument("--frames", type=int, default=8, help="frames on a contact sheet")
    prev.add_argument(
        "--beside",
        metavar="FILE",
        help=".png: a second motion (a retargeted result, say) drawn below IN, same frames",
    )
    prev.add_argument("--force", action="store_true", help="replace an existing OUT")
    add_ground_flag(prev)
    prev.set_defaults(func=run_preview)


def run_preview(args: argparse.Namespace) -> int:
    src, out = Path(args.input), Path(args.output)
    if out.suffix.lower() not in (".png", ".gif", ".mp4"):  # before reading the input
        raise WriteError(out, "a preview must end in .png, .gif or .mp4")
    if args.beside and out.suffix.lower() != ".png":
        raise WriteError(out, "--beside draws on a .png contact sheet only")
    check_output(out, force=args.force, inputs=(src,))
    motion = read(src, args.from_format, **parse_pairs(args.read_option, "-r"))
    # As the other commands would write it (grounded, for a monocular capture), with the
    # floor drawn and a dot under each planted foot.
    motion, report = ground(motion, args.ground)
    on_zero = not report.skipped and bool(motion.meta.get(MONOCULAR_KEY))
    feet = Feet(0.0 if on_zero else None, planted_feet(motion))
    beside = (read(args.beside), Path(args.beside).name) if args.beside else None
    with atomic_path(out) as tmp:
        preview(
            motion,
            tmp,
            src.name,
            fps=args.fps,
            size=args.size,
            count=args.frames,
            beside=beside,
            feet=feet,
        )
    if not args.quiet:
        print(f"{out}: preview of {motion.frame_count} frames", file=sys.stderr)
    return 0
