"""The solver service end to end: a real ``cpscene serve`` process on 127.0.0.1.

Two servers: one with the real solver (tests skip while cpscene.solve is missing) and one
with the stand-in solver of tests/service_fake_solver.py (CPSCENE_SOLVE_FUNC), whose timing
is predictable and which can crash and hang on purpose.
"""

from __future__ import annotations

import base64
import io
import json
import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from service_helpers import Server

from cpscene.synthetic import random_problem


def problem(seed: int = 0, n_rooms: int = 1, name: str | None = None) -> dict[str, Any]:
    d = random_problem(seed, n_rooms, n_categories=2, n_instances=2, n_finishes=2).to_json_dict()
    if name is not None:
        d["name"] = name
    return d


@pytest.fixture(scope="module")
def fake(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    db = tmp_path_factory.mktemp("fake") / "jobs.sqlite"
    # a kill grace of 3 s: a short job's wall budget (time limit + grace) also covers the worker
    # process's start, which takes seconds on a loaded machine
    srv = Server(db, "--workers", "2", "--kill-grace", "3", "--cancel-grace", "0.5",
                 "--term-grace", "0.5", "--max-rooms", "3", "--max-request-mb", "1",
                 "--max-image-pixels", "1000000", fake=True).start()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def real(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    pytest.importorskip("cpscene.solve", reason="cpscene.solve not built yet")
    db = tmp_path_factory.mktemp("real") / "jobs.sqlite"
    srv = Server(db, "--workers", "2").start()
    yield srv
    srv.stop()


try:
    import cpscene.export as _export

    HAVE_EXPORT = hasattr(_export, "plan_svg") and hasattr(_export, "scene_glb")
except ImportError:  # pragma: no cover
    HAVE_EXPORT = False
EXAMPLES = Path(__file__).resolve().parents[1] / "instances" / "examples"


@pytest.fixture(scope="module")
def house_job(real: Server) -> dict[str, Any]:
    """A real house job, submitted first and checked last (preparation takes a while)."""
    pytest.importorskip("cpscene.prepare", reason="cpscene.prepare not built yet")
    house = json.loads((EXAMPLES / "studio.json").read_text(encoding="utf-8"))
    body = {"house": house, "style": {"sample": "coffee"}, "formulation": "cpscene",
            "limits": {"time_limit_s": 60, "det_time_limit": 0.5, "workers": 1, "seed": 0}}
    r = real.post(body, key="studio-1")
    return {"response": r, "house": house}


def test_house_accepted(house_job: dict[str, Any]) -> None:
    r = house_job["response"]
    assert r.status_code == 202, r.text
    assert r.json()["status"] == "queued"


# --------------------------------------------------------------------------- job life cycle
def test_submit_poll_stream_and_replay(fake: Server) -> None:
    r = fake.post({"problem": problem(), "limits": {"time_limit_s": 1.0}})
    assert r.status_code == 202
    created = r.json()
    assert created["status"] == "queued" and created["request_hash"].startswith("sha256:")
    assert r.headers["location"] == f"/v1/solves/{created['id']}"
    events = fake.events(created["id"])
    incs = [e for e in events if e["event"] == "incumbent"]
    assert events[-1]["event"] == "end" and events[-1]["data"]["status"] == "succeeded"
    assert len(incs) >= 3
    assert [int(e["id"]) for e in incs] == list(range(1, len(incs) + 1))
    gs = [e["data"]["g_exact"] for e in incs]
    assert gs == sorted(gs, reverse=True)  # the stand-in improves each time
    job = fake.get(created["id"])
    assert job["status"] == "succeeded"
    assert job["progress"]["incumbents"] == len(incs)
    assert job["progress"]["best_g_exact"] == pytest.approx(min(gs))
    assert job["result"]["g_exact"] == pytest.approx(min(gs))
    assert job["incumbent"]["seq"] == len(incs)
    # Last-Event-ID: replay resumes after the given id
    again = fake.events(created["id"], last_id=2)
    assert [int(e["id"]) for e in again if e["event"] == "incumbent"] == list(range(3, len(incs) + 1))


def test_idempotency_key(fake: Server) -> None:
    body = {"problem": problem(1), "limits": {"time_limit_s": 0.3}}
    a = fake.post(body, key="key-A")
    # same body with other key order and spacing: same hash, same job
    b = fake.post(None, key="key-A", raw=json.dumps(body, indent=3, sort_keys=True).encode())
    assert a.status_code == b.status_code == 202
    assert a.json()["id"] == b.json()["id"]
    assert b.headers.get("idempotent-replayed") == "true"
    c = fake.post({**body, "limits": {"time_limit_s": 0.4}}, key="key-A")
    assert c.status_code == 422
    assert c.json()["error"] == "idempotency_key_reused" and "different request" in c.json()["detail"]
    d = fake.post(body)  # no key: a new job
    assert d.json()["id"] != a.json()["id"]
    fake.wait(a.json()["id"])
    fake.wait(d.json()["id"])


def test_cancel_keeps_incumbent(fake: Server) -> None:
    jid = fake.post({"problem": problem(2), "limits": {"time_limit_s": 30}}).json()["id"]
    t0 = time.monotonic()
    while fake.get(jid)["progress"]["incumbents"] < 2:
        assert time.monotonic() - t0 < 15
        time.sleep(0.1)
    r = httpx.post(f"{fake.base}/v1/solves/{jid}/cancel")
    assert r.status_code == 202 and r.json()["cancel_requested"] is True
    job = fake.wait(jid, timeout=10)
    assert job["status"] == "cancelled"
    assert time.monotonic() - t0 < 10  # far before the 30 s limit
    assert job["incumbent"]["scene"] == {"rooms": []}
    assert job["progress"]["best_g_exact"] == pytest.approx(job["incumbent"]["g_exact"])
    assert job["result"]["stopped"] is True  # the solver saw the stop request


def test_cancel_queued_and_delete_and_list(fake: Server) -> None:
    ids = [fake.post({"problem": problem(3), "limits": {"time_limit_s": 0.3}}).json()["id"]
           for _ in range(3)]
    listed = httpx.get(f"{fake.base}/v1/solves", params={"limit": 2, "offset": 0}).json()
    assert len(listed["items"]) == 2 and listed["next_offset"] == 2 and listed["total"] >= 3
    page2 = httpx.get(f"{fake.base}/v1/solves", params={"limit": 2, "offset": 2}).json()
    assert not {i["id"] for i in listed["items"]} & {i["id"] for i in page2["items"]}
    assert httpx.delete(f"{fake.base}/v1/solves/{ids[0]}").status_code == 204
    r = httpx.get(f"{fake.base}/v1/solves/{ids[0]}")
    assert r.status_code == 404 and r.json()["error"] == "not_found"
    assert httpx.delete(f"{fake.base}/v1/solves/{ids[0]}").status_code == 404
    for jid in ids[1:]:
        fake.wait(jid)
    assert httpx.post(f"{fake.base}/v1/solves/nope/cancel").status_code == 404


def test_crash_is_isolated(fake: Server) -> None:
    jid = fake.post({"problem": problem(4, name="crash"), "limits": {"time_limit_s": 5}}).json()["id"]
    job = fake.wait(jid, timeout=15)
    assert job["status"] == "failed"
    assert "died" in job["error"] and "signal 6" in job["error"]
    assert job["incumbent"]["g_exact"] == 1.0  # the incumbent found before the crash is kept
    assert httpx.get(f"{fake.base}/v1/health").json()["status"] == "ok"


def test_hang_is_killed_at_deadline(fake: Server) -> None:
    t0 = time.monotonic()
    jid = fake.post({"problem": problem(5, name="hang"), "limits": {"time_limit_s": 0.5}}).json()["id"]
    job = fake.wait(jid, timeout=25)
    took = time.monotonic() - t0
    assert job["status"] == "failed" and "exceeding time_limit_s" in job["error"]
    assert "signal 9" in job["error"]  # it ignored SIGTERM
    assert job["incumbent"]["g_exact"] == 1.0
    assert 3.5 <= took < 20  # 0.5 s limit + 3 s grace + 0.5 s term grace
    assert job["attempts"] == 1


# --------------------------------------------------------------------------- refusals
def _png(w: int, h: int) -> str:
    from PIL import Image

    buf = io.BytesIO()
    Image.new("RGB", (w, h), (120, 80, 40)).save(buf, format="PNG")
    return base64.b64encode(buf.getvalue()).decode()


@pytest.mark.parametrize(
    ("body", "status", "error", "needle"),
    [
        (b"{not json", 400, "malformed_json", "line 1"),
        (b"[1, 2]", 400, "invalid_request", "JSON object"),
        ({"limits": {}}, 422, "invalid_request", "exactly one of 'house' or 'problem'"),
        ({"problem": {}, "colour": 1}, 422, "invalid_request", "$.colour: unknown key 'colour'"),
        ({"problem": {"name": "x"}}, 422, "invalid_problem", "missing key 'rooms'"),
        ({"house": {"name": "h", "rooms": "no"}}, 422, "invalid_house", "$.rooms"),
        ({"problem": None, "formulation": "paper"}, 422, "invalid_request", "exactly one of"),
        ({"problem": [], "formulation": "paper"}, 422, "invalid_problem", "$.problem: Input should be"),
        ({"formulation": {"g9": {}}, "problem": "P"}, 422, "invalid_formulation", "g9"),
        ({"formulation": "no-such-formulation", "problem": "P"}, 422, "invalid_formulation",
         "unknown formulation 'no-such-formulation'"),
        ({"formulation": "../../etc/passwd", "problem": "P"}, 422, "invalid_formulation",
         "not a formulation name"),
        ({"problem": "P", "limits": {"time_limit_s": 0}}, 422, "invalid_limits", "greater than 0"),
        ({"problem": "P", "limits": {"time_limit_s": 601}}, 422, "invalid_limits",
         "$.limits.time_limit_s: Input should be less than or equal to 600"),
        ({"problem": "P", "limits": {"time_limit_s": "soon"}}, 422, "invalid_limits", "valid number"),
        ({"problem": "P", "limits": {"workers": 0}}, 422, "invalid_limits", "limits.workers"),
        ({"problem": "P", "limits": {"speed": 11}}, 422, "invalid_limits", "$.limits.speed: unknown key"),
        ({"problem": "P", "limits": {"mode": "joint"}}, 422, "invalid_limits", "needs a house"),
        ({"problem": "P", "style": {"sample": "nosuch"}}, 422, "invalid_style", "unknown sample"),
        ({"problem": "P", "style": {"palette": [[1, 2, 300]]}}, 422, "invalid_style", "style.palette[0]"),
        ({"problem": "P", "style": {"image_base64": "%%%"}}, 422, "invalid_style", "not valid base64"),
        ({"problem": "P", "style": {"image_base64": base64.b64encode(b"hello").decode()}}, 422,
         "invalid_style", "not a decodable image"),
        ({"problem": "P", "style": {"path": "a.png"}}, 422, "invalid_style", "--style-root"),
        ({"problem": "P", "style": {"image_base64": "IMG2000"}}, 413, "image_too_large", "pixels"),
        ({"problem": "MANY"}, 422, "too_many_rooms", "4 rooms exceeds the limit of 3"),
        ({"problem": "P", "pad": "x" * (1024 * 1024)}, 413, "request_too_large", "1048576 bytes"),
        ({"house": "HOUSE4"}, 422, "too_many_rooms", "4 rooms exceeds the limit of 3"),
        ({"house": "HOUSE_PATH"}, 422, "invalid_style", "$.house.rooms[0].style"),
    ],
)
def test_refusals(fake: Server, body: Any, status: int, error: str, needle: str) -> None:
    def fill(v: Any) -> Any:
        if v == "P":
            return problem(6)
        if v == "MANY":
            return problem(6, n_rooms=4)
        if v == "IMG2000":
            return _png(2000, 1000)
        if v in ("HOUSE4", "HOUSE_PATH"):
            rooms = [{"id": f"r{i}", "labels": ["bedroom"],
                      "polygon": [[4 * i, 0], [4 * i + 3, 0], [4 * i + 3, 3], [4 * i, 3]]}
                     for i in range(4 if v == "HOUSE4" else 1)]
            if v == "HOUSE_PATH":
                rooms[0]["style"] = "/etc/hostname"
            return {"name": "h", "style": "sample:coffee", "rooms": rooms}
        if isinstance(v, dict):
            return {k: fill(x) for k, x in v.items()}
        return v

    before = httpx.get(f"{fake.base}/v1/health").json()["jobs"]
    r = fake.post(None, raw=body) if isinstance(body, bytes) else fake.post(fill(body))
    assert r.status_code == status, r.text
    got = r.json()
    assert got["error"] == error
    assert needle in got["detail"]
    assert httpx.get(f"{fake.base}/v1/health").json()["jobs"] == before  # nothing was queued


def test_accepts_small_image_and_palette(fake: Server) -> None:
    for style in ({"image_base64": _png(40, 30)}, {"palette": [[255, 0, 0], [0, 0, 255]]},
                  {"sample": "coffee"}):
        r = fake.post({"problem": problem(7), "style": style, "limits": {"time_limit_s": 0.2}})
        assert r.status_code == 202, r.text
        job = fake.wait(r.json()["id"])
        assert job["status"] == "succeeded", (list(style), job.get("error"))


def test_openapi_and_exports(fake: Server) -> None:
    spec = httpx.get(f"{fake.base}/openapi.json").json()
    assert {"/v1/solves", "/v1/solves/{job_id}", "/v1/solves/{job_id}/events",
            "/v1/solves/{job_id}/cancel", "/v1/health"} <= set(spec["paths"])
    assert "requestBody" in spec["paths"]["/v1/solves"]["post"]
    jid = fake.post({"problem": problem(8), "limits": {"time_limit_s": 3}}).json()["id"]
    r = httpx.get(f"{fake.base}/v1/solves/{jid}/plan.svg")  # queued or running: no result yet
    if HAVE_EXPORT:
        assert r.status_code == 409 and r.json()["error"] == "not_ready"
    else:
        assert r.status_code == 404 and r.json()["error"] == "export_unavailable"
    httpx.post(f"{fake.base}/v1/solves/{jid}/cancel")
    fake.wait(jid)


def check_exports(srv: Server, jid: str) -> None:
    for name, media, magic in (("plan.svg", "image/svg+xml", b"<svg"),
                               ("scene.glb", "model/gltf-binary", b"glTF")):
        r = httpx.get(f"{srv.base}/v1/solves/{jid}/{name}", timeout=60)
        if HAVE_EXPORT:
            assert r.status_code == 200, r.text
            assert r.headers["content-type"].startswith(media)
            assert magic in r.content[:400]
        else:
            assert r.status_code == 404 and r.json()["error"] == "export_unavailable"


# --------------------------------------------------------------------------- restart
def test_server_killed_mid_solve_resumes(tmp_path: Path) -> None:
    db = tmp_path / "jobs.sqlite"
    srv = Server(db, "--max-queue", "1", fake=True).start()
    try:
        jid = srv.post({"problem": problem(9), "limits": {"time_limit_s": 2.5}}).json()["id"]
        srv.wait(jid, until=("running",))
        queued = srv.post({"problem": problem(10), "limits": {"time_limit_s": 0.3}}).json()["id"]
        full = srv.post({"problem": problem(11), "limits": {"time_limit_s": 0.3}})
        assert full.status_code == 429 and full.json()["error"] == "queue_full"
        assert "limit 1" in full.json()["detail"] and full.headers["retry-after"]
        t0 = time.monotonic()
        while srv.get(jid)["progress"]["incumbents"] < 2:
            assert time.monotonic() - t0 < 15
            time.sleep(0.05)
        before = srv.get(jid)
        pid = None
        with __import__("sqlite3").connect(db) as c:
            worker = c.execute("SELECT worker FROM jobs WHERE id=?", (jid,)).fetchone()[0]
        pid = int(worker.split(":")[1])
        srv.kill()
    finally:
        srv.stop()
    # the worker died with its server (no orphan writing into the store)
    t0 = time.monotonic()
    while True:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            break
        except PermissionError:  # pragma: no cover
            break
        assert time.monotonic() - t0 < 5, "worker outlived the server"
        time.sleep(0.05)
    srv2 = Server(db, fake=True).start()
    try:
        job = srv2.wait(jid, timeout=20)
        assert job["status"] == "succeeded"
        assert job["attempts"] == 2 and job["resumed"] == 1
        assert job["progress"]["incumbents"] > before["progress"]["incumbents"]
        events = srv2.events(jid)
        attempts = [e["data"]["attempt"] for e in events if e["event"] == "incumbent"]
        assert attempts[: before["progress"]["incumbents"]] == [1] * before["progress"]["incumbents"]
        assert attempts[-1] == 2  # the kept incumbents of the first attempt, then the new ones
        assert srv2.wait(queued)["status"] == "succeeded"  # the queued job was not lost
    finally:
        srv2.stop()


# --------------------------------------------------------------------------- the real solver
def test_real_solve_matches_library(real: Server) -> None:
    from cpscene.service.runner import run_request

    body = {"problem": problem(11, n_rooms=2),
            "limits": {"time_limit_s": 10, "workers": 1, "seed": 0, "deterministic": True}}
    jid = real.post(body).json()["id"]
    events = real.events(jid, timeout=60)
    job = real.get(jid)
    assert job["status"] == "succeeded", job.get("error")
    from cpscene.service.config import Limits
    from cpscene.service.request import validate_request

    direct = run_request(validate_request(body, Limits()))
    assert job["result"]["g_exact"] == pytest.approx(direct["g_exact"], abs=1e-9)
    incs = [e["data"] for e in events if e["event"] == "incumbent"]
    if incs:
        assert min(i["g_exact"] for i in incs) == pytest.approx(job["progress"]["best_g_exact"])
    assert job["result"]["scene"]["rooms"]
    check_exports(real, jid)


def test_house_job_done(real: Server, house_job: dict[str, Any]) -> None:
    jid = house_job["response"].json()["id"]
    job = real.wait(jid, timeout=180)
    assert job["status"] == "succeeded", job.get("error")
    rooms = {r["room_id"] for r in job["result"]["scene"]["rooms"]}
    assert rooms == {r["id"] for r in house_job["house"]["rooms"]}
    assert job["result"]["g_exact"] == pytest.approx(job["progress"]["best_g_exact"])
    assert "problem" not in job["result"]  # the prepared problem is stored apart
    check_exports(real, jid)


@pytest.mark.parametrize(
    ("argv", "where"),
    [
        (["--port", "99999"], "--port"),
        (["--max-time-limit", "nan"], "--max-time-limit"),
        (["--max-request-mb", "-1"], "--max-request-mb"),
        (["--kill-grace", "-1"], "--kill-grace"),
        (["--max-rooms", "0"], "--max-rooms"),
        (["--db", "{tmp}/missing/jobs.sqlite"], "missing"),
        (["--db", "{tmp}"], "is a folder"),
        (["--style-root", "{tmp}/nope"], "--style-root"),
    ],
)
def test_serve_refuses_bad_options_before_starting(tmp_path, capsys, argv, where) -> None:  # type: ignore[no-untyped-def]
    from cpscene.cli import main

    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(["serve", *argv]) == 2
    assert where in capsys.readouterr().err
