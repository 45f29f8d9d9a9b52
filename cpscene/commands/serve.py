"""``cpscene serve``: the HTTP solver service (see docs/service.md)."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser(
        "serve",
        help="run the HTTP solver service (jobs in SQLite, solves in isolated workers)",
        description="Run the solver service: POST /v1/solves, GET /v1/solves/{id}, SSE events, "
        "cancel, delete; OpenAPI at /openapi.json. See docs/service.md.",
    )
    p.add_argument("--host", default="127.0.0.1", help="bind address (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8000, help="port (default 8000)")
    p.add_argument("--db", type=Path, default=Path("cpscene-jobs.sqlite"),
                   help="SQLite job store (default ./cpscene-jobs.sqlite)")
    p.add_argument("--workers", type=int, default=1, help="concurrent solves (default 1)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="dispatch jobs to this Dask distributed scheduler instead of local processes")
    p.add_argument("--style-root", type=Path, default=None,
                   help="folder that server-side style image paths must lie in (default: refused)")
    p.add_argument("--max-request-mb", type=float, default=5.0, help="request body limit (MB)")
    p.add_argument("--max-image-pixels", type=int, default=16_000_000, help="style image pixel limit")
    p.add_argument("--max-rooms", type=int, default=500, help="rooms per house / problem (default 500)")
    p.add_argument("--max-time-limit", type=float, default=600.0, help="largest time_limit_s")
    p.add_argument("--max-queue", type=int, default=100, help="queued jobs before 429")
    p.add_argument("--kill-grace", type=float, default=60.0,
                   help="a solve is killed at time_limit_s + this many seconds")
    p.add_argument("--cancel-grace", type=float, default=5.0,
                   help="seconds a cancelled solve may take to stop before SIGTERM")
    p.add_argument("--term-grace", type=float, default=3.0,
                   help="seconds after SIGTERM before SIGKILL")
    p.add_argument("--max-attempts", type=int, default=3,
                   help="attempts of a job interrupted by a server stop or a worker crash")
    g = p.add_argument_group("access")
    g.add_argument("--token-file", type=Path, default=None,
                   help="bearer tokens, one a line; required when --host is not loopback; each "
                   "client sees only the jobs its token created")
    g.add_argument("--allowed-host", action="append", default=[], metavar="NAME",
                   help="a Host header name the server answers to (repeatable; default: the "
                   "loopback names and --host)")
    g.add_argument("--cors-origin", action="append", default=[], metavar="ORIGIN",
                   help="allow this browser origin (repeatable; default: CORS off)")
    g.add_argument("--access-log", action="store_true", help="log every request (uvicorn access log)")
    g = p.add_argument_group("storage and lifecycle")
    g.add_argument("--retention", default="7d", metavar="DURATION",
                   help="delete finished jobs this long after they finish (e.g. 90s, 12h, 7d)")
    g.add_argument("--idempotency-ttl", default="24h", metavar="DURATION",
                   help="how long an Idempotency-Key is remembered")
    g.add_argument("--max-store-mb", type=float, default=1024.0,
                   help="job store quota; new jobs get 507 above it")
    g.add_argument("--lease", type=float, default=30.0,
                   help="seconds a running job stays leased to this server without a heartbeat")
    g.add_argument("--db-timeout", type=float, default=30.0,
                   help="seconds one store operation waits for a lock")
    g.add_argument("--grace", type=float, default=30.0,
                   help="on SIGTERM, seconds running solves may finish before they are cancelled")
    g.add_argument("--header-timeout", type=float, default=10.0,
                   help="seconds a client may take to send a request's headers")
    g.add_argument("--body-timeout", type=float, default=30.0,
                   help="seconds a client may take to send a request's body")
    g.add_argument("--max-connections", type=int, default=1000,
                   help="concurrent connections and requests before 503")
    p.set_defaults(func=run)


LOOPBACK = frozenset({"127.0.0.1", "localhost", "::1"})


def parse_duration(text: str, option: str) -> float:
    """Seconds of ``90``, ``90s``, ``15m``, ``12h``, ``7d``."""
    import math

    from cpscene.errors import InputError

    units = {"s": 1.0, "m": 60.0, "h": 3600.0, "d": 86400.0}
    t = text.strip().lower()
    scale = units.get(t[-1:])
    num = t[:-1] if scale is not None else t
    try:
        value = float(num) * (scale or 1.0)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"expected a positive duration such as 90s, 12h or 7d, got {text!r}", option)
    return value


def read_tokens(path: Path) -> frozenset[str]:
    """sha256 digests of the tokens in ``path`` (one a line; blank lines and # comments skipped)."""
    import hashlib

    from cpscene.errors import InputError
    from cpscene.io import read_user_text

    text = read_user_text(path)
    tokens = [t.strip() for t in text.splitlines() if t.strip() and not t.strip().startswith("#")]
    if not tokens:
        raise InputError("the token file holds no token", str(path))
    short = [i for i, t in enumerate(tokens) if len(t) < 16]
    if short:
        raise InputError(f"token {short[0] + 1} has fewer than 16 characters", str(path))
    return frozenset(hashlib.sha256(t.encode("utf-8")).hexdigest() for t in tokens)


def _check_options(args: argparse.Namespace) -> None:
    """Refuse option values the service cannot run with, naming the option."""
    import math

    from cpscene.errors import InputError

    if not 0 <= args.port <= 65535:
        raise InputError(f"must be in 0..65535, got {args.port}", "--port")
    for name in ("max_request_mb", "max_time_limit", "max_store_mb", "lease", "db_timeout",
                 "header_timeout", "body_timeout"):
        v = getattr(args, name)
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"must be a positive number, got {v!r}", "--" + name.replace("_", "-"))
    for name in ("kill_grace", "cancel_grace", "term_grace", "grace"):
        v = getattr(args, name)
        if not (math.isfinite(v) and v >= 0):
            raise InputError(f"must be a non-negative number of seconds, got {v!r}", "--" + name.replace("_", "-"))
    for name in ("max_image_pixels", "max_rooms", "max_queue", "max_attempts", "max_connections"):
        v = getattr(args, name)
        if v < 1:
            raise InputError(f"must be at least 1, got {v}", "--" + name.replace("_", "-"))
    if args.db.is_dir():
        raise InputError("is a folder; give the SQLite file", str(args.db))
    if not args.db.parent.is_dir():
        raise InputError("the job store's folder does not exist", str(args.db.parent))
    if args.style_root is not None and not args.style_root.is_dir():
        raise InputError("--style-root must be an existing folder", str(args.style_root))
    if args.token_file is None and args.host not in LOOPBACK:
        raise InputError(f"binding {args.host!r} (beyond loopback) needs --token-file", "--host")


def run(args: argparse.Namespace) -> int:
    import sqlite3

    from cpscene.errors import InputError, require_extra

    require_extra("fastapi", "service", "cpscene serve")
    require_extra("uvicorn", "service", "cpscene serve")
    if args.scheduler is not None:
        require_extra("distributed", "dask", "cpscene serve --scheduler")
    import uvicorn

    from cpscene.service.app import create_app
    from cpscene.service.config import Limits, ServiceConfig
    from cpscene.service.http import Server, protocol

    if args.workers < 1:
        raise InputError("--workers must be at least 1")
    _check_options(args)
    if args.scheduler is not None and not args.scheduler.startswith(("tcp://", "tls://", "inproc://")):
        raise InputError(f"--scheduler must look like tcp://HOST:PORT, got {args.scheduler!r}")
    limits = Limits(
        max_request_bytes=int(args.max_request_mb * 1024 * 1024),
        max_image_pixels=args.max_image_pixels,
        max_rooms=args.max_rooms,
        max_time_limit_s=args.max_time_limit,
        max_queue=args.max_queue,
        max_store_bytes=int(args.max_store_mb * 1024 * 1024),
    )
    hosts = set(LOOPBACK) | {h.strip().lower() for h in args.allowed_host}
    if args.host not in ("0.0.0.0", "::"):
        hosts.add(args.host.lower())
    config = ServiceConfig(
        db_path=args.db,
        workers=args.workers,
        scheduler=args.scheduler,
        limits=limits,
        kill_grace_s=args.kill_grace,
        max_attempts=args.max_attempts,
        cancel_grace_s=args.cancel_grace,
        term_grace_s=args.term_grace,
        style_root=args.style_root,
        busy_timeout_s=args.db_timeout,
        lease_s=args.lease,
        retention_s=parse_duration(args.retention, "--retention"),
        idempotency_ttl_s=parse_duration(args.idempotency_ttl, "--idempotency-ttl"),
        token_digests=read_tokens(args.token_file) if args.token_file else frozenset(),
        allowed_hosts=frozenset(hosts),
        cors_origins=tuple(args.cors_origin),
        header_timeout_s=args.header_timeout,
        body_timeout_s=args.body_timeout,
        shutdown_grace_s=args.grace,
    )
    try:
        app = create_app(config)
    except (OSError, sqlite3.Error) as exc:  # not a database, a read-only file or folder, a locked db
        raise InputError(f"cannot use this file as the job store: {exc}", str(args.db)) from exc
    print(f"cpscene serve: http://{args.host}:{args.port} (db {args.db}, "
          f"{'dask ' + args.scheduler if args.scheduler else f'{args.workers} local worker(s)'}, "
          f"{'bearer tokens' if config.token_digests else 'no authentication'})", flush=True)
    uv = uvicorn.Config(app, host=args.host, port=args.port, http=protocol(args.header_timeout),
                        log_level="info" if args.access_log else "warning",
                        access_log=args.access_log, limit_concurrency=args.max_connections,
                        timeout_keep_alive=5, server_header=False)
    Server(uv).run()
    return 0
