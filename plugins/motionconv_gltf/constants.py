"""The glTF 2.0 numbers the reader, the writer and the checks share, written once: the
accessor component types (with their numpy types, byte sizes and normalisation), the
accessor types' widths, what each animation path holds, and the binary container's
magic and chunk tags."""

from __future__ import annotations

import numpy as np

BYTE, UBYTE, SHORT, USHORT, UINT, FLOAT = 5120, 5121, 5122, 5123, 5125, 5126
# componentType -> numpy type (its item size is the component's bytes)
COMPONENT_DTYPES: dict[int, type] = {
    BYTE: np.int8,
    UBYTE: np.uint8,
    SHORT: np.int16,
    USHORT: np.uint16,
    UINT: np.uint32,
    FLOAT: np.float32,
}
COMPONENT_BYTES = {c: np.dtype(t).itemsize for c, t in COMPONENT_DTYPES.items()}
# what a normalized integer component is divided by
NORMALIZED_SCALE = {BYTE: 127.0, UBYTE: 255.0, SHORT: 32767.0, USHORT: 65535.0}

# accessor type -> components per element
TYPE_WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
TYPE_OF_WIDTH = {1: "SCALAR", 3: "VEC3", 4: "VEC4", 16: "MAT4"}  # what the writer writes
PATH_TYPES = {"translation": "VEC3", "rotation": "VEC4", "scale": "VEC3"}
INTERPOLATIONS = (None, "LINEAR", "STEP", "CUBICSPLINE")

ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
GLB_MAGIC, GLB_VERSION = 0x46546C67, 2  # "glTF"
JSON_CHUNK, BIN_CHUNK = 0x4E4F534A, 0x004E4942  # "JSON", "BIN\0"
