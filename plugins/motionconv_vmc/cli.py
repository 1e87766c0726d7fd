"""``motionconv record vmc://HOST:PORT OUT`` and ``motionconv play SOURCE vmc://HOST:PORT``.

python-osc is loaded when one of them runs, not before."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import motionconv
from motionconv import MotionConvError
from motionconv.plugin_api import (
    add_ground_flag,
    add_reading_flags,
    add_writing_flags,
    parse_pairs,
    warn,
    writing_options,
)

from .protocol import DEFAULT_PORT, is_vmc_url, parse_url

RESCUE_SUFFIX = ".recovered.bvh"  # beside OUT: what arrived, when OUT cannot be written


def add_commands(sub) -> None:
    common = [sub.motionconv_common]
    rec = sub.add_parser(
        "record",
        parents=common,
        help="record a VMC stream (VTuber apps' OSC) into any format",
        description="Listen for a VMC sender (Virtual Motion Capture, XR Animator, "
        "iPhone trackers ...) and write what it streams, resampled onto a clean frame grid, "
        "when the stream goes idle, --seconds run out, or on Ctrl-C.",
    )
    rec.add_argument("source", metavar=f"vmc://HOST:{DEFAULT_PORT}", help="where to listen")
    rec.add_argument("output", type=Path, metavar="OUT")
    rec.add_argument("--seconds", type=float, help="stop this long after the first frame")
    rec.add_argument("--idle", type=float, default=3.0, help="stop after this many idle seconds")
    rec.add_argument("--fps", type=float, help="frame rate to write (default: the stream's)")
    rec.add_argument("--max-gap", type=float, default=0.25, help="seconds of gap to fill")
    add_writing_flags(rec)
    rec.set_defaults(func=run_record)
    play = sub.add_parser(
        "play",
        parents=common,
        help="play any motion into a VMC receiver (VSeeFace, Warudo, VNyan ...)",
        description="Put a motion on a humanoid (the VRM avatar given, or one made from the "
        "source's proportions) and send it, frame by frame in real time, as the VMC "
        "protocol's bones.",
    )
    play.add_argument("input", type=Path, metavar="SOURCE")
    play.add_argument("target", metavar=f"vmc://HOST:{DEFAULT_PORT}", help="where to send")
    play.add_argument("--rig", type=Path, help="the receiver's avatar (.vrm, or any humanoid)")
    play.add_argument("--loop", action="store_true", help="play over and over until Ctrl-C")
    play.add_argument("--speed", type=float, default=1.0, help="times the take's own rate")
    add_reading_flags(play)
    add_ground_flag(play)
    play.set_defaults(func=run_play)


def _needs_python_osc() -> None:
    try:
        import pythonosc  # noqa: F401
    except ImportError:
        raise MotionConvError(
            "the vmc commands need python-osc: pip install 'motionconv[vmc]'"
        ) from None


def run_record(args: argparse.Namespace) -> int:
    _needs_python_osc()
    from .recorder import dropped, nominal_rate, record, to_motion

    if not is_vmc_url(args.source):
        raise MotionConvError(f"{args.source}: record listens on vmc://HOST:PORT")
    address = parse_url(args.source, "0.0.0.0")
    options = writing_options(args)
    # A stream cannot be had again: every option is checked before listening.
    motionconv.check_write(args.output, args.to_format, force=args.force, **options)
    live = sys.stderr.isatty() and not args.quiet
    start = time.monotonic()

    def status(recording, now: float) -> None:
        times = np.array(recording.times)
        rate = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 else 0.0
        lost = dropped(times, nominal_rate(times))
        sys.stderr.write(
            f"\r{address}: {recording.frame_count} frames, {lost} dropped, "
            f"{len(recording.seen)} bones seen, {rate:.1f} fps, {now - start:.0f} s   "
        )
        sys.stderr.flush()

    def ready() -> None:
        if not args.quiet:
            print(f"{address}: listening (Ctrl-C stops and writes)", file=sys.stderr)

    recording = record(
        address,
        seconds=args.seconds,
        idle=args.idle,
        status=status if live else None,
        ready=ready,
    )
    if live:
        sys.stderr.write("\n")
    motion = to_motion(recording, address, fps=args.fps, max_gap=args.max_gap)
    if recording.skipped():
        warn(f"skipped: {recording.skipped()}", str(address))
    written = _write_or_rescue(motion, args.output, args.to_format, args.force, options)
    if not args.quiet:
        print(
            f"{written}: {recording.frame_count} frames received, {len(recording.bones)} "
            f"bones, written as {motion.frame_count} frames at {motion.fps:g} fps",
            file=sys.stderr,
        )
    return 0


def run_play(args: argparse.Namespace) -> int:
    _needs_python_osc()
    from .performance import on_humanoid, perform
    from .player import play

    if not is_vmc_url(args.target):
        raise MotionConvError(f"{args.target}: play sends to vmc://HOST:PORT")
    to = parse_url(args.target, "127.0.0.1")
    motion = motionconv.read(args.input, args.from_format, **parse_pairs(args.read_option, "-r"))
    grounded, report = motionconv.ground(motion, args.ground)
    if not args.quiet and not report.skipped:
        print(report.line(), file=sys.stderr)
    rig = motionconv.read(args.rig) if args.rig else None
    performance = perform(on_humanoid(grounded, rig))
    if not args.quiet:
        print(
            f"{to}: playing {args.input.name} ({performance.frame_count} frames at "
            f"{performance.fps:g} fps, {len(performance.bones)} bones"
            f"{', looping' if args.loop else ''}; Ctrl-C stops)",
            file=sys.stderr,
        )
    done = play(performance, to, loop=args.loop, speed=args.speed)
    if not args.quiet:
        print(done.line(to), file=sys.stderr)
    return 0


def _write_or_rescue(motion, output: Path, to_format, force: bool, options: dict) -> Path:
    """``motion`` written to ``output``; if that fails, what arrived is kept: written as
    it came (not grounded, not retargeted) to a BVH file beside ``output``, which the
    error names."""
    try:
        return motionconv.write(motion, output, to_format, force=force, **options)
    except Exception as exc:  # noqa: BLE001 - whatever failed, the take must not be lost
        rescue = output.with_name(output.name + RESCUE_SUFFIX)
        try:
            motionconv.write(motion, rescue, "bvh", force=True)
        except Exception as again:  # noqa: BLE001
            raise MotionConvError(
                f"{output}: cannot be written ({exc}), and neither can the recording be kept "
                f"at {rescue} ({again})"
            ) from exc
        raise MotionConvError(
            f"{output}: cannot be written ({exc}); the {motion.frame_count} frames recorded "
            f"are kept in {rescue}"
        ) from exc
