"""Conversion requests and batches: a ``Job`` is one conversion (the command line's convert
and retarget, every console script and every file of a batch run one), and many inputs
(files, globs, folders) go to one output folder in parallel processes or on a Dask
distributed cluster. One failing file never stops the others."""

from __future__ import annotations

import glob
import os
import warnings
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import as_completed as futures_done
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .api import convert
from .errors import MotionConvError
from .io.install import pip_install
from .io.plugins import registry
from .model import Motion


@dataclass
class Job:
    """One conversion: an input, the output it becomes, and the options of both (plain
    data, so it pickles to workers). ``write_options`` may hold ``rig`` and ``rig_map``;
    ``rig_read_options`` are the rig's reader options."""

    src: str
    dst: str
    from_format: str | None = None
    to_format: str | None = None
    read_options: dict[str, Any] = field(default_factory=dict)
    write_options: dict[str, Any] = field(default_factory=dict)
    force: bool = False
    rig_read_options: dict[str, Any] = field(default_factory=dict)

    def run(self) -> Motion:
        """Convert; returns the motion written. Errors are raised."""
        return convert(
            self.src,
            self.dst,
            from_format=self.from_format,
            to_format=self.to_format,
            read_options=self.read_options,
            write_options=self.write_options,
            force=self.force,
            rig_read_options=self.rig_read_options,
        )


def success_line(dst: os.PathLike | str, motion: Motion) -> str:
    """What a finished conversion says: the output, its joints, frames and rate."""
    joints = motion.meta.get("joint_set")
    which = f" ({joints} joint set)" if joints else ""
    return (
        f"{dst}: {motion.skeleton.joint_count} joints{which}, {motion.frame_count} "
        f"frames at {motion.fps:g} fps"
    )


@dataclass
class Result:
    src: str
    dst: str
    ok: bool
    message: str = ""
    warnings: list[str] = field(default_factory=list)


def _readable_extensions() -> tuple[str, ...]:
    return tuple(e for f in registry().all() if f.can_read for e in f.extensions)


def expand_inputs(items: Iterable[str]) -> list[tuple[Path, Path]]:
    """(input file, folder of its output relative to the output folder) for every file a
    name, glob or folder stands for; folders contribute the files readers know, recursively,
    keeping their sub-folders."""
    out: list[tuple[Path, Path]] = []
    known = _readable_extensions()
    for item in items:
        path = Path(item)
        if path.is_dir():
            for f in sorted(path.rglob("*")):
                if f.is_file() and f.name.lower().endswith(known):
                    out.append((f, f.parent.relative_to(path)))
        elif any(ch in item for ch in "*?[") and not path.exists():
            matches = sorted(glob.glob(item, recursive=True))
            if not matches:
                raise MotionConvError(f"{item}: no file matches this pattern")
            out.extend((Path(m), Path()) for m in matches if Path(m).is_file())
        else:
            out.append((path, Path()))
    return out


def plan(
    items: Iterable[str],
    out_dir: Path,
    to_format: str,
    *,
    from_format: str | None,
    extension: str | None,
    read_options: dict,
    write_options: dict,
    force: bool,
) -> list[Job]:
    """One job per input; each output is named after its input, with the format's extension."""
    spec, named_ext = registry().target(to_format)
    ext = extension or named_ext or spec.extensions[0]
    if not ext.startswith("."):
        ext = "." + ext
    if out_dir.exists() and not out_dir.is_dir():
        raise MotionConvError(f"{out_dir}: the output folder is a file")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)  # like mkdir -p
    except OSError as exc:
        raise MotionConvError(
            f"{out_dir}: cannot create the output folder: {exc.strerror or exc}"
        ) from None
    jobs, seen = [], {}
    for src, rel in expand_inputs(items):
        name = src.name
        for e in sorted(_readable_extensions(), key=len, reverse=True):
            if name.lower().endswith(e):
                name = name[: -len(e)]
                break
        else:
            name = src.stem
        dst = out_dir / rel / (name + ext)
        if str(dst) in seen:
            raise MotionConvError(f"{src} and {seen[str(dst)]} would both become {dst}")
        seen[str(dst)] = src
        jobs.append(
            Job(str(src), str(dst), from_format, spec.name, read_options, write_options, force)
        )
    if not jobs:
        raise MotionConvError("no input files")
    return jobs


def convert_job(job: Job) -> Result:
    """Run one job; any error becomes a failed Result (never an exception)."""
    caught: list[warnings.WarningMessage] = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            Path(job.dst).parent.mkdir(parents=True, exist_ok=True)
            motion = job.run()
        return Result(
            job.src, job.dst, True, success_line(job.dst, motion), [str(w.message) for w in caught]
        )
    except MotionConvError as exc:
        return Result(job.src, job.dst, False, str(exc), [str(w.message) for w in caught])
    except Exception as exc:  # a bug in one file's conversion must not stop the batch
        return Result(
            job.src,
            job.dst,
            False,
            f"internal error: {type(exc).__name__}: {exc}",
            [str(w.message) for w in caught],
        )


def run_local(jobs: list[Job], workers: int, on_done: Callable[[Result], None]) -> list[Result]:
    """Jobs in ``workers`` processes (1: in this process), results in input order."""
    if workers <= 1 or len(jobs) == 1:
        results = []
        for job in jobs:
            results.append(convert_job(job))
            on_done(results[-1])
        return results
    results: dict[int, Result] = {}
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs))) as pool:
        futures = {pool.submit(convert_job, job): i for i, job in enumerate(jobs)}
        for future in futures_done(futures):
            i = futures[future]
            try:
                results[i] = future.result()
            except Exception as exc:  # a worker that died (memory, signal)
                results[i] = Result(
                    jobs[i].src, jobs[i].dst, False, f"worker failed: {type(exc).__name__}: {exc}"
                )
            on_done(results[i])
    return [results[i] for i in range(len(jobs))]


def run_dask(
    jobs: list[Job],
    address: str,
    on_done: Callable[[Result], None],
    timeout: float = 5.0,
    say: Callable[[str], None] = lambda text: None,
) -> list[Result]:
    """The same jobs on a Dask distributed cluster: one task reads one input and writes
    one output (the workers must see the same files, e.g. a shared file system). An
    unreachable scheduler fails after ``timeout`` seconds."""
    try:
        from distributed import Client, as_completed  # lazy: optional (the dask extra)
    except ImportError:
        raise MotionConvError(f"--dask-scheduler needs Dask: {pip_install('dask')}") from None
    say(f"connecting to the Dask scheduler at {address} (up to {timeout:g} s)")
    try:
        client = Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise MotionConvError(
            f"cannot reach the Dask scheduler at {address} within "
            f"{timeout:g} s ({type(exc).__name__}); is it running? "
            f"--dask-timeout gives it longer"
        ) from None
    try:
        futures = client.map(convert_job, jobs, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: dict[int, Result] = {}
        for future in as_completed(futures):
            i = index[future.key]
            try:
                results[i] = future.result()
            except Exception as exc:
                results[i] = Result(
                    jobs[i].src, jobs[i].dst, False, f"task failed: {type(exc).__name__}: {exc}"
                )
            on_done(results[i])
        return [results[i] for i in range(len(jobs))]
    finally:
        client.close()


def default_workers() -> int:
    return max(1, (os.cpu_count() or 1))
