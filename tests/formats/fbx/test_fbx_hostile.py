"""Hostile FBX, binary and ASCII, at the standard of the other readers: every damage the
issue lists, and fresh structure-aware mutations (tests/formats/fbx/mutations.py), end in a
MotionConvError that names the byte offset, line or object: no other exception, no hang,
in little memory."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import motionconv
from motionconv_fbx.codec import binary_encode, binary_parse
from motionconv_fbx.codec.tree import Long, Node

from ...support import CMU, CORPUS, first_frames, read
from . import mutations as mut
from .ascii_text import to_ascii

KENNEY = CORPUS.parent / "fbx" / "maya_kenney_character_7700_binary.fbx"
# Where a message says the damage is: a byte, a line, an object or a section.
WHERE = re.compile(
    r"byte \d+|line \d+|AnimationCurve \d+|AnimationStack|object \d+|Objects|Connections"
    r"|header|FBXVersion|GlobalSettings|Pose"
)


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> Path:
    """One of our files with everything in it: a take, a skinned figure, zlib arrays."""
    path = tmp_path_factory.mktemp("hostile") / "good.fbx"
    motionconv.write(first_frames(read(CMU), 90), path)
    return path


def rebuilt(path: Path, edit) -> bytes:
    nodes = binary_parse.parse(path, path.read_bytes()).root.children
    edit({n.name: n for n in nodes}, nodes)
    return binary_encode.encode(nodes)


def objects_of(sections, kind: str) -> list[Node]:
    return [o for o in sections["Objects"].children if o.name == kind]


def two_objects_sections(sections, nodes) -> None:
    nodes.insert(nodes.index(sections["Objects"]) + 1, sections["Objects"])


def connection_to_a_missing_id(sections, nodes) -> None:
    sections["Connections"].add(
        "C", "OO", Long(777), Long(objects_of(sections, "Model")[0].props[0])
    )


def connection_cycle(sections, nodes) -> None:
    ids = [m.props[0] for m in objects_of(sections, "Model")]
    links = sections["Connections"]
    links.children = [c for c in links.children if c.props[1] != ids[0]]
    links.add("C", "OO", Long(ids[0]), Long(ids[5]))  # the root under its own descendant


def _curve_edit(change):
    def edit(sections, nodes) -> None:
        curve = objects_of(sections, "AnimationCurve")[3]
        for name in ("KeyTime", "KeyValueFloat"):
            node = curve.find(name)
            node.props[0] = change(name, node.props[0].copy())

    return edit


def _reversed_times(name, values):
    return values[::-1].copy() if name == "KeyTime" else values


def _huge_times(name, values):
    if name == "KeyTime":
        values[-1] = 1 << 62
    return values


def _nan_value(name, values):
    if name == "KeyValueFloat":
        values[len(values) // 2] = np.nan
    return values


def _short_values(name, values):
    return values[:-7] if name == "KeyValueFloat" else values


def record_damage(name: str, pick=lambda rs: rs[len(rs) // 2], seed: int = 0):
    def damage(path: Path) -> bytes:
        data = path.read_bytes()
        return mut.RECORD_DAMAGE[name](data, pick(mut.records(data)), np.random.default_rng(seed))

    return damage


def _deep(records):
    return max(records, key=lambda r: r.depth)


def _with_zlib(records):
    return next(r for r in records if r.name == "Vertices")


BINARY = {
    "node end past the file": record_damage("end_past_the_file"),
    "node end before the node": record_damage("end_before_the_node", _deep),
    "node end into the middle": record_damage("end_into_the_middle", lambda rs: rs[7]),
    "huge property count": record_damage("huge_property_count"),
    "huge list length": record_damage("huge_property_bytes", lambda rs: rs[1]),
    "name length past the end": record_damage("name_past_the_end", lambda rs: rs[-1]),
    "unknown type code": record_damage("unknown_type_code", lambda rs: rs[-3]),
    "array length near 2^31": record_damage("array_length_near_2_31", _with_zlib),
    "array stored past its node": record_damage("array_stored_past_the_node", _with_zlib),
    "zlib payload corrupted": record_damage("zlib_corrupted", _with_zlib, seed=3),
    "zlib inflating past its length": record_damage("zlib_inflates_past_its_length", _with_zlib),
    "a wide (7.7) record ending past the file": lambda _: mut.RECORD_DAMAGE["end_past_the_file"](
        KENNEY.read_bytes(), mut.records(KENNEY.read_bytes())[40], np.random.default_rng(1)
    ),
    "5000 nested empty nodes": lambda _: mut.nested_empty_nodes(5000),
    "5000 nested empty nodes, wide": lambda _: mut.nested_empty_nodes(5000, wide=True),
    "two Objects sections": lambda p: rebuilt(p, two_objects_sections),
    "a connection to a missing id": lambda p: rebuilt(p, connection_to_a_missing_id),
    "a connection cycle": lambda p: rebuilt(p, connection_cycle),
    "key times out of order": lambda p: rebuilt(p, _curve_edit(_reversed_times)),
    "a key time of 2^62 ticks": lambda p: rebuilt(p, _curve_edit(_huge_times)),
    "a NaN key value": lambda p: rebuilt(p, _curve_edit(_nan_value)),
    "key times and values of different lengths": lambda p: rebuilt(p, _curve_edit(_short_values)),
    "version 6100": lambda p: mut.at_version(p.read_bytes(), 6100),
    "version 9999": lambda p: mut.at_version(p.read_bytes(), 9999),
}


def ascii_damage(change):
    def damage(path: Path) -> bytes:
        text = to_ascii(path, path.with_suffix(".txt")).read_text()
        return change(text).encode()

    return damage


def _unclosed(text: str) -> str:
    return text[: text.rindex("}")]


def _overclosed(text: str) -> str:
    at = text.index("Objects:")
    return text[:at] + "}\n" + text[at:]


def _huge_count(text: str) -> str:
    return re.sub(r"KeyTime: \*\d+", "KeyTime: *99999999", text, count=1)


def _word_in_array(text: str) -> str:
    return re.sub(r"(KeyValueFloat: \*\d+ \{\n\t*a: [^,]+,)", r"\1banana,", text, count=1)


def _word_for_property(text: str) -> str:
    return text.replace('"Lcl Translation", "", "A",', '"Lcl Translation", "", "A", $$,', 1)


def _very_long_line(text: str) -> str:
    at = text.index("Objects:")
    return text[:at] + 'Junk: "' + "7," * 3_000_000 + "\n" + text[at:]  # never closed


def _deep_ascii(text: str) -> str:
    at = text.index("Objects:")
    return text[:at] + "N: {\n" * 5000 + "}\n" * 5000 + text[at:]


ASCII = {
    "ascii: a brace never closed": ascii_damage(_unclosed),
    "ascii: a brace closing nothing": ascii_damage(_overclosed),
    "ascii: an array count of *99999999": ascii_damage(_huge_count),
    "ascii: a word in an array": ascii_damage(_word_in_array),
    "ascii: a non-numeric token": ascii_damage(_word_for_property),
    "ascii: a line of six million characters": ascii_damage(_very_long_line),
    "ascii: 5000 nested empty nodes": ascii_damage(_deep_ascii),
}


@pytest.mark.parametrize("name", sorted(BINARY) + sorted(ASCII))
def test_each_listed_damage_is_one_error_saying_where(good, tmp_path, name):
    damage = (BINARY | ASCII)[name]
    bad = tmp_path / "bad.fbx"
    bad.write_bytes(damage(good))
    start = time.perf_counter()
    with pytest.raises(motionconv.MotionConvError) as caught:
        motionconv.read(bad)
    assert time.perf_counter() - start < 20
    message = str(caught.value)
    assert str(bad) in message and WHERE.search(message), message


def test_a_long_line_that_is_fbx_reads(good, tmp_path):
    """Six million characters of properties on one line are slow to no one."""
    text = to_ascii(good, tmp_path / "good.txt").read_text()
    at = text.index("Objects:")
    long = tmp_path / "long.fbx"
    long.write_text(text[:at] + "Junk: " + "7," * 3_000_000 + "7\n" + text[at:])
    start = time.perf_counter()
    assert read(long).frame_count == 90
    assert time.perf_counter() - start < 20


def test_only_a_long_take_with_few_keys_is_refused(good, tmp_path, monkeypatch):
    """The cap on joint-frames (lowered here to 1,000) stops a take whose keys cannot
    account for its length, not a long take keyed frame by frame."""
    from motionconv_fbx.read import reader

    monkeypatch.setattr(reader, "MAX_SAMPLES", 1_000)
    assert read(good).frame_count == 90  # 90 frames x 31 joints, a key a frame: read
    bad = tmp_path / "sparse.fbx"
    bad.write_bytes(rebuilt(good, _curve_edit(_huge_times)))
    with pytest.raises(motionconv.ReadError, match=r"on at most 90 keys a curve"):
        motionconv.read(bad)


def test_two_objects_sections_name_both(good, tmp_path):
    bad = tmp_path / "two.fbx"
    bad.write_bytes(rebuilt(good, two_objects_sections))
    with pytest.raises(motionconv.ReadError, match=r"a second Objects section \(the first at byte"):
        motionconv.read(bad)


# ---- fresh mutations, in a child process whose memory is measured --------------------

CHILD = """
import json, resource, sys, time, warnings
import motionconv
warnings.simplefilter("ignore")
resource.setrlimit(resource.RLIMIT_AS, (6 << 30, 6 << 30))  # a runaway stops, not the machine
out = []
for path in sys.argv[1:]:
    start = time.perf_counter()
    try:
        motionconv.read(path, format="fbx")
        outcome = "read"
    except motionconv.MotionConvError as exc:
        outcome = "error" if str(path) in str(exc) else "unnamed: " + str(exc)[:200]
    except BaseException as exc:
        outcome = f"stray {type(exc).__name__}: {str(exc)[:200]}"
    out.append([path, outcome, time.perf_counter() - start])
# this process's own peak (ru_maxrss would carry the parent's across exec)
peak = [ln for ln in open("/proc/self/status") if ln.startswith("VmHWM")]
rss = int(peak[0].split()[1]) * 1024 if peak else 0
print(json.dumps({"reads": out, "rss": rss}))
"""


def mutants(good: Path, folder: Path, count: int, seed: int) -> dict[str, str]:
    """``count`` binary and ``count`` ASCII mutants of our file and of Maya's 7.7 file."""
    rng = np.random.default_rng(seed)
    sources = [good.read_bytes(), KENNEY.read_bytes()]
    text = to_ascii(good, folder / "good.txt").read_text()
    labels = {}
    for k in range(count):
        label, data = mut.mutate_binary(sources[k % 2], rng)
        path = folder / f"b{k:03d}.fbx"
        path.write_bytes(data)
        labels[str(path)] = label
        label, changed = mut.mutate_ascii(text, rng)
        path = folder / f"a{k:03d}.fbx"
        path.write_text(changed)
        labels[str(path)] = f"ascii: {label}"
    return labels


def test_fresh_mutations_raise_only_motionconv_errors_fast_and_small(good, tmp_path):
    labels = mutants(good, tmp_path, count=120, seed=20261222)
    run = subprocess.run(
        [sys.executable, "-c", CHILD, *labels],
        capture_output=True,
        text=True,
        timeout=1200,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    report = json.loads(run.stdout)
    bad = [(labels[p], o) for p, o, _ in report["reads"] if o not in ("read", "error")]
    assert not bad, bad[:10]
    slow = [(labels[p], round(s, 1)) for p, _, s in report["reads"] if s > 20]
    assert not slow, slow
    assert report["rss"] < 2 << 30, f"{report['rss'] / 2**30:.2f} GiB"
    errors = sum(o == "error" for _, o, _ in report["reads"])
    assert errors > 0.6 * len(labels)  # the damage reached the parser, not only harmless bytes
