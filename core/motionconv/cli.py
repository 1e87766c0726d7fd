"""The ``motionconv`` command line, and the helper behind each plugin's console script.

Exit codes: 0 success, 1 a one-line error naming the file, 2 usage. Warnings go to
stderr; ``--debug`` shows tracebacks.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import traceback
import warnings
from collections.abc import Callable, Sequence
from typing import Any

from .errors import MotionConvError, MotionConvWarning, OptionError, ReadError, WriteError

PROG = "motionconv"


def _parse_pairs(pairs: Sequence[str] | None, flag: str) -> dict[str, str]:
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
    ``quiet``: nothing on success, warnings included (errors are still printed)."""
    from .errors import command_line

    with warnings.catch_warnings():
        warnings.simplefilter("ignore" if quiet else "always", MotionConvWarning)
        warnings.showwarning = _warning_printer(prog)
        token = command_line(True)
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
            from .errors import _COMMAND_LINE

            _COMMAND_LINE.reset(token)


def _success_line(dst: Any, motion: Any) -> str:
    joints = motion.meta.get("joint_set")
    which = f" ({joints} joint set)" if joints else ""
    return (
        f"{dst}: {motion.skeleton.joint_count} joints{which}, {motion.frame_count} "
        f"frames at {motion.fps:g} fps"
    )


def _cmd_convert(args: argparse.Namespace) -> int:

    from .api import convert

    if args.out_dir or args.dask_scheduler:
        return _cmd_batch(args)
    src, dst = args.paths
    _refuse_folder(dst, f", or convert into a folder with --out-dir {dst} --to FORMAT")
    motion = convert(
        src,
        dst,
        from_format=args.from_format,
        to_format=args.to_format,
        read_options=_parse_pairs(args.read_option, "-r"),
        write_options=_parse_pairs(args.write_option, "-w"),
        force=args.force,
    )
    if not args.quiet:
        _say_report(motion)
        print(_success_line(dst, motion), file=sys.stderr)
    return 0


def _say_report(motion: Any) -> None:
    """The retarget report line, when the motion was retargeted."""
    report = motion.meta.get("retarget:report")
    if report:
        print(report, file=sys.stderr)


def _refuse_folder(dst: str, hint: str = "") -> None:
    """An OUT that is a folder is a usage mistake, named as one (not a missing writer)."""
    from pathlib import Path

    if Path(dst).is_dir() or dst.endswith(("/", os.sep)):
        raise OptionError(f"{dst} is a folder: name an output file{hint}")


def _cmd_retarget(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .api import load_rig_options, read, split_rig_options, write
    from .fileio import check_output
    from .plugins import registry
    from .retarget import retarget

    src, rig, dst = Path(args.source), Path(args.rig), Path(args.output)
    write_options = _parse_pairs(args.write_option, "-w")
    # Everything that can fail on the command line fails before the source is read.
    _refuse_folder(args.output)
    spec = registry().for_writing(dst, args.to_format)
    given, own = split_rig_options(write_options)
    if given:
        raise OptionError("retarget takes its rig as TARGET_RIG and its mapping as --map, not -w")
    spec.check_options(own, "write")
    for path, name in ((src, "SOURCE"), (rig, "TARGET_RIG"), (args.map, "--map")):
        if path is not None and not Path(path).is_file():
            why = "is a folder, not a file" if Path(path).is_dir() else "no such file"
            raise ReadError(Path(path), f"{why} (given as {name})")
    rig_options, _ = split_rig_options({"rig": str(rig), "rig_map": args.map})
    check_output(dst, force=args.force, inputs=(src, rig))
    loaded = load_rig_options(rig_options, _parse_pairs(args.rig_option, "-R"))
    motion = read(src, args.from_format, **_parse_pairs(args.read_option, "-r"))
    result = retarget(motion, loaded["rig"], loaded.get("rig_map"))
    write(result, dst, spec.name, force=args.force, inputs=(src, rig), **own)
    if not args.quiet:
        _say_report(result)
        print(_success_line(dst, result), file=sys.stderr)
    return 0


def _cmd_batch(args: argparse.Namespace) -> int:
    """convert IN... --to FMT --out-dir DIR [-j N | --dask-scheduler ADDRESS]."""
    from pathlib import Path

    from . import batch, progress

    if not args.out_dir or not args.to_format:
        raise OptionError(
            "several inputs need --out-dir DIR and --to FORMAT (one input: convert IN OUT)"
        )
    jobs = batch.plan(
        args.paths,
        Path(args.out_dir),
        args.to_format,
        from_format=args.from_format,
        extension=args.ext,
        read_options=_parse_pairs(args.read_option, "-r"),
        write_options=_parse_pairs(args.write_option, "-w"),
        force=args.force,
    )
    kept = [j for j in jobs if args.skip_existing and not args.force and Path(j.dst).exists()]
    jobs = [j for j in jobs if j not in kept]
    with progress.bar(len(jobs), "converting", unit="file") as advance:

        def done(result: batch.Result) -> None:
            advance(1)
            for message in [] if args.quiet else result.warnings:  # above the bar
                progress.echo(f"{PROG}: warning: {message}")
            if not result.ok:
                progress.echo(f"{PROG}: error: {result.message}")
            elif not args.quiet:
                progress.echo(f"{result.dst}: {result.message}")

        def say(text: str) -> None:
            if not args.quiet:
                progress.echo(f"{PROG}: {text}")

        if not jobs:
            results = []
        elif args.dask_scheduler:
            results = batch.run_dask(
                jobs, args.dask_scheduler, done, timeout=args.dask_timeout, say=say
            )
        else:
            results = batch.run_local(jobs, args.jobs or batch.default_workers(), done)
    failed = [r for r in results if not r.ok]
    if failed or not args.quiet:
        print(
            f"{PROG}: converted {len(results) - len(failed)} of {len(results)} file(s)"
            + (f"; kept {len(kept)} that already existed (--skip-existing)" if kept else "")
            + (f"; {len(failed)} failed: {', '.join(r.src for r in failed)}" if failed else ""),
            file=sys.stderr,
        )
    return 1 if failed else 0


def describe(motion: Any, fmt: str) -> dict[str, Any]:
    """What ``info`` shows, as plain data."""
    from . import humanoid, ops

    sk = motion.skeleton
    match = humanoid.match_roles(sk, motion.meta.get(humanoid.HUMANOID_KEY))
    # Per-joint entries (dicts keyed by joint names, such as a format's channel layouts)
    # are data for writers, not a summary.
    names = set(sk.names)
    meta = {
        k: v
        for k, v in motion.meta.items()
        if k not in ("source_path", humanoid.HUMANOID_KEY) and not ops.is_per_joint(v, names)
    }
    return {
        "format": fmt,
        "height_m": round(ops.standing_height(sk), 4),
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


def _tree_lines(motion: Any) -> list[str]:
    sk = motion.skeleton
    depth = sk.depth()
    # Indentation stops growing at 32 levels (a deeper joint shows its depth), so a skeleton
    # nested thousands deep prints in linear, not quadratic, space.
    return [
        "  " + "  " * min(int(d), 32) + (f"[depth {int(d)}] " if d > 32 else "") + name
        for name, d in zip(sk.names, depth)
    ]


def _cmd_info(args: argparse.Namespace) -> int:
    from .api import read

    read_options = _parse_pairs(args.read_option, "-r")
    if len(args.files) > 1:
        return _info_many(args, read_options)
    motion = read(args.files[0], args.from_format, **read_options)
    data = describe(motion, motion.meta.get("source_format", "?"))
    if args.json:
        print(json.dumps(data, indent=2, default=str))
        return 0
    print(f"file:      {args.files[0]}")
    for key in ("format", "joints", "frames", "fps", "duration_s", "height_m", "units", "tips"):
        value = data[key]
        print(
            f"{key + ':':<10} {value:g}" if isinstance(value, float) else f"{key + ':':<10} {value}"
        )
    for key, value in data["meta"].items():
        if key not in ("source_format", "units"):
            print(f"{key + ':':<10} {value}")
    from .humanoid import ROLES

    found = data["humanoid"]
    print(f"humanoid:  {len(found['roles'])} of {len(ROLES)} roles ({found['names']} names)")
    print("tree:")
    print("\n".join(_tree_lines(motion)))
    return 0


def _info_many(args: argparse.Namespace, read_options: dict[str, str]) -> int:
    """One summary line per file (and each joint tree with --tree); failures named."""
    from .api import read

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
                print("\n".join(_tree_lines(motion)))
    if args.json:
        print(json.dumps(rows, indent=2, default=str))
    if failed:
        print(
            f"{PROG}: {len(failed)} of {len(args.files)} file(s) could not be read: "
            f"{', '.join(failed)}",
            file=sys.stderr,
        )
    return 1 if failed else 0


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = text.lower().split("x")
        return int(w), int(h)
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must be WIDTHxHEIGHT, got {text!r}") from None


def _cmd_preview(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .api import read
    from .fileio import atomic_path, check_output
    from .preview import preview

    src, out = Path(args.input), Path(args.output)
    if out.suffix.lower() not in (".png", ".gif", ".mp4"):  # before reading the input
        raise WriteError(out, "a preview must end in .png, .gif or .mp4")
    if args.beside and out.suffix.lower() != ".png":
        raise WriteError(out, "--beside draws on a .png contact sheet only")
    check_output(out, force=args.force, inputs=(src,))
    motion = read(src, args.from_format, **_parse_pairs(args.read_option, "-r"))
    beside = None
    if args.beside:
        beside = (read(args.beside), Path(args.beside).name)
    with atomic_path(out) as tmp:
        preview(
            motion,
            tmp,
            src.name,
            fps=args.fps,
            size=args.size,
            count=args.frames,
            beside=beside,
        )
    if not args.quiet:
        print(f"{out}: preview of {motion.frame_count} frames", file=sys.stderr)
    return 0


def _option_rows(options: Sequence[Any]) -> list[dict[str, Any]]:
    return [
        {
            "name": o.name,
            "type": o.type.__name__,
            "default": o.default,
            "choices": list(o.choices) if o.choices else None,
            "help": o.help,
        }
        for o in options
    ]


def _cmd_formats(args: argparse.Namespace) -> int:
    from .api import formats

    rows = [
        {
            "name": f.name,
            "extensions": list(f.extensions),
            "read": f.can_read,
            "write": f.can_write,
            "description": f.description,
            "plugin": f.plugin,
            "read_options": _option_rows(f.read_options),
            "write_options": _option_rows(f.write_options),
            "cannot_hold": list(f.cannot_hold),
        }
        for f in formats()
    ]
    from .api import RIG_OPTIONS

    every_writer = _option_rows(RIG_OPTIONS)
    if args.json:  # there, every writer lists the options all writers take
        for row in rows:
            row["write_options"] += every_writer if row["write"] else []
        print(json.dumps(rows, indent=2, default=str))
        return 0
    for row in rows:
        mode = ("r" if row["read"] else "-") + ("w" if row["write"] else "-")
        print(f"{row['name']:<8} {mode}  {' '.join(row['extensions']):<28} {row['description']}")
        for label, key in (("-r", "read_options"), ("-w", "write_options")):
            for opt in row[key]:
                choices = f" ({'|'.join(map(str, opt['choices']))})" if opt["choices"] else ""
                print(f"           {label} {opt['name']}={opt['default']}{choices}: {opt['help']}")
    print("every writer")
    for opt in every_writer:
        print(f"           -w {opt['name']}=FILE: {opt['help']}")
    return 0


def _cmd_plugins(args: argparse.Namespace) -> int:
    from .plugins import host

    failed = 0
    for info in host().plugins:
        if info.error:
            failed += 1
            print(f"{info.name:<10} {info.source:<12} FAILED: {info.error}")
        else:
            print(f"{info.name:<10} {info.source:<12} {info.module}: {', '.join(info.formats)}")
    if failed:
        print(f"{failed} plugin(s) failed to load and were skipped", file=sys.stderr)
    return 0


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
    from . import __version__

    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    # Each subcommand takes --debug and -q too (before or after it: both work); SUPPRESS
    # keeps a subcommand from resetting what was given before it.
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks"
    )
    sub.motionconv_common = common  # a parent parser for plugin commands: --debug and -q
    common.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        default=argparse.SUPPRESS,
        help="nothing on success (errors still go to stderr), no progress bar",
    )

    conv = sub.add_parser(
        "convert", help="convert IN to OUT, or many inputs to a folder", parents=[common]
    )
    conv.add_argument(
        "paths",
        nargs="+",
        metavar="PATH",
        help="IN OUT, or IN... (files, globs, folders) with --out-dir",
    )
    conv.add_argument(
        "--to",
        dest="to_format",
        metavar="F",
        help="output format name or extension (see `motionconv formats`; default: OUT's extension)",
    )
    add_reading_flags(conv)
    conv.add_argument(
        "-w",
        dest="write_option",
        action="append",
        metavar="KEY=VALUE",
        help="writer option (repeatable)",
    )
    conv.add_argument("--force", action="store_true", help="replace existing outputs")
    conv.add_argument(
        "--skip-existing",
        action="store_true",
        help="batch: keep outputs that already exist and count them as done (a rerun exits 0)",
    )
    conv.add_argument(
        "--out-dir", metavar="DIR", help="batch: write every output here (created if missing)"
    )
    conv.add_argument(
        "--ext",
        metavar="EXT",
        help="batch: output extension (default: the one --to names, else the format's first)",
    )
    conv.add_argument(
        "-j",
        "--jobs",
        type=int,
        metavar="N",
        help="batch: parallel processes (default: one per core)",
    )
    conv.add_argument(
        "--dask-scheduler",
        metavar="ADDRESS",
        help="batch: run on this Dask distributed scheduler (needs the dask extra)",
    )
    conv.add_argument(
        "--dask-timeout",
        type=float,
        default=5.0,
        metavar="SECONDS",
        help="batch: how long to try to reach the scheduler (default: 5)",
    )
    conv.set_defaults(func=_cmd_convert)

    info = sub.add_parser("info", help="describe motion files", parents=[common])
    info.add_argument("files", nargs="+", metavar="FILE")
    add_reading_flags(info)
    info.add_argument("--json", action="store_true", help="machine-readable JSON")
    info.add_argument("--tree", action="store_true", help="with several files: their trees too")
    info.set_defaults(func=_cmd_info)

    fmts = sub.add_parser("formats", help="list formats and their options", parents=[common])
    fmts.add_argument("--json", action="store_true", help="machine-readable JSON")
    fmts.set_defaults(func=_cmd_formats)

    plg = sub.add_parser(
        "plugins", help="list plugins, including those that failed to load", parents=[common]
    )
    plg.set_defaults(func=_cmd_plugins)
    # Every further command (preview, and any plugin's) comes through the published hook,
    # whatever the position of --debug and -q.
    _add_plugin_commands(sub)
    return parser


def add_preview_command(sub: Any) -> None:
    """The ``preview`` subcommand; the core adds it through the plugin hook it publishes
    (``motionconv_add_commands``), as any plugin adds its commands."""
    prev = sub.add_parser(
        "preview",
        help="a PNG contact sheet or a GIF / MP4 animation",
        parents=[sub.motionconv_common],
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
    prev.set_defaults(func=_cmd_preview)


def add_retarget_command(sub: Any) -> None:
    """The ``retarget`` subcommand (added through the plugin hook, as ``preview`` is)."""
    cmd = sub.add_parser(
        "retarget",
        help="put a motion on another skeleton (a Mixamo, VRM, Unreal or your own rig)",
        description=(
            "Read SOURCE, put its motion on the skeleton of TARGET_RIG (any BVH, glTF or "
            "USD file holding one: only its joints, names and rest pose are used) and "
            "write OUTPUT in the format its extension names. One line reports which "
            "humanoid roles were mapped."
        ),
        parents=[sub.motionconv_common],
    )
    cmd.add_argument("source", metavar="SOURCE", help="the motion (any format motionconv reads)")
    cmd.add_argument("rig", metavar="TARGET_RIG", help="the file holding the target skeleton")
    cmd.add_argument("output", metavar="OUTPUT", help="the retargeted motion")
    cmd.add_argument(
        "--map",
        metavar="FILE",
        help="mapping file for rigs the name table does not know: ROLE_OR_JOINT = TARGET_JOINT",
    )
    add_reading_flags(cmd)
    cmd.add_argument(
        "-R",
        dest="rig_option",
        action="append",
        metavar="KEY=VALUE",
        help="reader option for TARGET_RIG (repeatable; -R units=cm, -R skin=1)",
    )
    cmd.add_argument(
        "--to",
        dest="to_format",
        metavar="F",
        help="output format name or extension (default: OUTPUT's extension)",
    )
    cmd.add_argument(
        "-w", dest="write_option", action="append", metavar="KEY=VALUE", help="writer option"
    )
    cmd.add_argument("--force", action="store_true", help="replace an existing OUTPUT")
    cmd.set_defaults(func=_cmd_retarget)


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


def subcommand(parser: argparse.ArgumentParser, name: str) -> argparse.ArgumentParser:
    """The parser of one subcommand (for its own usage in errors)."""
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices[name]


def _add_plugin_commands(sub: Any) -> None:
    from .plugins import host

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
    if (
        args.command == "convert"
        and not (args.out_dir or args.dask_scheduler)
        and len(args.paths) != 2
    ):
        subcommand(parser, "convert").error(
            "convert takes IN OUT, or several inputs with --out-dir DIR --to FORMAT"
        )
    from . import progress

    progress.enable(not getattr(args, "quiet", False))
    try:
        return run(lambda: args.func(args), args.debug, quiet=getattr(args, "quiet", False))
    finally:
        progress.enable(False)


# -- console scripts of plugins ------------------------------------------------------


def add_option_flags(parser: Any, options: Sequence[Any], dest_prefix: str) -> None:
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
        from .api import convert
        from .plugins import registry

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
        reg = registry()
        try:
            write_spec = reg.get(to_format)
            read_spec = reg.get(from_format) if from_format else None
        except MotionConvError as exc:  # the plugin behind this script failed to load
            print(f"{prog}: error: {exc} (see `motionconv plugins`)", file=sys.stderr)
            return 1
        if read_spec is not None:
            add_option_flags(
                parser.add_argument_group(f"{read_spec.name} input"),
                read_spec.read_options,
                "r_",
            )
        read_names = {o.name for o in read_spec.read_options} if read_spec else set()
        add_option_flags(
            parser.add_argument_group(f"{write_spec.name} output"),
            [o for o in write_spec.write_options if o.name not in read_names],
            "w_",
        )
        args = parser.parse_args(argv)

        def job() -> int:
            read_opts = _parse_pairs(args.read_option, "-r")
            read_opts.update(collect_flags(args, "r_"))
            write_opts = _parse_pairs(args.write_option, "-w")
            write_opts.update(collect_flags(args, "w_"))
            motion = convert(
                args.input,
                args.output,
                from_format=from_format,
                to_format=to_format,
                read_options=read_opts,
                write_options=write_opts,
                force=args.force,
            )
            if not args.quiet:
                print(_success_line(args.output, motion), file=sys.stderr)
            return 0

        from . import progress

        progress.enable(not args.quiet)
        try:
            return run(job, args.debug, prog, quiet=args.quiet)
        finally:
            progress.enable(False)

    return main


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
