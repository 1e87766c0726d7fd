"""Read a UsdSkel Skeleton and its bound SkelAnimation into the neutral model.

Joint local transforms come from UsdSkel's own SkeletonQuery (so an animation whose joint
order differs from the skeleton's, or that animates only some joints, is mapped the way
USD itself maps it); stage units and up axis are converted to metres and +Y.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from pathlib import Path

import numpy as np
from pxr import Sdf, Tf, Usd, UsdGeom, UsdSkel  # usd-core: this module loads only when USD is used

from motionconv.plugin_api import (
    Motion,
    ReadError,
    Skeleton,
    memory_cap,
    ops,
    read_isolated,
    warn,
)
from motionconv.plugin_api import rotations as rot

from .keys import FPS_KEY, NAMES_KEY, TIP_OFFSETS_KEY, TIP_PARENTS_KEY
from .names import from_identifier


def _decompose(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row-vector USD matrices (..., 4, 4) to quaternions, translations and scales."""
    col = np.swapaxes(m, -1, -2)
    linear = col[..., :3, :3]
    scale = np.linalg.norm(linear, axis=-2)
    safe = np.where(scale > 1e-12, scale, 1.0)
    return rot.matrix_to_quat(linear / safe[..., None, :]), col[..., :3, 3], scale


def _usable(skel, cache) -> tuple[object, str | None]:
    """The skeleton's query, or why it cannot be read (no joints, transforms that do not
    match the joints)."""
    query = cache.GetSkelQuery(skel)
    joints = len(skel.GetJointsAttr().Get() or [])
    if not query or not joints:
        return None, "has no joints, or joints and transforms disagree"
    for name, attr in (
        ("restTransforms", skel.GetRestTransformsAttr()),
        ("bindTransforms", skel.GetBindTransformsAttr()),
    ):
        value = attr.Get()
        if value is not None and not hasattr(value, "__len__"):
            return None, f"{name} is not a matrix array"
        if value is not None and len(value) not in (0, joints):
            return None, f"{name} holds {len(value)} transforms for {joints} joints"
    # (the field named for a mismatch is the joints list; see _find_skeleton)
    rest, bind = skel.GetRestTransformsAttr().Get(), skel.GetBindTransformsAttr().Get()
    if not (rest is not None and len(rest)) and not (bind is not None and len(bind)):
        return None, "has neither restTransforms nor bindTransforms"
    return query, None


def _find_skeleton(stage, path: Path, wanted: str | None):
    """The Skeleton to read and its query: the one named, else the first usable one (with
    a warning when others are skipped or there are several)."""
    cache = UsdSkel.Cache()
    if wanted:
        prim = stage.GetPrimAtPath(Sdf.Path(wanted))
        if not prim or not prim.IsA(UsdSkel.Skeleton):
            raise ReadError(path, f"no Skeleton at {wanted!r}", field="skeleton")
        skel = UsdSkel.Skeleton(prim)
        query, why = _usable(skel, cache)
        if query is None:
            raise ReadError(path, f"the Skeleton {why}", field=str(skel.GetPath()))
        return skel, query
    skeletons = [UsdSkel.Skeleton(p) for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton)]
    if not skeletons:
        raise ReadError(path, "no UsdSkel Skeleton in this stage")
    checked = [(s, *_usable(s, cache)) for s in skeletons]
    usable = [(s, q) for s, q, _ in checked if q is not None]
    if not usable:
        skel, _, why = checked[0]
        attr = "joints" if "transforms for" in why else "restTransforms"
        raise ReadError(path, f"the Skeleton {why}", field=f"{skel.GetPath()}.{attr}")
    skipped = [f"{s.GetPath()} ({why})" for s, q, why in checked if q is None]
    if skipped or len(usable) > 1:
        warn(
            f"reading the Skeleton {usable[0][0].GetPath()}"
            + (f"; skipped {', '.join(skipped)}" if skipped else "")
            + (f"; {len(usable)} usable (choose with -r skeleton=PATH)" if len(usable) > 1 else ""),
            path,
        )
    return usable[0]


def read_usd(path: Path, *, skeleton: str | None) -> Motion:
    """Read ``path`` (.usda/.usdc/.usdz); options arrive validated from the option table.

    usd-core's own diagnostics (printed straight to the process's stderr) are captured and
    become one warning, or the reason in the one-line error; its exceptions, and data of
    the wrong types that only show when used, become a ReadError naming the file. A crate
    file is read in a child process (``plugin_api.read_isolated``)."""
    path = Path(path)
    if _is_crate(path):
        # A damaged crate can make usd-core fault (found by the fuzz target), and not
        # always: so usd-core never reads a crate in this process.
        return read_isolated(
            "motionconv_usd.reader:read_here",
            path,
            {"skeleton": skeleton},
            crashed="usd-core crashes or hangs reading this file (a damaged crate?)",
        )
    return read_here(path, skeleton)


def read_here(path: Path, skeleton: str | None) -> Motion:
    """The read, in this process, under the memory cap and with usd-core's diagnostics
    captured."""
    budget = max(2 << 30, 64 * path.stat().st_size)
    with _usd_diagnostics() as said, np.errstate(all="ignore"), memory_cap(budget):
        try:
            motion = _read_usd(path, skeleton)
        except MemoryError:
            raise ReadError(
                path,
                f"reading it would take more than {budget >> 20} MB: a "
                f"damaged file claiming huge arrays?",
            ) from None
        except Tf.ErrorException as exc:
            raise ReadError(path, f"usd-core: {_first_error(str(exc))}") from None
        except (TypeError, ValueError, IndexError, OverflowError) as exc:
            hint = f" (usd-core said: {said[0]})" if said else ""
            raise ReadError(
                path, f"damaged USD data: {type(exc).__name__}: {str(exc)[:120]}{hint}"
            ) from None
    if said:
        warn(f"usd-core reported {len(said)} problem(s), first: {said[0]}", path)
    return motion


def _first_error(text: str) -> str:
    """The message of usd-core's first error, without its C++ location."""
    for line in text.splitlines():
        line = line.strip()
        if line:
            return line.split(" : ", 1)[-1].strip(" '")[:200]
    return "error"


@contextlib.contextmanager
def _usd_diagnostics():
    """Capture what usd-core writes to file descriptor 2 (its warnings), as lines."""
    lines: list[str] = []
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield lines
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            for raw in sink.read(1 << 16).decode("utf-8", "replace").splitlines():
                text = raw.strip()
                if text:
                    lines.append(text.split(" -- ")[-1][:200])


def _custom(prim, key: str, kind: str, path: Path):
    """Our customData ``key`` on ``prim``, checked: "number", "strings", "ints", "numbers"."""
    value = prim.GetCustomDataByKey(key)
    if value is None:
        return None
    field = f"{prim.GetPath()} customData {key}"
    if kind == "number":
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not (np.isfinite(value) and value > 0)
        ):
            raise ReadError(
                path, f"must be a positive number, got {str(value)[:20]!r}", field=field
            )
        return float(value)
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise ReadError(path, f"must be a list, got {type(value).__name__}", field=field)
    items = list(value)
    types = {"strings": str, "ints": int, "numbers": (int, float)}[kind]
    if not all(isinstance(v, types) and not isinstance(v, bool) for v in items):
        raise ReadError(path, f"must be a list of {kind}", field=field)
    return items


def _bad_xform(prim) -> str:
    """``/Prim.xformOpOrder`` of the first prim up from ``prim`` whose op order names an op
    it does not have."""
    while prim and not prim.IsPseudoRoot():
        attr = prim.GetAttribute("xformOpOrder")
        for token in (attr.Get() or []) if attr else []:
            name = str(token)
            if name != "!resetXformStack!" and not (
                name.startswith("xformOp:") and prim.GetAttribute(name)
            ):
                return f"{prim.GetPath()}.xformOpOrder"
        prim = prim.GetParent()
    return "xformOpOrder"


def _anim_path(anim_query) -> str:
    prim = anim_query.GetPrim() if anim_query else None
    return str(prim.GetPath()) if prim else "the animation"


def _check_animation_joints(path: Path, anim_query) -> None:
    """An animation whose joints list a joint twice cannot be mapped onto the skeleton."""
    if not anim_query:
        return
    joints = [str(j) for j in (anim_query.GetJointOrder() or [])]
    if len(set(joints)) != len(joints):
        twice = next(j for j in joints if joints.count(j) > 1)
        raise ReadError(
            path,
            f"the animation lists joint {twice!r} more than once",
            field=f"{_anim_path(anim_query)}.joints",
        )


def _is_crate(path: Path) -> bool:
    """A crate (binary) file, or a package holding one."""
    if path.suffix.lower() not in (".usdc", ".usdz", ".usd"):
        return False
    if path.suffix.lower() != ".usd":
        return True
    with open(path, "rb") as fh:
        return fh.read(8) == b"PXR-USDC"  # else a text layer: its parser reports errors


def _read_usd(path: Path, skeleton: str | None) -> Motion:
    try:
        stage = Usd.Stage.Open(str(path))
    except Tf.ErrorException as exc:
        raise ReadError(path, f"usd-core cannot open it: {_first_error(str(exc))}") from None
    if stage is None:
        raise ReadError(path, "usd-core cannot open it")
    skel, query = _find_skeleton(stage, path, skeleton)
    joints = list(query.GetJointOrder())
    if not joints:
        raise ReadError(path, f"the Skeleton {skel.GetPath()} has no joints")
    parents = np.asarray(query.GetTopology().GetParentIndices(), dtype=np.int64)
    stored = _custom(skel.GetPrim(), NAMES_KEY, "strings", path)
    names = (
        tuple(stored)
        if stored is not None and len(stored) == len(joints)
        else tuple(from_identifier(str(j).rsplit("/", 1)[-1]) for j in joints)
    )
    if len(set(names)) != len(names):
        twice = next(n for n in names if names.count(n) > 1)
        where = f"{skel.GetPath()} customData {NAMES_KEY}" if stored else f"{skel.GetPath()}.joints"
        raise ReadError(path, f"joint name {twice!r} occurs more than once", field=where)

    rest = skel.GetRestTransformsAttr().Get()
    if rest is not None and len(rest) == len(joints):
        rest_q, rest_t, _ = _decompose(np.array(rest))
    else:
        bind = np.array(query.GetJointWorldBindTransforms())
        world_q, world_t, _ = _decompose(bind)
        rest_q, rest_t = ops.local_from_world(parents, world_q, world_t)
    if not (np.isfinite(rest_q).all() and np.isfinite(rest_t).all()):
        raise ReadError(
            path,
            "a rest transform holds a number that is not finite",
            field=f"{skel.GetPath()}.restTransforms",
        )

    anim_query = query.GetAnimQuery()
    _check_animation_joints(path, anim_query)
    times = list(anim_query.GetJointTransformTimeSamples()) if anim_query else []
    codes = np.array(times if times else [0.0], dtype=np.float64)
    if times:
        local = np.stack(
            [np.array(query.ComputeJointLocalTransforms(Usd.TimeCode(t))) for t in times]
        )
    else:
        local = np.array(query.ComputeJointLocalTransforms(Usd.TimeCode.Default()))[None]
    if local.ndim != 4 or local.shape[1] != len(joints):
        raise ReadError(
            path,
            f"the animation gives {local.shape[1] if local.ndim == 4 else 0} "
            f"joint transforms for {len(joints)} joints",
            field=f"{skel.GetPath()}.restTransforms",
        )
    q, t, s = _decompose(local)
    bad = ~(np.isfinite(q).all(axis=(1, 2)) & np.isfinite(t).all(axis=(1, 2)))
    if bad.any():
        frame = int(np.argmax(bad))
        raise ReadError(
            path,
            f"a joint transform at time {codes[frame]:g} holds a number "
            f"that is not finite (or overflows)",
            field=f"{_anim_path(anim_query)}.rotations (time {codes[frame]:g})",
        )

    # The skeleton prim's own transform places the roots.
    try:
        xf = np.array(
            UsdGeom.Xformable(skel.GetPrim()).ComputeLocalToWorldTransform(Usd.TimeCode.Default())
        )
    except Tf.ErrorException as exc:
        raise ReadError(
            path, f"usd-core: {_first_error(str(exc))}", field=_bad_xform(skel.GetPrim())
        ) from None
    if not np.allclose(xf, np.eye(4)):
        xq, xt, _ = _decompose(xf)
        roots = parents < 0
        t[:, roots] = rot.quat_apply(xq, t[:, roots]) + xt
        q[:, roots] = rot.quat_multiply(xq, q[:, roots])

    tcps = stage.GetTimeCodesPerSecond() or 24.0
    stored_fps = _custom(skel.GetPrim(), FPS_KEY, "number", path)
    step = float(np.median(np.diff(codes))) if len(codes) > 1 else 1.0
    fps = float(stored_fps) if stored_fps else tcps / step
    seconds = codes / tcps
    uniform = len(codes) < 2 or np.allclose(np.diff(codes), step, rtol=0, atol=1e-6 * step)
    meters = UsdGeom.GetStageMetersPerUnit(stage) or 0.01
    up = str(UsdGeom.GetStageUpAxis(stage))
    tip_parents = _custom(skel.GetPrim(), TIP_PARENTS_KEY, "ints", path)
    tip_offsets = _custom(skel.GetPrim(), TIP_OFFSETS_KEY, "numbers", path)
    tips = {}
    if (
        tip_parents is not None
        and tip_offsets is not None
        and len(tip_offsets) == 3 * len(tip_parents)
    ):
        tips = {
            "tip_parents": np.array(list(tip_parents), dtype=np.int64),
            "tip_offsets": np.array(list(tip_offsets), dtype=np.float64).reshape(-1, 3),
        }
    sk = Skeleton(
        names=names,
        parents=parents,
        rest_translations=rest_t * meters,
        rest_rotations=rest_q,
        **tips,
    )
    scales = s if np.abs(s - 1.0).max(initial=0.0) > 1e-3 else None
    motion = Motion(
        skeleton=sk,
        fps=fps,
        rotations=q,
        translations=t * meters,
        scales=scales,
        times=None if uniform else seconds,
        meta={
            "source_format": "usd",
            "units": "m",
            "usd:meters_per_unit": meters,
            "usd:up_axis": up,
            "usd:skeleton_path": str(skel.GetPath()),
            "time_offset": float(seconds[0]),
        },
    )
    if up == "Z":
        motion = ops.convert_up_axis(motion, "Z", "Y")
    return motion
