"""Synchronization covering: greedy vs exact MILP vs brute force, independent checker, delays."""
import itertools

import pytest

from robocell.errors import StationError
from robocell.sync import check_sync, sync_cycle_time, synchronize
from robocell.sync.instances import random_instance


def _all_admissible(inst):
    """Every admissible point (a, i, b, j) with end(a, i) <= start(b, j) -- no dominance pruning."""
    out = []
    for a, b in itertools.permutations(inst.durations, 2):
        sa, da, sb = inst.starts[a], inst.durations[a], inst.starts[b]
        for i in range(len(da)):
            for j in range(len(sb)):
                if sa[i] + da[i] <= sb[j] + 1e-9:
                    out.append((a, i, b, j))
    return out


class _BruteForce:
    """Own reachability (bitsets over schedule-time-ordered events) for subset enumeration."""

    def __init__(self, inst):
        nodes = []
        for r, d in inst.durations.items():
            for k in range(len(d)):
                s = inst.starts[r][k]
                nodes += [((s, 1), ("s", r, k)), ((s + d[k], 0), ("e", r, k))]
        nodes.sort()
        self.id = {n: t for t, (_, n) in enumerate(nodes)}
        self.n = len(nodes)
        self.own = [[] for _ in range(self.n)]
        for r, d in inst.durations.items():
            for k in range(len(d)):
                self.own[self.id["s", r, k]].append(self.id["e", r, k])
                if k + 1 < len(d):
                    self.own[self.id["e", r, k]].append(self.id["s", r, k + 1])
        self.goals = []
        for z, (a, af, al, b, bf, bl) in enumerate(inst.zones):
            p, pl, q, qf = (a, al, b, bf) if inst.orders[z] == a else (b, bl, a, af)
            self.goals.append((self.id["e", p, pl], self.id["s", q, qf]))

    def covers(self, arcs):
        extra = {}
        for a, i, b, j in arcs:
            extra.setdefault(self.id["e", a, i], []).append(self.id["s", b, j])
        reach = [0] * self.n
        for u in range(self.n - 1, -1, -1):
            m = 1 << u
            for v in self.own[u] + extra.get(u, []):
                m |= reach[v]
            reach[u] = m
        return all(reach[s] >> t & 1 for s, t in self.goals)


def _no_smaller_cover(inst, k):
    """True when no set of k - 1 admissible points enforces every zone (coverage is monotone)."""
    bf = _BruteForce(inst)
    arcs = _all_admissible(inst)
    return not any(bf.covers(sub) for sub in itertools.combinations(arcs, k - 1))


SMALL = [dict(seed=s, num_robots=3 + (s % 4 == 0), num_tasks=1 + s % 2, num_zones=3 + s % 3,
              idle=0.4 * (s % 2)) for s in range(16)]


@pytest.mark.parametrize("kw", SMALL, ids=lambda kw: f"seed{kw['seed']}")
def test_greedy_and_milp_against_brute_force(kw):
    inst = random_instance(**kw)
    args = (inst.durations, inst.zones, inst.orders, inst.starts)
    greedy = synchronize(*args, method="greedy")
    exact = synchronize(*args, method="milp")
    assert check_sync(*args, greedy) == []
    assert check_sync(*args, exact) == []
    assert exact.status == "optimal"
    pts = [(p.set_by, p.after_segment, p.waited_by, p.before_segment) for p in exact.points]
    assert _BruteForce(inst).covers(pts)       # second, independent coverage check
    assert _no_smaller_cover(inst, exact.num_points)   # MILP count is the true minimum
    assert greedy.num_points >= exact.num_points
    assert exact.bound == exact.num_points


@pytest.mark.parametrize("seed", range(8))
def test_plans_valid_on_larger_instances(seed):
    inst = random_instance(seed, num_robots=4, num_tasks=5, num_zones=10, idle=0.3)
    args = (inst.durations, inst.zones, inst.orders, inst.starts)
    greedy = synchronize(*args, method="greedy", stop_time=0.2, comm_time=0.05,
                         exact_time_limit=10)
    assert check_sync(*args, greedy) == []
    ex = greedy.stats["exact_num_points"]
    assert greedy.stats["exact_status"] == "optimal"
    assert ex <= greedy.num_points <= len(inst.zones)
    assert greedy.bound <= ex
    # every point is needed: dropping one breaks some zone (the greedy prunes redundant points)
    pts = greedy.sync_points_json()
    for k in range(len(pts)):
        assert check_sync(*args, pts[:k] + pts[k + 1:]) != []
    # the reported cycle time is the delayed execution, recomputed independently
    _, ct = sync_cycle_time(inst.durations, pts, stop_time=0.2, comm_time=0.05)
    assert greedy.cycle_time == pytest.approx(ct, abs=1e-9)
    # each zone is listed under at least one point
    assert set().union(*[set(p["zones"]) for p in pts]) == set(range(len(inst.zones)))


def test_transitivity_saves_a_point():
    # A before C (zone 0), C before B (zone 1), A before B (zone 2): the chain A->C->B enforces
    # zone 2, so two points suffice (a pairwise covering would need three).
    durations = {"A": [1.0, 1.0, 1.0], "B": [1.0, 1.0, 1.0], "C": [1.0, 1.0, 1.0]}
    zones = [("A", 0, 0, "C", 0, 0), ("C", 0, 0, "B", 1, 1), ("A", 0, 0, "B", 2, 2)]
    orders = {0: "A", 1: "C", 2: "A"}
    starts = {"A": [0.0, 1.0, 2.0], "C": [1.0, 2.0, 3.0], "B": [0.0, 2.0, 3.0]}
    for method in ("greedy", "milp"):
        plan = synchronize(durations, zones, orders, starts, method=method)
        assert plan.num_points == 2, method
        assert check_sync(durations, zones, orders, starts, plan) == []
    # without the chain point C->B, the A->B zone would not be enforced
    assert check_sync(durations, zones, orders, starts, [("A", 0, "C", 0)]) != []


def test_one_point_covers_nested_zones_and_delay_model():
    # Two robots, two zones with the same order; one signal after A's segment 2 and a wait before
    # B's segment 1 covers both.
    durations = {"A": [1.0, 2.0, 1.0, 1.0], "B": [0.5, 1.0, 1.0]}
    zones = [("A", 1, 1, "B", 1, 1), ("A", 2, 2, "B", 1, 2)]
    orders = [[0, "A"], [1, "A"]]
    starts = {"A": [0.0, 1.0, 3.0, 4.0], "B": [0.0, 4.0, 5.0]}
    plan = synchronize(durations, zones, orders, starts, stop_time=0.3, comm_time=0.1)
    assert plan.num_points == 1 and plan.status == "optimal"
    p = plan.points[0]
    assert (p.set_by, p.after_segment, p.waited_by, p.before_segment) == ("A", 2, "B", 1)
    assert p.zones == (0, 1)
    import json
    doc = json.loads(json.dumps(plan.to_json()))
    assert doc["sync"]["num_points"] == 1 and doc["sync_points"][0]["signal"] == "SIG01"
    # B: end of segment 0 at 0.5 + stop 0.3 + comm 0.1 = 0.9; signal at end(A, 2) = 4.0 + comm
    # 0.1 = 4.1 -> B starts segment 1 at 4.1, ends at 6.1; A ends at 5.0.
    assert plan.starts["B"] == pytest.approx([0.0, 4.1, 5.1])
    assert plan.cycle_time == pytest.approx(6.1)
    assert plan.schedule_makespan == pytest.approx(6.0)
    assert plan.robot_sync("A") == [{"kind": "signal", "segment": 2, "signal": "SIG01"}]
    assert plan.robot_sync("B") == [{"kind": "wait", "segment": 1, "signal": "SIG01"}]
    assert plan.waits("B", durations["B"]) == [{"before_segment": 1, "start": 0.5,
                                                 "duration": pytest.approx(3.6)}]


def test_schedule_violating_order_is_rejected():
    durations = {"A": [1.0], "B": [1.0]}
    zones = [("A", 0, 0, "B", 0, 0)]
    with pytest.raises(StationError, match="violates the order"):
        synchronize(durations, zones, {0: "A"}, {"A": [0.0], "B": [0.5]})
    with pytest.raises(ValueError, match="choose one of"):
        synchronize(durations, zones, {0: "A"}, {"A": [0.0], "B": [1.0]}, method="nope")


def test_no_zones_no_points():
    plan = synchronize({"A": [1.0, 2.0]}, [], {}, {"A": [0.0, 1.0]})
    assert plan.num_points == 0 and plan.status == "optimal" and plan.cycle_time == 3.0


def test_checker_flags_inadmissible_point():
    durations = {"A": [1.0, 1.0], "B": [1.0, 1.0]}
    zones = [("A", 0, 0, "B", 1, 1)]
    starts = {"A": [0.0, 1.0], "B": [0.0, 1.0]}
    ok = check_sync(durations, zones, {0: "A"}, starts, [("A", 0, "B", 1)])
    assert ok == []
    bad = check_sync(durations, zones, {0: "A"}, starts, [("A", 1, "B", 1)])
    assert any("in the schedule" in v for v in bad)


def test_with_coordination_solver():
    coordination = pytest.importorskip("robocell.coordination")
    prob = coordination.random_instance(3, 12, 3, num_random_zones=3)
    res = coordination.solve_coordination(prob, method="cpsat", time_limit=10, seed=0)
    starts, orders = res.solution["starts"], res.solution["orders"]
    durations = list(zip(prob.robots, prob.durations))
    plan = synchronize(durations, prob.zones, orders, starts, method="milp", stop_time=0.1)
    assert check_sync(durations, prob.zones, orders, starts, plan) == []
    assert plan.cycle_time >= res.objective - 1e-6
    assert plan.num_points <= len(prob.zones)
    # without delays the synchronized programs run exactly as fast as the optimal schedule:
    # never slower (points are admissible), never faster (they enforce every zone order)
    assert res.status.value == "optimal"
    free = synchronize(durations, prob.zones, orders, starts)
    assert free.cycle_time == pytest.approx(res.objective, abs=1e-6)
    # and the executed starts form a valid coordination schedule
    assert coordination.check_schedule(prob, free.starts) == []


def test_zero_durations_rejected():
    with pytest.raises(StationError, match="> 0"):
        synchronize({"A": [1.0, 0.0], "B": [1.0]}, [("A", 1, 1, "B", 0, 0)], {0: "A"},
                    {"A": [0.0, 1.0], "B": [1.0]})


def test_from_plan_round_trip():
    from robocell.export.fixtures import make_plan
    from robocell.sync import from_plan
    plan = make_plan(seed=2, num_robots=3, num_tasks=2, num_zones=4, runs=5)
    data = from_plan(plan)
    # the executed starts of the plan satisfy its own synchronization and zone orders
    assert check_sync(data["durations"], data["zones"], data["orders"], data["starts"],
                      plan["sync_points"]) == []


def test_sync_plan_status_is_the_status_enum_and_json_unchanged():
    """SyncPlan.status is robocell.result.Status (a str enum): it compares with the strings it
    replaced, and the plan.json summary holds the plain string."""
    import json

    from robocell.result import Status
    inst = random_instance(seed=3, num_robots=3, num_tasks=2, num_zones=4, idle=0.2)
    args = (inst.durations, inst.zones, inst.orders, inst.starts)
    for method in ("greedy", "milp"):
        plan = synchronize(*args, method=method)
        assert isinstance(plan.status, Status)
        assert plan.status in ("optimal", "feasible")
        out = plan.sync_json()
        assert type(out["status"]) is str and out["status"] == plan.status.value
        assert json.loads(json.dumps(plan.to_json()))["sync"]["status"] == plan.status.value
        assert f"] {plan.status.value}:" in plan.summary()
