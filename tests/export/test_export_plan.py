"""plan.json schema, consistency checks and the atomic writer."""
import copy
import json
import math
import os
import stat

import pytest

from robocell.export.fixtures import make_plan
from robocell.export.plan import (PlanError, check_plan, read_plan, schema_path, validate_plan,
                                  write_plan)


@pytest.fixture(scope="module")
def plan():
    return make_plan(seed=3, num_robots=3, num_tasks=3, num_zones=6, runs=30)


def test_fixture_plan_is_valid(plan):
    assert validate_plan(plan) == []
    assert check_plan(plan) == []
    assert plan["cycle_time"] >= plan["schedule_makespan"] - 1.0   # idle may shrink it
    assert plan["sync"]["num_points"] == len(plan["sync_points"])


def test_schema_is_shipped_and_matches_contract_layout():
    schema = json.loads(schema_path().read_text())
    for key in ("station", "status", "cycle_time", "lower_bound", "baseline", "robots",
                "sync_points", "stages"):
        assert key in schema["required"]
    robot = schema["$defs"]["robot"]
    assert {"name", "tasks", "trajectory", "waits", "sync"} <= set(robot["required"])


def test_report_example_plan_validates():
    fixture = pytest.importorskip("robocell.report.fixture")
    p = fixture.example_plan(robustness_runs=5)
    assert validate_plan(p) == []


@pytest.mark.parametrize("mutate, where", [
    (lambda p: p.pop("robots"), "robots"),
    (lambda p: p.__setitem__("status", "great"), "$.status"),
    (lambda p: p["robots"][0]["segments"][0].__setitem__("kind", "jump"), "$.robots[0].segments[0].kind"),
    (lambda p: p["sync_points"].append({"signal": "X"}), "$.sync_points"),
    (lambda p: p["robots"][1].__setitem__("trajectory", [[0.0]]), "$.robots[1].trajectory[0]"),
    (lambda p: p.__setitem__("cycle_time", -1.0), "$.cycle_time"),
])
def test_invalid_plans_are_rejected(plan, tmp_path, mutate, where):
    bad = copy.deepcopy(plan)
    mutate(bad)
    errors = validate_plan(bad)
    assert errors and any(where.split(".")[-1] in e for e in errors)
    target = tmp_path / "plan.json"
    target.write_text("old")
    with pytest.raises(PlanError, match="plan.schema.json"):
        write_plan(bad, target)
    assert target.read_text() == "old"               # untouched
    assert sorted(os.listdir(tmp_path)) == ["plan.json"]   # no temp file left


def test_nan_is_rejected(plan, tmp_path):
    bad = copy.deepcopy(plan)
    bad["cycle_time"] = math.nan
    with pytest.raises(PlanError, match="NaN"):
        write_plan(bad, tmp_path / "p.json")
    assert not (tmp_path / "p.json").exists()


def test_write_and_read_back(plan, tmp_path):
    import numpy as np
    p = copy.deepcopy(plan)
    p["robots"][0]["home"] = np.array(p["robots"][0]["home"])     # numpy values are converted
    p["counts"]["tasks"] = np.int64(p["counts"]["tasks"])
    path = write_plan(p, tmp_path / "out" / "plan.json")
    back = read_plan(path)
    assert back["robots"][0]["home"] == pytest.approx(plan["robots"][0]["home"])
    assert back["sync_points"] == plan["sync_points"]
    mode = stat.S_IMODE(os.stat(path).st_mode)
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask                    # usual permissions, not mkstemp's 0600
    assert sorted(os.listdir(tmp_path / "out")) == ["plan.json"]


def test_check_plan_finds_inconsistencies(plan):
    bad = copy.deepcopy(plan)
    # drop a wait instruction that a sync point announces
    for r in bad["robots"]:
        waits = [e for e in r["sync"] if e["kind"] == "wait"]
        if waits:
            r["sync"].remove(waits[0])
            break
    assert any("no wait instruction" in e for e in check_plan(bad))
    bad = copy.deepcopy(plan)
    bad["cycle_time"] += 1.0
    assert any("cycle_time" in e for e in check_plan(bad))
    bad = copy.deepcopy(plan)
    bad["robots"][0]["segments"][1]["start"] = 0.0
    assert any("starts before" in e for e in check_plan(bad))


def test_robot_entry_trajectory_consistent(plan):
    import numpy as np
    for r in plan["robots"]:
        traj = np.array(r["trajectory"])
        t = traj[:, 0]
        assert np.all(np.diff(t) >= -1e-12)

        def q_at(x):
            return np.array([np.interp(x, t, traj[:, 1 + j]) for j in range(traj.shape[1] - 1)])

        for s in r["segments"]:
            assert np.allclose(q_at(s["start"] + 1e-12), s["q_start"], atol=1e-6)
            assert np.allclose(q_at(s["start"] + s["duration"] - 1e-12), s["q_end"], atol=1e-6)
            for wp in s.get("waypoints", []):        # the path passes its waypoints
                inside = (t >= s["start"]) & (t <= s["start"] + s["duration"])
                assert np.min(np.abs(traj[inside, 1:] - wp).max(axis=1)) < 1e-9
        for w in r["waits"]:                           # standing still while waiting
            k = w["before_segment"]
            q = r["segments"][k]["q_start"]
            for x in np.linspace(w["start"], w["start"] + w["duration"], 5):
                assert np.allclose(q_at(x), q, atol=1e-9)
