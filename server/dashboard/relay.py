"""Websocket relay from the app's port to the private viser port (same-origin 3D scene).

The browser's viser client connects to `/viser/ws/{session_id}/{token}` on the app (the token
the page got on its control websocket); `viewer` checks that the session is open, the token is
its token and it has no viewer yet (a second one is refused, never a replacement), then the
relay opens `ws://127.0.0.1:{viser_port}/session/{session_id}/{token}` with the same subprotocol
(viser checks its version in it) and copies frames both ways until either side closes. A
browser that stops reading is dropped after SEND_TIMEOUT s, so frames never pile up for it.
"""

from __future__ import annotations

import asyncio
import contextlib

import websockets
from fastapi import WebSocket, WebSocketDisconnect

from ..api import limits as L


class RelayStats:
    """Open relay connections and frames forwarded (read by the status route and benchmarks)."""

    def __init__(self) -> None:
        self.open = 0
        self.to_browser = 0
        self.to_viser = 0


async def relay(websocket: WebSocket, upstream_url: str, stats: RelayStats) -> None:
    """Relay one browser websocket to upstream_url until one side closes."""
    offered = list(websocket.scope.get("subprotocols") or [])
    try:
        upstream = await websockets.connect(
            upstream_url,
            subprotocols=offered or None,
            max_size=None,
            compression=None,
            open_timeout=5,
        )
    except (OSError, websockets.InvalidHandshake, TimeoutError):
        await websocket.close(code=1011, reason="3D scene server unavailable")
        return
    await websocket.accept(subprotocol=upstream.subprotocol)
    stats.open += 1

    async def browser_to_viser() -> None:
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            await upstream.send(data if data is not None else message.get("text", ""))
            stats.to_viser += 1

    async def viser_to_browser() -> None:
        async for data in upstream:
            if isinstance(data, bytes):
                send = websocket.send_bytes(data)
            else:
                send = websocket.send_text(data)
            await asyncio.wait_for(send, L.SEND_TIMEOUT)  # a tab that stopped reading: dropped
            stats.to_browser += 1

    tasks = [asyncio.create_task(browser_to_viser()), asyncio.create_task(viser_to_browser())]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(asyncio.CancelledError, WebSocketDisconnect, Exception):
                await task
        with contextlib.suppress(Exception):
            await upstream.close()
        with contextlib.suppress(Exception):
            await websocket.close()
        stats.open -= 1


async def viewer(websocket: WebSocket, sid: str, token: str, stats: RelayStats) -> None:
    """`/viser/ws/{sid}/{token}`: relay the tab's own viewer, or refuse (close 4403 / 4409)."""
    host = getattr(websocket.app.state, "scene_host", None)
    session = host.authorised(sid, token) if host is not None else None
    if session is None:
        await websocket.accept()
        await websocket.close(code=4403, reason="viewer: unknown session or wrong token")
        return
    if session.viewer is not None:
        await websocket.accept()
        await websocket.close(code=4409, reason="viewer: this session already has its viewer")
        return
    owner = session.viewer = object()
    try:
        await relay(websocket, f"ws://127.0.0.1:{host.port}/session/{sid}/{token}", stats)
    finally:
        if session.viewer is owner:
            session.viewer = None
