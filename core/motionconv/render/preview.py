"""Preview pictures of a motion: a PNG contact sheet, or a GIF / MP4 animation.

Stick figures from forward kinematics, front view (X right, Y up) and side view (Z right,
Y up), with the floor and the root's path for orientation. matplotlib (Agg backend, no
display) is imported only here, and only when a preview is made.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MotionConvError, WriteError
from ..io import progress
from ..io.install import pip_install
from ..model import Motion, ops

FIGURE_COLOUR = "#c0641e"
PATH_COLOUR = "#3b7dd8"
PLANT_COLOUR = "#2a9d4b"  # a dot on the floor under each planted foot
MIN_SIZE = (256, 256)  # thumbnails and up


def _pyplot():
    try:  # lazy: matplotlib is optional (the preview extra) and slow to import
        import matplotlib
    except ImportError:
        raise MotionConvError(f"previews need matplotlib: {pip_install('preview')}") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _segments(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """World positions (F, J, 3) and bone segments (F, B, 2, 3), tips included."""
    pos, wrot = ops.forward_kinematics(motion)
    sk = motion.skeleton
    child = np.flatnonzero(sk.parents >= 0)
    seg = [np.stack([pos[:, sk.parents[child]], pos[:, child]], axis=2)]
    if sk.tip_parents.size:
        tips = ops.tip_world_positions(motion, pos, wrot)
        seg.append(np.stack([pos[:, sk.tip_parents], tips], axis=2))
    return pos, np.concatenate(seg, axis=1) if seg else np.zeros((len(pos), 0, 2, 3))


def _limits(pos: np.ndarray) -> tuple[tuple[float, float], ...]:
    """Equal-scale limits per view: (x, y) front, (z, y) side, with a margin."""
    lo, hi = pos.reshape(-1, 3).min(axis=0), pos.reshape(-1, 3).max(axis=0)
    span = max(float(np.max(hi - lo)), 1e-3) * 0.55
    mid = (lo + hi) / 2
    return tuple((float(mid[a] - span), float(mid[a] + span)) for a in range(3))


def _fit(ax, limits, horizontal: int):
    """Widen the horizontal or vertical limits so their ratio matches the panel's shape."""
    fig = ax.figure
    box = ax.get_position()
    shape = (box.width * fig.get_figwidth()) / max(box.height * fig.get_figheight(), 1e-9)
    (x0, x1), (y0, y1) = limits[horizontal], limits[1]
    w, h = x1 - x0, y1 - y0
    if w / h < shape:
        grow = (h * shape - w) / 2
        x0, x1 = x0 - grow, x1 + grow
    else:
        grow = (w / shape - h) / 2
        y0, y1 = y0 - grow, y1 + grow
    return (x0, x1), (y0, y1)


@dataclass(frozen=True)
class Feet:
    """What the preview marks of a take's feet: the floor's height (None: the lowest point
    of the take) and (F, K, 3) where planted feet stand (NaN while a foot is raised)."""

    floor: float | None
    planted: np.ndarray


def _floor(pos: np.ndarray, feet: Feet | None) -> tuple[float, np.ndarray | None]:
    if feet is None or feet.floor is None:
        return float(pos[..., 1].min()), None if feet is None else feet.planted
    return feet.floor, feet.planted


def _draw(
    ax,
    segments: np.ndarray,
    pos: np.ndarray,
    horizontal: int,
    limits,
    floor: float,
    path: np.ndarray | None = None,
    planted: np.ndarray | None = None,
) -> list:
    from matplotlib.collections import LineCollection  # lazy: optional, see _pyplot

    xlim, ylim = _fit(ax, limits, horizontal)
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal", adjustable="box")
    ax.axhline(floor, color="#999999", linewidth=1)
    if path is not None:
        ax.plot(path[:, horizontal], path[:, 1], color=PATH_COLOUR, linewidth=1, alpha=0.6)
    lines = LineCollection(segments[:, :, [horizontal, 1]], colors=FIGURE_COLOUR, linewidths=2)
    ax.add_collection(lines)
    dots = ax.scatter(pos[:, horizontal], pos[:, 1], s=3, color="#202020", zorder=3)
    marks = ax.scatter(*_marks(planted, horizontal, floor).T, s=40, color=PLANT_COLOUR, zorder=4)
    ax.set_xticks([])
    ax.set_yticks([])
    return [lines, dots, marks]


def _marks(planted: np.ndarray | None, horizontal: int, floor: float) -> np.ndarray:
    """(N, 2) where a planted foot's dot goes on the floor line, in one view."""
    if planted is None or not planted.size:
        return np.zeros((0, 2))
    here = planted[~np.isnan(planted[:, 0])]
    return np.stack([here[:, horizontal], np.full(len(here), floor)], axis=-1)


def _check_size(size: tuple[int, int], minimum: tuple[int, int], path: Path) -> None:
    if size[0] < minimum[0] or size[1] < minimum[1]:
        raise WriteError(
            path,
            f"preview size must be at least {minimum[0]}x{minimum[1]}, got {size[0]}x{size[1]}",
        )


def contact_sheet(
    motion: Motion,
    path: Path,
    title: str,
    size: tuple[int, int] = (1600, 800),
    count: int = 8,
    beside: tuple[Motion, str] | None = None,
    feet: Feet | None = None,
) -> None:
    """Evenly spaced frames, front view above side view, with frame numbers and times;
    with ``beside`` (a second motion and its title, such as a retargeted result), its
    front and side views of the same frames below; ``feet``: the first motion's floor and
    planted feet."""
    _check_size(size, MIN_SIZE, path)
    figures = [(motion, title)] + ([beside] if beside is not None else [])
    if any(m.frame_count == 0 for m, _ in figures):
        raise WriteError(path, "the motion has no frames to show")
    plt = _pyplot()
    drawn = [_segments(m) for m, _ in figures]
    # A thumbnail holds fewer panels and smaller text: about 150 px a panel, 8 pt a line.
    frames = min(m.frame_count for m, _ in figures)
    count = max(1, min(count, frames, max(2, size[0] // 150)))
    text = min(1.0, size[0] / 1200)
    picks = np.unique(np.linspace(0, frames - 1, count).round().astype(int))
    dpi = 100
    fig, axes = plt.subplots(
        2 * len(figures),
        len(picks),
        figsize=(size[0] / dpi, size[1] / dpi),
        dpi=dpi,
        squeeze=False,
    )
    top = 0.88 if len(figures) == 1 else 0.92
    fig.subplots_adjust(left=0.04, right=0.99, top=top, bottom=0.02, wspace=0.06, hspace=0.08)
    for k, ((shown, name), (pos, segments)) in enumerate(zip(figures, drawn)):
        floor, planted = _floor(pos, feet if k == 0 else None)
        # Each panel centred on its frame's figure, all at one scale (the largest pose).
        extent = float(np.max(np.ptp(pos[picks], axis=1))) * 0.6 + 1e-3
        for col, frame in enumerate(picks):
            mid = (pos[frame].min(axis=0) + pos[frame].max(axis=0)) / 2
            limits = tuple((float(mid[a] - extent), float(mid[a] + extent)) for a in range(3))
            for row, horizontal in enumerate((0, 2)):
                ax = axes[2 * k + row, col]
                marks = None if planted is None else planted[frame]
                _draw(ax, segments[frame], pos[frame], horizontal, limits, floor, None, marks)
                if k == 0 and row == 0:
                    ax.set_title(
                        f"frame {frame}\n{frame / shown.fps:.2f} s", fontsize=max(5.0, 9 * text)
                    )
        label = "" if len(figures) == 1 else f"{name}\n"
        axes[2 * k, 0].set_ylabel(f"{label}front", fontsize=max(5.0, 10 * text))
        axes[2 * k + 1, 0].set_ylabel(f"{label}side", fontsize=max(5.0, 10 * text))
    caption = (
        f"{title}: {motion.skeleton.joint_count} joints, {motion.frame_count} frames "
        f"at {motion.fps:g} fps, {motion.duration:.2f} s"
    )
    if beside is not None:
        caption += f"; below, {beside[1]}: {beside[0].skeleton.joint_count} joints"
    fig.suptitle(
        caption if size[0] >= 600 else f"{motion.frame_count} frames, {motion.duration:.1f} s",
        fontsize=max(6.0, 12 * text),
    )
    fig.savefig(path, dpi=dpi, format="png")
    plt.close(fig)


def animation(
    motion: Motion,
    path: Path,
    title: str,
    fps: float | None = None,
    size: tuple[int, int] = (960, 540),
    feet: Feet | None = None,
) -> None:
    """The motion played at ``fps`` (default: its own rate) as GIF (Pillow) or MP4
    (ffmpeg from imageio-ffmpeg), front and side views with the floor and the root path,
    and (``feet``) a dot under each planted foot."""
    _check_size(size, MIN_SIZE, path)
    if motion.frame_count == 0:
        raise WriteError(path, "the motion has no frames to show")
    plt = _pyplot()
    from matplotlib import animation as mpl_animation  # lazy: optional, see _pyplot

    rate = float(fps or motion.fps)
    if rate <= 0:
        raise WriteError(path, f"preview fps must be positive, got {rate}")
    frames = np.arange(0, motion.frame_count, motion.fps / rate).round().astype(int)
    frames = frames[frames < motion.frame_count]
    pos, segments = _segments(motion)
    limits = _limits(pos)
    floor, planted = _floor(pos, feet)
    root_path = pos[:, motion.skeleton.roots[0]]
    dpi = 100
    fig, axes = plt.subplots(1, 2, figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
    fig.subplots_adjust(left=0.02, right=0.98, top=0.88, bottom=0.02, wspace=0.05)
    artists = [
        _draw(
            ax,
            segments[frames[0]],
            pos[frames[0]],
            h,
            limits,
            floor,
            root_path,
            None if planted is None else planted[frames[0]],
        )
        for ax, h in zip(axes, (0, 2))
    ]
    axes[0].set_title("front")
    axes[1].set_title("side")
    caption = fig.suptitle("")

    def update(k: int):
        f = frames[k]
        for (lines, dots, marks), h in zip(artists, (0, 2)):
            lines.set_segments(segments[f][:, :, [h, 1]])
            dots.set_offsets(pos[f][:, [h, 1]])
            marks.set_offsets(_marks(None if planted is None else planted[f], h, floor))
        caption.set_text(f"{title}   frame {f}   {f / motion.fps:.2f} s")
        return [a for pair in artists for a in pair] + [caption]

    anim = mpl_animation.FuncAnimation(fig, update, frames=len(frames), blit=False)
    suffix = path.suffix.lower()
    if suffix == ".gif":
        writer = mpl_animation.PillowWriter(fps=rate)
    elif suffix == ".mp4":
        try:
            import imageio_ffmpeg  # lazy: optional (the preview extra), MP4 only
        except ImportError:
            raise MotionConvError(
                f"MP4 previews need imageio-ffmpeg: {pip_install('preview')}"
            ) from None
        plt.rcParams["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
        writer = mpl_animation.FFMpegWriter(
            fps=rate, codec="libx264", extra_args=["-pix_fmt", "yuv420p"]
        )
    else:
        raise WriteError(path, "an animated preview must end in .gif or .mp4")
    with progress.bar(len(frames), "rendering", unit="frame") as advance:
        anim.save(str(path), writer=writer, dpi=dpi, progress_callback=lambda i, n: advance(1))
    plt.close(fig)


def preview(
    motion: Motion,
    path: Path,
    title: str,
    fps: float | None = None,
    size: tuple[int, int] | None = None,
    count: int = 8,
    beside: tuple[Motion, str] | None = None,
    feet: Feet | None = None,
) -> None:
    """A PNG contact sheet, or a GIF / MP4 animation, chosen by the extension; a second
    motion ``beside`` the first is drawn below it on a contact sheet; ``feet`` marks the
    first motion's floor and planted feet."""
    suffix = path.suffix.lower()
    if suffix == ".png":
        default = (1600, 800) if beside is None else (1600, 1400)
        contact_sheet(motion, path, title, size or default, count, beside, feet)
    elif beside is not None:
        raise WriteError(path, "--beside draws on a .png contact sheet only")
    elif suffix in (".gif", ".mp4"):
        animation(motion, path, title, fps, size or (960, 540), feet)
    else:
        raise WriteError(path, "a preview must end in .png, .gif or .mp4")
