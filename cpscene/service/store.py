"""The job store: jobs, requests, incumbents and results in one SQLite file (WAL mode).

Every state change is one committed transaction, so a job accepted with 202 is on disk
before the answer leaves, and a worker's incumbents are on disk as soon as they are found.
Several processes (the server, its worker processes) open the same file; writes from a
worker are *fenced* by the attempt number, so a stale worker of an earlier attempt can no
longer touch a job that was re-queued after a restart.
"""

from __future__ import annotations

import json
import sqlite3
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from cpscene.service.request import RequestError, canonical_json

TERMINAL = ("succeeded", "failed", "cancelled")
STATUSES = ("queued", "running", *TERMINAL)

SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    status TEXT NOT NULL,
    created_at REAL NOT NULL,
    started_at REAL,
    finished_at REAL,
    request_hash TEXT NOT NULL,
    idempotency_key TEXT,
    request_json TEXT NOT NULL,
    time_limit_s REAL NOT NULL,
    attempts INTEGER NOT NULL DEFAULT 0,
    resumed INTEGER NOT NULL DEFAULT 0,
    cancel_requested INTEGER NOT NULL DEFAULT 0,
    worker TEXT,
    error TEXT,
    result_json TEXT,
    problem_json TEXT,
    incumbents INTEGER NOT NULL DEFAULT 0,
    best_seq INTEGER,
    best_g REAL,
    lower_bound REAL,
    gap_abs REAL,
    gap_rel REAL,
    elapsed_s REAL
);
CREATE INDEX IF NOT EXISTS jobs_status ON jobs(status, created_at);
CREATE INDEX IF NOT EXISTS jobs_created ON jobs(created_at);
CREATE TABLE IF NOT EXISTS incumbents (
    job_id TEXT NOT NULL,
    seq INTEGER NOT NULL,
    attempt INTEGER NOT NULL,
    created_at REAL NOT NULL,
    g_exact REAL,
    data_json TEXT NOT NULL,
    PRIMARY KEY (job_id, seq)
);
CREATE TABLE IF NOT EXISTS idempotency (
    key TEXT PRIMARY KEY,
    request_hash TEXT NOT NULL,
    job_id TEXT NOT NULL,
    created_at REAL NOT NULL
);
"""


def iso(ts: float | None) -> str | None:
    if ts is None:
        return None
    return time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(ts)) + f".{int((ts % 1) * 1000):03d}Z"


class JobStore:
    """All access to the SQLite file; safe to use from several threads and processes."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        with self._conn() as c:
            c.execute("PRAGMA journal_mode=WAL")
            c.executescript(SCHEMA)

    @contextmanager
    def _conn(self) -> Iterator[sqlite3.Connection]:
        conn = sqlite3.connect(str(self.path), timeout=30.0, isolation_level=None)
        try:
            conn.row_factory = sqlite3.Row
            conn.execute("PRAGMA busy_timeout=30000")
            conn.execute("PRAGMA synchronous=FULL")
            yield conn
        finally:
            conn.close()

    @contextmanager
    def _tx(self) -> Iterator[sqlite3.Connection]:
        with self._conn() as c:
            c.execute("BEGIN IMMEDIATE")
            try:
                yield c
            except BaseException:
                c.execute("ROLLBACK")
                raise
            c.execute("COMMIT")

    # ------------------------------------------------------------------ create
    def create_job(
        self,
        request: dict[str, Any],
        req_hash: str,
        idempotency_key: str | None,
        max_queue: int,
    ) -> tuple[dict[str, Any], bool]:
        """Insert a queued job; returns (job row, replayed).

        Same key and same hash: the original job, ``replayed=True``. Same key, other hash:
        422. More than ``max_queue`` queued jobs: 429.
        """
        now = time.time()
        with self._tx() as c:
            if idempotency_key is not None:
                row = c.execute(
                    "SELECT request_hash, job_id FROM idempotency WHERE key=?", (idempotency_key,)
                ).fetchone()
                if row is not None:
                    if row["request_hash"] != req_hash:
                        raise RequestError(
                            422,
                            "idempotency_key_reused",
                            f"Idempotency-Key {idempotency_key!r} was used for a different request "
                            f"body (job {row['job_id']}); use a new key",
                        )
                    job = c.execute("SELECT * FROM jobs WHERE id=?", (row["job_id"],)).fetchone()
                    if job is not None:
                        return dict(job), True
                    c.execute("DELETE FROM idempotency WHERE key=?", (idempotency_key,))
            queued = c.execute("SELECT COUNT(*) FROM jobs WHERE status='queued'").fetchone()[0]
            if queued >= max_queue:
                raise RequestError(
                    429, "queue_full", f"{queued} jobs are queued (limit {max_queue}); retry later"
                )
            job_id = uuid.uuid4().hex
            c.execute(
                "INSERT INTO jobs (id, status, created_at, request_hash, idempotency_key, "
                "request_json, time_limit_s) VALUES (?, 'queued', ?, ?, ?, ?, ?)",
                (job_id, now, req_hash, idempotency_key, canonical_json(request),
                 float(request["limits"]["time_limit_s"])),
            )
            if idempotency_key is not None:
                c.execute(
                    "INSERT INTO idempotency (key, request_hash, job_id, created_at) VALUES (?, ?, ?, ?)",
                    (idempotency_key, req_hash, job_id, now),
                )
            job = c.execute("SELECT * FROM jobs WHERE id=?", (job_id,)).fetchone()
        return dict(job), False

    # ------------------------------------------------------------------ read
    def get(self, job_id: str) -> dict[str, Any] | None:
        with self._conn() as c:
            row = c.execute("SELECT * FROM jobs WHERE id=?", (job_id,)).fetchone()
        return dict(row) if row is not None else None

    def request(self, job_id: str) -> dict[str, Any] | None:
        job = self.get(job_id)
        return json.loads(job["request_json"]) if job else None

    def list_jobs(self, limit: int, offset: int) -> tuple[list[dict[str, Any]], int]:
        with self._conn() as c:
            total = c.execute("SELECT COUNT(*) FROM jobs").fetchone()[0]
            rows = c.execute(
                "SELECT * FROM jobs ORDER BY created_at DESC, id LIMIT ? OFFSET ?", (limit, offset)
            ).fetchall()
        return [dict(r) for r in rows], int(total)

    def counts(self) -> dict[str, int]:
        with self._conn() as c:
            rows = c.execute("SELECT status, COUNT(*) FROM jobs GROUP BY status").fetchall()
        out = dict.fromkeys(STATUSES, 0)
        out.update({r[0]: int(r[1]) for r in rows})
        return out

    def incumbents_after(self, job_id: str, seq: int, limit: int = 100) -> list[dict[str, Any]]:
        with self._conn() as c:
            rows = c.execute(
                "SELECT seq, attempt, created_at, data_json FROM incumbents WHERE job_id=? AND seq>? "
                "ORDER BY seq LIMIT ?",
                (job_id, seq, limit),
            ).fetchall()
        return [
            {"seq": r["seq"], "attempt": r["attempt"], "created_at": r["created_at"],
             **json.loads(r["data_json"])}
            for r in rows
        ]

    def best_incumbent(self, job: dict[str, Any]) -> dict[str, Any] | None:
        if job.get("best_seq") is None:
            return None
        got = self.incumbents_after(job["id"], int(job["best_seq"]) - 1, 1)
        return got[0] if got else None

    def queued(self, limit: int) -> list[dict[str, Any]]:
        with self._conn() as c:
            rows = c.execute(
                "SELECT * FROM jobs WHERE status='queued' ORDER BY created_at, id LIMIT ?", (limit,)
            ).fetchall()
        return [dict(r) for r in rows]

    def running(self) -> list[dict[str, Any]]:
        with self._conn() as c:
            rows = c.execute("SELECT * FROM jobs WHERE status='running'").fetchall()
        return [dict(r) for r in rows]

    # ------------------------------------------------------------------ transitions
    def start(self, job_id: str, worker: str) -> int | None:
        """queued -> running; returns the new attempt number, None if not queued any more."""
        with self._tx() as c:
            row = c.execute("SELECT status, attempts FROM jobs WHERE id=?", (job_id,)).fetchone()
            if row is None or row["status"] != "queued":
                return None
            attempt = int(row["attempts"]) + 1
            c.execute(
                "UPDATE jobs SET status='running', attempts=?, started_at=?, worker=? WHERE id=?",
                (attempt, time.time(), worker, job_id),
            )
        return attempt

    def set_worker(self, job_id: str, attempt: int, worker: str) -> None:
        with self._tx() as c:
            c.execute("UPDATE jobs SET worker=? WHERE id=? AND attempts=?", (worker, job_id, attempt))

    def add_incumbent(self, job_id: str, attempt: int, inc: dict[str, Any]) -> int | None:
        """Append a verified incumbent (fenced by ``attempt``); returns its seq."""
        g = inc.get("g_exact")
        lb = inc.get("certified_lower_bound")
        with self._tx() as c:
            row = c.execute(
                "SELECT status, attempts, incumbents, best_g, lower_bound FROM jobs WHERE id=?",
                (job_id,),
            ).fetchone()
            if row is None or row["status"] != "running" or int(row["attempts"]) != attempt:
                return None
            seq = int(row["incumbents"]) + 1
            c.execute(
                "INSERT INTO incumbents (job_id, seq, attempt, created_at, g_exact, data_json) "
                "VALUES (?, ?, ?, ?, ?, ?)",
                (job_id, seq, attempt, time.time(), g, canonical_json(inc)),
            )
            best = row["best_g"]
            better = g is not None and (best is None or g < best)
            new_lb = row["lower_bound"]
            if lb is not None and (new_lb is None or lb > new_lb):
                new_lb = lb
            if better:
                gap_abs = (g - new_lb) if new_lb is not None else None
                gap_rel = (gap_abs / abs(g)) if gap_abs is not None and g else inc.get("gap_rel")
                c.execute(
                    "UPDATE jobs SET incumbents=?, best_seq=?, best_g=?, lower_bound=?, gap_abs=?, "
                    "gap_rel=?, elapsed_s=? WHERE id=?",
                    (seq, seq, g, new_lb, gap_abs, gap_rel, inc.get("elapsed_s"), job_id),
                )
            else:
                c.execute(
                    "UPDATE jobs SET incumbents=?, lower_bound=?, elapsed_s=? WHERE id=?",
                    (seq, new_lb, inc.get("elapsed_s"), job_id),
                )
        return seq

    def finish(
        self,
        job_id: str,
        attempt: int | None,
        status: str,
        result: dict[str, Any] | None = None,
        error: str | None = None,
    ) -> bool:
        """running -> a terminal status (fenced by ``attempt`` unless None)."""
        assert status in TERMINAL
        with self._tx() as c:
            row = c.execute(
                "SELECT status, attempts, lower_bound FROM jobs WHERE id=?", (job_id,)
            ).fetchone()
            if row is None or row["status"] != "running":
                return False
            if attempt is not None and int(row["attempts"]) != attempt:
                return False
            prepared = None
            if result is not None and "problem" in result:
                result = dict(result)
                prepared = result.pop("problem")
            sets = "status=?, finished_at=?, error=?, result_json=?, problem_json=?"
            args: list[Any] = [status, time.time(), error,
                               canonical_json(result) if result is not None else None,
                               canonical_json(prepared) if prepared is not None else None]
            if result is not None:
                g = result.get("g_exact")
                lb = result.get("certified_lower_bound")
                if lb is not None and (row["lower_bound"] is None or lb > row["lower_bound"]):
                    sets += ", lower_bound=?"
                    args.append(lb)
                if result.get("time_s") is not None:
                    sets += ", elapsed_s=?"
                    args.append(result.get("time_s"))
                if g is not None:
                    sets += ", gap_abs=COALESCE(?, gap_abs), gap_rel=COALESCE(?, gap_rel)"
                    args += [result.get("gap_abs"), result.get("gap_rel")]
            c.execute(f"UPDATE jobs SET {sets} WHERE id=?", (*args, job_id))
        return True

    def cancel(self, job_id: str) -> dict[str, Any] | None:
        """Best-effort cancel: a queued job ends at once, a running one gets the flag."""
        with self._tx() as c:
            row = c.execute("SELECT status FROM jobs WHERE id=?", (job_id,)).fetchone()
            if row is None:
                return None
            if row["status"] == "queued":
                c.execute(
                    "UPDATE jobs SET status='cancelled', cancel_requested=1, finished_at=?, "
                    "error=NULL WHERE id=?",
                    (time.time(), job_id),
                )
            elif row["status"] == "running":
                c.execute("UPDATE jobs SET cancel_requested=1 WHERE id=?", (job_id,))
        return self.get(job_id)

    def cancel_requested(self, job_id: str) -> bool:
        """True when cancelled or gone (a deleted job must stop too)."""
        with self._conn() as c:
            row = c.execute("SELECT cancel_requested FROM jobs WHERE id=?", (job_id,)).fetchone()
        return row is None or bool(row[0])

    def delete(self, job_id: str) -> bool:
        with self._tx() as c:
            n = c.execute("DELETE FROM jobs WHERE id=?", (job_id,)).rowcount
            c.execute("DELETE FROM incumbents WHERE job_id=?", (job_id,))
            c.execute("DELETE FROM idempotency WHERE job_id=?", (job_id,))
        return n > 0

    def recover(self, max_attempts: int) -> list[tuple[str, str]]:
        """After a restart: every job still marked running is re-queued (its incumbents kept),
        or failed when it has used ``max_attempts`` attempts or was being cancelled."""
        changed: list[tuple[str, str]] = []
        now = time.time()
        with self._tx() as c:
            for row in c.execute("SELECT id, attempts, cancel_requested FROM jobs WHERE status='running'").fetchall():
                if row["cancel_requested"]:
                    c.execute(
                        "UPDATE jobs SET status='cancelled', finished_at=? WHERE id=?", (now, row["id"])
                    )
                    changed.append((row["id"], "cancelled"))
                elif int(row["attempts"]) >= max_attempts:
                    c.execute(
                        "UPDATE jobs SET status='failed', finished_at=?, error=? WHERE id=?",
                        (now, f"the server stopped while the job was running, {row['attempts']} "
                              "attempt(s) used; the best incumbent is kept", row["id"]),
                    )
                    changed.append((row["id"], "failed"))
                else:
                    c.execute(
                        "UPDATE jobs SET status='queued', resumed=resumed+1, worker=NULL WHERE id=?",
                        (row["id"],),
                    )
                    changed.append((row["id"], "queued"))
        return changed


__all__ = ["STATUSES", "TERMINAL", "JobStore", "iso"]
