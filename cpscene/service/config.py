"""Limits and settings of the solver service (``cpscene serve``); see ``docs/service.md``."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class Limits:
    """What one request may ask for; every breach is refused with a 4xx JSON message."""

    #: bytes of the HTTP request body (413 above).
    max_request_bytes: int = 5 * 1024 * 1024
    #: bytes of a decoded ``style.image_base64`` (413 above).
    max_image_bytes: int = 4 * 1024 * 1024
    #: pixels (width * height, read from the image header) of a style image (413 above).
    max_image_pixels: int = 16_000_000
    #: rooms of a house or prepared problem (422 above); 500, the largest building the benchmark
    #: solves within its time limit (docs/benchmarks.md, "Building scale").
    max_rooms: int = 500
    #: ``limits.time_limit_s`` must be in (0, max_time_limit_s] (422 otherwise).
    max_time_limit_s: float = 600.0
    #: ``limits.workers`` (CP-SAT search workers of one solve) must be in [1, max_solver_workers].
    max_solver_workers: int = 8
    #: queued jobs at most; a new job beyond it gets 429.
    max_queue: int = 100
    #: colours of an explicit palette.
    max_palette_colours: int = 64
    #: nesting depth of the JSON body (400 ``json_too_deep`` above; checked before parsing).
    max_json_depth: int = 64
    #: digits of a JSON integer literal (400 ``malformed_json`` above).
    max_int_digits: int = 20
    #: bytes the job store may hold (507 ``storage_full`` for a new job above); None: no quota.
    max_store_bytes: int | None = 1024 * 1024 * 1024


@dataclass(frozen=True)
class ServiceConfig:
    """Everything ``cpscene serve`` configures."""

    db_path: Path = Path("cpscene-jobs.sqlite")
    #: concurrent solves (local worker processes, or Dask tasks in flight).
    workers: int = 1
    #: ``tcp://HOST:PORT`` of a Dask distributed scheduler; None: local worker processes.
    scheduler: str | None = None
    limits: Limits = field(default_factory=Limits)
    #: a solve is killed at time_limit_s + kill_grace_s (covers preparation and start-up).
    kill_grace_s: float = 60.0
    #: after a cancel, how long the worker may take to stop on its own before SIGTERM,
    #: and how long after SIGTERM before SIGKILL.
    cancel_grace_s: float = 5.0
    term_grace_s: float = 3.0
    #: default time limit of a request without ``limits.time_limit_s``.
    default_time_limit_s: float = 20.0
    #: a job found running after a server restart is re-queued at most this many times in
    #: total (attempts); beyond it the job is failed, keeping its best incumbent.
    max_attempts: int = 3
    #: server-side folder that ``style.path`` and house/room image styles must lie in;
    #: None: server-side image paths are refused (only samples, uploads and palettes).
    style_root: Path | None = None
    #: how often the dispatcher polls (s).
    poll_s: float = 0.1
    #: SQLite busy timeout (s): how long one store operation waits for a lock.
    busy_timeout_s: float = 30.0
    #: a running job is leased to its server for this long and renewed every lease_s / 3;
    #: another server on the same store takes over only jobs whose lease expired.
    lease_s: float = 30.0
    #: finished jobs (request, incumbents, result) are deleted this long after they finish.
    retention_s: float = 7 * 24 * 3600.0
    #: an Idempotency-Key is remembered this long.
    idempotency_ttl_s: float = 24 * 3600.0
    #: sha256 hex digests of the accepted bearer tokens; empty: no authentication.
    token_digests: frozenset[str] = frozenset()
    #: Host header names (without port) that requests may carry; empty: any.
    allowed_hosts: frozenset[str] = frozenset()
    #: origins allowed by CORS; empty: CORS off.
    cors_origins: tuple[str, ...] = ()
    #: seconds a client may take to send a request's headers / its whole body.
    header_timeout_s: float = 10.0
    body_timeout_s: float = 30.0
    #: on SIGTERM, running solves may finish for this long before they are cancelled.
    shutdown_grace_s: float = 30.0


__all__ = ["Limits", "ServiceConfig"]
