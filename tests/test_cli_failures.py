"""Inputs that used to crash the CLI with a traceback (issue 17, item 8): each is now one line
``cpscene: error: WHERE: WHAT`` and the exit code of its class (2 for bad input)."""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
import threading
import zlib
from pathlib import Path

import pytest
from test_cli_solve import TINY, _fake_result, fake_solve, house  # noqa: F401 - fixtures

from cpscene.cli import main
from cpscene.errors import InputError
from cpscene.limits import SEED_MAX, check_seed


def _one_line_error(err: str, needle: str) -> None:
    assert "Traceback" not in err, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("cpscene: error: "), err
    assert needle in lines[0], err


def _png_header(path: Path, w: int, h: int) -> Path:
    """A PNG whose header claims w x h pixels (the pixel data is a stub: nothing large is allocated
    unless a decoder goes past the size checks)."""
    def chunk(t: bytes, d: bytes) -> bytes:
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))

    ihdr = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64))
                     + chunk(b"IEND", b""))
    return path


# ------------------------------------------------------------------ house files
def test_deeply_nested_json_house(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = tmp_path / "deep.json"
    p.write_text("[" * 100_000 + "]" * 100_000)
    assert main(["solve", str(p), "-s", "sample:coffee", "-o", str(tmp_path / "o")]) == 2
    _one_line_error(capsys.readouterr().err, "JSON nested too deeply")
    assert not (tmp_path / "o").exists()


def test_fifo_house_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "house.json"
    os.mkfifo(fifo)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    proc = subprocess.run([sys.executable, "-m", "cpscene", "lists", str(fifo)], capture_output=True, text=True,
                          timeout=60, env=env)  # it used to block forever on open()
    assert proc.returncode == 2
    _one_line_error(proc.stderr, "special file")


def test_folder_as_house(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["lists", str(tmp_path)]) == 2
    _one_line_error(capsys.readouterr().err, "got a folder")


# ------------------------------------------------------------------ images
@pytest.mark.parametrize(("w", "h", "needle"), [
    (14_000, 14_000, "cannot decode image"),  # 196 MP: above Pillow's 179 MP limit, below cpscene's 200 MP cap
    (20_000, 20_000, "above the 200 MP cap"),  # above both (and above twice Pillow's limit)
])
def test_image_above_pillows_bomb_limit(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                        w: int, h: int, needle: str) -> None:
    img = _png_header(tmp_path / "big.png", w, h)
    assert main(["palette", str(img)]) == 2
    _one_line_error(capsys.readouterr().err, needle)


def test_solve_style_above_pillows_bomb_limit(house: Path, tmp_path: Path, fake_solve, capsys) -> None:  # type: ignore[no-untyped-def]  # noqa: F811
    calls = fake_solve(_fake_result("proven_optimal"))
    img = _png_header(tmp_path / "big.png", 14_000, 14_000)
    assert main(["solve", str(house), "--style", str(img), "-o", str(tmp_path / "o")]) == 2
    _one_line_error(capsys.readouterr().err, "big.png")
    assert calls == []


def test_pillow_limit_is_restored() -> None:
    from PIL import Image

    from cpscene.style.image import _load_pil

    before = Image.MAX_IMAGE_PIXELS
    with pytest.raises(InputError):
        _load_pil(Path("/nonexistent/cpscene-test.png"), None)
    assert Image.MAX_IMAGE_PIXELS == before


# ------------------------------------------------------------------ seeds: one check for CLI, library, service
@pytest.mark.parametrize("argv", [
    ["solve", "{house}", "-s", "sample:coffee", "--seed", "2147483648"],
    ["solve", "{house}", "-s", "sample:coffee", "--seed", "-1"],
    ["palette", "sample:coffee", "--seed", str(2**64)],
    ["bench", "{house}", "--seed", "2147483648", "-o", "{tmp}/b"],
])
def test_seed_out_of_range_cli(argv: list[str], house: Path, tmp_path: Path, fake_solve, capsys) -> None:  # type: ignore[no-untyped-def]  # noqa: F811
    calls = fake_solve(_fake_result("proven_optimal"))
    args = [a.format(house=house, tmp=tmp_path) for a in argv]
    assert main(args) == 2
    _one_line_error(capsys.readouterr().err, f"--seed: the seed must be an integer in [0, {SEED_MAX}]")
    assert calls == []


def test_seed_range_library_and_service() -> None:
    from cpscene.models.lists import solve_lists
    from cpscene.service.config import Limits
    from cpscene.service.request import RequestError, normalise_limits
    from cpscene.solve import SolveParams

    assert check_seed(SEED_MAX) == SEED_MAX and SolveParams(seed=SEED_MAX).seed == SEED_MAX
    for bad in (SEED_MAX + 1, -1, 2**70):
        with pytest.raises(InputError, match=r"seed must be an integer in \[0, 2147483647\]"):
            SolveParams(seed=bad)
        with pytest.raises(InputError, match="seed"):
            solve_lists(None, seed=bad)  # type: ignore[arg-type]  # refused before the problem is read
        with pytest.raises(RequestError, match="limits.seed") as exc:
            normalise_limits({"seed": bad}, Limits(), 10.0)
        assert exc.value.error == "invalid_limits"  # type: ignore[attr-defined]
    with pytest.raises(InputError, match="expected an integer seed"):
        check_seed(True)


# ------------------------------------------------------------------ output paths
def test_bench_output_that_cannot_be_created(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    inst = tmp_path / "tiny.json"
    inst.write_text(json.dumps(TINY))
    assert main(["bench", str(inst), "--seed", "1", "--methods", "greedy", "-o", str(blocker / "bench")]) == 2
    _one_line_error(capsys.readouterr().err, "cannot create the output folder")


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc")
def test_bench_output_under_proc(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    inst = tmp_path / "tiny.json"
    inst.write_text(json.dumps(TINY))
    assert main(["bench", str(inst), "--seed", "1", "--methods", "greedy", "-o", "/proc/bench"]) == 2
    _one_line_error(capsys.readouterr().err, "/proc/bench: cannot create the output folder")


@pytest.mark.parametrize("argv", [
    ["solve", "{house}", "-s", "sample:coffee", "-o", ""],
    ["demo", "-o", ""],
    ["palette", "sample:coffee", "-o", ""],
    ["bench", "{house}", "--seed", "0", "-o", ""],
])
def test_empty_output_name_is_refused(argv: list[str], house: Path, fake_solve, capsys, monkeypatch, tmp_path) -> None:  # type: ignore[no-untyped-def]  # noqa: F811
    calls = fake_solve(_fake_result("proven_optimal"))
    monkeypatch.chdir(tmp_path)
    assert main([a.format(house=house) for a in argv]) == 2
    _one_line_error(capsys.readouterr().err, "--output: an empty name")
    assert calls == [] and sorted(p.name for p in tmp_path.iterdir()) == ["tiny.json"]


# ------------------------------------------------------------------ options named as typed
def test_lambda_nan_names_the_option(house: Path, capsys: pytest.CaptureFixture[str]) -> None:  # noqa: F811
    assert main(["lists", str(house), "--lambda", "nan"]) == 2
    err = capsys.readouterr().err
    _one_line_error(err, "--lambda: expected a finite number, got nan")
    assert "replace()" not in err


@pytest.mark.parametrize(("option", "value"), [("--num-procs", "0"), ("--workers", "0")])
def test_bench_counts_name_their_option(house: Path, tmp_path: Path, capsys, option: str, value: str) -> None:  # type: ignore[no-untyped-def]  # noqa: F811
    assert main(["bench", str(house), "--seed", "0", "-o", str(tmp_path / "b"), option, value]) == 2
    _one_line_error(capsys.readouterr().err, f"{option}: must be at least 1, got 0")


# ------------------------------------------------------------------ serve
def _serve(argv: list[str]) -> int:
    """``main(["serve", ...])`` in a thread with a deadline: a server that did start is a failure."""
    out: dict[str, int] = {}
    t = threading.Thread(target=lambda: out.setdefault("rc", main(["serve", "--port", "0", *argv])), daemon=True)
    t.start()
    t.join(60)
    assert "rc" in out, "cpscene serve started instead of refusing the job store"
    return out["rc"]


def test_serve_db_that_is_not_a_database(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("fastapi")
    db = tmp_path / "jobs.sqlite"
    db.write_text("this is not an SQLite file\n" * 100)
    assert _serve(["--db", str(db)]) == 2
    _one_line_error(capsys.readouterr().err, "cannot use this file as the job store: file is not a database")


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc")
def test_serve_db_on_an_unwritable_path(capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("fastapi")
    assert _serve(["--db", "/proc/cpscene-test-jobs.sqlite"]) == 2
    _one_line_error(capsys.readouterr().err, "cannot use this file as the job store")


def test_serve_without_the_service_extra(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import importlib.util

    real = importlib.util.find_spec

    def missing(name: str, *a: object, **kw: object) -> object:
        return None if name in ("fastapi", "uvicorn") else real(name, *a, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(importlib.util, "find_spec", missing)
    assert main(["serve"]) == 1
    _one_line_error(capsys.readouterr().err, 'pip install "cpscene[service]"')
