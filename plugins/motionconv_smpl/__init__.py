"""Research motion for motionconv: SMPL-family parameters (AMASS, AIST++, pose
estimators) and arrays of joint positions (HumanML3D, KIT-ML, MDM), recognised by content
(``.npz``, ``.npy`` and ``.pkl`` say nothing), every pickle read with a restricted
unpickler (``safe_load``)."""

from __future__ import annotations

from motionconv.plugin_api import FormatSpec, Option, hookimpl

SMPL_READ = (
    Option(
        "fps",
        float,
        None,
        "the frame rate, where the file has none (pose estimators' outputs: 30 is assumed, "
        "with a warning) or to override it",
        above=0,
    ),
    Option(
        "up",
        str,
        "auto",
        "the file's up axis; auto: Z for AMASS, Y for AIST++ and pose estimators",
        ("auto", "Y", "Z"),
    ),
    Option("subject", int, 0, "which tracked person to read (WHAM: one dict per subject)", min=0),
    Option(
        "model",
        str,
        None,
        "your SMPL, SMPL-H or SMPL-X model file (.npz, or a .pkl that unpickles safely): the "
        "rest joints become J_regressor . (v_template + shapedirs . betas), so the take's "
        "own body shape gives its bone lengths; default: the neutral body's",
    ),
)
JOINTS_READ = (
    Option(
        "fps",
        float,
        None,
        "the frame rate; default: MDM's 20, a Kinect CSV's timestamps, else the layout's "
        "(HumanML3D 20, KIT-ML 12.5, the video layouts 30) "
        "with a warning",
        above=0,
    ),
    Option("sample", int, 0, "which of MDM's samples to read (motionconv info lists them)", min=0),
    Option(
        "units",
        str,
        "auto",
        "the positions' length unit; auto: metres, or millimetres or centimetres when the "
        "figure stands that many units tall, or its bones are that many times an adult's "
        "(with a warning)",
        ("auto", "m", "cm", "mm"),
    ),
    Option(
        "layout",
        str,
        "auto",
        "the joints' layout; auto: by the joint count (22 HumanML3D, 21 KIT-ML, 17 "
        "Human3.6M, 33 BlazePose, 25 Kinect v2)",
        ("auto", "humanml3d", "kit", "h36m", "blazepose", "kinect"),
    ),
    Option(
        "up",
        str,
        "auto",
        "a video estimator's up axis; auto: the way its head stands above its feet",
        ("auto", "X", "Y", "Z", "+X", "-X", "+Y", "-Y", "+Z", "-Z"),
    ),
    Option(
        "path",
        str,
        "auto",
        "a video estimator's root-relative take (hips that never move): auto recovers its "
        "path over the floor from its planted feet; off keeps the file's root",
        ("auto", "off"),
    ),
)

SMPL_WRITE = (
    Option(
        "fps",
        float,
        None,
        "the frame rate to write (mocap_framerate); default: the motion's own",
        above=0,
    ),
)
JOINTS_WRITE = (Option("fps", float, 20.0, "the frame rate to write (HumanML3D's is 20)", above=0),)

# dict keys of SMPL parameter files, as they appear near a file's start
SMPL_KEYS = (
    b"poses",
    b"trans",
    b"root_orient",
    b"pose_body",
    b"betas",
    b"mocap_frame",
    b"surface_model_type",
    b"smpl_poses",
    b"smpl_trans",
    b"smpl_loss",
    b"smpl_scaling",
    b"global_orient",
    b"body_pose",
    b"pose_world",
    b"smpl_params_global",
    b"tracked_ids",
    b"gender",
    b"dmpls",
    b"num_betas",
    b"mocap_time_length",
)
JOINT_SHAPES = ((22, 3), (21, 3), (66,), (263,), (251,), (17, 3), (33, 3), (33, 4), (25, 3))
JOINT_SHAPES += ((543, 3), (51,), (99,))
# .npz members that hold a video lifter's joints (DigiGait's pose_3d, ...)
JOINT_MEMBERS = (b"pose_3d", b"positions_3d", b"keypoints_3d", b"keypoints3d", b"joints_3d")
JOINT_MEMBERS += (b"joints3d", b"pred_3d", b"kpts3d", b"poses_3d")


def _npy_shape(head: bytes) -> tuple[tuple[int, ...], bool] | None:
    """The shape and whether it holds objects, from a ``.npy`` header."""
    import ast

    if not head.startswith(b"\x93NUMPY") or len(head) < 12:
        return None
    size = (
        int.from_bytes(head[8:10], "little")
        if head[6] == 1
        else int.from_bytes(head[8:12], "little")
    )
    start = 10 if head[6] == 1 else 12
    try:
        header = ast.literal_eval(head[start : start + size].decode("latin1"))
        return tuple(header["shape"]), "O" in str(header["descr"])
    except (ValueError, SyntaxError, KeyError, TypeError, UnicodeDecodeError):
        return None


def _inflated(head: bytes) -> bytes:
    """The start of a joblib file compressed as joblib compresses (zlib, gzip, xz, lzma,
    lz4), as far as ``head`` goes and at most 64 kB of it; bz2 shows nothing this early
    (a ``.pkl`` is the smpl format's all the same: its ``claims``)."""
    import lzma
    import zlib

    try:
        if head[:1] == b"\x78" or head[:2] == b"\x1f\x8b":
            wbits = zlib.MAX_WBITS | (16 if head[:1] == b"\x1f" else 0)
            return zlib.decompressobj(wbits).decompress(head, 1 << 16)
        if head[:5] == b"\xfd7zXZ" or head[:2] == b"\x5d\x00":
            return lzma.LZMADecompressor().decompress(head, 1 << 16)
        if head[:4] == b"\x04\x22\x4d\x18":
            from lz4.frame import LZ4FrameDecompressor

            return LZ4FrameDecompressor().decompress(head, 1 << 16)
    except (zlib.error, lzma.LZMAError, ImportError, RuntimeError, EOFError):
        return b""
    return head


def sniff_smpl(head: bytes) -> bool:
    """An ``.npz`` whose first member is an SMPL key, a torch.save archive or a pickle
    (joblib's too, zlib compressed or not) holding SMPL keys."""
    head = _inflated(head)
    if head.startswith(b"PK\x03\x04"):
        name_length = int.from_bytes(head[26:28], "little")
        member = head[30 : 30 + name_length]
        if member.endswith(b"/data.pkl"):  # a torch.save archive (GVHMR's results)
            return True
        first = member.removesuffix(b".npy")
        return first in SMPL_KEYS or first.startswith(b"mocap_frame")
    shape = _npy_shape(head)
    if shape is not None:
        return bool(shape[1] and any(k in head for k in SMPL_KEYS) and b"motion" not in head)
    return head[:1] == b"\x80" and any(key in head for key in SMPL_KEYS)


def sniff_joints(head: bytes) -> bool:
    """A ``.npy`` of joint positions (by its shape), MDM's pickled dict of them, an
    ``.npz`` whose first member is a lifter's joints, a landmark JSON or a Kinect CSV."""
    from .video_files import is_kinect_csv, is_landmark_json

    if head.startswith(b"PK\x03\x04"):
        name_length = int.from_bytes(head[26:28], "little")
        return head[30 : 30 + name_length].removesuffix(b".npy") in JOINT_MEMBERS
    if is_landmark_json(head) or is_kinect_csv(head):
        return True
    shape = _npy_shape(head)
    if shape is None:
        return False
    dims, objects = shape
    if objects:  # MDM's dict: its first key, before the samples' array
        return b"motion" in head
    return dims[-2:] in JOINT_SHAPES or dims[-1:] in JOINT_SHAPES


@hookimpl
def motionconv_register_formats(register) -> None:
    register(
        FormatSpec(
            name="smpl",
            extensions=(".npz", ".pkl", ".pt"),
            description="SMPL, SMPL-H and SMPL-X parameters: AMASS .npz, AIST++ .pkl, pose "
            "estimators' outputs (WHAM, 4D-Humans, GVHMR's .pt, global_orient/body_pose dicts)",
            reader="motionconv_smpl.reader:read_smpl",
            writer="motionconv_smpl.writers:write_smpl",
            prepare="motionconv_smpl.writers:prepare_smpl",
            sniff=sniff_smpl,
            read_options=SMPL_READ,
            write_options=SMPL_WRITE,
            extra="research",
            claims=(".pkl", ".pt"),
            cannot_hold=("scale", "tracking flags", "timestamps", "joint translations"),
        )
    )
    register(
        FormatSpec(
            name="joints",
            extensions=(".npy",),
            description="joint positions: HumanML3D new_joints (22), KIT-ML (21), MDM "
            "results.npy (one sample); video estimators: Human3.6M-17 (VideoPose3D, "
            "MotionBERT), BlazePose-33 (MediaPipe JSON, FreeMoCap), Kinect v2 CSV",
            reader="motionconv_smpl.joints:read_joints",
            writer="motionconv_smpl.writers:write_joints",
            prepare="motionconv_smpl.writers:prepare_joints",
            sniff=sniff_joints,
            read_options=JOINTS_READ,
            write_options=JOINTS_WRITE,
            claims=(".npy",),  # an array no sniffer knows: its reader says what it holds
            folder_files=(
                "output_data/mediapipe_body_3d_xyz.npy",
                "mediapipe_body_3d_xyz.npy",
                "output_data/mediapipe_skeleton_3d.npy",
            ),
        )
    )
