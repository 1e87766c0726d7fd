"""Coverage-guided fuzz targets (atheris) for the BVH, ARKit, glTF (.glb), USD (.usdc,
.usda) and FBX readers.

    .venv/bin/pip install atheris
    .venv/bin/python tests/fuzz/fuzz_readers.py bvh tests/fuzz/corpus/bvh -max_total_time=600
    .venv/bin/python tests/fuzz/fuzz_readers.py arkit tests/fuzz/corpus/arkit -max_total_time=600
    .venv/bin/python tests/fuzz/fuzz_readers.py glb tests/fuzz/corpus/glb -max_total_time=600
    .venv/bin/python tests/fuzz/fuzz_readers.py usdc tests/fuzz/corpus/usdc -max_total_time=600
    .venv/bin/python tests/fuzz/fuzz_readers.py usda tests/fuzz/corpus/usda -max_total_time=600
    .venv/bin/python tests/fuzz/fuzz_readers.py fbx tests/fuzz/corpus/fbx -max_total_time=600
    .venv/bin/python tests/fuzz/fuzz_readers.py fbx-structure tests/fuzz/corpus/fbx \
        -max_total_time=600

``fbx-structure`` mutates FBX files as FBX (tests/formats/fbx/mutations.py: a binary
file's node records, an ASCII file's tokens) before libFuzzer's own byte mutations.

The research families (``npy``, ``npy-plain``, ``npz``, ``pkl``, ``joblib``, ``pt``) start
from the seeds in tests/data/research and mutate their pickles opcode by opcode
(tests/research_mutations.py) two times in three; their corpus folder may start empty:

    .venv/bin/python tests/fuzz/fuzz_readers.py pkl /tmp/corpus-pkl -max_total_time=600

Any exception other than MotionConvError, or a read slower than a few seconds, is a
finding: libFuzzer stops and writes the input as crash-*/timeout-* in the current folder.
Not collected by pytest (the file name does not start with test_).
"""

from __future__ import annotations

import os
import sys
import tempfile
import warnings

import atheris

with atheris.instrument_imports():
    import motionconv
    import motionconv_arkit.capture  # noqa: F401
    import motionconv_arkit.convert  # noqa: F401
    import motionconv_bvh.hierarchy  # noqa: F401
    import motionconv_bvh.motion_data  # noqa: F401
    import motionconv_bvh.reader  # noqa: F401
    import motionconv_fbx.codec.ascii_parse  # noqa: F401
    import motionconv_fbx.codec.binary_parse  # noqa: F401
    import motionconv_fbx.read.reader  # noqa: F401
    import motionconv_gltf.checks  # noqa: F401
    import motionconv_gltf.reader  # noqa: F401
    import motionconv_smpl.containers  # noqa: F401
    import motionconv_smpl.joints  # noqa: F401
    import motionconv_smpl.reader  # noqa: F401
    import motionconv_usd.reader  # noqa: F401
    from motionconv.io import pickles  # noqa: F401

SUFFIXES = {
    "fbx-structure": ".fbx",
    "bvh": ".bvh",
    "arkit": ".jsonl",
    "glb": ".glb",
    "usdc": ".usdc",
    "usda": ".usda",
    "fbx": ".fbx",
    "npy": ".npy",
    "npy-plain": ".npy",
    "npz": ".npz",
    "pkl": ".pkl",
    "joblib": ".pkl",
    "pt": ".pt",
}
RESEARCH = {"npy": "joints", "npy-plain": "joints"}
TARGET = sys.argv.pop(1) if len(sys.argv) > 1 and sys.argv[1] in SUFFIXES else "bvh"
SUFFIX = SUFFIXES[TARGET]
FORMAT = {"glb": "gltf", "usdc": "usd", "usda": "usd", "fbx-structure": "fbx"}.get(TARGET, TARGET)
if TARGET in ("npy", "npy-plain", "npz", "pkl", "joblib", "pt"):
    FORMAT = RESEARCH.get(TARGET, "smpl")
TMP = tempfile.mkdtemp(prefix="motionconv-fuzz-")
PATH = os.path.join(TMP, "input" + SUFFIX)
warnings.simplefilter("ignore")


def one_input(data: bytes) -> None:
    with open(PATH, "wb") as fh:
        fh.write(data)
    if FORMAT in ("smpl", "joints"):
        research_here()
        return
    try:
        motionconv.read(PATH, format=FORMAT)
    except motionconv.MotionConvError as exc:
        if "it was ended by" in str(exc) or "no answer in" in str(exc):
            raise AssertionError(f"the reading child died: {exc}") from None


def fbx_structure(data: bytes, max_size: int, seed: int) -> bytes:
    """An FBX-aware mutation of ``data`` (a binary or ASCII file from the corpus) two times
    in three, else one of libFuzzer's; input that is no longer FBX gets libFuzzer's."""
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", ".."))
    import numpy as np

    from tests.formats.fbx import mutations

    rng = np.random.default_rng(seed)
    if seed % 3:
        try:
            if data.startswith(b"Kaydara FBX Binary"):
                return mutations.mutate_binary(data, rng)[1][:max_size]
            return mutations.mutate_ascii(data.decode("utf-8", "replace"), rng)[1].encode()[
                :max_size
            ]
        except Exception:  # damaged past what the walk reads: libFuzzer's bytes alone
            pass
    return atheris.Mutate(data[:max_size], max_size)


def research_here() -> None:
    """The research read in this process (not through its child), so that libFuzzer
    sees its coverage and a crash is a finding, not a ReadError."""
    from motionconv_smpl.joints import read_joints_here
    from motionconv_smpl.reader import read_smpl_here

    try:
        if FORMAT == "joints":
            read_joints_here(PATH, fps=None, sample=0, units="auto")
        else:
            read_smpl_here(PATH, fps=None, up="auto", subject=0, model=None)
    except motionconv.MotionConvError:
        pass


def research_structure(data: bytes, max_size: int, seed: int) -> bytes:
    """A pickle-aware mutation (tests/research_mutations.py) of ``data``, or of the
    family's seed when the corpus gives nothing, two times in three; else libFuzzer's."""
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", ".."))
    import numpy as np

    from tests import research_mutations

    if not data:
        data = research_mutations.seed(TARGET)[0]
    if seed % 3:
        try:
            return research_mutations.mutate(TARGET, data, np.random.default_rng(seed))[:max_size]
        except Exception:  # noqa: BLE001 (damaged past what the mutator reads)
            pass
    return atheris.Mutate(data[:max_size], max_size)


if __name__ == "__main__":
    extra = {"custom_mutator": fbx_structure} if TARGET == "fbx-structure" else {}
    if FORMAT in ("smpl", "joints"):
        extra = {"custom_mutator": research_structure}
        corpus = next((a for a in sys.argv[1:] if not a.startswith("-")), None)
        if corpus and os.path.isdir(corpus) and not os.listdir(corpus):
            sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", ".."))
            from tests import research_mutations

            with open(os.path.join(corpus, "seed"), "wb") as fh:
                fh.write(research_mutations.seed(TARGET)[0])
    atheris.Setup(sys.argv + ["-timeout=10", "-rss_limit_mb=4096"], one_input, **extra)
    atheris.Fuzz()
