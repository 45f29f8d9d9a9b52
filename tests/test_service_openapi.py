"""The OpenAPI document is valid (openapi-spec-validator) and true: every operation is called on
a real server and each answer's status, media type and body are checked against what the
document says for that operation (issue #18)."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from service_helpers import Server

from cpscene.synthetic import random_problem

jsonschema = pytest.importorskip("jsonschema")
spec_validator = pytest.importorskip("openapi_spec_validator")


def problem(seed: int) -> dict[str, Any]:
    return random_problem(seed, 1, n_categories=2, n_instances=2, n_finishes=2).to_json_dict()


@pytest.fixture(scope="module")
def srv(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    db: Path = tmp_path_factory.mktemp("openapi") / "jobs.sqlite"
    s = Server(db, "--max-request-mb", "1", "--max-queue", "3", fake=True).start()
    yield s
    s.stop()


def _validator(doc: dict[str, Any], schema: dict[str, Any]) -> Any:
    """A JSON Schema 2020-12 validator of ``schema`` whose #/components refs resolve in ``doc``."""
    return jsonschema.Draft202012Validator({**schema, "components": doc["components"]})


def test_openapi_document_matches_real_answers(srv: Server) -> None:
    doc = httpx.get(srv.base + "/openapi.json").json()
    spec_validator.validate(doc)
    assert httpx.get(srv.base + "/docs").status_code == 404  # no CDN-loaded page
    calls: list[tuple[str, str, httpx.Response]] = []  # (method, documented path, answer)
    c = httpx.Client(base_url=srv.base, timeout=30)

    def call(method: str, template: str, path: str | None = None, **kw: Any) -> httpx.Response:
        r = c.request(method, path or template, **kw)
        calls.append((method.lower(), template, r))
        return r

    json_h = {"Content-Type": "application/json"}
    ok = {"problem": problem(1), "limits": {"time_limit_s": 0.3, "workers": 1, "seed": 3}}
    jid = call("POST", "/v1/solves", content=json.dumps(ok), headers=json_h).json()["id"]
    call("POST", "/v1/solves", content=b"{no", headers=json_h)
    call("POST", "/v1/solves", content=b"{}", headers={"Content-Type": "text/plain"})
    bad = {"problem": problem(1), "limits": {"workers": 9}}
    call("POST", "/v1/solves", content=json.dumps(bad), headers=json_h)
    call("POST", "/v1/solves", content=json.dumps({"problem": problem(1), "pad": "x" * 2**20}),
         headers=json_h)
    srv.wait(jid)
    one = "/v1/solves/{job_id}"
    for name in ("plan.svg", "plan.png", "scene.json", "scene.glb"):
        r = call("GET", one + "/" + name, f"/v1/solves/{jid}/{name}")
        assert r.status_code == 200, (name, r.text[:200])
    call("GET", one, f"/v1/solves/{jid}")
    call("GET", one + "/events", f"/v1/solves/{jid}/events")
    call("GET", "/v1/solves", params={"limit": 5})
    call("GET", "/v1/solves", params={"limit": 500})
    long = {"problem": problem(2), "limits": {"time_limit_s": 30}}
    lid = call("POST", "/v1/solves", content=json.dumps(long), headers=json_h).json()["id"]
    queued = [call("POST", "/v1/solves", content=json.dumps({**long, "problem": problem(3 + i)}),
                   headers=json_h) for i in range(4)]
    assert queued[-1].status_code == 429  # three queued at most
    call("GET", one + "/plan.png", f"/v1/solves/{queued[0].json()['id']}/plan.png")  # 409
    call("POST", one + "/cancel", f"/v1/solves/{lid}/cancel")
    for q in queued[:-1]:
        call("DELETE", one, f"/v1/solves/{q.json()['id']}")
    for tail in ("", "/events", "/scene.glb"):
        call("GET", one + tail, f"/v1/solves/nope{tail}")
    call("POST", one + "/cancel", "/v1/solves/nope/cancel")
    call("DELETE", one, "/v1/solves/nope")
    call("GET", "/v1/health")
    srv.wait(lid)
    c.close()

    seen: set[tuple[str, str]] = set()
    for method, template, r in calls:
        op = doc["paths"][template][method]
        seen.add((method, template))
        documented = op["responses"]
        status = str(r.status_code)
        assert status in documented, (method, template, status, r.text[:200])
        content = documented[status].get("content")
        if r.status_code == 204:
            assert not content and r.content == b""
            continue
        media = r.headers["content-type"].split(";")[0]
        assert content and media in content, (method, template, status, media, list(content or ()))
        schema = content[media].get("schema", {})
        if media == "application/json":
            errors = list(_validator(doc, schema).iter_errors(r.json()))
            assert not errors, (method, template, status, errors[0].message)
    documented_ops = {(m, p) for p, ops in doc["paths"].items() for m in ops}
    assert seen == documented_ops, documented_ops - seen

    # the request body schema is the validation: what was accepted validates, what was refused
    # for a range does not
    body_schema = doc["paths"]["/v1/solves"]["post"]["requestBody"]["content"]["application/json"]["schema"]
    v = _validator(doc, body_schema)
    assert v.is_valid(ok) and not v.is_valid(bad)
    assert not v.is_valid({"problem": {}, "limits": {"time_limit_s": 601}})


def test_house_schemas_describe_the_houses_the_server_accepts(srv: Server) -> None:
    """Both house schemas of the document hold for the example houses, which the request
    validation accepts; a room with a key the house parser refuses fails the schema too."""
    from cpscene.service.config import Limits
    from cpscene.service.request import validate_request

    doc = httpx.get(srv.base + "/openapi.json").json()
    schema = doc["components"]["schemas"]["SolveBody"]
    v = _validator(doc, schema)
    root = Path(__file__).resolve().parents[1]
    houses = [json.loads(p.read_text(encoding="utf-8")) for p in
              (root / "instances" / "examples" / "studio.json", root / "tests" / "data" / "procthor_house.json")]
    for house in houses:
        body = {"house": house}
        validate_request(body, Limits(max_rooms=100))  # accepted by the validation
        assert v.is_valid(body), next(iter(v.iter_errors(body))).message
    bad = json.loads(json.dumps(houses[0]))
    bad["rooms"][0]["colour"] = "red"
    assert not v.is_valid({"house": bad})


def test_access_log_switch(tmp_path: Path) -> None:
    log = tmp_path / "server.log"
    s = Server(tmp_path / "jobs.sqlite", "--access-log", fake=True, log=log).start()
    try:
        httpx.get(s.base + "/v1/solves/nope")
    finally:
        s.stop()
    text = log.read_text(encoding="utf-8")
    assert '"GET /v1/solves/nope HTTP/1.1" 404' in text, text[-500:]
