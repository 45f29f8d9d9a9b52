"""Running the app under uvicorn: a header deadline per connection and a graceful SIGTERM.

uvicorn has a keep-alive timeout but none for a request's headers, so a client that opens a
connection and trickles (or never finishes) its headers holds it forever. :func:`protocol`
returns uvicorn's h11 protocol with a timer armed when a connection opens (and again after
each response) and disarmed when a request's headers are complete; when it fires the
connection is closed. The body has its own deadline in the app (``408 body_timeout``).
"""

from __future__ import annotations

import asyncio
from types import FrameType
from typing import Any

import uvicorn
from uvicorn.protocols.http.h11_impl import H11Protocol


def protocol(header_timeout_s: float) -> type[asyncio.Protocol]:
    """uvicorn's h11 protocol with a header deadline of ``header_timeout_s`` seconds."""

    class HeaderDeadlineH11(H11Protocol):
        _deadline: asyncio.TimerHandle | None = None
        _armed_for: Any = None

        def _arm(self) -> None:
            self._disarm()
            self._armed_for = self.cycle
            self._deadline = self.loop.call_later(header_timeout_s, self._expire)

        def _disarm(self) -> None:
            if self._deadline is not None:
                self._deadline.cancel()
                self._deadline = None

        def _expire(self) -> None:
            self._deadline = None
            if self.cycle is self._armed_for and not self.transport.is_closing():
                self.transport.close()  # the request's headers did not arrive in time

        def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
            super().connection_made(transport)
            self._arm()

        def handle_events(self) -> None:
            super().handle_events()
            if self._deadline is not None and self.cycle is not self._armed_for:
                self._disarm()  # a request's headers are complete

        def on_response_complete(self) -> None:
            super().on_response_complete()
            if not self.transport.is_closing() and (self.cycle is None or self.cycle.response_complete):
                self._arm()

        def connection_lost(self, exc: Exception | None) -> None:
            self._disarm()
            super().connection_lost(exc)

    return HeaderDeadlineH11


class Server(uvicorn.Server):
    """uvicorn's server whose first SIGTERM / SIGINT drains the app first: no new jobs, no
    queued job started, event streams end with a ``shutdown`` event; the lifespan's end then
    lets running solves finish within the grace and cancels the rest."""

    def handle_exit(self, sig: int, frame: FrameType | None) -> None:
        app = self.config.app
        hook = getattr(getattr(app, "state", None), "begin_shutdown", None)
        if callable(hook):
            hook()
        super().handle_exit(sig, frame)


__all__ = ["Server", "protocol"]
