"""What the tests share, in one place: where the data is, the corpus, world positions and
round trips, the Node.js clients (the Khronos glTF-Validator and three.js), and the
measures the retarget and recorder-app tests use. No test module imports another."""

from __future__ import annotations

import importlib
import json
import math
import os
import re
import shutil
import subprocess
import warnings
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import motionconv
from motionconv import ops
from motionconv import rotations as rot
from motionconv.body.roles import match_roles
from motionconv.model import Motion

# ---- where the data is ---------------------------------------------------------------

ROOT = Path(__file__).resolve().parents[1]

CORPUS = ROOT / "tests" / "data" / "bvh"

SHARED = ROOT.parent / "shared"

SHARED_CORPUS = SHARED / "corpus" / "bvh"

NOT_SHARED = (
    "needs the shared corpus at ../shared/corpus/bvh (its licence keeps it out of "
    "the repository; see tests/data/PROVENANCE.md)"
)


def corpus_files() -> list[Path]:
    """Every corpus file: the repository's, and the shared corpus's others when present."""
    files = {p.relative_to(CORPUS): p for p in CORPUS.rglob("*.bvh")}
    if SHARED_CORPUS.is_dir():
        for p in SHARED_CORPUS.rglob("*.bvh"):
            files.setdefault(p.relative_to(SHARED_CORPUS), p)
    return [files[k] for k in sorted(files)]


def corpus_file(rel: str) -> Path:
    """A corpus file by its relative path; skips the test when only the shared corpus has
    it and the shared corpus is not beside the checkout."""
    for base in (CORPUS, SHARED_CORPUS):
        if (base / rel).is_file():
            return base / rel
    pytest.skip(NOT_SHARED)


# ---- positions and round trips -----------------------------------------------------


def world_positions(motion: Motion) -> np.ndarray:
    return ops.forward_kinematics(motion)[0]


def roundtrip(motion: Motion, path: Path, **write_options) -> Motion:
    """Write ``motion`` to ``path`` (format from its extension) and read it back."""
    motionconv.write(motion, path, **write_options)
    return motionconv.read(path)


def assert_same_positions(
    a: Motion, b: Motion, rel: float = 1e-6, atol: float = 0.0, any_order: bool = False
) -> None:
    """Same joint names, frame count and world positions within rel x skeleton height
    (or ``atol`` metres, whichever is larger). ``any_order``: the same names, matched by
    name (BVH lists joints depth-first, whatever order the model had)."""
    if any_order:
        assert sorted(a.skeleton.names) == sorted(b.skeleton.names)
        order = [b.skeleton.index(n) for n in a.skeleton.names]
    else:
        assert a.skeleton.names == b.skeleton.names
        order = list(range(b.skeleton.joint_count))
    assert a.frame_count == b.frame_count
    if not a.frame_count:
        return
    height = ops.skeleton_height(a.skeleton)
    err = np.abs(world_positions(a) - world_positions(b)[:, order]).max()
    assert err <= max(rel * height, atol), (
        f"max position error {err:.3g} m > {rel} x height {height:.3g}"
    )


def with_growing_scales(motion: Motion) -> Motion:
    """``motion`` with every joint's scale growing from 1 to 1.5 over the take."""
    frames, joints = motion.frame_count, motion.skeleton.joint_count
    grow = np.linspace(1.0, 1.5, frames)[:, None, None] * np.ones((frames, joints, 3))
    return motion.replace(scales=grow)


def assert_read_error(path: Path, content: str | bytes, match: str | None = None) -> None:
    """Writing ``content`` to ``path`` makes a file that reads as a ReadError (``match``)."""
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    with pytest.raises(motionconv.ReadError, match=match):
        motionconv.read(path)


EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")


def gimbal_chain(
    seed: int = 0, frames: int = 240, fps: float = 60.0, beyond: float = 10.0, turns: float = 1.0
) -> Motion:
    """A chain of six joints, one per Euler order (``rotation_orders`` in meta, axes as in
    the product), whose middle angle sweeps smoothly to +-(90 + ``beyond``) degrees (through
    gimbal lock, or just short of it for a small negative ``beyond``), while the first and
    last angles wander by up to ``turns`` half-turns: the hardest case for an Euler writer."""
    rng = np.random.default_rng(seed)
    joints = len(EULER_ORDERS) + 1
    names = ("root",) + tuple(f"joint_{o}" for o in EULER_ORDERS)
    rest_t = np.tile([0.0, 0.25, 0.05], (joints, 1))
    rest_t[0] = [0.0, 1.0, 0.0]
    skeleton = motionconv.Skeleton(
        names=names,
        parents=np.arange(-1, joints - 1),
        rest_translations=rest_t,
        rest_rotations=rot.identity_quaternions((joints,)),
        tip_parents=np.array([joints - 1]),
        tip_offsets=np.array([[0.0, 0.25, 0.0]]),
    )
    t = np.linspace(0.0, 1.0, frames)
    rotations = np.tile(rot.identity_quaternions(), (frames, joints, 1))
    for k, order in enumerate(EULER_ORDERS):
        phase = rng.uniform(0, 2 * np.pi, 4)
        first = turns * np.pi * np.sin(2 * np.pi * t * rng.uniform(0.5, 1.5) + phase[0])
        last = turns * np.pi * np.sin(2 * np.pi * t * rng.uniform(0.5, 1.5) + phase[1])
        sweep = np.radians(90 + beyond) * np.sin(2 * np.pi * t * rng.uniform(0.7, 1.3) + phase[2])
        rotations[:, k + 1] = rot.euler_to_quat(np.stack([first, sweep, last], -1), order)
    moves = np.tile(rest_t, (frames, 1, 1))
    moves[:, 0] += np.stack([0.3 * t, 0.05 * np.sin(4 * t), -0.2 * t], -1)
    return Motion(
        skeleton=skeleton,
        fps=fps,
        rotations=rotations,
        translations=moves,
        meta={"rotation_orders": dict(zip(names[1:], EULER_ORDERS))},
    )


# ---- the Node.js clients ------------------------------------------------------------

NODE_DIR = Path(__file__).resolve().parent / "node"
NODE = shutil.which("node")


def require(package: str) -> str:
    """The node executable, when ``package`` is installed in tests/node; else skip (fail
    under CI, which must have installed it)."""
    if not NODE or not (NODE_DIR / "node_modules" / package).is_dir():
        if os.environ.get("CI"):
            pytest.fail(f"{package} is not installed (npm ci --prefix tests/node)")
        pytest.skip(f"{package} not installed: npm ci --prefix tests/node")
    return NODE


def require_module(module: str):
    """The Python module ``module``, imported; else skip (fail under CI, which installs
    every extra the tests need: pip install -e '.[test]')."""
    try:
        return importlib.import_module(module)
    except ImportError:
        if os.environ.get("CI"):
            pytest.fail(f"{module} is not installed (pip install -e '.[test]')")
        pytest.skip(f"{module} not installed: pip install -e '.[test]'")


@dataclass(frozen=True)
class Played:
    """What a client showed: joint names, world positions (F, J, 3) at every frame in the
    file's units, the frame rate, and (when asked) the first skinned mesh's vertices as the
    client deforms them at a few frames (``skin_frames``; None: the file has no skin)."""

    names: list[str]
    positions: np.ndarray
    fps: float
    skin_frames: list[int] | None = None
    skin_vertices: np.ndarray | None = None  # (len(skin_frames), V, 3)


def threejs_play(
    path: Path, fps: float | None = None, skin: bool = False, every_node: bool = False
) -> Played:
    """``path`` played in three.js (BVHLoader, GLTFLoader or FBXLoader, an AnimationMixer);
    BVH End Sites left out; a glTF or FBX clip sampled at ``fps``; ``every_node``: a glTF's
    nodes, not only its skin's joints."""
    node = require("three")
    flags = ["skin"] * skin + ["nodes"] * every_node
    run = subprocess.run(
        [node, str(NODE_DIR / "positions.mjs"), str(path), str(fps or ""), *flags],
        capture_output=True,
        text=True,
        timeout=600,
    )
    if run.returncode:
        raise AssertionError(f"three.js could not play {path}: {run.stderr[-2000:]}")
    data = json.loads(run.stdout)
    names, positions = data["names"], np.asarray(data["positions"], dtype=np.float64)
    keep = [i for i, n in enumerate(names) if n != "ENDSITE"]
    deformed = data.get("skin")
    return Played(
        [names[i] for i in keep],
        positions[:, keep],
        float(data["fps"]),
        None if not deformed else list(deformed["frames"]),
        None if not deformed else np.asarray(deformed["vertices"], dtype=np.float64),
    )


def threejs_positions(path: Path, fps: float | None = None) -> tuple[list[str], np.ndarray, float]:
    """Joint names, world positions (F, J, 3) at every frame and the frame rate, as three.js
    plays ``path`` (see threejs_play)."""
    played = threejs_play(path, fps)
    return played.names, played.positions, played.fps


def three_name(name: str) -> str:
    """A node name as three.js keeps it (PropertyBinding.sanitizeNodeName): white space
    made '_', and '[', ']', '.', ':' and '/' dropped."""
    return re.sub(r"[\[\].:/]", "", re.sub(r"\s", "_", name))


def posed_figure(motion: Motion, frames: list[int]) -> np.ndarray:
    """(len(frames), V, 3) world positions of the bone mesh our writers bind, each vertex
    carried rigidly by its joint from the rest pose to each frame: the figure a client
    must show."""
    from motionconv.plugin_api import bone_mesh

    rest_rot, rest_pos = ops.rest_world(motion.skeleton)
    vertices, _, owners = bone_mesh(motion.skeleton, (rest_rot, rest_pos))
    pos, rots = ops.forward_kinematics(motion)
    local = rot.quat_apply(rot.quat_conjugate(rest_rot[owners]), vertices - rest_pos[owners])
    return np.stack([pos[f, owners] + rot.quat_apply(rots[f, owners], local) for f in frames])


def figure_distance(shown: np.ndarray, expected: np.ndarray) -> float:
    """The largest distance between a vertex one side shows and the nearest vertex of the
    other side (clients split and reorder vertices, so they are compared as sets)."""
    from scipy.spatial import cKDTree

    there = cKDTree(expected).query(shown)[0].max()
    back = cKDTree(shown).query(expected)[0].max()
    return float(max(there, back))


# ---- the Autodesk FBX SDK (FBX2glTF 0.9.7, on FBX SDK 2019.2) ---------------------------

FBX2GLTF = NODE_DIR / "node_modules" / "fbx2gltf" / "bin" / "Linux" / "FBX2glTF"

SDK_RATES = (24, 30, 60)  # the rates FBX2glTF bakes at


@dataclass(frozen=True)
class SdkRead:
    """What the FBX SDK made of a file: the GLB it wrote and its own account (``-v``): the
    take's span in baked frames, how many animation channels it kept, and its meshes."""

    glb: Path
    log: str
    span: tuple[int, int] | None
    channels: int
    meshes: list[str]

    def describe(self) -> str:
        return (
            f"the FBX SDK read the take as {self.span}, {self.channels} channels, "
            f"meshes {self.meshes or 'none'}"
        )


def fbx_sdk(path: Path, rate: int, out_dir: Path) -> SdkRead:
    """``path`` converted by the Autodesk FBX SDK (FBX2glTF ``-b -v --anim-framerate
    bakeRATE``): the reader Unity, Unreal and Maya use."""
    assert rate in SDK_RATES
    require("fbx2gltf")
    out = out_dir / f"{path.stem}.sdk{rate}"
    run = subprocess.run(
        [str(FBX2GLTF), "-b", "-v", "--anim-framerate", f"bake{rate}", "-i", str(path)]
        + ["-o", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    log = (run.stdout + run.stderr).replace("\r", "\n")
    glb = out.with_suffix(out.suffix + ".glb")
    if run.returncode or not glb.is_file():
        raise AssertionError(f"FBX2glTF could not read {path}: {log[-2000:]}")
    span = re.findall(r"^Animation .*: \[(\d+) - (\d+)\]$", log, re.M)
    channels = re.findall(r"^animation \d+: .* \((\d+) channels", log, re.M)
    return SdkRead(
        glb,
        log,
        (int(span[-1][0]), int(span[-1][1])) if span else None,
        int(channels[-1]) if channels else 0,
        re.findall(r"^mesh \d+: (.*)$", log, re.M),
    )


def common_frames(fps: float, rate: float, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Frames of a take at ``fps`` (``count`` of them) that fall on a frame of ``rate``
    (a baking client's): their indices in both."""
    a = Fraction(fps).limit_denominator(10_000)
    b = Fraction(rate).limit_denominator(10_000)
    # The shortest time both grids step on: lcm(1/a, 1/b), for fractions in lowest terms.
    period = Fraction(math.lcm(a.denominator, b.denominator), math.gcd(a.numerator, b.numerator))
    ours = np.arange(0, count, int(period * a))
    return ours, np.round(ours * float(b / a)).astype(int)


# ---- retargeting: sources, rigs and bone directions -----------------------------------

EXAMPLE = ROOT / "examples" / "walk_turn.jsonl"


MIXAMO_SHARED = "mixamo/test_freebvh.bvh"  # the real Mixamo rig (shared corpus only)


MIXAMO_NAMED = CORPUS / "bvh-toolbox" / "walk01.bvh"  # Mixamo's names, MIT licence


CMU = CORPUS / "cmu-cgspeed" / "01_01.bvh"


_LIMBS = (("UpperArm", "LowerArm"), ("LowerArm", "Hand"), ("UpperLeg", "LowerLeg"))
_LIMBS += (("LowerLeg", "Foot"),)


def _sided(parts) -> list[tuple[str, str]]:
    return [(f"{side}{a}", f"{side}{b}") for side in ("left", "right") for a, b in parts]


# The bones of the role chains, parent role to child role. (A foot and its toes keep their
# tilt from standing flat, not their bone's direction: docs/retarget.md.)
BONES = [("spine", "chest"), ("chest", "neck"), ("neck", "head")]
BONES += _sided((("Shoulder", "UpperArm"),) + _LIMBS)


def rest_pose(skeleton: motionconv.Skeleton, fps: float = 30.0) -> motionconv.Motion:
    """One frame of the rest pose: a character as its file holds it."""
    return motionconv.Motion(
        skeleton=skeleton,
        fps=fps,
        rotations=skeleton.rest_rotations[None],
        translations=skeleton.rest_translations[None],
    )


def read(path, **options) -> motionconv.Motion:
    """A file read without its readers' notes (units guessed, gaps filled)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", motionconv.MotionConvWarning)
        return motionconv.read(path, **options)


def first_frames(motion: motionconv.Motion, count: int) -> motionconv.Motion:
    """The first ``count`` frames (tests stay fast on long takes)."""
    count = min(count, motion.frame_count)
    return motion.replace(
        rotations=motion.rotations[:count],
        translations=motion.translations[:count],
        times=None if motion.times is None else motion.times[:count],
        valid=None if motion.valid is None else motion.valid[:count],
    )


def subtree(skeleton: motionconv.Skeleton, joint: int) -> np.ndarray:
    inside = np.zeros(skeleton.joint_count, dtype=bool)
    inside[joint] = True
    for j, p in enumerate(skeleton.parents):
        if p >= 0 and inside[p]:
            inside[j] = True
    return inside


def reshaped(
    skeleton: motionconv.Skeleton,
    seed: int,
    arms_down: float = 0.0,
    scale: float = 1.0,
    facing: float = 0.0,
) -> motionconv.Skeleton:
    return reshaped_with_turns(skeleton, seed, arms_down, scale, facing)[0]


def reshaped_with_turns(
    skeleton: motionconv.Skeleton,
    seed: int,
    arms_down: float = 0.0,
    scale: float = 1.0,
    facing: float = 0.0,
) -> tuple[motionconv.Skeleton, np.ndarray]:
    """The same skeleton with random joint frames (rest rotations), the arms lowered by
    ``arms_down`` degrees about the body's forward axis (T-pose to A-pose), every length
    times ``scale``, and the whole figure turned ``facing`` degrees about +Y."""
    rng = np.random.default_rng(seed)
    r0, p0 = ops.rest_world(skeleton)
    tips = p0[skeleton.tip_parents] + rot.quat_apply(r0[skeleton.tip_parents], skeleton.tip_offsets)
    frames = rng.normal(size=(skeleton.joint_count, 4))
    frames /= np.linalg.norm(frames, axis=1, keepdims=True)
    r1, p1, tips1 = rot.quat_multiply(r0, frames), p0.copy(), tips.copy()
    turns = rot.identity_quaternions((skeleton.joint_count,))
    roles = match_roles(skeleton).roles
    for side in ("left", "right"):
        arm, fore = roles[f"{side}UpperArm"], roles[f"{side}LowerArm"]
        out = p0[fore] - p0[arm]
        axis = np.cross(out, [0.0, -1.0, 0.0])
        axis /= np.linalg.norm(axis)
        turn = rot.axis_angle_to_quat(axis, np.asarray(np.radians(arms_down)))
        moved = subtree(skeleton, arm)
        p1[moved] = p0[arm] + rot.quat_apply(turn, p0[moved] - p0[arm])
        r1[moved] = rot.quat_multiply(turn, r1[moved])
        turns[moved] = turn
        at = moved[skeleton.tip_parents]
        tips1[at] = p0[arm] + rot.quat_apply(turn, tips[at] - p0[arm])
    p1, tips1 = p1 * scale, tips1 * scale
    if facing:
        turn = rot.axis_angle_to_quat(np.array([0.0, 1.0, 0.0]), np.asarray(np.radians(facing)))
        p1, tips1 = rot.quat_apply(turn, p1), rot.quat_apply(turn, tips1)
        r1, turns = rot.quat_multiply(turn, r1), rot.quat_multiply(turn, turns)
    local_r, local_t = ops.local_from_world(skeleton.parents, r1, p1)
    offsets = rot.quat_apply(
        rot.quat_conjugate(r1[skeleton.tip_parents]), tips1 - p1[skeleton.tip_parents]
    )
    shaped = skeleton.replace(
        rest_rotations=local_r, rest_translations=local_t, tip_offsets=offsets
    )
    return shaped, turns


def on_skeleton(
    motion: motionconv.Motion, skeleton: motionconv.Skeleton, turns: np.ndarray
) -> motionconv.Motion:
    """The same world motion on a reshaped copy of its skeleton: each joint's world
    rotation is the original one from the rest, undoing the rest's ``turns``, then the new
    rest rotation; world positions are unchanged."""
    world_rot, world_pos = ops.forward_kinematics(motion)[::-1]
    r0, _ = ops.rest_world(motion.skeleton)
    r1, _ = ops.rest_world(skeleton)
    delta = rot.quat_multiply(world_rot, rot.quat_conjugate(r0)[None])
    world = rot.quat_multiply(rot.quat_multiply(delta, rot.quat_conjugate(turns)[None]), r1[None])
    local_r, local_t = ops.local_from_world(skeleton.parents, world, world_pos)
    # a rigid skeleton still: under the hips, bones keep their rest offsets
    still = below_hips(skeleton)
    still[match_roles(skeleton).roles["hips"]] = False
    assert np.abs(local_t[:, still] - skeleton.rest_translations[still]).max() < 1e-9
    return motion.replace(skeleton=skeleton, rotations=local_r, translations=local_t)


def below_hips(skeleton: motionconv.Skeleton) -> np.ndarray:
    """The hips and everything under them (a root above the hips keeps its rest)."""
    return subtree(skeleton, match_roles(skeleton).roles["hips"])


def bone_angles(source: motionconv.Motion, out: motionconv.Motion) -> dict[str, float]:
    """Per role-chain bone, the largest angle (degrees, over all frames) between the
    target's bone and the source's, in world space."""
    return played_bone_angles(
        source, out.skeleton, list(out.skeleton.names), ops.forward_kinematics(out)[0]
    )


def played_bone_angles(
    source: motionconv.Motion, rig: motionconv.Skeleton, names: list[str], positions: np.ndarray
) -> dict[str, float]:
    """The same for a target as a client plays it: ``positions`` (F, K, 3) of the joints
    ``names`` (a client's order, our axes), the rig's roles found by the rig's names."""
    roles_s = match_roles(source.skeleton).roles
    roles_t = match_roles(rig).roles
    where = {n: i for i, n in enumerate(names)}
    ps = ops.forward_kinematics(source)[0]
    frames = min(len(positions), source.frame_count)
    angles = {}
    for a, b in BONES:
        if not all(r in roles_s and r in roles_t for r in (a, b)):
            continue
        ds = ps[:frames, roles_s[b]] - ps[:frames, roles_s[a]]
        tb, ta = where[rig.names[roles_t[b]]], where[rig.names[roles_t[a]]]
        dt = positions[:frames, tb] - positions[:frames, ta]
        if min(np.linalg.norm(ds, axis=-1).min(), np.linalg.norm(dt, axis=-1).min()) < 1e-3:
            continue  # a bone of no length (CMU's neck sits on its chest) has no direction
        cos = np.sum(ds * dt, -1) / np.linalg.norm(ds, axis=-1) / np.linalg.norm(dt, axis=-1)
        angles[f"{a}->{b}"] = float(np.degrees(np.arccos(np.clip(cos, -1, 1))).max())
    return angles


# ---- recorder apps' takes --------------------------------------------------------------

RECORDED = [
    "left_leg_joint",
    "left_foot_joint",
    "right_leg_joint",
    "right_foot_joint",
    "spine_7_joint",
    "left_shoulder_1_joint",
    "left_arm_joint",
    "left_forearm_joint",
    "left_hand_joint",
    "neck_1_joint",
    "head_joint",
    "right_shoulder_1_joint",
    "right_arm_joint",
    "right_forearm_joint",
    "right_hand_joint",
]


def recorded_world(path) -> np.ndarray:
    """World positions (N, 15, 3) of the recorded joints, decoded here from the file's own
    numbers with scipy: the anchor is the conjugate of Rz(yaw) Ry(pitch) Rx(roll)."""
    data = json.loads(path.read_text())
    if isinstance(data, dict):
        values = np.asarray(data["moto"], dtype=float)
        values[:, :16] *= 1e-5
        values[:, 16] *= 1e-2
    else:
        values = np.asarray(data, dtype=float)
    pitch, yaw, roll = values[:, 16].T
    anchor = Rotation.from_euler("ZYX", np.stack([yaw, pitch, roll], axis=1)).inv()
    return np.stack([anchor.apply(values[:, j]) + values[:, 15] for j in range(15)], axis=1)


def first_of_each_frame(frames: np.ndarray, count: int) -> np.ndarray:
    return np.searchsorted(frames, np.arange(count))


# ---- feet on the floor: what a character artist sees of a retarget ---------------------

# The role chords the issue names: thighs, shins, upper arms, forearms, and the trunk.
CHORDS = [("hips", "spine"), ("spine", "chest"), ("chest", "neck")] + _sided(_LIMBS)

LEG_CHORDS = {f"{side}{part}" for side in ("left", "right") for part in ("UpperLeg", "LowerLeg")}


def chord_angles(source: Motion, out: Motion) -> dict[str, np.ndarray]:
    """Per role chord, the angle (degrees, per frame) between the target's chord and the
    source's, in world space. Chords of no length in either rig are left out."""
    roles_s, roles_t = match_roles(source.skeleton).roles, match_roles(out.skeleton).roles
    ps, pt = world_positions(source), world_positions(out)
    angles = {}
    for a, b in CHORDS:
        if not all(r in roles_s and r in roles_t for r in (a, b)):
            continue
        ds = ps[:, roles_s[b]] - ps[:, roles_s[a]]
        dt = pt[:, roles_t[b]] - pt[:, roles_t[a]]
        ns, nt = np.linalg.norm(ds, axis=-1), np.linalg.norm(dt, axis=-1)
        if min(ns.min(), nt.min()) < 1e-3:
            continue
        cos = np.sum(ds * dt, -1) / ns / nt
        angles[f"{a}->{b}"] = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    return angles


def feet(motion: Motion) -> dict[str, dict[str, np.ndarray]]:
    """Per side: world positions (F, 3) of the ankle (the foot joint) and of the ball of
    the foot (the toes joint; without one, the foot's end site, else the ankle), and the
    height (F,) of the foot's lowest point (joints and end sites)."""
    roles = match_roles(motion.skeleton).roles
    sk = motion.skeleton
    pos, rots = ops.forward_kinematics(motion)
    out = {}
    for side in ("left", "right"):
        foot = roles[f"{side}Foot"]
        toes = roles.get(f"{side}Toes")
        tips = np.flatnonzero(sk.tip_parents == foot)
        if toes is not None:
            ball = pos[:, toes]
        elif tips.size:
            ball = pos[:, foot] + rot.quat_apply(rots[:, foot], sk.tip_offsets[tips[0]])
        else:  # a foot that is an ankle alone (an FBX without toe bones)
            ball = pos[:, foot]
        out[side] = {
            "ankle": pos[:, foot],
            "ball": ball,
            "lowest": ops.lowest_under(motion, [foot]),
        }
    return out


def floor_of(motion: Motion) -> float:
    """The floor a take stands on: a low percentile of its feet's lowest points."""
    both = np.minimum(*(f["lowest"] for f in feet(motion).values()))
    return float(np.percentile(both, 10))


def _pitch(ankle: np.ndarray, ball: np.ndarray) -> np.ndarray:
    d = ball - ankle
    return np.degrees(np.arctan2(d[..., 1], np.linalg.norm(d[..., [0, 2]], axis=-1)))


def flat_frames(motion: Motion, side: str) -> np.ndarray:
    """(F,) where the foot stands flat: its ball within 2 cm of the floor and the foot's
    pitch within 5 degrees of its pitch standing in the rest pose."""
    foot = feet(motion)[side]
    rest_foot = feet(rest_pose(motion.skeleton))[side]
    pitch0 = _pitch(rest_foot["ankle"], rest_foot["ball"])[0]
    on_floor = foot["ball"][:, 1] - floor_of(motion) < 0.02
    return on_floor & (np.abs(_pitch(foot["ankle"], foot["ball"]) - pitch0) < 5.0)


def plants(motion: Motion, side: str) -> list[slice]:
    """The frame runs (at least 0.1 s) where the ball of the foot is on the floor (within
    2.5 cm) and still (slower than 0.25 m/s over 0.1 s)."""
    ball = feet(motion)[side]["ball"]
    k = max(1, round(0.05 * motion.fps))
    speed = np.full(len(ball), np.inf)
    speed[k:-k] = np.linalg.norm(ball[2 * k :] - ball[: -2 * k], axis=-1) * motion.fps / (2 * k)
    still = (ball[:, 1] - floor_of(motion) < 0.025) & (speed < 0.25)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(int), [0]])))
    runs = [slice(a, b) for a, b in zip(edges[::2], edges[1::2], strict=True)]
    return [r for r in runs if r.stop - r.start >= 0.1 * motion.fps]


def plant_slides(source: Motion, out: Motion) -> np.ndarray:
    """Per source plant, how far (m) the target's ball of the foot strays on the floor
    from where it stands in the plant's middle."""
    slides = []
    target = feet(out)
    for side in ("left", "right"):
        ball = target[side]["ball"][:, [0, 2]]
        for run in plants(source, side):
            middle = ball[(run.start + run.stop) // 2]
            slides.append(np.linalg.norm(ball[run] - middle, axis=-1).max())
    return np.asarray(slides)


def ball_heights_where_flat(source: Motion, out: Motion) -> np.ndarray:
    """The target's ball of the foot above the target's floor (m), on the frames where
    the source's foot stands flat."""
    floor = floor_of(out)
    target = feet(out)
    return np.concatenate(
        [target[s]["ball"][flat_frames(source, s), 1] - floor for s in ("left", "right")]
    )


def near_plants(source: Motion, seconds: float = 0.2) -> np.ndarray:
    """(F,) frames within ``seconds`` of a source plant of either foot."""
    near = np.zeros(source.frame_count, dtype=bool)
    pad = int(np.ceil(seconds * source.fps))
    for side in ("left", "right"):
        for run in plants(source, side):
            near[max(0, run.start - pad) : run.stop + pad] = True
    return near
