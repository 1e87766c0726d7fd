"""Computations over long takes in cache-sized blocks of their first (frame) axis.

Element-wise rotation maths makes dozens of numpy passes over its inputs. On arrays of
many frames every pass streams through main memory; a block of a few thousand rotations
keeps its temporaries in the core's cache, which measured 1.5-3x faster here (see
docs/performance.md). A loop over blocks is still vectorised: each call handles
thousands of items, and there are tens to hundreds of calls for a 10-minute take.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

ITEMS_PER_BLOCK = 8192  # rotations (or joint-frames) per block: 64 kB per float64 array


def rows_per_block(items_per_row: int) -> int:
    """Entries of the first axis that make a block of about ITEMS_PER_BLOCK items."""
    return max(1, ITEMS_PER_BLOCK // max(int(items_per_row), 1))


def map_blocks(fn: Callable, *arrays: np.ndarray, rows: int, whole: tuple[bool, ...] | None = None):
    """``fn(*arrays)`` computed on blocks of ``rows`` entries of the arrays' first axis and
    assembled; ``fn`` returns an array or a tuple of arrays whose first axis matches.

    ``whole`` marks arrays passed unsliced (broadcast along the first axis). With one
    block or fewer, ``fn`` is called once on the arrays as they are.
    """
    whole = whole or (False,) * len(arrays)
    count = next(len(a) for a, w in zip(arrays, whole) if not w)
    if count <= rows:
        return fn(*arrays)
    outputs = None
    for lo in range(0, count, rows):
        block = [a if w else a[lo : lo + rows] for a, w in zip(arrays, whole)]
        result = fn(*block)
        parts = result if isinstance(result, tuple) else (result,)
        if outputs is None:
            outputs = tuple(np.empty((count, *p.shape[1:]), dtype=p.dtype) for p in parts)
        for out, part in zip(outputs, parts):
            out[lo : lo + rows] = part
    return outputs if isinstance(result, tuple) else outputs[0]
