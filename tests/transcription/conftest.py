"""The node-derivative cache's tests share a cache of their own."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture
def root(tmp_path, monkeypatch) -> Path:
    """An empty cache directory of this test, the cache on and nothing compiled unless the
    test compiles on purpose."""
    monkeypatch.setenv("BIOOC_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("BIOOC_CACHE", "on")
    monkeypatch.setenv("BIOOC_COMPILE", "off")
    return tmp_path / "cache"
