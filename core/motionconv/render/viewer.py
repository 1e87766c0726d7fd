"""Takes in the browser (``motionconv view``): each figure as its bones on a floor grid,
on one clock, with a timeline, through viser (a local web server whose three.js client
ships in its package: no network at run time).

The poses are computed once, as arrays (world positions of every joint, every frame);
a frame shown is one message per figure (its bone segments, its joints, its planted
feet), never one per joint. Playing advances one clock; each figure shows the frame its
own rate puts at that time. Several figures stand side by side across X, each at its
own floor.
"""

from __future__ import annotations

import contextlib
import io
import threading
import time
import warnings
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from ..model import Motion, ops

# saturated, told apart from the grey floor by colour alone; one per figure
COLOURS = ((255, 80, 0), (0, 110, 255), (0, 170, 70), (210, 0, 170))
PLANTED = (255, 215, 0)  # a dot under each planted foot
FLOOR = (150, 150, 150)
TICK = 1 / 60  # s: how often the clock moves while playing
GAP = 0.5  # m between figures standing side by side
# a joint: an octahedron 2 cm across (clickable, to name the joint)
JOINT_VERTICES = 0.02 * np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float32
)
JOINT_FACES = np.array(
    [[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]],
    dtype=np.uint32,
)


@dataclass(frozen=True)
class Figure:
    """One take, ready to show: world positions (F, J, 3, metres), its joints, its
    planted feet (F, K, 3, NaN while not planted), its rate, and what ``info`` says."""

    label: str
    names: tuple[str, ...]
    parents: np.ndarray
    positions: np.ndarray
    planted: np.ndarray
    fps: float
    info: str

    @cached_property
    def children(self) -> np.ndarray:
        """The joints that have a parent: one bone each."""
        return np.flatnonzero(self.parents >= 0)

    @property
    def frame_count(self) -> int:
        return len(self.positions)

    @property
    def duration(self) -> float:
        return (self.frame_count - 1) / self.fps

    def frame_at(self, seconds: float) -> int:
        return int(np.clip(round(seconds * self.fps), 0, self.frame_count - 1))


def figure(motion: Motion, label: str, planted: np.ndarray, info: str) -> Figure:
    """A motion as a figure (``planted``: (F, K, 3), NaN while not planted, as
    ``ground.grounding.planted_feet`` gives them)."""
    positions = ops.forward_kinematics(motion)[0]  # the model's metres
    return Figure(
        label,
        motion.skeleton.names,
        np.asarray(motion.skeleton.parents),
        positions,
        planted,
        motion.fps,
        info,
    )


def side_by_side(figures: list[Figure]) -> list[np.ndarray]:
    """(3,) where each figure stands: the first where it is, the others beside it across
    X, each GAP clear of the one before over the whole take."""
    shifts, right = [], None
    for f in figures:
        x = f.positions[..., 0]
        if right is None:
            shifts.append(np.zeros(3))
        else:
            shifts.append(np.array([right + GAP - float(np.nanmin(x)), 0.0, 0.0]))
        right = float(np.nanmax(x)) + shifts[-1][0]
    return shifts


def _segments(f: Figure, frame: int, shift: np.ndarray) -> np.ndarray:
    """(B, 2, 3) the figure's bones (joint to parent) at ``frame``."""
    p = f.positions[frame] + shift
    return np.stack([p[f.parents[f.children]], p[f.children]], axis=1)


def nearest_joint(f: Figure, frame: int, shift, origin, direction) -> int:
    """The joint nearest a picking ray (its origin and direction) at ``frame``."""
    d = np.asarray(direction, dtype=float)
    d = d / max(np.linalg.norm(d), 1e-12)
    v = f.positions[frame] + shift - np.asarray(origin, dtype=float)
    along = v @ d
    off = np.linalg.norm(v - along[:, None] * d, axis=1)
    return int(np.argmin(np.where(along > 0, off, np.inf)))


@dataclass(frozen=True)
class Camera:
    """Where the page's camera starts: its position and target (metres), its vertical
    field of view (radians), and the floor grid's size (m)."""

    position: np.ndarray
    look_at: np.ndarray
    fov: float
    floor: float


def camera(figures: list[Figure], shifts: list[np.ndarray], frame: int = 0) -> Camera:
    """A camera framed on the figures, not on their paths: aimed at where they stand at
    ``frame``, in front of them (+Z, where a figure facing +Z looks), a little above and
    to their right, far enough that the figures as they stand (their extent within one
    frame, the 95th percentile over the take) fill about two thirds of the view's height.
    The floor grid covers the whole path."""
    per_frame = []
    for f, s in zip(figures, shifts):
        at = min(frame, f.frame_count - 1)
        per_frame.append(f.positions[np.r_[at, : f.frame_count]] + s)
    count = min(len(p) for p in per_frame)
    frames = np.concatenate([p[:count] for p in per_frame], axis=1)  # (1 + F, J..., 3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a frame of NaN joints
        low, high = np.nanmin(frames, axis=1), np.nanmax(frames, axis=1)
    extent = np.nan_to_num(np.max(high - low, axis=1), nan=0.0)
    size = max(float(np.percentile(extent[1:], 95)), 0.5)
    middle = np.nan_to_num((low[0] + high[0]) / 2)
    fov = np.radians(45.0)
    distance = 0.75 * size / np.tan(fov / 2)
    ahead = np.array([0.35, 0.35, 1.0]) / np.linalg.norm([0.35, 0.35, 1.0])
    path = np.concatenate([(f.positions + s).reshape(-1, 3) for f, s in zip(figures, shifts)])
    span = float(np.nanmax(np.nanmax(path, axis=0) - np.nanmin(path, axis=0)))
    return Camera(middle + distance * ahead, middle, float(fov), max(4.0, 2.0 * span + size))


class Viewer:
    """The figures served on 127.0.0.1:``port``, paused at ``frame`` (or playing)."""

    def __init__(self, figures: list[Figure], port: int, frame: int | None) -> None:
        import viser  # the view extra: an ImportError here names it

        self.figures = figures
        self.shifts = side_by_side(figures)
        with contextlib.redirect_stdout(io.StringIO()):  # its banner: the command prints one
            self.server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
        self.port = self.server.get_port()  # the one bound (--port 0: any free one)
        self._lock = threading.RLock()
        self._seconds = 0.0
        self._stop = threading.Event()
        self._build(frame)

    # ---- the page ---------------------------------------------------------------------

    def _build(self, frame: int | None) -> None:
        scene, gui = self.server.scene, self.server.gui
        scene.set_up_direction("+y")
        first = self.figures[0]
        start = min(frame or 0, first.frame_count - 1)
        view = camera(self.figures, self.shifts, start)
        scene.add_grid(
            "/floor",
            width=view.floor,
            height=view.floor,
            plane="xz",
            position=(view.look_at[0], 0.0, view.look_at[2]),
            cell_color=FLOOR,
            section_color=FLOOR,
        )
        self.server.initial_camera.up = (0.0, 1.0, 0.0)
        self.server.initial_camera.fov = view.fov
        self.server.initial_camera.look_at = tuple(view.look_at)
        self.server.initial_camera.position = tuple(view.position)
        self.bones, self.joints, self.dots = [], [], []
        for k, (f, shift) in enumerate(zip(self.figures, self.shifts)):
            colour = COLOURS[k % len(COLOURS)]
            self.bones.append(
                scene.add_line_segments(
                    f"/figure{k}/bones", _segments(f, 0, shift), colour, thickness=0.025
                )
            )
            count = len(f.names)
            points = scene.add_batched_meshes_simple(
                f"/figure{k}/joints",
                JOINT_VERTICES,
                JOINT_FACES,
                batched_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (count, 1)),
                batched_positions=f.positions[0] + shift,
                batched_colors=colour,
                cast_shadow=False,
                receive_shadow=False,
            )
            points.on_click(lambda event, k=k: self._picked(k, event))
            self.joints.append(points)
            self.dots.append(
                scene.add_point_cloud(
                    f"/figure{k}/planted",
                    np.zeros((1, 3)),
                    PLANTED,
                    point_size=0.07,
                    point_shape="circle",
                    visible=False,
                )
            )
        with gui.add_folder("timeline"):
            self.frame = gui.add_slider(
                "frame", min=0, max=max(first.frame_count - 1, 1), step=1, initial_value=0
            )
            self.playing = gui.add_checkbox("play", initial_value=frame is None)
            self.speed = gui.add_slider("speed", min=0.1, max=4.0, step=0.1, initial_value=1.0)
            self.loop = gui.add_checkbox("loop", initial_value=True)
            self.clock = gui.add_text("time", initial_value="", disabled=True)
            self.picked = gui.add_text("joint", initial_value="(click a joint)", disabled=True)
        for f in self.figures:
            gui.add_markdown(f.info)
        self.frame.on_update(self._slid)
        self._show(start / first.fps)

    def _picked(self, k: int, event: Any) -> None:
        f = self.figures[k]
        at = f.frame_at(self._seconds)
        j = nearest_joint(f, at, self.shifts[k], event.ray_origin, event.ray_direction)
        self.picked.value = f"{f.label}: {f.names[j]}"

    # ---- the clock --------------------------------------------------------------------

    def _slid(self, event: Any) -> None:
        """The frame slider moved. viser calls this at once, in the same thread, when we
        set the slider ourselves (``_show``): those events (no client) are ours, not a
        user's, and are passed over."""
        if getattr(event, "client", None) is None:
            return
        self._seek(self.frame.value / self.figures[0].fps)

    def _seek(self, seconds: float) -> None:
        if abs(seconds - self._seconds) > 0.5 / self.figures[0].fps:
            self._show(seconds)

    def _show(self, seconds: float) -> None:
        with self._lock:
            self._seconds = seconds
            with self.server.atomic():
                for k, (f, shift) in enumerate(zip(self.figures, self.shifts)):
                    at = f.frame_at(seconds)
                    self.bones[k].points = _segments(f, at, shift)
                    self.joints[k].batched_positions = (f.positions[at] + shift).astype(np.float32)
                    feet = f.planted[at] if f.planted.size else np.zeros((0, 3))
                    feet = feet[np.isfinite(feet).all(axis=1)]
                    self.dots[k].visible = bool(len(feet))
                    if len(feet):
                        self.dots[k].points = (feet * [1, 0, 1] + shift).astype(np.float32)
            first = self.figures[0]
            at = first.frame_at(seconds)
            self.clock.value = f"frame {at} of {first.frame_count - 1}, {seconds:.3f} s"
            if self.frame.value != at:
                self.frame.value = at

    def run(self) -> None:
        """Play while asked, until ``stop``."""
        last = time.perf_counter()
        longest = max(f.duration for f in self.figures)
        while not self._stop.wait(TICK):
            now = time.perf_counter()
            step, last = now - last, now
            if not self.playing.value or longest <= 0:
                continue
            seconds = self._seconds + step * self.speed.value
            if seconds > longest:
                if not self.loop.value:
                    self.playing.value = False
                    continue
                seconds = 0.0
            self._show(seconds)

    def stop(self) -> None:
        self._stop.set()
        with contextlib.redirect_stdout(io.StringIO()):
            self.server.stop()
