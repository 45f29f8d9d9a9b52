from __future__ import annotations

from pathlib import Path

import pytest

from cpscene.errors import InputError
from cpscene.io import atomic_path, atomic_write_bytes, atomic_write_text


def test_write_replaces_and_leaves_only_the_target(tmp_path: Path) -> None:
    out = tmp_path / "a.json"
    out.write_text("old", encoding="utf-8")
    atomic_write_text(out, "new \u00e9\n")
    assert out.read_text(encoding="utf-8") == "new \u00e9\n"
    atomic_write_bytes(out, b"\x00\x01")
    assert out.read_bytes() == b"\x00\x01"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]


def test_failure_keeps_the_old_file_and_no_temp(tmp_path: Path) -> None:
    out = tmp_path / "plot.svg"
    out.write_text("old", encoding="utf-8")
    with pytest.raises(RuntimeError), atomic_path(out) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".svg"
        tmp.write_text("half", encoding="utf-8")
        raise RuntimeError("writer failed")
    assert out.read_text(encoding="utf-8") == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plot.svg"]


def test_missing_folder_is_an_input_error(tmp_path: Path) -> None:
    target = tmp_path / "nope" / "a.txt"
    with pytest.raises(InputError, match="cannot write") as exc:
        atomic_write_text(target, "x")
    assert exc.value.path == str(target)


def test_replacing_a_folder_is_an_input_error_and_leaves_no_temp(tmp_path: Path) -> None:
    (tmp_path / "d").mkdir()
    with pytest.raises(InputError):
        atomic_write_text(tmp_path / "d", "x")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"]
