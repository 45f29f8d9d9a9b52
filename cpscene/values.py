"""Checking a parameter value against its field's default type (the TOML / JSON parameter
readers of ``SolveParams`` and ``LayoutParams``)."""

from __future__ import annotations

from typing import Any

from cpscene.errors import InputError


def typed(default: Any, value: Any, at: str) -> Any:
    """``value`` checked to be of ``default``'s kind (bool, int, float - an int is accepted and
    converted - or str); anything else is an :class:`~cpscene.errors.InputError` at ``at``."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise InputError(f"expected true or false, got {value!r}", at)
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(f"expected an integer, got {value!r}", at)
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InputError(f"expected a number, got {value!r}", at)
        return float(value)
    if not isinstance(value, str):
        raise InputError(f"expected a string, got {value!r}", at)
    return value


__all__ = ["typed"]
