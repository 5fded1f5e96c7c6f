"""Partitioning conflicts (thesis model 3.3) at several margins: the one-pass computation equals
a brute-force check of every configuration pair by the world's robot-robot distance, and wider
margins give supersets."""
from pathlib import Path

import pytest

from robocell.geometry import CollisionWorld
from robocell.kinematics import build_robot_model
from robocell.pipeline.balance import task_conflict_sets, task_conflicts
from robocell.pipeline.context import Context, build_graphs
from robocell.station import load_station
from robocell.taskplan import plan_tasks


@pytest.fixture(scope="module")
def ctx_graphs():
    st = load_station(str(Path(__file__).resolve().parents[2] / "examples" / "station.yaml"))
    models = {r.name: build_robot_model(r) for r in st.robots}
    world = CollisionWorld(st, models)
    ctx = Context(st, models, world, plan_tasks(st, models, seed=0), 0)
    return ctx, build_graphs(ctx)


def test_conflict_sets_match_brute_force(ctx_graphs):
    ctx, graphs = ctx_graphs
    margins = (0.0, 0.05, 0.15, 0.5)
    sets = task_conflict_sets(ctx, graphs, margins)
    st = ctx.station
    tasks = list(st.task_names)
    robots = list(st.robot_names)
    # brute force: the smallest distance over all configuration pairs of the two tasks
    dist = {}
    for a, r in enumerate(robots):
        for s in robots[a + 1:]:
            gr, gs = graphs[r], graphs[s]
            for n, ti in enumerate(gr.node_task):
                for k, tj in enumerate(gs.node_task):
                    if ti is None or tj is None or ti == tj:
                        continue
                    d = ctx.world.pair_distance(r, gr.configs[n], s, gs.configs[k])
                    key = (tasks.index(ti), r, tasks.index(tj), s)
                    dist[key] = min(dist.get(key, float("inf")), d)
    clear = st.requirements.clearance_robot_robot
    for margin, got in zip(margins, sets):
        want = {key for key, d in dist.items() if d < clear + margin - 1e-6}
        near = {key for key, d in dist.items() if abs(d - clear - margin) <= 1e-6}
        assert want <= set(got) <= want | near, margin
    for small, wide in zip(sets, sets[1:]):
        assert set(small) <= set(wide)
    assert len(sets[-1]) > len(sets[0]) > 0      # the example has conflicts, and more when wider
    assert task_conflicts(ctx, graphs, margin=0.05) == sets[1]
