"""The CLI's usual controls: -v/-q anywhere, the cpscene logger only, --log, stdin, the progress
line, the solve options --rel-gap/--det-time-limit, demo EXAMPLE/--list/--deterministic, and
library hygiene (file modes, no matplotlib backend switch)."""

from __future__ import annotations

import io
import json
import logging
import os
import stat
from pathlib import Path

import pytest
from test_cli_solve import TINY, _fake_result, fake_solve, house  # noqa: F401 - fixtures

from cpscene.cli import build_parser, main, verbosity
from cpscene.log import configure_cli_logging


@pytest.fixture(autouse=True)
def _reset_logging():  # type: ignore[no-untyped-def]
    yield
    configure_cli_logging(0)


# ------------------------------------------------------------------ -v / -q
@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["solve", "h.json"], 0),
        (["-v", "solve", "h.json"], 1),
        (["solve", "h.json", "-v"], 1),
        (["-v", "solve", "h.json", "-vv"], 3),
        (["solve", "-q", "h.json"], -1),
        (["-q", "solve", "h.json", "-q"], -2),
        (["topics", "evaluate", "-v"], 1),
        (["-v", "topics", "-v", "evaluate", "-v"], 3),
        (["data", "stats", "--quiet"], -1),
    ],
)
def test_verbosity_counts_flags_before_and_after_the_subcommand(argv: list[str], expected: int) -> None:
    assert verbosity(build_parser().parse_args(argv)) == expected


@pytest.mark.parametrize("argv", [["-vv", "palette", "sample:coffee", "-k", "3"],
                                  ["palette", "sample:coffee", "-k", "4", "-vv"]])
def test_v_after_the_subcommand_logs_too(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "DEBUG cpscene: cache " in err  # the palette came from (or went into) the disk cache


def test_quiet_by_default_and_root_logger_untouched(capsys: pytest.CaptureFixture[str]) -> None:
    root = logging.getLogger()
    before = (list(root.handlers), root.level)
    assert main(["palette", "sample:coffee", "-v"]) == 0
    assert (list(root.handlers), root.level) == before
    assert main(["palette", "sample:coffee"]) == 0
    assert "cache" not in capsys.readouterr().err


def test_third_party_debug_only_at_vvv(capsys: pytest.CaptureFixture[str]) -> None:
    other = logging.getLogger("matplotlib.font_manager")
    own = logging.getLogger("cpscene.test")
    configure_cli_logging(2)
    other.debug("third-party detail")
    own.debug("own detail")
    err = capsys.readouterr().err
    assert "own detail" in err and "third-party detail" not in err
    configure_cli_logging(3)
    other.debug("third-party detail")
    own.debug("own detail")
    err = capsys.readouterr().err
    assert "third-party detail" in err and err.count("own detail") == 1  # once, not twice
    configure_cli_logging(-1)
    own.warning("a warning")
    own.error("an error")
    err = capsys.readouterr().err
    assert "an error" in err and "a warning" not in err


# ------------------------------------------------------------------ --log
def test_log_streams_the_cpsat_search_log_to_stderr(house: Path, tmp_path: Path,  # noqa: F811
                                                     capfd: pytest.CaptureFixture[str]) -> None:
    """A real (tiny) solve: the search log goes to stderr, the JSON on stdout stays parseable."""
    rc = main(["solve", str(house), "-s", "sample:coffee", "-t", "30", "-w", "1", "--log", "--json",
               "-o", str(tmp_path / "out")])
    out, err = capfd.readouterr()
    assert rc == 0, err[-2000:]
    assert "Starting CP-SAT solver" in err
    assert err.count("Starting CP-SAT solver") >= 2  # the list stage and the instance stage
    assert "Starting CP-SAT solver" not in out  # (an explanation in the JSON may name CP-SAT)
    assert json.loads(out)["status"] in ("proven_optimal", "optimal_within_gap", "feasible")


# ------------------------------------------------------------------ solve options
def test_rel_gap_and_det_time_limit_reach_the_solver(house: Path, tmp_path: Path, fake_solve) -> None:  # type: ignore[no-untyped-def]  # noqa: F811
    calls = fake_solve(_fake_result("proven_optimal"))
    assert main(["solve", str(house), "-s", "sample:coffee", "--rel-gap", "0.01", "--det-time-limit", "7.5",
                 "--deterministic", "--log", "-o", str(tmp_path / "o")]) == 0
    params = calls[0]["params"]
    assert params.rel_gap == 0.01 and params.det_time_limit == 7.5  # type: ignore[attr-defined]
    assert params.deterministic and params.log  # type: ignore[attr-defined]


def test_solve_defaults_equal_solve_params() -> None:
    from cpscene.commands.solve import SolveDefaults
    from cpscene.solve import SolveParams

    assert SolveDefaults.rel_gap == SolveParams().rel_gap


@pytest.mark.parametrize(
    ("option", "value", "needle"),
    [("--rel-gap", "-1", "--rel-gap"), ("--rel-gap", "nan", "--rel-gap"), ("--det-time-limit", "0", "--det-time-limit")],
)
def test_bad_gap_or_det_limit_is_bad_input(house: Path, tmp_path: Path, fake_solve, capsys,  # type: ignore[no-untyped-def]  # noqa: F811
                                           option: str, value: str, needle: str) -> None:
    calls = fake_solve(_fake_result("proven_optimal"))
    assert main(["solve", str(house), "-s", "sample:coffee", option, value, "-o", str(tmp_path / "o")]) == 2
    assert needle in capsys.readouterr().err and calls == []


# ------------------------------------------------------------------ stdin
def test_dash_reads_the_house_from_stdin(tmp_path: Path, fake_solve, monkeypatch, capsys) -> None:  # type: ignore[no-untyped-def]  # noqa: F811
    calls = fake_solve(_fake_result("proven_optimal"))
    monkeypatch.setattr("sys.stdin", io.TextIOWrapper(io.BytesIO(json.dumps(TINY).encode())))
    monkeypatch.chdir(tmp_path)
    assert main(["solve", "-", "-s", "sample:coffee"]) == 0
    assert calls[0]["house"].name == "tiny"  # type: ignore[attr-defined]
    assert (tmp_path / "stdin-scene" / "scene.json").is_file()


def test_bad_json_on_stdin_names_stdin(monkeypatch, capsys) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setattr("sys.stdin", io.TextIOWrapper(io.BytesIO(b"{ nope")))
    assert main(["lists", "-"]) == 2
    err = capsys.readouterr().err
    assert "<stdin>: malformed JSON" in err and "Traceback" not in err


# ------------------------------------------------------------------ progress line
class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize(("term", "enabled"), [("xterm-256color", True), ("dumb", False), ("", True)])
def test_progress_only_on_a_live_terminal(term: str, enabled: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    from cpscene.commands.solve import Progress

    monkeypatch.setenv("TERM", term)
    assert Progress(stream=_Tty()).enabled is enabled
    assert Progress(stream=io.StringIO()).enabled is False


def test_dumb_terminal_gets_no_escape_codes(house: Path, tmp_path: Path, fake_solve, monkeypatch) -> None:  # type: ignore[no-untyped-def]  # noqa: F811
    fake_solve(_fake_result("proven_optimal"))
    tty = _Tty()
    monkeypatch.setenv("TERM", "dumb")
    monkeypatch.setattr("sys.stderr", tty)
    assert main(["solve", str(house), "-s", "sample:coffee", "-o", str(tmp_path / "o")]) == 0
    assert "\x1b" not in tty.getvalue() and "\r" not in tty.getvalue()
    monkeypatch.setenv("TERM", "xterm")
    assert main(["solve", str(house), "-s", "sample:coffee", "-o", str(tmp_path / "p"), "-q"]) == 0
    assert "\x1b" not in tty.getvalue()  # -q: no progress line either


# ------------------------------------------------------------------ demo
def test_demo_deterministic_and_a_named_example(tmp_path: Path, fake_solve) -> None:  # type: ignore[no-untyped-def]  # noqa: F811
    calls = fake_solve(_fake_result("proven_optimal"))
    assert main(["demo", "loft", "--deterministic", "-o", str(tmp_path / "d")]) == 0
    assert calls[0]["house"].name == "loft"  # type: ignore[attr-defined]
    assert calls[0]["params"].deterministic is True  # type: ignore[attr-defined]


def test_demo_unknown_example_is_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "castle"]) == 2
    err = capsys.readouterr().err
    assert "no bundled example 'castle'" in err and "two-bedroom" in err


# ------------------------------------------------------------------ library hygiene
@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_user_files_get_the_umask_mode(tmp_path: Path, umask: int, mode: int) -> None:
    from cpscene.io import atomic_write_text

    old = os.umask(umask)
    try:
        atomic_write_text(tmp_path / "f.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "f.txt").stat().st_mode) == mode


def test_palette_file_mode_and_no_backend_switch(tmp_path: Path) -> None:
    import matplotlib

    before = matplotlib.get_backend()
    matplotlib.use("svg")  # a host program's choice that cpscene must leave alone
    old = os.umask(0o022)
    try:
        assert main(["palette", "sample:coffee", "-o", str(tmp_path / "p.png")]) == 0
        assert main(["topics", "--plot", str(tmp_path / "t.svg"), "--top", "2"]) == 0
        assert matplotlib.get_backend() == "svg"
    finally:
        os.umask(old)
        matplotlib.use(before)
    for name in ("p.png", "t.svg"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o644
