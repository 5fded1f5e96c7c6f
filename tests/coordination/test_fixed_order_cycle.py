"""fixed_order_cycle and infeasible_core: the zones that make a coordination problem infeasible, checked
against the exact branch and bound (an independent solver) on small random problems."""
import numpy as np
import pytest

from robocell.coordination import (CoordinationProblem, Zone, fixed_order_cycle,
                                   solve_coordination)
from robocell.result import Status


def _random_problem(rng):
    robots = [(f"R{i}", list(rng.uniform(0.5, 2.0, size=int(rng.integers(2, 5)))))
              for i in range(int(rng.integers(2, 4)))]
    zones = []
    for _ in range(int(rng.integers(1, 6))):
        a, b = rng.choice(len(robots), size=2, replace=False)
        na, nb = len(robots[a][1]), len(robots[b][1])
        i, j = int(rng.integers(na)), int(rng.integers(nb))
        first = [None, robots[a][0], robots[b][0]][int(rng.integers(3))]
        zones.append(Zone(robots[a][0], i, i, robots[b][0], j, j, first))
    return CoordinationProblem(robots, zones)


def test_two_cross_robot_precedences_against_the_route_orders():
    # task A (R1 segment 1) before task B (R2 segment 0), and task C (R2 segment 1) before task
    # D (R1 segment 0): R1 does D before A and R2 does B before C, so A < B < C < D < A
    p = CoordinationProblem([("R1", [1.0, 1.0]), ("R2", [1.0, 1.0])],
                            [Zone("R1", 1, 1, "R2", 0, 0, "R1"), Zone("R2", 1, 1, "R1", 0, 0, "R2")])
    cycle = fixed_order_cycle(p)
    assert cycle is not None and len(cycle) == 2
    assert solve_coordination(p, method="bnb", time_limit=5).status == Status.INFEASIBLE
    # either order fixed the other way round is a schedule
    q = CoordinationProblem([("R1", [1.0, 1.0]), ("R2", [1.0, 1.0])],
                            [Zone("R1", 1, 1, "R2", 0, 0, "R2"), Zone("R2", 1, 1, "R1", 0, 0, "R2")])
    assert fixed_order_cycle(q) is None


@pytest.mark.parametrize("seed", range(60))
def test_cycle_iff_branch_and_bound_proves_infeasible(seed):
    p = _random_problem(np.random.default_rng(seed))
    res = solve_coordination(p, method="bnb", time_limit=5)
    cycle = fixed_order_cycle(p)
    assert (cycle is not None) == (res.status == Status.INFEASIBLE), (cycle, res.summary())
    if cycle:
        assert all(z.first is not None for z in cycle)


@pytest.mark.parametrize("seed", range(40))
def test_infeasible_core_is_minimal_and_infeasible(seed):
    from robocell.coordination.solve import infeasible_core
    p = _random_problem(np.random.default_rng(1000 + seed))
    core = infeasible_core(p, time_limit=5)
    infeasible = solve_coordination(p, method="bnb", time_limit=5).status == Status.INFEASIBLE
    assert (core is not None) == infeasible
    if core is None:
        return
    # the core alone is infeasible (CP-SAT, an independent solver) and every zone is needed
    assert solve_coordination(p.with_zones(core), method="cpsat",
                              time_limit=5).status == Status.INFEASIBLE
    for k in range(len(core)):
        rest = core[:k] + core[k + 1:]
        assert solve_coordination(p.with_zones(rest), method="bnb",
                                  time_limit=5).status != Status.INFEASIBLE
