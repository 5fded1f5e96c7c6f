"""The report of the README's first command (`robocell demo` -> ./robocell-demo/), in Chromium.

Runs only when that directory exists (or ROBOCELL_DEMO_DIR points to an optimize output); leaves
tests/artifacts/demo-report.png."""
import os
from pathlib import Path

import pytest

from robocell.report.browser import find_chromium, image_stats, snapshot

DEMO = Path(os.environ.get("ROBOCELL_DEMO_DIR", Path(__file__).resolve().parents[2] / "robocell-demo"))


@pytest.mark.skipif(not (DEMO / "report.html").exists(),
                    reason=f"no {DEMO}/report.html (run `robocell demo` first)")
@pytest.mark.slow
@pytest.mark.skipif(find_chromium() is None, reason="chromium not installed (run .ci/browser.sh)")
def test_demo_report_renders(artifacts):
    pytest.importorskip("websockets")
    report = DEMO / "report.html"
    png = artifacts / "demo-report.png"
    snap = snapshot(report.resolve().as_uri(), png, expressions={
        "sections": "[...document.querySelectorAll('section h2')].map(e => e.textContent)",
        "diagrams": "document.querySelectorAll('.coordination svg').length",
        "station": "document.querySelectorAll('#fig-station svg').length"})
    print(f"demo report screenshot: {png}")
    assert snap.requests == [report.resolve().as_uri()]
    assert not snap.failed and not snap.exceptions
    assert "Station" in snap.values["sections"] and snap.values["station"] == 1
    assert snap.values["diagrams"] >= 1
    std, colours = image_stats(png)
    assert std > 10 and colours > 50
