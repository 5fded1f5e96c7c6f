"""The viser viewer served on 127.0.0.1, loaded by a real headless Chromium; the CLI stops on Ctrl-C."""
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from urllib.parse import urlparse

import pytest

viser = pytest.importorskip("viser", reason="viser not installed (pip install 'robocell[viewer]')")

from robocell.report.browser import find_chromium, image_stats, snapshot  # noqa: E402


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def viewer(plan, station):
    from robocell.viewer.app import Viewer
    v = Viewer(plan, station, port=free_port(), voxel=0.12)
    yield v
    v.stop()


def test_viewer_state_and_host(viewer, plan):
    assert viewer.server.get_host() == "127.0.0.1"
    robot = next(r for r in plan["robots"] if r["waits"])
    w = robot["waits"][0]
    state = viewer.show(w["start"] + w["duration"] / 2)
    assert state[robot["name"]].startswith("WAITS")
    assert viewer._wait_marks[robot["name"]].visible
    assert "WAITS" in viewer.gui_state.content
    viewer.playing, viewer.speed = True, 2.0
    t0 = viewer.t
    viewer.step(0.5)
    assert viewer.t == pytest.approx(t0 + 1.0)
    viewer.playing = False


@pytest.mark.skipif(find_chromium() is None, reason="chromium not installed (run .ci/browser.sh)")
def test_viewer_renders_in_chromium(viewer, plan, artifacts):
    robot = next(r for r in plan["robots"] if r["waits"])
    w = robot["waits"][0]
    viewer.show(w["start"] + w["duration"] / 2)
    png = artifacts / "viewer.png"
    t_start = viewer.t
    viewer.speed = 0.02           # slow: the screenshot still shows the wait
    loop = threading.Thread(target=viewer.run, kwargs={"fps": 10}, daemon=True)
    loop.start()
    click_play = ("[...document.querySelectorAll('button')].find(b => b.textContent.includes('Play'))"
                  ".click() || true")
    snap = snapshot(viewer.url, png, webgl=True, full_page=False, settle=3.0, timeout=40, actions=[click_play],
                    wait_for="document.body.innerText.includes('Time (s)') && "
                             "document.body.innerText.includes('WAITS')",
                    expressions={"canvas": "document.querySelectorAll('canvas').length",
                                 "text": "document.body.innerText"})
    print(f"viewer screenshot: {png}")
    # the Play button clicked in the browser reached the server over the websocket: the replay runs
    assert viewer.playing and viewer.t > t_start, (viewer.playing, viewer.t, t_start)
    viewer.playing = False
    assert snap.waited, "the GUI panel with the replay state never appeared"
    network = [u for u in snap.requests if urlparse(u).scheme not in ("data", "blob")]
    hosts = {urlparse(u).hostname for u in network}
    assert hosts == {"127.0.0.1"}, [u[:80] for u in network]   # nothing fetched from elsewhere
    assert not snap.failed and not snap.exceptions, (snap.failed, snap.exceptions)
    assert snap.values["canvas"] >= 1
    for text in ("Play / pause", "Shared volumes", "Speed", robot["name"]):
        assert text in snap.values["text"]
    std, colours = image_stats(png)
    assert std > 10 and colours > 200, (std, colours)   # a 3D scene, not a blank page
    # the coloured robots are drawn in the 3D view (left of the GUI panel, below the WebGL notice)
    import numpy as np
    from PIL import Image
    img = np.asarray(Image.open(png).convert("HSV"))[160:, :900]
    saturated = (img[..., 1] > 120) & (img[..., 2] > 60)
    assert saturated.mean() > 0.01, saturated.mean()


def test_cli_view_prints_url_and_stops_on_ctrl_c(tmp_path):
    port = free_port()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "robocell.cli", "view", str(tmp_path), "--example",
                             "--port", str(port)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)
    try:
        line = ""
        end = time.monotonic() + 60
        while "robocell view: http://" not in line and time.monotonic() < end and proc.poll() is None:
            line = proc.stdout.readline()
        assert f"http://127.0.0.1:{port}" in line, (line, proc.poll())
        import urllib.request
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as r:
            assert r.status == 200
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, (proc.returncode, err[-2000:])
    assert "stopped" in err and "Traceback" not in err
