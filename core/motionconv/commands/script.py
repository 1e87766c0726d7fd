"""The console-script factory format plugins use: ``motion2bvh IN OUT [options]``, a thin
wrapper over one conversion whose format options become flags."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from typing import Any

from ..batch import Job
from ..errors import MotionConvError
from ..io.plugins import registry
from ..io.registry import Option
from .common import add_ground_flag, parse_pairs, run, say_done, writing_options


def add_option_flags(parser: Any, options: Sequence[Option], dest_prefix: str) -> None:
    """Expose format options as ``--name-with-dashes`` flags (defaults: the Option's)."""
    for opt in options:
        flag = "--" + opt.name.replace("_", "-")
        default = opt.default
        shown = "" if default is None else f" (default: {default})"
        kwargs: dict[str, Any] = {
            "dest": dest_prefix + opt.name,
            "default": None,
            "help": f"{opt.help}{shown}",
        }
        if opt.choices:
            folded = {str(c).lower(): str(c) for c in opt.choices}
            kwargs["choices"] = [str(c) for c in opt.choices]
            kwargs["type"] = lambda text, folded=folded: folded.get(text.lower(), text)
        if opt.type is bool:
            kwargs["action"] = argparse.BooleanOptionalAction
            kwargs["help"] = f"{opt.help} (default: {'on' if default else 'off'})"
        elif not opt.choices:
            kwargs["metavar"] = opt.type.__name__.upper()
        parser.add_argument(flag, **kwargs)


def collect_flags(args: argparse.Namespace, prefix: str) -> dict[str, Any]:
    return {
        k[len(prefix) :]: v for k, v in vars(args).items() if k.startswith(prefix) and v is not None
    }


def _parser(prog: str, description: str) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument("input", metavar="IN")
    parser.add_argument("output", metavar="OUT")
    parser.add_argument("--force", action="store_true", help="replace an existing OUT")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    parser.add_argument("-q", "--quiet", action="store_true", help="no summary line")
    parser.add_argument(
        "-r",
        dest="read_option",
        action="append",
        metavar="KEY=VALUE",
        help="reader option of the input format",
    )
    parser.add_argument(
        "-w", dest="write_option", action="append", metavar="KEY=VALUE", help="writer option"
    )
    add_ground_flag(parser)
    return parser


def convert_script(
    prog: str,
    description: str,
    to_format: str,
    from_format: str | None = None,
) -> Callable[..., int]:
    """Build a console script ``prog IN OUT [options]``: a thin wrapper over convert.

    The input format's reader options (when ``from_format`` is fixed) and the output
    format's writer options become flags; ``-r``/``-w key=value`` pass anything else.
    """

    def main(argv: Sequence[str] | None = None) -> int:
        parser = _parser(prog, description)
        reg = registry()
        try:
            write_spec = reg.get(to_format)
            read_spec = reg.get(from_format) if from_format else None
        except MotionConvError as exc:  # the plugin behind this script failed to load
            print(f"{prog}: error: {exc} (see `motionconv plugins`)", file=sys.stderr)
            return 1
        read_names: set[str] = set()
        if read_spec is not None:
            group = parser.add_argument_group(f"{read_spec.name} input")
            add_option_flags(group, read_spec.read_options, "r_")
            read_names = {o.name for o in read_spec.read_options}
        add_option_flags(
            parser.add_argument_group(f"{write_spec.name} output"),
            [o for o in write_spec.write_options if o.name not in read_names],
            "w_",
        )
        args = parser.parse_args(argv)

        def job() -> int:
            read_opts = parse_pairs(args.read_option, "-r") | collect_flags(args, "r_")
            write_opts = writing_options(args) | collect_flags(args, "w_")
            done = Job(
                args.input, args.output, from_format, to_format, read_opts, write_opts, args.force
            ).run()
            say_done(args.output, done, args.quiet)
            return 0

        return run(job, args.debug, prog, quiet=args.quiet)

    return main
