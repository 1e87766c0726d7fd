"""Reading pickles that nothing in them can run: one allow-list unpickler for every
pickle-bearing file (``.pkl``, joblib, ``.npy``/``.npz`` of objects, ``.pt``) and for what
an isolated reader's child sends back.

A pickle is a program for a stack machine whose instructions may name any importable
callable and call it. ``pickle.Unpickler`` runs that program with the real callables; a
``find_class`` allow-list still leaves ``BUILD`` calling ``__setstate__`` with whatever
state the file gives (a numpy dtype told it holds no objects while it does reads the
file's bytes as pointers). So this is a machine of our own (``machine``): it reads the
opcodes of protocols 0 to 5 itself, resolves a global only to a stand-in of ours
(``allowed``), builds numpy arrays, dtypes and scalars anew from checked parts
(``numpy_parts``), counts what it builds against a ``Budget``, and before it returns
measures what the result would expand to (``graph``), so a nest of shared lists is
refused before anything walks it.
"""

from __future__ import annotations

from .allowed import BASE_GLOBALS, Allowed
from .base import Pending, Refused
from .graph import Budget
from .machine import Machine, load_pickle
from .numpy_parts import is_plain_dtype

__all__ = [
    "BASE_GLOBALS",
    "Allowed",
    "Budget",
    "Machine",
    "Pending",
    "Refused",
    "is_plain_dtype",
    "load_pickle",
]
