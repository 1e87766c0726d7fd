"""The machine's two base types: what a pickle asks for that is refused, and an object
that BUILD finishes."""

from __future__ import annotations

from typing import Any


class Refused(Exception):
    """What a pickle asks for that this reader will not do, or damage that shows as such
    (the message says what; the machine adds the file and the byte)."""


class Pending:
    """An object whose contents BUILD gives: ``build(state, machine)`` returns it done,
    made anew (the state is never set on anything)."""

    def build(self, state: Any, machine: Any) -> Any:
        raise NotImplementedError
