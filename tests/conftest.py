"""Shared fixtures: the BVH corpus (tests/support.py says where it is) and a fresh plugin
host per test."""

from __future__ import annotations

from pathlib import Path

import pytest

from motionconv.io import plugins

from .support import CORPUS


@pytest.fixture(autouse=True)
def _fresh_plugins():
    plugins.reset()
    yield
    plugins.reset()


@pytest.fixture
def corpus() -> Path:
    return CORPUS
