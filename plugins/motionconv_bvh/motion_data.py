"""Parse a BVH MOTION section: the frame header and the numbers as one stream.

Frames wrapped over several lines work because the numbers are read as one
whitespace-separated stream, parsed in chunks with numpy (memory stays near the
size of the float array). Text after the data stops the stream with a warning;
MSVC's ``1.#QNAN`` / ``1.#INF`` spellings are read as NaN / infinity.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from pathlib import Path

import numpy as np

from motionconv.plugin_api import ReadError, sampling, warn

_FRAMES = re.compile(r"^\s*frames?\s*:?\s*(\S*)\s*$", re.IGNORECASE)
_FRAME_TIME = re.compile(r"^\s*frame\s*time\s*:?\s*(\S*)\s*$", re.IGNORECASE)
_MSVC = re.compile(r"([-+]?)\d+(?:\.\d*)?#(QNAN|SNAN|IND|INF)\d*", re.IGNORECASE)
_NUMBER = r"[-+]?(?:\d+\.?\d*(?:[eE][-+]?\d+)?|\.\d+(?:[eE][-+]?\d+)?|nan|inf(?:inity)?)"
_NOT_A_NUMBER = re.compile(r"(?<!\S)(?!" + _NUMBER + r"(?!\S))\S+", re.IGNORECASE)
_CHUNK = 1 << 22  # characters of text converted at a time


@dataclass
class MotionBlock:
    declared_frames: int
    values: np.ndarray  # (frames, channels)
    first_data_line: int
    trailing_text_line: int | None
    data_text: str = ""

    def line_of_value(self, index: int) -> int:
        """Line number of the index-th number of the data (for error messages)."""
        if not self.data_text:  # read by the fast path: one frame per line
            return self.first_data_line + index // max(self.values.shape[1], 1)
        return _line_of_token(self.data_text, self.first_data_line, index)


def _msvc_to_python(match: re.Match) -> str:
    kind = match.group(2).upper()
    return f"{match.group(1)}inf" if kind == "INF" else "nan"


def _parse_header(path: Path, lines: list[str], start_line: int) -> tuple[int, str, int]:
    """Frames and Frame Time lines; returns (frames, frame time text, data offset)."""
    i = 0
    while i < len(lines) and not lines[i].strip():
        i += 1
    if i >= len(lines):
        raise ReadError(path, "MOTION section ends before its 'Frames:' line", line=start_line + i)
    m = _FRAMES.match(lines[i])
    if not m:
        raise ReadError(
            path, f"expected 'Frames: N', got {lines[i].strip()[:40]!r}", line=start_line + i
        )
    try:
        frames = int(m.group(1))
    except ValueError:
        try:
            frames = int(float(m.group(1)))
        except (ValueError, OverflowError):
            raise ReadError(
                path, f"frame count must be a whole number, got {m.group(1)!r}", line=start_line + i
            ) from None
    if frames < 0:
        raise ReadError(
            path, f"frame count must not be negative, got {frames}", line=start_line + i
        )
    i += 1
    while i < len(lines) and not lines[i].strip():
        i += 1
    m = _FRAME_TIME.match(lines[i]) if i < len(lines) else None
    if not m:
        got = lines[i].strip()[:40] if i < len(lines) else "end of file"
        raise ReadError(path, f"expected 'Frame Time: seconds', got {got!r}", line=start_line + i)
    return frames, m.group(1), i + 1


def parse_frame_time(path: Path, text: str, line: int) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ReadError(path, f"Frame Time must be a number, got {text!r}", line=line) from None
    if not np.isfinite(value) or value < 1e-9:  # under a nanosecond: 1/x would overflow
        raise ReadError(
            path,
            f"Frame Time must be positive seconds (at least 1e-9), got {text!r} "
            f"(give the rate with the reader option fps=N)",
            line=line,
        )
    return value


def snap_frame_rate(frame_time: float, text: str) -> float:
    """The frame rate, snapped to a whole (or NTSC) rate when the printed frame time is
    that rate's period rounded to the digits the file shows (``0.033333`` -> 30)."""
    raw = 1.0 / frame_time
    try:
        exponent = Decimal(text).as_tuple().exponent
        tolerance = 0.5 * 10.0 ** int(exponent) if isinstance(exponent, int) else 0.0
    except InvalidOperation:
        tolerance = 0.0
    candidates = [float(round(raw)), *sampling.NTSC_RATES]
    for rate in candidates:
        if rate > 0 and abs(1.0 / rate - frame_time) <= tolerance * (1 + 1e-9):
            return rate
    # A rate with few decimals (59.94) whose period has no exact float reciprocal.
    for decimals in range(5):
        rate = round(raw, decimals)
        if rate > 0 and abs(rate - raw) <= 1e-12 * raw:
            return rate
    return raw


def _line_of_token(text: str, first_line: int, token_index: int) -> int:
    """Line number of the n-th whitespace token of ``text`` (error path only)."""
    seen = 0
    for offset, line in enumerate(text.split("\n")):
        count = len(line.split())
        if seen + count > token_index:
            return first_line + offset
        seen += count
    return first_line + text.count("\n")


def _convert(chunk: str) -> tuple[np.ndarray, int | None]:
    """Floats of a text chunk; with the character offset of the first non-number, if any."""
    try:
        return np.array(chunk.split(), dtype=np.float64), None
    except ValueError:
        pass
    bad = _NOT_A_NUMBER.search(chunk)
    end = bad.start() if bad else len(chunk)
    return np.array(chunk[:end].split(), dtype=np.float64), end


def read_motion_header(path: Path, fh, start_line: int) -> tuple[int, str, int]:
    """Read the Frames and Frame Time lines after MOTION from an open text file.

    Returns (declared frames, frame time text, line number of the first data line)."""
    lines: list[str] = []
    while len([ln for ln in lines if ln.strip()]) < 2:
        line = fh.readline()
        if not line:
            break
        lines.append(line.rstrip("\r\n"))
        if len(lines) > 1000:  # blank lines without end: not a BVH MOTION header
            break
    declared, frame_time_text, consumed = _parse_header(path, lines, start_line)
    return declared, frame_time_text, start_line + consumed


def read_values(
    path: Path, fh, first_data_line: int, channel_count: int, declared: int, frames_line: int
) -> MotionBlock:
    """The frame values from the file's current position: numpy's C parser for the common
    layout (one frame per line), else the general stream parser on the remaining text."""
    start = fh.tell()
    fast = _parse_uniform_file(fh, channel_count)
    if fast is not None:
        _say_frame_count(path, declared, fast.shape[0], frames_line)
        return MotionBlock(declared, fast, first_data_line, trailing_text_line=None)
    fh.seek(start)
    data = fh.read()
    return parse_values(path, data, first_data_line, channel_count, declared, frames_line)


def parse_values(
    path: Path, data: str, first_data_line: int, channel_count: int, declared: int, frames_line: int
) -> MotionBlock:
    """The general parser: one numeric stream, MSVC tokens, text after the data."""
    if "#" in data and _MSVC.search(data):
        count = len(_MSVC.findall(data))
        data = _MSVC.sub(_msvc_to_python, data)
        warn(f"read {count} MSVC-style number(s) such as '1.#QNAN' as NaN/infinity", path)
    pieces: list[np.ndarray] = []
    consumed = 0
    stop_at: int | None = None
    while consumed < len(data):
        end = min(consumed + _CHUNK, len(data))
        if end < len(data):
            nl = data.rfind("\n", consumed, end)
            space = max(nl, data.rfind(" ", consumed, end), data.rfind("\t", consumed, end))
            end = space + 1 if space > consumed else end
        values, bad = _convert(data[consumed:end])
        pieces.append(values)
        if bad is not None:
            stop_at = consumed + bad
            break
        consumed = end
    flat = np.concatenate(pieces) if pieces else np.zeros(0)
    trailing_line = None
    if stop_at is not None:
        trailing_line = first_data_line + data.count("\n", 0, stop_at)
        token = data[stop_at : stop_at + 30].split()[0]
        if channel_count and flat.size % channel_count:
            raise ReadError(
                path,
                f"expected a number, got {token!r} (frame "
                f"{flat.size // channel_count}, channel "
                f"{flat.size % channel_count})",
                line=trailing_line,
            )
        warn(f"text after the motion data ignored from {token!r} on", path, line=trailing_line)
    if channel_count == 0:
        if flat.size:
            raise ReadError(
                path,
                "the hierarchy declares no channels but the MOTION section holds numbers",
                line=first_data_line,
            )
        frames = min(declared, 1)
        if declared > 1:
            warn(f"declares {declared} frames but no joint has channels; reading 1 frame", path)
        values = np.zeros((frames, 0))
    else:
        if flat.size % channel_count:
            frame = flat.size // channel_count
            raise ReadError(
                path,
                f"the data ends inside frame {frame}: it holds {flat.size} "
                f"numbers, not a multiple of the {channel_count} channels the "
                f"hierarchy declares (truncated file, or a CHANNELS count that "
                f"lies?)",
                line=_line_of_token(data, first_data_line, flat.size - 1),
            )
        _check_line_lengths(path, data, first_data_line, channel_count, flat.size)
        values = flat.reshape(-1, channel_count)
        _say_frame_count(path, declared, values.shape[0], frames_line)
    return MotionBlock(
        declared_frames=declared,
        values=values,
        first_data_line=first_data_line,
        trailing_text_line=trailing_line,
        data_text=data,
    )


def _say_frame_count(path: Path, declared: int, found: int, line: int) -> None:
    """Warn when the Frames line and the data disagree: the data wins."""
    if found != declared:
        warn(
            f"declares {declared} frames but the data holds {found}; using the data",
            path,
            line=line,
        )


def _parse_uniform_file(fh, channels: int) -> np.ndarray | None:
    """One frame per line, numbers only, read by numpy's C parser straight from the file
    (None otherwise: wrapped frames, text after the data, MSVC tokens, bad bytes)."""
    if channels == 0:
        return None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # loadtxt's "empty input" warning
            values = np.loadtxt(fh, dtype=np.float64, ndmin=2)
    except (ValueError, UnicodeDecodeError):
        return None
    if values.size == 0:
        return np.zeros((0, channels))
    return values if values.shape[1] == channels else None


def _check_line_lengths(path: Path, data: str, first_line: int, channels: int, total: int) -> None:
    """Catch a CHANNELS count that lies while the totals still divide evenly: every data
    line holding the same number of values, but not the declared channel count."""
    stripped = data.strip()
    if not stripped:
        return
    first = stripped[: stripped.find("\n")] if "\n" in stripped else stripped
    last = stripped[stripped.rfind("\n") + 1 :]
    per_line = len(first.split())
    if per_line == channels or per_line != len(last.split()):
        return
    line_count = stripped.count("\n") + 1
    if per_line * line_count == total and per_line % channels != 0:
        raise ReadError(
            path,
            f"every frame line holds {per_line} numbers but the hierarchy "
            f"declares {channels} channels",
            line=first_line,
        )
