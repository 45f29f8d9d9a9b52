"""cpscene.service.client against a real ``cpscene serve`` (the stand-in solver), and its event
parser and reconnects against a mock transport."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from service_helpers import Server

from cpscene.service.client import ServiceClient, ServiceError, _parse_sse
from cpscene.synthetic import random_problem


def problem(seed: int = 0, name: str | None = None) -> dict[str, Any]:
    d = random_problem(seed, 1, n_categories=2, n_instances=2, n_finishes=2).to_json_dict()
    if name is not None:
        d["name"] = name
    return d


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    tmp = tmp_path_factory.mktemp("client")
    tokens = tmp / "tokens.txt"
    tokens.write_text("secret-token-aaaaaaaa\nsecret-token-bbbbbbbb\n", encoding="utf-8")
    srv = Server(tmp / "jobs.sqlite", "--workers", "2", "--cancel-grace", "0.5", "--token-file", str(tokens),
                 fake=True, headers={"Authorization": "Bearer secret-token-aaaaaaaa"}).start()
    yield srv
    srv.stop()


def test_submit_wait_events_list_delete(server: Server) -> None:
    with ServiceClient(server.base, token="secret-token-aaaaaaaa") as svc:
        assert svc.health()["status"] == "ok"
        jid = svc.submit(problem=problem(), limits={"time_limit_s": 0.7}, idempotency_key="c-1")
        assert svc.submit(problem=problem(), limits={"time_limit_s": 0.7}, idempotency_key="c-1") == jid
        events = list(svc.events(jid))
        kinds = [e for e, _ in events]
        assert kinds[-1] == "end" and events[-1][1]["status"] == "succeeded"
        incs = [d for e, d in events if e == "incumbent"]
        assert len(incs) >= 2 and [d["seq"] for d in incs] == list(range(1, len(incs) + 1))
        # resuming after an incumbent replays only the later ones
        later = [d["seq"] for e, d in svc.events(jid, after=1) if e == "incumbent"]
        assert later == list(range(2, len(incs) + 1))
        view = svc.wait(jid, timeout_s=30)
        assert view["status"] == "succeeded"
        assert view["result"]["g_exact"] == pytest.approx(min(d["g_exact"] for d in incs))
        assert jid in [j["id"] for j in svc.list(limit=200)["items"]]
        svc.delete(jid)
        with pytest.raises(ServiceError) as gone:
            svc.get(jid)
        assert gone.value.status == 404 and gone.value.error == "not_found"


def test_errors_carry_the_error_body(server: Server) -> None:
    with ServiceClient(server.base, token="secret-token-aaaaaaaa") as svc:
        with pytest.raises(ServiceError) as bad:
            svc.submit(problem=problem(), limits={"time_limit_s": 0.5, "workers": 99})
        assert bad.value.status == 422 and bad.value.error == "invalid_limits"
        assert "workers" in bad.value.detail
        jid = svc.submit(problem=problem(3), limits={"time_limit_s": 30})
        with pytest.raises(ServiceError) as early:
            svc.export(jid, "plan.svg")
        assert early.value.status == 409 and early.value.error in ("not_ready", "export_failed")
        with pytest.raises(ValueError, match="unknown export"):
            svc.export(jid, "plan.pdf")
        svc.cancel(jid)
        assert svc.wait(jid, timeout_s=30)["status"] == "cancelled"
        with pytest.raises(TimeoutError):
            svc.wait(svc.submit(problem=problem(4), limits={"time_limit_s": 30}), timeout_s=0.2, poll_s=0.05)
    # another token does not see the job; no token is refused
    with ServiceClient(server.base, token="secret-token-bbbbbbbb") as other, pytest.raises(ServiceError) as hidden:
        other.get(jid)
    assert hidden.value.status == 404
    with ServiceClient(server.base) as anonymous, pytest.raises(ServiceError) as unauth:
        anonymous.list()
    assert unauth.value.status == 401 and unauth.value.error == "unauthorized"
    with pytest.raises(ValueError, match="exactly one"):
        ServiceClient(server.base).submit()


def test_sse_parser() -> None:
    lines = ["id: 1", "event: incumbent", 'data: {"seq": 1}', "", ": a comment", "event: end",
             'data: {"status":', 'data:  "succeeded"}', ""]
    assert list(_parse_sse(iter(lines))) == [("incumbent", {"seq": 1}, 1), ("end", {"status": "succeeded"}, None)]


def test_events_reconnect_from_the_last_id(tmp_path: Path) -> None:
    """A stream that drops after one incumbent and one that ends on shutdown: the client
    reconnects with Last-Event-ID each time and stops at ``end``."""
    seen: list[str | None] = []

    def handler(request: httpx.Request) -> httpx.Response:
        last = request.headers.get("last-event-id")
        seen.append(last)
        if last is None:
            return httpx.Response(200, content=b'id: 1\nevent: incumbent\ndata: {"seq": 1}\n\n',
                                  headers={"content-type": "text/event-stream"})
        if last == "1":
            return httpx.Response(200, content=b'id: 2\nevent: incumbent\ndata: {"seq": 2}\n\n'
                                  b'event: shutdown\ndata: {"reason": "restart"}\n\n',
                                  headers={"content-type": "text/event-stream"})
        return httpx.Response(200, content=b'event: end\ndata: {"status": "succeeded"}\n\n',
                              headers={"content-type": "text/event-stream"})

    with ServiceClient("http://svc", transport=httpx.MockTransport(handler)) as svc:
        got = list(svc.events("j1"))
    assert [e for e, _ in got] == ["incumbent", "incumbent", "end"]
    assert seen == [None, "1", "2"]

    with ServiceClient("http://svc", transport=httpx.MockTransport(
            lambda r: httpx.Response(200, content=b'id: 1\nevent: incumbent\ndata: {"seq": 1}\n\n'))) as svc, \
            pytest.raises(ServiceError, match="without an end event"):
        list(svc.events("j1", reconnects=1))
