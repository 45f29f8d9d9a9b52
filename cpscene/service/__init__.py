"""The cpscene solver service: HTTP job API, SQLite job store, isolated workers, Dask.

Heavy imports (FastAPI, distributed) happen in the submodules; this package only
re-exports the light entry points lazily.
"""

from __future__ import annotations

from typing import Any

from cpscene.service.config import Limits, ServiceConfig


def create_app(config: ServiceConfig | None = None, **kwargs: Any) -> Any:
    from cpscene.service.app import create_app as _create

    return _create(config, **kwargs)


def solve_batch(requests: list[dict[str, Any]], scheduler: Any = None, **kwargs: Any) -> list[dict[str, Any]]:
    from cpscene.service.batch import solve_batch as _solve_batch

    return _solve_batch(requests, scheduler, **kwargs)


def ServiceClient(base_url: str, **kwargs: Any) -> Any:  # noqa: N802 (a lazily imported class)
    """A client of a running service (:class:`cpscene.service.client.ServiceClient`; httpx)."""
    from cpscene.service.client import ServiceClient as _Client

    return _Client(base_url, **kwargs)


__all__ = ["Limits", "ServiceClient", "ServiceConfig", "create_app", "solve_batch"]
