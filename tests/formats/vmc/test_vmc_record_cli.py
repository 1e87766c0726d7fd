"""Issue 35: a recording is never lost. ``motionconv record`` takes the writing flags every
command takes (``-w ground=off`` among them), checks them all before it listens, and when
the write still fails keeps what arrived in a file beside OUT that the error names."""

from __future__ import annotations

import threading

import numpy as np

import motionconv
from motionconv import ops

from ...support import MIXAMO_NAMED, read, require_module
from .loopback import RecordCommand, free_port, humanoid_world

require_module("pythonosc")

from motionconv_vmc.cli import RESCUE_SUFFIX  # noqa: E402
from motionconv_vmc.performance import on_humanoid, perform  # noqa: E402
from motionconv_vmc.player import play  # noqa: E402
from motionconv_vmc.protocol import parse_url  # noqa: E402


def short_take() -> motionconv.Motion:
    take = ops.resample(read(MIXAMO_NAMED), 30.0)
    return take.replace(
        rotations=take.rotations[:31], translations=take.translations[:31], times=None
    )


def sent_world(take: motionconv.Motion) -> tuple[list[str], np.ndarray]:
    return humanoid_world(on_humanoid(take))


def test_record_with_ground_off_writes_the_take(tmp_path, capsys):
    out = tmp_path / "take.bvh"
    take = short_take()
    command = RecordCommand(out, extra=("-w", "ground=off", "-w", "precision=5"))
    with command as url:
        play(perform(on_humanoid(take)), parse_url(url, "127.0.0.1"))
    assert command.code == 0, capsys.readouterr().err
    recorded = read(out)
    assert recorded.frame_count == 31
    names, ours = sent_world(take)
    _, theirs = humanoid_world(recorded, names)
    assert np.abs(theirs - ours).max() < 1e-4
    assert "internal error" not in capsys.readouterr().err


def test_a_bad_option_fails_before_listening(tmp_path, capsys):
    """Nothing is sent: a recorder that listened would wait for ever; this one says no at
    once, and the port stays free."""
    from motionconv.commands.main import main

    port = free_port()
    codes = []
    for extra in (["-w", "no_such_option=1"], ["-w", "ground=sideways"], ["--to", "nope"]):
        thread = threading.Thread(
            target=lambda e=extra: codes.append(
                main(["record", f"vmc://127.0.0.1:{port}", str(tmp_path / "t.bvh"), *e])
            ),
            daemon=True,
        )
        thread.start()
        thread.join(10)
        assert not thread.is_alive(), f"record {extra} listened instead of refusing"
    assert codes == [1, 1, 1]
    said = capsys.readouterr().err
    assert "no_such_option" in said and "sideways" in said and "nope" in said
    assert "internal error" not in said
    assert not (tmp_path / "t.bvh").exists()


def test_an_existing_output_is_refused_before_listening(tmp_path, capsys):
    from motionconv.commands.main import main

    out = tmp_path / "kept.bvh"
    out.write_text("mine")
    code = main(["record", f"vmc://127.0.0.1:{free_port()}", str(out)])
    assert code == 1 and "exists" in capsys.readouterr().err
    assert out.read_text() == "mine"


def test_a_write_that_fails_keeps_the_frames_beside_out(tmp_path, capsys):
    """OUT checked writable, then taken by a folder while the stream runs: the write
    fails, and the frames are in OUT.recovered.bvh, named in the one-line error."""
    out = tmp_path / "take.bvh"
    out.write_text("an older take")
    take = short_take()
    command = RecordCommand(out, extra=("--force",))
    with command as url:
        out.unlink()
        out.mkdir()  # something else takes the path while the take is recorded
        (out / "inside").write_text("not ours to replace")
        play(perform(on_humanoid(take)), parse_url(url, "127.0.0.1"))
    said = capsys.readouterr().err
    assert command.code == 1
    rescue = tmp_path / ("take.bvh" + RESCUE_SUFFIX)
    error = [line for line in said.splitlines() if "error" in line]
    assert len(error) == 1 and str(rescue) in error[0], said
    assert "internal error" not in said
    kept = read(rescue)
    assert kept.frame_count == 31
    names, ours = sent_world(take)
    _, theirs = humanoid_world(kept, names)
    assert np.abs(theirs - ours).max() < 1e-4
