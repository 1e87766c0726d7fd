"""motionconv benchmarks: every figure side by side with its baseline in the same run.

    python benchmarks/bench.py            # everything (about 3 minutes, 2 GB of disk in a temp dir)
    python benchmarks/bench.py --quick    # skip the 10-minute capture and bvhio

Times are the best of ``--repeat`` runs, each row's two sides called in turn; peak memory
is measured in a fresh process per step (peak RSS minus the RSS after imports). bvhio is
compared only if installed (``pip install bvhio``: for the benchmark only, not a
dependency).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT / "tests" / "data" / "bvh"
TILES = 15


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def best_side_by_side(*fns, repeat: int) -> list[float]:
    """Best time of each function, calling them in turn (a, b, a, b, ...): a busy spell of
    the shared machine then slows both sides of a ratio, not just one of them."""
    times = [[] for _ in fns]
    for _ in range(repeat):
        for fn, out in zip(fns, times):
            start = time.perf_counter()
            fn()
            out.append(time.perf_counter() - start)
    return [min(t) for t in times]


def rss_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def peak_mb() -> float:
    """Peak RSS since the last reset_peak() (VmHWM: unlike ru_maxrss, not inherited)."""
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def reset_peak() -> None:
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")  # resets VmHWM to the current RSS
    except OSError:
        pass


# -- data -----------------------------------------------------------------------------


def view_opening(take_file: Path, label: str, out: Path):
    """``motionconv view``'s own cost on a take (grounding it, its figure, the server up),
    beside reading it; None without the view extra."""
    import motionconv

    try:
        from motionconv.ground.grounding import planted_feet
        from motionconv.render.viewer import Viewer, figure
    except ImportError:
        return None
    start = time.perf_counter()
    motion = motionconv.read(take_file, joints="all")
    t_read = time.perf_counter() - start
    start = time.perf_counter()
    grounded, _ = motionconv.ground(motion, "auto")
    try:
        viewer = Viewer([figure(grounded, label, planted_feet(grounded), "")], 8799, 0)
    except ImportError:
        return None
    t_open = time.perf_counter() - start
    viewer.stop()
    return (
        f"motionconv view of the {label}: ground, figure, server up (beside reading it)",
        f"{t_open:.3f} s (read {t_read:.3f} s)",
        f"{t_open / t_read:.2f}x",
        f"< 5 s {'met' if t_open < 5 else 'MISSED'}",
    )


def make_amass(path: Path, seconds: float = 600.0, fps: float = 60.0) -> Path:
    """A 10-minute AMASS SMPL-H take: every joint swinging slowly, the root walking."""
    if path.exists():
        return path
    frames = int(seconds * fps) + 1
    t = np.arange(frames)[:, None] / fps
    rng = np.random.default_rng(0)
    rates, phases = rng.uniform(0.2, 1.5, 156), rng.uniform(0, 2 * np.pi, 156)
    poses = 0.3 * np.sin(2 * np.pi * rates * t + phases)
    poses[:, :3] = [np.pi / 2, 0.0, 0.0]  # standing up in AMASS's Z-up world
    trans = np.concatenate([np.sin(0.05 * t), np.cos(0.05 * t), np.full_like(t, 0.9)], 1)
    with open(path, "wb") as fh:
        np.savez(
            fh,
            poses=poses,
            trans=trans,
            betas=np.zeros(16),
            gender=np.array("neutral"),
            mocap_framerate=np.array(fps),
        )
    return path


def make_data(work: Path, long_take: bool) -> dict[str, Path]:
    from motionconv_arkit.synthetic import Performance, timestamps, write_capture

    files = {
        "bvh": work / "tiled_01_01.bvh",
        "numbers": work / "tiled_numbers.txt",
        "capture": work / "sixty_seconds.jsonl",
        "long": work / "ten_minutes.jsonl",
        "motcap": work / "ten_minutes_motcap.json",
    }
    if not files["bvh"].exists():
        text = (CORPUS / "cmu-cgspeed" / "01_01.bvh").read_text()
        head, motion = text.split("MOTION", 1)
        rows = [r for r in motion.strip().split("\n")[2:] if r.strip()] * TILES
        files["bvh"].write_text(
            head + f"MOTION\nFrames: {len(rows)}\nFrame Time: .0083333\n" + "\n".join(rows) + "\n"
        )
        files["numbers"].write_text("\n".join(rows) + "\n")
    if not files["capture"].exists():
        write_capture(
            files["capture"],
            Performance(seed=0),
            timestamps(60.0, 60.0, jitter=0.002, drop_every=97),
        )
    if long_take and not files["long"].exists():
        write_capture(
            files["long"], Performance(seed=0), timestamps(600.0, 60.0, jitter=0.002, drop_every=97)
        )
    if long_take and not files["motcap"].exists():
        from motionconv_arkit.synthetic_takes import write_motcap

        # Version 1.4 keeps every ~60 Hz update: 36,000 samples of 15 joint positions.
        write_motcap(files["motcap"], Performance(seed=0, hips_still=True), 600.0, version="1.4")
    return files


# -- steps run in a child process for their peak memory --------------------------------


def child(step: str, files: dict[str, str]) -> None:
    warnings.simplefilter("ignore")
    import motionconv

    motion = None
    if step in ("bvh_write", "usd_write", "glb_write"):
        src = files["bvh"] if step == "bvh_write" else files["capture"]
        motion = motionconv.read(src) if step == "bvh_write" else motionconv.read(src, joints="all")
        if step != "bvh_write":
            import pxr.Usd  # noqa: F401
            import pygltflib  # noqa: F401
            import trimesh  # noqa: F401

            import motionconv_gltf.writer  # noqa: F401 - libraries loaded before the baseline
            import motionconv_usd.writer  # noqa: F401
    base = rss_mb()
    reset_peak()
    start = time.perf_counter()
    out = Path(files["out"])
    if step == "bvh_read":
        motionconv.read(files["bvh"])
    elif step == "arkit_read":
        motionconv.read(files["capture"])
    elif step == "long_convert":
        motionconv.convert(
            files["long"], out / "long.bvh", force=True, read_options={"joints": "tracked"}
        )
    elif step == "bvh_write":
        motionconv.write(motion, out / "w.bvh", force=True)
    elif step == "usd_write":
        motionconv.write(motion, out / "w.usdc", force=True)
    elif step == "glb_write":
        motionconv.write(motion, out / "w.glb", force=True)
    print(
        json.dumps(
            {
                "seconds": time.perf_counter() - start,
                "extra_mb": peak_mb() - base,
                "peak_mb": peak_mb(),
            }
        )
    )


def measure_child(step: str, files: dict[str, Path], out: Path) -> dict:
    args = {k: str(v) for k, v in files.items()} | {"out": str(out)}
    run = subprocess.run(
        [sys.executable, __file__, "--child", step, json.dumps(args)],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(run.stdout.strip().splitlines()[-1])


# -- the table ------------------------------------------------------------------------


BEFORE_ISSUE_40 = "774a3b5"  # the last commit before reads of research files had a child


def _read_time_at(rev: str, path: Path, repeat: int) -> float | None:
    """Best time of ``motionconv.read(path)`` with the code of commit ``rev`` (a temporary
    git worktree, imported first on the path), or None where git cannot make one."""
    code = (
        "import sys, time, warnings; warnings.simplefilter('ignore')\n"
        "import motionconv\n"
        f"p = {str(path)!r}; motionconv.read(p); best = 1e9\n"
        f"for _ in range({repeat}):\n"
        "    t = time.perf_counter(); motionconv.read(p)\n"
        "    best = min(best, time.perf_counter() - t)\n"
        "print(motionconv.__file__, best)\n"
    )
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "before"
        made = subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree), rev],
            capture_output=True,
        )
        if made.returncode:
            return None
        try:
            env = {**os.environ, "PYTHONPATH": f"{tree / 'core'}{os.pathsep}{tree / 'plugins'}"}
            run = subprocess.run(
                [sys.executable, "-c", code], capture_output=True, text=True, env=env
            )
            where, _, seconds = run.stdout.strip().rpartition(" ")
            return float(seconds) if str(tree) in where else None
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)])


def research_row(rows: list, repeat: int) -> None:
    """MDM's results.npy through the research boundary (a child process per read, its
    start included, the pickle read by the allow-list machine) beside today's read before
    issue 40 (its commit's code, in a process of its own, the same way), and beside this
    code's read in this process (what the child's start adds)."""
    import motionconv
    from motionconv_smpl import joints

    mdm = ROOT / "tests" / "data" / "research" / "mdm_results_3x60.npy"
    repeat = max(repeat, 30)
    motionconv.read(mdm)
    t_child, t_here = best_side_by_side(
        lambda: motionconv.read(mdm),
        lambda: joints.read_joints_here(mdm, fps=None, sample=0, units="auto"),
        repeat=repeat,
    )
    t_before = _read_time_at(BEFORE_ISSUE_40, mdm, repeat)
    if t_before is None:
        rows.append(("MDM results.npy read in a child vs before issue 40", "no git", "-", "-"))
    else:
        rows.append(
            (
                f"MDM results.npy read, a child per read (start included) vs {BEFORE_ISSUE_40}",
                f"{t_child:.4f} s vs {t_before:.4f} s",
                f"{t_child / t_before:.2f}x",
                f"<= 1.5x {'met' if t_child <= 1.5 * t_before else 'MISSED'}",
            )
        )
    rows.append(
        (
            "  the same read in this process, no child (what the child's start adds)",
            f"{t_here:.4f} s vs {t_child:.4f} s",
            f"{t_here / t_child:.2f}x",
            "(fork, copy-on-write faults)",
        )
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the 10-minute take, bvhio")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument(
        "--work", type=Path, default=Path(tempfile.gettempdir()) / "motionconv-bench"
    )
    parser.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child[0], json.loads(args.child[1]))
        return 0
    warnings.simplefilter("ignore")
    args.work.mkdir(parents=True, exist_ok=True)
    out = args.work / "out"
    out.mkdir(exist_ok=True)
    files = make_data(args.work, long_take=not args.quick)
    import motionconv

    rows: list[tuple[str, str, str, str]] = []

    def row(name: str, ours: float, base: float, target: str, ok: bool) -> None:
        rows.append(
            (
                name,
                f"{ours:.3f} s vs {base:.3f} s",
                f"{ours / base:.2f}x",
                f"{target} {'met' if ok else 'MISSED'}",
            )
        )

    bvh_mb = files["bvh"].stat().st_size / 2**20
    t_load, t_read = best_side_by_side(
        lambda: np.loadtxt(files["numbers"]),
        lambda: motionconv.read(files["bvh"]),
        repeat=args.repeat,
    )
    row(
        f"BVH read {bvh_mb:.0f} MB vs np.loadtxt of its numbers",
        t_read,
        t_load,
        "<= 1.5x",
        t_read <= 1.5 * t_load,
    )
    if not args.quick:
        try:
            import bvhio

            t_bvhio = best(lambda: bvhio.readAsBvh(str(files["bvh"])), 2)
            rows.append(
                (
                    "BVH read vs bvhio.readAsBvh",
                    f"{t_read:.3f} s vs {t_bvhio:.3f} s",
                    f"{t_bvhio / t_read:.1f}x faster",
                    f">= 20x {'met' if t_bvhio >= 20 * t_read else 'MISSED'}",
                )
            )
        except ImportError:
            rows.append(("BVH read vs bvhio.readAsBvh", "bvhio not installed", "-", "-"))
    motion = motionconv.read(files["bvh"])
    numbers = np.loadtxt(files["numbers"])
    t_save, t_write = best_side_by_side(
        lambda: np.savetxt(out / "n.txt", numbers, fmt="%.6f"),
        lambda: motionconv.write(motion, out / "w.bvh", force=True),
        repeat=args.repeat,
    )
    row("BVH write vs np.savetxt(fmt='%.6f')", t_write, t_save, "<= 1.0x", t_write <= t_save)

    cap_mb = files["capture"].stat().st_size / 2**20

    def json_lines() -> None:
        with open(files["capture"]) as fh:
            for line in fh:
                json.loads(line)

    t_json, t_arkit = best_side_by_side(
        json_lines, lambda: motionconv.read(files["capture"]), repeat=args.repeat
    )
    row(
        f"ARKit read 60 s ({cap_mb:.0f} MB, 28 joints) vs json.loads of its lines",
        t_arkit,
        t_json,
        "<= 1.5x",
        t_arkit <= 1.5 * t_json,
    )
    # The write rows use the capture's 91 joints, as their targets were set for (a read's
    # default is the 28 tracked joints since every command shares one joint set).
    capture = motionconv.read(files["capture"], joints="all")
    t_cbvh, t_usd, t_glb = best_side_by_side(
        lambda: motionconv.write(capture, out / "c.bvh", force=True),
        lambda: motionconv.write(capture, out / "c.usdc", force=True),
        lambda: motionconv.write(capture, out / "c.glb", force=True),
        repeat=args.repeat,
    )
    row(
        "USD (.usdc) write of the capture vs its BVH write",
        t_usd,
        t_cbvh,
        "<= 0.5x",
        t_usd <= 0.5 * t_cbvh,
    )
    row(
        "GLB write of the capture vs its BVH write",
        t_glb,
        t_cbvh,
        "<= 0.25x",
        t_glb <= 0.25 * t_cbvh,
    )

    rig = motionconv.read(CORPUS / "bvh-toolbox" / "walk01.bvh").skeleton  # Mixamo's names
    from motionconv import ops

    t_fk, t_retarget = best_side_by_side(
        lambda: ops.forward_kinematics(capture),
        lambda: motionconv.retarget(capture, rig),
        repeat=args.repeat,
    )
    row(
        "retarget the capture (91 joints) onto a Mixamo rig vs its forward kinematics",
        t_retarget,
        t_fk,
        "<= 2x",
        t_retarget <= 2 * t_fk,
    )
    t_bones, t_planted = best_side_by_side(
        lambda: motionconv.retarget(capture, rig, ik=False),
        lambda: motionconv.retarget(capture, rig),
        repeat=args.repeat,
    )
    row(
        "retarget with planted feet (leg IK) vs bone directions alone",
        t_planted,
        t_bones,
        "<= 1.5x",
        t_planted <= 1.5 * t_bones,
    )

    # FBX: the 10-minute take (the 60-s capture with --quick), all 91 joints, beside its BVH.
    take_file = files["capture"] if args.quick else files["long"]
    take = motionconv.read(take_file, joints="all")
    label = "60 s" if args.quick else "10-minute take"
    t_tbvh, t_tfbx = best_side_by_side(
        lambda: motionconv.write(take, out / "t.bvh", force=True),
        lambda: motionconv.write(take, out / "t.fbx", force=True),
        repeat=min(args.repeat, 3),
    )
    row(
        f"FBX write of the {label} vs its BVH write",
        t_tfbx,
        t_tbvh,
        "<= 0.5x",
        t_tfbx <= 0.5 * t_tbvh,
    )
    t_rbvh, t_rfbx = best_side_by_side(
        lambda: motionconv.read(out / "t.bvh"),
        lambda: motionconv.read(out / "t.fbx"),
        repeat=min(args.repeat, 3),
    )
    row(
        f"FBX read of the {label} vs its BVH read",
        t_rfbx,
        t_rbvh,
        "<= 1.5x",
        t_rfbx <= 1.5 * t_rbvh,
    )
    # Grounding (feet on the floor, planted feet held) of the same take, beside its BVH read.
    t_gbvh, t_ground = best_side_by_side(
        lambda: motionconv.read(out / "t.bvh"),
        lambda: motionconv.ground(take),
        repeat=min(args.repeat, 3),
    )
    row(
        f"ground the {label} vs its BVH read",
        t_ground,
        t_gbvh,
        "<= 0.5x",
        t_ground <= 0.5 * t_gbvh,
    )
    view_row = view_opening(take_file, label, out)
    if view_row:
        rows.append(view_row)
    take = None  # free the long take before the memory rows

    if not args.quick:
        import orjson

        take_mb = files["motcap"].stat().st_size / 2**20
        t_orjson, t_take = best_side_by_side(
            lambda: orjson.loads(files["motcap"].read_bytes()),
            lambda: motionconv.convert(
                files["motcap"], out / "take.bvh", force=True, read_options={"joints": "tracked"}
            ),
            repeat=min(args.repeat, 3),
        )
        rows.append(
            (
                f"10-minute motcap 1.4 take ({take_mb:.0f} MB) to BVH vs orjson.loads",
                f"{t_take:.3f} s vs {t_orjson:.3f} s",
                f"{t_take / t_orjson:.1f}x",
                "(rotations solved from positions)",
            )
        )

        amass = make_amass(out / "ten_minutes_amass.npz")
        motionconv.convert(amass, out / "amass.bvh", force=True)
        t_bvh_read, t_amass = best_side_by_side(
            lambda: motionconv.read(out / "amass.bvh"),
            lambda: motionconv.convert(amass, out / "amass_again.bvh", force=True),
            repeat=min(args.repeat, 3),
        )
        rows.append(
            (
                "10-minute AMASS SMPL-H take (60 fps, 52 joints) to BVH vs reading that BVH",
                f"{t_amass:.3f} s vs {t_bvh_read:.3f} s",
                f"{t_amass / t_bvh_read:.2f}x",
                "(no target: read and written)",
            )
        )

    research_row(rows, args.repeat)

    memory: list[tuple[str, str, str, str]] = []
    sizes = {
        "bvh_read": bvh_mb,
        "arkit_read": cap_mb,
        "bvh_write": bvh_mb,
        "usd_write": cap_mb,
        "glb_write": cap_mb,
    }
    for step, label in [
        ("bvh_read", "BVH read"),
        ("arkit_read", "ARKit read 60 s"),
        ("bvh_write", "BVH write"),
        ("usd_write", "USD write"),
        ("glb_write", "GLB write"),
    ]:
        res = measure_child(step, files, out)
        ratio = res["extra_mb"] / sizes[step]
        target = ""
        if step == "bvh_read":
            target = f"<= 6x {'met' if ratio <= 6 else 'MISSED'}"
        memory.append(
            (
                f"{label}: extra memory vs input size",
                f"{res['extra_mb']:.0f} MB vs {sizes[step]:.0f} MB",
                f"{ratio:.1f}x",
                target,
            )
        )
    if not args.quick:
        res = measure_child("long_convert", files, out)
        long_mb = files["long"].stat().st_size / 2**20
        memory.append(
            (
                f"10-minute capture ({long_mb:.0f} MB) to BVH, peak memory",
                f"{res['peak_mb']:.0f} MB in {res['seconds']:.1f} s",
                f"{res['peak_mb'] / long_mb:.1f}x input",
                f"<= 4096 MB {'met' if res['peak_mb'] <= 4096 else 'MISSED'}",
            )
        )

    t_import = min(_time_cmd([sys.executable, "-c", "import motionconv"]) for _ in range(5))
    t_none = min(_time_cmd([sys.executable, "-c", "pass"]) for _ in range(5))
    t_help = min(_time_cmd([sys.executable, "-m", "motionconv", "--help"]) for _ in range(5))
    heavy = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys, motionconv; print([m for m in "
            "('pxr', 'pygltflib', 'trimesh') if m in sys.modules])",
        ],
        capture_output=True,
        text=True,
    ).stdout.strip()
    startup = [
        (
            "import motionconv (minus bare python start-up)",
            f"{t_import - t_none:.3f} s",
            f"heavy modules loaded: {heavy}",
            f"< 0.3 s {'met' if t_import - t_none < 0.3 else 'MISSED'}",
        ),
        ("motionconv --help", f"{t_help:.3f} s", "-", "-"),
    ]

    print(
        f"motionconv benchmarks, {time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores, "
        f"numpy {np.__version__}, Python {sys.version.split()[0]}"
    )
    width = max(len(r[0]) for r in rows + memory + startup)
    for title, table in (
        (f"speed (best of {args.repeat})", rows),
        ("memory", memory),
        ("start-up", startup),
    ):
        print(f"\n{title}")
        for name, figures, ratio, target in table:
            print(f"  {name:<{width}}  {figures:<26} {ratio:<28} {target}")
    return 0


def _time_cmd(cmd: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(cmd, capture_output=True, check=True)
    return time.perf_counter() - start


if __name__ == "__main__":
    raise SystemExit(main())
