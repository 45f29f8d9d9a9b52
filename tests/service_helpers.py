"""A real ``cpscene serve`` process on 127.0.0.1 for the service tests and the load script."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx

TESTS_DIR = Path(__file__).resolve().parent
FAKE = "service_fake_solver:solve"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Server:
    def __init__(self, db: Path, *args: str, fake: bool = False, port: int | None = None,
                 headers: dict[str, str] | None = None, log: Path | None = None) -> None:
        self.db = db
        #: the server's stdout and stderr go to this file (default: stdout discarded, stderr inherited)
        self.log = log
        #: sent with every request of the helpers (e.g. a bearer token)
        self.headers = dict(headers or {})
        self.args = list(args)
        self.fake = fake
        self.port = port or free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self, timeout: float = 20.0) -> Server:
        env = dict(os.environ)
        if self.fake:
            env["CPSCENE_SOLVE_FUNC"] = FAKE
            env["PYTHONPATH"] = os.pathsep.join([str(TESTS_DIR), env.get("PYTHONPATH", "")])
        extra = [] if "--grace" in self.args else ["--grace", "1"]
        cmd = [sys.executable, "-m", "cpscene.cli", "serve", "--host", "127.0.0.1",
               "--port", str(self.port), "--db", str(self.db), *extra, *self.args]
        err = open(self.log, "wb") if self.log is not None else None  # noqa: SIM115
        try:
            self.proc = subprocess.Popen(cmd, env=env, stdout=err or subprocess.DEVNULL, stderr=err)
        finally:
            if err is not None:
                err.close()
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited with {self.proc.returncode}")
            try:
                if httpx.get(self.base + "/v1/health", timeout=1).status_code in (200, 503):
                    return self
            except httpx.HTTPError:
                pass
            time.sleep(0.1)
        self.stop()
        raise RuntimeError("server did not come up")

    def kill(self) -> None:
        assert self.proc is not None
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=10)

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)

    # ------------------------------------------------------------ client helpers
    def post(self, body: Any, key: str | None = None, raw: bytes | None = None) -> httpx.Response:
        headers = {**self.headers, "Content-Type": "application/json"}
        if key is not None:
            headers["Idempotency-Key"] = key
        content = raw if raw is not None else json.dumps(body).encode()
        return httpx.post(self.base + "/v1/solves", content=content, headers=headers, timeout=30)

    def get(self, job_id: str) -> dict[str, Any]:
        r = httpx.get(f"{self.base}/v1/solves/{job_id}", headers=self.headers, timeout=10)
        r.raise_for_status()
        return r.json()  # type: ignore[no-any-return]

    def wait(self, job_id: str, timeout: float = 30.0, until: tuple[str, ...] = (
            "succeeded", "failed", "cancelled")) -> dict[str, Any]:
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            job = self.get(job_id)
            if job["status"] in until:
                return job
            time.sleep(0.1)
        raise TimeoutError(f"job {job_id} still {job['status']} after {timeout} s")

    def events(self, job_id: str, last_id: int | None = None, timeout: float = 30.0) -> list[dict[str, Any]]:
        """Read the SSE stream to its end: [{"id", "event", "data"}]."""
        headers = {**self.headers, **({"Last-Event-ID": str(last_id)} if last_id is not None else {})}
        out: list[dict[str, Any]] = []
        cur: dict[str, Any] = {}
        with httpx.stream("GET", f"{self.base}/v1/solves/{job_id}/events", headers=headers,
                          timeout=timeout) as r:
            r.raise_for_status()
            assert r.headers["content-type"].startswith("text/event-stream")
            for line in r.iter_lines():
                if not line:
                    if "event" in cur:
                        out.append(cur)
                        if cur["event"] == "end":
                            break
                    cur = {}
                    continue
                field, _, value = line.partition(": ")
                if field == "data":
                    cur["data"] = json.loads(value)
                elif field in ("id", "event"):
                    cur[field] = value
        return out
