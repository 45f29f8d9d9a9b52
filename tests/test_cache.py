"""cpscene.cache: derived data computed once, reused by later processes, safe under concurrent writers."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from cpscene import cache

ROOT = Path(__file__).resolve().parents[1]


def _python(code: str, cache_dir: Path, timeout: float = 240) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "CPSCENE_CACHE_DIR": str(cache_dir), "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, env=env,
                          timeout=timeout, cwd=ROOT)


COMPUTE = """
    from cpscene.corpus import occupation_stats
    from cpscene.groups import grouped_pairs
    from cpscene.lists import category_model
    from cpscene.style import palette_of
    from cpscene.topics import topic_table
    print(repr((sorted(occupation_stats()), len(grouped_pairs()), topic_table().labels,
                sorted(category_model().lists), palette_of("sample:coffee").colours[0].rgb)))
"""


def test_a_second_process_reuses_the_derived_data(tmp_path: Path) -> None:
    first = _python(COMPUTE, tmp_path)
    assert first.returncode == 0, first.stderr
    names = sorted({p.name.split("-")[0] for p in tmp_path.glob("*.pickle")})
    assert names == ["category_model", "group_table", "occupation_stats", "sample_palette", "topic_table"]
    # the second process has every computation replaced by a failure: only the disk cache can answer
    patched = textwrap.dedent("""
        import sys
        def boom(*a, **k):
            raise AssertionError("recomputed instead of read from the cache")
        import cpscene.corpus, cpscene.groups, cpscene.lists, cpscene.style.extract, cpscene.topics
        cpscene.corpus._occupation_stats = boom
        cpscene.groups._compute_group_table = boom
        cpscene.lists.build_category_model = boom
        cpscene.style.extract.extract_palette = boom
        cpscene.topics._packaged = boom
    """) + textwrap.dedent(COMPUTE) + textwrap.dedent("""
        assert "scipy.stats" not in sys.modules  # the occupation fit's import is skipped on a hit
    """)
    second = _python(patched, tmp_path)
    assert second.returncode == 0, second.stderr
    assert second.stdout == first.stdout


def test_concurrent_writers_leave_one_complete_entry(tmp_path: Path) -> None:
    code = """
        import time
        from cpscene.cache import cached
        def slow():
            time.sleep(0.3)
            return list(range(200_000))
        value = cached("race", (1,), slow)
        assert value == list(range(200_000))
        print("ok")
    """
    env = {**os.environ, "CPSCENE_CACHE_DIR": str(tmp_path), "PYTHONPATH": str(ROOT)}
    procs = [subprocess.Popen([sys.executable, "-c", textwrap.dedent(code)], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(4)]
    for p in procs:
        out, err = p.communicate(timeout=120)
        assert p.returncode == 0 and out.strip() == "ok", err
    assert [p.name.split("-")[0] for p in tmp_path.iterdir()] == ["race"]  # no temporary files left
    reader = _python("""
        from cpscene.cache import cached
        def boom():
            raise AssertionError("recomputed")
        assert cached("race", (1,), boom) == list(range(200_000))
    """, tmp_path)
    assert reader.returncode == 0, reader.stderr


def test_keys_corruption_and_switches(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CPSCENE_CACHE_DIR", str(tmp_path))
    calls: list[int] = []

    def make(v: int):  # type: ignore[no-untyped-def]
        def f() -> int:
            calls.append(v)
            return v
        return f

    assert cache.cached("k", (1,), make(1)) == 1
    assert cache.cached("k", (1,), make(99)) == 1  # a hit
    assert cache.cached("k", (2,), make(2)) == 2  # other parameters, other entry
    assert calls == [1, 2]
    path = cache.entry_path("k", (1,))
    assert path is not None and path.is_file()
    path.write_bytes(b"truncated")
    assert cache.cached("k", (1,), make(3)) == 3  # an unreadable entry is recomputed and rewritten
    assert cache.cached("k", (1,), make(4)) == 3
    monkeypatch.setenv("CPSCENE_CACHE", "off")
    assert cache.cache_dir() is None
    assert cache.cached("k", (1,), make(5)) == 5
    monkeypatch.delenv("CPSCENE_CACHE")
    assert cache.clear() == 2 and not list(tmp_path.glob("*.pickle"))


def test_cache_folder_follows_xdg_and_survives_an_unwritable_one(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("CPSCENE_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.cache_dir() == tmp_path / "xdg" / "cpscene"
    blocker = tmp_path / "file"
    blocker.write_text("x")
    monkeypatch.setenv("CPSCENE_CACHE_DIR", str(blocker / "sub"))
    assert cache.cached("k", (), lambda: 7) == 7  # no cache, same answer


def test_fingerprint_covers_data_code_and_libraries() -> None:
    fp = cache.fingerprint()
    assert len(fp) == 64
    assert all(cache._library_version(m, d) != "-" for m, d in cache._LIBRARIES)
