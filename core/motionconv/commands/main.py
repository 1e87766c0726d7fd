"""The ``motionconv`` command line: its parser, the core's commands and any plugin's."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

from .. import __version__
from ..io.plugins import host
from . import check, convert, formats, info, plugins, preview, retarget, view
from .common import PROG, common_flags, run

# The core's own commands, one module each; plugins add theirs through the
# ``motionconv_add_commands`` hook.
COMMANDS = (convert, info, check, formats, plugins, preview, retarget, view)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Convert skeletal motion between formats (`motionconv formats` lists them).",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    parser.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        help="nothing on success (errors still go to stderr), no progress bar",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    common = common_flags()
    sub.motionconv_common = common  # a parent parser for plugin commands: --debug and -q
    for command in COMMANDS:
        command.add_command(sub, common)
    _add_plugin_commands(sub)
    return parser


def subcommand(parser: argparse.ArgumentParser, name: str) -> argparse.ArgumentParser:
    """The parser of one subcommand (for its own usage in errors)."""
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices[name]


def _add_plugin_commands(sub: Any) -> None:
    try:
        host().manager.hook.motionconv_add_commands(subparsers=sub)
    except Exception as exc:
        print(f"{PROG}: warning: a plugin failed to add its commands: {exc}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    if args.command == "convert" and not convert.is_batch(args) and len(args.paths) != 2:
        subcommand(parser, "convert").error(
            "convert takes IN OUT, or several inputs with --out-dir DIR --to FORMAT"
        )
    quiet = getattr(args, "quiet", False)
    return run(lambda: args.func(args), args.debug, quiet=quiet)
