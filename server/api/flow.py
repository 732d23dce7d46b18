"""Bytes in flight: large response bodies are counted against one budget for all clients
(`ResponseBudget`) and sent in chunks with a send timeout (`ChunkedResponse`), so clients that
ask for big answers and never read them hold at most the budget, and only for SEND_TIMEOUT s
after they stop reading.

A route reserves its estimated body size (`async with budget.hold(n)`) *before* computing it;
when the budget is full it waits up to RESPONSE_BUDGET_WAIT s, then answers 503 with
Retry-After. The reservation ends when the last chunk was sent or the client was dropped.
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import HTTPException
from starlette.background import BackgroundTask
from starlette.responses import Response
from starlette.types import Receive, Scope, Send

from . import limits as L


class ResponseBudget:
    """A byte counter shared by every request of an app (thread-safe, loop-agnostic)."""

    def __init__(
        self, max_bytes: int = L.RESPONSE_BUDGET_BYTES, wait: float = L.RESPONSE_BUDGET_WAIT
    ) -> None:
        self.max_bytes = max_bytes
        self.wait = wait
        self.in_flight = 0
        self.refused = 0
        self._lock = threading.Lock()

    def try_acquire(self, nbytes: int) -> bool:
        with self._lock:
            # a lone body larger than the budget still goes, alone
            if self.in_flight and self.in_flight + nbytes > self.max_bytes:
                return False
            self.in_flight += nbytes
            return True

    def release(self, nbytes: int) -> None:
        with self._lock:
            self.in_flight -= nbytes

    async def acquire(self, nbytes: int) -> None:
        deadline = time.monotonic() + self.wait
        delay = 0.005
        while not self.try_acquire(nbytes):
            if time.monotonic() >= deadline:
                self.refused += 1
                raise HTTPException(
                    503,
                    f"the server is sending {self.in_flight} bytes of large answers to other "
                    f"clients (at most {self.max_bytes} at once): retry in a few seconds",
                    headers={"Retry-After": "5"},
                )
            await asyncio.sleep(delay)
            delay = min(0.1, delay * 2)

    @asynccontextmanager
    async def hold(self, nbytes: int) -> AsyncIterator[Reservation]:
        """Reserve nbytes for a body; the reservation may be handed to the response
        (`Reservation.detach`), which then releases it when sent."""
        if nbytes < L.LARGE_RESPONSE_BYTES:
            yield Reservation(self, 0)
            return
        await self.acquire(nbytes)
        reservation = Reservation(self, nbytes)
        try:
            yield reservation
        finally:
            reservation.release_unless_detached()


class Reservation:
    def __init__(self, budget: ResponseBudget, nbytes: int) -> None:
        self.budget = budget
        self.nbytes = nbytes
        self.detached = False
        self._released = False

    def release(self) -> None:
        if not self._released:
            self._released = True
            self.budget.release(self.nbytes)

    def release_unless_detached(self) -> None:
        if not self.detached:
            self.release()

    def detach(self) -> Reservation:
        self.detached = True
        return self


class ChunkedResponse(Response):
    """A response whose (large) body is sent in RESPONSE_CHUNK_BYTES chunks, each within
    SEND_TIMEOUT s, or the connection is dropped and the body released. `reservation` (from
    `ResponseBudget.hold`) is released when the body is done with, sent or not."""

    def __init__(
        self,
        content: bytes | str,
        media_type: str,
        reservation: Reservation | None = None,
        headers: dict[str, str] | None = None,
        send_timeout: float = L.SEND_TIMEOUT,
    ) -> None:
        super().__init__(content, media_type=media_type, headers=headers)
        self.reservation = reservation.detach() if reservation is not None else None
        self.send_timeout = send_timeout

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        try:
            await self._send(send)
        finally:
            self.body = b""
            if self.reservation is not None:
                self.reservation.release()
        if isinstance(self.background, BackgroundTask):
            await self.background()

    async def _send(self, send: Send) -> None:
        body = memoryview(self.body)
        await send(
            {"type": "http.response.start", "status": self.status_code, "headers": self.raw_headers}
        )
        step = L.RESPONSE_CHUNK_BYTES
        for start in range(0, max(len(body), 1), step):
            chunk = bytes(body[start : start + step])
            more = start + step < len(body)
            try:
                await asyncio.wait_for(
                    send({"type": "http.response.body", "body": chunk, "more_body": more}),
                    self.send_timeout,
                )
            except (TimeoutError, OSError):
                return  # a client that stopped reading: the server drops the connection
