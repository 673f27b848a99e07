"""The live view without a browser: frames, the session's controls, the server's token check,
a run directory left resumable and bit-identical after a view, and the notebook widget."""

import asyncio
import json
import threading
import time

import numpy as np
import pytest

import edmd
from conftest import small_state
from edmd.view.frames import decode_frame, encode_frame
from edmd.view.session import ViewSession

CONFIG = """\
[system]
n = 200
packing_fraction = 0.2
seed = 3
[model]
restitution = 0.9
[run]
collisions_per_particle = 2
[record]
thermo_every = 0.5
snapshot_every = 1
"""


def wait_for(predicate, timeout=30.0, what="condition"):
    """Poll ``predicate`` until true; generous timeouts, so a busy machine only slows the test."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.02)
    raise AssertionError(f"timed out waiting for {what}")


def test_frame_round_trip_2d_and_3d(dim):
    state = small_state(dim, seed=2)
    data = encode_frame(state, number=7, collisions_per_particle=1.5, time=0.25, color="speed")
    f = decode_frame(data)
    assert f["number"] == 7 and f["collisions_per_particle"] == 1.5 and f["time"] == 0.25
    assert f["box"] == pytest.approx(tuple(state.box[:2]))
    if dim == 2:
        assert f["n"] == state.n
        np.testing.assert_allclose(f["positions"], state.positions, rtol=1e-6)
        np.testing.assert_allclose(f["radii"], state.diameters / 2, rtol=1e-6)
    else:  # the slice through z = Lz/2: fewer disks, radii at most the spheres'
        assert 0 < f["n"] < state.n and np.all(f["radii"] <= 0.5 + 1e-6)
    assert f["positions"].dtype == np.float32 and len(data) == 32 + 13 * f["n"]
    assert f["colours"].max() > f["colours"].min()  # speeds differ


def test_species_colours():
    d = np.where(np.arange(200) % 2 == 0, 1.0, 1.4)
    state = edmd.State.random(n=200, dim=2, packing_fraction=0.2, diameters=d, seed=1)
    f = decode_frame(encode_frame(state, number=0, collisions_per_particle=0, time=0,
                                  color="species"))
    assert f["categorical"] and set(f["colours"].tolist()) == {0, 1}


def test_session_pause_resume_speed_and_eps():
    sim = edmd.Simulation(small_state(2), restitution=1.0)
    session = ViewSession(sim, collisions_per_frame=50, max_fps=1000).start()
    frames = []
    session.add_listener(lambda kind, p: frames.append(p) if kind == "frame" else None)
    try:
        session.request_frame()
        wait_for(lambda: frames, what="a first frame")
        assert session.collisions == 50
        session.command({"type": "pause"})
        wait_for(lambda: session.paused, what="pause")
        c = session.collisions
        for _ in range(5):
            session.request_frame()
        time.sleep(0.2)
        assert session.collisions == c  # paused: frames are asked for, the run stays put
        session.command({"type": "speed", "collisions_per_frame": 7})
        session.command({"type": "resume"})
        session.request_frame()
        wait_for(lambda: session.collisions == c + 7, what="one frame of 7 collisions")
        session.command({"type": "pause"})
        session.command({"type": "restitution", "eps": 0.8})
        wait_for(lambda: session.eps == 0.8, what="the new ε")
        assert session.branched_at == c + 7 and session.sim is not sim
        assert session.collisions == c + 7  # the counts go on across the new run
        session.command({"type": "resume"})
        session.request_frame()
        wait_for(lambda: session.collisions > c + 7, what="the new run to advance")

        def new_stats():
            session.request_frame()  # statistics come with frames, a few times a second
            return (session.latest_stats or {}).get("eps") == 0.8

        wait_for(new_stats, what="statistics of the new run")
        assert session.latest_stats["haff"] is not None  # inelastic: Haff's line
        session.command({"type": "bogus"})  # ignored, says why
        wait_for(lambda: "ignored" in session.message, what="the ignored message")
    finally:
        session.close()


def test_session_stops_at_the_runs_length():
    sim = edmd.Simulation(small_state(2), restitution=1.0)
    session = ViewSession(sim, collisions_per_frame=30, max_fps=1000, target_collisions=100)
    session.start()
    try:
        for _ in range(10):
            session.request_frame()
            time.sleep(0.01)
        wait_for(lambda: session.paused, what="the stop at the target")
        assert sim.collisions == 100 and session.ended_at_target
    finally:
        session.close()


# ------------------------------------------------------------------------------ the server
aiohttp = pytest.importorskip("aiohttp", reason="the live view's server needs aiohttp: "
                                                 "pip install 'edmd[view]'")


async def _start_server(session, token="secret-token", close_grace=0.2):
    from edmd.view.server import ViewServer

    server = ViewServer(session, token, close_grace=close_grace)
    ready = asyncio.get_running_loop().create_future()
    task = asyncio.ensure_future(server.run("127.0.0.1", 0, on_ready=ready.set_result))
    return server, task, await ready


def test_server_refuses_requests_without_the_token():
    sim = edmd.Simulation(small_state(2), restitution=1.0)
    session = ViewSession(sim, max_fps=1000)

    async def main():
        server, task, url = await _start_server(session)
        assert url.startswith("http://127.0.0.1:") and url.endswith("/secret-token/")
        root = url.rsplit("/secret-token/", 1)[0]
        async with aiohttp.ClientSession() as client:
            for path in ("/", "/ws", "/static/page.js", "/secret-tokeX/", "/secret-tokeX/ws",
                         "/secret/ws", "/favicon.ico", "/x/secret-token/"):
                async with client.get(root + path) as r:
                    assert r.status == 403, path
            with pytest.raises(aiohttp.WSServerHandshakeError):
                await client.ws_connect(root + "/wrong/ws")
            async with client.get(url) as r:
                assert r.status == 200 and "page.js" in await r.text()
                assert r.headers["Referrer-Policy"] == "no-referrer"
            async with client.get(url + "static/draw.js") as r:
                assert r.status == 200
            async with client.ws_connect(url + "ws") as ws:
                hello = json.loads((await ws.receive()).data)
                assert hello["type"] == "hello" and hello["n"] == sim.n
                await ws.send_str(json.dumps({"type": "stop"}))
        await asyncio.wait_for(task, 30)

    try:
        asyncio.run(main())
    finally:
        session.close()


def test_server_frames_are_binary_and_flow_controlled():
    sim = edmd.Simulation(small_state(2), restitution=1.0)
    session = ViewSession(sim, collisions_per_frame=20, max_fps=1000)

    async def main():
        server, task, url = await _start_server(session)
        async with aiohttp.ClientSession() as client:
            async with client.ws_connect(url + "ws") as ws:
                numbers = []
                while len(numbers) < 5:
                    msg = await asyncio.wait_for(ws.receive(), 30)
                    if msg.type == aiohttp.WSMsgType.BINARY:
                        numbers.append(decode_frame(msg.data)["number"])
                        await ws.send_str('{"type": "ack"}')
                assert numbers == sorted(numbers) and len(set(numbers)) == 5
                # the last ack lets one more frame go; without an ack for it nothing more is
                # sent: the page sets the pace
                while (await asyncio.wait_for(ws.receive(), 30)).type != aiohttp.WSMsgType.BINARY:
                    pass
                with pytest.raises(asyncio.TimeoutError):
                    while True:
                        msg = await asyncio.wait_for(ws.receive(), 0.5)
                        assert msg.type != aiohttp.WSMsgType.BINARY
        # the last page closed: the server ends after its grace time
        await asyncio.wait_for(task, 30)

    try:
        asyncio.run(main())
    finally:
        session.close()


def _run(tmp_path, name, extra=()):
    from edmd.runner import run_directory

    (tmp_path / "run.toml").write_text(CONFIG)
    return run_directory(str(tmp_path / "run.toml"), str(tmp_path / name), quiet=True,
                         overrides=list(extra))


def test_view_of_a_run_directory_writes_back_what_was_watched(tmp_path):
    """The view continues a run directory past its length; at the stop the directory holds
    the run to exactly the point watched, bit for bit the same as a run straight there, and
    stays resumable."""
    from edmd.runner import resume_directory
    from edmd.simulation import Simulation
    from edmd.view.launch import view_path

    _run(tmp_path, "a")
    urls, results = [], []
    thread = threading.Thread(target=lambda: results.append(view_path(
        str(tmp_path / "a"), on_ready=urls.append, quiet=True, collisions_per_frame=37,
        close_grace=0.2)))
    thread.start()

    async def watch():
        async with aiohttp.ClientSession() as client:
            async with client.ws_connect(urls[0] + "ws") as ws:
                hello = json.loads((await ws.receive()).data)
                assert hello["status"]["paused"]  # the run is at its length: shown, paused
                await ws.send_str('{"type": "resume"}')
                frames = 0
                while frames < 6:
                    msg = await asyncio.wait_for(ws.receive(), 30)
                    if msg.type == aiohttp.WSMsgType.BINARY:
                        frames += 1
                        await ws.send_str('{"type": "ack"}')
                await ws.send_str('{"type": "stop"}')

    wait_for(lambda: urls, what="the server")
    asyncio.run(watch())
    thread.join(60)
    assert not thread.is_alive()
    result = results[0]
    assert result.written is not None and result.written.status == "finished"
    watched = result.collisions
    assert watched > 200 and result.written.collisions == watched

    # the same run straight to that length
    _run(tmp_path, "b", [f"run.collisions={watched}"])
    a = Simulation.load(tmp_path / "a" / "checkpoint.npz").state
    b = Simulation.load(tmp_path / "b" / "checkpoint.npz").state
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.velocities, b.velocities)
    assert (tmp_path / "a" / "thermo.csv").read_text() == (tmp_path / "b" / "thermo.csv").read_text()
    # and resumable as any run
    more = resume_directory(str(tmp_path / "a"), collisions=watched + 100, quiet=True)
    assert more.status == "finished" and more.collisions == watched + 100


def test_view_of_a_config_writes_nothing(tmp_path):
    from edmd.view.launch import open_source

    (tmp_path / "run.toml").write_text(CONFIG)
    source = open_source(str(tmp_path / "run.toml"), ["system.n=150"])
    assert source.sim.n == 150 and source.run_dir is None and source.target_collisions == 150
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.toml"]


# ------------------------------------------------------------------------------ the widget
def test_widget_follows_the_simulation_and_its_controls():
    pytest.importorskip("anywidget", reason="the notebook widget needs anywidget: "
                                            "pip install 'edmd[view]'")
    import edmd.view

    sim = edmd.Simulation(small_state(2), restitution=0.9)
    widget = edmd.view(sim, max_fps=1e9)  # no frame-rate limit: every trigger sends a frame
    try:
        first = decode_frame(widget.frame)
        assert first["collisions_per_particle"] == 0.0 and widget.hello["n"] == sim.n
        sim.run(collisions=1000)
        after = decode_frame(widget.frame)
        assert after["number"] > first["number"]
        assert after["collisions_per_particle"] == pytest.approx(2 * 1000 / sim.n)
        assert not np.array_equal(after["positions"], first["positions"])
        widget.refresh()
        assert widget.stats["c"] == pytest.approx(2 * 1000 / sim.n)
        assert widget.stats["haff"] is not None  # inelastic: Haff's line
        # the widget's own controls: resume plays in a thread, pause stops it
        widget._on_message(widget, {"type": "resume"}, [])
        wait_for(lambda: sim.collisions > 1000, what="the player")
        for _ in range(3):
            widget._on_message(widget, {"type": "ack"}, [])
        widget._on_message(widget, {"type": "pause"}, [])
        wait_for(lambda: widget.status.get("paused") is True, what="pause")
        assert decode_frame(widget.frame)["collisions_per_particle"] > after["collisions_per_particle"]
    finally:
        widget.close()
    assert sim.observers == []
