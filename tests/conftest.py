"""Suite-wide set-up: the disk cache of derived data (cpscene.cache) lives in a temporary folder
for the whole run, shared by the test process and the CLI subprocesses it starts, so the suite
neither reads nor fills the user's cache. Without the service extra (a core install plus pytest)
the service test modules are not collected; ``pip install -e ".[test]"`` has everything."""

from __future__ import annotations

import importlib.util
import os
import shutil
import tempfile

import pytest

_CACHE_DIR = tempfile.mkdtemp(prefix="cpscene-test-cache-")

collect_ignore_glob: list[str] = []
if any(importlib.util.find_spec(m) is None for m in ("fastapi", "uvicorn", "httpx")):
    collect_ignore_glob.append("test_service*.py")


def pytest_configure(config: pytest.Config) -> None:
    os.environ["CPSCENE_CACHE_DIR"] = _CACHE_DIR


def pytest_unconfigure(config: pytest.Config) -> None:
    shutil.rmtree(_CACHE_DIR, ignore_errors=True)
