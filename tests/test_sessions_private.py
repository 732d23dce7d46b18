"""Issue 13, the dashboard side, against a real server (uvicorn on a free loopback port, bound
as `walker serve --host 127.0.0.1` would be): sessions exist only while their tab is connected
(plus a short grace time), are capped, and are private (the five attacks of the issue); the
animator sleeps when nothing plays; the 3D export is bounded; the control websocket answers
binary frames and unknown types; Origin and Host are checked and security headers sent. Each
test says which attack (reproduced against 0d1a7c2) it replays; each fails on that commit."""

from __future__ import annotations

import asyncio
import json
import threading

import httpx
import pytest
import viser
import websockets
from websockets.asyncio.client import connect

from server.api.security import Security
from server.app import create_app

from .dashboard_browser import serve

BASE = {"touchdown_angle": 68.0, "stiffness": 10_000.0, "energy": 810.0, "duration": 5.0,
        "sample_dt": 0.005}  # fmt: skip
VISER_PROTOCOL = f"viser-v{viser.__version__}"


@pytest.fixture(scope="module")
def served():
    app = create_app(Security(bind_host="127.0.0.1", allow_origins=("http://allowed.example",)))
    with serve(app) as base:
        yield app, base


@pytest.fixture()
def app(served):
    return served[0]


@pytest.fixture()
def base(served):
    app, url = served
    yield url
    app.state.scene_host.close_all()


def _ws(base: str) -> str:
    return base.replace("http://", "ws://")


async def _open_tab(base: str, sid: str, token: str | None = None):
    """A tab's control socket: returns (socket, the server's session message)."""
    query = f"?token={token}" if token else ""
    ws = await connect(f"{_ws(base)}/api/dashboard/sessions/{sid}{query}")
    hello = json.loads(await ws.recv())
    assert hello["type"] == "session", hello
    return ws, hello


async def _closed_with(ws) -> int:
    """The close code the server ends ws with."""
    with pytest.raises(websockets.ConnectionClosed) as exc:
        for _ in range(100):
            await asyncio.wait_for(ws.recv(), 10)
    return exc.value.rcvd.code


def _load(base: str, sid: str, token: str, seq: int = 1, **changes) -> httpx.Response:
    return httpx.post(
        f"{base}/api/figures?session={sid}&seq={seq}", json={**BASE, **changes},
        headers={"X-Walker-Session-Token": token}, timeout=60,
    )  # fmt: skip


def run(coro):
    return asyncio.run(coro)


# ----- sessions are private: the five attacks -----
def test_status_shows_counts_not_session_ids_or_parameters(base):
    """Attack: GET /api/dashboard/status listed every tab's session id and parameters."""

    async def go():
        ws, hello = await _open_tab(base, "victim-status-1")
        assert _load(base, "victim-status-1", hello["token"]).status_code == 200
        text = httpx.get(f"{base}/api/dashboard/status").text
        await ws.close()
        return text

    text = run(go())
    status = json.loads(text)
    assert status["sessions"] == 1
    assert "victim-status-1" not in text and "stiffness" not in text and "token" not in text


def test_another_client_cannot_download_a_tabs_run(base):
    """Attack: with a tab's id, any client downloaded its run (CSV / JSON / 3D)."""

    async def go():
        ws, hello = await _open_tab(base, "victim-download")
        r = _load(base, "victim-download", hello["token"])
        assert r.status_code == 200
        cookie = r.headers["set-cookie"]
        assert "Path=/api/dashboard/sessions/victim-download/" in cookie and "HttpOnly" in cookie
        urls = [
            f"{base}/api/dashboard/sessions/victim-download/{name}"
            for name in ("trajectory.csv", "trajectory.json", "animation.html", "state")
        ]
        stolen = [httpx.get(u).status_code for u in urls]
        guessed = [httpx.get(u, params={"token": "guess"}).status_code for u in urls]
        own = httpx.get(urls[0], params={"token": hello["token"]})
        own_cookie = httpx.get(urls[1], cookies={"walker_session_victim-download": hello["token"]})
        await ws.close()
        return stolen, guessed, own, own_cookie

    stolen, guessed, own, own_cookie = run(go())
    assert stolen == [403] * 4 and guessed == [403] * 4
    assert own.status_code == 200 and own.text.startswith("t,x,y")
    assert own_cookie.status_code == 200 and len(own_cookie.json()["t"]) == 1001


def test_a_second_control_connection_is_refused_and_cannot_pause_or_kill(base):
    """Attacks: with a tab's id another client paused it (its own control socket on that id)
    and killed it (closing that socket deleted the victim's session)."""

    async def go():
        victim, hello = await _open_tab(base, "victim-control")
        assert _load(base, "victim-control", hello["token"]).status_code == 200
        attacker = await connect(f"{_ws(base)}/api/dashboard/sessions/victim-control")
        with pytest.raises(websockets.ConnectionClosed):
            await attacker.send(json.dumps({"type": "pause"}))
            await asyncio.wait_for(attacker.recv(), 10)
        code = attacker.close_code
        await attacker.close()
        await asyncio.sleep(0.3)
        state = httpx.get(
            f"{base}/api/dashboard/sessions/victim-control/state", params={"token": hello["token"]}
        )
        await victim.close()
        return code, state

    code, state = run(go())
    assert code == 4409
    assert state.status_code == 200 and state.json()["playing"]  # still there, still playing


def test_loading_a_run_into_another_tabs_session_needs_its_token(base):
    """Attack: POST /api/figures?session=<victim>&seq=<huge> loaded the attacker's run into the
    victim's scene and froze its later loads."""

    async def go():
        ws, hello = await _open_tab(base, "victim-load")
        assert _load(base, "victim-load", hello["token"], seq=1).status_code == 200
        no_token = httpx.post(
            f"{base}/api/figures?session=victim-load&seq={2**53}", json=BASE, timeout=60
        )
        wrong = _load(base, "victim-load", "not-the-token", seq=2**53)
        mine = _load(base, "victim-load", hello["token"], seq=2, stiffness=12_000.0)
        state = httpx.get(
            f"{base}/api/dashboard/sessions/victim-load/state", params={"token": hello["token"]}
        ).json()
        await ws.close()
        return no_token, wrong, mine, state

    no_token, wrong, mine, state = run(go())
    assert no_token.status_code == 403 and wrong.status_code == 403
    assert mine.status_code == 200 and mine.json()["scene_loaded"] is True
    assert state["seq"] == 2 and state["params"]["stiffness"] == 12_000.0


def test_a_second_viewer_cannot_take_over_a_tabs_3d_view(base):
    """Attack: a second /viser/ws/{id} replaced the tab's own 3D view."""

    async def go():
        ws, hello = await _open_tab(base, "victim-viewer")
        token = hello["token"]
        url = f"{_ws(base)}/viser/ws/victim-viewer"
        first = await connect(f"{url}/{token}", subprotocols=[VISER_PROTOCOL], max_size=None)
        second = await connect(f"{url}/{token}", subprotocols=[VISER_PROTOCOL], max_size=None)
        second_code = await _closed_with(second)
        wrong = await connect(f"{url}/wrong-token", subprotocols=[VISER_PROTOCOL])
        wrong_code = await _closed_with(wrong)
        await first.send(b"")  # still open
        first_open = first.close_code is None
        await first.close()
        await ws.close()
        return second_code, wrong_code, first_open

    second_code, wrong_code, first_open = run(go())
    assert second_code == 4409 and wrong_code == 4403 and first_open


# ----- sessions exist only while their tab is connected -----
def test_no_session_without_a_connected_tab(base, app):
    """Attack 2: POST /api/figures?session=<new id>&seq=1 created a session although no
    websocket ever connected (30 with 600 s runs: 890 MB; 10,000 kept a core busy)."""
    host = app.state.scene_host
    before = len(host.sessions)
    for i in range(20):
        r = httpx.post(f"{base}/api/figures?session=ghost-{i:04d}&seq=1", json=BASE, timeout=60)
        assert r.status_code == 404, r.text
    assert len(host.sessions) == before


def test_a_session_ends_after_its_grace_time_and_resumes_only_with_its_token(base, app):
    """Attack 2: sessions lived for ever. Now one lives while its socket is open plus a grace
    time (for a reconnect, which must bring the token)."""
    host = app.state.scene_host
    saved, host.grace_seconds = host.grace_seconds, 0.5

    async def go():
        ws, hello = await _open_tab(base, "grace-tab")
        await ws.close()
        await asyncio.sleep(0.1)
        assert "grace-tab" in host.sessions  # within the grace time
        thief = await connect(f"{_ws(base)}/api/dashboard/sessions/grace-tab")
        thief_code = await _closed_with(thief)
        back, again = await _open_tab(base, "grace-tab", token=hello["token"])
        assert again["token"] == hello["token"]
        await back.close()
        await asyncio.sleep(1.0)
        return thief_code

    try:
        assert run(go()) == 4403
        assert "grace-tab" not in host.sessions
    finally:
        host.grace_seconds = saved


def test_the_number_of_sessions_is_capped(base, app):
    """Attack 2: no bound on sessions. Beyond the cap a tab is refused with close code 4429
    (the websocket form of 429) and a reason."""
    host = app.state.scene_host
    saved, host.max_sessions = host.max_sessions, 3

    async def go():
        tabs = [await _open_tab(base, f"capped-tab-{i}") for i in range(3)]
        extra = await connect(f"{_ws(base)}/api/dashboard/sessions/capped-tab-x")
        code = await _closed_with(extra)
        reason = extra.close_reason
        for ws, _ in tabs:
            await ws.close()
        return code, reason

    try:
        code, reason = run(go())
        assert code == 4429 and "at most" in reason
    finally:
        host.max_sessions = saved


def test_an_idle_server_does_not_animate(base, app):
    """Attack 2: the animator drew every session at 60 frames/s for good, even with nothing to
    draw (a core at 100 % with 10,000 tabless sessions). With no tab playing it sleeps."""
    host = app.state.scene_host

    async def go():
        ws, hello = await _open_tab(base, "idle-tab")  # connected, nothing loaded
        await asyncio.sleep(0.3)
        t0 = host.ticks
        await asyncio.sleep(2.0)
        idle = host.ticks - t0
        assert _load(base, "idle-tab", hello["token"]).status_code == 200
        t1 = host.ticks
        await asyncio.sleep(1.0)
        playing = host.ticks - t1
        await ws.close()
        return idle, playing

    idle, playing = run(go())
    assert idle <= 4, idle  # about one wake-up a second
    assert playing >= 20, playing  # a playing tab is animated


# ----- control websocket messages -----
def test_binary_frames_and_unknown_types_get_short_errors(base):
    """Crash: a binary frame raised KeyError 'text' and dropped the connection without a close
    frame; an unknown `type` echoed the whole (1 MB) message back."""

    async def go():
        ws, _ = await _open_tab(base, "messages-tab")
        await ws.send(b"\x00\x01binary")
        replies = []
        while len(replies) < 2:
            msg = json.loads(await asyncio.wait_for(ws.recv(), 10))
            if msg["type"] == "error":
                replies.append(msg)
                if len(replies) == 1:
                    await ws.send(json.dumps({"type": "x" * 50_000}))
        await ws.send(json.dumps({"type": "pause"}))  # the connection still works
        await ws.close()
        return replies

    binary, unknown = run(go())
    assert "binary" in binary["detail"]
    assert "unknown control message type" in unknown["detail"]
    assert len(unknown["detail"]) < 400


# ----- cross-site protection -----
def test_websockets_from_another_site_are_refused(base):
    """Cross-site: both websockets accepted Origin https://evil.example, so any page a student
    visits could drive the server."""

    async def go():
        codes = {}
        for path in ("/api/dashboard/sessions/origin-tab", "/viser/ws/origin-tab/t"):
            try:
                ws = await connect(_ws(base) + path, origin="https://evil.example")
                await ws.close()
                codes[path] = 101
            except websockets.InvalidStatus as exc:
                codes[path] = exc.response.status_code
        own, _ = await _open_tab(base, "origin-own")  # no Origin (a script): allowed
        await own.close()
        same = await connect(f"{_ws(base)}/api/dashboard/sessions/origin-same", origin=base)
        assert json.loads(await same.recv())["type"] == "session"
        await same.close()
        allowed = await connect(
            f"{_ws(base)}/api/dashboard/sessions/origin-allowed", origin="http://allowed.example"
        )
        assert json.loads(await allowed.recv())["type"] == "session"
        await allowed.close()
        return codes

    assert set(run(go()).values()) == {403}


def test_requests_from_another_site_and_foreign_hosts_are_refused(base):
    """Cross-site: any Host was accepted (DNS rebinding reaches a loopback server) and
    state-changing requests carried no Origin check."""
    port = base.rsplit(":", 1)[1]
    evil_host = httpx.get(f"{base}/api/health", headers={"Host": "evil.example"})
    assert evil_host.status_code == 421 and "--allow-host" in evil_host.json()["detail"]
    for host in (f"localhost:{port}", f"127.0.0.1:{port}"):
        assert httpx.get(f"{base}/api/health", headers={"Host": host}).status_code == 200
    evil_post = httpx.post(
        f"{base}/api/simulate", json=BASE, headers={"Origin": "https://evil.example"}
    )
    assert evil_post.status_code == 403 and "Origin" in evil_post.json()["detail"]
    own = httpx.post(f"{base}/api/simulate?format=csv", json=BASE, headers={"Origin": base})
    assert own.status_code == 200


def test_security_headers_on_every_answer(base):
    """Cross-site: no X-Content-Type-Options, CSP or framing policy was sent."""
    for path in ("/", "/api/health", "/viser/", "/api/nothing", "/docs"):
        r = httpx.get(base + path)
        assert r.headers["x-content-type-options"] == "nosniff", path
        assert r.headers["x-frame-options"] == "SAMEORIGIN", path
        csp = r.headers["content-security-policy"]
        assert "default-src 'self'" in csp and "frame-ancestors 'self'" in csp, path
        assert "http" not in csp.replace("'self'", ""), path  # no other origin


def test_security_settings_allow_lists():
    sec = Security(bind_host="127.0.0.1", allow_hosts=("proxy.local",),
                   allow_origins=("https://teacher.example",))  # fmt: skip
    assert sec.host_problem("proxy.local:8000") is None
    assert sec.host_problem("[::1]:8000") is None
    assert sec.host_problem("evil.example") is not None
    assert Security(bind_host="0.0.0.0").host_problem("10.0.0.5:8000") is None  # LAN: any
    assert sec.origin_problem("https://teacher.example", "x:1") is None
    assert sec.origin_problem("http://x:1", "x:1") is None
    assert sec.origin_problem("http://x:2", "x:1") is not None
    assert sec.origin_problem(None, "x:1") is None


# ----- the 3D animation export -----
def test_export_is_bounded_one_per_tab_and_cancelled_when_the_client_goes(base, app, monkeypatch):
    """Attack 3: a 600 s run's export cost 20 s of CPU; four at once took 54 s (one global
    lock); 45 fire-and-forget requests delayed /api/figures by 6 s and kept the server busy
    45 s after the clients left. Now: the first MAX_EXPORT_SECONDS only, one export per tab
    (429), its own pool, cancelled when the client leaves."""
    from server.api import limits as L
    from server.dashboard import sessions

    drawn = []
    real = sessions._export_html
    started, finished = threading.Event(), threading.Event()

    def slow_export(traj, cancel):
        started.set()
        drawn.append(threading.current_thread().name)
        cancel.wait(30)  # stands for a long export: returns as soon as it is cancelled
        finished.set()
        return None if cancel.is_set() else "<!doctype html>"

    async def go():
        ws, hello = await _open_tab(base, "export-tab")
        token = hello["token"]
        assert _load(base, "export-tab", token, duration=600.0, sample_dt=0.01).status_code == 200
        url = f"{base}/api/dashboard/sessions/export-tab/animation.html?token={token}"
        monkeypatch.setattr(sessions, "_export_html", slow_export)
        async with httpx.AsyncClient(timeout=30) as client:
            first = asyncio.create_task(client.get(url))
            await asyncio.get_running_loop().run_in_executor(None, started.wait, 10)
            second = await client.get(url)
            first.cancel()  # the client goes away
            with pytest.raises(asyncio.CancelledError):
                await first
        cancelled = await asyncio.get_running_loop().run_in_executor(None, finished.wait, 10)
        monkeypatch.setattr(sessions, "_export_html", real)
        frames = []
        original_draw = sessions.scene.WalkerDrawing.draw

        def counting_draw(self, t):
            frames.append(t)
            return original_draw(self, t)

        monkeypatch.setattr(sessions.scene.WalkerDrawing, "draw", counting_draw)
        full = httpx.get(url, timeout=120)
        await ws.close()
        return second, cancelled, full, frames

    second, cancelled, full, frames = run(go())
    assert second.status_code == 429 and "still running" in second.json()["detail"]
    assert cancelled and app.state.exports.active == 0
    assert drawn == ["walker-export_0"]  # its own pool, not the simulations' threads
    assert full.status_code == 200 and full.text.lstrip().lower().startswith("<!doctype html")
    assert len(frames) <= L.MAX_EXPORT_SECONDS * L.EXPORT_FRAME_RATE + 1
    assert max(frames) <= L.MAX_EXPORT_SECONDS
