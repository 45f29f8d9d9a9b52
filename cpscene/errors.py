"""Exception types that cross module borders.

Every user-facing failure is a :class:`CpsceneError` with a message that says what is
wrong and where (a file, a JSON path, a room id). The CLI maps the classes to exit codes.
"""

from __future__ import annotations


class CpsceneError(Exception):
    """Base class of every error cpscene raises on purpose."""

    exit_code = 1


class InputError(CpsceneError):
    """Bad input: a malformed file, a schema violation, an unknown name, a bad value.

    ``path`` is the JSON path (``$.rooms[2].polygon``) or file the fault is in, when known.
    """

    exit_code = 2

    def __init__(self, message: str, path: str | None = None) -> None:
        self.path = path
        #: the message without the path
        self.message = message
        super().__init__(f"{path}: {message}" if path else message)


class DataError(CpsceneError):
    """The packaged data or its source wheel is missing, corrupt or inconsistent."""

    exit_code = 5


class InfeasibleError(CpsceneError):
    """No answer exists; ``reasons`` says which room and why."""

    exit_code = 3

    def __init__(self, message: str, reasons: list[str] | None = None) -> None:
        self.reasons = list(reasons or [])
        text = message if not self.reasons else message + "\n" + "\n".join(f"  - {r}" for r in self.reasons)
        super().__init__(text)


class MissingExtraError(CpsceneError):
    """A command needs an optional dependency group (``pip install "cpscene[NAME]"``) that is not
    installed."""

    exit_code = 1


def require_extra(module: str, extra: str, purpose: str) -> None:
    """Raise :class:`MissingExtraError` unless ``module`` can be imported; ``extra`` is the
    ``[project.optional-dependencies]`` group that provides it, ``purpose`` what needs it."""
    import importlib.util

    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        raise MissingExtraError(
            f"{purpose} needs the optional package {module!r}, which is not installed; "
            f'install it with: pip install "cpscene[{extra}]"'
        )
