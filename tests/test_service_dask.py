"""Scale-out on a local Dask cluster: solve_batch and ``cpscene serve --scheduler``."""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from service_helpers import FAKE, TESTS_DIR, Server

from cpscene.synthetic import random_problem

distributed = pytest.importorskip("distributed")


def problem(seed: int, name: str | None = None) -> dict[str, Any]:
    d = random_problem(seed, 2, n_categories=2, n_instances=2, n_finishes=2).to_json_dict()
    if name:
        d["name"] = name
    return d


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    env = {"CPSCENE_SOLVE_FUNC": FAKE,
           "PYTHONPATH": os.pathsep.join([str(TESTS_DIR), os.environ.get("PYTHONPATH", "")])}
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=":0", env=env) as c:
        yield c


@pytest.fixture(scope="module")
def real_cluster() -> Iterator[Any]:
    pytest.importorskip("cpscene.solve", reason="cpscene.solve not built yet")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=":0") as c:
        yield c


def test_solve_batch_same_g_as_local(real_cluster: Any) -> None:
    from cpscene.service import solve_batch

    limits = {"time_limit_s": 10, "workers": 1, "seed": 0, "deterministic": True}
    reqs = [{"problem": problem(s), "limits": limits} for s in range(3)]
    reqs.append({"problem": problem(9), "limits": {"time_limit_s": -1}})  # refused, reported
    local = solve_batch(reqs)
    remote = solve_batch(reqs, scheduler=real_cluster.scheduler_address)
    assert [r["index"] for r in remote] == [0, 1, 2, 3]
    for a, b in zip(local[:3], remote[:3], strict=True):
        assert a["status"] == b["status"] == "succeeded", (a["error"], b["error"])
        assert a["request_hash"] == b["request_hash"]
        assert b["result"]["g_exact"] == pytest.approx(a["result"]["g_exact"], abs=1e-9)
    assert local[3]["status"] == remote[3]["status"] == "failed"
    assert "time_limit_s" in remote[3]["error"]


def test_server_on_dask_streams_and_cancels(cluster: Any, tmp_path: Path) -> None:
    srv = Server(tmp_path / "jobs.sqlite", "--scheduler", cluster.scheduler_address,
                 "--workers", "2", "--cancel-grace", "1", fake=True).start()
    try:
        assert httpx.get(srv.base + "/v1/health").json()["engine"] == "dask"
        done = srv.post({"problem": problem(1), "limits": {"time_limit_s": 1.0}}).json()["id"]
        long = srv.post({"problem": problem(2), "limits": {"time_limit_s": 30}}).json()["id"]
        events = srv.events(done, timeout=30)
        incs = [e for e in events if e["event"] == "incumbent"]
        assert events[-1]["data"]["status"] == "succeeded"
        assert len(incs) >= 3  # streamed through the distributed Queue
        job = srv.get(done)
        assert job["result"]["g_exact"] == pytest.approx(min(e["data"]["g_exact"] for e in incs))
        t0 = time.monotonic()
        while srv.get(long)["progress"]["incumbents"] < 1:
            assert time.monotonic() - t0 < 20
            time.sleep(0.1)
        httpx.post(f"{srv.base}/v1/solves/{long}/cancel")
        job = srv.wait(long, timeout=15)
        assert job["status"] == "cancelled"
        assert job["incumbent"]["g_exact"] > 0
        assert job["result"]["stopped"] is True  # the task saw the distributed Event
    finally:
        srv.stop()
