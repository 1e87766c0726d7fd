"""Read a UsdSkel Skeleton and its bound SkelAnimation into the neutral model.

Joint local transforms come from UsdSkel's own SkeletonQuery (so an animation whose joint
order differs from the skeleton's, or that animates only some joints, is mapped the way
USD itself maps it); stage units and up axis are converted to metres and +Y.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motionconv.plugin_api import Motion, ReadError, Skeleton, ops, warn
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


def _find_skeleton(stage, path: Path, wanted: str | None):
    from pxr import Sdf, UsdSkel

    if wanted:
        prim = stage.GetPrimAtPath(Sdf.Path(wanted))
        if not prim or not prim.IsA(UsdSkel.Skeleton):
            raise ReadError(path, f"no Skeleton at {wanted!r}", field="skeleton")
        return UsdSkel.Skeleton(prim)
    skeletons = [UsdSkel.Skeleton(p) for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton)]
    if not skeletons:
        raise ReadError(path, "no UsdSkel Skeleton in this stage")
    if len(skeletons) > 1:
        warn(
            f"{len(skeletons)} skeletons; reading {skeletons[0].GetPath()} (choose with "
            f"-r skeleton=PATH)",
            path,
        )
    return skeletons[0]


def read_usd(path: Path, *, skeleton: str | None) -> Motion:
    """Read ``path`` (.usda/.usdc/.usdz); options arrive validated from the option table."""
    from pxr import Tf, Usd, UsdGeom, UsdSkel

    path = Path(path)
    try:
        stage = Usd.Stage.Open(str(path))
    except Tf.ErrorException as exc:
        raise ReadError(path, f"usd-core cannot open it: {str(exc).strip()[:200]}") from None
    if stage is None:
        raise ReadError(path, "usd-core cannot open it")
    skel = _find_skeleton(stage, path, skeleton)
    cache = UsdSkel.Cache()
    query = cache.GetSkelQuery(skel)
    if not query:
        raise ReadError(
            path, f"the Skeleton {skel.GetPath()} is not valid (joints and transforms disagree?)"
        )
    joints = list(query.GetJointOrder())
    if not joints:
        raise ReadError(path, f"the Skeleton {skel.GetPath()} has no joints")
    parents = np.asarray(query.GetTopology().GetParentIndices(), dtype=np.int64)
    stored = skel.GetPrim().GetCustomDataByKey(NAMES_KEY)
    names = (
        tuple(stored)
        if stored is not None and len(stored) == len(joints)
        else tuple(from_identifier(str(j).rsplit("/", 1)[-1]) for j in joints)
    )

    rest = skel.GetRestTransformsAttr().Get()
    if rest is not None and len(rest) == len(joints):
        rest_q, rest_t, _ = _decompose(np.array(rest))
    else:
        bind = np.array(query.GetJointWorldBindTransforms())
        world_q, world_t, _ = _decompose(bind)
        rest_q, rest_t = ops.local_from_world(parents, world_q, world_t)

    anim_query = query.GetAnimQuery()
    times = list(anim_query.GetJointTransformTimeSamples()) if anim_query else []
    codes = np.array(times if times else [0.0], dtype=np.float64)
    if times:
        local = np.stack(
            [np.array(query.ComputeJointLocalTransforms(Usd.TimeCode(t))) for t in times]
        )
    else:
        local = np.array(query.ComputeJointLocalTransforms(Usd.TimeCode.Default()))[None]
    q, t, s = _decompose(local)

    # The skeleton prim's own transform places the roots.
    xf = np.array(
        UsdGeom.Xformable(skel.GetPrim()).ComputeLocalToWorldTransform(Usd.TimeCode.Default())
    )
    if not np.allclose(xf, np.eye(4)):
        xq, xt, _ = _decompose(xf)
        roots = parents < 0
        t[:, roots] = rot.quat_apply(xq, t[:, roots]) + xt
        q[:, roots] = rot.quat_multiply(xq, q[:, roots])

    tcps = stage.GetTimeCodesPerSecond() or 24.0
    stored_fps = skel.GetPrim().GetCustomDataByKey(FPS_KEY)
    step = float(np.median(np.diff(codes))) if len(codes) > 1 else 1.0
    fps = float(stored_fps) if stored_fps else tcps / step
    seconds = codes / tcps
    uniform = len(codes) < 2 or np.allclose(np.diff(codes), step, rtol=0, atol=1e-6 * step)
    meters = UsdGeom.GetStageMetersPerUnit(stage) or 0.01
    up = str(UsdGeom.GetStageUpAxis(stage))
    tip_parents = skel.GetPrim().GetCustomDataByKey(TIP_PARENTS_KEY)
    tip_offsets = skel.GetPrim().GetCustomDataByKey(TIP_OFFSETS_KEY)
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
