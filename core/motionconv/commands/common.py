"""What every command shares: running one with its errors as one line, ``key=value``
options, the flags of commands that read or write a file, and the reports they print.

Exit codes: 0 success, 1 a one-line error naming the file, 2 usage. Warnings go to
stderr; ``--debug`` shows tracebacks.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import traceback
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ..api import GROUND_MODES
from ..batch import success_line
from ..errors import MotionConvError, MotionConvWarning, OptionError, command_line
from ..io import progress
from ..model import Motion

PROG = "motionconv"


def parse_pairs(pairs: Sequence[str] | None, flag: str) -> dict[str, str]:
    """``-r key=value`` flags as a dict (dashes in keys become underscores)."""
    out: dict[str, str] = {}
    for pair in pairs or ():
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            raise OptionError(f"{flag} expects key=value, got {pair!r}")
        out[key.strip().replace("-", "_")] = value
    return out


def _warning_printer(prog: str) -> Callable[..., None]:
    def show(
        message: Any,
        category: type,
        filename: str,
        lineno: int,
        file: Any = None,
        line: str | None = None,
    ) -> None:
        label = "warning" if issubclass(category, MotionConvWarning) else category.__name__
        print(f"{prog}: {label}: {message}", file=sys.stderr)

    return show


def run(func: Callable[[], int], debug: bool, prog: str = PROG, quiet: bool = False) -> int:
    """Run a command: MotionConvError -> one line and exit 1; no traceback unless debug.
    ``quiet``: nothing on success, warnings included (errors are still printed); progress
    bars show on a terminal unless quiet."""
    progress.enable(not quiet)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore" if quiet else "always", MotionConvWarning)
        warnings.showwarning = _warning_printer(prog)
        with command_line():
            try:
                return func()
            except BrokenPipeError:  # output piped into `head` and closed: not an error
                with contextlib.suppress(OSError):
                    sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the final flush
                return 0
            except MotionConvError as exc:
                if debug:
                    traceback.print_exc()
                print(f"{prog}: error: {exc}", file=sys.stderr)
                return 1
            except KeyboardInterrupt:
                print(f"{prog}: interrupted", file=sys.stderr)
                return 130
            except Exception as exc:  # a bug: still one line, traceback with --debug
                if debug:
                    traceback.print_exc()
                print(
                    f"{prog}: internal error: {type(exc).__name__}: {exc} "
                    f"(run with --debug for the traceback)",
                    file=sys.stderr,
                )
                return 1
            finally:
                progress.enable(False)


def say_done(dst: os.PathLike | str, motion: Motion, quiet: bool) -> None:
    """The retarget report (when the motion was retargeted) and the success line."""
    if quiet:
        return
    for key in ("ground:report", "retarget:report"):
        if motion.meta.get(key):
            print(motion.meta[key], file=sys.stderr)
    print(success_line(dst, motion), file=sys.stderr)


def refuse_folder(dst: str, hint: str = "") -> None:
    """An OUT that is a folder is a usage mistake, named as one (not a missing writer)."""
    if Path(dst).is_dir() or dst.endswith(("/", os.sep)):
        raise OptionError(f"{dst} is a folder: name an output file{hint}")


def add_reading_flags(parser: argparse.ArgumentParser) -> None:
    """``--from`` and ``-r``, as every command that reads a file takes them."""
    parser.add_argument(
        "--from",
        dest="from_format",
        metavar="F",
        help="input format name (default: recognised by content or extension)",
    )
    parser.add_argument(
        "-r",
        dest="read_option",
        action="append",
        metavar="KEY=VALUE",
        help="reader option (repeatable; see `motionconv formats`)",
    )


def add_writing_flags(parser: argparse.ArgumentParser, output: str = "OUT") -> None:
    """``--to``, ``-w`` and ``--force``, as every command that writes a motion takes them."""
    parser.add_argument(
        "--to",
        dest="to_format",
        metavar="F",
        help=f"output format name or extension (see `motionconv formats`; default: {output}'s "
        f"extension)",
    )
    parser.add_argument(
        "-w",
        dest="write_option",
        action="append",
        metavar="KEY=VALUE",
        help="writer option (repeatable)",
    )
    parser.add_argument("--force", action="store_true", help="replace existing outputs")
    add_ground_flag(parser)


def add_ground_flag(parser: Any) -> None:
    """``--ground auto|monocular|on|off``: every command that writes a motion grounds
    monocular captures by default (the same as ``-w ground=...``)."""
    parser.add_argument(
        "--ground",
        choices=GROUND_MODES,
        default="auto",
        help="stand the figure on the floor, planted feet held (docs/arkit.md): auto (the "
        "default) grounds monocular captures such as ARKit's; monocular grounds any take as "
        "a one-camera capture (video mocap apps, pose estimators); on grounds any take, a "
        "studio take on its own floor; off none",
    )


def writing_options(args: argparse.Namespace) -> dict[str, str]:
    """``-w`` pairs, with ``--ground``'s choice unless ``-w ground=`` gave one."""
    options = parse_pairs(args.write_option, "-w")
    options.setdefault("ground", args.ground)
    return options


def common_flags() -> argparse.ArgumentParser:
    """A parent parser giving a command ``--debug`` and ``-q`` (before or after the
    command's name: both work; SUPPRESS keeps a subcommand from resetting what was given
    before it)."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks"
    )
    common.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        default=argparse.SUPPRESS,
        help="nothing on success (errors still go to stderr), no progress bar",
    )
    return common
