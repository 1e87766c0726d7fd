"""Coverage-guided fuzz targets (atheris) for the BVH, ARKit, glTF (.glb), USD (.usdc,
.usda) and FBX readers.

    .venv/bin/pip install atheris
    .venv/bin/python tests/fuzz/fuzz_readers.py bvh tests/fuzz/corpus/bvh -max_total_time=600
    .venv/bin/python tests/fuzz/fuzz_readers.py arkit tests/fuzz/corpus/arkit -max_total_time=600
    .venv/bin/python tests/fuzz/fuzz_readers.py glb tests/fuzz/corpus/glb -max_total_time=600
    .venv/bin/python tests/fuzz/fuzz_readers.py usdc tests/fuzz/corpus/usdc -max_total_time=600
    .venv/bin/python tests/fuzz/fuzz_readers.py usda tests/fuzz/corpus/usda -max_total_time=600
    .venv/bin/python tests/fuzz/fuzz_readers.py fbx tests/fuzz/corpus/fbx -max_total_time=600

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
    import motionconv_usd.reader  # noqa: F401

SUFFIXES = {
    "bvh": ".bvh",
    "arkit": ".jsonl",
    "glb": ".glb",
    "usdc": ".usdc",
    "usda": ".usda",
    "fbx": ".fbx",
}
TARGET = sys.argv.pop(1) if len(sys.argv) > 1 and sys.argv[1] in SUFFIXES else "bvh"
SUFFIX = SUFFIXES[TARGET]
FORMAT = {"glb": "gltf", "usdc": "usd", "usda": "usd"}.get(TARGET, TARGET)
TMP = tempfile.mkdtemp(prefix="motionconv-fuzz-")
PATH = os.path.join(TMP, "input" + SUFFIX)
warnings.simplefilter("ignore")


def one_input(data: bytes) -> None:
    with open(PATH, "wb") as fh:
        fh.write(data)
    try:
        motionconv.read(PATH, format=FORMAT)
    except motionconv.MotionConvError:
        pass


if __name__ == "__main__":
    atheris.Setup(sys.argv + ["-timeout=10", "-rss_limit_mb=4096"], one_input)
    atheris.Fuzz()
