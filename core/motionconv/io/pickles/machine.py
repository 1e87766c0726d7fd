"""The pickle machine: protocols 0 to 5, read opcode by opcode from bytes in memory.

Every opcode that builds a Python object builds it here from the file's bytes (numbers,
strings, bytes, lists, tuples, dicts, sets); a global resolves only through the
``globals`` given (``Allowed`` stand-ins), REDUCE and NEWOBJ call only their checked
functions, BUILD only finishes a ``Pending`` of ours, and a persistent id goes only to the
``persistent_load`` given. Classes (INST, OBJ), the extension registry and out-of-band
buffers are refused. Every length is checked against the bytes that are left before it is
read, so nothing is allocated for what a file merely claims.
"""

from __future__ import annotations

import codecs
import struct
from collections.abc import Callable, Mapping
from os import PathLike
from typing import Any

from ...errors import ReadError
from . import graph
from .allowed import BASE_GLOBALS, Allowed
from .base import Pending, Refused
from .graph import Budget

RENAMED = {"__builtin__": "builtins", "copy_reg": "copyreg"}  # Python 2's module names
LONGEST_INT = 1024  # bytes of one LONG4: a damaged length, not a number
NEEDS = {
    "joblib": "a joblib container",
    "torch": "a PyTorch container (.pt)",
    "chumpy": "a chumpy model (the original SMPL .pkl; use its .npz)",
    "scipy": "a scipy object (a sparse matrix: save it as an array)",
}
_LEN = {"<B": 1, "<H": 2, "<i": 4, "<I": 4, "<Q": 8}


class Machine:
    """One pickle's run (``load``); ``take`` and ``nested`` serve a ``Pending`` that
    reads raw bytes or a further pickle from the stream after its BUILD (joblib)."""

    def __init__(
        self,
        data: bytes,
        pos: int = 0,
        *,
        globals: Mapping[tuple[str, str], Allowed] = BASE_GLOBALS,
        persistent_load: Callable[[Any], Any] | None = None,
        budget: Budget | None = None,
    ) -> None:
        self.data, self.pos = data, pos
        self.globals, self.persistent_load = globals, persistent_load
        self.budget = budget or Budget()
        self.stack: list[Any] = []
        self.marks: list[list[Any]] = []
        self.memo: dict[int, Any] = {}
        self.pending_slots: dict[int, list[int]] = {}  # id of a Pending -> its memo slots

    # ---- reading the stream -----------------------------------------------------------
    def take(self, count: int) -> bytes:
        """The next ``count`` bytes of the stream, refused if fewer are left."""
        if count < 0 or count > len(self.data) - self.pos:
            raise Refused(f"it claims {count:,} bytes where {len(self.data) - self.pos:,} are left")
        start = self.pos
        self.pos += count
        return self.data[start : self.pos]

    def _unpack(self, fmt: str) -> int:
        return struct.unpack(fmt, self.take(_LEN[fmt]))[0]

    def _line(self) -> bytes:
        end = self.data.find(b"\n", self.pos)
        if end < 0:
            raise Refused("a line that never ends")
        line = self.data[self.pos : end]
        self.pos = end + 1
        return line

    def nested(self) -> Any:
        """A further whole pickle from here in the stream (joblib's array of objects),
        read by a machine of the same globals and budget."""
        inner = Machine(
            self.data,
            self.pos,
            globals=self.globals,
            persistent_load=self.persistent_load,
            budget=self.budget,
        )
        value = inner.run()
        self.pos = inner.pos
        return value

    # ---- the stack --------------------------------------------------------------------
    def push(self, value: Any) -> None:
        self.stack.append(value)

    def pop(self) -> Any:
        if not self.stack:
            raise Refused("an opcode finds the stack empty")
        return self.stack.pop()

    def top(self) -> Any:
        if not self.stack:
            raise Refused("an opcode finds the stack empty")
        return self.stack[-1]

    def pop_mark(self) -> list[Any]:
        if not self.marks:
            raise Refused("an opcode finds no MARK")
        items, self.stack = self.stack, self.marks.pop()
        return items

    def run(self) -> Any:
        """Run opcodes to STOP; the value STOP leaves."""
        data, dispatch = self.data, _DISPATCH
        spent = 0
        while True:
            if self.pos >= len(data):
                raise Refused("it ends before its STOP opcode")
            code = data[self.pos]
            self.pos += 1
            handler = dispatch.get(code)
            if handler is None:
                raise Refused(f"an unknown opcode 0x{code:02x}")
            spent += 1
            if spent >= 4096:
                self.budget.spend(spent)
                spent = 0
            if handler(self) is _STOP:
                self.budget.spend(spent)
                return self.pop()

    # ---- globals and calls ------------------------------------------------------------
    def find(self, module: str, name: str) -> Allowed:
        module = RENAMED.get(module, module)
        allowed = self.globals.get((module, name))
        if allowed is not None:
            return allowed
        library = module.split(".")[0]
        why = f": {NEEDS[library]}" if library in NEEDS else ""
        raise Refused(
            f"refused to unpickle {module}.{name} (a pickle may only hold arrays, dicts, "
            f"lists, strings and numbers here; loading it would run its code){why}"
        )

    def build(self) -> None:
        state = self.pop()
        target = self.top()
        if not isinstance(target, Pending):
            raise Refused(f"BUILD on a {type(target).__name__} (only our own arrays and dtypes)")
        done = target.build(state, self)
        self.stack[-1] = done
        for index in self.pending_slots.pop(id(target), ()):  # later references see it done
            if self.memo.get(index) is target:
                self.memo[index] = done


_STOP = object()


def _op(table: dict[int, Callable[[Machine], Any]], code: bytes):
    def register(fn: Callable[[Machine], Any]) -> Callable[[Machine], Any]:
        table[code[0]] = fn
        return fn

    return register


_DISPATCH: dict[int, Callable[[Machine], Any]] = {}


def _define_opcodes(op) -> None:  # noqa: C901 (one small function per opcode)
    def const(code: bytes, value: Any) -> None:
        op(code)(lambda m: m.stack.append(value))

    const(b"N", None)
    const(b"\x88", True)
    const(b"\x89", False)
    op(b".")(lambda m: _STOP)
    op(b"\x80")(lambda m: _protocol(m, m.take(1)[0]))
    op(b"\x95")(lambda m: m.take(8) and None)  # FRAME: a length hint
    op(b"(")(lambda m: (m.marks.append(m.stack), setattr(m, "stack", [])))
    op(b"0")(lambda m: m.pop())
    op(b"1")(lambda m: m.pop_mark())
    op(b"2")(lambda m: m.stack.append(m.top()))
    # numbers
    op(b"I")(lambda m: m.stack.append(_int_line(m._line())))
    op(b"L")(lambda m: m.stack.append(int(m._line().rstrip(b"L"))))
    op(b"F")(lambda m: m.stack.append(float(m._line())))
    op(b"J")(lambda m: m.stack.append(m._unpack("<i")))
    op(b"K")(lambda m: m.stack.append(m.take(1)[0]))
    op(b"M")(lambda m: m.stack.append(m._unpack("<H")))
    op(b"G")(lambda m: m.stack.append(struct.unpack(">d", m.take(8))[0]))
    op(b"\x8a")(
        lambda m: m.stack.append(int.from_bytes(m.take(m.take(1)[0]), "little", signed=True))
    )
    op(b"\x8b")(lambda m: m.stack.append(_long4(m)))
    # strings and bytes
    op(b"S")(lambda m: m.stack.append(_quoted(m._line()).decode("latin1")))
    op(b"T")(lambda m: m.stack.append(m.take(m._unpack("<i")).decode("latin1")))
    op(b"U")(lambda m: m.stack.append(m.take(m.take(1)[0]).decode("latin1")))
    op(b"V")(lambda m: m.stack.append(m._line().decode("raw-unicode-escape")))
    op(b"X")(lambda m: m.stack.append(_text(m.take(m._unpack("<I")))))
    op(b"\x8c")(lambda m: m.stack.append(_text(m.take(m.take(1)[0]))))
    op(b"\x8d")(lambda m: m.stack.append(_text(m.take(m._unpack("<Q")))))
    op(b"B")(lambda m: m.stack.append(m.take(m._unpack("<I"))))
    op(b"C")(lambda m: m.stack.append(m.take(m.take(1)[0])))
    op(b"\x8e")(lambda m: m.stack.append(m.take(m._unpack("<Q"))))
    op(b"\x96")(lambda m: m.stack.append(bytearray(m.take(m._unpack("<Q")))))
    op(b"\x98")(
        lambda m: m.stack.append(bytes(m.pop())) if isinstance(m.top(), bytearray) else None
    )
    # containers
    op(b"]")(lambda m: m.stack.append([]))
    op(b"l")(lambda m: m.push(m.pop_mark()))
    op(b")")(lambda m: m.stack.append(()))
    op(b"t")(lambda m: m.push(tuple(m.pop_mark())))
    op(b"\x85")(lambda m: m.stack.append((m.pop(),)))
    op(b"\x86")(lambda m: m.stack.append(tuple(reversed((m.pop(), m.pop())))))
    op(b"\x87")(lambda m: m.stack.append(tuple(reversed((m.pop(), m.pop(), m.pop())))))
    op(b"}")(lambda m: m.stack.append({}))
    op(b"d")(lambda m: m.push(_pairs({}, m.pop_mark())))
    op(b"\x8f")(lambda m: m.stack.append(set()))
    op(b"\x91")(lambda m: m.push(frozenset(map(graph.key, m.pop_mark()))))
    op(b"a")(lambda m: (lambda item: _list(m).append(item))(m.pop()))
    op(b"e")(lambda m: (lambda items: _list(m).extend(items))(m.pop_mark()))
    op(b"s")(lambda m: _setitem(m))
    op(b"u")(lambda m: (lambda items: _pairs(_dict(m), items))(m.pop_mark()))
    op(b"\x90")(lambda m: (lambda items: _set(m).update(map(graph.key, items)))(m.pop_mark()))
    # the memo
    op(b"p")(lambda m: _put(m, int(m._line())))
    op(b"q")(lambda m: _put(m, m.take(1)[0]))
    op(b"r")(lambda m: _put(m, m._unpack("<I")))
    op(b"\x94")(lambda m: _put(m, len(m.memo)))
    op(b"g")(lambda m: _get(m, int(m._line())))
    op(b"h")(lambda m: _get(m, m.take(1)[0]))
    op(b"j")(lambda m: _get(m, m._unpack("<I")))
    # globals, calls, objects
    op(b"c")(lambda m: m.stack.append(m.find(m._line().decode("utf-8"), m._line().decode("utf-8"))))
    op(b"\x93")(lambda m: _stack_global(m))
    op(b"R")(lambda m: _reduce(m))
    op(b"\x81")(lambda m: _newobj(m, m.pop()))
    op(b"\x92")(lambda m: _newobj(m, _no_kwargs(m.pop()) or m.pop()))
    op(b"b")(lambda m: m.build())
    op(b"P")(lambda m: m.stack.append(_persistent(m, m._line().decode("ascii"))))
    op(b"Q")(lambda m: m.stack.append(_persistent(m, m.pop())))
    for code, what in (
        (b"i", "a class instance (INST)"),
        (b"o", "a class instance (OBJ)"),
        (b"\x82", "the extension registry"),
        (b"\x83", "the extension registry"),
        (b"\x84", "the extension registry"),
        (b"\x97", "an out-of-band buffer"),
    ):
        op(code)(lambda m, what=what: _refuse(f"refused to unpickle {what}"))


def _refuse(message: str) -> None:
    raise Refused(message)


def _protocol(m: Machine, version: int) -> None:
    if version > 5:
        raise Refused(f"pickle protocol {version} (0 to 5 are read)")


def _int_line(line: bytes) -> Any:
    if line == b"00":
        return False
    if line == b"01":
        return True
    return int(line)


def _long(raw: bytes) -> int:
    return int.from_bytes(raw, "little", signed=True)


def _long4(m: Machine) -> int:
    count = m._unpack("<i")
    if count < 0 or count > LONGEST_INT:
        raise Refused(f"an integer of {count} bytes")
    return _long(m.take(count))


def _readonly(m: Machine) -> None:
    if isinstance(m.top(), bytearray):
        m.stack[-1] = bytes(m.stack[-1])


def _quoted(line: bytes) -> bytes:
    line = line.rstrip()
    if len(line) < 2 or line[:1] != line[-1:] or line[:1] not in (b"'", b'"'):
        raise Refused("a STRING opcode whose text is not quoted")
    return codecs.escape_decode(line[1:-1])[0]


def _text(raw: bytes) -> str:
    return str(raw, "utf-8", "surrogatepass")


def _list(m: Machine) -> list:
    target = m.top()
    if not isinstance(target, list):
        raise Refused(f"APPEND to a {type(target).__name__}")
    return target


def _dict(m: Machine) -> dict:
    target = m.top()
    if not isinstance(target, dict):
        raise Refused(f"SETITEM on a {type(target).__name__}")
    return target


def _set(m: Machine) -> set:
    target = m.top()
    if not isinstance(target, set):
        raise Refused(f"ADDITEMS to a {type(target).__name__}")
    return target


def _pairs(target: dict, items: list[Any]) -> dict:
    if len(items) % 2:
        raise Refused("a dict of an odd number of keys and values")
    for i in range(0, len(items), 2):
        target[graph.key(items[i])] = items[i + 1]
    return target


def _setitem(m: Machine) -> None:
    value, key = m.pop(), m.pop()
    _dict(m)[graph.key(key)] = value


def _put(m: Machine, index: int) -> None:
    if index < 0:
        raise Refused("a negative memo index")
    value = m.memo[index] = m.top()
    if isinstance(value, Pending):
        m.pending_slots.setdefault(id(value), []).append(index)


def _get(m: Machine, index: int) -> None:
    if index not in m.memo:
        raise Refused(f"a memo reference to {index}, never stored")
    m.stack.append(m.memo[index])


def _stack_global(m: Machine) -> None:
    name, module = m.pop(), m.pop()
    if not (isinstance(name, str) and isinstance(module, str)):
        raise Refused("STACK_GLOBAL of names that are not strings")
    m.stack.append(m.find(module, name))


def _callable(value: Any, kind: str) -> Callable[..., Any]:
    fn = getattr(value, kind, None) if isinstance(value, Allowed) else None
    if fn is None:
        what = value.name if isinstance(value, Allowed) else type(value).__name__
        raise Refused(f"refused to unpickle a {kind.upper()} of {what}")
    return fn


def _reduce(m: Machine) -> None:
    args = m.pop()
    fn = _callable(m.top(), "reduce")
    if not isinstance(args, tuple):
        raise Refused("REDUCE with arguments that are not a tuple")
    m.stack[-1] = fn(*args)


def _newobj(m: Machine, args: Any) -> None:
    fn = _callable(m.pop(), "newobj")
    if not isinstance(args, tuple):
        raise Refused("NEWOBJ with arguments that are not a tuple")
    m.stack.append(fn(*args))


def _no_kwargs(kwargs: Any) -> None:
    if kwargs:
        raise Refused("NEWOBJ_EX with keyword arguments")


def _persistent(m: Machine, pid: Any) -> Any:
    if m.persistent_load is None:
        raise Refused(f"a persistent id ({pid!r:.40}): not a container that has them")
    return m.persistent_load(pid)


_define_opcodes(lambda code: _op(_DISPATCH, code))


def load_pickle(
    data: bytes,
    origin: PathLike | str | None,
    *,
    pos: int = 0,
    globals: Mapping[tuple[str, str], Allowed] = BASE_GLOBALS,
    persistent_load: Callable[[Any], Any] | None = None,
    budget: Budget | None = None,
    what: str = "pickle",
) -> Any:
    """The object the pickle at ``data[pos:]`` holds, built by the allow-list machine
    (the package's docstring) and checked whole (``graph.check``). Anything refused or
    damaged is one ReadError naming ``origin``, ``what`` was read and the byte."""
    machine = Machine(data, pos, globals=globals, persistent_load=persistent_load, budget=budget)
    try:
        value = machine.run()
        graph.check(value, machine.budget)
    except ReadError:
        raise
    except Refused as exc:
        raise ReadError(origin, f"{what}, byte {machine.pos}: {exc}") from None
    except RecursionError:
        raise ReadError(origin, f"{what}, byte {machine.pos}: nested too deep") from None
    except Exception as exc:  # noqa: BLE001 (only our own code ran: any failure is damage)
        raise ReadError(
            origin,
            f"{what} is damaged, byte {machine.pos}: {type(exc).__name__}: {str(exc)[:120]}",
        ) from None
    return value
