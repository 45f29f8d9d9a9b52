"""The CLI shell: version, help, error mapping, and that every planned sub-command exists."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import pytest

from cpscene import __version__
from cpscene.cli import COMMAND_MODULES, build_parser, main


def test_version_flag(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert __version__ in capsys.readouterr().out


@pytest.mark.parametrize("name", COMMAND_MODULES)
def test_every_command_module_exists(name: str) -> None:
    assert importlib.util.find_spec(f"cpscene.commands.{name}") is not None, name


def test_every_command_is_registered() -> None:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(COMMAND_MODULES) <= set(sub.choices)  # type: ignore[arg-type]


def test_console_script_runs() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "cpscene.cli", "--version"], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == f"cpscene {__version__}"


def test_no_command_prints_help(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 2
    assert "usage" in capsys.readouterr().out
