"""One solve in its own process: ``python -m cpscene.service.worker JOB_ID DB ATTEMPT``.

The worker reads the request from the job store, streams every verified incumbent into it,
polls the job's cancel flag (and honours SIGTERM) to stop the search keeping the incumbent,
and writes the final status and result. All its writes are fenced by ATTEMPT. It dies with
its parent server (``PR_SET_PDEATHSIG`` on Linux, and a parent watch everywhere), so a
killed server leaves no solve running; the restarted server re-queues the job.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
import traceback
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from cpscene.errors import CpsceneError
from cpscene.log import logger
from cpscene.service.runner import outcome, public_error, run_request
from cpscene.service.store import STORAGE_ERRORS, JobStore, storage_reason

EXIT_PARENT_GONE = 70
#: the job store could not be read or written (the dispatcher retries the job).
EXIT_STORE = 71
#: an internal error: the job is failed with an id, the traceback (with the id) is on stderr,
#: which the dispatcher copies into the server log.
EXIT_INTERNAL = 72
T = TypeVar("T")


def _die_with_parent(parent: int) -> None:
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL("libc.so.6", use_errno=True)
            libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
        except OSError:  # pragma: no cover
            pass
    if os.getppid() != parent:
        os._exit(EXIT_PARENT_GONE)

    def watch() -> None:
        while True:
            if os.getppid() != parent:
                os._exit(EXIT_PARENT_GONE)
            threading.Event().wait(0.5)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def retrying(fn: Callable[..., T], *args: Any, patience_s: float | None = None) -> T:
    """``fn(*args)``, retried with backoff (0.1 s doubling to 2 s) while the job store fails
    (a lock, a read-only or vanished file); gives up after ``patience_s`` (None: never; the
    dispatcher kills a worker that overstays)."""
    delay = 0.1
    t0 = time.monotonic()
    while True:
        try:
            return fn(*args)
        except STORAGE_ERRORS as exc:
            if patience_s is not None and time.monotonic() - t0 > patience_s:
                raise
            logger.warning("job store write failed (%s); retrying in %.1f s", storage_reason(exc), delay)
            time.sleep(delay)
            delay = min(2.0, delay * 2)


def run(job_id: str, db: Path, attempt: int, style_root: Path | None, parent: int | None) -> int:
    if parent is not None:
        _die_with_parent(parent)
    try:
        store = retrying(lambda: JobStore(db, create=False), patience_s=30.0)
        request = retrying(store.request, job_id, patience_s=30.0)
    except STORAGE_ERRORS as exc:
        sys.stderr.write(f"cannot read the job from the store: {storage_reason(exc)}\n")
        return EXIT_STORE
    if request is None:
        return 0  # deleted meanwhile
    stop = threading.Event()
    terminated = threading.Event()

    def on_term(signum: int, frame: object) -> None:
        terminated.set()
        stop.set()

    signal.signal(signal.SIGTERM, on_term)

    def poll_cancel() -> None:
        while not stop.is_set():
            try:
                if store.cancel_requested(job_id):
                    stop.set()
                    return
            except STORAGE_ERRORS:
                pass  # the store is down for now; the solve goes on
            stop.wait(0.2)

    poller = threading.Thread(target=poll_cancel, name="cancel-poll", daemon=True)
    poller.start()

    def on_incumbent(inc: dict) -> None:  # type: ignore[type-arg]
        try:
            retrying(store.add_incumbent, job_id, attempt, inc, patience_s=10.0)
        except STORAGE_ERRORS as exc:
            logger.error("an incumbent of job %s is lost: %s", job_id, storage_reason(exc))

    def finish(status: str, result: dict | None = None, error: str | None = None) -> None:  # type: ignore[type-arg]
        retrying(store.finish, job_id, attempt, status, result, error)

    try:
        result = run_request(request, on_incumbent, stop, style_root)
    except CpsceneError as exc:
        finish("failed", error=public_error(exc))
        return 0
    except Exception as exc:  # noqa: BLE001 - reported in the job, never lost
        eid = uuid.uuid4().hex[:12]
        sys.stderr.write(f"internal error {eid} in job {job_id}:\n")
        traceback.print_exc()
        finish("failed", error=f"internal error ({type(exc).__name__}; server log id {eid})")
        return EXIT_INTERNAL
    cancelled = retrying(store.cancel_requested, job_id)
    if cancelled:
        finish("cancelled", result)
    elif terminated.is_set():
        finish("failed", result, "stopped by the server after exceeding time limit + grace")
    else:
        status, error = outcome(result)
        finish(status, result, error)
    stop.set()
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m cpscene.service.worker")
    p.add_argument("job_id")
    p.add_argument("db", type=Path)
    p.add_argument("attempt", type=int)
    p.add_argument("--style-root", type=Path, default=None)
    p.add_argument("--parent", type=int, default=None, help="exit when this process is gone")
    args = p.parse_args(argv)
    logger.debug("worker for job %s attempt %d", args.job_id, args.attempt)
    return run(args.job_id, args.db, args.attempt, args.style_root, args.parent)


if __name__ == "__main__":
    sys.exit(main())
