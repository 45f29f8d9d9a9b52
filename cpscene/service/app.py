"""The HTTP API (FastAPI): ``create_app(config)``. See ``docs/service.md``."""

from __future__ import annotations

import asyncio
import json
import time
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response, StreamingResponse
from pydantic import BaseModel, Field
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException as StarletteHTTPException

from cpscene import __version__
from cpscene.errors import CpsceneError
from cpscene.log import logger
from cpscene.service.config import ServiceConfig
from cpscene.service.dispatch import Dispatcher, make_dispatcher
from cpscene.service.request import RequestError, request_hash, validate_request
from cpscene.service.store import TERMINAL, JobStore, iso

PREFIX = "/v1/solves"


# ------------------------------------------------------------------ OpenAPI documentation models
class StyleBody(BaseModel):
    sample: str | None = Field(None, description="a scikit-image sample photo, e.g. 'coffee'")
    image_base64: str | None = Field(None, description="an image file, base64")
    palette: list[list[float]] | None = Field(None, description="explicit [r, g, b] 0-255 colours")
    path: str | None = Field(None, description="an image under the server's --style-root")


class LimitsBody(BaseModel):
    time_limit_s: float | None = Field(None, gt=0, description="(0, max] seconds; default 20")
    workers: int | None = Field(None, ge=1)
    seed: int | None = None
    deterministic: bool | None = None
    det_time_limit: float | None = None
    rel_gap: float | None = None
    abs_gap: float | None = None
    mode: str | None = None
    presolve: bool | None = None
    log: bool | None = None
    hint: bool | None = None


class SolveBody(BaseModel):
    """Exactly one of house / problem; style, formulation and limits are optional."""

    house: dict[str, Any] | None = Field(None, description="a house (cpscene or AI2-THOR schema)")
    problem: dict[str, Any] | None = Field(None, description="a prepared Problem (to_json_dict)")
    style: StyleBody | None = Field(None, description="exactly one key")
    formulation: str | dict[str, Any] | None = Field(None, description="a name or a table")
    limits: LimitsBody | None = None


class JobCreated(BaseModel):
    id: str
    status: str
    created_at: str
    request_hash: str


class ErrorBody(BaseModel):
    error: str
    detail: str


_ERRORS: dict[int | str, dict[str, Any]] = {
    code: {"model": ErrorBody} for code in (400, 404, 409, 413, 422, 429)
}


def _error(status: int, error: str, detail: str, headers: dict[str, str] | None = None) -> JSONResponse:
    return JSONResponse({"error": error, "detail": detail}, status_code=status, headers=headers)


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
            "plan_svg": f"{PREFIX}/{jid}/plan.svg",
            "scene_glb": f"{PREFIX}/{jid}/scene.glb",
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


def _export_subject(fn: Any, request: dict[str, Any], prepared: dict[str, Any] | None) -> Any:
    """The first argument of an exporter: a House if it asks for ``house``, else the Problem
    (from the request, or the prepared problem the solve of a house request stored)."""
    import inspect

    from cpscene.service.request import load_problem

    try:
        first = next(iter(inspect.signature(fn).parameters))
    except (StopIteration, TypeError, ValueError):
        first = "problem"
    if first == "house":
        if "house" not in request:
            raise RequestError(404, "export_unavailable", "this exporter needs a house request")
        from cpscene.house import parse_house

        return parse_house(request["house"])
    if "problem" in request:
        return load_problem(request["problem"])
    if prepared is not None:
        return load_problem(prepared)
    raise RequestError(404, "export_unavailable",
                       "the result does not carry the prepared problem the exporter needs")


def create_app(config: ServiceConfig | None = None, *, start_dispatcher: bool = True) -> FastAPI:
    cfg = config or ServiceConfig()
    store = JobStore(cfg.db_path)
    state: dict[str, Dispatcher] = {}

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
                await run_in_threadpool(state["dispatcher"].stop)

    app = FastAPI(
        title="cpscene solver service",
        version=__version__,
        description="Exact, certified style-compatible scene synthesis as asynchronous jobs.",
        lifespan=lifespan,
    )
    app.state.store = store
    app.state.config = cfg

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        return _error(exc.status_code, "http_error", str(exc.detail))

    @app.exception_handler(RequestValidationError)
    async def validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
        return _error(422, "invalid_parameter", "; ".join(
            f"{'.'.join(str(p) for p in e.get('loc', ()))}: {e.get('msg')}" for e in exc.errors()))

    def wake() -> None:
        if "dispatcher" in state:
            state["dispatcher"].wake()

    @app.post(
        PREFIX,
        status_code=202,
        response_model=JobCreated,
        responses=_ERRORS,
        openapi_extra={"requestBody": {"required": True, "content": {"application/json": {
            "schema": SolveBody.model_json_schema(ref_template="#/components/schemas/{model}")}}}},
        summary="Submit a solve (honours Idempotency-Key)",
    )
    async def submit(request: Request) -> Response:
        lim = cfg.limits
        length = request.headers.get("content-length")
        if length is not None and length.isdigit() and int(length) > lim.max_request_bytes:
            return _error(413, "request_too_large",
                          f"the body has {length} bytes; the limit is {lim.max_request_bytes} bytes")
        chunks: list[bytes] = []
        size = 0
        async for chunk in request.stream():
            size += len(chunk)
            if size > lim.max_request_bytes:
                return _error(413, "request_too_large",
                              f"the body exceeds the limit of {lim.max_request_bytes} bytes")
            chunks.append(chunk)
        raw = b"".join(chunks)
        try:
            body = json.loads(raw.decode("utf-8"))
        except UnicodeDecodeError:
            return _error(400, "malformed_json", "the body is not UTF-8")
        except json.JSONDecodeError as exc:
            return _error(400, "malformed_json",
                          f"not valid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}")
        key = request.headers.get("idempotency-key")
        if key is not None and not 1 <= len(key) <= 255:
            return _error(400, "invalid_idempotency_key", "Idempotency-Key must have 1-255 characters")
        try:
            req = await run_in_threadpool(
                validate_request, body, lim,
                default_time_limit_s=cfg.default_time_limit_s, style_root=cfg.style_root,
            )
            h = request_hash(body)
            job, replayed = await run_in_threadpool(store.create_job, req, h, key, lim.max_queue)
        except RequestError as exc:
            headers = {"Retry-After": "5"} if exc.status == 429 else None
            return _error(exc.status, exc.error, exc.detail, headers)
        wake()
        headers = {"Location": f"{PREFIX}/{job['id']}"}
        if replayed:
            headers["Idempotent-Replayed"] = "true"
        return JSONResponse(
            {"id": job["id"], "status": "queued", "created_at": iso(job["created_at"]),
             "request_hash": job["request_hash"]},
            status_code=202, headers=headers,
        )

    @app.get(PREFIX, summary="List jobs, newest first (paged)")
    async def list_jobs(limit: int = 20, offset: int = 0) -> Response:
        if not 1 <= limit <= 200 or offset < 0:
            return _error(422, "invalid_parameter", "limit must be in [1, 200] and offset >= 0")
        rows, total = await run_in_threadpool(store.list_jobs, limit, offset)
        items = [job_view(store, r, full=False) for r in rows]
        nxt = offset + limit if offset + limit < total else None
        return JSONResponse({"items": items, "total": total, "limit": limit, "offset": offset,
                             "next_offset": nxt})

    async def _job_or_404(job_id: str) -> dict[str, Any] | JSONResponse:
        job = await run_in_threadpool(store.get, job_id)
        if job is None:
            return _error(404, "not_found", f"no job {job_id!r} (never created, or deleted)")
        return job

    @app.get(PREFIX + "/{job_id}", responses=_ERRORS, summary="Status, progress and result")
    async def get_job(job_id: str) -> Response:
        job = await _job_or_404(job_id)
        if isinstance(job, JSONResponse):
            return job
        return JSONResponse(await run_in_threadpool(job_view, store, job))

    @app.post(PREFIX + "/{job_id}/cancel", responses=_ERRORS,
              summary="Best-effort cancel; the job ends cancelled and keeps its best incumbent")
    async def cancel(job_id: str) -> Response:
        job = await run_in_threadpool(store.cancel, job_id)
        if job is None:
            return _error(404, "not_found", f"no job {job_id!r}")
        wake()
        return JSONResponse(await run_in_threadpool(job_view, store, job), status_code=202)

    @app.delete(PREFIX + "/{job_id}", responses=_ERRORS,
                summary="Discard a job and its data (a running solve is stopped)")
    async def delete(job_id: str) -> Response:
        ok = await run_in_threadpool(store.delete, job_id)
        if not ok:
            return _error(404, "not_found", f"no job {job_id!r}")
        wake()
        return Response(status_code=204)

    @app.get(PREFIX + "/{job_id}/events", responses=_ERRORS,
             summary="Verified incumbents as server-sent events (replay, then live)")
    async def events(job_id: str, request: Request, after: int | None = None) -> Response:
        job = await _job_or_404(job_id)
        if isinstance(job, JSONResponse):
            return job
        last = request.headers.get("last-event-id")
        start = after if after is not None else (int(last) if last and last.isdigit() else 0)

        async def stream() -> AsyncIterator[bytes]:
            seq = start
            last_beat = time.monotonic()
            yield b"retry: 1000\n\n"
            while True:
                incs = await run_in_threadpool(store.incumbents_after, job_id, seq)
                for inc in incs:
                    seq = inc["seq"]
                    yield (f"id: {seq}\nevent: incumbent\ndata: {json.dumps(inc)}\n\n").encode()
                if incs:
                    continue
                cur = await run_in_threadpool(store.get, job_id)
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

    async def _export(job_id: str, kind: str) -> Response:
        job = await _job_or_404(job_id)
        if isinstance(job, JSONResponse):
            return job
        import importlib

        try:
            export_mod: Any = importlib.import_module("cpscene.export")
        except ImportError:
            export_mod = None
        fname = "plan_svg" if kind == "svg" else "scene_glb"
        fn = getattr(export_mod, fname, None) if export_mod is not None else None
        if fn is None:
            return _error(404, "export_unavailable",
                          f"cpscene.export.{fname} is not available in this installation")
        if not job["result_json"]:
            return _error(409, "not_ready", f"the job is {job['status']}; no result to export yet")
        result = json.loads(job["result_json"])
        try:
            prepared = json.loads(job["problem_json"]) if job.get("problem_json") else None
            subject = _export_subject(fn, json.loads(job["request_json"]), prepared)
        except RequestError as exc:
            return _error(exc.status, exc.error, exc.detail)
        try:
            data = await run_in_threadpool(fn, subject, result)
        except CpsceneError as exc:
            return _error(409, "export_failed", str(exc))
        except Exception as exc:  # noqa: BLE001
            logger.exception("export failed")
            return _error(500, "export_failed", f"{type(exc).__name__}: {exc}")
        if isinstance(data, str):
            data = data.encode("utf-8")
        media = "image/svg+xml" if kind == "svg" else "model/gltf-binary"
        return Response(content=data, media_type=media)

    @app.get(PREFIX + "/{job_id}/plan.svg", responses=_ERRORS, summary="Floor plan (needs cpscene.export)")
    async def plan_svg(job_id: str) -> Response:
        return await _export(job_id, "svg")

    @app.get(PREFIX + "/{job_id}/scene.glb", responses=_ERRORS, summary="3-D scene (needs cpscene.export)")
    async def scene_glb(job_id: str) -> Response:
        return await _export(job_id, "glb")

    @app.get("/v1/health", summary="Liveness, engine and job counts")
    async def health() -> Response:
        counts = await run_in_threadpool(store.counts)
        disp = state.get("dispatcher")
        return JSONResponse({
            "status": "ok" if disp is None or disp.alive() else "degraded",
            "version": __version__,
            "engine": disp.engine if disp else None,
            "workers": cfg.workers,
            "in_flight": len(disp.running) if disp else 0,
            "jobs": counts,
            "limits": {k: getattr(cfg.limits, k) for k in cfg.limits.__dataclass_fields__},
        })

    return app


__all__ = ["create_app", "job_view"]
