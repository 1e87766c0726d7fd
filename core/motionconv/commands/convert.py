"""``motionconv convert IN OUT``, or many inputs into a folder (a batch)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from .. import batch
from ..errors import OptionError
from ..io import progress
from .common import (
    PROG,
    add_reading_flags,
    add_writing_flags,
    parse_pairs,
    refuse_folder,
    say_done,
    writing_options,
)


def add_command(sub: Any, common: argparse.ArgumentParser) -> None:
    conv = sub.add_parser(
        "convert", help="convert IN to OUT, or many inputs to a folder", parents=[common]
    )
    conv.add_argument(
        "paths",
        nargs="+",
        metavar="PATH",
        help="IN OUT, or IN... (files, globs, folders) with --out-dir",
    )
    add_reading_flags(conv)
    add_writing_flags(conv)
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
    conv.set_defaults(func=run_convert)


def is_batch(args: argparse.Namespace) -> bool:
    return bool(args.out_dir or args.dask_scheduler)


def run_convert(args: argparse.Namespace) -> int:
    if is_batch(args):
        return run_batch(args)
    src, dst = args.paths
    refuse_folder(dst, f", or convert into a folder with --out-dir {dst} --to FORMAT")
    job = batch.Job(
        src,
        dst,
        args.from_format,
        args.to_format,
        parse_pairs(args.read_option, "-r"),
        writing_options(args),
        args.force,
    )
    say_done(dst, job.run(), args.quiet)
    return 0


def run_batch(args: argparse.Namespace) -> int:
    """convert IN... --to FMT --out-dir DIR [-j N | --dask-scheduler ADDRESS]."""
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
        read_options=parse_pairs(args.read_option, "-r"),
        write_options=writing_options(args),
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
                progress.echo(result.message)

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
