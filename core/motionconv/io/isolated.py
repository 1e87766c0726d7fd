"""A read in an isolated child process: the one boundary for reading what may crash,
hang, blow up or try to run code (a damaged crate for usd-core's native reader, a pickle
from the internet).

The child is forked (a fresh interpreter when this process runs other Python threads,
where a fork is unsafe). It caps its own address space (``memory``), reads, and sends
back the motion as plain fields, or the error, and the warnings; the caller's process
keeps its own limits. A child that dies by a signal, runs out of memory or out of time
becomes one ReadError naming the file: never a crash of the caller. What comes back is
read by the allow-list unpickler (``pickles``), so even a child that had been made to
run code could send back nothing but arrays, strings and numbers.
"""

from __future__ import annotations

import contextlib
import dataclasses
import faulthandler
import gc
import importlib
import os
import pickle
import select
import signal
import subprocess
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MotionConvWarning, ReadError
from ..model import Motion, Skeleton
from .pickles import Budget, load_pickle

try:
    import resource  # POSIX only: the child's memory cap
except ImportError:  # pragma: no cover (Windows)
    resource = None  # type: ignore[assignment]

CHILD_SECONDS = 15.0  # a read this long is a hang: refused


def read_isolated(
    reader: str,
    path: Path,
    options: dict[str, Any],
    *,
    crashed: str = "the reader crashes or hangs reading this file",
    seconds: float = CHILD_SECONDS,
    memory: int | None = None,
) -> Motion:
    """``reader(path, **options)`` in a child process; ``reader`` is ``"module:function"``
    (a fresh interpreter imports it by name). ``crashed`` says what a dead child means;
    ``seconds`` bounds the whole read and ``memory`` (bytes beyond the child's size at
    its start) its address space."""
    if threading.active_count() > 1 or not hasattr(os, "fork"):
        payload, ended = _run_in_subprocess(reader, path, options, seconds, memory)
    else:
        payload, ended = _run_in_fork(_resolve(reader), path, options, seconds, memory)
    if ended:
        raise ReadError(path, f"{crashed} ({ended})")
    return _answer(payload, path, crashed)


def _answer(payload: bytes, path: Path, crashed: str) -> Motion:
    """The child's answer (a pickle of plain fields) read by the allow-list unpickler."""
    if not payload:
        raise ReadError(path, f"{crashed} (it ended without an answer)")
    budget = Budget(objects=1 << 30, expanded=1 << 30, characters=1 << 34)
    kind, value, said = load_pickle(payload, path, budget=budget, what="the reader's answer")
    for message in said:
        warnings.warn(MotionConvWarning(message), stacklevel=3)
    if kind == "read error":
        where, detail, line, frame, field = value
        raise ReadError(where, detail, line=line, frame=frame, field=field)
    if kind == "error":
        raise ReadError(path, value)
    skeleton = Skeleton(**value["skeleton"])  # built again: the model checks what crossed
    return Motion(skeleton=skeleton, **value["motion"])


def _resolve(reader: str) -> Callable[..., Motion]:
    module, _, attr = reader.partition(":")
    return getattr(importlib.import_module(module), attr)


def _plain(motion: Motion) -> dict[str, Any]:
    """A motion as dicts of its fields: what the allow-list unpickler reads back."""
    skeleton = motion.skeleton
    return {
        "skeleton": {f.name: getattr(skeleton, f.name) for f in dataclasses.fields(skeleton)},
        "motion": {
            f.name: getattr(motion, f.name)
            for f in dataclasses.fields(motion)
            if f.name != "skeleton"
        },
    }


def child_answer(read: Callable[..., Motion], path: Path, options: dict[str, Any]) -> bytes:
    """In the child: read, and the answer (kind, motion fields or error, warnings)."""
    with warnings.catch_warnings(record=True) as caught, np.errstate(all="ignore"):
        warnings.simplefilter("always", MotionConvWarning)
        try:
            out: tuple = ("motion", _plain(read(path, **options)))
        except ReadError as exc:
            out = ("read error", (exc.path, exc.detail, exc.line, exc.frame, exc.field))
        except MemoryError:
            out = ("error", "reading it would take more memory than it may (damaged sizes?)")
        except RecursionError:
            out = ("error", "its data is nested too deep to read")
        except Exception as exc:  # the model refusing what was read, and the like
            out = ("error", f"its data is not what the reader expects ({_said(exc)})")
    said = [str(w.message) for w in caught if isinstance(w.message, MotionConvWarning)]
    try:
        return pickle.dumps(out + (said,), protocol=5)
    except Exception as exc:  # noqa: BLE001 (meta a plugin left unpicklable)
        return pickle.dumps(("error", f"the motion cannot be sent back: {exc}", said))


def _said(exc: Exception) -> str:
    """An exception in a few words, on one line."""
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text[:160]}" if text else type(exc).__name__


def cap_memory(extra: int | None) -> None:
    """In a child: cap the address space at its present size plus ``extra`` bytes (only
    ever lowered; where RLIMIT_AS or /proc are missing, nothing)."""
    if extra is None or resource is None:
        return
    with contextlib.suppress(OSError, StopIteration, ValueError):
        with open("/proc/self/status") as fh:
            size = next(int(ln.split()[1]) * 1024 for ln in fh if ln.startswith("VmSize:"))
        soft, hard = resource.getrlimit(resource.RLIMIT_AS)
        cap = size + extra
        if soft != resource.RLIM_INFINITY:
            cap = min(cap, soft)
        if hard != resource.RLIM_INFINITY:
            cap = min(cap, hard)
        resource.setrlimit(resource.RLIMIT_AS, (cap, hard))


def _quiet_child() -> None:
    """A child prints nothing: what it has to say comes back in its answer (nor does
    faulthandler, which writes to a descriptor of its own)."""
    faulthandler.disable()
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)


def _ended(status: int) -> str:
    """Why a child that gave no full answer ended ('' when it exited cleanly)."""
    if os.WIFSIGNALED(status):
        number = os.WTERMSIG(status)
        with contextlib.suppress(ValueError):
            return f"it was ended by {signal.Signals(number).name}"
        return f"it was ended by signal {number}"
    code = os.WEXITSTATUS(status) if os.WIFEXITED(status) else -1
    return "" if code == 0 else f"it exited with status {code}"


_UNREAPED: list[int] = []  # children that answered and were still exiting


def _reap() -> None:
    """Collect the children that answered and have exited since (never waits)."""
    for pid in list(_UNREAPED):
        try:
            done, _ = os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:
            done = pid
        if done:
            _UNREAPED.remove(pid)


def _run_in_fork(
    read: Callable[..., Motion],
    path: Path,
    options: dict[str, Any],
    seconds: float,
    memory: int | None,
) -> tuple[bytes, str]:
    """``child_answer`` in a forked child: (its answer, why it ended badly or ''). The
    answer is framed by its length, so a child that has answered is not waited for while
    it exits (its address space torn down): it is reaped later."""
    _reap()
    readable, writable = os.pipe()
    gc.freeze()  # the child's collections then pass over this process's objects (no copies)
    pid = os.fork()
    if pid == 0:  # the child: never returns
        try:
            gc.disable()  # a short life: what it makes it leaves behind at its exit
            os.close(readable)
            _quiet_child()
            cap_memory(memory)
            answer = child_answer(read, path, options)
            framed = memoryview(len(answer).to_bytes(8, "little") + answer)
            while framed:
                framed = framed[os.write(writable, framed) :]
        except BaseException:
            os._exit(1)
        os._exit(0)
    gc.unfreeze()
    os.close(writable)
    try:
        payload, timed_out = _read_answer(readable, time.monotonic() + seconds)
    finally:
        os.close(readable)
    if timed_out:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        return b"", f"no answer in {seconds:g} s"
    if payload is not None:
        if os.waitpid(pid, os.WNOHANG)[0] == 0:
            _UNREAPED.append(pid)
        return payload, ""
    _, status = os.waitpid(pid, 0)
    return b"", _ended(status) or "it ended without an answer"


def _read_answer(fd: int, deadline: float) -> tuple[bytes | None, bool]:
    """The length-framed answer written to ``fd`` (None if its writer closed it first);
    whether time ran out."""
    buffer = bytearray()
    need = None
    while need is None or len(buffer) < need:
        left = deadline - time.monotonic()
        if left <= 0:
            return None, True
        ready, _, _ = select.select([fd], [], [], left)
        if not ready:
            continue
        chunk = os.read(fd, 1 << 20)
        if not chunk:
            return None, False
        buffer += chunk
        if need is None and len(buffer) >= 8:
            need = 8 + int.from_bytes(buffer[:8], "little")
    return bytes(buffer[8:need]), False


_CHILD_CODE = (
    "import pickle, sys\nfrom pathlib import Path\n"
    "from motionconv.io import isolated\n"
    "reader, path, options, memory = pickle.loads(bytes.fromhex(sys.argv[1]))\n"
    "isolated.cap_memory(memory)\n"
    "answer = isolated.child_answer(isolated._resolve(reader), Path(path), options)\n"
    "sys.stdout.buffer.write(answer)\n"
)


def _run_in_subprocess(
    reader: str, path: Path, options: dict[str, Any], seconds: float, memory: int | None
) -> tuple[bytes, str]:
    """The same in a fresh interpreter (for a process that has other threads)."""
    job = pickle.dumps((reader, str(path), options, memory)).hex()
    try:
        run = subprocess.run(
            [sys.executable, "-c", _CHILD_CODE, job],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            stdin=subprocess.DEVNULL,
            timeout=seconds,
        )
    except subprocess.TimeoutExpired:
        return b"", f"no answer in {seconds:g} s"
    if run.returncode < 0:
        with contextlib.suppress(ValueError):
            return b"", f"it was ended by {signal.Signals(-run.returncode).name}"
        return b"", f"it was ended by signal {-run.returncode}"
    return run.stdout, "" if run.returncode == 0 else f"it exited with status {run.returncode}"


@contextlib.contextmanager
def memory_cap(extra: int) -> Iterator[None]:
    """Cap this process's address space at its present size plus ``extra`` bytes: a
    damaged file can make a native library allocate per sizes it claims (15 GB for an
    8 kB file), and with the cap that is an allocation failure it reports, not a machine
    out of memory. Only on systems with RLIMIT_AS and /proc; never loosens a limit.
    It caps the whole process while it lasts: readers of untrusted files use
    ``read_isolated(..., memory=)`` instead, which caps only the child."""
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
