"""The HTML report: content, offline-ness, the CLI, and a real headless Chromium rendering it."""
import json
import re

import pytest

from robocell.report import read_plan, write_report
from robocell.report.browser import find_chromium, image_stats, snapshot
from robocell.report.html import write_plan
from robocell.errors import StationError


@pytest.fixture(scope="module")
def report(tmp_path_factory, plan, station):
    out = tmp_path_factory.mktemp("report")
    write_plan(plan, out)
    return write_report(plan, out, station=station)


def test_report_is_self_contained(report, plan):
    text = report.read_text()
    # nothing the browser would fetch: no src/href to another file or host, no <script>, no @import
    assert not re.search(r'(src|href)\s*=\s*"(?!#|data:)', text)
    assert "<script" not in text and "@import" not in text and "url(http" not in text
    assert "default-src 'none'" in text       # and the page forbids requests anyway
    for sid in ("summary", "gantt", "coordination", "station", "robustness", "programs", "plc"):
        assert f'id="{sid}"' in text
    assert text.count('class="figure coordination"') == 3        # R1xR2, R1xR3, R2xR3 share zones
    assert 'id="fig-gcd3d"' in text
    for sp in plan["sync_points"]:
        assert sp["signal"] in text
    assert f"{plan['cycle_time']:.2f} s" in text


def test_programs_carry_every_interlock(report, plan):
    from robocell.report.html import program_listing
    for r in plan["robots"]:
        listing = program_listing(plan, r)
        for e in r["sync"]:
            word = "WAIT_SIGNAL" if e["kind"] == "wait" else "SET_SIGNAL"
            assert re.search(rf"{word}\s+{e['signal']}\b", listing), (r["name"], e)
        assert listing.count("PROCESS") == len(r["tasks"])


def test_report_without_station_still_written(tmp_path, plan):
    bare = dict(plan, station="no-such-station-xyz")
    path = write_report(bare, tmp_path)
    text = path.read_text()
    assert "Station views not drawn" in text and 'id="fig-gantt"' in text


def test_cli_report_and_missing_plan(tmp_path, capsys):
    from robocell.cli import main
    assert main(["report", str(tmp_path / "x"), "--example"]) == 0
    assert capsys.readouterr().out.strip() == str(tmp_path / "x" / "report.html")
    assert (tmp_path / "x" / "report.html").exists()
    assert json.loads((tmp_path / "x" / "plan.json").read_text())["robots"]
    assert main(["report", str(tmp_path / "empty")]) == 2
    err = capsys.readouterr().err
    assert "no plan.json" in err and "Traceback" not in err
    with pytest.raises(StationError):
        read_plan(tmp_path / "empty")


@pytest.mark.skipif(find_chromium() is None, reason="chromium not installed (run .ci/browser.sh)")
def test_report_renders_in_chromium(report, artifacts):
    pytest.importorskip("websockets", reason="the DevTools client needs websockets (pip install websockets)")
    png = artifacts / "report.png"
    snap = snapshot(report.as_uri(), png, expressions={
        "svgs": "document.querySelectorAll('svg').length",
        "sections": "[...document.querySelectorAll('section h2')].map(e => e.textContent)",
        "gantt_width": "document.querySelector('#fig-gantt svg').getBoundingClientRect().width",
        "plc_rows": "document.querySelectorAll('table.plc tbody tr').length",
    })
    print(f"report screenshot: {png}")
    assert snap.requests == [report.as_uri()]          # only the file itself was loaded
    assert not snap.failed and not snap.exceptions and not snap.console_errors
    assert snap.values["svgs"] >= 7
    assert snap.values["sections"][:7] == ["Summary", "Gantt chart", "Coordination diagrams", "Station",
                                           "Robustness", "Programs with interlocks", "PLC interlock table"]
    assert snap.values["gantt_width"] > 600
    assert snap.values["plc_rows"] > 0
    std, colours = image_stats(png)
    assert std > 10 and colours > 50, (std, colours)   # a blank page has std ~0 and a few colours


def test_example_plan_matches_the_plan_schema(plan):
    export = pytest.importorskip("robocell.export.plan")
    assert export.validate_plan(plan) == []
    assert export.check_plan(plan) == []


def test_report_shows_robot_language_programs(report, plan):
    pytest.importorskip("robocell.export.programs")
    text = report.read_text()
    assert text.count('class="exported"') == 2 * len(plan["robots"]) + 1   # .mod + .src each, csv
    assert "MODULE" in text and "interlocks.csv" in text
