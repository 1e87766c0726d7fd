"""Atomic output: write to a temporary file in the target folder, then rename."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from ..errors import WriteError, flag


def check_output(path: Path, *, force: bool, inputs: tuple[Path, ...] = ()) -> None:
    """Refuse a missing folder, an existing output without ``force``, or an input."""
    if not path.parent.exists():
        raise WriteError(path, f"the folder {path.parent} does not exist")
    if path.is_dir():
        raise WriteError(path, "is a folder, not a file")
    for source in inputs:
        with contextlib.suppress(OSError):
            if source.exists() and path.exists() and os.path.samefile(source, path):
                raise WriteError(path, "is the input file; refusing to overwrite it")
        if source.resolve() == path.resolve():
            raise WriteError(path, "is the input file; refusing to overwrite it")
    if path.exists() and not force:
        raise WriteError(path, f"already exists ({flag('--force', 'force=True')} replaces it)")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same extension); rename it on success.

    On any failure the temporary file is removed, so no partial output is left.
    """
    fd, tmp_name = tempfile.mkstemp(
        prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent
    )
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; outputs get the usual mode
        os.replace(tmp, path)
    except WriteError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if exc.path == str(tmp):  # name the output the user asked for, not our temporary
            raise WriteError(path, exc.detail) from exc
        raise
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


class Output:
    """What a writer writes to: ``path``, a temporary file beside ``target`` (the output the
    user asked for, which messages and references inside the file name), and any further
    files of a multi-file output through ``sidecar``. The framework renames them all into
    place when the writer returns, and removes them all when it fails."""

    def __init__(self, target: Path, path: Path) -> None:
        self.target = target
        self.path = path
        self._sidecars: dict[Path, Path] = {}

    def sidecar(self, name: str) -> Path:
        """A temporary path for the file ``name`` beside the target (``walk.bin``)."""
        final = self.target.parent / name
        if final not in self._sidecars:
            fd, tmp = tempfile.mkstemp(
                prefix=f".{final.stem}.", suffix=f".tmp{final.suffix}", dir=final.parent
            )
            os.close(fd)
            self._sidecars[final] = Path(tmp)
        return self._sidecars[final]


@contextlib.contextmanager
def atomic_output(target: Path) -> Iterator[Output]:
    """An ``Output`` for ``target``; every file it holds is renamed into place on success
    and removed on failure, so no partial output is left."""
    with atomic_path(target) as tmp:
        out = Output(target, tmp)
        try:
            yield out
            for final, tmp_side in out._sidecars.items():
                os.chmod(tmp_side, 0o666 & ~_umask())
                os.replace(tmp_side, final)
        except BaseException:
            for tmp_side in out._sidecars.values():
                with contextlib.suppress(OSError):
                    tmp_side.unlink()
            raise
