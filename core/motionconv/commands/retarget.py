"""``motionconv retarget SOURCE TARGET_RIG OUTPUT``: a motion put on another skeleton."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .. import batch
from ..errors import OptionError, ReadError
from .common import (
    add_reading_flags,
    add_writing_flags,
    parse_pairs,
    refuse_folder,
    say_done,
    writing_options,
)


def add_command(sub: Any, common: argparse.ArgumentParser) -> None:
    cmd = sub.add_parser(
        "retarget",
        help="put a motion on another skeleton (a Mixamo, VRM, Unreal or your own rig)",
        description=(
            "Read SOURCE, put its motion on the skeleton of TARGET_RIG (any FBX, BVH, glTF "
            "or USD file holding one: only its joints, names and rest pose are used) and "
            "write OUTPUT in the format its extension names. One line reports which "
            "humanoid roles were mapped."
        ),
        parents=[common],
    )
    cmd.add_argument("source", metavar="SOURCE", help="the motion (any format motionconv reads)")
    cmd.add_argument("rig", metavar="TARGET_RIG", help="the file holding the target skeleton")
    cmd.add_argument("output", metavar="OUTPUT", help="the retargeted motion")
    cmd.add_argument(
        "--map",
        metavar="FILE",
        help="mapping file for rigs the name table does not know: ROLE_OR_JOINT = TARGET_JOINT",
    )
    cmd.add_argument(
        "--no-ik",
        action="store_true",
        help="leave planted feet to the bone directions (no leg IK; the same as -w ik=off)",
    )
    add_reading_flags(cmd)
    cmd.add_argument(
        "-R",
        dest="rig_option",
        action="append",
        metavar="KEY=VALUE",
        help="reader option for TARGET_RIG (repeatable; -R units=cm, -R skin=1)",
    )
    add_writing_flags(cmd, "OUTPUT")
    cmd.set_defaults(func=run_retarget)


def run_retarget(args: argparse.Namespace) -> int:
    # What can fail on the command line fails before the source is read, naming the
    # argument it came from.
    refuse_folder(args.output)
    write_options = writing_options(args)
    if {"rig", "rig_map"} & set(write_options):
        raise OptionError("retarget takes its rig as TARGET_RIG and its mapping as --map, not -w")
    if args.no_ik:
        write_options["ik"] = "off"
    for path, name in ((args.source, "SOURCE"), (args.rig, "TARGET_RIG"), (args.map, "--map")):
        if path is not None and not Path(path).is_file():
            why = "is a folder, not a file" if Path(path).is_dir() else "no such file"
            raise ReadError(Path(path), f"{why} (given as {name})")
    rig = {"rig": args.rig} | ({"rig_map": args.map} if args.map else {})
    job = batch.Job(
        args.source,
        args.output,
        args.from_format,
        args.to_format,
        parse_pairs(args.read_option, "-r"),
        write_options | rig,
        args.force,
        parse_pairs(args.rig_option, "-R"),
    )
    say_done(args.output, job.run(), args.quiet)
    return 0
