"""Shared fixtures: the shared BVH corpus, and a fresh plugin host per test."""

from __future__ import annotations

from pathlib import Path

import pytest

from motionconv import plugins

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
CORPUS = SHARED / "corpus" / "bvh"


def corpus_files() -> list[Path]:
    return sorted(CORPUS.rglob("*.bvh"))


@pytest.fixture(autouse=True)
def _fresh_plugins():
    plugins.reset()
    yield
    plugins.reset()


@pytest.fixture
def corpus() -> Path:
    if not CORPUS.is_dir():
        pytest.fail(f"the shared corpus is missing at {CORPUS}")
    return CORPUS
