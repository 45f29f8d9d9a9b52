"""The service under faults and hostile input (issue #17): a real ``cpscene serve`` on 127.0.0.1
with the stand-in solver (tests/service_fake_solver.py), short timeouts, bounded waits."""

from __future__ import annotations

import base64
import io
import json
import os
import signal
import socket
import sqlite3
import struct
import subprocess
import threading
import time
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from service_helpers import Server

from cpscene.synthetic import random_problem


def problem(seed: int = 0, name: str | None = None, n_rooms: int = 1) -> dict[str, Any]:
    d = random_problem(seed, n_rooms, n_categories=2, n_instances=2, n_finishes=2).to_json_dict()
    if name is not None:
        d["name"] = name
    return d


def worker_pid(db: Path, job_id: str) -> int:
    with sqlite3.connect(db) as c:
        worker = c.execute("SELECT worker FROM jobs WHERE id=?", (job_id,)).fetchone()[0]
    return int(worker.split(":")[1])


def wait_for(pred: Any, timeout: float, what: str) -> Any:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        got = pred()
        if got:
            return got
        time.sleep(0.05)
    raise AssertionError(f"{what} not within {timeout} s")


@pytest.fixture(scope="module")
def srv(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    db = tmp_path_factory.mktemp("faults") / "jobs.sqlite"
    s = Server(db, "--workers", "1", "--kill-grace", "2", "--term-grace", "0.5",
               "--max-request-mb", "2", "--max-rooms", "5", "--header-timeout", "1",
               "--body-timeout", "1", "--db-timeout", "0.5", "--lease", "3", fake=True).start()
    yield s
    s.stop()


# ------------------------------------------------------------------ 1. storage faults
def test_db_lock_does_not_stop_the_dispatcher(srv: Server) -> None:
    """A write lock held by another process while a job finishes: health turns 503 naming the
    lock, a POST gets a JSON 503, the job is not killed for its deadline, and after the lock
    the finished job and a later one both succeed."""
    jid = srv.post({"problem": problem(1), "limits": {"time_limit_s": 0.6}}).json()["id"]
    srv.wait(jid, until=("running",))
    lock = sqlite3.connect(srv.db, isolation_level=None)
    lock.execute("BEGIN IMMEDIATE")
    try:
        time.sleep(3.5)  # the solve ends (0.6 s) and its deadline (0.6 + 2 s grace) passes
        h = httpx.get(srv.base + "/v1/health", timeout=10)
        assert h.status_code == 503, h.text
        assert h.json()["db_writable"] is False
        assert any("locked" in r for r in h.json()["reasons"])
        r = srv.post({"problem": problem(2), "limits": {"time_limit_s": 0.3}})
        assert r.status_code == 503 and r.json()["error"] == "storage_unavailable"
        assert "locked" in r.json()["detail"] and r.headers["retry-after"]
    finally:
        lock.execute("ROLLBACK")
        lock.close()
    job = srv.wait(jid, timeout=15)
    assert job["status"] == "succeeded", job.get("error")
    later = srv.post({"problem": problem(3), "limits": {"time_limit_s": 0.3}}).json()["id"]
    assert srv.wait(later, timeout=15)["status"] == "succeeded"
    wait_for(lambda: httpx.get(srv.base + "/v1/health").status_code == 200, 10, "healthy again")


def test_immutable_db_does_not_stop_the_dispatcher(srv: Server) -> None:
    """``chattr +i`` on the job store while a job finishes (needs root and chattr)."""
    jid = srv.post({"problem": problem(4), "limits": {"time_limit_s": 0.6}}).json()["id"]
    srv.wait(jid, until=("running",))
    if subprocess.run(["chattr", "+i", str(srv.db)], capture_output=True).returncode != 0:
        srv.wait(jid)
        pytest.skip("chattr +i is not available here")
    try:
        time.sleep(2.0)
        h = httpx.get(srv.base + "/v1/health", timeout=10)
        assert h.status_code == 503 and h.json()["db_writable"] is False, h.text
    finally:
        subprocess.run(["chattr", "-i", str(srv.db)], check=True)
    job = srv.wait(jid, timeout=15)
    assert job["status"] == "succeeded", job
    later = srv.post({"problem": problem(5), "limits": {"time_limit_s": 0.3}}).json()["id"]
    assert srv.wait(later, timeout=15)["status"] == "succeeded"


# ------------------------------------------------------------------ 2. leases
def test_two_servers_on_one_store_never_run_a_job_twice(tmp_path: Path) -> None:
    db = tmp_path / "jobs.sqlite"
    a = Server(db, "--lease", "1", fake=True).start()
    b = None
    try:
        jid = a.post({"problem": problem(6), "limits": {"time_limit_s": 2.5}}).json()["id"]
        a.wait(jid, until=("running",))
        b = Server(db, "--lease", "1", fake=True).start()  # its recover() must leave A's job alone
        ids = [(a if i % 2 else b).post({"problem": problem(10 + i),
                                         "limits": {"time_limit_s": 0.2}}).json()["id"]
               for i in range(4)]
        job = a.wait(jid, timeout=15)
        assert job["status"] == "succeeded"
        assert job["attempts"] == 1 and job["resumed"] == 0 and job["attempt_log"] == []
        for i in ids:
            done = b.wait(i, timeout=20)
            assert done["status"] == "succeeded" and done["attempts"] == 1
        # A dies with a job running: B takes it over (A's process is gone) and finishes it
        jid2 = a.post({"problem": problem(7), "limits": {"time_limit_s": 1.5}}).json()["id"]
        wait_for(lambda: (a.get(jid2)["status"] == "running"
                          and a.get(jid2)["progress"]["incumbents"] >= 1), 15, "A runs the job")
        with sqlite3.connect(db) as c:
            owner = c.execute("SELECT owner FROM jobs WHERE id=?", (jid2,)).fetchone()[0]
        if owner.split(":")[1] != str(a.proc.pid):  # type: ignore[union-attr]
            pytest.fail("the job ran on B")
        a.kill()
        job = b.wait(jid2, timeout=20)
        assert job["status"] == "succeeded" and job["attempts"] == 2 and job["resumed"] == 1
        assert "stopped" in job["attempt_log"][0]["reason"]
    finally:
        a.stop()
        if b is not None:
            b.stop()


# ------------------------------------------------------------------ 3. JSON, never a plain 500
def _png_header(w: int, h: int) -> bytes:
    """A PNG with only the header of a w x h image (PIL reads the size from it)."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"")) + chunk(b"IEND", b"")


def test_hostile_bodies_get_json_errors_on_a_live_connection(srv: Server) -> None:
    p = json.dumps(problem(8))
    cases = [
        (b"[" * 1000 + b"]" * 1000, 400, "json_too_deep"),
        (b'{"problem": ' + p.encode() + b', "style": {"image_base64": "'
         + base64.b64encode(_png_header(15000, 15000)) + b'"}}', 413, "image_too_large"),
        (b'{"problem": ' + p.encode() + b', "limits": {"seed": ' + b"9" * 5000 + b"}}", 400,
         "malformed_json"),
        (b'{"problem": ' + p.encode() + b', "limits": {"time_limit_s": 1e999}}', 400, "malformed_json"),
        (b'{"problem": ' + p.encode() + b', "limits": {"seed": NaN}}', 400, "malformed_json"),
    ]
    with httpx.Client(base_url=srv.base, timeout=20) as client:
        for raw, status, code in cases:
            r = client.post("/v1/solves", content=raw, headers={"Content-Type": "application/json"})
            assert r.status_code == status, (code, r.text)
            assert r.headers["content-type"] == "application/json"
            assert r.json()["error"] == code
        r = client.get("/v1/solves", params={"offset": 2**70})
        assert r.status_code == 422 and r.json()["error"] == "invalid_parameter"
        r = client.get("/v1/solves", params={"limit": 0})
        assert r.status_code == 422 and r.json()["error"] == "invalid_parameter"
        # the same connection still answers (no reset after an error)
        assert client.get("/v1/health").status_code == 200


# ------------------------------------------------------------------ 4. refused before queueing
def _image(fmt: str) -> str:
    from PIL import Image

    buf = io.BytesIO()
    Image.new("RGB", (8, 8), (10, 20, 30)).save(buf, format=fmt)
    return base64.b64encode(buf.getvalue()).decode()


EPS = base64.b64encode(b"%!PS-Adobe-3.0 EPSF-3.0\n%%BoundingBox: 0 0 8 8\nshowpage\n").decode()


@pytest.mark.parametrize(
    ("body", "status", "code", "needle"),
    [
        ({"limits": {"seed": 2**64}}, 422, "invalid_limits", "$.limits.seed"),
        ({"limits": {"seed": 2**31}}, 422, "invalid_limits", "$.limits.seed"),
        ({"limits": {"seed": -1}}, 422, "invalid_limits", "$.limits.seed"),
        ({"limits": {"workers": 9}}, 422, "invalid_limits", "$.limits.workers"),
        ({"limits": {"deterministic": 1}}, 422, "invalid_limits", "$.limits.deterministic"),
        ({"style": {"image_base64": EPS}}, 422, "invalid_style", "allowed format"),
        ({"style": {"image_base64": "GIF"}}, 422, "invalid_style", "allowed format"),
        ({"style": {"sample": "lbp_frontal_face"}}, 422, "invalid_style", "unknown sample"),
        ({"style": {"sample": "coffee", "palette": [[1, 2, 3]]}}, 422, "invalid_style", "exactly one"),
        ({"problem_extra": 1}, 422, "invalid_problem", "$.problem.rooms[0].colour: unknown key"),
        ({"house_sample": "lbp_frontal_face"}, 422, "invalid_style", "$.house.style: unknown sample"),
        ({"house_rooms": 12000}, 422, "too_many_rooms", "12000 rooms exceeds the limit of 5"),
    ],
)
def test_refused_before_a_job_exists(srv: Server, body: dict[str, Any], status: int, code: str,
                                     needle: str) -> None:
    req: dict[str, Any] = {"problem": problem(9)}
    for k, v in body.items():
        if k == "problem_extra":
            req["problem"]["rooms"][0]["colour"] = "red"
        elif k == "house_sample" or k == "house_rooms":
            n = 1 if k == "house_sample" else v
            rooms = [{"id": f"r{i}", "labels": ["bedroom"],
                      "polygon": [[i, 0], [i + 1, 0], [i + 1, 1], [i, 1]]} for i in range(n)]
            req = {"house": {"name": "h", "rooms": rooms}}
            if k == "house_sample":
                req["house"]["style"] = f"sample:{v}"
        elif k == "style" and v.get("image_base64") == "GIF":
            req["style"] = {"image_base64": _image("GIF")}
        else:
            req[k] = v
    before = httpx.get(srv.base + "/v1/health").json()["jobs"]
    t0 = time.monotonic()
    r = srv.post(req)
    assert time.monotonic() - t0 < 5  # refused before any geometry or solve
    assert r.status_code == status, r.text
    assert r.json()["error"] == code and needle in r.json()["detail"], r.json()
    assert httpx.get(srv.base + "/v1/health").json()["jobs"] == before


def test_duplicate_keys_and_content_type(srv: Server) -> None:
    raw = b'{"problem": ' + json.dumps(problem(10)).encode() + b', "limits": {"seed": 1, "seed": 2}}'
    r = srv.post(None, raw=raw)
    assert r.status_code == 400 and r.json()["error"] == "duplicate_key" and "'seed'" in r.json()["detail"]
    body = json.dumps({"problem": problem(10), "limits": {"time_limit_s": 0.2}})
    for ctype in ("text/plain", "application/x-www-form-urlencoded", None):
        headers = {"Content-Type": ctype} if ctype else {}
        r = httpx.post(srv.base + "/v1/solves", content=body.encode(), headers=headers)
        assert r.status_code == 415 and r.json()["error"] == "unsupported_media_type", ctype
    r = httpx.post(srv.base + "/v1/solves", content=body.encode(),
                   headers={"Content-Type": "application/json; charset=utf-8"})
    assert r.status_code == 202
    srv.wait(r.json()["id"])


# ------------------------------------------------------------------ 5. slow clients
def test_incomplete_headers_are_dropped(srv: Server) -> None:
    socks = []
    for _ in range(30):
        s = socket.create_connection(("127.0.0.1", srv.port), timeout=5)
        s.sendall(b"POST /v1/solves HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ")
        socks.append(s)
    t0 = time.monotonic()
    try:
        for s in socks:
            s.settimeout(max(0.1, 6 - (time.monotonic() - t0)))
            assert s.recv(100) == b""  # closed by the server (1 s header timeout)
    finally:
        for s in socks:
            s.close()
    assert time.monotonic() - t0 < 6
    assert httpx.get(srv.base + "/v1/health").status_code == 200


def test_trickled_body_times_out(srv: Server) -> None:
    s = socket.create_connection(("127.0.0.1", srv.port), timeout=10)
    try:
        s.sendall(b"POST /v1/solves HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                  b"Content-Length: 1000\r\n\r\n")
        t0 = time.monotonic()
        s.settimeout(0.25)
        got = b""
        while time.monotonic() - t0 < 8 and b"\r\n\r\n" not in got:
            try:
                s.sendall(b" ")
            except OSError:
                break
            try:
                chunk = s.recv(4096)
                if not chunk:
                    break
                got += chunk
            except TimeoutError:
                pass
        assert got.startswith(b"HTTP/1.1 408"), got[:200]
        assert time.monotonic() - t0 < 5
    finally:
        s.close()


# ------------------------------------------------------------------ 7. lifecycle
def test_killed_worker_is_retried(srv: Server) -> None:
    jid = srv.post({"problem": problem(11), "limits": {"time_limit_s": 1.0}}).json()["id"]
    wait_for(lambda: srv.get(jid)["progress"]["incumbents"] >= 1, 15, "a first incumbent")
    os.kill(worker_pid(srv.db, jid), signal.SIGKILL)  # as the OOM killer would
    job = srv.wait(jid, timeout=20)
    assert job["status"] == "succeeded" and job["attempts"] == 2
    assert len(job["attempt_log"]) == 1 and "signal 9" in job["attempt_log"][0]["reason"]
    assert job["incumbent"]["attempt"] == 2


def test_errors_carry_no_paths_or_addresses(srv: Server) -> None:
    r = srv.post({"problem": problem(12, name="refuse-style"), "style": {"image_base64": _image("PNG")}})
    job = srv.wait(r.json()["id"], timeout=15)
    assert job["status"] == "failed" and "cannot decode image" in job["error"]
    assert "cpscene-job-" not in job["error"] and "/tmp" not in job["error"], job["error"]
    r = srv.post({"problem": problem(13, name="internal")})
    job = srv.wait(r.json()["id"], timeout=15)
    assert job["status"] == "failed" and "server log id" in job["error"]
    assert "0x" not in job["error"], job["error"]


def test_sigterm_drains(tmp_path: Path) -> None:
    db = tmp_path / "jobs.sqlite"
    s = Server(db, "--grace", "1", "--cancel-grace", "0.5", fake=True).start()
    try:
        running = s.post({"problem": problem(14), "limits": {"time_limit_s": 30}}).json()["id"]
        queued = [s.post({"problem": problem(15 + i), "limits": {"time_limit_s": 0.2}}).json()["id"]
                  for i in range(3)]
        wait_for(lambda: s.get(running)["progress"]["incumbents"] >= 1, 15, "a first incumbent")
        seen: list[dict[str, Any]] = []
        reader = threading.Thread(target=lambda: seen.extend(s.events(running, timeout=20)))
        reader.start()
        time.sleep(0.5)
        t0 = time.monotonic()
        assert s.proc is not None
        s.proc.send_signal(signal.SIGTERM)
        s.proc.wait(timeout=15)
        took = time.monotonic() - t0
        reader.join(timeout=5)
    finally:
        s.stop()
    assert took < 6, took  # 1 s grace + 0.5 s cancel grace + start-up slack
    assert seen and seen[-1]["event"] == "shutdown", seen[-1:]
    with sqlite3.connect(db) as c:
        c.row_factory = sqlite3.Row
        rows = {r["id"]: dict(r) for r in c.execute("SELECT * FROM jobs")}
    assert rows[running]["status"] == "cancelled" and "shutdown" in rows[running]["error"]
    assert rows[running]["incumbents"] >= 1
    for q in queued:  # nothing was started after the signal
        assert rows[q]["status"] == "queued" and rows[q]["attempts"] == 0


# ------------------------------------------------------------------ 6. access
TOKEN_A = "alice-token-0123456789"
TOKEN_B = "bob-token-0123456789ab"


@pytest.fixture(scope="module")
def authed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    d = tmp_path_factory.mktemp("authed")
    (d / "tokens").write_text(f"# two clients\n{TOKEN_A}\n\n{TOKEN_B}\n", encoding="utf-8")
    s = Server(d / "jobs.sqlite", "--token-file", str(d / "tokens"), "--retention", "2s",
               "--idempotency-ttl", "3s", "--max-store-mb", "1.5", fake=True,
               headers={"Authorization": f"Bearer {TOKEN_A}"}).start()
    yield s
    s.stop()


def _as(token: str | None) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"} if token else {}


def test_tokens_and_ownership(authed: Server) -> None:
    base = authed.base
    body = {"problem": problem(20), "limits": {"time_limit_s": 30}}
    for token in (None, "wrong-token-0123456789"):
        r = httpx.post(base + "/v1/solves", json=body, headers=_as(token))
        assert r.status_code == 401 and r.json()["error"] == "unauthorized"
        assert r.headers["www-authenticate"] == "Bearer"
        assert httpx.get(base + "/v1/solves", headers=_as(token)).status_code == 401
    jid = httpx.post(base + "/v1/solves", json=body, headers=_as(TOKEN_A)).json()["id"]
    # bob sees nothing of alice's job
    assert jid not in {j["id"] for j in httpx.get(base + "/v1/solves", headers=_as(TOKEN_B)).json()["items"]}
    for method, path in (("GET", ""), ("GET", "/events"), ("POST", "/cancel"), ("DELETE", ""),
                         ("GET", "/plan.svg")):
        r = httpx.request(method, f"{base}/v1/solves/{jid}{path}", headers=_as(TOKEN_B))
        assert r.status_code == 404 and r.json()["error"] == "not_found", (method, path)
    assert jid in {j["id"] for j in httpx.get(base + "/v1/solves", headers=_as(TOKEN_A)).json()["items"]}
    assert httpx.post(f"{base}/v1/solves/{jid}/cancel", headers=_as(TOKEN_A)).status_code == 202
    assert authed.wait(jid)["status"] == "cancelled"
    # idempotency keys are per token: the same key of two clients makes two jobs
    quick = {"problem": problem(21), "limits": {"time_limit_s": 0.2}}
    a = httpx.post(base + "/v1/solves", json=quick, headers={**_as(TOKEN_A), "Idempotency-Key": "k1"})
    b = httpx.post(base + "/v1/solves", json=quick, headers={**_as(TOKEN_B), "Idempotency-Key": "k1"})
    a2 = httpx.post(base + "/v1/solves", json=quick, headers={**_as(TOKEN_A), "Idempotency-Key": "k1"})
    assert a.status_code == b.status_code == a2.status_code == 202
    assert a.json()["id"] != b.json()["id"] and a2.json()["id"] == a.json()["id"]
    authed.wait(a.json()["id"])
    time.sleep(3.2)  # the key expires (3 s): a new job
    a3 = httpx.post(base + "/v1/solves", json=quick, headers={**_as(TOKEN_A), "Idempotency-Key": "k1"})
    assert a3.status_code == 202 and a3.json()["id"] != a.json()["id"]


def test_host_header_cors_and_csrf(authed: Server) -> None:
    r = httpx.get(authed.base + "/v1/health", headers={"Host": "rebind.attacker.example"})
    assert r.status_code == 400 and r.json()["error"] == "host_not_allowed"
    assert httpx.get(authed.base + "/v1/health", headers={"Host": f"localhost:{authed.port}"}).status_code == 200
    # a page elsewhere: no CORS grant, and its form / text posts are refused before parsing
    r = httpx.post(authed.base + "/v1/solves", content=b'{"problem": {}}',
                   headers={**_as(TOKEN_A), "Content-Type": "text/plain", "Origin": "http://evil.example"})
    assert r.status_code == 415 and "access-control-allow-origin" not in r.headers
    r = httpx.options(authed.base + "/v1/solves", headers={
        "Origin": "http://evil.example", "Access-Control-Request-Method": "POST"})
    assert "access-control-allow-origin" not in r.headers


def test_retention_and_quota(authed: Server) -> None:
    base = authed.base
    r = httpx.post(base + "/v1/solves", json={"problem": problem(22), "limits": {"time_limit_s": 0.2}},
                   headers=_as(TOKEN_A))
    jid = r.json()["id"]
    authed.wait(jid)
    wait_for(lambda: httpx.get(f"{base}/v1/solves/{jid}", headers=_as(TOKEN_A)).status_code == 404,
             10, "the finished job is deleted after the 2 s retention")
    # the quota (1.5 MB): incompressible images fill it, then 507 (nothing is half-stored)
    import numpy as np
    from PIL import Image

    rng = np.random.default_rng(0)
    codes, ids = [], []
    for i in range(5):
        buf = io.BytesIO()
        Image.fromarray(rng.integers(0, 255, (300, 300, 3), dtype=np.uint8)).save(buf, format="PNG")
        body = {"problem": problem(23 + i), "style": {"image_base64": base64.b64encode(buf.getvalue()).decode()},
                "limits": {"time_limit_s": 30}}
        r = httpx.post(base + "/v1/solves", json=body, headers=_as(TOKEN_A), timeout=30)
        codes.append(r.status_code)
        if r.status_code == 507:
            assert r.json()["error"] == "storage_full" and "quota" in r.json()["detail"]
        else:
            ids.append(r.json()["id"])
    # cancelled only now: a job cancelled in the loop finishes, and on a slow machine the 2 s
    # retention deleted it (freeing its bytes) before the next image arrived
    for jid in ids:
        httpx.post(f"{base}/v1/solves/{jid}/cancel", headers=_as(TOKEN_A))
    assert codes[0] == 202 and 507 in codes, codes


def test_serve_beyond_loopback_needs_tokens(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from cpscene.cli import main

    assert main(["serve", "--host", "0.0.0.0", "--db", str(tmp_path / "j.sqlite")]) == 2
    assert "--token-file" in capsys.readouterr().err
    (tmp_path / "t").write_text("short\n", encoding="utf-8")
    assert main(["serve", "--token-file", str(tmp_path / "t"), "--db", str(tmp_path / "j.sqlite")]) == 2
    assert "16 characters" in capsys.readouterr().err
    assert main(["serve", "--retention", "soon", "--db", str(tmp_path / "j.sqlite")]) == 2
    assert "--retention" in capsys.readouterr().err


def test_deleted_store_is_unhealthy_and_never_recreated(tmp_path: Path) -> None:
    db = tmp_path / "jobs.sqlite"
    s = Server(db, "--db-timeout", "0.5", fake=True).start()
    try:
        for suffix in ("", "-wal", "-shm"):
            Path(str(db) + suffix).unlink(missing_ok=True)
        h = wait_for(lambda: (lambda r: r if r.status_code == 503 else None)(
            httpx.get(s.base + "/v1/health", timeout=10)), 10, "unhealthy")
        assert any("missing" in r for r in h.json()["reasons"]), h.json()
        r = s.post({"problem": problem(30), "limits": {"time_limit_s": 0.2}})
        assert r.status_code == 503 and r.json()["error"] == "storage_unavailable"
        assert not db.exists()  # no empty store was created behind the server's back
    finally:
        s.stop()


def test_guard_turns_escaping_errors_into_json() -> None:
    """The ASGI guard: an exception that escapes the app is a JSON 500 with an id, and the
    Host check refuses names that are not allowed (in-process, no server)."""
    import asyncio

    from cpscene.service.app import Guard

    async def boom(scope: Any, receive: Any, send: Any) -> None:
        raise RuntimeError(f"secret {object()!r} /tmp/x")

    async def run() -> list[httpx.Response]:
        transport = httpx.ASGITransport(app=Guard(boom, frozenset({"testserver"})))
        async with httpx.AsyncClient(transport=transport, base_url="http://testserver") as c:
            return [await c.get("/x"), await c.get("/x", headers={"Host": "other.example"})]

    r, other = asyncio.run(run())
    assert r.status_code == 500 and r.json()["error"] == "internal_error"
    assert r.json()["error_id"] in r.json()["detail"] and "secret" not in r.text and "/tmp" not in r.text
    assert other.status_code == 400 and other.json()["error"] == "host_not_allowed"
