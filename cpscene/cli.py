"""The ``cpscene`` command line: argument parsing and printing only.

Each sub-command lives in ``cpscene/commands/<name>.py`` and exposes
``register(subparsers)``, which adds its parser and sets ``func(args) -> int``.
Heavy imports happen inside the command functions so that ``cpscene --version`` is fast.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
import time
from collections.abc import Sequence
from typing import Any

from cpscene import __version__
from cpscene.errors import CpsceneError, InputError

#: Sub-command modules under cpscene.commands, in help order.
COMMAND_MODULES: tuple[str, ...] = (
    "demo",
    "solve",
    "lists",
    "verify",
    "evaluate",
    "topics",
    "palette",
    "data",
    "catalog",
    "bench",
    "serve",
)


def _add_verbosity(parser: argparse.ArgumentParser, depth: int) -> None:
    """-v/-q on ``parser``; each parser level counts into its own attribute (a sub-parser's
    defaults would otherwise overwrite the main parser's count), :func:`verbosity` sums them."""
    suffix = "" if depth == 0 else f"_{depth}"
    parser.add_argument("-v", "--verbose", action="count", default=0, dest=f"verbose{suffix}",
                        help="more log output on stderr: -v info, -vv debug, -vvv also other libraries' debug")
    parser.add_argument("-q", "--quiet", action="count", default=0, dest=f"quiet{suffix}",
                        help="less output on stderr: -q errors only (no progress line), -qq nothing but critical")


def _subparsers(parser: argparse.ArgumentParser) -> list[argparse.ArgumentParser]:
    return [p for a in parser._actions if isinstance(a, argparse._SubParsersAction)
            for p in dict.fromkeys(a.choices.values())]


def _add_verbosity_below(parser: argparse.ArgumentParser, depth: int) -> None:
    for sub in _subparsers(parser):
        _add_verbosity(sub, depth)
        _add_verbosity_below(sub, depth + 1)


def verbosity(args: argparse.Namespace) -> int:
    """Count of -v minus count of -q, wherever on the command line they were given."""
    values: dict[str, Any] = vars(args)
    v = sum(int(x) for k, x in values.items() if k == "verbose" or k.startswith("verbose_"))
    q = sum(int(x) for k, x in values.items() if k == "quiet" or k.startswith("quiet_"))
    return v - q


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cpscene",
        description="Exact, certified style-compatible multi-room indoor scene synthesis.",
        epilog="The docs/*.md pages named in the help texts are in the source distribution and the "
        "repository (a site: `mkdocs build`). `python -m cpscene` is the same command.",
    )
    parser.add_argument("--version", action="version", version=f"cpscene {__version__}")
    _add_verbosity(parser, 0)
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        if importlib.util.find_spec(f"cpscene.commands.{name}") is None:
            continue  # not built yet; tests/test_cli.py checks that every one exists
        module = importlib.import_module(f"cpscene.commands.{name}")
        module.register(subparsers)
    _add_verbosity_below(parser, 1)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    started = time.perf_counter()  # a command's wall-clock limit (solve -t) counts from here
    parser = build_parser()
    args = parser.parse_args(argv)
    from cpscene.log import configure_cli_logging

    args.verbosity = verbosity(args)
    configure_cli_logging(args.verbosity)
    args.started = started
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    try:
        if getattr(args, "output", None) == "":
            raise InputError("an empty name; give a file or folder name", "--output")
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
