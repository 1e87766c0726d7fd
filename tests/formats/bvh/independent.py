"""An independent, deliberately plain BVH evaluator for well-formed files (tests only).

It shares no code with the plugin: tokens, a recursive walk, scipy rotations and
4x4 matrices, position channels absolute. Returns world joint positions in file units.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation


def evaluate(path: Path) -> tuple[list[str], np.ndarray]:
    text = path.read_bytes().decode("utf-8-sig").replace("\r\n", "\n").replace("\r", "\n")
    head, motion = text.split("MOTION", 1)
    joints: list[dict] = []
    stack: list[int] = []
    lines = [ln.strip() for ln in head.split("\n") if ln.strip()]
    i = 0
    pending_end = False
    while i < len(lines):
        line = lines[i]
        word = line.split()[0]
        if word in ("ROOT", "JOINT"):
            joints.append(
                {
                    "name": line.split(None, 1)[1],
                    "parent": stack[-1] if stack else -1,
                    "channels": [],
                }
            )
            pending_end = False
        elif word.lower() == "end":
            pending_end = True
        elif word == "{":
            stack.append(-2 if pending_end else len(joints) - 1)
        elif word == "}":
            stack.pop()
            pending_end = False
        elif word == "OFFSET" and stack[-1] != -2:
            joints[-1]["offset"] = np.array([float(x) for x in line.split()[1:4]])
        elif word == "CHANNELS":
            joints[-1]["channels"] = line.split()[2:]
        i += 1
        if stack and stack[-1] == -2:
            # inside an End Site: skip to its closing brace
            while lines[i] != "}":
                i += 1
    body = motion.split("\n")
    rows = [ln for ln in body if ln.strip()]
    data_rows = rows[2:]
    values = np.array(" ".join(data_rows).split(), dtype=float)
    channels = sum(len(j["channels"]) for j in joints)
    values = values[: (values.size // channels) * channels].reshape(-1, channels)
    frames = len(values)
    out = np.zeros((frames, len(joints), 3))
    world: list[np.ndarray] = []
    col = 0
    for j, joint in enumerate(joints):
        m = np.tile(np.eye(4), (frames, 1, 1))
        m[:, :3, 3] = joint["offset"]
        rot = np.tile(np.eye(3), (frames, 1, 1))
        for ch in joint["channels"]:
            v = values[:, col]
            col += 1
            if ch.endswith("position"):
                m[:, "XYZ".index(ch[0]), 3] = v
            else:
                rot = rot @ Rotation.from_euler(ch[0], v[:, None], degrees=True).as_matrix()
        m[:, :3, :3] = rot
        if joint["parent"] >= 0:
            m = world[joint["parent"]] @ m
        world.append(m)
        out[:, j] = m[:, :3, 3]
    return [j["name"] for j in joints], out
