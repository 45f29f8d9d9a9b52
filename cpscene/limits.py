"""Value ranges that the CLI, the library and the service check the same way.

CP-SAT's ``random_seed`` is a 32-bit signed integer (OR-Tools raises a ``TypeError`` naming an
object address beyond it), and numpy's generators refuse negative seeds; a seed is therefore an
integer in ``[0, SEED_MAX]`` everywhere cpscene takes one.
"""

from __future__ import annotations

from typing import Any

from cpscene.errors import InputError

SEED_MAX = 2**31 - 1


def check_seed(seed: Any, path: str = "seed") -> int:
    """``seed`` as an int, or an :class:`InputError` at ``path`` when it is not an integer in
    ``[0, SEED_MAX]``."""
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise InputError(f"expected an integer seed, got {seed!r}", path)
    if not 0 <= seed <= SEED_MAX:
        raise InputError(f"the seed must be an integer in [0, {SEED_MAX}] (CP-SAT's 32-bit random_seed), "
                         f"got {seed}", path)
    return int(seed)


__all__ = ["SEED_MAX", "check_seed"]
