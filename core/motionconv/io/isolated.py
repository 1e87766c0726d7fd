"""A read in an isolated child process, for readers built on native libraries that can
crash on a damaged file (a segmentation fault no exception catches) or hang on one.

The child is forked, or a fresh interpreter when this process has threads (fork is unsafe
then); it runs the reader and sends back the motion, or the error, and the warnings. A
child that dies or runs out of time becomes one ReadError naming the file: never a crash
of the caller. ``memory_cap`` keeps a reader that allocates per sizes a damaged file
claims from taking the machine's memory.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import pickle
import signal
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ..errors import MotionConvWarning, ReadError
from ..model import Motion

CHILD_SECONDS = 15.0  # a read this long is a hang: refused


def read_isolated(
    reader: str,
    path: Path,
    options: dict[str, Any],
    *,
    crashed: str = "the reader crashes or hangs reading this file",
    seconds: float = CHILD_SECONDS,
) -> Motion:
    """``reader(path, **options)`` in a child process; ``reader`` is ``"module:function"``
    (a fresh interpreter imports it by name). ``crashed`` says what a dead child means."""
    fd, name = tempfile.mkstemp(prefix="motionconv-read-", suffix=".pickle")
    os.close(fd)
    result = Path(name)
    try:
        threads = len(os.listdir("/proc/self/task")) if os.path.isdir("/proc/self/task") else 2
        run = _run_in_subprocess if threads > 1 or not hasattr(os, "fork") else _run_in_fork
        ran = run(reader, path, options, result, seconds)
        payload = result.read_bytes() if ran else b""
    finally:
        result.unlink(missing_ok=True)
    if not payload:
        raise ReadError(path, crashed)
    kind, value, said = pickle.loads(payload)
    for message in said:
        warnings.warn(message, stacklevel=2)
    if kind == "read error":
        where, detail, line, frame, field = value
        raise ReadError(where, detail, line=line, frame=frame, field=field)
    if kind == "error":
        raise ReadError(path, value)
    # Built again here, so the model checks (and freezes) what crossed the process border.
    return value.replace(skeleton=value.skeleton.replace())


def _resolve(reader: str):
    module, _, attr = reader.partition(":")
    return getattr(importlib.import_module(module), attr)


def child_read(reader: str, path: Path, options: dict[str, Any], result: Path) -> None:
    """In the child: read, and write (kind, motion or error, warnings) to ``result``."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MotionConvWarning)
        try:
            out: tuple = ("motion", _resolve(reader)(path, **options))
        except ReadError as exc:
            out = ("read error", (exc.path, exc.detail, exc.line, exc.frame, exc.field))
        except Exception as exc:  # the model refusing what was read, and the like
            out = ("error", f"{type(exc).__name__}: {str(exc)[:200]}")
    said = [w.message for w in caught if isinstance(w.message, MotionConvWarning)]
    result.write_bytes(pickle.dumps(out + (said,)))


def _run_in_fork(
    reader: str, path: Path, options: dict[str, Any], result: Path, seconds: float
) -> bool:
    """``child_read`` in a forked child; whether it finished in time."""
    pid = os.fork()
    if pid == 0:
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 1)
            child_read(reader, path, options, result)
        except BaseException:
            os._exit(1)
        os._exit(0)
    deadline = time.monotonic() + seconds
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0
        if time.monotonic() > deadline:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            return False
        time.sleep(0.005)


_CHILD_CODE = (
    "import pickle, sys\nfrom pathlib import Path\n"
    "from motionconv.io.isolated import child_read\n"
    "child_read(sys.argv[1], Path(sys.argv[2]), pickle.loads(bytes.fromhex(sys.argv[3])), "
    "Path(sys.argv[4]))\n"
)


def _run_in_subprocess(
    reader: str, path: Path, options: dict[str, Any], result: Path, seconds: float
) -> bool:
    """The same in a fresh interpreter (for a process that has threads)."""
    argv = [reader, str(path), pickle.dumps(options).hex(), str(result)]
    try:
        run = subprocess.run(
            [sys.executable, "-c", _CHILD_CODE, *argv], capture_output=True, timeout=seconds
        )
    except subprocess.TimeoutExpired:
        return False
    return run.returncode == 0


@contextlib.contextmanager
def memory_cap(extra: int) -> Iterator[None]:
    """Cap this process's address space at its present size plus ``extra`` bytes: a
    damaged file can make a native library allocate per sizes it claims (15 GB for an
    8 kB file), and with the cap that is an allocation failure it reports, not a machine
    out of memory. Only on systems with RLIMIT_AS and /proc; never loosens a limit."""
    try:
        import resource  # POSIX only

        with open("/proc/self/status") as fh:
            size = next(int(ln.split()[1]) * 1024 for ln in fh if ln.startswith("VmSize:"))
        soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    except (ImportError, OSError, StopIteration, ValueError):
        yield
        return
    cap = size + extra
    if soft != resource.RLIM_INFINITY and soft < cap:
        yield
        return
    if hard != resource.RLIM_INFINITY:
        cap = min(cap, hard)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
