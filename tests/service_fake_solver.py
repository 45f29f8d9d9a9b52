"""A stand-in solver for the service tests of crash / hang isolation (CPSCENE_SOLVE_FUNC).

Behaviour by the problem's name: ``crash`` aborts the process after one incumbent;
``hang`` emits one incumbent and then ignores stop requests, time limits and SIGTERM;
``refuse-style`` raises an InputError naming the style argument (an uploaded image's
temporary path); ``internal`` raises a TypeError showing an object address; anything else emits an improving incumbent every 0.2 s until the time limit or the stop event.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from typing import Any


def solve(subject: Any, style: Any = None, formulation: Any = None, params: Any = None, *,
          on_incumbent: Any = None, stop_event: threading.Event | None = None) -> dict[str, Any]:
    name = getattr(subject, "name", "")
    t0 = time.monotonic()
    stop = stop_event or threading.Event()

    def emit(k: int) -> None:
        if on_incumbent is not None:
            on_incumbent({"g_exact": 1.0 / k, "certified_lower_bound": 0.0, "gap_abs": 1.0 / k,
                          "gap_rel": 1.0, "elapsed_s": time.monotonic() - t0, "scene": {"rooms": []}})

    if name == "refuse-style":
        from cpscene.errors import InputError

        raise InputError("cannot decode image", str(style))
    if name == "internal":
        raise TypeError(f"bad operand {object()!r}")
    emit(1)
    if name == "crash":
        os.abort()
    if name == "hang":
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        while True:
            time.sleep(1)
    k = 1
    while not stop.wait(0.2) and time.monotonic() - t0 < params.time_limit_s:
        k += 1
        emit(k)
    return {"status": "feasible", "g_exact": 1.0 / k, "certified_lower_bound": 0.0,
            "gap_abs": 1.0 / k, "gap_rel": 1.0, "time_s": time.monotonic() - t0,
            "scene": {"rooms": []}, "stopped": stop.is_set()}


class SolveParams:
    def __init__(self, time_limit_s: float = 20.0, **other: Any) -> None:
        self.time_limit_s = time_limit_s
        self.other = other
