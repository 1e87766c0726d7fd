"""Blocks of the frame axis give exactly what one call on the whole arrays gives."""

from __future__ import annotations

import numpy as np
import pytest

from motionconv.model.blocks import map_blocks, rows_per_block


def kernel(a, b, c):
    return a * b + c, (a - c).sum(axis=-1).astype(np.float32)


@pytest.mark.parametrize("frames, rows", [(1, 4), (4, 4), (5, 4), (103, 10), (100, 1)])
def test_blocks_match_one_call(frames, rows):
    rng = np.random.default_rng(frames)
    a, c = rng.normal(size=(frames, 3, 2)), rng.normal(size=(frames, 3, 2))
    b = rng.normal(size=(1, 3, 2))  # broadcast along the frame axis: passed whole
    got = map_blocks(kernel, a, b, c, rows=rows, whole=(False, True, False))
    want = kernel(a, b, c)
    assert isinstance(got, tuple) and len(got) == 2
    for g, w in zip(got, want):
        assert g.shape == w.shape and g.dtype == w.dtype
        np.testing.assert_array_equal(g, w)
    single = map_blocks(lambda x: x * 2, a, rows=rows)
    np.testing.assert_array_equal(single, a * 2)


def test_rows_per_block():
    assert rows_per_block(1) == 8192
    assert rows_per_block(91) == 90
    assert rows_per_block(10**6) == 1
    assert rows_per_block(0) == 8192
