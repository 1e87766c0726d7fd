"""Research files made as an attacker would make them (tests/hostile_pickles.py, opcode by
opcode): read with the command line (convert and info, in a process of their own) and
with ``motionconv.read()``, nothing they carry runs, no run ends by a signal or a
timeout, every exit is 0 or 1 with at most 3 lines on stderr and no traceback, and the
caller's memory limit is what it was."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import motionconv

from .. import hostile_pickles as hp

ATTACKS = {
    "joblib-wrapper-reduce.pkl": hp.joblib_wrapper_reduce,
    "joblib-wrapper-slotstate.pkl": hp.joblib_wrapper_slotstate,
    "joblib-objects-then-code.pkl": hp.joblib_objects_then_code,
    "evil_amass.pkl": lambda marker: hp.object_dtype_told_plain(),
    "scalar-of-objects.pkl": lambda marker: hp.scalar_of_objects(),
    "gender-dag.pkl": lambda marker: hp.gender_dag(),
    "mdm-text-dag.npy": lambda marker: hp.mdm_text_dag(),
    "torch-0d-outside.pt": lambda marker: hp.torch_zero_d_outside(),
    "torch-storage-bomb.pt": lambda marker: hp.torch_storage_bomb(),
}
# what each refusal names (the one line says why)
NAMED = {
    "joblib-wrapper-reduce.pkl": "REDUCE of NumpyArrayWrapper",
    "joblib-wrapper-slotstate.pkl": "state is not a dict",
    "joblib-objects-then-code.pkl": "refused to unpickle builtins.open",
    "evil_amass.pkl": "array of dtype object from raw bytes",
    "scalar-of-objects.pkl": "scalar of dtype object",
    "gender-dag.pkl": "share their items",
    "mdm-text-dag.npy": "share their items",
    "torch-0d-outside.pt": "tensor reaching element",
    "torch-storage-bomb.pt": "holds 4194304 of 3221225472 bytes",
}


@pytest.fixture(scope="module")
def attacks(tmp_path_factory) -> dict[str, tuple[Path, Path]]:
    """Each attack's file and the marker its payload would create."""
    folder = tmp_path_factory.mktemp("attacks")
    out = {}
    for name, make in ATTACKS.items():
        marker = folder / f"{name}.ran"
        path = folder / name
        path.write_bytes(make(marker))
        out[name] = (path, marker)
    return out


def run_cli(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "motionconv", *args],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )


def assert_one_clean_line(run: subprocess.CompletedProcess, path: Path) -> str:
    assert run.returncode in (0, 1), (run.returncode, run.stderr[-400:])
    lines = run.stderr.strip().splitlines()
    assert len(lines) <= 3 and "Traceback" not in run.stderr, run.stderr[-400:]
    if run.returncode == 1:
        assert str(path) in lines[-1] and "internal error" not in lines[-1], lines
    return run.stderr


@pytest.mark.parametrize("name", sorted(ATTACKS))
def test_an_attack_through_the_command_line_runs_nothing(name, attacks, tmp_path):
    path, marker = attacks[name]
    for args in (["convert", str(path), str(tmp_path / "out.bvh")], ["info", str(path)]):
        start = time.monotonic()
        run = run_cli(*args)
        assert time.monotonic() - start < 60
        said = assert_one_clean_line(run, path)
        assert run.returncode == 1 and NAMED[name] in said, said
        assert not marker.exists()
    assert not (tmp_path / "out.bvh").exists()


@pytest.mark.parametrize("name", sorted(ATTACKS))
def test_an_attack_through_the_library_runs_nothing_and_keeps_the_callers_limits(name, attacks):
    path, marker = attacks[name]
    before = resource.getrlimit(resource.RLIMIT_AS)
    with pytest.raises(motionconv.ReadError, match=NAMED[name]) as caught:
        motionconv.read(path)
    assert str(path) in str(caught.value) and "\n" not in str(caught.value)
    assert resource.getrlimit(resource.RLIMIT_AS) == before
    assert not marker.exists()


def test_a_protocol_2_pickle_converts_exactly_as_the_protocol_4_one(tmp_path):
    """Python 3 writes bytes through _codecs.encode in protocol 2 (older research
    pickles): they read, and the same take comes out."""
    old, new = hp.protocol_2_pickle()
    assert b"_codecs" in old
    (tmp_path / "aist_p2.pkl").write_bytes(old)
    (tmp_path / "aist_p4.pkl").write_bytes(new)
    for name in ("aist_p2", "aist_p4"):
        run = run_cli("convert", str(tmp_path / f"{name}.pkl"), str(tmp_path / f"{name}.bvh"))
        assert run.returncode == 0, run.stderr
    p2, p4 = (motionconv.read(tmp_path / f"{n}.bvh") for n in ("aist_p2", "aist_p4"))
    assert p2.frame_count == p4.frame_count == 10
    assert np.array_equal(p2.rotations, p4.rotations)
    assert np.array_equal(p2.translations, p4.translations)
    assert (tmp_path / "aist_p2.bvh").read_bytes() == (tmp_path / "aist_p4.bvh").read_bytes()


def _joblib_152(tmp_path_factory) -> Path:
    """joblib 1.5.2 (whose unpickler ran these payloads) in a folder of its own."""
    target = tmp_path_factory.mktemp("joblib152")
    try:
        subprocess.run(
            [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target)]
            + ["joblib==1.5.2"],
            check=True,
            capture_output=True,
            timeout=180,
        )
    except (subprocess.SubprocessError, OSError) as exc:
        pytest.skip(f"joblib 1.5.2 cannot be installed here (no network?): {exc}")
    return target


def test_the_joblib_attacks_run_nothing_with_joblib_1_5_2_on_the_path(attacks, tmp_path_factory):
    target = _joblib_152(tmp_path_factory)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(target), *sys.path])}
    check = subprocess.run(
        [sys.executable, "-c", "import joblib; print(joblib.__version__)"],
        capture_output=True,
        text=True,
        env=env,
    )
    assert check.stdout.strip() == "1.5.2", check.stderr
    out = tmp_path_factory.mktemp("out")
    for name in [n for n in ATTACKS if n.startswith("joblib")]:
        path, marker = attacks[name]
        for args in (["convert", str(path), str(out / "out.bvh")], ["info", str(path)]):
            run = run_cli(*args, env=env)
            assert run.returncode == 1 and NAMED[name] in assert_one_clean_line(run, path)
        assert not marker.exists()
