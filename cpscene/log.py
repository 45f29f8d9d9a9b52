"""The one named logger of cpscene, and the CLI's logging set-up.

The library only logs to ``cpscene`` (plus its children) and never configures logging; a program
that uses the library decides where the records go. :func:`configure_cli_logging` is the CLI's
choice, called once per ``cpscene.cli.main``.
"""

from __future__ import annotations

import logging
import sys

logger = logging.getLogger("cpscene")
logger.addHandler(logging.NullHandler())

#: verbosity (count of -v minus count of -q) -> level of the cpscene logger
_LEVELS = {-2: logging.CRITICAL, -1: logging.ERROR, 0: logging.WARNING, 1: logging.INFO, 2: logging.DEBUG}


class _StderrHandler(logging.StreamHandler):  # type: ignore[type-arg]
    """Writes to whatever ``sys.stderr`` is at the time of the record (pytest's capture, a
    redirected stream), not to the stream of the moment the handler was made."""

    def __init__(self) -> None:
        super().__init__(sys.stderr)

    @property  # type: ignore[override]
    def stream(self):  # type: ignore[no-untyped-def]
        return sys.stderr

    @stream.setter
    def stream(self, value) -> None:  # type: ignore[no-untyped-def]
        pass


_cli_handler: logging.Handler | None = None
_root_level: int | None = None


def configure_cli_logging(verbosity: int) -> logging.Handler:
    """Send the ``cpscene`` logger's records to stderr at the level of ``verbosity``.

    0: warnings, 1 (-v): info, 2 (-vv): debug of cpscene, 3 (-vvv): debug of every library
    (the handler then also sits on the root logger, so matplotlib's or ortools' records show);
    -1 (-q): errors only, -2 (-qq): nothing but critical. Below -vvv third-party loggers are
    left alone: their warnings still reach stderr through Python's last-resort handler.
    Calling it again replaces the previous set-up (the CLI runs many times in one test process).
    """
    global _cli_handler, _root_level
    root = logging.getLogger()
    if _cli_handler is not None:
        logger.removeHandler(_cli_handler)
        root.removeHandler(_cli_handler)
    if _root_level is not None:
        root.setLevel(_root_level)
        _root_level = None
    handler = _StderrHandler()
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    level = _LEVELS[max(-2, min(2, verbosity))]
    logger.setLevel(level)
    if verbosity >= 3:  # on the root logger only: cpscene's records propagate to it
        _root_level = root.level
        root.addHandler(handler)
        root.setLevel(logging.DEBUG)
    else:
        logger.addHandler(handler)
    _cli_handler = handler
    return handler


__all__ = ["configure_cli_logging", "logger"]
