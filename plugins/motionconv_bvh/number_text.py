"""Rows of fixed-point decimals as bytes, built digit by digit with numpy.

Python's ``%.6f`` goes through a correctly rounded float-to-text conversion for every
number, which makes it the cost of a BVH write. Here each value is scaled to an integer
number of last-place units once (``rint(|v| * 10**p)``), its digits come from integer
division over the whole block at once, and the text is one fixed-width byte grid compacted
by a mask. The digits equal ``%.{p}f``'s except where ``|v| * 10**p`` lies within its
rounding error (1/2048 of a unit) of a half unit, where the last digit may differ by one,
and a value that rounds to zero is written without a minus sign. Larger or non-finite
values, and more than 9 decimals, take Python's ``%``.
"""

from __future__ import annotations

import numpy as np

_PAD = 0  # grid bytes that are not part of the text
_MINUS, _DOT, _ZERO, _SPACE, _NEWLINE = (ord(c) for c in "-.0 \n")
# Above this many last-place units, |v| * 10**p may be off by more than 1/2048 of a unit.
_EXACT_LIMIT = 2.0**42
_INT32_LIMIT = 2**31 - 1


def format_rows(values: np.ndarray, precision: int) -> bytes:
    """``values`` (rows, columns) as text: numbers with ``precision`` decimals separated by
    single spaces, each row ending in a newline (the layout of a BVH MOTION block)."""
    rows, cols = values.shape
    if rows == 0 or cols == 0:
        return b"\n" * rows
    if not 0 <= precision <= 9:
        return _format_with_percent(values, precision)
    magnitude = np.abs(values)
    units = np.rint(magnitude * 10.0**precision)
    top = units.max()
    if not top < _EXACT_LIMIT:  # also catches nan and inf
        return _format_with_percent(values, precision)
    whole = np.floor(units / 10.0**precision)
    whole_top = int(whole.max())
    if whole_top > _INT32_LIMIT:
        return _format_with_percent(values, precision)
    negative = (values < 0) & (units > 0)
    fraction = (units - whole * 10.0**precision).astype(np.int32).ravel()
    whole = whole.astype(np.int32).ravel()

    int_digits = len(str(whole_top))
    dot = 1 + int_digits
    width = dot + (1 + precision if precision else 0) + 1  # sign, digits, dot, decimals, gap
    grid = np.empty((rows * cols, width), np.uint8)
    grid[:, 0] = negative.ravel()
    grid[:, 0] *= _MINUS
    for k in range(precision):  # decimals, last first
        fraction, digit = np.divmod(fraction, 10)
        column = grid[:, width - 2 - k]
        column[...] = digit
        column += _ZERO
    if precision:
        grid[:, dot] = _DOT
    whole, digit = np.divmod(whole, 10)  # the units digit is always written
    grid[:, int_digits] = digit
    grid[:, int_digits] += _ZERO
    for k in range(int_digits - 1, 0, -1):  # higher digits only where the number has them
        present = whole > 0
        whole, digit = np.divmod(whole, 10)
        digit += _ZERO
        digit *= present
        grid[:, k] = digit
    grid[:, width - 1] = _SPACE
    grid.reshape(rows, cols, width)[:, -1, width - 1] = _NEWLINE
    flat = grid.reshape(-1)
    return flat[flat != _PAD].tobytes()


def _format_with_percent(values: np.ndarray, precision: int) -> bytes:
    """The general path (huge, non-finite or over-precise values): Python's ``%``."""
    row = " ".join([f"%.{precision}f"] * values.shape[1]) + "\n"
    values = values + 0.0  # no "-0.000" from negative zeros
    chunks = []
    for start in range(0, len(values), 256):
        block = values[start : start + 256]
        chunks.append((row * len(block)) % tuple(block.ravel().tolist()))
    return "".join(chunks).encode("ascii")
