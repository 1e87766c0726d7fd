"""ASCII FBX reads as binary FBX does: every binary file in the tests, and files we write,
written out as ASCII text of the same node tree, give the same motion (names, frames,
rate, every joint's world position) to 1e-6 of the height. The text parser's own limits
(array counts, overlong numbers) are one ReadError naming the line."""

from __future__ import annotations

import numpy as np
import pytest

import motionconv
from motionconv import ops

from ...support import CMU, CORPUS, EXAMPLE, first_frames, gimbal_chain, read, world_positions
from .ascii_text import to_ascii

DATA = CORPUS.parent / "fbx"
BINARY = sorted(p for p in DATA.glob("*.fbx") if p.read_bytes().startswith(b"Kaydara"))


def ours(name: str, tmp_path):
    sources = {
        "arkit capture": lambda: read(EXAMPLE),
        "cmu": lambda: first_frames(read(CMU), 200),
        "gimbal chain": lambda: gimbal_chain(seed=1),
    }
    out = tmp_path / f"{name.replace(' ', '_')}.fbx"
    motionconv.write(sources[name](), out)
    return out


def assert_same_reading(binary_path, text_path) -> None:
    a, b = read(binary_path), read(text_path)
    assert b.meta["fbx:encoding"] == "ascii" and a.meta["fbx:encoding"] == "binary"
    assert a.skeleton.names == b.skeleton.names
    assert a.frame_count == b.frame_count and a.fps == b.fps
    assert a.meta["fbx:takes"] == b.meta["fbx:takes"]
    height = max(ops.skeleton_height(a.skeleton), 1e-6)
    assert np.abs(world_positions(a) - world_positions(b)).max() <= 1e-6 * height


@pytest.mark.parametrize("path", BINARY, ids=[p.name for p in BINARY])
def test_every_binary_file_reads_the_same_as_ascii_text(tmp_path, path):
    text = to_ascii(path, tmp_path / "as_text.fbx")
    assert text.read_bytes().startswith(b"; FBX 7.")
    assert_same_reading(path, text)


@pytest.mark.parametrize("name", ["arkit capture", "cmu", "gimbal chain"])
def test_what_we_write_reads_the_same_as_ascii_text(tmp_path, name):
    binary = ours(name, tmp_path)
    text = to_ascii(binary, tmp_path / "as_text.fbx")
    assert b"KeyTime: *" in text.read_bytes() and b"Vertices: *" in text.read_bytes()
    assert_same_reading(binary, text)


ARRAY_FILE = """; FBX 7.4.0 project file
FBXHeaderExtension:  {
	FBXVersion: 7400
}
Objects:  {
	Geometry: 1, "Geometry::g", "Mesh" {
		Vertices: *COUNT {
			a: VALUES
		}
	}
}
"""


@pytest.mark.parametrize(
    "count, values, message, line",
    [
        ("99999999", "0,1,2", r"says \*99999999 and holds 3", 8),
        ("2", "0,1,2", r"says \*2 and holds 3", 8),
        ("3", "0,x,2", "non-number", 8),
        ("3", "0," + "9" * 5000 + ",2", "overlong number", 8),
        ("9" * 80, "0", "array count of 81 characters", 7),
    ],
    ids=["huge count", "count short", "a word", "5000 digits", "an 80-digit count"],
)
def test_array_counts_and_numbers_are_checked(tmp_path, count, values, message, line):
    path = tmp_path / "bad.fbx"
    path.write_text(ARRAY_FILE.replace("COUNT", count).replace("VALUES", values))
    with pytest.raises(motionconv.ReadError, match=message) as caught:
        motionconv.read(path)
    assert caught.value.line == line  # where the values (or the count) stand


def test_a_number_too_long_for_any_value_is_one_error(tmp_path):
    path = tmp_path / "long.fbx"
    path.write_text(ARRAY_FILE.replace("COUNT", "1").replace("VALUES", "0") + "X: " + "7" * 4400)
    with pytest.raises(motionconv.ReadError, match="a number of 4400 characters"):
        motionconv.read(path)


@pytest.mark.parametrize(
    "last_key, message",
    [("1e999", "a key time is not a finite number"), ("4.6e30", "on at most")],
    ids=["infinite", "a span of ages"],
)
def test_a_damaged_key_time_is_one_error_naming_the_file(tmp_path, capsys, last_key, message):
    """A fuzzed ASCII file whose last key time is infinite (or 10^22 years on) once raised
    OverflowError, printed as 'internal error' without the file's name."""
    from motionconv.commands.main import main

    text = to_ascii(ours("cmu", tmp_path), tmp_path / "cmu_ascii.fbx").read_text()
    head, rest = text.split("KeyTime: *", 1)
    count, rest = rest.split("{", 1)
    body, tail = rest.split("}", 1)
    numbers = body.split("a:", 1)[1].split(",")
    numbers[-1] = last_key
    damaged = tmp_path / "damaged.fbx"
    damaged.write_text(f"{head}KeyTime: *{count}{{\n a: {','.join(numbers)}\n}}{tail}")
    assert main(["convert", str(damaged), str(tmp_path / "out.bvh")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(damaged) in err[0] and message in err[0], err
    assert "internal error" not in err[0]


def test_each_rotation_order_is_recorded_as_it_is_evaluated():
    """One RotationOrder() for the reader's three uses: the meta's order (axes as in the
    product) names what the transforms apply, for every value a file may hold, eSphericXYZ
    (6), out-of-range and damaged ones included."""
    from motionconv import rotations as rot
    from motionconv_fbx.facts import ORDERS, rotation_order
    from motionconv_fbx.read.transforms import euler_quaternions

    angles = np.array([[30.0, -50.0, 70.0]])
    for value in (0, 1, 2, 3, 4, 5, 6, 7, -1, "junk", None, 2**70):
        applied = rotation_order(value)
        assert applied in ORDERS
        product = applied[::-1]
        by_name = rot.euler_to_quat(
            np.radians(angles[:, ["XYZ".index(a) for a in product]]), product
        )
        got = euler_quaternions(angles, ORDERS.index(applied))
        assert min(np.abs(got - by_name).max(), np.abs(got + by_name).max()) < 1e-12, value
    assert rotation_order(6) == rotation_order(0) == "XYZ"


@pytest.mark.parametrize("value", ["nan", "1,2,3", "Y"])
def test_a_damaged_enum_is_one_error_naming_the_model(tmp_path, value):
    """A fuzzed ASCII file with a word, a vector or NaN for a model's InheritType once
    raised TypeError or ValueError (int() of it)."""
    text = to_ascii(ours("cmu", tmp_path), tmp_path / "cmu_ascii.fbx").read_text()
    lines = text.splitlines()
    at = next(i for i, line in enumerate(lines) if '"InheritType"' in line)
    head, _, _ = lines[at].rpartition(",")
    lines[at] = f"{head},{value}"
    damaged = tmp_path / "damaged.fbx"
    damaged.write_text("\n".join(lines) + "\n")
    with pytest.raises(motionconv.ReadError, match="InheritType is not a whole number"):
        motionconv.read(damaged)
