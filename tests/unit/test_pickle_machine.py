"""The allow-list pickle machine (motionconv.io.pickles): what Python's pickler writes in
protocols 0 to 5 comes back equal to ``pickle.loads``; what a research file may not do
(classes, BUILD on anything but our own arrays and dtypes, objects from raw bytes, a nest
of shared lists, a container holding itself) is one ReadError naming the file, and
nothing runs; the budget's limits hold at their edges."""

from __future__ import annotations

import pickle
import struct
from collections import OrderedDict

import numpy as np
import pytest

from motionconv import ReadError
from motionconv.io.pickles import Budget, load_pickle

from .. import hostile_pickles as hp


def research_like() -> dict:
    rng = np.random.default_rng(0)
    return {
        "poses": rng.normal(size=(5, 72)),
        "trans": rng.normal(size=(5, 3)).astype(np.float32),
        "fortran": np.asfortranarray(rng.normal(size=(3, 4))),
        "big_endian": np.arange(6, dtype=">i4").reshape(2, 3),
        "empty": np.zeros((0, 3)),
        "zero_d": np.array(2.5),
        "flags": np.array([True, False]),
        "halves": np.arange(4, dtype=np.float16),
        "complex": np.array([1 + 2j]),
        "names": np.array(["left", "right"]),
        "raw": np.array([b"ab", b"c"]),
        "records": np.zeros(2, dtype=[("x", "<f4"), ("y", "<i2", (3,))]),
        "objects": np.array(["male", 3, [1, 2]], dtype=object),
        "scalars": [np.float32(1.5), np.int64(-3), np.str_("hi"), np.bool_(True)],
        "plain": [1, -(2**70), 2.5, "text", b"bytes", None, True, (1, "a"), {1, 2}, frozenset()],
        "bytearray": bytearray(b"xy"),
        "ordered": OrderedDict(a=1),
        "gender": "female",
        "fps": 120.0,
        "nested": {"smpl": [{"global_orient": np.eye(3)}]},
        0: {"frame_ids": np.arange(3)},
    }


def same(a, b) -> bool:
    if isinstance(a, np.ndarray):
        if a.dtype == object:
            return isinstance(b, np.ndarray) and all(same(x, y) for x, y in zip(a, b))
        native = a.dtype.newbyteorder("=") == b.dtype.newbyteorder("=")  # values, not order
        return isinstance(b, np.ndarray) and native and np.array_equal(a, b)
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(map(same, a, b))
    return type(a) is type(b) and a == b


@pytest.mark.parametrize("protocol", range(6))
def test_every_protocol_reads_as_pickle_does(protocol):
    data = research_like()
    expected = pickle.loads(pickle.dumps(data, protocol=protocol))
    got = load_pickle(pickle.dumps(data, protocol=protocol), "take.pkl")
    assert same(expected["ordered"], got["ordered"]) and isinstance(got["ordered"], dict)
    del expected["ordered"], got["ordered"]
    assert same(expected, got)


def test_a_python_2_pickle_reads_its_strings_as_latin_1():
    # protocol 0 as Python 2 wrote it: STRING, GLOBAL '__builtin__ set', a LONG line
    data = b"(dp0\nS'gender'\np1\nS'male\\xe9'\np2\nsS'n'\nL12L\ns."
    assert load_pickle(data, "old.pkl") == {"gender": "male\xe9", "n": 12}
    assert load_pickle(b"c__builtin__\nset\n((lI1\naI2\natR.", "old.pkl") == {1, 2}


def refused(data: bytes, match: str, budget: Budget | None = None) -> None:
    with pytest.raises(ReadError, match=match) as caught:
        load_pickle(data, "bad.pkl", budget=budget)
    assert str(caught.value).startswith("bad.pkl: ") and "\n" not in str(caught.value)


class RunsCode:
    def __reduce__(self):
        return (print, ("ran",))


@pytest.mark.parametrize(
    "data, match",
    [
        (pickle.dumps(RunsCode()), "refused to unpickle builtins.print"),
        (b"(i__main__\nX\n.", "class instance .INST."),
        (b"\x80\x02(c__main__\nX\no.", "refused to unpickle __main__.X"),
        (b"\x80\x02\x82\x01.", "extension registry"),
        (b"\x80\x05\x97.", "out-of-band buffer"),
        (b"\x80\x06N.", "protocol 6"),
        (b"\x80\x04}}b.", "BUILD on a dict"),
        (b"\x80\x04\xff.", "unknown opcode 0xff"),
        (b"\x80\x04N", "ends before its STOP"),
        (b"\x80\x04h\x07.", "memo reference to 7"),
        (b"\x80\x04\x8b\xff\xff\x00\x00.", "integer of 65535 bytes"),
        (b"\x80\x04B\xff\xff\xff\x7f.", "claims 2,147,483,647 bytes"),
        (b"\x80\x04}]]s.", "dict key or set item that is a list"),
        (b"\x80\x04P7\n.", "persistent id"),
        (
            hp.pickle_of(hp.call(hp.glob("_codecs", "encode"), hp.text("x"), hp.text("rot13"))),
            "rot13",
        ),
        (hp.object_dtype_told_plain(), "dtype object from raw bytes"),
        (hp.scalar_of_objects(), "scalar of dtype object"),
    ],
)
def test_what_a_research_file_may_not_do_is_refused(data, match):
    refused(data, match)


def test_a_dtype_is_made_anew_from_its_state_never_from_its_flags():
    """numpy's state says which flags a dtype has; a file can lie (flags 0 on objects),
    so the flags are never read: an object dtype stays one, and a plain one is plain."""
    lying = hp.pickle_of(hp.dtype("O8", hp.dtype_state("|", 0)))
    assert load_pickle(lying, "x.pkl") == np.dtype(object)
    told_objects = hp.pickle_of(hp.dtype("f8", hp.dtype_state(">", 63)))
    assert load_pickle(told_objects, "x.pkl") == np.dtype(">f8")
    refused(hp.pickle_of(hp.dtype("M8", hp.dtype_state("<", 0))), "type code 'M8'")


def test_a_scalar_takes_exactly_its_item_size():
    good = hp.call(
        hp.glob("numpy.core.multiarray", "scalar"),
        hp.dtype("f8", hp.dtype_state("<", 0)),
        hp.blob(struct.pack("<d", 1.25)),
    )
    assert load_pickle(hp.pickle_of(good), "x.pkl") == 1.25
    short = good.replace(hp.blob(struct.pack("<d", 1.25)), hp.blob(b"\0" * 4))
    refused(hp.pickle_of(short), "scalar of 4 bytes for dtype float64")


def test_array_data_must_fill_its_shape_exactly():
    ok = hp.array(hp.dtype("f8", hp.dtype_state("<", 0)), (2,), b"\0" * 16)
    assert load_pickle(hp.pickle_of(ok), "x.pkl").shape == (2,)
    long = hp.array(hp.dtype("f8", hp.dtype_state("<", 0)), (2,), b"\0" * 24)
    refused(hp.pickle_of(long), "array data of 24 bytes for shape .2,.")


@pytest.mark.parametrize("depth, ok", [(6, True), (7, False)])
def test_shared_lists_are_measured_as_they_would_expand(depth, ok):
    """x = [x, x] ``depth`` deep is 2**(depth+1) - 1 objects expanded: at a budget of
    200, 6 levels (127) pass and 7 (255) do not."""
    data = hp.pickle_of(hp.shared_lists(depth, hp.integer(1)))
    if ok:
        value = load_pickle(data, "x.pkl", budget=Budget(expanded=200))
        assert value[0] is value[1]
    else:
        refused(data, "255 objects", budget=Budget(expanded=200))


def test_shared_strings_count_their_characters_each_time():
    data = hp.pickle_of(hp.shared_lists(4, hp.text("a" * 100)))  # 16 x 100 characters
    load_pickle(data, "x.pkl", budget=Budget(characters=1600))
    refused(data, "1,600 characters", budget=Budget(characters=1599))


def test_a_container_holding_itself_is_refused():
    cycle = []
    cycle.append(cycle)
    refused(pickle.dumps(cycle), "holds itself")
    loop = {"a": []}
    loop["a"].append(loop)
    refused(pickle.dumps(loop, protocol=2), "holds itself")


@pytest.mark.parametrize("depth, ok", [(100, True), (101, False)])
def test_nesting_is_limited_to_the_budgets_depth(depth, ok):
    value: list = []
    for _ in range(depth - 1):
        value = [value]
    data = pickle.dumps(value)
    if ok:
        load_pickle(data, "x.pkl")
    else:
        refused(data, "nested more than 100 deep")


def test_the_object_budget_counts_memo_references():
    data = pickle.dumps([[1]] * 10_000)  # one list, ten thousand references to it
    load_pickle(data, "x.pkl", budget=Budget(objects=20_000))
    refused(data, "more objects than a motion file holds", budget=Budget(objects=5_000))


def test_an_inflation_past_the_budget_is_refused_before_it_is_kept():
    budget = Budget(inflated=1 << 20)
    budget.take_bytes(1 << 19, "half")
    with pytest.raises(Exception, match="would take 1,048,576 bytes"):
        budget.take_bytes(1 << 20, "the rest")
