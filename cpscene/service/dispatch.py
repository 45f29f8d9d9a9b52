"""Dispatchers: run queued jobs in local worker processes or on a Dask cluster.

A dispatcher is a thread in the server process. Each tick it reaps finished solves, enforces
cancel requests and deadlines, and starts queued jobs (FIFO) while fewer than
``config.workers`` run. All state lives in the :class:`~cpscene.service.store.JobStore`, so
a dispatcher can die with the server at any moment; :meth:`JobStore.recover` at start-up
re-queues what was running.

Escalation for a running job (local): cancel flag (the worker polls it and stops the search
keeping its incumbent) -> SIGTERM after ``cancel_grace_s`` -> SIGKILL after ``term_grace_s``.
A solve still running at ``time_limit_s + kill_grace_s`` gets SIGTERM then SIGKILL and ends
``failed`` with its best incumbent kept. A worker that dies without writing its result
(a crash, a signal) ends ``failed`` with its exit status and the tail of its stderr.
"""

from __future__ import annotations

import abc
import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from dataclasses import dataclass, field
from typing import IO, Any

from cpscene.errors import CpsceneError
from cpscene.log import logger
from cpscene.service.config import ServiceConfig
from cpscene.service.runner import outcome, public_error, run_request
from cpscene.service.store import STORAGE_ERRORS, JobStore, storage_reason
from cpscene.service.worker import EXIT_INTERNAL, EXIT_STORE

STDERR_TAIL = 2000


@dataclass
class _Running:
    job_id: str
    attempt: int
    started: float
    deadline: float
    proc: subprocess.Popen[bytes] | None = None
    stderr: IO[bytes] | None = None
    future: Any = None
    cancel_seen: float | None = None
    term_sent: float | None = None
    reason: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)


def _host() -> str:
    return socket.gethostname()


class Dispatcher(abc.ABC):
    """Base: the loop, leases, recovery, retention and the bookkeeping shared by both engines.

    A tick never dies of one job: every storage fault is caught per step, logged, and the
    loop backs off (up to 5 s) until a tick succeeds again; :meth:`problems` tells
    ``/v1/health`` when the last successful tick is too old.
    """

    engine = "base"

    def __init__(self, store: JobStore, config: ServiceConfig) -> None:
        self.store = store
        self.config = config
        self.running: dict[str, _Running] = {}
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._draining = threading.Event()
        self._thread: threading.Thread | None = None
        #: this server instance, the owner of the leases it takes: host:pid:random
        self.owner = f"{_host()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"
        self.last_tick = 0.0
        self.last_ok_tick = 0.0
        self.last_error: str | None = None
        self._store_down_since: float | None = None
        self._next_beat = 0.0
        self._next_purge = 0.0

    # ------------------------------------------------------------------ leases
    def owner_alive(self, owner: str) -> bool | None:
        """False when ``owner`` is certainly gone (a dead process on this host, or an earlier
        dispatcher of this process); None when unknown (its lease decides)."""
        host, _, rest = owner.partition(":")
        pid_text = rest.partition(":")[0]
        if host != _host() or not pid_text.isdigit():
            return None
        pid = int(pid_text)
        if pid == os.getpid():
            return owner == self.owner
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return None
        return None

    def _recover(self) -> None:
        for job_id, status in self.store.recover(self.config.max_attempts, self.owner_alive,
                                                 frozenset(self.running)):
            logger.warning("job %s: its server is gone (lease expired or process dead): now %s",
                           job_id, status)

    def start(self) -> None:
        try:
            self._recover()
        except STORAGE_ERRORS as exc:
            logger.error("cannot recover jobs at start-up: %s", exc)
        self._thread = threading.Thread(target=self._loop, name="cpscene-dispatch", daemon=True)
        self._thread.start()

    def wake(self) -> None:
        self._wake.set()

    def drain(self) -> None:
        """Start no more jobs (SIGTERM); running ones go on."""
        self._draining.set()
        self._wake.set()

    def stop(self, grace: float = 0.0) -> None:
        """Drain; let running solves finish for ``grace`` seconds, then cancel them (their
        incumbents are kept) and wait for the cancel escalation; then end the loop."""
        self.drain()
        alive = self._thread is not None and self._thread.is_alive()
        end = time.monotonic() + grace
        while alive and self.running and time.monotonic() < end:
            time.sleep(0.05)
        if alive and self.running and grace > 0:
            reason = (f"cancelled by the server shutdown after --grace {grace:g} s; "
                      "the best incumbent is kept")
            for run in list(self.running.values()):
                try:
                    self.store.cancel(run.job_id, reason=reason)
                except STORAGE_ERRORS as exc:
                    logger.error("cannot cancel job %s at shutdown: %s", run.job_id, exc)
            end = time.monotonic() + self.config.cancel_grace_s + self.config.term_grace_s + 2
            while self.running and time.monotonic() < end:
                time.sleep(0.05)
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=10)
        self.shutdown()

    def alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def problems(self) -> list[str]:
        """Why the dispatcher is unhealthy (empty: healthy)."""
        if not self.alive():
            return ["the dispatcher thread is not running"]
        stale = max(5.0, 20 * self.config.poll_s)
        age = time.time() - self.last_ok_tick
        if self.last_ok_tick and age > stale:
            return [f"the dispatcher's last successful tick was {age:.0f} s ago"
                    + (f" ({self.last_error})" if self.last_error else "")]
        return []

    def _loop(self) -> None:
        failures = 0
        while not self._stop.is_set():
            try:
                self.tick()
                failures = 0
                self.last_ok_tick = time.time()
                self.last_error = None
                self._store_down_since = None
            except Exception as exc:  # noqa: BLE001 - the loop must survive anything
                failures += 1
                self.last_error = (storage_reason(exc) if isinstance(exc, STORAGE_ERRORS)
                                   else f"{type(exc).__name__}")
                if self._store_down_since is None:
                    self._store_down_since = time.monotonic()
                if failures == 1 or failures % 50 == 0:
                    logger.exception("dispatcher tick failed (%d in a row)", failures)
            self.last_tick = time.time()
            wait = self.config.poll_s if not failures else min(5.0, self.config.poll_s * 2 ** failures)
            self._wake.wait(wait)
            self._wake.clear()

    def tick(self) -> None:
        """One round; raises the first storage fault after trying every step."""
        now = time.monotonic()
        fault: BaseException | None = None
        if self._store_down_since is not None:
            # the store failed since the last good tick: a solve that could not write its
            # result meanwhile must not be killed for it (its deadline moves on)
            for run in self.running.values():
                run.deadline += min(now - self._store_down_since, 5.0)
            self._store_down_since = now
        if now >= self._next_beat:
            try:
                self.store.heartbeat(self.owner, self.config.lease_s, list(self.running))
                self._recover()
                self._next_beat = now + max(0.2, self.config.lease_s / 3)
            except STORAGE_ERRORS as exc:
                fault = exc
        if now >= self._next_purge:
            try:
                n = self.store.purge(self.config.retention_s, self.config.idempotency_ttl_s)
                if n:
                    logger.info("retention: deleted %d finished job(s)", n)
                self._next_purge = now + min(60.0, max(0.5, self.config.retention_s / 4))
            except STORAGE_ERRORS as exc:
                fault = fault or exc
        for run in list(self.running.values()):
            try:
                if self.reap(run):
                    self.release(run)
                    del self.running[run.job_id]
                    continue
                self.enforce(run)
            except STORAGE_ERRORS as exc:
                fault = fault or exc
        free = self.config.workers - len(self.running)
        if free > 0 and fault is None and not self._draining.is_set():
            for job in self.store.queued(free):
                attempt = self.store.start(job["id"], self.engine, self.owner, self.config.lease_s)
                if attempt is None:
                    continue
                now = time.monotonic()
                run = _Running(job["id"], attempt, now, now + self.wall_budget(job))
                try:
                    self.launch(run)
                except Exception:  # noqa: BLE001
                    eid = uuid.uuid4().hex[:12]
                    logger.exception("cannot start job %s (error id %s)", job["id"], eid)
                    self.store.finish(job["id"], attempt, "failed",
                                      error=f"cannot start the solve (server log id {eid})")
                    continue
                self.running[run.job_id] = run
        if fault is not None:
            raise fault

    def lost(self, run: _Running, job: dict[str, Any] | None) -> bool:
        """True when the job is no longer this attempt's (deleted, or taken over by another
        server after this one's lease expired)."""
        return job is None or int(job["attempts"]) != run.attempt or (
            job["status"] == "running" and job.get("owner") not in (None, self.owner))

    def release(self, run: _Running) -> None:  # noqa: B027 - optional hook
        """Free what a finished run holds (engine hook)."""

    def wall_budget(self, job: dict[str, Any]) -> float:
        """Seconds before a solve is killed: time_limit_s + kill grace. A deterministic solve is
        bounded by CP-SAT's deterministic time, not by wall time, so it gets the largest
        allowed time limit instead (``max_time_limit_s``) + kill grace."""
        limits = json.loads(job["request_json"]).get("limits") or {}
        tl = float(job["time_limit_s"])
        if limits.get("deterministic"):
            tl = max(tl, self.config.limits.max_time_limit_s)
        return tl + self.config.kill_grace_s

    # engine hooks
    @abc.abstractmethod
    def launch(self, run: _Running) -> None:
        """Engine hook (local processes or Dask)."""

    @abc.abstractmethod
    def reap(self, run: _Running) -> bool:
        """Engine hook (local processes or Dask)."""

    @abc.abstractmethod
    def enforce(self, run: _Running) -> None:
        """Engine hook (local processes or Dask)."""

    def shutdown(self) -> None:  # noqa: B027 - optional hook, nothing to release by default
        return None


class LocalDispatcher(Dispatcher):
    """Each solve in its own ``python -m cpscene.service.worker`` process."""

    engine = "local"

    def launch(self, run: _Running) -> None:
        cmd = [sys.executable, "-m", "cpscene.service.worker", run.job_id,
               str(self.store.path), str(run.attempt), "--parent", str(os.getpid())]
        if self.config.style_root is not None:
            cmd += ["--style-root", str(self.config.style_root)]
        run.stderr = tempfile.TemporaryFile(prefix="cpscene-worker-")  # noqa: SIM115 - closed in reap
        run.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                    stderr=run.stderr)
        self.store.set_worker(run.job_id, run.attempt, f"pid:{run.proc.pid}")
        logger.info("job %s attempt %d: worker pid %d", run.job_id, run.attempt, run.proc.pid)

    def _stderr_tail(self, run: _Running) -> str:
        """The end of the worker's stderr (read again on a retried reap; closed in release)."""
        if run.stderr is None or run.stderr.closed:
            return ""
        run.stderr.seek(0, os.SEEK_END)
        size = run.stderr.tell()
        run.stderr.seek(max(0, size - STDERR_TAIL))
        return run.stderr.read().decode("utf-8", "replace").strip()

    def release(self, run: _Running) -> None:
        if run.stderr is not None and not run.stderr.closed:
            run.stderr.close()

    def reap(self, run: _Running) -> bool:
        """Idempotent: a storage fault midway leaves ``run`` to be reaped again next tick."""
        assert run.proc is not None
        code = run.proc.poll()
        if code is None:
            return False
        if code == EXIT_INTERNAL and not run.extra.get("logged"):
            logger.error("job %s attempt %d: %s", run.job_id, run.attempt, self._stderr_tail(run))
            run.extra["logged"] = True
        job = self.store.get(run.job_id)
        if self.lost(run, job) or job is None or job["status"] != "running":
            return True  # the worker wrote its result (or the job is gone or taken over)
        how = f"signal {-code}" if code < 0 else f"exit code {code}"
        if job["cancel_requested"]:
            self.store.finish(run.job_id, run.attempt, "cancelled",
                              error=None if code == 0 else f"worker stopped by {how}")
        elif run.reason == "deadline":
            self.store.finish(run.job_id, run.attempt, "failed",
                              error=f"killed ({how}) after exceeding time_limit_s + "
                                    f"{self.config.kill_grace_s:g} s grace; best incumbent kept")
        else:
            eid = uuid.uuid4().hex[:12]
            tail = self._stderr_tail(run)
            logger.error("job %s attempt %d: worker died (%s), error id %s; stderr tail:\n%s",
                         run.job_id, run.attempt, how, eid, tail)
            what = {-9: " (killed, e.g. out of memory)", EXIT_STORE: " (the job store was not writable)"}
            reason = (f"attempt {run.attempt}: the worker process died ({how}{what.get(code, '')}) "
                      f"without a result; server log id {eid}")
            status = self.store.retry(run.job_id, run.attempt, reason, self.config.max_attempts)
            logger.warning("job %s: %s; now %s", run.job_id, reason, status)
        return True

    def _signal(self, run: _Running, sig: int) -> None:
        assert run.proc is not None
        with contextlib.suppress(ProcessLookupError):
            run.proc.send_signal(sig)

    def enforce(self, run: _Running) -> None:
        now = time.monotonic()
        job = self.store.get(run.job_id)
        if self.lost(run, job):  # deleted or taken over: no one wants this attempt's answer
            self._signal(run, signal.SIGKILL)
            return
        assert job is not None
        if job["cancel_requested"] and run.cancel_seen is None:
            run.cancel_seen = now
        if run.term_sent is None:
            if run.cancel_seen is not None and now - run.cancel_seen > self.config.cancel_grace_s:
                run.reason = run.reason or "cancel"
                run.term_sent = now
                self._signal(run, signal.SIGTERM)
            elif now > run.deadline:
                run.reason = "deadline"
                run.term_sent = now
                logger.warning("job %s exceeded its deadline: SIGTERM", run.job_id)
                self._signal(run, signal.SIGTERM)
        elif now - run.term_sent > self.config.term_grace_s:
            self._signal(run, signal.SIGKILL)

    def shutdown(self) -> None:
        # the jobs stay 'running' in the store and are re-queued at the next start
        for run in self.running.values():
            if run.proc is not None and run.proc.poll() is None:
                self._signal(run, signal.SIGKILL)
                run.proc.wait(timeout=5)
        self.running.clear()


# ----------------------------------------------------------------------------- Dask

def _queue_name(job_id: str) -> str:
    return f"cpscene-incumbents-{job_id}"


def _event_name(job_id: str) -> str:
    return f"cpscene-cancel-{job_id}"


def run_job(request: dict[str, Any], job_id: str | None = None, stream: bool = False) -> dict[str, Any]:
    """Solve one validated request; the Dask task (also usable directly).

    Returns ``{"status": "succeeded"|"failed"|"cancelled", "result": Result JSON or None,
    "error": str or None, "incumbents": [...], "elapsed_s": float}``. With ``stream`` (inside a
    Dask task, with ``job_id``; the server passes ``<id>-<attempt>``), incumbents are also put
    on the distributed Queue ``cpscene-incumbents-<job_id>`` and the distributed Event
    ``cpscene-cancel-<job_id>`` stops the search, keeping the incumbent.
    """
    t0 = time.monotonic()
    incumbents: list[dict[str, Any]] = []
    stop = threading.Event()
    queue = event = None
    if stream and job_id:
        from distributed import Event, Queue, get_client

        client = get_client()
        queue = Queue(_queue_name(job_id), client=client)
        event = Event(_event_name(job_id), client=client)

        def poll() -> None:
            while not stop.is_set():
                try:
                    if event.is_set():
                        stop.set()
                        return
                except Exception:  # noqa: BLE001
                    return
                stop.wait(0.25)

        threading.Thread(target=poll, name="cancel-poll", daemon=True).start()

    def on_incumbent(inc: dict[str, Any]) -> None:
        incumbents.append(inc)
        if queue is not None:
            try:
                queue.put(inc)
            except Exception:  # noqa: BLE001 - streaming is best effort
                logger.debug("cannot stream an incumbent", exc_info=True)

    out: dict[str, Any] = {"status": "succeeded", "result": None, "error": None}
    try:
        out["result"] = run_request(request, on_incumbent, stop)
        if event is not None and event.is_set():
            out["status"] = "cancelled"
        else:
            out["status"], out["error"] = outcome(out["result"])
    except CpsceneError as exc:
        out.update(status="failed", error=public_error(exc))
    except Exception as exc:  # noqa: BLE001
        eid = uuid.uuid4().hex[:12]
        logger.exception("internal error %s in a solve task", eid)
        out.update(status="failed", error=f"internal error ({type(exc).__name__}; log id {eid})")
    finally:
        stop.set()
    out["incumbents"] = incumbents
    out["elapsed_s"] = time.monotonic() - t0
    return out


class DaskDispatcher(Dispatcher):
    """Jobs go to a Dask distributed scheduler as ``run_job`` tasks."""

    engine = "dask"

    def __init__(self, store: JobStore, config: ServiceConfig) -> None:
        super().__init__(store, config)
        from distributed import Client

        assert config.scheduler is not None
        self.client = Client(config.scheduler, timeout=30)

    def launch(self, run: _Running) -> None:
        from distributed import Event, Queue

        request = self.store.request(run.job_id)
        # one queue and event per attempt: a task of an earlier attempt cannot feed this one
        stream = f"{run.job_id}-{run.attempt}"
        run.extra["queue"] = Queue(_queue_name(stream), client=self.client)
        run.extra["event"] = Event(_event_name(stream), client=self.client)
        run.extra["event"].clear()
        run.future = self.client.submit(run_job, request, stream, True, pure=False,
                                        key=f"cpscene-{stream}")
        self.store.set_worker(run.job_id, run.attempt, f"dask:{run.future.key}")

    def _drain(self, run: _Running) -> int:
        n = 0
        try:
            items = run.extra["queue"].get(batch=True)
        except Exception:  # noqa: BLE001
            return 0
        for inc in items or []:
            self.store.add_incumbent(run.job_id, run.attempt, inc)
            n += 1
        run.extra["streamed"] = run.extra.get("streamed", 0) + n
        return n

    def reap(self, run: _Running) -> bool:
        self._drain(run)
        fut = run.future
        if not fut.done():
            return False
        job = self.store.get(run.job_id)
        try:
            out = fut.result()
        except Exception as exc:  # noqa: BLE001 - a lost worker, a cancelled future
            if job is not None and job["status"] == "running" and not job["cancel_requested"] \
                    and run.reason != "deadline":
                # the worker died under the task: retried like a local worker crash
                reason = f"attempt {run.attempt}: the Dask task failed ({type(exc).__name__})"
                logger.warning("job %s: %s: %s", run.job_id, reason, exc)
                self.store.retry(run.job_id, run.attempt, reason, self.config.max_attempts)
                self._cleanup(run)
                return True
            out = {"status": "failed", "result": None, "incumbents": [],
                   "error": f"the Dask task failed ({type(exc).__name__})"}
        if job is not None and job["status"] == "running":
            if not run.extra.get("streamed"):
                for inc in out.get("incumbents") or []:
                    self.store.add_incumbent(run.job_id, run.attempt, inc)
            status = out["status"]
            if job["cancel_requested"]:
                status = "cancelled"
            elif run.reason == "deadline":
                status = "failed"
                out["error"] = (f"stopped after exceeding time_limit_s + {self.config.kill_grace_s:g} s "
                                "grace; best incumbent kept")
            self.store.finish(run.job_id, run.attempt, status, result=out.get("result"),
                              error=out.get("error"))
        self._cleanup(run)
        return True

    def _cleanup(self, run: _Running) -> None:
        for key in ("queue",):
            with contextlib.suppress(Exception):
                run.extra[key].close()

    def enforce(self, run: _Running) -> None:
        now = time.monotonic()
        job = self.store.get(run.job_id)
        if job is None:
            run.extra["event"].set()
            run.future.cancel()
            return
        if job["cancel_requested"] and run.cancel_seen is None:
            run.cancel_seen = now
            run.extra["event"].set()
        if run.term_sent is None:
            if run.cancel_seen is not None and now - run.cancel_seen > self.config.cancel_grace_s:
                run.term_sent = now
                run.future.cancel()
            elif now > run.deadline:
                run.reason = "deadline"
                run.term_sent = now
                run.extra["event"].set()
        elif now - run.term_sent > self.config.term_grace_s:
            run.future.cancel()

    def shutdown(self) -> None:
        for run in self.running.values():
            with contextlib.suppress(Exception):
                run.future.cancel()
        self.running.clear()
        self.client.close()


def make_dispatcher(store: JobStore, config: ServiceConfig) -> Dispatcher:
    return DaskDispatcher(store, config) if config.scheduler else LocalDispatcher(store, config)


__all__ = ["DaskDispatcher", "Dispatcher", "LocalDispatcher", "make_dispatcher", "run_job"]
