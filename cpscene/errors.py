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
