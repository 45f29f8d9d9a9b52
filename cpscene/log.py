"""The one named logger of cpscene."""

from __future__ import annotations

import logging

logger = logging.getLogger("cpscene")
logger.addHandler(logging.NullHandler())

__all__ = ["logger"]
