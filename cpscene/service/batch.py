"""``solve_batch``: many solve requests, locally or on a Dask distributed cluster."""

from __future__ import annotations

from typing import Any

from cpscene.service.config import Limits
from cpscene.service.dispatch import run_job
from cpscene.service.request import RequestError, request_hash, validate_request


def solve_batch(
    requests: list[dict[str, Any]],
    scheduler: Any = None,
    *,
    limits: Limits | None = None,
    default_time_limit_s: float = 20.0,
) -> list[dict[str, Any]]:
    """Solve service-style request bodies; one dict per request, in order.

    ``scheduler``: None (run one after the other in this process), a ``tcp://HOST:PORT``
    address of a Dask scheduler, or a ``distributed.Client``. Each answer is
    ``{"index", "request_hash", "status", "result", "error", "incumbents", "elapsed_s"}``
    with status ``succeeded`` or ``failed`` (a refused request fails with its 4xx detail;
    a lost Dask task fails with the task error).
    """
    lim = limits or Limits()
    out: list[dict[str, Any]] = []
    todo: list[tuple[int, dict[str, Any]]] = []
    for i, body in enumerate(requests):
        entry: dict[str, Any] = {"index": i, "request_hash": request_hash(body), "status": "queued",
                                 "result": None, "error": None, "incumbents": [], "elapsed_s": 0.0}
        out.append(entry)
        try:
            todo.append((i, validate_request(body, lim, default_time_limit_s=default_time_limit_s)))
        except RequestError as exc:
            entry.update(status="failed", error=f"{exc.error}: {exc.detail}")
    if scheduler is None:
        for i, req in todo:
            out[i].update(run_job(req))
        return out
    from distributed import Client

    client = scheduler if isinstance(scheduler, Client) else Client(scheduler, timeout=30)
    try:
        futures = [(i, client.submit(run_job, req, pure=False)) for i, req in todo]
        for i, fut in futures:
            try:
                out[i].update(fut.result())
            except Exception as exc:  # noqa: BLE001 - a lost worker or a cancelled task
                out[i].update(status="failed", error=f"the Dask task failed: {type(exc).__name__}: {exc}")
    finally:
        if client is not scheduler:
            client.close()
    return out


__all__ = ["solve_batch"]
