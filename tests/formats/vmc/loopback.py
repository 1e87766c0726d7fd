"""What the VMC tests share: a free UDP port on loopback, a recorder listening in a
thread while the test sends, and the VMC rules written out as the specification states
them (not with the plugin's code): Unity's axes, HumanBodyBones' parents, and a receiver's
forward kinematics of local poses."""

from __future__ import annotations

import socket
import threading

import numpy as np
from scipy.spatial.transform import Rotation

from ...support import require_module

require_module("pythonosc")

from motionconv_vmc.protocol import Address  # noqa: E402
from motionconv_vmc.recorder import Recording, record  # noqa: E402

# Unity's HumanBodyBones and each one's parent in Unity's humanoid (an absent parent is
# skipped to the next one up), as the Unity manual draws the hierarchy.
UNITY_PARENT = {
    "Hips": None,
    "Spine": "Hips",
    "Chest": "Spine",
    "UpperChest": "Chest",
    "Neck": "UpperChest",
    "Head": "Neck",
    "Jaw": "Head",
    "LeftEye": "Head",
    "RightEye": "Head",
}
for _side in ("Left", "Right"):
    UNITY_PARENT.update(
        {
            f"{_side}UpperLeg": "Hips",
            f"{_side}LowerLeg": f"{_side}UpperLeg",
            f"{_side}Foot": f"{_side}LowerLeg",
            f"{_side}Toes": f"{_side}Foot",
            f"{_side}Shoulder": "UpperChest",
            f"{_side}UpperArm": f"{_side}Shoulder",
            f"{_side}LowerArm": f"{_side}UpperArm",
            f"{_side}Hand": f"{_side}LowerArm",
        }
    )
    for _finger in ("Thumb", "Index", "Middle", "Ring", "Little"):
        _up = f"{_side}Hand"
        for _part in ("Proximal", "Intermediate", "Distal"):
            UNITY_PARENT[f"{_side}{_finger}{_part}"] = _up
            _up = f"{_side}{_finger}{_part}"


def unity_parent(bone: str, present) -> str | None:
    up = UNITY_PARENT[bone]
    while up is not None and up not in present:
        up = UNITY_PARENT[up]
    return up


def unity_to_model(p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The specification's axes: Unity is left-handed (+X right, +Y up, +Z forward); the
    model right-handed with the figure facing +Z, so X is mirrored: the mirror matrix
    M = diag(-1, 1, 1) conjugates every rotation (R -> M R M)."""
    mirror = np.diag([-1.0, 1.0, 1.0])
    matrices = Rotation.from_quat(q.reshape(-1, 4)).as_matrix()
    turned = Rotation.from_matrix(mirror @ matrices @ mirror).as_quat().reshape(q.shape)
    return p @ mirror, turned


def receiver_world(bones: list[str], local_p: np.ndarray, local_q: np.ndarray) -> np.ndarray:
    """(F, B, 3) world positions a receiver rebuilds from local poses (F, B, 3/4, the
    model's axes): each bone carried by its humanoid parent, the hips by the root."""
    world_p = np.zeros_like(local_p)
    world_r: dict[str, Rotation] = {}
    for k, bone in enumerate(bones):
        up = unity_parent(bone, bones)
        r = Rotation.from_quat(local_q[:, k])
        if up is None:
            world_p[:, k], world_r[bone] = local_p[:, k], r
            continue
        j = bones.index(up)
        world_p[:, k] = world_p[:, j] + world_r[up].apply(local_p[:, k])
        world_r[bone] = world_r[up] * r
    return world_p


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _udp_ports_in_use() -> set[int] | None:
    """The local UDP ports the kernel lists as bound (Linux's /proc/net/udp and udp6), or
    None where there is no such table."""
    ports: set[int] = set()
    found = False
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            with open(table) as rows:
                next(rows)
                for row in rows:
                    ports.add(int(row.split()[1].rsplit(":", 1)[1], 16))
            found = True
        except OSError:
            continue
    return ports if found else None


def _bound_by_someone(port: int) -> bool:
    """Whether something holds UDP ``port``. Read from the kernel's table where there is
    one: a probe that binds the port itself would, for that instant, take it from the
    command starting to listen ("Address already in use"), which is how this once failed."""
    ports = _udp_ports_in_use()
    if ports is not None:
        return port in ports
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.bind(("127.0.0.1", port))
        except OSError:
            return True
    return False


def wait_until_bound(port: int, thread: threading.Thread, timeout: float = 10.0) -> None:
    """Return once something listens on UDP ``port`` of loopback, or fail when ``thread``
    ended first or ``timeout`` passed: no fixed sleep to guess by."""
    import time

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if _bound_by_someone(port):
            return
        if not thread.is_alive():
            raise AssertionError("the command ended before it listened")
        time.sleep(0.01)
    raise AssertionError(f"nothing listened on port {port} within {timeout:g} s")


class Listening:
    """A recorder on a free loopback port, in a thread: ``with Listening() as rec:`` send
    to ``rec.address``; after the block, ``rec.recording`` holds what arrived."""

    def __init__(self, idle: float = 2.0, seconds: float | None = None) -> None:
        self.address = Address("127.0.0.1", free_port())
        self.recording: Recording | None = None
        self._ready = threading.Event()
        self._idle, self._seconds = idle, seconds
        self._error: BaseException | None = None

    def _run(self) -> None:
        try:
            self.recording = record(
                self.address, idle=self._idle, seconds=self._seconds, ready=self._ready.set
            )
        except BaseException as exc:  # the test thread re-raises it
            self._error = exc
            self._ready.set()

    def __enter__(self) -> Listening:
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        assert self._ready.wait(5), "the recorder did not start"
        if self._error is not None:
            raise self._error
        return self

    def __exit__(self, *exc) -> None:
        self._thread.join(30)
        assert not self._thread.is_alive(), "the recorder did not stop"
        if self._error is not None:
            raise self._error


class RecordCommand:
    """``motionconv record vmc://127.0.0.1:PORT OUT`` in a thread, on a free port:
    ``with RecordCommand(out) as url:`` play to ``url``; after the block ``code`` is its
    exit status. The recorder stops ``idle`` seconds after the last packet: long enough
    that a sender the busy full suite holds up for a moment is not taken for finished."""

    def __init__(self, out, idle: float = 2.0, extra: tuple[str, ...] = ()) -> None:
        self.port = free_port()
        self.url = f"vmc://127.0.0.1:{self.port}"
        self.code: int | None = None
        self._args = ["record", self.url, str(out), "--idle", str(idle), *extra]

    def _run(self) -> None:
        from motionconv.commands.main import main

        self.code = main(self._args)

    def __enter__(self) -> str:
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        wait_until_bound(self.port, self._thread)
        return self.url

    def __exit__(self, *exc) -> None:
        self._thread.join(20)
        assert not self._thread.is_alive(), "record did not stop"


def humanoid_world(motion, names: list[str] | None = None) -> tuple[list[str], np.ndarray]:
    """The humanoid bones' names and (F, B, 3) world positions in metres of a motion (a
    humanoid ``on_humanoid`` made, or a recording), in the order of ``names`` if given."""
    from motionconv import ops
    from motionconv.plugin_api import humanoid_roles

    roles = humanoid_roles(motion.skeleton, motion.meta)
    if names is None:
        names = [motion.skeleton.names[j] for j in roles.values()]
    world = ops.forward_kinematics(motion)[0]  # the model's metres, whatever the file's unit
    return names, world[:, [motion.skeleton.index(n) for n in names]]
