"""The ``cpscene`` command line: argument parsing and printing only.

Each sub-command lives in ``cpscene/commands/<name>.py`` and exposes
``register(subparsers)``, which adds its parser and sets ``func(args) -> int``.
Heavy imports happen inside the command functions so that ``cpscene --version`` is fast.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import logging
import sys
from collections.abc import Sequence

from cpscene import __version__
from cpscene.errors import CpsceneError

#: Sub-command modules under cpscene.commands, in help order.
COMMAND_MODULES: tuple[str, ...] = (
    "demo",
    "solve",
    "lists",
    "verify",
    "topics",
    "palette",
    "data",
    "bench",
    "serve",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cpscene",
        description="Exact, certified style-compatible multi-room indoor scene synthesis.",
    )
    parser.add_argument("--version", action="version", version=f"cpscene {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv: debug)")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        if importlib.util.find_spec(f"cpscene.commands.{name}") is None:
            continue  # not built yet; tests/test_cli.py checks that every one exists
        module = importlib.import_module(f"cpscene.commands.{name}")
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(int(args.verbose), 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    try:
        return int(func(args) or 0)
    except CpsceneError as exc:
        print(f"cpscene: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("cpscene: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (e.g. `cpscene ... | head`): exit quietly
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
