"""The exact methods agree on the optimum; every schedule passes the independent checker."""
import itertools
import json
import subprocess
import sys

import pytest

from robocell.coordination import (CoordinationProblem, check_schedule, earliest_starts, makespan,
                                   solve_coordination, write_problem)
from robocell.coordination.generate import random_instance


def brute_force(p):
    """Optimum by enumerating every order vector (independent of all solvers)."""
    best = float("inf")
    for orders in itertools.product([True, False], repeat=p.num_zones):
        s = earliest_starts(p, orders)
        if s is not None:
            best = min(best, makespan(p, s))
    return best


@pytest.mark.parametrize("seed", range(12))
def test_methods_agree_with_brute_force(seed):
    p = random_instance(2 + seed % 3, (3, 6), seed, near_width=0.3, num_random_zones=3)
    if p.num_zones > 11:
        p = p.with_zones(p.zones[:11])
    ref = brute_force(p)
    for m in ["bnb", "cpsat", "milp"] + (["pair"] if p.num_robots == 2 else []):
        r = solve_coordination(p, method=m, time_limit=10)
        assert r.status.value == "optimal", m
        assert r.objective == pytest.approx(ref, abs=1e-6), m
        assert r.bound == pytest.approx(ref, abs=1e-6), m
        assert check_schedule(p, r.solution["starts"]) == [], m
        assert len(r.solution["orders"]) == p.num_zones


@pytest.mark.parametrize("seed", range(6))
def test_methods_agree_on_larger_instances(seed):
    p = random_instance(3 + seed, 15, 100 + seed, near_width=0.25, num_random_zones=10 + 4 * seed)
    res = {m: solve_coordination(p, method=m, time_limit=20) for m in ("bnb", "cpsat", "milp")}
    for m, r in res.items():
        assert check_schedule(p, r.solution["starts"]) == [], m
        assert r.bound <= r.objective + 1e-9
    proven = [r.objective for r in res.values() if r.status.value == "optimal"]
    assert proven and max(proven) - min(proven) < 1e-6
    for r in res.values():  # nobody's schedule beats a proven optimum, no bound exceeds it
        assert r.objective >= min(proven) - 1e-6 and r.bound <= min(proven) + 1e-6


@pytest.mark.parametrize("seed", range(15))
def test_pair_dp_matches_cpsat(seed):
    p = random_instance(2, (4, 14), 300 + seed, near_width=0.35, num_random_zones=6)
    a = solve_coordination(p, method="pair")
    b = solve_coordination(p, method="cpsat")
    assert a.objective == pytest.approx(b.objective, abs=1e-6)
    assert check_schedule(p, a.solution["starts"]) == []


def test_bnb_time_limit_gives_valid_bound():
    p = random_instance(10, 40, 7, near_width=0.3, num_random_zones=150)
    r = solve_coordination(p, method="bnb", time_limit=0.2)
    assert check_schedule(p, r.solution["starts"]) == []
    assert r.bound <= r.objective + 1e-9
    ref = solve_coordination(p, method="cpsat", time_limit=10)
    if ref.status.value == "optimal":
        assert r.bound <= ref.objective + 1e-6 <= r.objective + 2e-6


def test_single_robot_and_no_zones():
    p = CoordinationProblem([("R1", [1.0, 2.0])])
    for m in ("bnb", "cpsat", "milp"):
        r = solve_coordination(p, method=m)
        assert r.objective == pytest.approx(3.0) and r.status.value == "optimal"


def test_cli_json(tmp_path):
    p = random_instance(3, 6, 1, near_width=0.3, num_random_zones=3)
    f = tmp_path / "p.json"
    write_problem(p, f)
    out = subprocess.run([sys.executable, "-m", "robocell.cli", "solve", "coordination", str(f),
                          "--method", "cpsat", "--time-limit", "5", "--json"],
                         capture_output=True, text=True, check=True).stdout
    data = json.loads(out)
    assert set(data) == {"problem", "status", "objective", "bound", "seconds", "solution"}
    assert data["problem"] == "coordination" and data["status"] == "optimal"
    assert check_schedule(p, data["solution"]["starts"]) == []
    bad = subprocess.run([sys.executable, "-m", "robocell.cli", "solve", "coordination", str(f),
                          "--method", "nope"], capture_output=True, text=True)
    assert bad.returncode == 2 and "choose one of bnb" in bad.stderr and "Traceback" not in bad.stderr


def test_plot_returns_figure():
    from robocell.coordination import plot_coordination_diagram
    p = random_instance(2, 6, 2, near_width=0.35)
    r = solve_coordination(p)
    fig = plot_coordination_diagram(p, "R1", "R2", starts=r.solution["starts"], cells={(0, 0): False})
    assert fig.axes and len(fig.axes[0].patches) >= 1 + p.num_zones


@pytest.mark.parametrize("seed", range(10))
def test_compressed_diagram_equals_full_grid(seed):
    """Keeping only the via-points where earliest-start schedules wait loses nothing."""
    import numpy as np
    from robocell.coordination.twobot import pair_dp, pair_rectangles, solve_diagram
    rng = np.random.default_rng(seed)
    p = random_instance(2, (5, 20), 500 + seed, near_width=0.3, num_random_zones=4)
    X = np.concatenate(([0.0], np.cumsum(p.durations[0])))
    Y = np.concatenate(([0.0], np.cumsum(p.durations[1])))
    zones = [(z.a_first, z.a_last, z.b_first, z.b_last) if z.a == "R1" else
             (z.b_first, z.b_last, z.a_first, z.a_last) for z in p.zones]
    fixed = rng.integers(-1, 2, len(zones))      # also with some orders fixed
    for f in (None, fixed):
        R = pair_rectangles(X, Y, zones, f)
        full = pair_dp(X, Y, R)[0][-1, -1]
        assert solve_diagram(X, Y, R)[0] == pytest.approx(full, abs=1e-9)


@pytest.mark.parametrize("branching", ["maxmax", "maxsum"])
def test_bnb_branching_rules_agree(branching):
    for seed in range(4):
        p = random_instance(4, 10, 700 + seed, near_width=0.3, num_random_zones=12)
        a = solve_coordination(p, method="bnb", branching=branching)
        b = solve_coordination(p, method="bnb", pair_bounds=False)
        c = solve_coordination(p, method="cpsat")
        assert a.objective == pytest.approx(c.objective) == b.objective
        assert check_schedule(p, a.solution["starts"]) == []
