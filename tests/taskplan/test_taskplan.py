"""Task planning on real kinematics and real distance queries: every configuration is re-checked
independently (Pinocchio FK of the TCP, coal distances with the required clearance)."""
from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest

from robocell.cli import main
from robocell.errors import UnreachableError
from robocell.geometry import CollisionWorld
from robocell.kinematics import build_robot_model
from robocell.station import builtin, load_station, station_from_dict
from robocell.taskplan import plan_tasks, rotation_samples, task_frames, tilt_samples
from robocell.taskplan.plan import dedup, diverse_order, wrist_miss


@pytest.fixture(scope="module")
def cell():
    st = load_station("cell-2r")
    models = {r.name: build_robot_model(r) for r in st.robots}
    return st, models, plan_tasks(st, models)


def _rot_about_z(task, T_tcp) -> float:
    """Angle (rad) of the TCP x axis about the task z axis, measured from the task x axis."""
    R = task.T_world_task[:3, :3].T @ T_tcp[:3, :3]
    return math.atan2(R[1, 0], R[0, 0])


def verify_config(station, models, world, task, robot, q, data):
    """Independent check of one configuration: tool frame on a task frame, limits, clearance."""
    model = models[robot]
    T = model.pin_fk(q)                                   # Pinocchio, not the IK's FK
    setup = station.robot(robot)
    assert np.all(q >= setup.q_min - 1e-9) and np.all(q <= setup.q_max + 1e-9)
    z = T[:3, 2]
    if task.kind == "inspect":
        # camera on the stand-off sphere around the feature, looking at it, inside the view cone
        feature = task.feature_point
        assert np.allclose(T[:3, 3] + task.standoff * z, feature, atol=1e-7)
        tilt = math.acos(np.clip(np.dot(z, task.approach), -1, 1))
        assert tilt <= task.cone_angle + 1e-7
    else:
        assert np.allclose(T[:3, 3], task.position, atol=1e-7)     # TCP on the task point
        assert np.allclose(z, task.approach, atol=1e-7)            # tool axis = approach
        lo, hi = task.rot_range
        a = _rot_about_z(task, T)
        if hi - lo < 2 * math.pi - 1e-9:
            assert lo - 1e-7 <= a <= hi + 1e-7 or lo - 1e-7 <= a + 2 * math.pi <= hi + 1e-7 \
                or lo - 1e-7 <= a - 2 * math.pi <= hi + 1e-7
    clearance = station.requirements.clearance_robot_env
    assert world.env_distance(robot, q, data) >= clearance - 1e-9
    assert world.self_distance(robot, q, data) >= 0.005 - 1e-12
    assert world.env_distance(robot, q, data) >= clearance + 1e-3 - 1e-9


def test_cell_2r_configs_verified(cell):
    st, models, plan = cell
    world = CollisionWorld(st, models)
    data = world.create_data()
    assert plan.reachable.shape == (len(st.tasks), 2)
    assert plan.reachable.any(axis=1).all()
    for (t, r), Q in plan.configs.items():
        assert Q.shape[1] == 6 and 1 <= len(Q) <= plan.max_configs
        assert len(dedup(Q, 1e-3)) == len(Q)                       # no duplicates
        for q in Q:
            verify_config(st, models, world, st.task(t), r, q, data)
    # every unreachable pair has a reason and a closest miss
    for i, t in enumerate(plan.tasks):
        for j, r in enumerate(plan.robots):
            if not plan.reachable[i, j]:
                m = plan.misses[(t, r)]
                assert m.reason in ("out_of_reach", "joint_limits", "collision", "not_allowed")
                assert m.value >= 0 and m.detail


def test_cell_2r_is_fast_and_deterministic(cell):
    st, models, plan = cell
    assert plan.seconds < 10
    again = plan_tasks(st, models, seed=3)
    assert again.seed == 3
    assert np.array_equal(plan.reachable, again.reachable)
    for key, Q in plan.configs.items():
        assert np.array_equal(Q, again.configs[key])


def test_max_configs_limits_and_orders(cell):
    st, models, plan = cell
    small = plan_tasks(st, models, max_configs=2)
    for key, Q in small.configs.items():
        assert len(Q) <= 2
        # the kept ones are the first of the larger set (same deterministic order)
        assert np.array_equal(Q, plan.configs[key][:len(Q)])
    with pytest.raises(ValueError):
        plan_tasks(st, models, max_configs=0)


def test_default_station_cli_json_verified_by_fk(capsys):
    """`robocell taskplan stud-welding-4r --json`: every configuration checked by FK and clearance;
    every stud reachable by at least two robots, at most 8 configurations per pair."""
    assert main(["taskplan", "stud-welding-4r", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    st = load_station("stud-welding-4r")
    models = {r.name: build_robot_model(r) for r in st.robots}
    world = CollisionWorld(st, models)
    data = world.create_data()
    assert out["units"] == "rad" and out["robots"] == list(st.robot_names)
    assert [t["name"] for t in out["tasks"]] == list(st.task_names)
    n = 0
    for entry in out["tasks"]:
        task = st.task(entry["name"])
        reach = [r for r, v in entry["robots"].items() if v["configs"]]
        assert len(reach) >= 2, (task.name, entry["robots"])
        for r, v in entry["robots"].items():
            if not v["configs"]:
                assert v["reason"] in ("out_of_reach", "joint_limits", "collision")
                continue
            assert 1 <= len(v["configs"]) <= 8
            for q in v["configs"]:
                verify_config(st, models, world, task, r, np.array(q), data)
                n += 1
    assert n >= 2 * len(st.tasks)
    assert out["seconds"] < 30          # seconds on a shared 2-core machine, not minutes


def test_check_default_station_table(capsys):
    assert main(["check", "stud-welding-4r"]) == 0
    out = capsys.readouterr().out
    rows = [ln.split() for ln in out.splitlines() if ln.startswith("S") and ln.split()[0][1:].isdigit()]
    assert len(rows) == len(load_station("stud-welding-4r").tasks)
    assert all(int(r[-1]) >= 2 for r in rows)


def test_inspection_3r_cone_and_standoff():
    st = load_station("inspection-3r")
    models = {r.name: build_robot_model(r) for r in st.robots}
    plan = plan_tasks(st, models)
    world = CollisionWorld(st, models)
    data = world.create_data()
    assert plan.reachable.any(axis=1).all()
    tilted = 0
    for (t, r), Q in plan.configs.items():
        task = st.task(t)
        for q in Q:
            verify_config(st, models, world, task, r, q, data)
            z = models[r].pin_fk(q)[:3, 2]
            tilted += np.dot(z, task.approach) < math.cos(1e-3)
    assert tilted > 0                       # the cone is used, not only the axis


def _tiny_station(**task):
    doc = builtin.cell_2r()
    doc["tasks"] = [dict({"name": "T1", "position": [0.0, 0.0, 0.82], "approach": [0, 0, -1],
                          "process_time": 1.0}, **task)]
    return station_from_dict(doc, file="tiny.yaml")


def test_unreachable_out_of_reach():
    st = _tiny_station(position=[0.0, 3.0, 0.9])
    with pytest.raises(UnreachableError) as exc:
        plan_tasks(st)
    msg = str(exc.value)
    assert "T1" in msg and "out of reach" in msg and "m outside the arm's reach" in msg
    plan = plan_tasks(st, raise_unreachable=False)
    m = plan.misses[("T1", "R1")]
    assert m.reason == "out_of_reach" and m.value > 1.0          # far away: a large miss


def test_unreachable_collision_inside_obstacle():
    st = _tiny_station(position=[0.0, 0.0, 0.5])                  # inside the table
    plan = plan_tasks(st, raise_unreachable=False)
    for r in ("R1", "R2"):
        m = plan.misses[("T1", r)]
        assert m.reason == "collision" and m.value > 0.01
    with pytest.raises(UnreachableError, match="collision"):
        plan_tasks(st)


def test_unreachable_joint_limits():
    doc = builtin.cell_2r()
    doc["tasks"] = doc["tasks"][:1]
    for r in doc["robots"]:                      # joint 1 may not turn: the plate is off-axis
        r["q_min_deg"] = [-1, -95, -60, -199, -120, -399]
        r["q_max_deg"] = [1, 105, 65, 199, 120, 399]
        r["home_deg"] = [0, 0, 0, 0, 30, 0]
    doc["tasks"][0]["position"] = [-0.25, 0.30, 0.82]
    st = station_from_dict(doc, file="limits.yaml")
    plan = plan_tasks(st, raise_unreachable=False)
    m = plan.misses[("P01", "R1")]
    assert m.reason == "joint_limits" and "joint 1" in m.detail and m.value > 0


def test_cli_check_unreachable_exit_1(tmp_path, capsys):
    import yaml
    doc = builtin.cell_2r()
    doc["tasks"][0]["position"] = [0.0, 3.0, 0.9]
    f = tmp_path / "far.yaml"
    f.write_text(yaml.safe_dump(doc))
    assert main(["check", str(f)]) == 1
    err = capsys.readouterr().err
    assert "P01" in err and "reachable by no robot" in err and "Traceback" not in err


def test_rotation_and_tilt_samples():
    full = rotation_samples((-math.pi, math.pi), math.radians(45))
    assert len(full) == 8 and np.allclose(np.diff(full), math.radians(45))
    part = rotation_samples((-math.pi / 2, math.pi / 2), math.radians(40))
    assert part[0] == -math.pi / 2 and part[-1] == math.pi / 2 and np.all(np.diff(part) <= math.radians(40))
    assert len(rotation_samples((0.3, 0.3), 0.5)) == 1
    tilts = tilt_samples(math.radians(15), math.radians(7.5))
    assert tilts[0] == (0.0, 0.0) and max(t for t, _ in tilts) == pytest.approx(math.radians(15))
    assert tilt_samples(0.2, 0.0) == [(0.0, 0.0)]


def test_task_frames_keep_tcp_and_axis():
    st = load_station("cell-2r")
    task = st.tasks[0]
    F = task_frames(task)
    assert len(F) == 8
    assert np.allclose(F[:, :3, 3], task.position)
    assert np.allclose(F[:, :3, 2], task.approach)
    insp = load_station("inspection-3r").tasks[0]
    F = task_frames(insp)
    feature = insp.feature_point
    assert np.allclose(F[:, :3, 3] + insp.standoff * F[:, :3, 2], feature)
    ang = np.arccos(np.clip(F[:, :3, 2] @ insp.approach, -1, 1))
    assert ang.max() == pytest.approx(insp.cone_angle)


def test_diverse_order_is_farthest_point():
    rng = np.random.default_rng(0)
    Q = rng.uniform(-3, 3, size=(40, 6))
    qd = np.ones(6)
    order = list(diverse_order(Q, np.zeros(6), qd))
    assert sorted(order) == list(range(40))
    assert order[0] == int(np.argmin(np.abs(Q).max(axis=1)))
    d01 = np.abs(Q - Q[order[0]]).max(axis=1)
    assert order[1] == int(np.argmax(d01))


def test_wrist_miss_agrees_with_analytic_ik():
    st = load_station("cell-2r")
    model = build_robot_model(st.robot("R1"))
    rng = np.random.default_rng(1)
    T_bw = np.linalg.inv(model.T_world_base)
    T_tf = np.linalg.inv(model.T_flange_tcp)
    frames = []
    for _ in range(300):
        T = np.eye(4)
        T[:3, :3] = np.linalg.qr(rng.normal(size=(3, 3)))[0] * np.array([1, 1, 1])
        if np.linalg.det(T[:3, :3]) < 0:
            T[:3, 0] *= -1
        T[:3, 3] = model.T_world_base[:3, 3] + rng.uniform(-2.5, 2.5, 3) * [1, 1, 0.8] + [0, 0, 0.8]
        frames.append(T)
    frames = np.array(frames)
    miss = wrist_miss(model, frames)
    n_in = n_out = 0
    for T, m in zip(frames, miss):
        sols = model.ik_branches(T_bw @ T @ T_tf)
        if m > 1e-6:
            assert len(sols) == 0
            n_out += 1
        elif m == 0 and len(sols):
            n_in += 1
    assert n_in > 20 and n_out > 20


def test_example_station_every_task_reachable():
    from pathlib import Path
    st = load_station(Path(__file__).resolve().parents[2] / "examples" / "station.yaml")
    plan = plan_tasks(st)
    assert plan.reachable.any(axis=1).all()
    assert plan.robots_for("S03") == ("R2",)                      # allowed_robots respected
    assert plan.misses[("S03", "R1")].reason == "not_allowed"


def test_builtin_reachability_as_documented(cell):
    """docs/station.md: cell-2r plate studs by both robots, bracket studs B01 only by R2 and B02
    only by R1; inspection-3r every feature by at least one robot (stud-welding-4r: >= 2, above)."""
    st, models, plan = cell
    for t in plan.tasks:
        expected = {"B01": ("R2",), "B02": ("R1",)}.get(t, ("R1", "R2"))
        assert plan.robots_for(t) == expected, t
    insp = plan_tasks(load_station("inspection-3r"))
    assert insp.reachable.sum(axis=1).min() >= 1
    assert (insp.reachable.sum(axis=1) >= 2).sum() >= len(insp.tasks) // 2


def test_conflicts_match_pair_distances(cell):
    from robocell.taskplan import find_conflicts
    st, models, plan = cell
    world = CollisionWorld(st, models)
    data = world.create_data()
    conflicts = find_conflicts(st, plan, models)
    c = st.requirements.clearance_robot_robot
    assert conflicts and all(x.task_a != x.task_b and x.robot_a != x.robot_b for x in conflicts)
    found = {(x.task_a, x.config_a, x.task_b, x.config_b) for x in conflicts}
    for x in conflicts[::25]:
        d = world.pair_distance(x.robot_a, plan.configs[(x.task_a, x.robot_a)][x.config_a],
                                x.robot_b, plan.configs[(x.task_b, x.robot_b)][x.config_b], data)
        assert d == pytest.approx(x.distance, abs=1e-9) and d < c
    # brute force over a slice: every close pair is reported (the broad phase is sound)
    for ta in plan.tasks[:4]:
        for tb in plan.tasks:
            if ta == tb:
                continue
            for ka, qa in enumerate(plan.configs_for(ta, "R1")):
                for kb, qb in enumerate(plan.configs_for(tb, "R2")):
                    d = world.pair_distance("R1", qa, "R2", qb, data)
                    assert (d < c) == ((ta, ka, tb, kb) in found)


@pytest.mark.parametrize("name", builtin.builtin_names())
def test_builtin_homes_keep_clearance(name):
    from robocell.station.cli import home_problems
    st = load_station(name)
    models = {r.name: build_robot_model(r) for r in st.robots}
    assert home_problems(st, CollisionWorld(st, models)) == []


def test_home_problems_reported():
    from robocell.station.cli import home_problems
    doc = builtin.cell_2r()
    doc["robots"][1]["base"]["xyz"] = [-0.2, 0.0, 0.0]        # R2 inside the table and near R1
    st = station_from_dict(doc, file="x.yaml")
    models = {r.name: build_robot_model(r) for r in st.robots}
    problems = home_problems(st, CollisionWorld(st, models))
    assert any("home of R2" in p for p in problems)
    assert any("homes of R1 and R2" in p for p in problems)
