"""A binary FBX file's node tree written out as ASCII FBX 7.x text, the way Autodesk's SDK
writes it (``Name: props {`` ... ``}``, ``Model::Hips`` names, arrays as ``*N { a: ... }``),
so that every binary file in the tests can also be read as ASCII. Written here, apart
from the plugin, which writes no ASCII."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motionconv_fbx.codec import binary_parse
from motionconv_fbx.codec.tree import Node


def to_ascii(binary_file: Path, out: Path) -> Path:
    data = binary_file.read_bytes()
    document = binary_parse.parse(binary_file, data)
    lines = [f"; FBX {document.version // 1000}.{document.version % 1000 // 100}.0 project file"]
    lines.append("; written from a binary file by the tests")
    lines.append("")
    for node in document.root.children:
        _node(node, 0, lines)
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return out


def _node(node: Node, depth: int, lines: list[str]) -> None:
    tab = "\t" * depth
    arrays = [p for p in node.props if isinstance(p, np.ndarray)]
    if arrays:  # one array, alone: how FBX holds them
        values = arrays[0].reshape(-1)
        lines.append(f"{tab}{node.name}: *{values.size} {{")
        lines.append(f"{tab}\ta: {','.join(_number(v) for v in values.tolist())}")
        lines.append(f"{tab}}}")
        return
    head = f"{tab}{node.name}: {', '.join(_prop(p) for p in node.props)}".rstrip()
    if node.children or node.block:
        lines.append(head + " {")
        for child in node.children:
            _node(child, depth + 1, lines)
        lines.append(f"{tab}}}")
    else:
        lines.append(head)


def _prop(value) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, (int, float)):
        return _number(value)
    if isinstance(value, bytes):
        return '""'  # raw data (thumbnails, the file id): not part of the scene
    text = str(value)
    if "\x00\x01" in text:  # a binary object name: "Hips\0\1Model" is "Model::Hips" in text
        name, _, cls = text.partition("\x00\x01")
        text = f"{cls}::{name}"
    return '"' + text.replace('"', "&quot;") + '"'


def _number(value) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return str(value)
    return repr(float(value))
