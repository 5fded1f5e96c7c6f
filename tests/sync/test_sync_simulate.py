"""Execution simulator: fixed order never collides, FIFO deadlocks are detected, determinism."""
import time

import numpy as np
import pytest

from robocell.sync import robustness, simulate, synchronize
from robocell.sync.instances import random_instance
from robocell.sync.timing import EventGraph


@pytest.mark.parametrize("seed", range(12))
def test_fixed_order_never_collides(seed):
    """Property: whatever the perturbation, fixed order (with the minimal sync plan or with one
    interlock per zone) never lets two robots hold a zone at once, and never deadlocks."""
    inst = random_instance(seed, num_robots=2 + seed % 3, num_tasks=3 + seed % 4,
                           num_zones=4 + seed % 7, idle=0.5 * (seed % 2))
    plan = synchronize(inst.durations, inst.zones, inst.orders, inst.starts, stop_time=0.1,
                       comm_time=0.02)
    for pert in (0.05, 0.3, 0.9):
        for kw in (dict(sync=plan), dict(orders=inst.orders)):
            res = simulate(inst.durations, inst.zones, "fixed_order", perturbation=pert,
                           runs=300, seed=seed, stop_time=0.1, comm_time=0.02, **kw)
            assert res.num_collisions == 0 and res.num_deadlocks == 0
            assert np.all(np.isfinite(res.cycle_times))
    # sanity of the collision counter: the same plan without interlocks collides sometimes
    timed = simulate(inst.durations, inst.zones, "timed", starts=inst.starts, perturbation=0.3,
                     runs=300, seed=seed)
    if seed in (0, 1, 2, 3):
        assert timed.num_collisions > 0


def test_nominal_fixed_order_matches_sync_plan():
    inst = random_instance(4, num_robots=3, num_tasks=4, num_zones=6)
    plan = synchronize(inst.durations, inst.zones, inst.orders, inst.starts, stop_time=0.2,
                       comm_time=0.1)
    res = simulate(inst.durations, inst.zones, "fixed_order", sync=plan, perturbation=0.0,
                   runs=3, stop_time=0.2, comm_time=0.1)
    assert res.cycle_times == pytest.approx([plan.cycle_time] * 3)
    assert res.nominal_cycle_time == pytest.approx(plan.cycle_time)


def test_fifo_deadlock_detected():
    # A holds z0 over segments 0..2 and needs z1 from segment 1; B holds z1 over 0..2 and needs
    # z0 from segment 1: both grab their first zone at t = 0 and then wait for each other.
    durations = {"A": [1.0, 1.0, 1.0], "B": [1.0, 1.0, 1.0]}
    zones = [("A", 0, 2, "B", 1, 2), ("B", 0, 2, "A", 1, 2)]
    res = simulate(durations, zones, "fifo", perturbation=0.2, runs=50, seed=3)
    assert res.num_deadlocks == 50 and np.all(np.isnan(res.cycle_times))
    assert res.to_json()["cycle_times"][0] is None
    # fixed order (A first in both zones) runs them one after the other, no deadlock
    fixed = simulate(durations, zones, "fixed_order", orders={0: "A", 1: "A"},
                     perturbation=0.2, runs=50, seed=3)
    assert fixed.num_deadlocks == 0 and fixed.num_collisions == 0
    assert fixed.nominal_cycle_time == pytest.approx(6.0)


def test_fifo_two_robots_by_hand():
    # B asks for the zone at t = 0.5 (after its first segment) + stop 0.2 + comm 0.1 = 0.8;
    # A asks at 0 (first segment: no stop) + comm 0.1 = 0.1, gets it, holds it until 2.1.
    durations = {"A": [2.0, 1.0], "B": [0.5, 1.0]}
    zones = [("A", 0, 0, "B", 1, 1)]
    res = simulate(durations, zones, "fifo", perturbation=0.0, runs=1, stop_time=0.2,
                   comm_time=0.1)
    assert res.cycle_times[0] == pytest.approx(3.1)   # B: 2.1 + 1.0; A: 2.1 + 1.0
    # with A slowed down FIFO gives the zone to B first
    durations = {"A": [0.2, 3.0, 1.0], "B": [0.5, 1.0]}
    zones = [("A", 1, 1, "B", 1, 1)]
    res = simulate(durations, zones, "fifo", perturbation=0.0, runs=1, stop_time=0.2,
                   comm_time=0.1)
    # A requests at 0.2 + 0.3 = 0.5 and wins; B requests at 0.8, waits until 3.5, ends 4.5
    assert res.cycle_times[0] == pytest.approx(4.5)


@pytest.mark.parametrize("seed", range(6))
def test_fifo_matches_event_graph_of_its_own_orders(seed):
    """FIFO start times equal the earliest execution of the precedence graph built from the order
    in which the FIFO run let robots into each zone (an independent recomputation)."""
    inst = random_instance(seed + 100, num_robots=3, num_tasks=4, num_zones=6)
    stop = 0.15
    res = simulate(inst.durations, inst.zones, "fifo", perturbation=0.0, runs=1, stop_time=stop)
    if res.num_deadlocks:
        pytest.skip("this instance deadlocks under FIFO")
    names = list(inst.durations)
    sizes = [len(inst.durations[n]) for n in names]
    # replay with the perturbed-free FIFO: which robot entered each zone first
    from robocell.sync.simulate import _fifo_runs, _fifo_tables
    from robocell.sync.problem import normalize
    inp = normalize(inst.durations, inst.zones)
    off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    flat = np.concatenate([inst.durations[n] for n in names])
    st, en, dead = _fifo_runs(flat[None, :].copy(), np.array(sizes), off, *_fifo_tables(inp, off),
                              stop, 0.0)
    arcs = []
    for a, af, al, b, bf, bl in inp.zones:
        if st[0][off[a] + af] <= st[0][off[b] + bf]:
            arcs.append((a, al, b, bf))
        else:
            arcs.append((b, bl, a, af))
    # FIFO: every request point costs the stop time, also for the robot that enters first;
    # an own-sequence arc (r, k-1) -> (r, k) adds that delay without adding a constraint
    waited = {(b, j) for _, _, b, j in arcs}
    for a, af, al, b, bf, bl in inp.zones:
        for r, k in ((a, af), (b, bf)):
            if k > 0 and (r, k) not in waited:
                arcs.append((r, k - 1, r, k))
                waited.add((r, k))
    graph = EventGraph(sizes, arcs, stop_time=stop)
    assert graph.cycle_time(flat) == pytest.approx(res.cycle_times[0])
    assert graph.starts(flat) == pytest.approx(st[0])


def test_deterministic_and_seeded():
    inst = random_instance(2, num_robots=3, num_tasks=4, num_zones=6)
    a = simulate(inst.durations, inst.zones, "fifo", runs=200, seed=7)
    b = simulate(inst.durations, inst.zones, "fifo", runs=200, seed=7)
    c = simulate(inst.durations, inst.zones, "fifo", runs=200, seed=8)
    assert np.array_equal(a.cycle_times, b.cycle_times, equal_nan=True)
    assert not np.array_equal(a.cycle_times, c.cycle_times, equal_nan=True)
    # perturbation bounded: every duration within +-10 % -> fixed-order cycle within +-10 %
    f = simulate(inst.durations, inst.zones, "fixed_order", orders=inst.orders, runs=500,
                 seed=1, perturbation=0.1)
    assert np.all(f.cycle_times <= 1.1 * f.nominal_cycle_time + 1e-9)
    assert np.all(f.cycle_times >= 0.9 * f.nominal_cycle_time - 1e-9)


def test_only_motions_perturbed():
    durations = {"A": [1.0, 2.0, 1.0]}
    kinds = {"A": ["motion", "process", "motion"]}
    res = simulate(durations, [], "fixed_order", orders={}, kinds=kinds, perturbation=0.5,
                   runs=100, seed=0)
    assert np.all(res.cycle_times >= 3.0 - 1e-9) and np.all(res.cycle_times <= 5.0 + 1e-9)
    assert res.cycle_times.std() > 0


def test_speed_and_robustness_block():
    inst = random_instance(5, num_robots=4, num_tasks=15, num_zones=25)
    plan = synchronize(inst.durations, inst.zones, inst.orders, inst.starts)
    simulate(inst.durations, inst.zones, "fifo", runs=2, seed=0)       # compile (cached)
    t0 = time.perf_counter()
    block = robustness(inst.durations, inst.zones, orders=inst.orders, sync=plan, runs=1000, seed=0)
    assert time.perf_counter() - t0 < 2.0
    assert set(block["policies"]) == {"fixed_order", "fifo"}
    fo = block["policies"]["fixed_order"]
    assert len(fo["cycle_times"]) == 1000 and fo["collisions"] == 0 and fo["deadlocks"] == 0


def test_bad_policy():
    with pytest.raises(ValueError, match="choose one of"):
        simulate({"A": [1.0]}, [], "lifo")


def test_fifo_schedule_baseline():
    from robocell.sync import check_sync, fifo_schedule
    inst = random_instance(11, num_robots=3, num_tasks=4, num_zones=6)
    out = fifo_schedule(inst.durations, inst.zones, stop_time=0.1, comm_time=0.05)
    assert out is not None
    starts, orders, cycle = out
    res = simulate(inst.durations, inst.zones, "fifo", perturbation=0.0, runs=1, stop_time=0.1,
                   comm_time=0.05)
    assert cycle == pytest.approx(res.nominal_cycle_time)
    # the FIFO execution respects its own zone orders: one point per zone is admissible
    pts = []
    for z, (a, af, al, b, bf, bl) in enumerate(inst.zones):
        pts.append((a, al, b, bf) if orders[z] == a else (b, bl, a, af))
    assert check_sync(inst.durations, inst.zones, orders, starts, pts) == []
    assert fifo_schedule({"A": [1.0, 1.0, 1.0], "B": [1.0, 1.0, 1.0]},
                         [("A", 0, 2, "B", 1, 2), ("B", 0, 2, "A", 1, 2)]) is None
