"""Format registry: FormatSpec, options, and lookup by name, extension or content."""

from __future__ import annotations

import gzip
import importlib
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import MotionConvError, OptionError, UnknownFormatError, WriteError, flag
from .install import pip_install

SNIFF_BYTES = 8192
_TRUE = {"1", "true", "yes", "on"}
_FALSE = {"0", "false", "no", "off"}


@dataclass(frozen=True)
class Option:
    """One reader or writer option, defined once: its name, type, default, choices, range
    (``min`` and ``max`` inclusive, ``above`` an exclusive lower bound) and help text.
    Readers and writers receive validated values with the defaults filled in, and hold no
    defaults or checks of their own."""

    name: str
    type: type = str
    default: Any = None
    help: str = ""
    choices: tuple[Any, ...] | None = None
    min: float | None = None
    max: float | None = None
    above: float | None = None

    def coerce(self, value: Any, fmt: str) -> Any:
        """Convert a CLI string (or check a Python value) to this option's type."""
        if value is None:
            return None
        try:
            if self.type is bool:
                if isinstance(value, str):
                    low = value.strip().lower()
                    if low not in _TRUE | _FALSE:
                        raise ValueError(value)
                    value = low in _TRUE
                else:
                    value = bool(value)
            elif isinstance(value, str) or not isinstance(value, self.type):
                value = self.type(value)
        except (TypeError, ValueError):
            raise OptionError(
                f"{fmt} option {self.name!r} expects {self.type.__name__}, got {value!r}"
            ) from None
        if self.choices is not None and value not in self.choices:
            # Case carries no meaning in these names (zxy, CM, y): take the listed spelling.
            folded = {str(c).lower(): c for c in self.choices}
            if isinstance(value, str) and value.lower() in folded:
                return folded[value.lower()]
            raise OptionError(
                f"{fmt} option {self.name!r} must be one of "
                f"{', '.join(map(str, self.choices))}; got {value!r}"
            )
        self._check_range(value, fmt)
        return value

    def _check_range(self, value: Any, fmt: str) -> None:
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            return
        wrong = value != value or value in (float("inf"), float("-inf"))  # nan, inf
        wrong |= self.min is not None and value < self.min
        wrong |= self.max is not None and value > self.max
        wrong |= self.above is not None and value <= self.above
        if wrong:
            limits = [
                f">= {self.min:g}" if self.min is not None else "",
                f"> {self.above:g}" if self.above is not None else "",
                f"<= {self.max:g}" if self.max is not None else "",
            ]
            raise OptionError(
                f"{fmt} option {self.name!r} must be a finite number "
                f"{' and '.join(x for x in limits if x)}; got {value!r}"
            )


def _resolve(target: str | Callable | None) -> Callable | None:
    if target is None or callable(target):
        return target
    module, _, attr = target.partition(":")
    return getattr(importlib.import_module(module), attr)


@dataclass
class FormatSpec:
    """What a plugin registers: a format's name, extensions, sniffer, reader and writer.

    ``reader`` and ``writer`` may be ``"module:function"`` strings, imported only when
    the format is used, so heavy libraries load lazily. ``sniff(head: bytes) -> bool``
    looks at the first bytes of a file (gzip already undone); a file it does not recognise
    is still read by this format when its extension is one the format ``claims`` (only its
    own, such as ``.tmocap``), and otherwise never by extension. ``cannot_hold`` lists what
    the format loses, as keys of ``motionconv.losses.CHECKS`` (``"scale"``,
    ``"tracking flags"``, ``"timestamps"``, ``"joint translations"``, ``"multiple roots"``):
    a write of a motion that has any of them warns once, naming what is lost.
    """

    name: str
    extensions: tuple[str, ...]
    description: str = ""
    reader: str | Callable | None = None
    writer: str | Callable | None = None
    sniff: Callable[[bytes], bool] | None = None
    read_options: tuple[Option, ...] = ()
    write_options: tuple[Option, ...] = ()
    cannot_hold: tuple[str, ...] = ()
    extra: str | None = None  # the pip extra that installs this format's libraries
    claims: tuple[str, ...] = ()  # extensions only this format uses: read even unsniffed
    # Files inside a folder that make the folder this format's (FreeMoCap's output folder):
    # a folder holding one of them is read by this format, the reader given the folder.
    folder_files: tuple[str, ...] = ()
    # Meta keys of this format's that describe a file's layout (channel orders, units,
    # axes), not its timing: a motion retargeted onto a rig read from such a file keeps
    # the rig's, so the writer lays the output out as the rig was.
    layout_meta: tuple[str, ...] = ()
    # A format with a skeleton of its own (research layouts): the motion it writes, made
    # from the one given and the writer's options, before ``writer`` (and the loss check)
    # see it, so the report and the line after a write describe what was written.
    prepare: str | Callable | None = None
    plugin: str = field(default="", compare=False)

    def missing_library(self, path: os.PathLike | str, exc: ImportError) -> Exception:
        """The one-line error for a library this format needs but cannot import."""
        hint = f": {pip_install(self.extra)}" if self.extra else ""
        return MotionConvError(
            f"{path}: the {self.name} format needs the {exc.name or 'missing'} module{hint}"
        )

    def __post_init__(self) -> None:
        self.extensions = tuple(
            e.lower() if e.startswith(".") else "." + e.lower() for e in self.extensions
        )

    @property
    def can_read(self) -> bool:
        return self.reader is not None

    @property
    def can_write(self) -> bool:
        return self.writer is not None

    def load_reader(self) -> Callable:
        return _resolve(self.reader)

    def load_writer(self) -> Callable:
        return _resolve(self.writer)

    def prepared(self, motion: Any, options: dict[str, Any]) -> Any:
        """``motion`` as this format writes it (``prepare``), else as it is."""
        return motion if self.prepare is None else _resolve(self.prepare)(motion, **options)

    def check_options(self, given: dict[str, Any], mode: str) -> dict[str, Any]:
        """Defaults filled in, values coerced; unknown names are an OptionError."""
        specs = {o.name: o for o in (self.read_options if mode == "read" else self.write_options)}
        unknown = sorted(set(given) - set(specs))
        if unknown:
            known = ", ".join(sorted(specs)) or "none"
            raise OptionError(f"unknown {self.name} {mode} option {unknown[0]!r} (known: {known})")
        out = {name: spec.default for name, spec in specs.items()}
        for name, value in given.items():
            out[name] = specs[name].coerce(value, self.name)
        return out

    def claims_extension(self, path: os.PathLike | str) -> bool:
        """Whether the path ends with an extension this format claims as its own."""
        name = Path(path).name.lower()
        return any(name.endswith(e.lower()) for e in self.claims)

    def matches_extension(self, path: os.PathLike | str) -> int:
        """Length of the longest registered extension the path ends with (0 if none)."""
        name = Path(path).name.lower()
        return max((len(e) for e in self.extensions if name.endswith(e)), default=0)


def read_head(path: os.PathLike | str, size: int = SNIFF_BYTES) -> bytes:
    """The first bytes of a file, decompressed when it is gzip; b'' when unreadable."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(size)
        if head[:2] == b"\x1f\x8b":
            with gzip.open(path, "rb") as fh:
                head = fh.read(size)
    except (OSError, EOFError):
        return b""
    return head


class Registry:
    """All formats the loaded plugins registered, with lookups."""

    def __init__(self) -> None:
        self._formats: dict[str, FormatSpec] = {}

    def register(self, spec: FormatSpec) -> None:
        if spec.name in self._formats:
            raise ValueError(f"format {spec.name!r} is registered twice")
        self._formats[spec.name] = spec

    def all(self) -> list[FormatSpec]:
        return [self._formats[n] for n in sorted(self._formats)]

    def names(self) -> list[str]:
        return sorted(self._formats)

    def get(self, name: str) -> FormatSpec:
        try:
            return self._formats[name.lower()]
        except KeyError:
            raise UnknownFormatError(f"unknown format {name!r}", self.names()) from None

    def for_reading(self, path: os.PathLike | str, name: str | None = None) -> FormatSpec:
        """The format to read ``path`` with: explicit name, else content, else extension."""
        if name:
            return self._require(self.get(name), "read", path)
        readers = [f for f in self.all() if f.can_read]
        if Path(path).is_dir():
            return self._for_folder(Path(path))
        head = read_head(path)
        sniffed = [f for f in readers if f.sniff is not None and head and _safe_sniff(f, head)]
        if sniffed:
            sniffed.sort(key=lambda f: -f.matches_extension(path))
            return sniffed[0]
        by_ext = sorted(
            (f for f in readers if f.matches_extension(path)),
            key=lambda f: -f.matches_extension(path),
        )
        # A sniffing format is taken by extension only for extensions it claims as its own,
        # so that its reader says what is wrong with a damaged file (a bad .tmocap magic).
        by_ext = [f for f in by_ext if f.sniff is None or f.claims_extension(path)]
        if by_ext:
            return by_ext[0]
        raise UnknownFormatError(
            f"{path}: cannot tell which format this file is; "
            f"name it with "
            f"{flag('--from', 'format= (read) or from_format= (convert)')}",
            [f.name for f in readers],
        )

    def folder_reader(self, folder: Path) -> FormatSpec | None:
        """The format that reads ``folder`` (one of its ``folder_files`` is in it), if any."""
        for spec in self.all():
            if spec.can_read and any((folder / inner).is_file() for inner in spec.folder_files):
                return spec
        return None

    def _for_folder(self, folder: Path) -> FormatSpec:
        spec = self.folder_reader(folder)
        if spec is None:
            raise UnknownFormatError(f"{folder}: is a folder no format reads", [])
        return spec

    def target(self, name_or_extension: str) -> tuple[FormatSpec, str | None]:
        """A writable format named by its name (``usd``) or one of its extensions (``glb``,
        ``.usdz``), and that extension when one was given."""
        key = name_or_extension.lower().strip()
        if key in self._formats and self._formats[key].can_write:
            return self._formats[key], None
        ext = key if key.startswith(".") else "." + key
        for spec in self.all():
            if spec.can_write and ext in spec.extensions:
                return spec, ext
        writable = [f.name for f in self.all() if f.can_write]
        raise UnknownFormatError(
            f"unknown output format or extension {name_or_extension!r}", writable
        )

    def for_writing(self, path: os.PathLike | str, name: str | None = None) -> FormatSpec:
        """The format to write ``path`` in: explicit name, else extension. A named format
        refuses a path whose extension is another's (BVH text in a ``.glb``)."""
        if name:
            spec = self._require(
                self.target(name)[0] if name.lower() not in self._formats else self.get(name),
                "write",
                path,
            )
            suffix = Path(path).suffix
            if suffix and not spec.matches_extension(path):
                raise WriteError(
                    path,
                    f"the {spec.name} format writes "
                    f"{' or '.join(spec.extensions)} files, not {suffix}; "
                    f"change the extension or the format",
                )
            return spec
        writers = sorted(
            (f for f in self.all() if f.can_write and f.matches_extension(path)),
            key=lambda f: -f.matches_extension(path),
        )
        if writers:
            return writers[0]
        raise UnknownFormatError(
            f"{path}: no writer for this extension; name one with "
            f"{flag('--to', 'format= (write) or to_format= (convert)')}",
            [f.name for f in self.all() if f.can_write],
        )

    def _require(self, spec: FormatSpec, mode: str, path: os.PathLike | str) -> FormatSpec:
        if (mode == "read" and not spec.can_read) or (mode == "write" and not spec.can_write):
            able = [f.name for f in self.all() if (f.can_read if mode == "read" else f.can_write)]
            raise UnknownFormatError(f"{path}: format {spec.name!r} cannot {mode}", able)
        return spec


def _safe_sniff(spec: FormatSpec, head: bytes) -> bool:
    try:
        return bool(spec.sniff(head))
    except Exception:  # a broken sniffer must not stop the others
        return False
