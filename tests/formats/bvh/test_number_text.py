"""The MOTION block's number formatter against Python's own ``%.{p}f``."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from motionconv_bvh.number_text import format_rows


def python_text(values: np.ndarray, precision: int) -> list[str]:
    return [f"%.{precision}f" % v for v in values.ravel()]


def assert_matches_percent(values: np.ndarray, precision: int) -> None:
    text = format_rows(values, precision).decode("ascii")
    lines = text.split("\n")
    assert lines[-1] == "" and len(lines) == len(values) + 1
    assert all(len(line.split(" ")) == values.shape[1] for line in lines[:-1])  # single spaces
    ours = text.split()
    unit = 10.0**-precision
    for got, want, v in zip(ours, python_text(values, precision), values.ravel()):
        if got == want:
            continue
        # only a value within rounding error of a half unit may differ, by one last digit;
        # and a value that rounds to zero carries no minus sign
        assert (
            want.lstrip("-") == got
            and float(want) == 0
            or abs(float(got) - float(want)) <= unit * 1.0000001
            and abs(abs(v) / unit % 1 - 0.5) < 1e-3
        ), (v, got, want)


@settings(max_examples=300, deadline=None)
@given(
    arrays(
        np.float64,
        st.tuples(st.integers(1, 6), st.integers(1, 7)),
        elements=st.floats(-1e13, 1e13, allow_nan=False),
    ),
    st.integers(0, 9),
)
def test_digits_are_those_of_percent_formatting(values, precision):
    assert_matches_percent(values, precision)


@pytest.mark.parametrize("precision", [0, 1, 6, 8, 9])
def test_edges(precision):
    values = np.array(
        [[0.0, -0.0, -1e-12, 0.5, -2.5, 9.999999999, -0.04, 1.0, 10.0, 99999.5, -123456.789012345]]
    )
    assert_matches_percent(values, precision)


def test_values_too_large_for_exact_integers_use_python_formatting():
    values = np.array([[1e300, -5e17, 1.5], [np.inf, -np.inf, np.nan]])
    rows = [" ".join(f"{v:.6f}" for v in row) + "\n" for row in values]
    assert format_rows(values, 6).decode() == "".join(rows)
    assert format_rows(np.array([[1.0, 2.0]]), 12).decode() == "1.000000000000 2.000000000000\n"


def test_empty_blocks():
    assert format_rows(np.zeros((3, 0)), 6) == b"\n\n\n"
    assert format_rows(np.zeros((0, 4)), 6) == b""
