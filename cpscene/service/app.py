"""The HTTP API (FastAPI): ``create_app(config)``. See ``docs/service.md``.

Every answer that is not a success is the JSON :class:`~cpscene.service.models.ErrorBody`
with a stable ``error`` code: refusals raise :class:`RequestError`, storage faults become
503 ``storage_unavailable``, and anything unexpected becomes 500 ``internal_error`` with an
id that the server log carries next to the traceback (no paths or addresses leave).
"""

from __future__ import annotations

import asyncio
import hashlib
import hmac
import json
import threading
import time
import uuid
from collections.abc import AsyncIterator, Awaitable, Callable
from contextlib import asynccontextmanager
from typing import Any

from fastapi import Depends, FastAPI, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.utils import get_openapi
from fastapi.responses import JSONResponse, Response, StreamingResponse
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException as StarletteHTTPException

from cpscene import __version__
from cpscene.errors import CpsceneError
from cpscene.log import logger
from cpscene.service.config import ServiceConfig
from cpscene.service.dispatch import Dispatcher, make_dispatcher
from cpscene.service.models import (
    ErrorBody,
    Health,
    JobCreated,
    JobList,
    JobView,
    component_schemas,
    request_model,
)
from cpscene.service.request import RequestError, parse_json, request_hash, validate_request
from cpscene.service.store import STORAGE_ERRORS, TERMINAL, JobStore, iso, storage_reason

PREFIX = "/v1/solves"
#: the exporters behind ``GET /v1/solves/{id}/NAME``: (function in cpscene.export, media type).
EXPORTS: dict[str, tuple[str, str]] = {
    "plan.svg": ("plan_svg", "image/svg+xml"),
    "plan.png": ("plan_png", "image/png"),
    "scene.json": ("scene_json", "application/json"),
    "scene.glb": ("scene_glb", "model/gltf-binary"),
}
_BINARY = {"type": "string", "format": "binary"}


def _errors(*codes: int) -> dict[int | str, dict[str, Any]]:
    return {code: {"model": ErrorBody, "description": _DESCRIPTIONS[code]} for code in codes}


_DESCRIPTIONS = {
    400: "malformed body, JSON too deep, duplicate keys, bad header or Host",
    401: "missing or unknown bearer token",
    404: "no such job (or not yours), or no such exporter",
    408: "the body was not received within the body timeout",
    409: "the job has no result yet, or the exporter refused it",
    413: "the body or the style image is too large",
    415: "Content-Type is not application/json",
    422: "a value is out of range, unknown, or malformed (the detail names the JSON path)",
    429: "the queue is full (Retry-After)",
    500: "internal error (error_id is in the server log)",
    503: "the job store is unavailable, or the server is shutting down (Retry-After)",
    507: "the job store's quota is used up",
}


def _error(status: int, error: str, detail: str, headers: dict[str, str] | None = None,
           error_id: str | None = None) -> JSONResponse:
    body: dict[str, Any] = {"error": error, "detail": detail}
    if error_id is not None:
        body["error_id"] = error_id
    return JSONResponse(body, status_code=status, headers=headers)


def job_view(store: JobStore, job: dict[str, Any], *, full: bool = True) -> dict[str, Any]:
    jid = job["id"]
    out: dict[str, Any] = {
        "id": jid,
        "status": job["status"],
        "created_at": iso(job["created_at"]),
        "started_at": iso(job["started_at"]),
        "finished_at": iso(job["finished_at"]),
        "request_hash": job["request_hash"],
        "attempts": job["attempts"],
        "resumed": job["resumed"],
        "cancel_requested": bool(job["cancel_requested"]),
        "attempt_log": json.loads(job.get("attempt_log") or "[]"),
        "progress": {
            "incumbents": job["incumbents"],
            "best_g_exact": job["best_g"],
            "certified_lower_bound": job["lower_bound"],
            "gap_abs": job["gap_abs"],
            "gap_rel": job["gap_rel"],
            "elapsed_s": job["elapsed_s"],
        },
        "links": {
            "self": f"{PREFIX}/{jid}",
            "events": f"{PREFIX}/{jid}/events",
            "cancel": f"{PREFIX}/{jid}/cancel",
            **{name.replace(".", "_"): f"{PREFIX}/{jid}/{name}" for name in EXPORTS},
        },
    }
    if job["error"]:
        out["error"] = job["error"]
    if full:
        best = store.best_incumbent(job)
        if best is not None:
            out["incumbent"] = best
        if job["result_json"]:
            out["result"] = json.loads(job["result_json"])
    return out


def _export_subject(request: dict[str, Any], prepared: dict[str, Any] | None) -> Any:
    """The prepared Problem an exporter takes: the request's, or the one the solve of a house
    request stored next to its result."""
    from cpscene.service.request import load_problem

    if "problem" in request:
        return load_problem(request["problem"])
    if prepared is not None:
        return load_problem(prepared)
    raise RequestError(404, "export_unavailable",
                       "the result does not carry the prepared problem the exporter needs")


def client_id(token: str) -> tuple[str, str]:
    """(sha256 hex digest, client id) of a bearer token; jobs are owned by the client id."""
    digest = hashlib.sha256(token.encode("utf-8")).hexdigest()
    return digest, digest[:16]


class Guard:
    """Pure ASGI wrapper: refuses a Host header that is not allowed (DNS rebinding) and turns
    any exception that escapes the app into a JSON 500 with an error id (the connection is
    kept; nothing but the id leaves)."""

    def __init__(self, app: Any, allowed_hosts: frozenset[str]) -> None:
        self.app = app
        self.allowed = allowed_hosts

    async def __call__(self, scope: dict[str, Any], receive: Callable[[], Awaitable[Any]],
                       send: Callable[[Any], Awaitable[None]]) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        if self.allowed:
            host = ""
            for k, v in scope.get("headers") or ():
                if k == b"host":
                    host = v.decode("latin-1")
            name = host.rsplit(":", 1)[0] if not host.endswith("]") else host
            name = name.strip("[]").lower()
            if name not in self.allowed:
                await _error(400, "host_not_allowed",
                             f"the Host header {host[:80]!r} is not one this server answers to "
                             "(see --allowed-host)")(scope, receive, send)
                return
        started = False

        async def tracking_send(message: Any) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, receive, tracking_send)
        except Exception:  # noqa: BLE001 - the answer must stay JSON, the connection alive
            eid = uuid.uuid4().hex[:12]
            logger.exception("internal error %s on %s %s", eid, scope.get("method"), scope.get("path"))
            if not started:
                await _error(500, "internal_error", f"internal error; the server log has id {eid}",
                             error_id=eid)(scope, receive, send)


def create_app(config: ServiceConfig | None = None, *, start_dispatcher: bool = True) -> FastAPI:
    cfg = config or ServiceConfig()
    store = JobStore(cfg.db_path, busy_timeout_s=cfg.busy_timeout_s)
    state: dict[str, Dispatcher] = {}
    draining = threading.Event()
    body_model = request_model(cfg.limits)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        if start_dispatcher:
            disp = make_dispatcher(store, cfg)
            disp.start()
            state["dispatcher"] = disp
        try:
            yield
        finally:
            if "dispatcher" in state:
                await run_in_threadpool(state["dispatcher"].stop, cfg.shutdown_grace_s)

    # no /docs or /redoc: both load their assets from a CDN, which is blank offline and
    # a third-party dependency of the page; /openapi.json loads into any viewer
    app = FastAPI(
        title="cpscene solver service",
        version=__version__,
        description="Exact, certified style-compatible scene synthesis as asynchronous jobs. "
        "Errors are ErrorBody; see docs/service.md for every code.",
        lifespan=lifespan,
        docs_url=None,
        redoc_url=None,
    )
    app.state.store = store
    app.state.config = cfg

    def begin_shutdown() -> None:
        """SIGTERM: refuse new jobs, end event streams, start no queued job."""
        draining.set()
        if "dispatcher" in state:
            state["dispatcher"].drain()

    app.state.begin_shutdown = begin_shutdown

    @app.exception_handler(RequestError)
    async def request_error(request: Request, exc: RequestError) -> JSONResponse:
        headers = dict(exc.headers or {})
        if exc.status in (429, 503) and "Retry-After" not in headers:
            headers["Retry-After"] = "5"
        return _error(exc.status, exc.error, exc.detail, headers or None)

    for exc_type in STORAGE_ERRORS:
        @app.exception_handler(exc_type)
        async def storage_error(request: Request, exc: Exception) -> JSONResponse:
            logger.error("job store fault on %s %s: %s", request.method, request.url.path, exc)
            return _error(503, "storage_unavailable", storage_reason(exc) + "; retry later",
                          {"Retry-After": "5"})

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        code = {404: "not_found", 405: "method_not_allowed"}.get(exc.status_code, "http_error")
        return _error(exc.status_code, code, str(exc.detail))

    @app.exception_handler(RequestValidationError)
    async def validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
        return _error(422, "invalid_parameter", "; ".join(
            f"{'.'.join(str(p) for p in e.get('loc', ()))}: {e.get('msg')}" for e in exc.errors()))

    bearer = HTTPBearer(auto_error=False, description="a token of the server's --token-file")

    def auth(cred: HTTPAuthorizationCredentials | None = Depends(bearer)) -> str:  # noqa: B008
        """The client id of the request's bearer token ('' when authentication is off)."""
        if not cfg.token_digests:
            return ""
        if cred is not None and cred.scheme.lower() == "bearer":
            digest, cid = client_id(cred.credentials)
            if any(hmac.compare_digest(digest, d) for d in cfg.token_digests):
                return cid
        raise RequestError(401, "unauthorized", "send Authorization: Bearer TOKEN with a token "
                           "of the server's --token-file", {"WWW-Authenticate": "Bearer"})

    def wake() -> None:
        if "dispatcher" in state:
            state["dispatcher"].wake()

    async def read_body(request: Request) -> bytes:
        lim = cfg.limits
        ctype = request.headers.get("content-type", "")
        if ctype.split(";")[0].strip().lower() != "application/json":
            raise RequestError(415, "unsupported_media_type",
                               f"Content-Type must be application/json, got {ctype[:60]!r}")
        length = request.headers.get("content-length")
        if length is not None and length.isdigit() and int(length) > lim.max_request_bytes:
            raise RequestError(413, "request_too_large",
                               f"the body has {length} bytes; the limit is {lim.max_request_bytes} bytes")
        chunks: list[bytes] = []
        size = 0
        try:
            async with asyncio.timeout(cfg.body_timeout_s):
                async for chunk in request.stream():
                    size += len(chunk)
                    if size > lim.max_request_bytes:
                        raise RequestError(413, "request_too_large",
                                           f"the body exceeds the limit of {lim.max_request_bytes} bytes")
                    chunks.append(chunk)
        except TimeoutError as exc:
            raise RequestError(408, "body_timeout", f"the body was not received within "
                               f"{cfg.body_timeout_s:g} s", {"Connection": "close"}) from exc
        return b"".join(chunks)

    @app.post(
        PREFIX,
        status_code=202,
        response_model=JobCreated,
        responses=_errors(400, 401, 408, 413, 415, 422, 429, 500, 503, 507),
        openapi_extra={"requestBody": {"required": True, "content": {"application/json": {
            "schema": {"$ref": "#/components/schemas/SolveBody"}}}},
            "parameters": [{"name": "Idempotency-Key", "in": "header", "required": False,
                            "schema": {"type": "string", "minLength": 1, "maxLength": 255},
                            "description": "same key and body within the TTL: the same job"}]},
        summary="Submit a solve (honours Idempotency-Key)",
    )
    async def submit(request: Request, client: str = Depends(auth)) -> Response:
        if draining.is_set():
            raise RequestError(503, "shutting_down", "the server is shutting down; retry on another "
                               "instance or later")
        raw = await read_body(request)
        body = parse_json(raw, cfg.limits)
        key = request.headers.get("idempotency-key")
        if key is not None and not 1 <= len(key) <= 255:
            raise RequestError(400, "invalid_idempotency_key", "Idempotency-Key must have 1-255 characters")
        req = await run_in_threadpool(
            validate_request, body, cfg.limits,
            default_time_limit_s=cfg.default_time_limit_s, style_root=cfg.style_root,
        )
        h = request_hash(body)
        job, replayed = await run_in_threadpool(
            lambda: store.create_job(req, h, key, cfg.limits.max_queue, client=client,
                                     idempotency_ttl_s=cfg.idempotency_ttl_s,
                                     max_store_bytes=cfg.limits.max_store_bytes))
        wake()
        headers = {"Location": f"{PREFIX}/{job['id']}"}
        if replayed:
            headers["Idempotent-Replayed"] = "true"
        return JSONResponse(
            {"id": job["id"], "status": job["status"] if replayed else "queued",
             "created_at": iso(job["created_at"]), "request_hash": job["request_hash"]},
            status_code=202, headers=headers,
        )

    @app.get(PREFIX, summary="List your jobs, newest first (paged)", response_model=JobList,
             responses=_errors(401, 422, 500, 503))
    async def list_jobs(limit: int = Query(20, ge=1, le=200),
                        offset: int = Query(0, ge=0, le=2**53),
                        client: str = Depends(auth)) -> Response:
        rows, total = await run_in_threadpool(store.list_jobs, limit, offset,
                                              client if cfg.token_digests else None)
        items = [job_view(store, r, full=False) for r in rows]
        nxt = offset + limit if offset + limit < total else None
        return JSONResponse({"items": items, "total": total, "limit": limit, "offset": offset,
                             "next_offset": nxt})

    def owner(client: str) -> str | None:
        return client if cfg.token_digests else None

    async def job_or_404(job_id: str, client: str) -> dict[str, Any]:
        job = await run_in_threadpool(store.get, job_id, owner(client))
        if job is None:
            raise RequestError(404, "not_found", f"no job {job_id[:64]!r} (never created, deleted, "
                               "expired, or not yours)")
        return job

    @app.get(PREFIX + "/{job_id}", response_model=JobView, responses=_errors(401, 404, 422, 500, 503),
             summary="Status, progress and result")
    async def get_job(job_id: str, client: str = Depends(auth)) -> Response:
        job = await job_or_404(job_id, client)
        return JSONResponse(await run_in_threadpool(job_view, store, job))

    @app.post(PREFIX + "/{job_id}/cancel", status_code=202, response_model=JobView,
              responses=_errors(401, 404, 422, 500, 503),
              summary="Best-effort cancel; the job ends cancelled and keeps its best incumbent")
    async def cancel(job_id: str, client: str = Depends(auth)) -> Response:
        job = await run_in_threadpool(store.cancel, job_id, owner(client))
        if job is None:
            raise RequestError(404, "not_found", f"no job {job_id[:64]!r}")
        wake()
        return JSONResponse(await run_in_threadpool(job_view, store, job), status_code=202)

    @app.delete(PREFIX + "/{job_id}", status_code=204, response_class=Response,
                responses=_errors(401, 404, 422, 500, 503),
                summary="Discard a job and its data (a running solve is stopped)")
    async def delete(job_id: str, client: str = Depends(auth)) -> Response:
        ok = await run_in_threadpool(store.delete, job_id, owner(client))
        if not ok:
            raise RequestError(404, "not_found", f"no job {job_id[:64]!r}")
        wake()
        return Response(status_code=204)

    @app.get(PREFIX + "/{job_id}/events", response_class=StreamingResponse,
             responses={200: {"description": "events `incumbent` (id = seq, data = incumbent JSON), "
                              "then one `end` (data: status, incumbents, best_g_exact, error), or "
                              "`shutdown` when the server stops (reconnect with Last-Event-ID)",
                              "content": {"text/event-stream": {"schema": {"type": "string"}}}},
                        **_errors(401, 404, 422, 500, 503)},
             summary="Verified incumbents as server-sent events (replay, then live)")
    async def events(job_id: str, request: Request, after: int | None = Query(None, ge=0, le=2**53),
                     client: str = Depends(auth)) -> Response:
        await job_or_404(job_id, client)
        last = request.headers.get("last-event-id")
        start = after if after is not None else (int(last) if last and last.isdigit() and len(last) < 16 else 0)

        async def stream() -> AsyncIterator[bytes]:
            seq = start
            last_beat = time.monotonic()
            yield b"retry: 1000\n\n"
            while True:
                if draining.is_set():
                    yield (b'event: shutdown\ndata: {"reason": "the server is shutting down; '
                           b'reconnect with Last-Event-ID"}\n\n')
                    return
                try:
                    incs = await run_in_threadpool(store.incumbents_after, job_id, seq)
                    cur = None if incs else await run_in_threadpool(store.get, job_id)
                except STORAGE_ERRORS as exc:
                    logger.warning("event stream of %s: %s", job_id, exc)
                    await asyncio.sleep(1.0)
                    continue
                for inc in incs:
                    seq = inc["seq"]
                    yield (f"id: {seq}\nevent: incumbent\ndata: {json.dumps(inc)}\n\n").encode()
                if incs:
                    continue
                if cur is None:
                    yield b'event: end\ndata: {"status": "deleted"}\n\n'
                    return
                if cur["status"] in TERMINAL:
                    more = await run_in_threadpool(store.incumbents_after, job_id, seq)
                    if more:
                        continue
                    end = {"status": cur["status"], "incumbents": cur["incumbents"],
                           "best_g_exact": cur["best_g"], "error": cur["error"]}
                    yield f"event: end\ndata: {json.dumps(end)}\n\n".encode()
                    return
                if await request.is_disconnected():
                    return
                if time.monotonic() - last_beat > 15:
                    last_beat = time.monotonic()
                    yield b": keep-alive\n\n"
                await asyncio.sleep(0.2)

        return StreamingResponse(stream(), media_type="text/event-stream",
                                 headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})

    def add_export(name: str, fname: str, media: str) -> None:
        schema: dict[str, Any] = {"type": "object", "description": "the scene document of "
                                  "cpscene/export/scene.schema.json"} if media == "application/json" else _BINARY

        @app.get(f"{PREFIX}/{{job_id}}/{name}", response_class=Response, name=fname,
                 responses={200: {"description": f"{name} of the job's result",
                                  "content": {media: {"schema": schema}}},
                            **_errors(401, 404, 409, 422, 500, 503)},
                 summary=f"{name} of the result (cpscene.export.{fname})")
        async def export(job_id: str, client: str = Depends(auth)) -> Response:
            job = await job_or_404(job_id, client)
            import cpscene.export as export_mod

            fn = getattr(export_mod, fname)
            if not job["result_json"]:
                raise RequestError(409, "not_ready", f"the job is {job['status']}; no result to export yet")
            result = json.loads(job["result_json"])
            prepared = json.loads(job["problem_json"]) if job.get("problem_json") else None
            subject = _export_subject(json.loads(job["request_json"]), prepared)
            try:
                data = await run_in_threadpool(fn, subject, result)
            except CpsceneError as exc:
                raise RequestError(409, "export_failed", str(exc)) from exc
            if isinstance(data, str):
                data = data.encode("utf-8")
            return Response(content=data, media_type=media)

    for name, (fname, media) in EXPORTS.items():
        add_export(name, fname, media)

    @app.get("/v1/health", response_model=Health, responses={503: {
        "model": Health, "description": "unhealthy: the dispatcher or the job store fails"}},
        summary="Liveness: dispatcher, job store writability, engine and job counts")
    async def health() -> Response:
        reasons: list[str] = []
        disp = state.get("dispatcher")
        writable = True
        try:
            await run_in_threadpool(store.probe)
            counts = await run_in_threadpool(store.counts)
        except STORAGE_ERRORS as exc:
            writable = False
            reasons.append(storage_reason(exc))
            counts = {}
        if disp is not None:
            reasons += disp.problems()
        if draining.is_set():
            reasons.append("the server is shutting down")
        return JSONResponse({
            "status": "unhealthy" if reasons else "ok",
            "reasons": reasons,
            "version": __version__,
            "engine": disp.engine if disp else None,
            "workers": cfg.workers,
            "in_flight": len(disp.running) if disp else 0,
            "draining": draining.is_set(),
            "db_writable": writable,
            "last_tick_at": iso(disp.last_ok_tick) if disp and disp.last_ok_tick else None,
            "jobs": counts,
            "limits": {k: getattr(cfg.limits, k) for k in cfg.limits.__dataclass_fields__},
        }, status_code=503 if reasons else 200)

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            doc = get_openapi(title=app.title, version=app.version, description=app.description,
                              routes=app.routes)
            doc.setdefault("components", {}).setdefault("schemas", {}).update(
                component_schemas(body_model))
            app.openapi_schema = doc
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
    if cfg.cors_origins:
        from fastapi.middleware.cors import CORSMiddleware

        app.add_middleware(CORSMiddleware, allow_origins=list(cfg.cors_origins),
                           allow_methods=["GET", "POST", "DELETE"],
                           allow_headers=["Authorization", "Content-Type", "Idempotency-Key",
                                          "Last-Event-ID"])
    app.add_middleware(Guard, allowed_hosts=cfg.allowed_hosts)
    return app


__all__ = ["EXPORTS", "Guard", "client_id", "create_app", "job_view"]
