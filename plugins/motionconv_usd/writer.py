"""Write the neutral model as a UsdSkel stage (.usda, .usdc, or an ARKit .usdz package).

Layout: a SkelRoot (the default prim) holding a Skeleton with rest (local) and bind
(world) transforms, a SkelAnimation bound by ``skel:animationSource`` with translations,
rotations and scales at every time code (USD ignores an animation missing any of the
three), and optionally a rigidly skinned bone mesh so viewers show a moving figure.
Arrays reach USD through ``Vt.*Array.FromNumpy`` inside one ``Sdf.ChangeBlock``.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
import zipfile
from pathlib import Path

import numpy as np
from pxr import (  # usd-core: this module loads only when USD is used
    Gf,
    Sdf,
    Tf,
    Usd,
    UsdGeom,
    UsdSkel,
    UsdUtils,
    Vt,
)

from motionconv.plugin_api import Motion, WriteError, bone_mesh, ops, warn
from motionconv.plugin_api import rotations as rot

from .keys import FPS_KEY, NAMES_KEY, TIP_OFFSETS_KEY, TIP_PARENTS_KEY
from .names import unique_identifiers


def _usd_matrices(q: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Row-vector USD matrices (..., 4, 4) of ``T @ R`` (translation in the last row)."""
    return np.swapaxes(rot.transform_matrices(q, t), -1, -2)


def joint_paths(motion: Motion) -> list[str]:
    """USD joint paths (``Hips/Spine/Neck``) from the hierarchy and identifier names."""
    sk = motion.skeleton
    idents = unique_identifiers(sk.names)
    paths: list[str] = []
    for j, p in enumerate(sk.parents):
        paths.append(idents[j] if p < 0 else f"{paths[p]}/{idents[j]}")
    return paths


ROOT_NAME = "Character"


def build_stage(motion: Motion, *, units: str, mesh: bool, root_name: str = ROOT_NAME):
    """An in-memory stage holding the motion."""
    scale = 1.0 / ops.UNIT_METRES[units]
    sk = motion.skeleton
    frames = motion.frame_count
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, ops.UNIT_METRES[units])
    stage.SetTimeCodesPerSecond(motion.fps)
    stage.SetFramesPerSecond(motion.fps)
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(max(frames - 1, 0))

    root = UsdSkel.Root.Define(stage, f"/{root_name}")
    stage.SetDefaultPrim(root.GetPrim())
    skel = UsdSkel.Skeleton.Define(stage, f"/{root_name}/Skeleton")
    anim = UsdSkel.Animation.Define(stage, f"/{root_name}/Skeleton/Animation")
    paths = joint_paths(motion)
    tokens = Vt.TokenArray(paths)
    rest_world_r, rest_world_p = ops.rest_world(sk)
    translations = np.multiply(motion.translations, scale, dtype=np.float32)
    rotations = rot.make_quaternions_continuous(motion.rotations, dtype=np.float32)
    # Scales that never change are one default value (UsdSkel reads it at every time).
    animated_scales = (
        motion.scales is not None
        and frames > 1
        and np.abs(motion.scales - motion.scales[:1]).max() > 1e-9
    )
    scales = (
        motion.scales
        if animated_scales
        else motion.scales[:1]
        if motion.scales is not None
        else np.ones((1, sk.joint_count, 3))
    ).astype(np.float16)
    # Prims and attributes are created through Usd first; the bulk of the data (one array
    # per time code) is then authored inside a single Sdf.ChangeBlock.
    skel.CreateJointsAttr(tokens)
    skel.CreateJointNamesAttr(Vt.TokenArray([p.rsplit("/", 1)[-1] for p in paths]))
    rest_attr = skel.CreateRestTransformsAttr()
    bind_attr = skel.CreateBindTransformsAttr()
    skel.GetPrim().SetCustomDataByKey(NAMES_KEY, Vt.StringArray(list(sk.names)))
    skel.GetPrim().SetCustomDataByKey(FPS_KEY, float(motion.fps))
    if sk.tip_parents.size:
        skel.GetPrim().SetCustomDataByKey(TIP_PARENTS_KEY, Vt.IntArray(sk.tip_parents.tolist()))
        skel.GetPrim().SetCustomDataByKey(
            TIP_OFFSETS_KEY, Vt.DoubleArray(sk.tip_offsets.ravel().tolist())
        )
    anim.CreateJointsAttr(tokens)
    t_attr = anim.CreateTranslationsAttr()
    r_attr = anim.CreateRotationsAttr()
    s_attr = anim.CreateScalesAttr()
    binding = UsdSkel.BindingAPI.Apply(skel.GetPrim())
    binding.CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    if mesh:
        _add_mesh(stage, root_name, skel, sk, scale, (rest_world_r, rest_world_p))
    extent = _extent(motion, scale)
    root.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*extent[0]), Gf.Vec3f(*extent[1])]))
    with Sdf.ChangeBlock():
        rest_attr.Set(
            Vt.Matrix4dArray.FromNumpy(
                _usd_matrices(sk.rest_rotations, sk.rest_translations * scale)
            )
        )
        bind_attr.Set(Vt.Matrix4dArray.FromNumpy(_usd_matrices(rest_world_r, rest_world_p * scale)))
        # USD holds one array per time sample, so one call per frame and attribute is
        # the floor: the layer's own SetTimeSample costs half of UsdAttribute.Set, and
        # slicing one Vt array of all frames is cheaper than an array per frame.
        layer = stage.GetRootLayer()
        sampled = [(t_attr, translations, Vt.Vec3fArray), (r_attr, rotations, Vt.QuatfArray)]
        if animated_scales:
            sampled.append((s_attr, scales, Vt.Vec3hArray))
        else:
            s_attr.Set(Vt.Vec3hArray.FromNumpy(scales[0]))
        count = sk.joint_count
        set_sample = layer.SetTimeSample
        for attr, values, array in sampled:
            path = attr.GetPath()
            every = array.FromNumpy(values.reshape(-1, values.shape[-1]))
            for f, sample in enumerate([every[f * count : (f + 1) * count] for f in range(frames)]):
                set_sample(path, f, sample)
    return stage


def _extent(motion: Motion, scale: float) -> np.ndarray:
    """A box that holds every joint at every frame, without forward kinematics: the roots'
    path grown by the longest chain of (largest) bone lengths below a root."""
    sk = motion.skeleton
    if motion.frame_count == 0:
        _, pos = ops.rest_world(sk)
        return np.stack([pos.min(axis=0), pos.max(axis=0)]) * scale
    t = motion.translations
    bone = np.sqrt(np.einsum("fji,fji->fj", t, t).max(axis=0))
    reach = np.zeros(sk.joint_count)
    for j, p in enumerate(sk.parents):
        if p >= 0:
            reach[j] = reach[p] + bone[j]
    roots = motion.translations[:, sk.roots].reshape(-1, 3)
    radius = float(reach.max())
    return np.stack([roots.min(axis=0) - radius, roots.max(axis=0) + radius]) * scale


def _add_mesh(
    stage, root_name: str, skel, sk, scale: float, rest_world: tuple[np.ndarray, np.ndarray]
) -> None:
    vertices, faces, owners = bone_mesh(sk, rest_world)
    vertices = vertices * scale
    mesh = UsdGeom.Mesh.Define(stage, f"/{root_name}/Bones")
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(vertices.astype(np.float32)))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(faces), 3, np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(faces.astype(np.int32).ravel()))
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*lo), Gf.Vec3f(*hi)]))
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateDisplayColorAttr(Vt.Vec3fArray([Gf.Vec3f(0.8, 0.55, 0.2)]))
    binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
    binding.CreateSkeletonRel().SetTargets([skel.GetPath()])
    binding.CreateJointIndicesPrimvar(False, 1).Set(Vt.IntArray.FromNumpy(owners.astype(np.int32)))
    binding.CreateJointWeightsPrimvar(False, 1).Set(
        Vt.FloatArray.FromNumpy(np.ones(len(owners), np.float32))
    )
    binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1.0))


def write_usd(motion: Motion, out, *, units: str, mesh: str) -> None:
    """Write ``motion`` to ``out`` (motionconv's Output: .usda, .usdc or .usdz by the
    target's extension, which the registry has checked)."""
    path = out.path
    suffix = out.target.suffix.lower()
    with_mesh = (suffix == ".usdz") if mesh == "auto" else mesh == "on"
    if motion.skeleton.tip_parents.size == 0 and motion.skeleton.joint_count == 1 and with_mesh:
        warn("a one-joint skeleton gets a small box as its mesh", path)
    stage = build_stage(motion, units=units, mesh=with_mesh, root_name=ROOT_NAME)
    layer = stage.GetRootLayer()
    if suffix != ".usdz":
        _usd_write(
            path,
            "could not write the layer",
            layer.Export,
            str(path),
            args={"format": "usda" if suffix == ".usda" else "usdc"},
        )
        return
    tmpdir = Path(tempfile.mkdtemp(prefix="motionconv-usdz-"))
    try:
        inner = tmpdir / f"{ROOT_NAME}.usdc"
        _usd_write(path, "could not write the package's layer", layer.Export, str(inner))
        _usd_write(
            path,
            "could not create the .usdz package",
            UsdUtils.CreateNewARKitUsdzPackage,
            str(inner),
            str(path),
        )
        _check_package(path, inner)
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)


def _check_package(path: Path, inner: Path) -> None:
    """usd-core reports success on a .usdz cut short by a full disk: check that the package
    is a whole zip holding the whole layer, else name the operating system's reason."""
    try:
        with zipfile.ZipFile(path) as package:
            sizes = [info.file_size for info in package.infolist()]
    except (zipfile.BadZipFile, OSError):
        sizes = []
    if inner.stat().st_size not in sizes:
        raise WriteError(path, f"cannot write: {_os_reason(path.parent)}")


def _os_reason(folder: Path) -> str:
    """Why the folder takes no more data (a probe write), for a library that does not say."""
    try:
        with tempfile.TemporaryFile(dir=folder) as probe:
            probe.write(b"\0" * (1 << 20))
            probe.flush()
            os.fsync(probe.fileno())
    except OSError as exc:
        return exc.strerror or str(exc)
    return "the package came out incomplete"


_OS_REASON = re.compile(r"Error occurred writing file: ([^'\n]+)")


def _usd_write(path: Path, what: str, call, *args, **kwargs) -> None:
    """Run a usd-core write; a failure becomes one line naming the output and the
    operating system's reason (usd-core raises thousands of lines on a full disk)."""
    try:
        ok = call(*args, **kwargs)
    except Tf.ErrorException as exc:
        text = str(exc)
        found = _OS_REASON.search(text)
        reason = (
            found.group(1).strip()
            if found
            else next(
                (ln.split(" : ", 1)[-1].strip(" '") for ln in text.splitlines() if ln.strip()),
                "usd-core error",
            )
        )
        raise WriteError(path, f"cannot write: {reason}") from None
    if not ok:
        raise WriteError(path, f"usd-core {what}")
