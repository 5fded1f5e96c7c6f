"""Trust (issue 26): `robocell verify` recomputes every headline figure of plan.json, an
unreadable plan is bad input (exit 2), and the report marks a plan that fails verification.

The plan is a real one, written by `robocell optimize examples/station.yaml --time-limit 20`
(2 robots, 10 tasks, 2 zones, 2 synchronization points), stored in tests/pipeline/data/ so the
tests need no optimizer run."""
import copy
import json
from pathlib import Path

import pytest

from robocell.cli import main
from robocell.pipeline.verify import check_headlines, verify
from robocell.station import load_station

ROOT = Path(__file__).resolve().parents[2]
PLAN = Path(__file__).resolve().parent / "data" / "example-station-plan.json"
STATION = ROOT / "examples" / "station.yaml"


@pytest.fixture(scope="module")
def station():
    return load_station(str(STATION))


@pytest.fixture(scope="module")
def plan():
    return json.loads(PLAN.read_text())


def _set(plan, path, value):
    obj = plan
    for k in path[:-1]:
        obj = obj[k]
    obj[path[-1]] = value(obj[path[-1]]) if callable(value) else value


TAMPERED = {
    "cycle_time": (("cycle_time",), 5.0),
    "cycle_time_up": (("cycle_time",), lambda x: x + 1.0),
    "schedule_makespan": (("schedule_makespan",), 5.0),
    "schedule_makespan_up": (("schedule_makespan",), lambda x: x + 2.0),
    "lower_bound": (("lower_bound",), 5.0),
    "lower_bound_up": (("lower_bound",), lambda x: x + 0.3),
    "lower_bound_above_cycle": (("lower_bound",), 50.0),
    "bound_record": (("bounds", "routing_exact"), lambda x: x + 0.2),
    "above_lower_bound": (("above_lower_bound",), lambda x: x / 2),
    "counts_tasks": (("counts", "tasks"), 9),
    "counts_zones": (("counts", "zones"), 0),
    "counts_sync_points": (("counts", "sync_points"), 0),
    "counts_robots": (("counts", "robots"), 3),
    "sync_num_points": (("sync", "num_points"), 1),
    "sync_num_zones": (("sync", "num_zones"), 5),
    "task_start": (("robots", 0, "tasks", 0, "start"), lambda x: x + 0.5),
    "task_process_time": (("robots", 0, "tasks", 0, "process_time"), lambda x: x / 2),
    "segment_start": (("robots", 0, "segments", 3, "start"), lambda x: x - 0.4),
    "robustness_mean": (("robustness", "policies", "fifo", "stats", "mean"), lambda x: x - 1.0),
    "robustness_deadlocks": (("robustness", "policies", "fifo", "deadlocks"), 3),
}


def test_real_plan_verifies(station, plan):
    rep = verify(station, plan)
    assert rep.ok, rep.violations
    assert check_headlines(plan) == []
    assert plan["zones"] and plan["sync_points"]      # the interesting case: waits and signals


@pytest.mark.parametrize("name", sorted(TAMPERED))
def test_every_tampered_headline_fails_verify(station, plan, name):
    path, value = TAMPERED[name]
    bad = copy.deepcopy(plan)
    _set(bad, path, value)
    viol = check_headlines(bad)
    assert viol, f"{name} tampered and not caught"
    assert verify(station, bad).violations


def test_cli_verify_fails_the_issue_plan(tmp_path, capsys, plan):
    """The issue's case: 12.13 s written as 5.0 in cycle_time and lower_bound -> exit 1."""
    bad = copy.deepcopy(plan)
    bad["cycle_time"] = bad["lower_bound"] = 5.0
    f = tmp_path / "plan.json"
    f.write_text(json.dumps(bad))
    assert main(["verify", str(STATION), str(f)]) == 1
    err = capsys.readouterr().err
    assert "cycle_time 5.0" in err and "lower_bound 5.0" in err


@pytest.mark.parametrize("text", ["", '{"robocell_version": "0.1', "{}", "[1]",
                                  '{"cycle_time": NaN}', "\xff\xfe"])
def test_unreadable_plan_is_bad_input(tmp_path, capsys, text):
    f = tmp_path / "plan.json"
    f.write_bytes(text.encode("latin-1"))
    assert main(["verify", str(STATION), str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "plan.json" in err and "Traceback" not in err


def test_nan_in_a_real_plan_is_bad_input(tmp_path, capsys, plan):
    text = json.dumps(plan).replace(f'"cycle_time": {plan["cycle_time"]}', '"cycle_time": NaN', 1)
    assert "NaN" in text
    f = tmp_path / "plan.json"
    f.write_text(text)
    assert main(["verify", str(STATION), str(f)]) == 2
    assert "NaN" in capsys.readouterr().err


def test_report_marks_a_plan_that_fails_verify(tmp_path, station, plan):
    from robocell.report.html import write_report
    bad = copy.deepcopy(plan)
    bad["cycle_time"] = 5.0
    html = write_report(bad, tmp_path, station=station).read_text()
    assert 'id="verify-failed"' in html and "FAILS verification" in html
    assert "cycle_time 5.0" in html
    good = write_report(plan, tmp_path, station=station).read_text()
    assert 'id="verify-failed"' not in good and 'id="verify-ok"' in good
    # the title carries the station's name, not the file path
    assert "<title>robocell report: example-2r</title>" in good


def test_report_cli_runs_the_full_verify(tmp_path, capsys, plan):
    bad = copy.deepcopy(plan)
    bad["robots"][0]["tasks"] = bad["robots"][0]["tasks"][1:]      # a task dropped
    (tmp_path / "plan.json").write_text(json.dumps(bad))
    assert main(["report", str(tmp_path), "--station", str(STATION)]) == 1
    html = (tmp_path / "report.html").read_text()
    assert 'id="verify-failed"' in html and "done 0 times" in html
