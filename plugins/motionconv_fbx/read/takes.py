"""Takes: which AnimationStack to read, its frame rate and span, and the curves that
animate the skeleton's Lcl Translation, Rotation and Scaling, sampled on the frame grid.

A stack holds layers, a layer curve nodes (one per animated property of a model), a curve
node one curve per component (``d|X``, ``d|Y``, ``d|Z``, with the node's own value for a
component without a curve).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from motionconv.plugin_api import ReadError, warn

from ..facts import (
    DEFAULT_WEIGHT,
    LINEAR,
    TICKS_PER_SECOND,
    TIME_MODES,
    WEIGHTED_NEXT_LEFT,
    WEIGHTED_RIGHT,
)
from .curves import Curve
from .scene import FbxObject, Scene

MOST_FPS = 10_000.0  # a CustomFrameRate above it is damage, not a camera
CHANNELS = {"Lcl Translation": "translation", "Lcl Rotation": "rotation", "Lcl Scaling": "scaling"}
COMPONENTS = ("d|X", "d|Y", "d|Z")


@dataclass
class Take:
    name: str
    stack: FbxObject | None
    fps: float
    start: float  # seconds
    stop: float
    # model id -> channel -> per component: a Curve or a constant
    animated: dict[int, dict[str, list[Curve | float]]] = field(default_factory=dict)
    elsewhere: list[str] = field(default_factory=list)  # what the take animates besides

    def has_keys(self, model: int) -> bool:
        """Whether a curve with keys drives ``model`` (not only constant values)."""
        channels = self.animated.get(model, {})
        return any(isinstance(c, Curve) for parts in channels.values() for c in parts)

    def curves(self) -> list[Curve]:
        """Every curve the take has on the skeleton (constant components left out)."""
        return [
            c
            for channels in self.animated.values()
            for parts in channels.values()
            for c in parts
            if isinstance(c, Curve)
        ]

    def most_keys(self) -> int:
        """The most keys any of the take's curves has."""
        return max((len(c.times) for c in self.curves()), default=0)

    @property
    def frame_count(self) -> int:
        return int(round((self.stop - self.start) * self.fps)) + 1

    def times(self) -> np.ndarray:
        return self.start + np.arange(self.frame_count) / self.fps


def frame_rate(scene: Scene) -> float:
    mode = scene.setting("TimeMode", 0)
    custom = scene.setting("CustomFrameRate", -1.0)
    if mode in TIME_MODES:
        return TIME_MODES[mode]
    if isinstance(custom, (int, float)) and 0 < custom <= MOST_FPS:
        return float(custom)
    warn(
        f"TimeMode {mode} with CustomFrameRate {custom!r} names no frame rate; reading at 30 fps",
        scene.path,
    )
    return 30.0


def take_names(scene: Scene) -> list[str]:
    return [_short(s.name) for s in scene.of_kind("AnimationStack")]


def _short(name: str) -> str:
    """``AnimStack::Take 001`` -> ``Take 001``."""
    return name.split("::", 1)[-1]


def choose_take(scene: Scene, wanted: str | None, models: set[int]) -> Take:
    """The take ``wanted`` names (its name or index; None: the first), with its curves on
    ``models`` (the skeleton's)."""
    stacks = scene.of_kind("AnimationStack")
    fps = frame_rate(scene)
    if not stacks:
        if wanted is not None:
            raise ReadError(scene.path, "the file has no take to choose", field="take")
        return Take("", None, fps, 0.0, 0.0)
    stack = _pick(scene, stacks, wanted)
    layers = [obj for obj, _ in scene.sources(stack.id, "AnimationLayer")]
    take = Take(_short(stack.name), stack, fps, 0.0, 0.0)
    if len(layers) > 1:
        names = ", ".join(_short(layer.name) or "?" for layer in layers[1:])
        warn(f"take {take.name!r}: reading its first layer only; not blended: {names}", scene.path)
    if layers:
        _read_layer(scene, layers[0], models, take)
    _span(scene, stack, take)
    return take


def _pick(scene: Scene, stacks: list[FbxObject], wanted: str | None) -> FbxObject:
    if wanted is None:
        return stacks[0]
    names = [_short(s.name) for s in stacks]
    for i, name in enumerate(names):
        if wanted in (name, name.split("|")[-1]):
            return stacks[i]
    if wanted.strip().isdigit() and int(wanted) < len(stacks):
        return stacks[int(wanted)]
    raise ReadError(
        scene.path,
        f"no take {wanted!r}; the takes are: "
        + ", ".join(f"{i}: {n!r}" for i, n in enumerate(names)),
        field="take",
    )


def _read_layer(scene: Scene, layer: FbxObject, models: set[int], take: Take) -> None:
    for node, _ in scene.sources(layer.id, "AnimationCurveNode"):
        curves = {prop: obj for obj, prop in scene.sources(node.id, "AnimationCurve")}
        targets = [(obj, prop) for obj, prop in scene.targets(node.id) if prop is not None]
        for obj, prop in targets:
            if obj.id not in models or prop not in CHANNELS:
                take.elsewhere.append(f"{obj.name}.{prop}")
                continue
            parts: list[Curve | float] = []
            for comp in COMPONENTS:
                if comp in curves:
                    parts.append(read_curve(scene, curves[comp]))
                else:
                    default = node.props.get(comp, [None])[0]
                    parts.append(float(default) if isinstance(default, (int, float)) else np.nan)
            take.animated.setdefault(obj.id, {})[CHANNELS[prop]] = parts


def _span(scene: Scene, stack: FbxObject, take: Take) -> None:
    """The take's span: from the first to the last key of the curves on the skeleton
    (what Blender and three.js play), else the stack's local time, else the scene's."""
    keys = [c.times for c in take.curves()]
    if keys:
        start, stop = min(k[0] for k in keys), max(k[-1] for k in keys)
    else:
        start, stop = stack.prop("LocalStart", 0), stack.prop("LocalStop", 0)
        if not stop:
            start, stop = scene.setting("TimeSpanStart", 0), scene.setting("TimeSpanStop", 0)
        start, stop = float(start or 0) / TICKS_PER_SECOND, float(stop or 0) / TICKS_PER_SECOND
    where = f"AnimationStack {stack.id}"
    if not (np.isfinite(float(start)) and np.isfinite(float(stop))):
        raise ReadError(scene.path, "the take's time span is not a finite number", field=where)
    take.start, take.stop = float(start), max(float(stop), float(start))
    frames = (take.stop - take.start) * take.fps
    # A frame a hair short of the grid is still the take's last frame.
    take.stop = take.start + round(frames) / take.fps


def read_curve(scene: Scene, curve: FbxObject) -> Curve:
    """One AnimationCurve, checked: times and values of one length, finite, in order."""
    node = curve.node
    where = f"AnimationCurve {curve.id}"
    times = node.value("KeyTime")
    values = node.value("KeyValueFloat")
    if values is None:
        values = node.value("KeyValueDouble")
    if not isinstance(times, np.ndarray) or not isinstance(values, np.ndarray):
        raise ReadError(scene.path, "a curve without KeyTime and KeyValueFloat arrays", field=where)
    if times.size == 0 or times.size != values.size:
        raise ReadError(scene.path, f"{times.size} key times for {values.size} values", field=where)
    if not np.all(np.isfinite(values)):
        raise ReadError(scene.path, "a key value is not a finite number", field=where)
    seconds = times.astype(np.float64) / TICKS_PER_SECOND
    if not np.all(np.isfinite(seconds)):
        raise ReadError(scene.path, "a key time is not a finite number", field=where)
    if np.any(np.diff(seconds) < 0):
        raise ReadError(scene.path, "key times go back", field=where)
    return Curve(seconds, values.astype(np.float64), *_attributes(node, times.size))


def _attributes(node, keys: int) -> tuple:
    """Per key: interpolation flags, right slope, next left slope, and the right and next
    left tangent weights (None: a third each). Linear where the attribute arrays are
    missing or do not cover the keys."""
    flags = node.value("KeyAttrFlags")
    data = node.value("KeyAttrDataFloat")
    counts = node.value("KeyAttrRefCount")
    linear = (np.full(keys, LINEAR, dtype=np.int64), np.zeros(keys), np.zeros(keys))
    if not all(isinstance(a, np.ndarray) for a in (flags, data, counts)):
        return linear
    counts = counts.astype(np.int64)
    if flags.size != counts.size or data.size != 4 * counts.size or counts.sum() != keys:
        return linear
    words = data.reshape(-1, 4)
    if np.any(counts < 0) or not np.all(np.isfinite(words[:, :2])):
        return linear
    flags = flags.astype(np.int64)
    right, left = words[:, 0].astype(np.float64), words[:, 1].astype(np.float64)
    # The third word's bits are two int16, the weights in ten-thousandths.
    packed = np.ascontiguousarray(words[:, 2], dtype=np.float32).view(np.int16).reshape(-1, 2)
    weights = np.clip(packed.astype(np.float64) / 9999.0, 0.0, 1.0)
    right_weight = np.where(flags & WEIGHTED_RIGHT, weights[:, 0], DEFAULT_WEIGHT)
    left_weight = np.where(flags & WEIGHTED_NEXT_LEFT, weights[:, 1], DEFAULT_WEIGHT)
    per_key = _per_key(counts, keys)
    out = [per_key(a) for a in (flags, right, left)]
    if np.any(right_weight != DEFAULT_WEIGHT) or np.any(left_weight != DEFAULT_WEIGHT):
        out += [per_key(right_weight), per_key(left_weight)]
    return tuple(out)


def _per_key(counts: np.ndarray, keys: int):
    """What spreads attribute entries over the keys that share them: one entry for every
    key (how exporters write a baked take) is a view, not a copy per key."""
    if counts.size == 1:
        return lambda values: np.broadcast_to(values[0], (keys,))
    index = np.repeat(np.arange(counts.size), counts)
    return lambda values: values[index]


def sample(channel: list[Curve | float], static: np.ndarray, times: np.ndarray) -> np.ndarray:
    """(F, 3) values of one animated channel; a component without a curve or value keeps
    the static one."""
    out = np.empty((len(times), 3))
    for i, part in enumerate(channel):
        if isinstance(part, Curve):
            out[:, i] = part.at(times)
        else:
            out[:, i] = static[0, i] if not np.isfinite(part) else part
    return out
