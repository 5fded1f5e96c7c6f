"""A motion the planner does not find is an arc of infinite cost, not the end of the run.

The arcs are marked as the planner marks them after its escalating efforts fail
(Context.no_path); sequencing must plan around them, and a route that cannot avoid them raises
ArcNotFound naming the robot and both tasks."""
import numpy as np
import pytest

from robocell.geometry import CollisionWorld
from robocell.kinematics import build_robot_model
from robocell.pipeline.context import ArcNotFound, Context, build_graphs, motion_keys
from robocell.pipeline.diagnose import home_blocking, no_plan_message
from robocell.pipeline.sequence import plan_programs, program_around_missing_arcs
from robocell.station import load_station
from robocell.station.builtin import builtin_document
from robocell.station.io import station_from_dict
from robocell.taskplan import plan_tasks


@pytest.fixture(scope="module")
def cell():
    st = load_station("cell-2r")
    models = {r.name: build_robot_model(r) for r in st.robots}
    world = CollisionWorld(st, models)
    plan = plan_tasks(st, models, seed=0)
    return st, models, world, plan


def fresh(cell):
    st, models, world, plan = cell
    ctx = Context(st, models, world, plan, 0)
    return ctx, build_graphs(ctx)


def _arcs(route, home):
    stops = [home] + [q for _, q in route] + [home]
    return list(zip(stops[:-1], stops[1:]))


def test_route_is_resequenced_around_a_missing_arc(cell):
    ctx, graphs = fresh(cell)
    st = ctx.station
    tasks = [t for t in st.task_names if len(ctx.taskplan.configs_for(t, "R1"))][:3]
    route = [(t, ctx.taskplan.configs_for(t, "R1")[0]) for t in tasks]
    # the first motion of the route has no path, both ways round
    home = np.asarray(st.robot("R1").q_home, float)
    key, _ = motion_keys("R1", route[0][1], route[1][1])
    ctx.no_path[key] = "no path found (test)"
    new_route, prog = program_around_missing_arcs(ctx, graphs, "R1", route)
    assert sorted(t for t, _ in new_route) == sorted(tasks)
    for a, b in _arcs(new_route, home):
        fwd, back = motion_keys("R1", a, b)
        assert fwd not in ctx.no_path and back not in ctx.no_path
    assert [s.task for s in prog.segments if s.kind == "process"] == [t for t, _ in new_route]


def test_unavoidable_missing_arc_names_robot_and_tasks(cell):
    ctx, graphs = fresh(cell)
    st = ctx.station
    tasks = [t for t in st.task_names if len(ctx.taskplan.configs_for(t, "R1"))][:2]
    route = [(t, ctx.taskplan.configs_for(t, "R1")[0]) for t in tasks]
    # no motion at all into or out of any configuration of the second task
    g = graphs["R1"]
    target = [q for q, t in zip(g.configs, g.node_task) if t == tasks[1]]
    for q in target:
        for p in g.configs:
            ctx.no_path[motion_keys("R1", p, q)[0]] = "no path found (test)"
    with pytest.raises(ArcNotFound) as info:
        plan_programs(ctx, graphs, {"R1": route}, robots=["R1"])
    exc = info.value
    assert exc.robot == "R1" and tasks[1] in (exc.from_task, exc.to_task)
    assert "R1" in str(exc) and tasks[1] in str(exc)
    msg = no_plan_message([{"candidate": "routing", "error": str(exc), "arc": {
        "robot": exc.robot, "from_task": exc.from_task, "to_task": exc.to_task,
        "detail": exc.detail}}], [])
    assert tasks[1] in msg and "R1" in msg and "allow another robot" in msg


def test_home_blocking_found_when_a_home_reaches_into_the_work_area(cell):
    st, models, world, plan = cell
    assert home_blocking(st, world, plan) == []       # the built-in has no such task
    doc = builtin_document("cell-2r")
    doc["robots"][1]["home_deg"] = [0, 34.3, -19.0, 0, 27.3, 0]   # R2 leans over the bracket
    st2 = station_from_dict(doc)
    models2 = {r.name: build_robot_model(r) for r in st2.robots}
    world2 = CollisionWorld(st2, models2)
    blocks = home_blocking(st2, world2, plan_tasks(st2, models2, seed=0))
    assert "B02" in [b.task for b in blocks]
    b = next(b for b in blocks if b.task == "B02")
    assert b.by == {"R1": {"R2"}}
    assert "R2" in b.message() and "move that home" in b.message()


def test_same_robot_flag_no_robot_can_keep_is_named(cell):
    from robocell.pipeline.diagnose import precedence_problems
    st, models, world, plan = cell
    one = [t for t in st.task_names if len(plan.robots_for(t)) == 1]
    other = [t for t in st.task_names if plan.robots_for(t) and
             not set(plan.robots_for(t)) & set(plan.robots_for(one[0]))]
    if not other:
        pytest.skip("cell-2r has no pair of tasks without a common robot")
    doc = builtin_document("cell-2r")
    doc["precedences"] = [{"before": one[0], "after": other[0], "same_robot": True}]
    st2 = station_from_dict(doc)
    msgs = precedence_problems(st2, plan)
    assert len(msgs) == 1 and one[0] in msgs[0] and other[0] in msgs[0]


def test_via_home_motion_joins_two_certified_legs(cell):
    from robocell.pipeline.context import _via_home
    ctx, graphs = fresh(cell)
    st = ctx.station
    tasks = [t for t in st.task_names if len(ctx.taskplan.configs_for(t, "R1"))][:2]
    q0, q1 = (ctx.taskplan.configs_for(t, "R1")[0] for t in tasks)
    home = np.asarray(st.robot("R1").q_home, float)
    m = _via_home(ctx, "R1", q0, q1)
    W = np.asarray(m.waypoints)
    assert np.allclose(W[0], q0) and np.allclose(W[-1], q1)
    assert any(np.allclose(w, home) for w in W)
    # every piece keeps the environment clearance (the world's certified segment check)
    c = st.requirements.clearance_robot_env
    assert all(ctx.world.check_segment_env("R1", W[k], W[k + 1], c).free for k in range(len(W) - 1))
    assert _via_home(ctx, "R1", home, q1) is None


def test_infeasible_core_becomes_balancing_conflicts(cell):
    """The zones of an infeasible core name task pairs of two robots (conflicts_from_core);
    fixed-order zones (homes, precedences) are left out."""
    from robocell.coordination import Zone
    from robocell.pipeline.balance import conflicts_from_core
    ctx, graphs = fresh(cell)
    st = ctx.station
    routes = {}
    for r in ("R1", "R2"):
        t = next(t for t in st.task_names if len(ctx.taskplan.configs_for(t, r)) and
                 t not in [x for x, _ in routes.get("R1", [])])
        routes[r] = [(t, ctx.taskplan.configs_for(t, r)[0])]
    programs = plan_programs(ctx, graphs, routes)
    ka = next(k for k, s in enumerate(programs["R1"].segments) if s.kind == "process")
    kb = next(k for k, s in enumerate(programs["R2"].segments) if s.kind == "process")
    core = [Zone("R1", ka, ka, "R2", kb, kb), Zone("R1", 0, 0, "R2", kb, kb, "R1")]
    out = conflicts_from_core(ctx, programs, core)
    names = list(st.task_names)
    assert out == [(names.index(routes["R1"][0][0]), "R1", names.index(routes["R2"][0][0]), "R2")]


def test_station_without_a_plan_writes_its_diagnosis(tmp_path, capsys):
    """exit 1, one line naming both tasks, and DIR/diagnosis.json (nothing else)."""
    import json as _json
    from robocell.cli import main
    import yaml
    doc = builtin_document("cell-2r")
    doc["precedences"] = [{"before": "B01", "after": "B02", "same_robot": True}]  # R2 / R1 only
    path = tmp_path / "st.yaml"
    path.write_text(yaml.safe_dump(doc))
    out = tmp_path / "out"
    code = main(["optimize", str(path), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 1 and "B01" in err and "B02" in err and len(err.strip().splitlines()) == 1
    diag = _json.loads((out / "diagnosis.json").read_text())
    assert "B01" in diag["message"]
    assert sorted(p.name for p in out.iterdir()) == [".robocell-outputs", "diagnosis.json"]


def test_an_idle_robot_whose_home_blocks_work_gets_a_task(cell):
    """cell-2r with R2's home leaning over the bracket (B02 by R1 blocks it): with every task
    given to R1, R2 would stay home the whole cycle and B02 could never be done; R2 takes a task."""
    from robocell.pipeline.balance import idle_blockers_get_work
    doc = builtin_document("cell-2r")
    doc["robots"][1]["home_deg"] = [0, 34.3, -19.0, 0, 27.3, 0]
    st = station_from_dict(doc)
    models = {r.name: build_robot_model(r) for r in st.robots}
    world = CollisionWorld(st, models)
    ctx = Context(st, models, world, plan_tasks(st, models, seed=0), 0)
    graphs = build_graphs(ctx)
    r1 = [(t, ctx.taskplan.configs_for(t, "R1")[0]) for t in st.task_names
          if len(ctx.taskplan.configs_for(t, "R1"))]
    routes = idle_blockers_get_work(ctx, graphs, {"R1": r1, "R2": []})
    assert len(routes["R2"]) == 1 and len(routes["R1"]) == len(r1) - 1
    moved = routes["R2"][0][0]
    assert moved not in [t for t, _ in routes["R1"]] and "R2" in st.allowed(st.task(moved))
    # a robot whose home blocks nothing stays idle
    plain = fresh(cell)[0]
    r1p = [(t, plain.taskplan.configs_for(t, "R1")[0]) for t in plain.station.task_names
           if len(plain.taskplan.configs_for(t, "R1"))]
    assert idle_blockers_get_work(plain, build_graphs(plain), {"R1": r1p, "R2": []})["R2"] == []


def test_a_quick_trial_failure_does_not_block_a_full_effort(cell):
    """An arc a trial (effort="quick") did not find is avoided by later trials, but a program of
    a candidate (effort="full") plans it again with every effort."""
    from robocell.errors import NoPathError
    from robocell.pipeline.context import get_motion, motion_keys
    ctx, graphs = fresh(cell)
    st = ctx.station
    t = next(t for t in st.task_names if len(ctx.taskplan.configs_for(t, "R1")))
    q = ctx.taskplan.configs_for(t, "R1")[0]
    home = np.asarray(st.robot("R1").q_home, float)
    key, _ = motion_keys("R1", home, q)
    ctx.no_path_quick[key] = "no path found by a quick effort (test)"
    with pytest.raises(NoPathError):
        get_motion(ctx, "R1", home, q, effort="quick")
    m = get_motion(ctx, "R1", home, q)          # full effort: planned
    assert np.allclose(np.asarray(m.waypoints)[-1], q)


def test_no_candidate_at_all_is_explained():
    msg = no_plan_message([], [])
    assert "0 candidate" in msg and "same_robot" in msg
