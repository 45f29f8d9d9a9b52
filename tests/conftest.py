"""Suite-wide set-up: the disk cache of derived data (cpscene.cache) lives in a temporary folder
for the whole run, shared by the test process and the CLI subprocesses it starts, so the suite
neither reads nor fills the user's cache."""

from __future__ import annotations

import os
import shutil
import tempfile

import pytest

_CACHE_DIR = tempfile.mkdtemp(prefix="cpscene-test-cache-")


def pytest_configure(config: pytest.Config) -> None:
    os.environ["CPSCENE_CACHE_DIR"] = _CACHE_DIR


def pytest_unconfigure(config: pytest.Config) -> None:
    shutil.rmtree(_CACHE_DIR, ignore_errors=True)
