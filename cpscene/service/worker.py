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
import traceback
from pathlib import Path

from cpscene.errors import CpsceneError
from cpscene.log import logger
from cpscene.service.runner import outcome, run_request
from cpscene.service.store import JobStore

EXIT_PARENT_GONE = 70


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


def run(job_id: str, db: Path, attempt: int, style_root: Path | None, parent: int | None) -> int:
    if parent is not None:
        _die_with_parent(parent)
    store = JobStore(db)
    request = store.request(job_id)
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
            if store.cancel_requested(job_id):
                stop.set()
                return
            stop.wait(0.2)

    done = threading.Event()
    poller = threading.Thread(target=poll_cancel, name="cancel-poll", daemon=True)
    poller.start()

    def on_incumbent(inc: dict) -> None:  # type: ignore[type-arg]
        store.add_incumbent(job_id, attempt, inc)

    try:
        result = run_request(request, on_incumbent, stop, style_root)
    except CpsceneError as exc:
        store.finish(job_id, attempt, "failed", error=f"{type(exc).__name__}: {exc}")
        return 0
    except Exception as exc:  # noqa: BLE001 - reported in the job, never lost
        traceback.print_exc()
        store.finish(job_id, attempt, "failed", error=f"internal error: {type(exc).__name__}: {exc}")
        return 0
    finally:
        done.set()
    if store.cancel_requested(job_id):
        store.finish(job_id, attempt, "cancelled", result=result)
    elif terminated.is_set():
        store.finish(job_id, attempt, "failed", result=result,
                     error="stopped by the server after exceeding time limit + grace")
    else:
        status, error = outcome(result)
        store.finish(job_id, attempt, status, result=result, error=error)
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
