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
    p.add_argument("--max-rooms", type=int, default=64, help="rooms per house / problem")
    p.add_argument("--max-time-limit", type=float, default=600.0, help="largest time_limit_s")
    p.add_argument("--max-queue", type=int, default=100, help="queued jobs before 429")
    p.add_argument("--kill-grace", type=float, default=60.0,
                   help="a solve is killed at time_limit_s + this many seconds")
    p.add_argument("--cancel-grace", type=float, default=5.0,
                   help="seconds a cancelled solve may take to stop before SIGTERM")
    p.add_argument("--term-grace", type=float, default=3.0,
                   help="seconds after SIGTERM before SIGKILL")
    p.add_argument("--max-attempts", type=int, default=3,
                   help="re-queues of a job interrupted by a server stop, in total attempts")
    p.set_defaults(func=run)


def _check_options(args: argparse.Namespace) -> None:
    """Refuse option values the service cannot run with, naming the option."""
    import math

    from cpscene.errors import InputError

    if not 0 <= args.port <= 65535:
        raise InputError(f"must be in 0..65535, got {args.port}", "--port")
    for name in ("max_request_mb", "max_time_limit"):
        v = getattr(args, name)
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"must be a positive number, got {v!r}", "--" + name.replace("_", "-"))
    for name in ("kill_grace", "cancel_grace", "term_grace"):
        v = getattr(args, name)
        if not (math.isfinite(v) and v >= 0):
            raise InputError(f"must be a non-negative number of seconds, got {v!r}", "--" + name.replace("_", "-"))
    for name in ("max_image_pixels", "max_rooms", "max_queue", "max_attempts"):
        v = getattr(args, name)
        if v < 1:
            raise InputError(f"must be at least 1, got {v}", "--" + name.replace("_", "-"))
    if args.db.is_dir():
        raise InputError("is a folder; give the SQLite file", str(args.db))
    if not args.db.parent.is_dir():
        raise InputError("the job store's folder does not exist", str(args.db.parent))
    if args.style_root is not None and not args.style_root.is_dir():
        raise InputError("--style-root must be an existing folder", str(args.style_root))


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
    )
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
    )
    try:
        app = create_app(config)
    except sqlite3.Error as exc:  # not a database, a read-only file or folder, a locked db
        raise InputError(f"cannot use this file as the job store: {exc}", str(args.db)) from exc
    print(f"cpscene serve: http://{args.host}:{args.port} (db {args.db}, "
          f"{'dask ' + args.scheduler if args.scheduler else f'{args.workers} local worker(s)'})",
          flush=True)
    uvicorn.run(app, host=args.host, port=args.port, log_level="warning")
    return 0
