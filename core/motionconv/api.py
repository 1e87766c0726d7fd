"""The library API: read, write, convert, retarget, formats. Paths become motions here:
the layers below take Motions and Skeletons."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .errors import ModelError, MotionConvError, OptionError, ReadError, WriteError, warn
from .ground import grounding as rig_ground
from .ground.grounding import GROUND_REPORT_KEY, MONOCULAR_KEY, GroundReport
from .io.atomic import atomic_output, check_output
from .io.plugins import registry
from .io.registry import FormatSpec, Option
from .model import Motion, Skeleton
from .model.losses import losses
from .rig import retarget as rig_retarget
from .rig.mapping import Mapping, parse_mapping


def formats() -> list[FormatSpec]:
    """Every registered format, sorted by name."""
    return registry().all()


def read(path: os.PathLike | str, /, format: str | None = None, **options: Any) -> Motion:
    """Read a motion file into the neutral model (metres, +Y up)."""
    path = Path(path)
    if not path.exists():
        raise ReadError(path, "no such file")
    if path.is_dir() and registry().folder_reader(path) is None:
        raise ReadError(path, "is a folder, not a file")
    spec = registry().for_reading(path, format)
    opts = spec.check_options(options, "read")
    try:
        motion = spec.load_reader()(path, **opts)
    except ModelError as exc:  # a reader's arrays the model refuses: name the file
        raise ReadError(path, f"does not make a valid motion: {exc}") from exc
    except MotionConvError:
        raise
    except ImportError as exc:  # an optional library this format needs
        raise spec.missing_library(path, exc) from exc
    except (OSError, UnicodeError, EOFError) as exc:
        raise ReadError(path, f"cannot read: {exc}") from exc
    except MemoryError:  # a reader asked for more than the machine has: still one line
        raise ReadError(path, "does not fit in memory (is the file damaged?)") from None
    motion.meta.setdefault("source_format", spec.name)
    motion.meta.setdefault("source_path", str(path))
    return motion


# Write options every format takes: the motion is put on another skeleton first.
RIG_OPTIONS = (
    Option(
        "rig", str, help="retarget onto the skeleton in this file (FBX, BVH, glTF or USD) first"
    ),
    Option("rig_map", str, help="with rig: a mapping file (ROLE_OR_JOINT = TARGET_JOINT lines)"),
    Option(
        "ik",
        bool,
        True,
        "with rig: keep planted feet planted (leg IK, the hips' height); off: bone "
        "directions alone",
    ),
)
_RIG_NAMES = tuple(o.name for o in RIG_OPTIONS)
_IK = RIG_OPTIONS[-1]
GROUND_MODES = ("auto", "monocular", "on", "off")
GROUND_OPTION = Option(
    "ground",
    str,
    "off",
    "stand the figure on the floor first (planted feet held): auto grounds monocular "
    "captures (ARKit's) as monocular and leaves other takes; monocular treats any take as a "
    "one-camera capture (video mocap, pose estimators); on grounds any take as a studio take "
    "(its own floor kept); off none; the command line's default is auto",
    GROUND_MODES,
)
# What every writer takes, beside its format's own options.
EVERY_WRITER = RIG_OPTIONS + (GROUND_OPTION,)


def ground(motion: Motion, mode: str = "on") -> tuple[Motion, GroundReport]:
    """``motion`` standing on the floor, and a report of what was done (docs/arkit.md).

    A foot bears weight where it is still across the floor and lowest; there the sole goes
    on the floor, between such contacts the correction is interpolated (a jump keeps its
    height), and a planted foot stays where it landed (the root moves where the feet
    agree, two-bone leg IK where they do not). A monocular take is put on y = 0, its
    height corrected frame by frame and its path across the floor solved once over the take
    so that planted feet hold without a step; a studio
    take keeps its own floor and only what strays from it is corrected. ``mode``:

    - ``auto``: monocular captures (``meta["capture:monocular"]``, which the ARKit reader
      sets) as monocular; any other take is left as it is;
    - ``monocular``: any take as a one-camera capture (a video mocap app's or a pose
      estimator's BVH or FBX, which no reader can tell from a studio take);
    - ``on``: a take marked monocular as monocular, any other as a studio take;
    - ``off``: the motion as it is.
    """
    mode = GROUND_OPTION.coerce(mode, "ground")
    monocular = mode == "monocular" or bool(motion.meta.get(MONOCULAR_KEY))
    if mode == "off" or (mode == "auto" and not monocular):
        return motion, GroundReport(skipped="not asked" if mode == "off" else "not monocular")
    grounded, report = rig_ground.ground(motion, 0.0 if monocular else None)
    if report.skipped:  # asked for and not done: said, never silent
        warn(f"{report.line()}; the motion is written as it is", motion.meta.get("source_path"))
    return grounded, report


def split_rig_options(options: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(rig options, the format's own options); the rig files are checked to exist, so
    a typo fails before a long input is read."""
    rig = {k: v for k, v in options.items() if k in _RIG_NAMES and v is not None}
    own = {k: v for k, v in options.items() if k not in _RIG_NAMES}
    for needs in ("rig_map", "ik"):
        if needs in rig and "rig" not in rig:
            raise OptionError(f"{needs} needs rig (the file holding the target skeleton)")
    if "ik" in rig:
        rig["ik"] = _IK.coerce(rig["ik"], "rig")
    for name, value in rig.items():
        if name == "ik":
            continue
        if not isinstance(value, (str, os.PathLike)):
            continue
        if Path(value).is_dir():
            raise ReadError(Path(value), f"is a folder, not a file (given as {name})")
        if not Path(value).is_file():
            raise ReadError(Path(value), f"no such file (given as {name})")
    return rig, own


def _rig_inputs(rig_options: dict[str, Any]) -> tuple[Path, ...]:
    """The rig's files: inputs too, never to be overwritten by the output."""
    files = (v for k, v in rig_options.items() if k != "ik")
    return tuple(Path(v) for v in files if isinstance(v, (str, os.PathLike)))


def load_rig_options(
    rig_options: dict[str, Any], read_options: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The rig read (it is small; ``read_options`` for its reader), so a rig that is not
    one fails before a long input is read; a mapping file is read with it."""
    if not rig_options or not isinstance(rig_options["rig"], (str, os.PathLike)):
        return rig_options
    loaded = dict(rig_options, rig=read(rig_options["rig"], **(read_options or {})))
    if isinstance(loaded.get("rig_map"), (str, os.PathLike)):
        loaded["rig_map"] = read_mapping(loaded["rig_map"])
    return loaded


def read_mapping(path: os.PathLike | str) -> Mapping:
    """A mapping file (``ROLE_OR_JOINT = TARGET_JOINT`` lines, or a JSON object)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeError) as exc:
        raise MotionConvError(f"{path}: cannot read the mapping file: {exc}") from None
    return parse_mapping(text, path)


Rig = Skeleton | Motion | str | os.PathLike
MappingLike = Mapping | dict | str | os.PathLike | None


def retarget(motion: Motion, rig: Rig, mapping: MappingLike = None, ik: bool = True) -> Motion:
    """``motion`` on the rig's skeleton (a Skeleton, a Motion, or a file holding one).

    The result has the rig's joints, names, hierarchy, rest pose and bone lengths, the
    layout its file's format keeps (BVH channel orders and units), and the source's
    motion; ``result.meta["retarget:report"]`` says which roles were mapped. ``mapping``:
    a mapping file, or a dict of ``ROLE_OR_JOINT: TARGET_JOINT``. ``ik``: keep the
    source's planted feet planted (docs/retarget.md); False gives bone directions alone.
    """
    name = None
    if isinstance(rig, (str, os.PathLike)):
        name, rig = str(rig), read(rig)
    if isinstance(mapping, (str, os.PathLike)):
        mapping = read_mapping(mapping)
    out = rig_retarget.retarget(motion, rig, mapping, target_name=name, ik=ik)
    if not isinstance(rig, Motion):
        return out
    # What the rig's format says describes its file's layout, not its timing, is kept.
    fmt = rig.meta.get("source_format")
    keys = registry().get(fmt).layout_meta if fmt in registry().names() else ()
    return out.replace(meta={**out.meta, **{k: rig.meta[k] for k in keys if k in rig.meta}})


def _retargeted(motion: Motion, rig_options: dict[str, Any]) -> Motion:
    if not rig_options:
        return motion
    return retarget(
        motion, rig_options["rig"], rig_options.get("rig_map"), rig_options.get("ik", True)
    )


def _prepared(motion: Motion, mode: str, rig_options: dict[str, Any]) -> Motion:
    """Grounded (``mode``), then retargeted: the target inherits clean plants; the
    grounding's report goes along."""
    grounded, _ = ground(motion, mode)
    out = _retargeted(grounded, rig_options)
    report = grounded.meta.get(GROUND_REPORT_KEY)
    if report and GROUND_REPORT_KEY not in out.meta:
        out = out.replace(meta={**out.meta, GROUND_REPORT_KEY: report})
    return out


def _ground_mode(options: dict[str, Any]) -> str:
    """The ``ground`` option taken out of ``options`` (checked), ``off`` when absent."""
    value = options.pop("ground", None)
    return "off" if value is None else GROUND_OPTION.coerce(value, "write")


def write(
    motion: Motion,
    path: os.PathLike | str,
    format: str | None = None,
    *,
    force: bool = False,
    inputs: tuple[os.PathLike | str, ...] = (),
    **options: Any,
) -> Path:
    """Write a motion atomically. Like ``convert`` (and the command line), an existing file
    is kept unless ``force=True``. ``rig=FILE`` (and ``rig_map=FILE``) retarget the motion
    onto that file's skeleton first (``motionconv.retarget``); ``ground=auto|on`` grounds
    it before that (``motionconv.ground``)."""
    return _write(motion, Path(path), format, force, inputs, options)[0]


def _write(
    motion: Motion,
    path: Path,
    format: str | None,
    force: bool,
    inputs: tuple[os.PathLike | str, ...],
    options: dict[str, Any],
) -> tuple[Path, Motion]:
    """``write``, returning the motion written too (grounded, retargeted, and made the
    format's own where it has a skeleton of its own)."""
    spec = registry().for_writing(path, format)
    rig_options, own = split_rig_options(options)
    mode = _ground_mode(own)
    opts = spec.check_options(own, "write")
    inputs = tuple(Path(p) for p in inputs) + _rig_inputs(rig_options)
    check_output(path, force=force, inputs=inputs)
    motion = _prepared(motion, mode, rig_options)
    try:
        motion = spec.prepared(motion, opts)
    except ImportError as exc:
        raise spec.missing_library(path, exc) from exc
    lost = losses(motion, spec.cannot_hold)
    if lost:
        warn(f"{spec.name} cannot hold {'; '.join(lost)}: not written", path)
    try:
        writer = spec.load_writer()
    except ImportError as exc:
        raise spec.missing_library(path, exc) from exc
    try:
        with atomic_output(path) as out:  # the one writer contract: writer(motion, out, ...)
            writer(motion, out, **opts)
    except ModelError as exc:  # the model refused what the writer derived: name the output
        raise WriteError(path, f"cannot be written: {exc}") from exc
    except MotionConvError:
        raise
    except ImportError as exc:
        raise spec.missing_library(path, exc) from exc
    except OSError as exc:
        raise WriteError(path, f"cannot write: {exc}") from exc
    return path, motion


def convert(
    src: os.PathLike | str,
    dst: os.PathLike | str,
    *,
    from_format: str | None = None,
    to_format: str | None = None,
    read_options: dict[str, Any] | None = None,
    write_options: dict[str, Any] | None = None,
    force: bool = False,
    rig_read_options: dict[str, Any] | None = None,
) -> Motion:
    """Read ``src`` and write ``dst``; returns the motion that was written (retargeted,
    when the write options name a ``rig``, read with ``rig_read_options``)."""
    dst_path = Path(dst)
    # Fail on the output (and the rig's files) before reading a possibly long input.
    spec = check_write(
        dst_path, to_format, force=force, inputs=(Path(src),), **(write_options or {})
    )
    rig_options, own = split_rig_options(write_options or {})
    mode = _ground_mode(own)
    rig_options = load_rig_options(rig_options, rig_read_options)
    motion = _prepared(read(src, from_format, **(read_options or {})), mode, rig_options)
    return _write(motion, dst_path, spec.name, force, (Path(src),), own)[1]


def check_write(
    path: os.PathLike | str,
    format: str | None = None,
    *,
    force: bool = False,
    inputs: tuple[os.PathLike | str, ...] = (),
    **options: Any,
) -> FormatSpec:
    """Everything ``write`` would refuse, checked before there is a motion to write: the
    format, its options (``ground``, ``rig`` and the writer's own), the rig's files and
    the output (which ``force`` allows to be replaced, and which must not be one of
    ``inputs``). A take that can only be had once (a live stream) is checked so before it
    is recorded; returns the writer's format."""
    path = Path(path)
    spec = registry().for_writing(path, format)
    rig_options, own = split_rig_options(dict(options))
    _ground_mode(own)
    spec.check_options(own, "write")
    check_output(
        path, force=force, inputs=tuple(Path(p) for p in inputs) + _rig_inputs(rig_options)
    )
    return spec
