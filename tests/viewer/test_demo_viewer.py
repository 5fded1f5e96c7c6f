"""The viewer on the README's first command's output (./robocell-demo/), in Chromium.

Runs only when that directory exists (or ROBOCELL_DEMO_DIR is set); leaves
tests/artifacts/demo-viewer.png."""
import os
import socket
from pathlib import Path

import pytest

pytest.importorskip("viser", reason="viser not installed (pip install 'robocell[viewer]')")
from robocell.report.browser import find_chromium, image_stats, snapshot  # noqa: E402

DEMO = Path(os.environ.get("ROBOCELL_DEMO_DIR", Path(__file__).resolve().parents[2] / "robocell-demo"))


@pytest.mark.skipif(not (DEMO / "plan.json").exists(), reason=f"no {DEMO}/plan.json (run `robocell demo` first)")
@pytest.mark.slow
@pytest.mark.skipif(find_chromium() is None, reason="chromium not installed (run .ci/browser.sh)")
def test_demo_viewer_renders(artifacts):
    from robocell.report.html import read_plan, resolve_station
    from robocell.viewer.app import Viewer
    plan = read_plan(DEMO)
    station, note = resolve_station(plan)
    assert station is not None, note
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    viewer = Viewer(plan, station, port=port, voxel=0.2)     # coarse volumes: a quick start-up
    try:
        waits = [(r["name"], w) for r in plan["robots"] for w in r["waits"]]
        t = waits[0][1]["start"] + waits[0][1]["duration"] / 2 if waits else plan["cycle_time"] / 2
        viewer.show(t)
        png = artifacts / "demo-viewer.png"
        snap = snapshot(viewer.url, png, webgl=True, full_page=False, settle=3.0, timeout=60,
                        wait_for="document.body.innerText.includes('Time (s)')")
        print(f"demo viewer screenshot: {png}")
        assert snap.waited and not snap.failed and not snap.exceptions
        std, colours = image_stats(png)
        assert std > 10 and colours > 200
    finally:
        viewer.stop()
