"""Shared fixtures: the BVH corpus (in the repository: tests/data/bvh, permissively licensed
files; plus the project's larger shared corpus at ../shared/corpus/bvh when it exists), and a
fresh plugin host per test."""

from __future__ import annotations

from pathlib import Path

import pytest

from motionconv import plugins

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT / "tests" / "data" / "bvh"
SHARED = ROOT.parent / "shared"
SHARED_CORPUS = SHARED / "corpus" / "bvh"
NOT_SHARED = (
    "needs the shared corpus at ../shared/corpus/bvh (its licence keeps it out of "
    "the repository; see tests/data/PROVENANCE.md)"
)


def corpus_files() -> list[Path]:
    """Every corpus file: the repository's, and the shared corpus's others when present."""
    files = {p.relative_to(CORPUS): p for p in CORPUS.rglob("*.bvh")}
    if SHARED_CORPUS.is_dir():
        for p in SHARED_CORPUS.rglob("*.bvh"):
            files.setdefault(p.relative_to(SHARED_CORPUS), p)
    return [files[k] for k in sorted(files)]


def corpus_file(rel: str) -> Path:
    """A corpus file by its relative path; skips the test when only the shared corpus has
    it and the shared corpus is not beside the checkout."""
    for base in (CORPUS, SHARED_CORPUS):
        if (base / rel).is_file():
            return base / rel
    pytest.skip(NOT_SHARED)


@pytest.fixture(autouse=True)
def _fresh_plugins():
    plugins.reset()
    yield
    plugins.reset()


@pytest.fixture
def corpus() -> Path:
    return CORPUS
