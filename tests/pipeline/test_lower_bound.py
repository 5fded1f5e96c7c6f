"""The pipeline's proven lower bound (R||Cmax on process + cheapest in-arc, plus one return arc
per robot, in integer milliseconds) never exceeds the exact min-max routing optimum (Paper E
branch and bound), also on instances where the optimum leaves a robot idle."""
import numpy as np
import pytest

from robocell.balancing import solve_routing
from robocell.balancing.routing import RoutingProblem, random_station_routing
from robocell.pipeline.balance import routing_lower_bound


@pytest.mark.parametrize("seed", range(6))
def test_bound_below_exact_optimum(seed):
    p = random_station_routing(2 + seed % 2, 6, seed=seed)
    exact = solve_routing(p, method="bnb", time_limit=60, seed=0)
    assert exact.status.value == "optimal"
    lb, res = routing_lower_bound(p, time_limit=10)
    assert res.status.value == "optimal"
    assert lb <= exact.objective + 1e-9
    assert lb > 0.5 * exact.objective       # and not trivially weak


def test_bound_valid_when_a_robot_stays_idle():
    """Robot 2 is far from everything (expensive arcs): the optimum leaves it idle, and its
    return-arc job must not push the bound above the optimum."""
    C0 = np.array([[0, 1, 1], [1, 0, 1], [1, 1, 0]], float)
    C1 = np.array([[0, 50, 50], [50, 0, 1], [50, 1, 0]], float)
    p = RoutingProblem(["A", "B"], [0, 0], [C0, C1], [[[1], [1]], [[2], [2]]],
                       np.array([[1.0, 1.0], [1.0, 1.0]]), [], True, ["t0", "t1"], "idle")
    exact = solve_routing(p, method="bnb", time_limit=10)
    assert exact.objective == pytest.approx(5.0)      # A does both: 1 + 1 + 1 + 1 + 1
    lb, _ = routing_lower_bound(p, time_limit=5)
    assert lb <= exact.objective + 1e-9
