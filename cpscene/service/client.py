"""A Python client of the solver service's HTTP API (``cpscene[service]``; httpx).

Every route of ``docs/service.md`` has one method; an answer that is not a success raises
:class:`ServiceError` with the server's ``ErrorBody`` (status, ``error`` code, ``detail``).
``wait`` polls until the job ends; ``events`` follows the server-sent event stream and resumes
after a dropped connection from the last event id it saw, as the protocol allows.

    from cpscene.service.client import ServiceClient
    with ServiceClient("http://127.0.0.1:8000") as svc:
        job = svc.submit(house=json.load(open("studio.json")), style={"sample": "coffee"},
                         limits={"time_limit_s": 20}, idempotency_key="studio-1")
        done = svc.wait(job)
        png = svc.export(job, "plan.png")
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from typing import Any

from cpscene.errors import CpsceneError, require_extra

PREFIX = "/v1/solves"
#: the exports a finished job offers (``GET /v1/solves/{id}/NAME``)
EXPORT_NAMES = ("scene.json", "plan.svg", "plan.png", "scene.glb")
#: the job states after which nothing changes
FINAL_STATES = frozenset({"succeeded", "failed", "cancelled"})


class ServiceError(CpsceneError):
    """An answer of the service that is not a success: its status and its ``ErrorBody``."""

    def __init__(self, status: int, error: str, detail: str, body: Any = None) -> None:
        super().__init__(f"HTTP {status} {error}: {detail}")
        self.status = status
        self.error = error
        self.detail = detail
        self.body = body


class ServiceClient:
    """One service at ``base_url`` (``http://host:port``), optionally with a bearer token."""

    def __init__(self, base_url: str, *, token: str | None = None, timeout_s: float = 30.0,
                 transport: Any = None) -> None:
        require_extra("httpx", "service", "cpscene.service.client")
        import httpx

        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self._http = httpx.Client(base_url=base_url.rstrip("/"), headers=headers, timeout=timeout_s,
                                  transport=transport)

    # the context manager closes the connection pool
    def __enter__(self) -> ServiceClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._http.close()

    def _check(self, response: Any, *ok: int) -> Any:
        if response.status_code in ok:
            return response
        try:
            body = response.json()
        except ValueError:
            body = None
        if isinstance(body, dict) and "error" in body:
            raise ServiceError(response.status_code, str(body["error"]), str(body.get("detail", "")), body)
        raise ServiceError(response.status_code, "http_error", response.text[:500] or response.reason_phrase, body)

    def submit(self, *, house: dict[str, Any] | None = None, problem: dict[str, Any] | None = None,
               style: dict[str, Any] | None = None, formulation: str | dict[str, Any] | None = None,
               limits: dict[str, Any] | None = None, idempotency_key: str | None = None) -> str:
        """Submit a solve (exactly one of ``house`` and ``problem``); return the job id."""
        if (house is None) == (problem is None):
            raise ValueError("give exactly one of house and problem")
        body: dict[str, Any] = {"house": house} if house is not None else {"problem": problem}
        for key, value in (("style", style), ("formulation", formulation), ("limits", limits)):
            if value is not None:
                body[key] = value
        headers = {"Content-Type": "application/json"}
        if idempotency_key is not None:
            headers["Idempotency-Key"] = idempotency_key
        r = self._check(self._http.post(PREFIX, content=json.dumps(body), headers=headers), 202)
        return str(r.json()["id"])

    def get(self, job_id: str) -> dict[str, Any]:
        """The job's view: status, progress, best incumbent, result when finished."""
        return dict(self._check(self._http.get(f"{PREFIX}/{job_id}"), 200).json())

    def list(self, *, limit: int = 20, offset: int = 0) -> dict[str, Any]:
        """One page of your jobs, newest first (``items``, ``total``, ``next_offset``)."""
        return dict(self._check(self._http.get(PREFIX, params={"limit": limit, "offset": offset}), 200).json())

    def cancel(self, job_id: str) -> dict[str, Any]:
        """Ask the job to stop, keeping its best incumbent (best effort; 202)."""
        return dict(self._check(self._http.post(f"{PREFIX}/{job_id}/cancel"), 202).json())

    def delete(self, job_id: str) -> None:
        """Discard the job and everything stored for it (204)."""
        self._check(self._http.delete(f"{PREFIX}/{job_id}"), 204)

    def health(self) -> dict[str, Any]:
        """The server's health document (200 healthy, 503 unhealthy: both returned)."""
        return dict(self._check(self._http.get("/v1/health"), 200, 503).json())

    def export(self, job_id: str, name: str) -> bytes:
        """One export of a finished job: ``scene.json``, ``plan.svg``, ``plan.png`` or ``scene.glb``."""
        if name not in EXPORT_NAMES:
            raise ValueError(f"unknown export {name!r}; one of {', '.join(EXPORT_NAMES)}")
        return bytes(self._check(self._http.get(f"{PREFIX}/{job_id}/{name}"), 200).content)

    def wait(self, job_id: str, *, timeout_s: float | None = None, poll_s: float = 0.5) -> dict[str, Any]:
        """Poll until the job is succeeded, failed or cancelled; return its view. ``TimeoutError``
        after ``timeout_s`` (the job keeps running)."""
        t0 = time.monotonic()
        while True:
            view = self.get(job_id)
            if view.get("status") in FINAL_STATES:
                return view
            if timeout_s is not None and time.monotonic() - t0 >= timeout_s:
                raise TimeoutError(f"job {job_id} is still {view.get('status')} after {timeout_s:g} s")
            time.sleep(poll_s)

    def events(self, job_id: str, *, after: int | None = None, reconnects: int = 3) -> Iterator[tuple[str, Any]]:
        """The job's server-sent events as ``(event, data)`` pairs, from the start (or after the
        incumbent ``after``) until ``end``. A dropped connection or a ``shutdown`` event reconnects
        up to ``reconnects`` times with ``Last-Event-ID``."""
        import httpx

        last = after
        tries = 0
        while True:
            headers = {"Last-Event-ID": str(last)} if last is not None else {}
            try:
                with self._http.stream("GET", f"{PREFIX}/{job_id}/events", headers=headers,
                                       timeout=httpx.Timeout(self._http.timeout.connect, read=None)) as r:
                    if r.status_code != 200:
                        r.read()
                        self._check(r, 200)
                    for event, data, ident in _parse_sse(r.iter_lines()):
                        if ident is not None:
                            last = ident
                        if event == "shutdown":
                            break
                        yield event, data
                        if event == "end":
                            return
            except httpx.TransportError:
                pass
            tries += 1
            if tries > reconnects:
                raise ServiceError(0, "stream_lost", f"the event stream of job {job_id} ended "
                                   f"without an end event after {reconnects} reconnects")
            time.sleep(min(0.2 * tries, 2.0))


def _parse_sse(lines: Iterator[str]) -> Iterator[tuple[str, Any, int | None]]:
    """Server-sent events (``event:``, ``data:``, ``id:`` fields; a blank line ends an event;
    ``data`` is JSON)."""
    event, ident = "message", None
    data: list[str] = []
    for raw in lines:
        line = raw.rstrip("\r")
        if not line:
            if data:
                yield event, json.loads("\n".join(data)), ident
            event, data, ident = "message", [], None
            continue
        if line.startswith(":"):
            continue
        field, _, value = line.partition(":")
        value = value[1:] if value.startswith(" ") else value
        if field == "event":
            event = value
        elif field == "data":
            data.append(value)
        elif field == "id" and value.isdigit():
            ident = int(value)
    if data:
        yield event, json.loads("\n".join(data)), ident
