"""The data build: checksum, wheel reading, failure paths, determinism and --check."""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import zipfile
from collections.abc import Mapping
from pathlib import Path

import pytest

from cpscene.data import build as B
from cpscene.errors import DataError

MINIMAL: dict[str, dict[str, object]] = {name: {} for name in B.SOURCE_FILES}


def _wheel(path: Path, files: Mapping[str, bytes | str] | None = None, licence: bool = True) -> Path:
    files = files if files is not None else {n: json.dumps(v) for n, v in MINIMAL.items()}
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in files.items():
            zf.writestr(B.DATABASES + name, data)
        if licence:
            zf.writestr(B.LICENSE_MEMBER, "Apache License\nCopyright 2022 Allen Institute for AI\n")
    return path


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture()
def existing(tmp_path: Path) -> Path:
    out = tmp_path / "out"
    out.mkdir()
    (out / "corpus.json").write_text("OLD")
    return out


def _untouched(out: Path) -> None:
    assert sorted(p.name for p in out.iterdir()) == ["corpus.json"]
    assert (out / "corpus.json").read_text() == "OLD"


def test_sha256_of_matches_hashlib(tmp_path: Path) -> None:
    p = tmp_path / "f.bin"
    p.write_bytes(b"cpscene" * 1000)
    assert B.sha256_of(p) == hashlib.sha256(b"cpscene" * 1000).hexdigest()


def test_wrong_checksum_leaves_output_untouched(tmp_path: Path, existing: Path) -> None:
    w = _wheel(tmp_path / "w.whl")
    with pytest.raises(DataError, match="sha256 mismatch"):
        B.build(existing, wheel=w)  # pinned checksum cannot match a fabricated wheel
    _untouched(existing)


def test_not_a_zip(tmp_path: Path, existing: Path) -> None:
    w = tmp_path / "w.whl"
    w.write_bytes(b"this is not a zip file")
    with pytest.raises(DataError, match="not a readable wheel"):
        B.build(existing, wheel=w, expected_sha256=_sha(w))
    _untouched(existing)


def test_missing_member_is_named(tmp_path: Path, existing: Path) -> None:
    files = {n: json.dumps(v) for n, v in MINIMAL.items() if n != "asset-database.json"}
    w = _wheel(tmp_path / "w.whl", files)
    with pytest.raises(DataError, match="asset-database.json"):
        B.build(existing, wheel=w, expected_sha256=_sha(w))
    _untouched(existing)


def test_missing_licence(tmp_path: Path, existing: Path) -> None:
    w = _wheel(tmp_path / "w.whl", licence=False)
    with pytest.raises(DataError, match="LICENSE"):
        B.build(existing, wheel=w, expected_sha256=_sha(w))
    _untouched(existing)


def test_malformed_json_is_named(tmp_path: Path, existing: Path) -> None:
    files: dict[str, bytes | str] = {n: json.dumps(v) for n, v in MINIMAL.items()}
    files["material-database.json"] = "{not json"
    w = _wheel(tmp_path / "w.whl", files)
    with pytest.raises(DataError, match="material-database.json"):
        B.build(existing, wheel=w, expected_sha256=_sha(w))
    _untouched(existing)


def test_wrong_structure_is_a_data_error(tmp_path: Path, existing: Path) -> None:
    files: dict[str, bytes | str] = {n: json.dumps(v) for n, v in MINIMAL.items()}
    files["ai2thor-object-metadata.json"] = json.dumps([1, 2, 3])
    w = _wheel(tmp_path / "w.whl", files)
    with pytest.raises(DataError, match="ai2thor-object-metadata.json"):
        B.build(existing, wheel=w, expected_sha256=_sha(w))
    _untouched(existing)


def test_dumps_is_deterministic_and_compact() -> None:
    a = B.dumps({"b": 1, "a": [1.5, {"d": 2, "c": 3}]})
    assert a == b'{"a":[1.5,{"c":3,"d":2}],"b":1}\n'
    assert B.dumps({"a": [1.5, {"c": 3, "d": 2}], "b": 1}) == a


def test_check_reports_differing_files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """check() compares a rebuild with the target folder file by file (offline, faked build)."""
    fresh = {name: f"content of {name}\n".encode() for name in B.OUTPUT_FILES}

    def fake_build(out_dir: Path | str, wheel: object = None, expected_sha256: str = "") -> list[Path]:
        for name, data in fresh.items():
            (Path(out_dir) / name).write_bytes(data)
        return [Path(out_dir) / n for n in fresh]

    monkeypatch.setattr(B, "build", fake_build)
    target = tmp_path / "pkg"
    target.mkdir()
    for name, data in fresh.items():
        (target / name).write_bytes(data)
    assert B.check(out_dir=target) == []
    (target / "catalog.json").write_bytes(b"modified\n")
    (target / "NOTICE").unlink()
    assert B.check(out_dir=target) == ["catalog.json", "NOTICE"]


# ------------------------------------------------------------- with the real wheel


@pytest.fixture(scope="session")
def real_wheel() -> Path:
    """The pinned wheel: $CPSCENE_PROCTHOR_WHEEL, else one time-bounded pip download."""
    env = os.environ.get("CPSCENE_PROCTHOR_WHEEL")
    if env and Path(env).is_file():
        return Path(env)
    if os.environ.get("CPSCENE_NO_NETWORK"):
        pytest.skip("no wheel given and CPSCENE_NO_NETWORK is set")
    tmp = Path(tempfile.mkdtemp(prefix="cpscene-test-wheel-"))
    try:
        return B.download_wheel(tmp, timeout=90)
    except DataError as exc:
        pytest.skip(f"procthor wheel unavailable: {exc}")


def test_real_build_matches_packaged_and_check_detects_change(real_wheel: Path, tmp_path: Path) -> None:
    out = tmp_path / "built"
    B.build(out, wheel=real_wheel)
    pkg = B.package_data_dir()
    for name in B.OUTPUT_FILES:
        assert (out / name).read_bytes() == (pkg / name).read_bytes(), name
    assert B.check(wheel=real_wheel, out_dir=out) == []
    data = json.loads((out / "finishes.json").read_text())
    data["finishes"][0]["munsell"] = "N5"
    (out / "finishes.json").write_bytes(B.dumps(data))
    assert B.check(wheel=real_wheel, out_dir=out) == ["finishes.json"]


def test_cli_check_exit_code(real_wheel: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from cpscene.cli import main

    out = tmp_path / "o"
    out.mkdir()
    for name in B.OUTPUT_FILES:  # the packaged files are a build's output (the test above)
        (out / name).write_bytes((B.package_data_dir() / name).read_bytes())
    assert main(["data", "build", "--wheel", str(real_wheel), "--out", str(out), "--check"]) == 0
    (out / "annotations.json").write_bytes(b"{}\n")
    assert main(["data", "build", "--wheel", str(real_wheel), "--out", str(out), "--check"]) == 1
    assert "annotations.json" in capsys.readouterr().out




def test_groups_command_without_module(monkeypatch: pytest.MonkeyPatch) -> None:
    import argparse
    import importlib.util

    from cpscene.commands import data as cmd

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "cpscene.groups" else real(name, *a)
    )
    with pytest.raises(DataError, match="cpscene.groups"):
        cmd._groups(argparse.Namespace(json=True))
