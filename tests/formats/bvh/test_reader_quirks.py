"""Every quirk the BVH reader must handle, each checked by what a user would see."""

from __future__ import annotations

import numpy as np
import pytest

import motionconv
from motionconv import MotionConvWarning, ReadError, ops

from ...support import corpus_file, world_positions

QUIRKS = "synthetic-quirks"
BASE = "biovision-example-bvhio/example.bvh"


@pytest.fixture
def base(corpus):
    return motionconv.read(corpus / BASE)


def write_variant(tmp_path, corpus, transform, name="variant.bvh"):
    text = (corpus / BASE).read_text()
    path = tmp_path / name
    path.write_bytes(transform(text).encode("utf-8"))
    return path


@pytest.mark.parametrize(
    "name",
    [
        "crlf_bom",
        "cr_only",
        "trailing_blank_lines",
        "frame_header_spacing",
        "frame_header_case",
        "end_site_lowercase",
        "root_rotation_before_position",
    ],
)
def test_quirk_files_give_the_base_file_positions(corpus, base, name):
    motion = motionconv.read(corpus / QUIRKS / f"{name}.bvh")
    assert motion.skeleton.names == base.skeleton.names
    assert motion.frame_count == base.frame_count == 2
    np.testing.assert_allclose(world_positions(motion), world_positions(base), atol=1e-12)
    assert motion.skeleton.tip_parents.size == 5


def test_wrapped_frame_values_read_as_one_stream(corpus, base):
    motion = motionconv.read(corpus / QUIRKS / "frame_values_wrapped.bvh")
    assert motion.frame_count == 1
    np.testing.assert_allclose(world_positions(motion)[0], world_positions(base)[0], atol=1e-12)


@pytest.mark.parametrize(
    "name, declared", [("frames_fewer_than_declared", 5), ("frames_more_than_declared", 1)]
)
def test_declared_frame_count_disagreeing_trusts_the_data(corpus, name, declared):
    with pytest.warns(MotionConvWarning, match=f"declares {declared} frames but the data holds 2"):
        motion = motionconv.read(corpus / QUIRKS / f"{name}.bvh")
    assert motion.frame_count == 2


def test_huge_declared_frame_count_does_not_allocate(tmp_path, corpus):
    path = write_variant(
        tmp_path, corpus, lambda t: t.replace("Frames:    2", "Frames: 999999999999")
    )
    with pytest.warns(MotionConvWarning, match="999999999999"):
        assert motionconv.read(path).frame_count == 2


@pytest.mark.parametrize("name", ["nan_inf_values", "msvc_nan_tokens"])
def test_nan_is_an_error_naming_frame_and_channel(corpus, name):
    with pytest.raises(
        ReadError,
        match=r"line \d+: non-finite value .* frame 0, channel "
        r"Chest\.Xrotation",
    ):
        motionconv.read(corpus / QUIRKS / f"{name}.bvh")


def test_nan_interpolate_fills_from_neighbouring_frames(tmp_path, corpus, base):
    def put_nan(text):
        head, data = text.split("Frame Time: 0.033333\n")
        rows = [r.split() for r in data.strip().split("\n")]
        three = [rows[0], [str((float(a) + float(b)) / 2) for a, b in zip(*rows)], rows[1]]
        three[1][7] = "1.#QNAN"
        return (
            head.replace("Frames:    2", "Frames: 3")
            + "Frame Time: 0.033333\n"
            + "\n".join(" ".join(r) for r in three)
            + "\n"
        )

    path = write_variant(tmp_path, corpus, put_nan)
    with pytest.raises(ReadError, match="frame 1"):
        motionconv.read(path)
    with pytest.warns(MotionConvWarning, match="interpolated 1 non-finite"):
        motion = motionconv.read(path, nan="interpolate")
    assert motion.frame_count == 3
    assert np.isfinite(motion.rotations).all()


def test_zero_frame_time_is_a_clear_error_and_fps_option_reads_it(corpus):
    path = corpus / QUIRKS / "zero_frame_time.bvh"
    with pytest.raises(ReadError, match=r"line \d+: Frame Time must be positive.*fps=N"):
        motionconv.read(path)
    assert motionconv.read(path, fps=25).fps == 25


def test_zero_frames_is_a_skeleton_without_motion(corpus):
    motion = motionconv.read(corpus / QUIRKS / "zero_frames.bvh")
    assert motion.frame_count == 0 and motion.skeleton.joint_count == 18


def test_blender_dummy_root_with_zero_channels(corpus, base):
    motion = motionconv.read(corpus / QUIRKS / "blender_dummy_root_channels0.bvh")
    assert motion.skeleton.names[0] == "__0"
    assert motion.meta["bvh:channels"]["__0"] == []
    np.testing.assert_allclose(world_positions(motion)[:, 1:], world_positions(base), atol=1e-12)


def test_several_roots_make_one_skeleton(corpus, base):
    motion = motionconv.read(corpus / QUIRKS / "multiple_roots.bvh")
    assert motion.skeleton.roots == [0, 18]
    pos = world_positions(motion)
    np.testing.assert_allclose(pos[:, :18], world_positions(base), atol=1e-12)
    np.testing.assert_allclose(pos[:, 18:], world_positions(base), atol=1e-12)


def test_one_dof_joint_rotates_about_its_one_axis(corpus):
    motion = motionconv.read(corpus / QUIRKS / "one_dof_joint.bvh")
    layouts = motion.meta["bvh:channels"]
    joint = next(name for name, layout in layouts.items() if layout == ["Xrotation"])
    q = motion.rotations[:, motion.skeleton.index(joint)]
    np.testing.assert_allclose(q[:, 1:3], 0, atol=1e-15)


def test_odd_joint_names_are_kept_verbatim(corpus):
    motion = motionconv.read(corpus / QUIRKS / "odd_joint_names.bvh")
    for name in ("Bip01 Spine", "mixamorig:Neck", "head.L", "左肩"):
        assert name in motion.skeleton.names


def test_trailing_text_after_data_stops_with_a_warning(corpus):
    path = corpus_file("secondlife-opencollar/tilde-00_trailing_text.bvh")
    with pytest.warns(MotionConvWarning, match=r"line \d+: text after the motion data"):
        motion = motionconv.read(path)
    assert motion.frame_count == 2  # the two data lines before the text
    orders = {
        "".join(c[0] for c in layout if c.endswith("rotation"))
        for layout in motion.meta["bvh:channels"].values()
    }
    assert {"XZY", "YZX", "ZYX", "XYZ"} <= orders


def test_braces_sharing_lines_and_odd_spacing(tmp_path, corpus, base):
    def squash(text):
        head, motion_part = text.split("MOTION", 1)
        lines = [ln.strip() for ln in head.split("\n") if ln.strip()]
        out = []
        for ln in lines:
            if ln == "{" and out:
                out[-1] += " {"
            elif ln == "}" and out and out[-1].endswith("}"):
                out[-1] += "}"
            else:
                out.append("\t  " + ln.replace(" ", "   "))
        return "\n".join(out) + "\nMOTION" + motion_part

    path = write_variant(tmp_path, corpus, squash)
    assert "{" in path.read_text().split("\n")[1]
    motion = motionconv.read(path)
    np.testing.assert_allclose(world_positions(motion), world_positions(base), atol=1e-12)


def test_unknown_channels_are_skipped_without_misaligning(tmp_path, corpus, base):
    def add_scale(text):
        head, data = text.split("MOTION", 1)
        head = head.replace(
            "CHANNELS 3 Zrotation Xrotation Yrotation\n\t\tJOINT Neck",
            "CHANNELS 4 Zrotation Xscale Xrotation Yrotation\n\t\tJOINT Neck",
            1,
        )
        lines = data.split("\n")
        for i in range(len(lines)):
            vals = lines[i].split()
            if len(vals) > 10:
                vals.insert(7, "1.0")  # the Chest's Xscale column (after 6 root + 1)
                lines[i] = " ".join(vals)
        return head + "MOTION" + "\n".join(lines)

    path = write_variant(tmp_path, corpus, add_scale)
    assert "Xscale" in path.read_text()
    with pytest.warns(MotionConvWarning, match="Chest.Xscale"):
        motion = motionconv.read(path)
    np.testing.assert_allclose(world_positions(motion), world_positions(base), atol=1e-12)


def test_exponent_and_negative_zero_numbers(tmp_path, corpus, base):
    def exponents(text):
        head, data = text.split("Frame Time: 0.033333\n")
        rows = []
        for row in data.strip().split("\n"):
            vals = [
                f"{float(v):e}".replace("e+0", "e+00").replace("e-0", "e-00")
                if float(v)
                else "-0.000000"
                for v in row.split()
            ]
            rows.append(" ".join(vals))
        return head + "Frame Time: .0333333\n" + "\n".join(rows) + "\n"

    path = write_variant(tmp_path, corpus, exponents)
    assert "e+001" in path.read_text() and "-0.000000" in path.read_text()
    motion = motionconv.read(path)
    assert motion.fps == 30
    np.testing.assert_allclose(world_positions(motion), world_positions(base), atol=1e-12)


def test_position_channels_absolute_or_additive(corpus):
    additive = motionconv.read(corpus / "makehuman" / "walk1.bvh")
    assert additive.meta["bvh:position_channels"] == "additive"
    root_offset = additive.skeleton.rest_translations[0]
    forced = motionconv.read(corpus / "makehuman" / "walk1.bvh", position_channels="absolute")
    np.testing.assert_allclose(
        world_positions(additive)[:, 0] - world_positions(forced)[:, 0],
        np.broadcast_to(root_offset, (additive.frame_count, 3)),
        atol=1e-12,
    )
    absolute = motionconv.read(corpus / "bvh-toolbox" / "walk01.bvh")
    assert absolute.meta["bvh:position_channels"] == "absolute"


def test_position_channels_on_a_non_root_joint(corpus):
    motion = motionconv.read(corpus_file("secondlife-opencollar/StiffNeck.bvh"))
    neck = motion.skeleton.index("neck")
    assert motion.meta["bvh:channels"]["neck"][:3] == ["Xposition", "Yposition", "Zposition"]
    # Frame 0 repeats the OFFSET (absolute): the neck sits at its rest offset.
    np.testing.assert_allclose(
        motion.translations[0, neck], motion.skeleton.rest_translations[neck], atol=1e-12
    )


@pytest.mark.parametrize("units, factor", [("m", 1.0), ("cm", 0.01), ("mm", 0.001), ("in", 0.0254)])
def test_units_option_scales_into_metres(corpus, units, factor):
    path = corpus / "bvh-toolbox" / "walk01.bvh"
    motion = motionconv.read(path, units=units)
    metres = motionconv.read(path, units="m")
    np.testing.assert_allclose(
        world_positions(motion), factor * world_positions(metres), atol=1e-12
    )


def test_units_auto_gives_a_person_sized_skeleton(corpus):
    for rel, unit in [
        ("bvh-toolbox/walk01.bvh", "cm"),
        ("assimp-testmodels/Boxing_Toes.bvh", "cm"),
        ("pfnn-fairmotion/pfnn_hierarchy.bvh", "m"),
        (BASE, "in"),
    ]:
        motion = motionconv.read(corpus / rel)
        assert motion.meta["units"] == unit, rel
        assert 1.0 < ops.skeleton_height(motion.skeleton) < 2.5


def test_latin1_names_are_read_with_a_warning(tmp_path, corpus):
    path = tmp_path / "latin1.bvh"
    text = (corpus / BASE).read_text().replace("LeftHand", "Mão")
    path.write_bytes(text.encode("latin-1"))
    with pytest.warns(MotionConvWarning, match="Latin-1"):
        assert "Mão" in motionconv.read(path).skeleton.names


def test_duplicate_joint_names_are_made_unique_and_restored_on_write(tmp_path, corpus):
    text = (corpus / BASE).read_text().replace("JOINT RightHand", "JOINT LeftHand")
    path = tmp_path / "dup.bvh"
    path.write_text(text)
    with pytest.warns(MotionConvWarning, match="duplicate joint name"):
        motion = motionconv.read(path)
    assert "LeftHand_2" in motion.skeleton.names
    out = tmp_path / "out.bvh"
    motionconv.write(motion, out)
    assert out.read_text().count("JOINT LeftHand\n") == 2


@pytest.mark.parametrize(
    "edit, message",
    [
        (
            lambda t: t.replace("OFFSET\t 0.00\t 5.21\t 0.00", "OFFSET 0.00 5.21"),
            "OFFSET expects 3",
        ),
        (
            lambda t: t.replace(
                "CHANNELS 3 Zrotation Xrotation Yrotation\n\t\tJOINT Neck",
                "CHANNELS 3 Zrotation Xrotation\n\t\tJOINT Neck",
                1,
            ),
            "CHANNELS declares 3 channels but lists 2",
        ),
        (lambda t: t.split("MOTION")[0], "no MOTION section"),
        (lambda t: t.replace("}\nMOTION", "MOTION", 1), "missing '}'"),
        (lambda t: t.replace("Frame Time: 0.033333", "Frame Time: -1"), "Frame Time must be"),
        (lambda t: t.replace(" 13.09", " 13.x9", 1), "expected a number, got '13.x9'"),
        (lambda t: t.rstrip()[:-30], "the data ends inside frame 1"),
        (lambda t: "", "empty file"),
        (lambda t: "\x89PNG\r\n\x1a\n" + t, "not a BVH file"),
    ],
)
def test_malformed_input_is_a_read_error_with_a_line(tmp_path, corpus, edit, message):
    path = write_variant(tmp_path, corpus, edit)
    with pytest.raises(ReadError, match=message) as info:
        motionconv.read(path)
    assert str(path) in str(info.value)
    if "empty" not in message and "not a BVH" not in message:
        assert info.value.line is not None
