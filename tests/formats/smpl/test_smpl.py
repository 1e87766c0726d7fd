"""Issue 36: research motion in. SMPL-family parameter files built here from known
rotations (AMASS SMPL-H and SMPL-X, AIST++, a pose estimator's matrices) read with every
joint's local rotation the file's and the pelvis at its rest joint plus ``trans``; joint
arrays made from CMU 01_01 through HumanML3D's 22-joint layout come back where they were;
MDM's real ``results.npy`` reads one sample; no pickle runs code."""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest

import motionconv
from motionconv import ops
from motionconv import rotations as rot
from motionconv.commands.main import main

from ...support import (
    CMU,
    MIXAMO_NAMED,
    ROOT,
    first_frames,
    read,
    require_module,
    world_positions,
)

MDM = ROOT / "tests" / "data" / "research" / "mdm_results_3x60.npy"
# The neutral SMPL pelvis (skeletons.PELVIS_REST), as its source gives it: the test's own
PELVIS = np.array([-0.0018, -0.2233, 0.0282])
# AMASS's Z up to our Y up: (x, y, z) -> (x, z, -y)
Z_TO_Y = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def axis_angle_matrices(v: np.ndarray) -> np.ndarray:
    """Rodrigues' formula, written here: (..., 3) axis-angles to (..., 3, 3)."""
    angle = np.linalg.norm(v, axis=-1, keepdims=True)
    k = v / np.where(angle > 0, angle, 1.0)
    x, y, z = k[..., 0], k[..., 1], k[..., 2]
    zero = np.zeros_like(x)
    cross = np.stack([zero, -z, y, z, zero, -x, -y, x, zero], -1).reshape(v.shape[:-1] + (3, 3))
    a = angle[..., None]
    eye = np.eye(3)
    return eye + np.sin(a) * cross + (1 - np.cos(a)) * (cross @ cross)


def local_matrices(motion: motionconv.Motion) -> np.ndarray:
    return rot.quat_to_matrix(motion.rotations)


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Radians between rotation matrices (..., 3, 3)."""
    cos = (np.trace(np.swapaxes(a, -1, -2) @ b, axis1=-2, axis2=-1) - 1) / 2
    return np.arccos(np.clip(cos, -1.0, 1.0))


def known_poses(frames: int, joints: int, seed: int) -> np.ndarray:
    """Axis-angles a body could hold: up to 0.6 rad each, the root standing up (AMASS's
    figure is Z up: its body's Y turned onto Z) and turning."""
    rng = np.random.default_rng(seed)
    poses = rng.uniform(-0.35, 0.35, (frames, joints, 3))
    turn = np.linspace(0.0, 1.5, frames)
    stand = axis_angle_matrices(np.array([np.pi / 2, 0.0, 0.0]))
    heading = axis_angle_matrices(turn[:, None] * np.array([0.0, 0.0, 1.0]))
    root = heading @ stand
    poses[:, 0] = rot_vectors(root)
    return poses


def rot_vectors(m: np.ndarray) -> np.ndarray:
    q = rot.matrix_to_quat(m)
    q = np.where(q[..., 3:] < 0, -q, q)
    angle = 2 * np.arccos(np.clip(q[..., 3], -1, 1))
    axis = q[..., :3] / np.maximum(np.linalg.norm(q[..., :3], axis=-1, keepdims=True), 1e-12)
    return axis * angle[..., None]


def amass_file(tmp_path, width: int = 156, frames: int = 90, name: str = "take.npz"):
    joints = width // 3
    poses = known_poses(frames, joints, seed=width)
    trans = np.stack(
        [np.linspace(0, 1, frames), np.linspace(0, 2, frames), np.full(frames, 0.9)], 1
    )
    path = tmp_path / name
    extra = {"mocap_framerate": np.array(120.0)} if width != 165 else {}
    if width == 165:
        extra = {"mocap_frame_rate": np.array(60.0), "surface_model_type": np.array("smplx")}
    with open(path, "wb") as fh:  # np.savez would add .npz to a name without it
        np.savez(
            fh,
            trans=trans,
            gender=np.array("female"),
            betas=np.zeros(16),
            poses=poses.reshape(frames, -1),
            **extra,
        )
    return path, poses, trans


@pytest.mark.parametrize("width, joints, fps", [(156, 52, 120.0), (165, 55, 60.0)])
def test_amass_reads_each_joints_rotation_and_the_pelvis_at_rest_plus_trans(
    tmp_path, width, joints, fps
):
    path, poses, trans = amass_file(tmp_path, width, name="no_extension_said")
    motion = read(path)  # told apart by content: the file name says nothing
    assert motion.meta["source_format"] == "smpl" and motion.skeleton.joint_count == joints
    assert motion.fps == fps and motion.frame_count == len(poses)
    file_m = axis_angle_matrices(poses)
    # below the root, the local rotations are the file's own
    assert angle_between(local_matrices(motion)[:, 1:], file_m[:, 1:]).max() < 1e-6
    # the root: the file's, turned from Z up to Y up
    assert angle_between(local_matrices(motion)[:, 0], Z_TO_Y @ file_m[:, 0]).max() < 1e-6
    # the pelvis at its rest joint plus trans, turned to Y up
    pelvis = world_positions(motion)[:, 0]
    assert np.abs(pelvis - (PELVIS + trans) @ Z_TO_Y.T).max() < 1e-9
    # and the figure stands: head above pelvis, 1.4-2.0 m tall at rest
    pos = world_positions(motion)
    head = motion.skeleton.index("Head")
    assert (pos[:, head, 1] > pos[:, 0, 1] + 0.3).mean() > 0.9
    assert 1.4 < ops.skeleton_height(motion.skeleton) < 2.0


def test_amass_split_keys_fill_the_same_joints(tmp_path):
    """SMPL-X's split keys (root_orient, pose_body, pose_jaw, pose_eye, pose_hand) give
    the same motion as its one poses array."""
    path, poses, trans = amass_file(tmp_path, 165)
    flat = poses.reshape(len(poses), -1)
    split = tmp_path / "split.npz"
    np.savez(
        split,
        trans=trans,
        root_orient=flat[:, :3],
        pose_body=flat[:, 3:66],
        pose_jaw=flat[:, 66:69],
        pose_eye=flat[:, 69:75],
        pose_hand=flat[:, 75:],
        mocap_frame_rate=np.array(60.0),
    )
    a, b = read(path), read(split)
    assert b.skeleton.names == a.skeleton.names
    assert np.abs(world_positions(a) - world_positions(b)).max() < 1e-9


def test_aist_reads_its_dance_at_60_fps_in_metres(tmp_path):
    frames = 40
    poses = known_poses(frames, 24, seed=5)
    poses[:, 0] = 0.1 * poses[:, 0]  # Y up already
    trans = np.stack([np.linspace(0, 90, frames), np.full(frames, 85.0), np.zeros(frames)], 1)
    path = tmp_path / "gBR_sBM_cAll_d04_mBR0_ch01.pkl"
    with open(path, "wb") as fh:
        pickle.dump(
            {
                "smpl_loss": 1.5,
                "smpl_poses": poses.reshape(frames, 72),
                "smpl_scaling": np.array([95.0]),
                "smpl_trans": trans,
            },
            fh,
        )
    motion = read(path)
    assert motion.fps == 60.0 and motion.skeleton.joint_count == 24
    assert angle_between(local_matrices(motion), axis_angle_matrices(poses)).max() < 1e-6
    assert np.abs(world_positions(motion)[:, 0] - (PELVIS + trans / 95.0)).max() < 1e-9


def test_a_pose_estimators_matrices_read_and_a_missing_rate_is_assumed_aloud(tmp_path):
    frames = 30
    poses = known_poses(frames, 24, seed=7)
    matrices = axis_angle_matrices(poses)
    path = tmp_path / "estimate.pkl"
    data = {
        "global_orient": matrices[:, :1],
        "body_pose": matrices[:, 1:],
        "transl": np.zeros((frames, 3)),
        "betas": np.zeros((frames, 10)),
    }
    path.write_bytes(pickle.dumps(data))
    with pytest.warns(motionconv.MotionConvWarning, match="30 fps assumed"):
        motion = motionconv.read(path)
    assert motion.fps == 30.0
    assert angle_between(local_matrices(motion), matrices).max() < 1e-6
    assert read(path, fps=25.0).fps == 25.0


def test_parameters_to_bvh_keep_every_rotation(tmp_path, capsys):
    path, poses, _ = amass_file(tmp_path)
    out = tmp_path / "take.bvh"
    assert main(["convert", str(path), str(out)]) == 0
    written = read(out)
    source = read(path)
    assert written.fps == pytest.approx(120.0) and written.frame_count == source.frame_count
    height = ops.skeleton_height(source.skeleton)
    order = [written.skeleton.index(n) for n in source.skeleton.names]
    apart = world_positions(written)[:, order] - world_positions(source)
    assert np.abs(apart).max() < 1e-6 * height
    # and each joint's local rotation in the BVH is the file's axis-angle (the root's
    # turned to Y up), within 1e-6 rad
    file_m = axis_angle_matrices(poses)
    file_m[:, 0] = Z_TO_Y @ file_m[:, 0]
    assert angle_between(local_matrices(written)[:, order], file_m).max() < 1e-6


# ---- joint arrays ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def on_smpl_22():
    """CMU 01_01's first 300 frames retargeted onto SMPL's skeleton: its 22 joints' world
    positions, as HumanML3D's new_joints hold them."""
    from motionconv_smpl.skeletons import SMPL

    out = motionconv.retarget(first_frames(read(CMU), 300), SMPL.skeleton())
    return world_positions(out)[:, :22].astype(np.float32)


def walk01_on_smpl_22() -> np.ndarray:
    """walk01 (Mixamo's rig, a BVH) through the same 22-joint layout."""
    from motionconv_smpl.skeletons import SMPL

    out = motionconv.retarget(read(MIXAMO_NAMED), SMPL.skeleton())
    return world_positions(out)[:, :22].astype(np.float32)


def test_walk01_through_the_22_joint_layout_comes_back_too(tmp_path):
    joints = walk01_on_smpl_22()
    path = tmp_path / "walk01.npy"
    np.save(path, joints)
    motion = read(path)
    height = float(np.ptp(joints[..., 1], axis=1).max())
    assert np.abs(world_positions(motion) - joints).max() < 1e-4 * height


@pytest.mark.parametrize("layout", ["F,22,3", "1,F,22,3", "F,66"])
def test_a_humanml3d_clip_comes_back_where_its_joints_were(tmp_path, on_smpl_22, layout):
    frames = len(on_smpl_22)
    shaped = {
        "F,22,3": on_smpl_22,
        "1,F,22,3": on_smpl_22[None],
        "F,66": on_smpl_22.reshape(frames, 66),
    }[layout]
    path = tmp_path / "000021.npy"
    np.save(path, shaped)
    with pytest.warns(motionconv.MotionConvWarning, match="20 fps assumed"):
        motion = motionconv.read(path)
    assert motion.meta["source_format"] == "joints" and motion.fps == 20.0
    height = float(np.ptp(on_smpl_22[..., 1], axis=1).max())
    assert np.abs(world_positions(motion) - on_smpl_22).max() < 1e-4 * height


def test_an_mdm_sample_reads_with_its_prompt_and_length(capsys):
    from motionconv_smpl.containers import load_any

    data = load_any(MDM)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        motions = [read(MDM, sample=k) for k in range(3)]
    for k, motion in enumerate(motions):
        truth = np.moveaxis(data["motion"][k], -1, 0)[: data["lengths"][k]]
        assert motion.fps == 20.0 and motion.frame_count == 60
        assert "toolbox" in motion.meta["joints:text"]
        error = np.linalg.norm(world_positions(motion) - truth, axis=-1)
        # a generated take is not rigid: its bones are read at their median lengths
        assert np.median(error) < 0.01, (k, np.median(error))
    with pytest.warns(motionconv.MotionConvWarning, match="change length over the take"):
        motionconv.read(MDM)
    assert main(["info", str(MDM)]) == 0
    shown = capsys.readouterr().out
    assert "0: 60 frames" in shown and "2: 60 frames" in shown and "toolbox" in shown
    with pytest.raises(motionconv.ReadError, match="no sample 3"):
        read(MDM, sample=3)


# ---- safety -----------------------------------------------------------------------------


class WritesAFile:
    """Unpickled, this object would create the file it names."""

    def __init__(self, target):
        self.target = str(target)

    def __reduce__(self):
        return (open, (self.target, "w"))


def test_a_pickle_that_would_run_code_is_refused_and_nothing_runs(tmp_path):
    target = tmp_path / "pwned.txt"
    payload = {"poses": np.zeros((2, 156)), "trans": WritesAFile(target)}
    as_pkl = tmp_path / "evil.pkl"
    as_pkl.write_bytes(pickle.dumps(payload))
    as_npy = tmp_path / "evil.npy"
    np.save(as_npy, np.array({"motion": WritesAFile(target), "lengths": [2]}, dtype=object))
    for path in (as_pkl, as_npy):
        with pytest.raises(motionconv.ReadError, match="refused to unpickle (io|builtins).open"):
            motionconv.read(path, format="smpl" if path.suffix == ".pkl" else "joints")
        assert not target.exists()


@pytest.mark.parametrize("damage", ["truncated", "mangled"])
@pytest.mark.parametrize("kind", [".npz", ".npy", ".pkl"])
def test_a_damaged_file_is_one_line(tmp_path, capsys, kind, damage, on_smpl_22):
    good = tmp_path / f"good{kind}"
    if kind == ".npz":
        good = amass_file(tmp_path)[0]
    elif kind == ".npy":
        np.save(good, on_smpl_22)
    else:
        good.write_bytes(
            pickle.dumps({"smpl_poses": np.zeros((5, 72)), "smpl_trans": np.zeros((5, 3))})
        )
    data = good.read_bytes()
    bad = tmp_path / f"bad{kind}"
    if damage == "truncated":
        bad.write_bytes(data[: len(data) // 2])
    else:
        # the structure near the start: a zip's member header, a .npy's header, pickle opcodes
        bad.write_bytes(data[:10] + bytes(255 - b for b in data[10:74]) + data[74:])
    fmt = "joints" if kind == ".npy" else "smpl"
    code = main(["convert", str(bad), str(tmp_path / "out.bvh"), "--from", fmt])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1 and str(bad) in err[0], err
    assert "internal error" not in err[0]


# ---- the clients ------------------------------------------------------------------------


def research_take(kind: str, tmp_path):
    """A parameter file (AMASS, known rotations) or a joint array (CMU through HumanML3D's
    layout), read."""
    if kind == "amass":
        return read(amass_file(tmp_path, frames=30)[0])
    path = tmp_path / "joints.npy"
    motionconv.write(first_frames(read(CMU), 240), path)
    return read(path)


@pytest.mark.parametrize("kind", ["amass", "humanml3d"])
@pytest.mark.parametrize("ext", [".bvh", ".glb"])
def test_research_takes_play_in_three_js_where_we_put_the_joints(tmp_path, ext, kind):
    from ...support import three_name, threejs_positions

    if ext == ".glb":
        require_module("pygltflib")
    source = research_take(kind, tmp_path)
    out = tmp_path / f"take{ext}"
    motionconv.write(source, out)
    names, played, fps = threejs_positions(out, None if ext == ".bvh" else source.fps)
    assert ext == ".glb" or fps == pytest.approx(source.fps)  # a glTF keeps times, not a rate
    where = {n: i for i, n in enumerate(names)}
    ours = world_positions(source)
    theirs = played[:, [where[three_name(n)] for n in source.skeleton.names]]
    assert np.abs(theirs - ours).max() < 1e-4 * ops.skeleton_height(source.skeleton)


@pytest.mark.parametrize("kind", ["amass", "humanml3d"])
def test_research_takes_play_in_the_fbx_sdk(tmp_path, kind):
    from ..fbx.test_fbx_sdk import compare, sdk_play

    source = research_take(kind, tmp_path)
    out = tmp_path / "take.fbx"
    motionconv.write(source, out)
    _, played, rate = sdk_play(out, source.fps, source.frame_count, tmp_path)
    assert compare(source, played, rate) <= 1e-5


def humanml3d_features(joints: np.ndarray) -> np.ndarray:
    """(F - 1, 263) HumanML3D's feature rows of normalised joints (F, 22, 3), by its
    recipe, written here: the root's heading turn (half-angles), its velocity across the
    floor in its heading, its height, and the other joints relative to it in its heading;
    the rotations, local velocities and foot contacts after them left at zero."""
    p = joints.astype(np.float64)
    across = (p[:, 2] - p[:, 1]) + (p[:, 17] - p[:, 16])
    forward = np.cross([0.0, 1.0, 0.0], across)
    heading = np.arctan2(forward[:, 0], forward[:, 2])  # from +Z toward +X
    a = -np.unwrap(heading)  # the turn that faces each frame's forward onto +Z

    def turned(v, angle):  # about +Y by angle
        c, s = np.cos(angle), np.sin(angle)
        return np.stack(
            [c * v[..., 0] + s * v[..., 2], v[..., 1], -s * v[..., 0] + c * v[..., 2]], -1
        )

    frames = len(p)
    velocity = turned(p[1:, 0] - p[:-1, 0], a[1:])
    relative = p[:, 1:] - p[:, :1] * np.array([1.0, 0.0, 1.0])
    ric = turned(relative, a[:, None]).reshape(frames, -1)
    out = np.zeros((frames - 1, 263))
    out[:, 0] = np.diff(a) / 2
    out[:, 1:3] = velocity[:, [0, 2]]
    out[:, 3] = p[:-1, 0, 1]
    out[:, 4:67] = ric[:-1]
    return out


def test_humanml3d_feature_vectors_come_back_to_their_joints(tmp_path):
    """CMU 01_01 written as HumanML3D joints (normalised: the first frame faces +Z at the
    origin), turned into 263-wide features by HumanML3D's recipe, reads back to the same
    joints (all but the last frame, which the recipe's velocities do not reach)."""
    joints_file = tmp_path / "cmu.npy"
    motionconv.write(first_frames(read(CMU), 600), joints_file)
    joints = np.load(joints_file, allow_pickle=False).astype(np.float64)
    vectors = tmp_path / "000021_vecs.npy"
    np.save(vectors, humanml3d_features(joints).astype(np.float32))
    motion = read(vectors)
    assert motion.meta["source_format"] == "joints" and motion.frame_count == len(joints) - 1
    height = float(np.ptp(joints[..., 1], axis=1).max())
    assert np.abs(world_positions(motion) - joints[:-1]).max() < 1e-4 * height


def test_a_model_file_gives_the_takes_own_bone_lengths(tmp_path):
    """-r model=: a tiny fake SMPL model (random template, blend shapes and regressor, the
    SMPL tree): the rest joints are J_regressor . (v_template + shapedirs . betas), with
    the take's betas, and the pelvis stands at its rest joint plus trans."""
    rng = np.random.default_rng(11)
    vertices, shapes = 60, 10
    parents = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21]
    model = {
        "v_template": rng.normal(0, 0.5, (vertices, 3)),
        "shapedirs": rng.normal(0, 0.01, (vertices, 3, shapes)),
        "J_regressor": rng.dirichlet(np.ones(vertices), 24),
        "kintree_table": np.array([[2**32 - 1] + parents[1:], list(range(24))]),
    }
    model_file = tmp_path / "SMPL_NEUTRAL.npz"
    np.savez(model_file, **model)
    betas = rng.normal(0, 1, shapes)
    frames = 10
    poses = known_poses(frames, 24, seed=2)
    trans = rng.normal(0, 0.3, (frames, 3))
    take = tmp_path / "take.pkl"
    take.write_bytes(
        pickle.dumps(
            {
                "global_orient": poses[:, 0],
                "body_pose": poses[:, 1:].reshape(frames, 69),
                "transl": trans,
                "betas": np.tile(betas, (frames, 1)),
                "fps": 30.0,
            }
        )
    )
    motion = read(take, model=str(model_file))
    expected = model["J_regressor"] @ (model["v_template"] + model["shapedirs"] @ betas)
    rest = ops.rest_world(motion.skeleton)[1]
    assert np.abs(rest - expected).max() < 1e-9
    assert np.abs(world_positions(motion)[:, 0] - (expected[0] + trans)).max() < 1e-9
    assert angle_between(local_matrices(motion), axis_angle_matrices(poses)).max() < 1e-6
    with pytest.raises(motionconv.ReadError, match="no such model file"):
        read(take, model=str(tmp_path / "missing.npz"))


# ---- joblib containers (WHAM, 4D-Humans) -----------------------------------------------


@pytest.mark.parametrize(
    "compress",
    [0, 3, ("gzip", 3), ("bz2", 3), ("xz", 3), ("lzma", 3), ("lz4", 3)],
    ids=["plain", "zlib", "gzip", "bz2", "xz", "lzma", "lz4"],
)
def test_a_wham_output_reads_per_subject(tmp_path, compress):
    """joblib's layout, plain and in every compression joblib writes (lz4 through the
    research extra), read by our own unpickler."""
    joblib = require_module("joblib")
    if isinstance(compress, tuple) and compress[0] == "lz4":
        require_module("lz4")
    frames = 20
    poses = [known_poses(frames, 24, seed=s) for s in (3, 4)]
    for p in poses:
        p[:, 0] *= 0.1
    results = {
        k: {
            "pose_world": p.reshape(frames, 72),
            "trans_world": np.full((frames, 3), float(k)),
            "betas": np.zeros((frames, 10)),
            "frame_ids": np.arange(frames),
        }
        for k, p in enumerate(poses)
    }
    path = tmp_path / "wham_output.pkl"
    joblib.dump(results, path, compress=compress)
    for subject in (0, 1):
        with pytest.warns(motionconv.MotionConvWarning, match="30 fps assumed"):
            motion = motionconv.read(path, subject=subject, fps=None)
        matrices = axis_angle_matrices(poses[subject])
        assert angle_between(local_matrices(motion), matrices).max() < 1e-6
        assert np.allclose(world_positions(motion)[:, 0], PELVIS + subject)


def test_a_joblib_pickle_that_would_run_code_is_refused(tmp_path):
    joblib = require_module("joblib")
    target = tmp_path / "pwned.txt"
    path = tmp_path / "evil.pkl"
    joblib.dump({"pose_world": np.zeros((2, 72)), "x": [WritesAFile(target)]}, path)
    with pytest.raises(motionconv.ReadError, match="refused to unpickle"):
        motionconv.read(path, format="smpl")
    objects = tmp_path / "objects.pkl"  # an array of objects: a nested pickle
    joblib.dump({"pose_world": np.array([WritesAFile(target)], dtype=object)}, objects)
    with pytest.raises(motionconv.ReadError, match="refused to unpickle"):
        motionconv.read(objects, format="smpl")
    assert not target.exists()


def test_a_4d_humans_track_reads_in_the_cameras_view_turned_upright(tmp_path):
    """PHALP's per-frame dicts: two people, the second missing from one frame (its last
    pose held, with a warning); rotations are the file's matrices, the root's turned a half
    turn about X (the camera's y points down)."""
    joblib = require_module("joblib")
    frames = 12
    poses = [axis_angle_matrices(known_poses(frames, 24, seed=s)) for s in (8, 9)]
    camera = np.stack([np.linspace(0, 1, frames), np.full(frames, 0.2), np.full(frames, 5.0)], 1)
    data = {}
    for f in range(frames):
        ids = [1, 2] if f != 5 else [1]
        data[f"img_{f:06d}.jpg"] = {
            "tracked_ids": ids,
            "smpl": [
                {
                    "global_orient": poses[i - 1][f, :1],
                    "body_pose": poses[i - 1][f, 1:],
                    "betas": np.zeros(10),
                }
                for i in ids
            ],
            "camera": [camera[f] + i for i in ids],
            "time": f,
        }
    path = tmp_path / "demo_video.pkl"
    joblib.dump(data, path, compress=3)
    flip = np.diag([1.0, -1.0, -1.0])
    first = read(path, fps=30.0)
    assert angle_between(local_matrices(first)[:, 1:], poses[0][:, 1:]).max() < 1e-6
    assert angle_between(local_matrices(first)[:, 0], flip @ poses[0][:, 0]).max() < 1e-6
    assert np.allclose(world_positions(first)[:, 0], PELVIS + (camera + 1) * [1, -1, -1])
    with pytest.warns(motionconv.MotionConvWarning, match="not tracked in 1 frame"):
        second = motionconv.read(path, fps=30.0, subject=1)
    held = local_matrices(second)[5]
    assert angle_between(held[1:], poses[1][4, 1:]).max() < 1e-6


def test_a_joblib_file_reads_without_joblib(tmp_path, capsys, monkeypatch):
    """joblib's layout is read by our own unpickler: joblib need not be importable (and
    no version of its unpickler is ever reached)."""
    import sys

    joblib = require_module("joblib")
    path = tmp_path / "wham_output.pkl"
    trans = np.arange(6.0).reshape(2, 3)
    joblib.dump({0: {"pose_world": np.zeros((2, 72)), "trans_world": trans}}, path, compress=3)
    for name in [m for m in sys.modules if m.startswith("joblib")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "joblib", None)  # import joblib now fails
    motion = read(path, fps=30.0)
    assert np.allclose(world_positions(motion)[:, 0], PELVIS + trans)
    assert "joblib" not in sys.modules or sys.modules["joblib"] is None


def test_a_pickle_claiming_a_huge_memo_fails_fast(tmp_path):
    """A mutation found this: a pickle whose memo index claims billions of entries made
    the unpickler page for half a minute; under the memory cap it is one ReadError."""
    import time

    path = tmp_path / "memo.pkl"
    # PROTO 4, an empty dict, LONG_BINPUT at index 2**31, STOP
    path.write_bytes(b"\x80\x04}r" + (2**31).to_bytes(4, "little") + b".")
    start = time.perf_counter()
    with pytest.raises(motionconv.ReadError, match="memory|pickle"):
        motionconv.read(path, format="smpl")
    assert time.perf_counter() - start < 5


# ---- torch.save archives (GVHMR) ----------------------------------------------------------

GVHMR = ROOT / "tests" / "data" / "research" / "gvhmr_like_10.pt"


def test_a_gvhmr_result_reads_without_pytorch(tmp_path):
    """A torch.save archive made with PyTorch 2.13 (tests/data/research/PROVENANCE.md):
    GVHMR's smpl_params_global, one tensor a transposed view and one a slice of a larger
    storage. Its tensors read as the arrays saved beside it, and the take's rotations are
    the file's axis-angles, with no PyTorch installed."""
    truth = np.load(GVHMR.with_name("gvhmr_like_10_truth.npz"))
    motion = read(GVHMR, fps=30.0)  # told apart by content
    assert motion.meta["smpl:layout"] == "GVHMR smpl_params_global"
    poses = np.zeros((10, 24, 3))
    poses[:, 0] = truth["orient"]
    poses[:, 1:22] = truth["body"].reshape(10, 21, 3)
    assert angle_between(local_matrices(motion), axis_angle_matrices(poses)).max() < 1e-6
    assert np.abs(world_positions(motion)[:, 0] - (PELVIS + truth["transl"])).max() < 1e-6
    assert np.allclose(motion.meta["smpl:betas"], truth["betas"][0])


def test_a_torch_archive_that_would_run_code_is_refused(tmp_path):
    import zipfile

    target = tmp_path / "pwned.txt"
    path = tmp_path / "evil.pt"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("evil/data.pkl", pickle.dumps({"global_orient": WritesAFile(target)}))
        archive.writestr("evil/version", "3\n")
    with pytest.raises(motionconv.ReadError, match="refused to unpickle"):
        motionconv.read(path, format="smpl")
    assert not target.exists()


def test_an_amass_smplx_file_as_amass_lays_it_out_is_recognised(tmp_path):
    """AMASS's SMPL-X files begin with gender (not poses or trans), carry the split keys
    beside poses, and a dict of marker ids (a pickled object array)."""
    _, poses, trans = amass_file(tmp_path, 165)
    flat = poses.reshape(len(poses), -1)
    path = tmp_path / "stageii.npz"
    with open(path, "wb") as fh:
        np.savez(
            fh,
            gender=np.array("male"),
            surface_model_type=np.array("smplx"),
            mocap_frame_rate=np.array(120.0),
            mocap_time_length=np.array(len(poses) / 120.0),
            markers_latent_vids=np.array({"C7": 3832, "CLAV": 5533}, dtype=object),
            trans=trans,
            poses=flat,
            betas=np.zeros(16),
            num_betas=np.array(16),
            root_orient=flat[:, :3],
            pose_body=flat[:, 3:66],
        )
    motion = read(path)
    assert motion.meta["smpl:family"] == "smplx" and motion.fps == 120.0
    assert (
        angle_between(local_matrices(motion)[:, 1:], axis_angle_matrices(poses)[:, 1:]).max() < 1e-6
    )


def test_one_sample_of_features_in_a_leading_axis_reads(tmp_path):
    joints_file = tmp_path / "cmu.npy"
    motionconv.write(first_frames(read(CMU), 200), joints_file)
    joints = np.load(joints_file, allow_pickle=False).astype(np.float64)
    path = tmp_path / "momask_vecs.npy"
    np.save(path, humanml3d_features(joints)[None].astype(np.float32))  # (1, F, 263)
    assert read(path).frame_count == len(joints) - 1


def test_a_kit_ml_clip_in_millimetres_comes_back_where_its_joints_were(tmp_path):
    """KIT-ML's 21 joints, made here by a forward kinematics of a body of KIT's tree (its
    bones along KIT's rest directions, lengths of the test's own) and saved in millimetres,
    as KIT's files are: read (with a warning naming the unit), every joint within 1e-4 of
    the height."""
    from motionconv import Motion, Skeleton

    parents = [-1, 0, 1, 2, 3, 3, 5, 6, 3, 8, 9, 0, 11, 12, 13, 14, 0, 16, 17, 18, 19]
    directions = np.array(
        [[0, 0, 0], [0, 1, 0], [0, 1, 0], [0, 1, 0], [0, 1, 0], [1, 0, 0], [0, -1, 0],
         [0, -1, 0], [-1, 0, 0], [0, -1, 0], [0, -1, 0], [1, 0, 0], [0, -1, 0], [0, -1, 0],
         [0, 0, 1], [0, 0, 1], [-1, 0, 0], [0, -1, 0], [0, -1, 0], [0, 0, 1], [0, 0, 1]],
        dtype=float,
    )  # fmt: skip
    rng = np.random.default_rng(21)
    offsets = directions * rng.uniform(0.08, 0.4, (21, 1))
    offsets[0] = [0.0, 1.0, 0.0]
    skeleton = Skeleton(
        names=tuple(f"j{k}" for k in range(21)),
        parents=np.array(parents),
        rest_translations=offsets,
        rest_rotations=np.tile([0.0, 0.0, 0.0, 1.0], (21, 1)),
    )
    frames = 40
    turns = rng.uniform(-0.3, 0.3, (frames, 21, 3))
    local = np.stack([rot.axis_angle_to_quat(np.eye(3)[a], turns[..., a]) for a in range(3)])
    q = rot.quat_multiply(rot.quat_multiply(local[0], local[1]), local[2])
    moves = np.broadcast_to(offsets, (frames, 21, 3)).copy()
    moves[:, 0, 0] = np.linspace(0, 1, frames)
    joints = ops.forward_kinematics(
        Motion(skeleton=skeleton, fps=12.5, rotations=q, translations=moves)
    )[0]
    path = tmp_path / "00001.npy"
    np.save(path, (1000 * joints).astype(np.float32))
    with pytest.warns(motionconv.MotionConvWarning, match="millimetres"):
        motion = motionconv.read(path, fps=12.5)
    assert motion.meta["joints:layout"] == "KIT-ML" and motion.fps == 12.5
    height = float(np.ptp(joints[..., 1], axis=1).max())
    assert np.abs(world_positions(motion) - joints).max() < 1e-4 * height


@pytest.mark.parametrize("where", ["npy", "npz"])
def test_a_shape_claiming_more_than_the_file_holds_reads_nothing(tmp_path, where):
    """A .npy header (alone, or an .npz member's) claiming a petabyte of float64 in a file
    of a few hundred bytes: one ReadError before any of it is read or allocated."""
    import io
    import time
    import zipfile

    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f8", "fortran_order": False, "shape": (2**40, 22, 3)}
    )
    data = header.getvalue() + b"\0" * 64
    path = tmp_path / f"huge.{where}"
    if where == "npy":
        path.write_bytes(data)
    else:
        with zipfile.ZipFile(path, "w") as archive:
            archive.writestr("poses.npy", data)
    start = time.perf_counter()
    with pytest.raises(motionconv.ReadError, match="cut short"):
        motionconv.read(path, format="joints" if where == "npy" else "smpl")
    assert time.perf_counter() - start < 5


def hard_poses(order: str, frames: int = 12) -> np.ndarray:
    """(F, 52, 3) axis-angles at the hard places: half turns about slanted axes, no turn,
    and, for ``order``, its middle axis at +-90 degrees (gimbal lock) with the outer two
    angles moving."""
    rng = np.random.default_rng(len(order) + ord(order[0]))
    poses = np.zeros((frames, 52, 3))
    axes = rng.normal(size=(52, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    poses[:, 1::3] = np.pi * axes[1::3]  # half turns
    t = np.linspace(-1.0, 1.0, frames)
    for j in range(2, 52, 3):  # gimbal lock in ``order``: the middle angle at +-90 degrees
        angles = np.stack([0.7 * t, np.full(frames, np.pi / 2 * (-1) ** j), -0.4 * t], -1)
        q = rot.euler_to_quat(angles, order)
        poses[:, j] = rot_vectors(rot.quat_to_matrix(q))
    poses[:, 0] = rot_vectors(axis_angle_matrices(np.array([np.pi / 2, 0.0, 0.0])))
    return poses


@pytest.mark.parametrize("order", ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"])
def test_half_turns_and_gimbal_lock_survive_bvh_in_every_order(tmp_path, order):
    """An AMASS take of half turns and, in ``order``, gimbal-locked joints, written as BVH
    with that Euler order: each joint's local rotation is the file's within 1e-6 rad, and
    three.js plays the joints where our reader puts them."""
    from ...support import three_name, threejs_positions

    poses = hard_poses(order)
    path = tmp_path / "hard.npz"
    with open(path, "wb") as fh:
        np.savez(fh, poses=poses.reshape(len(poses), -1), trans=np.zeros((len(poses), 3)),
                 mocap_framerate=np.array(30.0))  # fmt: skip
    source = read(path)
    out = tmp_path / "hard.bvh"
    motionconv.write(source, out, rotation_order=order)
    written = read(out)
    order_of = [written.skeleton.index(n) for n in source.skeleton.names]
    expected = axis_angle_matrices(poses)
    expected[:, 0] = Z_TO_Y @ expected[:, 0]
    assert angle_between(local_matrices(written)[:, order_of], expected).max() < 1e-6
    names, played, _ = threejs_positions(out)
    where = {n: i for i, n in enumerate(names)}
    unit = ops.UNIT_METRES[written.meta["units"]]  # three.js plays the file's numbers
    theirs = played[:, [where[three_name(n)] for n in source.skeleton.names]] * unit
    height = ops.skeleton_height(source.skeleton)
    assert np.abs(theirs - world_positions(source)).max() < 1e-4 * height


def test_the_smpl_write_keeps_half_turns(tmp_path):
    """Written back as AMASS, half turns and gimbal-locked joints keep their rotations."""
    poses = hard_poses("ZXY")
    path = tmp_path / "hard.npz"
    with open(path, "wb") as fh:
        np.savez(fh, poses=poses.reshape(len(poses), -1), trans=np.zeros((len(poses), 3)),
                 mocap_framerate=np.array(30.0))  # fmt: skip
    again = tmp_path / "again.npz"
    motionconv.write(read(path), again)
    with np.load(again, allow_pickle=False) as z:
        written = z["poses"].reshape(len(poses), 52, 3)
    got = axis_angle_matrices(written)[:, 1:22]
    assert angle_between(got, axis_angle_matrices(poses)[:, 1:22]).max() < 1e-5
