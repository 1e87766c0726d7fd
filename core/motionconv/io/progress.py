"""Progress bars for long work, on stderr, only on a terminal and only when enabled.

The CLI enables them (``--quiet`` does not); the library stays silent. tqdm is imported only
when a bar is actually shown, and a bar appears only after the work has run for a second.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Callable, Iterator

_enabled = False
_bars: list = []  # the tqdm bars shown now (innermost last)


def enable(on: bool = True) -> None:
    global _enabled
    _enabled = on


def _delay() -> float:
    try:
        return float(os.environ.get("MOTIONCONV_PROGRESS_DELAY", "1.0"))
    except ValueError:
        return 1.0


@contextlib.contextmanager
def bar(
    total: float, desc: str, unit: str = "it", scale: bool = False
) -> Iterator[Callable[[float], None]]:
    """Yield ``advance(n)``; a tqdm bar on a terminal's stderr when enabled, else nothing."""
    if not _enabled or not sys.stderr.isatty():
        yield lambda n: None
        return
    try:
        from tqdm import tqdm  # lazy: only a bar on a terminal needs it
    except ImportError:
        yield lambda n: None
        return
    with tqdm(
        total=total,
        desc=desc,
        unit=unit,
        unit_scale=scale,
        delay=_delay(),
        file=sys.stderr,
        leave=False,
        dynamic_ncols=True,
    ) as progress:
        _bars.append(progress)
        try:
            yield progress.update
        finally:
            _bars.remove(progress)


def echo(text: str) -> None:
    """Print a line on stderr above any bar shown now (not into it)."""
    if _bars:
        _bars[-1].write(text, file=sys.stderr)
    else:
        print(text, file=sys.stderr)
