"""The Node.js clients the tests run (tests/node, installed by the README's test command):
the Khronos glTF-Validator and three.js, the web's player of BVH and glTF."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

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


def threejs_positions(path: Path, fps: float | None = None) -> tuple[list[str], np.ndarray, float]:
    """Joint names, world positions (F, J, 3) at every frame and the frame rate, as three.js
    plays ``path`` (BVHLoader or GLTFLoader, an AnimationMixer). BVH End Sites are left out;
    a glTF clip is sampled at ``fps``."""
    node = require("three")
    run = subprocess.run(
        [node, str(NODE_DIR / "positions.mjs"), str(path), str(fps or "")],
        capture_output=True,
        text=True,
        timeout=600,
    )
    if run.returncode:
        raise AssertionError(f"three.js could not play {path}: {run.stderr[-2000:]}")
    data = json.loads(run.stdout)
    names, positions = data["names"], np.asarray(data["positions"], dtype=np.float64)
    keep = [i for i, n in enumerate(names) if n != "ENDSITE"]
    return [names[i] for i in keep], positions[:, keep], float(data["fps"])
