"""The whole pipeline on the small built-in station, checked by the independent verifier and the
program parsers; the verifier must also catch broken plans."""
import copy
import dataclasses
import json

import numpy as np
import pytest

from robocell.cli import main
from robocell.export.plan import read_plan
from robocell.pipeline.optimize import optimize
from robocell.pipeline.verify import verify
from robocell.station import load_station


@pytest.fixture(scope="module")
def station():
    return load_station("cell-2r")


@pytest.fixture(scope="module")
def optimized(station):
    return optimize(station, time_limit=20, seed=0, runs=200)


def test_plan_is_verified_and_consistent(station, optimized):
    plan = optimized.plan
    rep = verify(station, plan)
    assert rep.ok, rep.violations
    assert rep.num_distance_queries > 0
    # every task once, cycle time at least the proven lower bound, baseline reported
    done = sorted(t["name"] for r in plan["robots"] for t in r["tasks"])
    assert done == sorted(station.task_names)
    assert plan["lower_bound"] <= plan["cycle_time"] + 1e-6
    assert plan["baseline"]["cycle_time"] >= plan["lower_bound"] - 1e-6
    # the executed cycle time is the latest end of any robot's last segment
    ends = [r["segments"][-1]["start"] + r["segments"][-1]["duration"] for r in plan["robots"]]
    assert max(ends) == pytest.approx(plan["cycle_time"], abs=1e-5)
    # fixed order never collides under perturbation
    assert plan["robustness"]["policies"]["fixed_order"]["collisions"] == 0


def test_verify_catches_broken_plans(station, optimized):
    plan = optimized.plan
    # a task dropped
    bad = copy.deepcopy(plan)
    bad["robots"][0]["tasks"].pop()
    assert any("done 0 times" in v for v in verify(station, bad).violations)
    # the same plan in a cell where R2 stands 0.3 m beside R1: the robots collide
    r1, r2 = station.robots[0], station.robots[1]
    T = r1.T_world_base.copy()
    T[:3, 3] += np.array([0.0, 0.3, 0.0])
    moved = dataclasses.replace(station, robots=(r1, dataclasses.replace(r2, T_world_base=T)))
    viol = verify(moved, plan).violations
    assert any(f"{r1.name} vs {r2.name}" in v for v in viol), viol
    # joint limit violated
    bad = copy.deepcopy(plan)
    bad["robots"][0]["trajectory"][1][1] = 10.0
    assert any("outside" in v or "speed" in v for v in verify(station, bad).violations)
    # a zone whose order no signal enforces
    if plan["zones"]:
        bad = copy.deepcopy(plan)
        bad["sync_points"] = []
        assert any("not enforced" in v for v in verify(station, bad).violations)


def test_cli_optimize_and_verify(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["optimize", "cell-2r", "--out", str(out), "--time-limit", "15", "--runs", "50"]) == 0
    plan = read_plan(out / "plan.json")
    assert (out / "report.html").exists()
    assert any(p.suffix == ".mod" for p in (out / "programs").iterdir())
    assert (out / "programs" / "interlocks.csv").exists()
    capsys.readouterr()
    assert main(["verify", "cell-2r", str(out / "plan.json")]) == 0
    assert "verified" in capsys.readouterr().out
    # a tampered plan fails verification with exit code 1
    plan["robots"][0]["tasks"] = plan["robots"][0]["tasks"][1:]
    (tmp_path / "bad.json").write_text(json.dumps(plan))
    assert main(["verify", "cell-2r", str(tmp_path / "bad.json")]) == 1


def test_out_folder_with_other_files_is_refused(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    assert main(["optimize", "cell-2r", "--out", str(out)]) == 2
    assert "not an earlier robocell output" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "keep me"


def test_bad_station_file_is_one_line_error(tmp_path, capsys):
    f = tmp_path / "st.yaml"
    f.write_text("name: x\nrobots: []\nbogus_key: 1\n")
    out = tmp_path / "o"
    code = main(["optimize", str(f), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "st.yaml" in err
    assert not out.exists()


def test_example_station_with_same_robot_precedence_verifies():
    """examples/station.yaml has a same_robot precedence and shared zones: the plan keeps both."""
    from pathlib import Path
    path = Path(__file__).resolve().parents[2] / "examples" / "station.yaml"
    st = load_station(str(path))
    assert any(p.same_robot for p in st.precedences)
    res = optimize(st, time_limit=15, seed=0, runs=100)
    rep = verify(st, res.plan)
    assert rep.ok, rep.violations
    # robustness completion: no colliding segment pair can run at the same time under the
    # synchronization signals, whatever the timing (the oracle is the certified pair check)
    from robocell.pipeline.coordinate import _never, candidate_pairs, concurrent_pairs, make_oracle
    co, ctx = res.coordinated, res.context
    names = list(co.programs)
    F = concurrent_pairs(names, [len(co.programs[n].segments) for n in names], co.sync.arcs())
    oracle = make_oracle(ctx, co.programs)
    kept_apart = 0
    for ra, i, rb, j in candidate_pairs(ctx, co.programs):
        if oracle(ra, i, rb, j):
            assert _never(F, names, ra, i, rb, j), (ra, i, rb, j)
            kept_apart += 1
    assert kept_apart > 0   # the example station has robots that must be kept apart


def test_same_seed_same_plan(station, optimized):
    """The pipeline's searches stop on work budgets, not on the clock: a second run with the same
    seed gives the same plan (unless a time cap cut a search, which plan.json then lists)."""
    again = optimize(station, time_limit=20, seed=0, runs=200).plan
    first = optimized.plan
    assert isinstance(first["limits_hit"], list)
    if first["limits_hit"] or again["limits_hit"]:
        pytest.skip(f"time caps cut a search on this machine: {first['limits_hit']} / "
                    f"{again['limits_hit']}")
    assert again["cycle_time"] == first["cycle_time"]
    assert again["lower_bound"] == first["lower_bound"]
    for a, b in zip(first["robots"], again["robots"]):
        assert [t["name"] for t in a["tasks"]] == [t["name"] for t in b["tasks"]]
        np.testing.assert_array_equal(a["trajectory"], b["trajectory"])


def test_planned_motion_is_one_segment_per_piece():
    """A PTP motion through via-points becomes one coordination segment per piece (the robot
    stops at each via-point anyway): same path, same total time, pieces chained end to end."""
    from robocell.geometry.testing import ToyArm
    from robocell.motion import ptp_motion
    from robocell.pipeline.context import motion_segments
    arm = ToyArm("A")
    W = np.array([[0, 0.3, 0.2, 0, 0.3, 0], [0.4, 0.5, 0.2, 0, 0.3, 0], [0.8, 0.5, 0.0, 0, 0.3, 0.0]])
    m = ptp_motion("A", arm, W, method="rrtconnect")
    segs = motion_segments(m)
    assert len(segs) == 2 and len(motion_segments(m, split=False)) == 1
    assert sum(s.duration for s in segs) == pytest.approx(m.duration)
    t0 = 0.0
    for k, s in enumerate(segs):
        np.testing.assert_allclose(s.q_start, W[k])
        np.testing.assert_allclose(s.q_end, W[k + 1])
        for u in np.linspace(0, s.duration, 7):   # the piece follows the whole motion in time
            np.testing.assert_allclose(s.q_at(u), m.q_at(t0 + u), atol=1e-9)
        t0 += s.duration


def test_detour_stage_never_makes_the_cycle_longer(optimized):
    """The chosen programs' detours re-planned with restarts: the stage is recorded, the cycle
    after it is no longer than before, and rebalancing starts from it."""
    stage = next(s for s in optimized.plan["stages"] if s["name"] == "detours")
    assert stage["restarts"] >= 1 and 0 <= stage["robots_changed"] <= len(optimized.plan["robots"])
    assert stage["cycle_after"] <= stage["cycle_before"] + 1e-9
    reb = next(s for s in optimized.plan["stages"] if s["name"] == "rebalancing")
    assert reb["cycle_before"] == pytest.approx(stage["cycle_after"])


def test_forget_detours_drops_only_planned_motions(optimized):
    """forget_detours removes the planned (OMPL) motions between the stops of the routes, both
    ways round, and keeps the straight ones."""
    import copy
    from robocell.pipeline.context import forget_detours, get_motion
    ctx = copy.copy(optimized.context)
    ctx.motion_cache = dict(ctx.motion_cache)
    ctx.restarted = set()      # (the pipeline's detour stage marked its motions as re-planned)
    routes = {r: list(p.route) for r, p in optimized.coordinated.programs.items()}
    kinds = {}     # unordered stop pair -> planned?
    for r, route in routes.items():
        home = np.asarray(ctx.station.robot(r).q_home, float)
        stops = [home] + [np.asarray(q, float) for _, q in route] + [home]
        for a, b in zip(stops[:-1], stops[1:]):
            key = (r, *sorted((np.round(a, 9).tobytes(), np.round(b, 9).tobytes())))
            kinds[key] = get_motion(ctx, r, a, b).method != "straight"
    assert any(kinds.values()) and not all(kinds.values())    # both kinds on this station
    dropped = forget_detours(ctx, routes)
    assert {(k[0], *sorted(k[1:])) for k in dropped} == {k for k, v in kinds.items() if v}
    for (r, ka, kb), planned in kinds.items():
        cached = [ctx.motion_cache.get((r, ka, kb)), ctx.motion_cache.get((r, kb, ka))]
        if planned:
            assert cached == [None, None]
        else:
            assert any(c is not None and c.method == "straight" for c in cached)
    assert forget_detours(ctx, routes) == {}
    ctx.motion_cache.update(dropped)     # put back: the same motions again
    for key, m in dropped.items():
        assert ctx.motion_cache[key] is m
    ctx.restarted = set(dropped)         # motions planned with restarts already stay
    assert forget_detours(ctx, routes) == {}


def test_rebalancing_stage_never_makes_the_cycle_longer(optimized):
    stage = next(s for s in optimized.plan["stages"] if s["name"] == "rebalancing")
    assert stage["cycle_after"] <= stage["cycle_before"] + 1e-9
    assert optimized.plan["cycle_time"] <= stage["cycle_after"] + 1e-4   # (the stage log rounds to 0.1 ms)


def test_rebalance_estimates_match_the_routes(optimized):
    """removal_saving and best_insertion are differences of route times (planned motions where
    known, else lower bounds), recomputed here from the arcs."""
    from robocell.pipeline.rebalance import _arc_time, best_insertion, removal_saving
    ctx = optimized.context
    progs = optimized.coordinated.programs

    def route_time(r, route):
        home = ctx.station.robot(r).q_home
        stops = [home] + [q for _, q in route] + [home]
        return (sum(_arc_time(ctx, r, a, b) for a, b in zip(stops[:-1], stops[1:]))
                + sum(ctx.station.task(t).time_for(r) for t, _ in route))

    from robocell.pipeline.context import build_graphs
    graphs = build_graphs(ctx)
    a, b = list(progs)
    route_a, route_b = list(progs[a].route), list(progs[b].route)
    for k in range(len(route_a)):
        rest = route_a[:k] + route_a[k + 1:]
        assert removal_saving(ctx, a, route_a, k) == pytest.approx(
            route_time(a, route_a) - route_time(a, rest), abs=1e-9)
        task = route_a[k][0]
        ins = best_insertion(ctx, graphs[b], b, route_b, task)
        if ins is None:
            continue
        add, pos, q = ins
        assert add == pytest.approx(
            route_time(b, route_b[:pos] + [(task, q)] + route_b[pos:]) - route_time(b, route_b),
            abs=1e-9)
