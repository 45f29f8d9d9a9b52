"""cpscene: constraint-programming solver for style-compatible multi-room indoor scenes.

The public API is what this module re-exports; everything else is internal.
"""

from __future__ import annotations

__version__ = "0.1.0"

from cpscene.errors import CpsceneError as CpsceneError
from cpscene.errors import DataError as DataError
from cpscene.errors import InfeasibleError as InfeasibleError
from cpscene.errors import InputError as InputError
from cpscene.log import logger as logger

__all__ = [
    "CpsceneError",
    "DataError",
    "InfeasibleError",
    "InputError",
    "__version__",
    "logger",
]
