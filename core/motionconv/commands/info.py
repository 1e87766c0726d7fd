"""``motionconv info FILE...``: what a motion file holds, as text or JSON."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from ..api import read
from ..body.roles import match_roles
from ..body.schemes import HUMANOID_KEY, ROLES
from ..errors import MotionConvError
from ..model import Motion, ops
from .common import PROG, add_reading_flags, parse_pairs

_SUMMARY_KEYS = ("format", "joints", "frames", "fps", "duration_s", "height_m", "units", "tips")


def add_command(sub: Any, common: argparse.ArgumentParser) -> None:
    info = sub.add_parser("info", help="describe motion files", parents=[common])
    info.add_argument("files", nargs="+", metavar="FILE")
    add_reading_flags(info)
    info.add_argument("--json", action="store_true", help="machine-readable JSON")
    info.add_argument("--tree", action="store_true", help="with several files: their trees too")
    info.set_defaults(func=run_info)


def describe(motion: Motion, fmt: str) -> dict[str, Any]:
    """What ``info`` shows, as plain data. ``height_m`` is how tall the figure stands as it
    moves (the median over frames of its vertical extent), not its rest pose's height."""
    sk = motion.skeleton
    match = match_roles(sk, motion.meta.get(HUMANOID_KEY))
    # Per-joint entries (dicts keyed by joint names, such as a format's channel layouts)
    # are data for writers, not a summary.
    names = set(sk.names)
    meta = {
        k: v
        for k, v in motion.meta.items()
        if k not in ("source_path", HUMANOID_KEY) and not ops.is_per_joint(v, names)
    }
    return {
        "format": fmt,
        "height_m": round(ops.figure_height(motion), 4),
        "joints": sk.joint_count,
        "frames": motion.frame_count,
        "fps": motion.fps,
        "duration_s": motion.duration,
        "units": motion.meta.get("units", "m"),
        "tips": int(sk.tip_parents.size),
        # what retarget would map: role -> joint
        "humanoid": {
            "names": match.scheme,
            "roles": {r: sk.names[j] for r, j in sorted(match.roles.items())},
        },
        "tree": [
            {"name": n, "parent": None if p < 0 else sk.names[p]}
            for n, p in zip(sk.names, sk.parents)
        ],
        "meta": meta,
    }


def tree_lines(motion: Motion) -> list[str]:
    """The joint tree, indented by depth."""
    depth = motion.skeleton.depth()
    # Indentation stops growing at 32 levels (a deeper joint shows its depth), so a skeleton
    # nested thousands deep prints in linear, not quadratic, space.
    return [
        "  " + "  " * min(int(d), 32) + (f"[depth {int(d)}] " if d > 32 else "") + name
        for name, d in zip(motion.skeleton.names, depth)
    ]


def run_info(args: argparse.Namespace) -> int:
    read_options = parse_pairs(args.read_option, "-r")
    if len(args.files) > 1:
        return _info_many(args, read_options)
    motion = read(args.files[0], args.from_format, **read_options)
    data = describe(motion, motion.meta.get("source_format", "?"))
    if args.json:
        print(json.dumps(data, indent=2, default=str))
        return 0
    print(f"file:      {args.files[0]}")
    for key in _SUMMARY_KEYS:
        value = data[key]
        shown = f"{value:g}" if isinstance(value, float) else value
        print(f"{key + ':':<10} {shown}")
    for key, value in data["meta"].items():
        if key not in ("source_format", "units"):
            print(f"{key + ':':<10} {value}")
    found = data["humanoid"]
    print(f"humanoid:  {len(found['roles'])} of {len(ROLES)} roles ({found['names']} names)")
    print("tree:")
    print("\n".join(tree_lines(motion)))
    return 0


def _info_many(args: argparse.Namespace, read_options: dict[str, str]) -> int:
    """One summary line per file (and each joint tree with --tree); failures named."""
    failed, rows = [], []
    for name in args.files:
        try:
            motion = read(name, args.from_format, **read_options)
        except MotionConvError as exc:
            failed.append(name)
            print(f"{PROG}: error: {exc}", file=sys.stderr)
            continue
        data = describe(motion, motion.meta.get("source_format", "?"))
        rows.append({"file": name, **data})
        if not args.json:
            print(
                f"{name}: {data['format']}, {data['joints']} joints, {data['frames']} frames "
                f"at {data['fps']:g} fps, {data['duration_s']:.2f} s, {data['units']}, "
                f"{data['height_m']:.2f} m tall"
            )
            if args.tree:
                print("\n".join(tree_lines(motion)))
    if args.json:
        print(json.dumps(rows, indent=2, default=str))
    if failed:
        print(
            f"{PROG}: {len(failed)} of {len(args.files)} file(s) could not be read: "
            f"{', '.join(failed)}",
            file=sys.stderr,
        )
    return 1 if failed else 0
