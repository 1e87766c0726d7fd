"""Hostile research files written opcode by opcode, as an attacker would: each payload,
if it ran, would create a marker file (``builtins.open(marker, 'w')``). The tests read
them and check that the marker never appears.

The opcodes are spelled out here (not made by ``pickle.dumps``), so a file says exactly
what the issue's attack says, whatever Python's pickler would write.
"""

from __future__ import annotations

import io
import struct
import zipfile
from pathlib import Path

import numpy as np

PROTO = b"\x80\x04"
MARK, STOP, TUPLE, REDUCE, BUILD = b"(", b".", b"t", b"R", b"b"
EMPTY_DICT, EMPTY_LIST, EMPTY_TUPLE, SETITEMS, APPENDS = b"}", b"]", b")", b"u", b"e"
NEWOBJ, NEWFALSE, NEWTRUE, NONE, TUPLE2 = b"\x81", b"\x89", b"\x88", b"N", b"\x86"
BINPERSID, POP = b"Q", b"0"


def glob(module: str, name: str) -> bytes:
    return b"c" + module.encode() + b"\n" + name.encode() + b"\n"


def text(value: str) -> bytes:
    raw = value.encode()
    return b"X" + struct.pack("<I", len(raw)) + raw


def blob(value: bytes) -> bytes:
    return b"B" + struct.pack("<I", len(value)) + value


def integer(value: int) -> bytes:
    return b"J" + struct.pack("<i", value)


def put(index: int) -> bytes:
    return b"r" + struct.pack("<I", index)


def get(index: int) -> bytes:
    return b"j" + struct.pack("<I", index)


def call(fn: bytes, *args: bytes) -> bytes:
    return fn + MARK + b"".join(args) + TUPLE + REDUCE


def opens(marker: Path) -> bytes:
    """The payload: ``open(marker, 'w')``, which creates the marker if it runs."""
    return call(glob("builtins", "open"), text(str(marker)), text("w"))


def dtype(code: str, state: bytes) -> bytes:
    """``numpy.dtype(code)`` finished by BUILD with ``state`` (its opcodes)."""
    return call(glob("numpy", "dtype"), text(code), NEWFALSE, NEWTRUE) + state + BUILD


def dtype_state(order: str, flags: int) -> bytes:
    return MARK + integer(3) + text(order) + NONE * 3 + integer(-1) * 2 + integer(flags) + TUPLE


def array(dtype_ops: bytes, shape: tuple[int, ...], data: bytes) -> bytes:
    """``_reconstruct(ndarray, (0,), b'b')`` finished with (1, shape, dtype, False, data)."""
    head = call(
        glob("numpy.core.multiarray", "_reconstruct"),
        glob("numpy", "ndarray"),
        MARK + integer(0) + TUPLE,
        blob(b"b"),
    )
    shape_ops = MARK + b"".join(integer(n) for n in shape) + TUPLE
    return head + MARK + integer(1) + shape_ops + dtype_ops + NEWFALSE + blob(data) + TUPLE + BUILD


def float_array(values: np.ndarray) -> bytes:
    values = np.ascontiguousarray(values, dtype="<f8")
    return array(dtype("f8", dtype_state("<", 0)), values.shape, values.tobytes())


def a_dict(*pairs: tuple[str, bytes]) -> bytes:
    return EMPTY_DICT + MARK + b"".join(text(k) + v for k, v in pairs) + SETITEMS


def pickle_of(body: bytes) -> bytes:
    return PROTO + body + STOP


def amass_pairs() -> list[tuple[str, bytes]]:
    """An AIST++-style take's keys: what makes the file an SMPL parameter file."""
    return [
        ("smpl_poses", float_array(np.zeros((4, 72)))),
        ("smpl_trans", float_array(np.zeros((4, 3)))),
    ]


def shared_lists(depth: int, leaf: bytes, first_memo: int = 100) -> bytes:
    """``x = [x, x]`` ``depth`` deep through the memo: a few bytes a level, 2**depth
    leaves to whatever walks it."""
    out = leaf + put(first_memo) + POP
    for level in range(1, depth + 1):
        below = first_memo + level - 1
        out += EMPTY_LIST + put(first_memo + level) + MARK + get(below) + get(below) + APPENDS
        out += POP
    return out + get(first_memo + depth)


def npy_of_pickle(body: bytes) -> bytes:
    """A ``.npy`` file of a 0-d object array whose pickle is ``body`` (as np.save writes
    MDM's results.npy)."""
    header = b"{'descr': '|O', 'fortran_order': False, 'shape': (), }"
    header += b" " * (63 - len(header) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header + pickle_of(body)


def mdm_pairs(text_ops: bytes) -> list[tuple[str, bytes]]:
    motion = np.zeros((1, 22, 3, 4))
    motion[0, :, 1] = np.linspace(0, 1.6, 22)[:, None]
    return [
        ("motion", float_array(motion)),
        ("text", text_ops),
        ("lengths", float_array(np.array([4.0]))),
    ]


def joblib_wrapper_reduce(marker: Path) -> bytes:
    """joblib 1.5's hole: a NumpyArrayWrapper made by REDUCE with an object dtype, then
    BUILD {}; joblib then reads the rest of the stream with a plain pickle.load."""
    wrapper = call(
        glob("joblib.numpy_pickle", "NumpyArrayWrapper"),
        glob("numpy", "ndarray"),
        MARK + integer(1) + TUPLE,
        text("C"),
        dtype("O8", dtype_state("|", 63)),
        NEWFALSE,
        NONE,
    )
    return (
        PROTO
        + a_dict(*amass_pairs(), ("betas", wrapper + EMPTY_DICT + BUILD))
        + STOP
        + (PROTO + opens(marker) + STOP)
    )


def joblib_wrapper_slotstate(marker: Path) -> bytes:
    """The same through NEWOBJ and a BUILD (state, slotstate) pair."""
    state = a_dict(
        ("dtype", dtype("O8", dtype_state("|", 63))),
        ("shape", MARK + integer(1) + TUPLE),
        ("order", text("C")),
    )
    wrapper = glob("joblib.numpy_pickle", "NumpyArrayWrapper") + EMPTY_TUPLE + NEWOBJ
    pair = state + EMPTY_DICT + TUPLE2
    return (
        PROTO
        + a_dict(*amass_pairs(), ("betas", wrapper + pair + BUILD))
        + STOP
        + (PROTO + opens(marker) + STOP)
    )


def joblib_objects_then_code(marker: Path) -> bytes:
    """A well-formed wrapper of an object array, whose nested pickle runs code."""
    state = a_dict(
        ("subclass", glob("numpy", "ndarray")),
        ("shape", MARK + integer(1) + TUPLE),
        ("order", text("C")),
        ("dtype", dtype("O8", dtype_state("|", 63))),
        ("allow_mmap", NEWFALSE),
    )
    wrapper = glob("joblib.numpy_pickle", "NumpyArrayWrapper") + EMPTY_TUPLE + NEWOBJ
    nested = PROTO + opens(marker) + STOP
    body = PROTO + EMPTY_DICT + MARK + b"".join(text(k) + v for k, v in amass_pairs())
    return body + text("betas") + wrapper + state + BUILD + nested + SETITEMS + STOP


def object_dtype_told_plain() -> bytes:
    """An object dtype whose BUILD state says flags=0 (no objects), and an array of it
    from the file's own bytes: numpy would read those bytes as object pointers."""
    evil = array(dtype("O8", dtype_state("|", 0)), (2,), b"\x41" * 16)
    return pickle_of(a_dict(*amass_pairs(), ("betas", evil)))


def scalar_of_objects() -> bytes:
    """numpy's ``scalar(dtype, bytes)`` gadget with an object dtype."""
    evil = call(
        glob("numpy.core.multiarray", "scalar"), dtype("O8", dtype_state("|", 0)), blob(b"\x41" * 8)
    )
    return pickle_of(a_dict(*amass_pairs(), ("betas", evil)))


def gender_dag(depth: int = 30) -> bytes:
    """SMPL's ``gender`` as 2**depth shared leaves."""
    return pickle_of(a_dict(*amass_pairs(), ("gender", shared_lists(depth, text("male")))))


def mdm_text_dag(depth: int = 22) -> bytes:
    """MDM's ``text`` as 2**depth shared 1 kB strings (4 GiB to whatever joins them)."""
    return npy_of_pickle(a_dict(*mdm_pairs(shared_lists(depth, text("walks " * 170)))))


def torch_zip(data_pkl: bytes, storages: dict[str, bytes], compress: int = 0) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as archive:
        archive.writestr("take/data.pkl", data_pkl)  # torch.save stores its pickle
        archive.writestr("take/version", "3\n")
        for key, raw in storages.items():
            archive.writestr(f"take/data/{key}", raw, compress_type=compress)
    return out.getvalue()


def tensor(key: str, count: int, offset: int, size: tuple[int, ...], stride: tuple[int, ...]):
    storage_id = MARK + text("storage") + glob("torch", "FloatStorage") + text(key)
    storage_id += text("cpu") + integer(count) + TUPLE + BINPERSID
    sizes = MARK + b"".join(integer(n) for n in size) + TUPLE
    strides = MARK + b"".join(integer(n) for n in stride) + TUPLE
    hooks = call(glob("collections", "OrderedDict"))
    return call(
        glob("torch._utils", "_rebuild_tensor_v2"),
        storage_id,
        integer(offset),
        sizes,
        strides,
        NEWFALSE,
        hooks,
    )


def torch_zero_d_outside() -> bytes:
    """A 0-d tensor whose offset lies far past its 4-element storage."""
    pairs = [
        ("global_orient", tensor("0", 12, 0, (4, 3), (3, 1))),
        ("body_pose", tensor("1", 4 * 63, 0, (4, 63), (63, 1))),
        ("betas", tensor("2", 4, 1 << 20, (), ())),
    ]
    return torch_zip(
        pickle_of(a_dict(*pairs)),
        {"0": bytes(48), "1": bytes(4 * 63 * 4), "2": bytes(16)},
    )


def torch_storage_bomb() -> bytes:
    """A storage that claims 3 GiB, stored as a small deflated member."""
    count = 3 << 28  # float32s: 3 GiB
    pairs = [("global_orient", tensor("0", count, 0, (4, 3), (3, 1)))]
    return torch_zip(pickle_of(a_dict(*pairs)), {"0": bytes(4 << 20)}, zipfile.ZIP_DEFLATED)


def protocol_2_pickle() -> bytes:
    """An AIST++-layout dict as Python 3 writes it with protocol 2 (bytes through
    _codecs.encode)."""
    import pickle

    rng = np.random.default_rng(5)
    take = {
        "smpl_poses": rng.normal(0, 0.3, (10, 72)),
        "smpl_trans": rng.normal(0, 10, (10, 3)),
        "smpl_scaling": np.array([100.0]),
        "smpl_loss": 0.5,
    }
    return pickle.dumps(take, protocol=2), pickle.dumps(take, protocol=4)
