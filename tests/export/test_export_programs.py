"""Exporters parse back to the plan's sequence of motions and signals; the exported programs,
executed with the delay model, reproduce the plan's cycle time."""
import numpy as np
import pytest

from robocell.export.fixtures import make_plan
from robocell.export.programs import (export_programs, krl_program, parse_interlocks, parse_krl,
                                      parse_rapid, rapid_module)
from robocell.sync import sync_cycle_time


@pytest.fixture(scope="module", params=[0, 1, 2])
def plan(request):
    return make_plan(seed=request.param, num_robots=2 + request.param, num_tasks=3,
                     num_zones=4 + 2 * request.param, runs=20)


def expected_steps(plan, name):
    """From the plan's segments and its sync_points (not the robots' own sync lists)."""
    robot = next(r for r in plan["robots"] if r["name"] == name)
    sets, waits = {}, {}
    for p in plan["sync_points"]:
        if p["set_by"] == name:
            sets.setdefault(p["after_segment"] + 1, []).append(p["signal"])
        if p["waited_by"] == name:
            waits.setdefault(p["before_segment"], []).append(p["signal"])
    out = []
    segs = robot["segments"]
    for v in range(len(segs) + 1):
        out += [("set", s) for s in sorted(sets.get(v, []))]
        out += [("wait", s) for s in sorted(waits.get(v, []))]
        if v == len(segs):
            break
        seg = segs[v]
        if seg["kind"] == "process":
            out.append(("process", seg["task"], seg["duration"]))
            continue
        pts = [seg["q_start"], *seg.get("waypoints", []), seg["q_end"]]
        d = [max(abs(a - b) for a, b in zip(p, q)) for p, q in zip(pts, pts[1:])]
        for q, share in zip(pts[1:], d):
            out.append(("move", tuple(q), seg["duration"] * share / sum(d)))
    return out


def assert_same(parsed, expected):
    assert [s[0] for s in parsed] == [s[0] for s in expected]
    for got, want in zip(parsed, expected):
        if got[0] == "move":
            assert np.allclose(got[1], want[1], atol=1e-7), (got, want)
            assert got[2] == pytest.approx(want[2], abs=1e-6)
        elif got[0] == "process":
            assert got[1] == want[1] and got[2] == pytest.approx(want[2], abs=1e-6)
        else:
            assert got == want


def test_rapid_round_trip(plan):
    for r in plan["robots"]:
        prog = parse_rapid(rapid_module(plan, r["name"]))
        assert prog.name == r["name"]
        assert np.allclose(prog.home, r["home"], atol=1e-7)
        assert_same(prog.steps, expected_steps(plan, r["name"]))


def test_krl_round_trip(plan):
    for r in plan["robots"]:
        text = krl_program(plan, r["name"])
        assert "WAIT FOR $IN[" in text or not any(e["kind"] == "wait" for e in r["sync"])
        prog = parse_krl(text)
        assert prog.name == r["name"]
        assert_same(prog.steps, expected_steps(plan, r["name"]))


def test_interlock_table_round_trip(plan, tmp_path):
    files = export_programs(plan, tmp_path)
    names = {r["name"] for r in plan["robots"]}
    assert set(files) == {f"{n}.mod" for n in names} | {f"{n}.src" for n in names} | {"interlocks.csv"}
    rows = parse_interlocks(files["interlocks.csv"].read_text())
    assert [{k: v for k, v in row.items() if k != "io"} for row in rows] == plan["sync_points"]
    # the I/O numbers in the table are the ones the KRL programs use
    for row in rows:
        setter = parse_krl(files[f"{row['set_by']}.src"].read_text())
        waiter = parse_krl(files[f"{row['waited_by']}.src"].read_text())
        assert setter.signals[row["signal"]] == waiter.signals[row["signal"]] == row["io"]


def test_exported_programs_reproduce_cycle_time(plan):
    """Execute the parsed RAPID programs (steps as segments, signals as waits) with the plan's
    delay model: the cycle time is the plan's."""
    durations, set_at, wait_at = {}, {}, []
    for r in plan["robots"]:
        steps = parse_rapid(rapid_module(plan, r["name"])).steps
        d = []
        pending = []
        for s in steps:
            if s[0] in ("move", "process"):
                for sig in pending:
                    wait_at.append((sig, r["name"], len(d)))
                pending = []
                d.append(s[2])
            elif s[0] == "set":
                set_at[s[1]] = (r["name"], len(d) - 1)
            else:
                pending.append(s[1])
        durations[r["name"]] = d
    points = [(*set_at[sig], who, k) for sig, who, k in wait_at]
    sync = plan["sync"]
    _, ct = sync_cycle_time(durations, points, stop_time=sync["stop_time"],
                            comm_time=sync["comm_time"])
    assert ct == pytest.approx(plan["cycle_time"], abs=1e-5)


def test_parsers_reject_foreign_text():
    with pytest.raises(ValueError):
        parse_rapid("MODULE X\n  PROC main()\n    MoveL p10, v100, z10, tool0;\n  ENDPROC\nENDMODULE\n")
    with pytest.raises(ValueError):
        parse_krl("DEF X( )\n  LIN {X 1}\nEND\n")


def test_check_programs_detects_edits(plan, tmp_path):
    from robocell.export.programs import check_programs
    export_programs(plan, tmp_path)
    assert check_programs(plan, tmp_path) == []
    name = plan["robots"][0]["name"]
    mod = tmp_path / "programs" / f"{name}.mod"
    text = mod.read_text()
    if "WaitDI" in text:
        mod.write_text("\n".join(l for l in text.splitlines() if "WaitDI" not in l))
    else:
        mod.write_text(text.replace("\\T:=", "\\T:=1", 1))
    assert check_programs(plan, tmp_path) != []
    (tmp_path / "programs" / "interlocks.csv").unlink()
    assert any("missing" in e for e in check_programs(plan, tmp_path))
