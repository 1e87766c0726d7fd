"""FBX facts that reading and writing both use: the binary magic and versions, the file id
set, time (ticks and time modes), rotation orders and axes, and key interpolation flags.
Nothing here reads or writes a file."""

from __future__ import annotations

# ---- the binary container -------------------------------------------------------------

MAGIC = b"Kaydara FBX Binary  \x00"
HEADER_BYTES = 27  # the magic, 0x1A 0x00, the version (uint32)
OLDEST_READ, NEWEST_READ = 7000, 7700  # FBX 6 names its objects instead of numbering them
WIDE_RECORDS_FROM = 7500  # node records with 64-bit offsets and counts
WRITTEN_VERSION = 7400

# The FileId, the CreationTime and the footer's code belong together (the SDK derives the
# code from the other two): this is the one set other exporters write too, so importers
# that check it accept the file.
FILE_ID = bytes.fromhex("28b32aebb624ccc2bfc8b02aa92bfcf1")
CREATION_TIME = "1970-01-01 10:00:00:000"
FOOTER_CODE = bytes.fromhex("fabcab09d0c8d466b176fb831cf7267e")
FOOTER_MAGIC = bytes.fromhex("f85a8c6adef5d97eece90ce3758f290b")

# ---- time ------------------------------------------------------------------------------

TICKS_PER_SECOND = 46_186_158_000
CUSTOM_TIME_MODE = 14  # the frame rate is GlobalSettings' CustomFrameRate
# GlobalSettings TimeMode -> frames per second (7 and 8 are drop-frame NTSC variants)
TIME_MODES = {
    1: 120.0,
    2: 100.0,
    3: 60.0,
    4: 50.0,
    5: 48.0,
    6: 30.0,
    7: 30.0,
    8: 30000 / 1001,
    9: 30000 / 1001,
    10: 25.0,
    11: 24.0,
    12: 1000.0,
    13: 24000 / 1001,
    15: 96.0,
    16: 72.0,
    17: 60000 / 1001,
    18: 119.88,
}
DROP_FRAME_MODES = (7, 8)

# ---- rotations and axes --------------------------------------------------------------

# RotationOrder: the axes in the order they are applied (eEulerXYZ = 0: X first, so it
# stands last in the matrix product R = Rz Ry Rx).
ORDERS = ("XYZ", "XZY", "YZX", "YXZ", "ZXY", "ZYX")
AXIS = {"X": 0, "Y": 1, "Z": 2}


def rotation_order(value: object) -> str:
    """The axes a RotationOrder value applies, first first: one of ORDERS. eSphericXYZ (6)
    turns as eEulerXYZ does (the FBX SDK evaluates it so); anything else out of range (a
    damaged or unknown value) as eEulerXYZ, the default."""
    try:
        order = int(value)  # type: ignore[call-overload]
    except (TypeError, ValueError, OverflowError):
        return ORDERS[0]
    return ORDERS[order] if 0 <= order < len(ORDERS) else ORDERS[0]


# ---- animation curves ------------------------------------------------------------------

# KeyAttrFlags: how a key runs to the next one ...
CONSTANT, LINEAR, CUBIC = 0x2, 0x4, 0x8
# ... and, for cubic keys, which of its tangent data is in force (FbxAnimCurveDef).
TANGENT_USER, TANGENT_BREAK = 0x400, 0x800
WEIGHTED_RIGHT, WEIGHTED_NEXT_LEFT = 0x1000000, 0x2000000
VELOCITY_RIGHT, VELOCITY_NEXT_LEFT = 0x10000000, 0x20000000
DEFAULT_WEIGHT = 1 / 3  # a tangent's weight when none is given
