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
CREATE TABLE IF NOT EXISTS idempotency_keys (
    client TEXT NOT NULL,
    key TEXT NOT NULL,
    request_hash TEXT NOT NULL,
    job_id TEXT NOT NULL,
    created_at REAL NOT NULL,
    PRIMARY KEY (client, key)
);
CREATE TABLE IF NOT EXISTS servers (
    id TEXT PRIMARY KEY,
    heartbeat REAL NOT NULL
);
"""

#: columns added after the first release (``ALTER TABLE`` on an older store).
_MIGRATIONS = (
    ("client", "TEXT NOT NULL DEFAULT ''"),
    ("owner", "TEXT"),
    ("lease_until", "REAL"),
    ("attempt_log", "TEXT"),
)
_POST_MIGRATION = """
CREATE INDEX IF NOT EXISTS jobs_client ON jobs(client, created_at);
CREATE INDEX IF NOT EXISTS jobs_finished ON jobs(finished_at);
"""

#: a storage fault (a lock held too long, a read-only or vanished file, a full disk).
STORAGE_ERRORS: tuple[type[Exception], ...] = (sqlite3.Error, OSError)


def storage_reason(exc: BaseException) -> str:
    """What went wrong with the job store, in words (no paths)."""
    text = str(exc).lower()
    if "locked" in text or "busy" in text:
        return "the job store is locked by another process"
    if "readonly" in text or "read-only" in text or "permission" in text:
        return "the job store is not writable"
    if "no such table" in text or "unable to open" in text or "not a database" in text:
        return "the job store file is missing or damaged"
    if "disk" in text or "full" in text:
        return "the disk of the job store is full or failing"
    return f"job store error ({type(exc).__name__})"


def iso(ts: float | None) -> str | None:
    if ts is None:
        return None
    return time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(ts)) + f".{int((ts % 1) * 1000):03d}Z"


class JobStore:
    """All access to the SQLite file; safe to use from several threads and processes."""

    def __init__(self, path: str | Path, busy_timeout_s: float = 30.0, *, create: bool = True) -> None:
        self.path = Path(path)
        self.busy_timeout_s = busy_timeout_s
        self._must_exist = not create
        with self._conn() as c:
            c.execute("PRAGMA journal_mode=WAL")
            c.executescript(SCHEMA)
            have = {r[1] for r in c.execute("PRAGMA table_info(jobs)").fetchall()}
            for name, decl in _MIGRATIONS:
                if name not in have:
                    c.execute(f"ALTER TABLE jobs ADD COLUMN {name} {decl}")
            c.executescript(_POST_MIGRATION)
        self._must_exist = True

    @contextmanager
    def _conn(self) -> Iterator[sqlite3.Connection]:
        if self._must_exist and not self.path.exists():
            # never create an empty store behind the server's back (a deleted file is a fault)
            raise sqlite3.OperationalError("unable to open database file: the file is gone")
        conn = sqlite3.connect(str(self.path), timeout=self.busy_timeout_s, isolation_level=None)
        try:
            conn.row_factory = sqlite3.Row
            conn.execute(f"PRAGMA busy_timeout={int(self.busy_timeout_s * 1000)}")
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
    def used_bytes(self) -> int:
        """Bytes the store's pages hold (free pages of deleted jobs excluded)."""
        with self._conn() as c:
            size = c.execute("PRAGMA page_size").fetchone()[0]
            pages = c.execute("PRAGMA page_count").fetchone()[0]
            free = c.execute("PRAGMA freelist_count").fetchone()[0]
        return int(size) * (int(pages) - int(free))

    def create_job(
        self,
        request: dict[str, Any],
        req_hash: str,
        idempotency_key: str | None,
        max_queue: int,
        *,
        client: str = "",
        idempotency_ttl_s: float = 24 * 3600.0,
        max_store_bytes: int | None = None,
    ) -> tuple[dict[str, Any], bool]:
        """Insert a queued job owned by ``client``; returns (job row, replayed).

        Same client, same key (younger than ``idempotency_ttl_s``) and same hash: the original
        job, ``replayed=True``; same key, other hash: 422. More than ``max_queue`` queued jobs:
        429. A store above ``max_store_bytes``: 507.
        """
        now = time.time()
        text = canonical_json(request)
        if max_store_bytes is not None and self.used_bytes() + len(text) > max_store_bytes:
            raise RequestError(
                507, "storage_full",
                f"the job store holds {self.used_bytes()} bytes; this request needs {len(text)} more "
                f"and the quota is {max_store_bytes} bytes; delete finished jobs or retry later")
        with self._tx() as c:
            if idempotency_key is not None:
                row = c.execute(
                    "SELECT request_hash, job_id, created_at FROM idempotency_keys "
                    "WHERE client=? AND key=?", (client, idempotency_key)).fetchone()
                if row is not None and row["created_at"] < now - idempotency_ttl_s:
                    c.execute("DELETE FROM idempotency_keys WHERE client=? AND key=?",
                              (client, idempotency_key))
                    row = None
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
                    c.execute("DELETE FROM idempotency_keys WHERE client=? AND key=?",
                              (client, idempotency_key))
            queued = c.execute("SELECT COUNT(*) FROM jobs WHERE status='queued'").fetchone()[0]
            if queued >= max_queue:
                raise RequestError(
                    429, "queue_full", f"{queued} jobs are queued (limit {max_queue}); retry later"
                )
            job_id = uuid.uuid4().hex
            c.execute(
                "INSERT INTO jobs (id, status, created_at, request_hash, idempotency_key, "
                "request_json, time_limit_s, client) VALUES (?, 'queued', ?, ?, ?, ?, ?, ?)",
                (job_id, now, req_hash, idempotency_key, text,
                 float(request["limits"]["time_limit_s"]), client),
            )
            if idempotency_key is not None:
                c.execute(
                    "INSERT INTO idempotency_keys (client, key, request_hash, job_id, created_at) "
                    "VALUES (?, ?, ?, ?, ?)",
                    (client, idempotency_key, req_hash, job_id, now),
                )
            job = c.execute("SELECT * FROM jobs WHERE id=?", (job_id,)).fetchone()
        return dict(job), False

    # ------------------------------------------------------------------ read
    def get(self, job_id: str, client: str | None = None) -> dict[str, Any] | None:
        """The job row; None when missing or (with ``client``) owned by another client."""
        with self._conn() as c:
            row = c.execute("SELECT * FROM jobs WHERE id=?", (job_id,)).fetchone()
        if row is None or (client is not None and row["client"] != client):
            return None
        return dict(row)

    def request(self, job_id: str) -> dict[str, Any] | None:
        job = self.get(job_id)
        return json.loads(job["request_json"]) if job else None

    def list_jobs(self, limit: int, offset: int,
                  client: str | None = None) -> tuple[list[dict[str, Any]], int]:
        where, args = ("WHERE client=?", (client,)) if client is not None else ("", ())
        with self._conn() as c:
            total = c.execute(f"SELECT COUNT(*) FROM jobs {where}", args).fetchone()[0]
            rows = c.execute(
                f"SELECT * FROM jobs {where} ORDER BY created_at DESC, id LIMIT ? OFFSET ?",
                (*args, limit, offset)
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

    def probe(self, timeout_s: float = 1.0) -> None:
        """A real write with a short lock wait; raises a storage error when the store is not
        writable (``/v1/health``)."""
        if not self.path.exists():
            raise sqlite3.OperationalError("unable to open database file: the file is gone")
        conn = sqlite3.connect(str(self.path), timeout=timeout_s, isolation_level=None)
        try:
            conn.execute(f"PRAGMA busy_timeout={int(timeout_s * 1000)}")
            conn.execute("BEGIN IMMEDIATE")
            conn.execute("INSERT OR REPLACE INTO servers (id, heartbeat) VALUES ('probe', ?)",
                         (time.time(),))
            conn.execute("COMMIT")
        finally:
            conn.close()

    # ------------------------------------------------------------------ leases
    def heartbeat(self, owner: str, lease_s: float, job_ids: list[str]) -> int:
        """Renew the leases of the jobs ``owner`` runs (``job_ids``) and the owner's row; returns
        how many it still owns. A job of ``owner`` that it no longer runs (a start that failed
        midway) is not renewed, so its lease expires and it is recovered. This write is also
        the dispatcher's probe of the store."""
        now = time.time()
        n = 0
        with self._tx() as c:
            c.execute("INSERT OR REPLACE INTO servers (id, heartbeat) VALUES (?, ?)", (owner, now))
            for jid in job_ids:
                n += c.execute("UPDATE jobs SET lease_until=? WHERE id=? AND owner=? AND "
                               "status='running'", (now + lease_s, jid, owner)).rowcount
        return n

    # ------------------------------------------------------------------ transitions
    def start(self, job_id: str, worker: str, owner: str = "", lease_s: float = 30.0) -> int | None:
        """queued -> running, leased to ``owner``; returns the new attempt number, None if not
        queued any more (another server took it)."""
        now = time.time()
        with self._tx() as c:
            row = c.execute("SELECT status, attempts FROM jobs WHERE id=?", (job_id,)).fetchone()
            if row is None or row["status"] != "queued":
                return None
            attempt = int(row["attempts"]) + 1
            c.execute(
                "UPDATE jobs SET status='running', attempts=?, started_at=?, worker=?, owner=?, "
                "lease_until=? WHERE id=?",
                (attempt, now, worker, owner, now + lease_s, job_id),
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
            err = "COALESCE(?, error)" if status == "cancelled" else "?"
            sets = f"status=?, finished_at=?, error={err}, result_json=?, problem_json=?, owner=NULL"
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

    def cancel(self, job_id: str, client: str | None = None,
               reason: str | None = None) -> dict[str, Any] | None:
        """Best-effort cancel: a queued job ends at once, a running one gets the flag.
        ``reason`` (e.g. a server shutdown) is kept as the job's ``error``."""
        with self._tx() as c:
            row = c.execute("SELECT status, client FROM jobs WHERE id=?", (job_id,)).fetchone()
            if row is None or (client is not None and row["client"] != client):
                return None
            if row["status"] == "queued":
                c.execute(
                    "UPDATE jobs SET status='cancelled', cancel_requested=1, finished_at=?, "
                    "error=? WHERE id=?",
                    (time.time(), reason, job_id),
                )
            elif row["status"] == "running":
                c.execute("UPDATE jobs SET cancel_requested=1, error=COALESCE(?, error) WHERE id=?",
                          (reason, job_id))
        return self.get(job_id)

    def cancel_requested(self, job_id: str) -> bool:
        """True when cancelled or gone (a deleted job must stop too)."""
        with self._conn() as c:
            row = c.execute("SELECT cancel_requested FROM jobs WHERE id=?", (job_id,)).fetchone()
        return row is None or bool(row[0])

    def delete(self, job_id: str, client: str | None = None) -> bool:
        with self._tx() as c:
            row = c.execute("SELECT client FROM jobs WHERE id=?", (job_id,)).fetchone()
            if row is None or (client is not None and row["client"] != client):
                return False
            c.execute("DELETE FROM jobs WHERE id=?", (job_id,))
            c.execute("DELETE FROM incumbents WHERE job_id=?", (job_id,))
            c.execute("DELETE FROM idempotency_keys WHERE job_id=?", (job_id,))
        return True

    @staticmethod
    def _log(row: Any, attempt: int, reason: str) -> str:
        log = json.loads(row["attempt_log"] or "[]")
        log.append({"attempt": attempt, "reason": reason, "at": iso(time.time())})
        return canonical_json(log)

    def _requeue_or_fail(self, c: sqlite3.Connection, row: Any, reason: str, max_attempts: int,
                         *, resumed: bool) -> str:
        """One interrupted attempt: back to the queue while attempts remain, else failed."""
        now = time.time()
        log = self._log(row, int(row["attempts"]), reason)
        if row["cancel_requested"]:
            c.execute("UPDATE jobs SET status='cancelled', finished_at=?, attempt_log=?, owner=NULL "
                      "WHERE id=?", (now, log, row["id"]))
            return "cancelled"
        if int(row["attempts"]) >= max_attempts:
            c.execute(
                "UPDATE jobs SET status='failed', finished_at=?, error=?, attempt_log=?, owner=NULL "
                "WHERE id=?",
                (now, f"{reason}; {row['attempts']} attempt(s) used (--max-attempts); the best "
                      "incumbent is kept", log, row["id"]))
            return "failed"
        c.execute(
            "UPDATE jobs SET status='queued', resumed=resumed+?, worker=NULL, owner=NULL, "
            "lease_until=NULL, attempt_log=? WHERE id=?", (int(resumed), log, row["id"]))
        return "queued"

    def retry(self, job_id: str, attempt: int, reason: str, max_attempts: int) -> str | None:
        """A worker of ``attempt`` died without a result: re-queue or fail (fenced)."""
        with self._tx() as c:
            row = c.execute("SELECT * FROM jobs WHERE id=?", (job_id,)).fetchone()
            if row is None or row["status"] != "running" or int(row["attempts"]) != attempt:
                return None
            return self._requeue_or_fail(c, row, reason, max_attempts, resumed=False)

    def recover(self, max_attempts: int, alive: Any = None,
                keep: frozenset[str] = frozenset()) -> list[tuple[str, str]]:
        """Take over running jobs whose owner is gone: their lease expired, they have no lease
        (an older store), or ``alive(owner)`` says the owner process is dead. Each is
        re-queued (its incumbents kept), or failed when it has used ``max_attempts`` attempts,
        or cancelled when it was being cancelled. Jobs of live owners, and the caller's own
        running jobs (``keep``), are left alone."""
        changed: list[tuple[str, str]] = []
        now = time.time()
        with self._tx() as c:
            for row in c.execute("SELECT * FROM jobs WHERE status='running'").fetchall():
                if row["id"] in keep:
                    continue
                lease = row["lease_until"]
                owner = row["owner"]
                expired = lease is None or lease < now
                if not expired and alive is not None and owner and alive(owner) is False:
                    expired = True
                if not expired:
                    continue
                reason = ("the server running the job stopped" if owner else
                          "the job was running when the server stopped")
                status = self._requeue_or_fail(c, row, reason, max_attempts, resumed=True)
                changed.append((row["id"], status))
        return changed

    def purge(self, retention_s: float, idempotency_ttl_s: float) -> int:
        """Delete finished jobs older than ``retention_s`` (with their incumbents and keys) and
        expired idempotency keys; returns the number of jobs deleted."""
        now = time.time()
        with self._tx() as c:
            ids = [r[0] for r in c.execute(
                "SELECT id FROM jobs WHERE finished_at IS NOT NULL AND finished_at < ?",
                (now - retention_s,)).fetchall()]
            for jid in ids:
                c.execute("DELETE FROM jobs WHERE id=?", (jid,))
                c.execute("DELETE FROM incumbents WHERE job_id=?", (jid,))
                c.execute("DELETE FROM idempotency_keys WHERE job_id=?", (jid,))
            c.execute("DELETE FROM idempotency_keys WHERE created_at < ?", (now - idempotency_ttl_s,))
            c.execute("DELETE FROM servers WHERE heartbeat < ?", (now - 7 * 24 * 3600,))
        return len(ids)


__all__ = ["STATUSES", "STORAGE_ERRORS", "TERMINAL", "JobStore", "iso", "storage_reason"]
