"""Routing (min-max heterogeneous GVRP) and mTSP: brute force, independent checker, JSON, CLI."""
import itertools
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from robocell.balancing import (RoutingProblem, check_routing, random_station_routing, read_routing,
                                routing_makespan, solve_routing)
from robocell.balancing.mtsp import check_mtsp, solve_mtsp
from robocell.errors import StationError
from robocell.result import Status


def brute_force(p: RoutingProblem) -> float:
    """Every assignment, every order, every alternative (tiny instances only)."""
    n, R = p.num_tasks, p.num_robots
    prec = set(p.precedences)
    best = math.inf
    for assign in itertools.product(range(R), repeat=n):
        if any(not p.allowed(i, assign[i]) for i in range(n)):
            continue
        worst = 0.0
        for r in range(R):
            tasks = [i for i in range(n) if assign[i] == r]
            rb = math.inf
            for perm in itertools.permutations(tasks):
                if any((b, a) in prec for a, b in itertools.combinations(perm, 2)):
                    continue
                for nodes in itertools.product(*[p.alternatives[t][r] for t in perm]):
                    rb = min(rb, p.route_load(r, list(zip(perm, nodes))))
            worst = max(worst, rb if tasks else 0.0)
        best = min(best, worst)
    return best


def random_tiny(rng, R, n, prec):
    costs, alts = [], [[[] for _ in range(R)] for _ in range(n)]
    for r in range(R):
        k = 1 + n * 2
        c = rng.uniform(0.1, 3.0, size=(k, k))  # asymmetric, no triangle inequality
        np.fill_diagonal(c, 0.0)
        costs.append(c)
        for i in range(n):
            if rng.random() < 0.8:
                alts[i][r] = sorted(rng.choice(np.arange(1, k), int(rng.integers(1, 3)), replace=False).tolist())
    for i in range(n):
        if not any(alts[i]):
            alts[i][0] = [1]
    precs = [(0, 1), (2, 3)] if prec and n >= 4 else []
    return RoutingProblem([f"R{r}" for r in range(R)], [0] * R, costs, alts,
                          rng.uniform(0.2, 1.0, size=(n, R)), precs, bool(rng.random() < 0.5))


def test_bnb_matches_brute_force():
    rng = np.random.default_rng(11)
    for k in range(8):
        p = random_tiny(rng, int(rng.integers(1, 4)), int(rng.integers(1, 6)), k % 2 == 0)
        bf = brute_force(p)
        r = solve_routing(p, method="bnb", time_limit=10, seed=k)
        assert r.status == Status.OPTIMAL
        assert not check_routing(p, r.solution)
        assert routing_makespan(p, r.solution) == pytest.approx(r.objective)
        assert r.objective == pytest.approx(bf, rel=1e-9), k
        h = solve_routing(p, method="heuristic", time_limit=0.2, seed=k)
        assert not check_routing(p, h.solution)
        assert h.objective >= bf - 1e-9
        assert h.bound <= bf + 1e-9


def test_station_like_instance_all_methods():
    p = random_station_routing(3, 8, seed=2)
    res = {m: solve_routing(p, method=m, time_limit=1.0, seed=0) for m in ("bnb", "heuristic", "ortools")}
    for m, r in res.items():
        assert not check_routing(p, r.solution), m
        assert routing_makespan(p, r.solution) == pytest.approx(r.objective)
    assert res["bnb"].status == Status.OPTIMAL
    for m in ("heuristic", "ortools"):
        assert res[m].objective >= res["bnb"].objective - 1e-9


def test_checker_and_bad_input(tmp_path):
    p = random_station_routing(2, 3, seed=0)
    assert check_routing(p, {"routes": {"R1": [], "R2": []}})  # tasks missing
    with pytest.raises(StationError, match="start node"):
        RoutingProblem(["A"], [5], [np.zeros((2, 2))], [[[1]]], np.zeros((1, 1)))
    f = tmp_path / "bad.json"
    f.write_text(json.dumps({"robots": [{"name": "R1", "cost": [[0]]}], "tasks": [{"alternatives": {"R9": [0]}}]}))
    with pytest.raises(StationError, match="R9"):
        read_routing(f)


def _write_json(path):
    data = {"robots": [{"name": "R1", "start": 0, "cost": [[0, 1, 2], [1, 0, 1], [2, 1, 0]]},
                       {"name": "R2", "start": 0, "cost": [[0, 2], [2, 0]]}],
            "tasks": [{"name": "S1", "alternatives": {"R1": [1], "R2": [1]}, "process_time": {"R1": 1, "R2": 1}},
                      {"name": "S2", "alternatives": {"R1": [2]}, "process_time": 0.5}],
            "precedences": [["S1", "S2"]], "closed": True}
    path.write_text(json.dumps(data))


def test_json_and_cli(tmp_path, capsys):
    from robocell.cli import main
    f = tmp_path / "r.json"
    _write_json(f)
    p = read_routing(f)
    r = solve_routing(p, time_limit=1)
    assert r.status == Status.OPTIMAL and not check_routing(p, r.solution)
    assert main(["solve", "routing", str(f), "--json", "--time-limit", "1"]) == 0
    js = json.loads(capsys.readouterr().out)
    assert js["problem"] == "routing" and js["objective"] == pytest.approx(r.objective)
    assert set(js["solution"]["routes"]) == {"R1", "R2"}
    assert main(["solve", "routing", str(tmp_path / "no.json")]) == 2
    assert "no.json" in capsys.readouterr().err
    assert main(["solve", "routing", str(f), "--method", "nope"]) == 2


def test_cli_subprocess_exit_code(tmp_path):
    """One real process: bad input gives exit 2 and no traceback."""
    bad = subprocess.run([sys.executable, "-m", "robocell.cli", "solve", "rcmax", str(tmp_path / "no.txt")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr and "no.txt" in bad.stderr
    f = tmp_path / "r.json"
    _write_json(f)
    ok = subprocess.run([sys.executable, "-m", "robocell.cli", "solve", "routing", str(f), "--json",
                         "--method", "heuristic", "--time-limit", "0.5"], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["problem"] == "routing"   # nothing else on stdout (HiGHS banner)


def test_mtsp_small():
    rng = np.random.default_rng(0)
    xy = rng.uniform(0, 100, size=(9, 2))
    c = np.linalg.norm(xy[:, None] - xy[None], axis=2)
    r = solve_mtsp(c, 2, time_limit=0.5)
    errs, mk = check_mtsp(c, 2, r.solution)
    assert not errs and mk == pytest.approx(r.objective)
    # brute force: every split of cities into 2 tours, best tour per part
    cities = list(range(1, 9))
    best = math.inf

    def tour(part):
        if not part:
            return 0.0
        return min(sum(c[a, b] for a, b in zip((0,) + q, q + (0,))) for q in itertools.permutations(part))
    for mask in range(1 << 7):  # city 8 always in part B (symmetry)
        a = [v for k, v in enumerate(cities[:-1]) if mask >> k & 1]
        b = [v for v in cities if v not in a]
        best = min(best, max(tour(tuple(a)), tour(tuple(b))))
    assert r.objective >= best - 1e-9 and r.bound <= best + 1e-9
    assert r.objective <= best * 1.05


def test_held_karp_bound_is_below_tsp_optimum():
    from robocell.balancing.mtsp import held_karp_bound
    rng = np.random.default_rng(5)
    for _ in range(3):
        xy = rng.uniform(0, 100, size=(8, 2))
        c = np.linalg.norm(xy[:, None] - xy[None], axis=2)
        opt = min(sum(c[a, b] for a, b in zip((0,) + q, q + (0,))) for q in itertools.permutations(range(1, 8)))
        hk = held_karp_bound(c)
        assert 0.8 * opt <= hk <= opt + 1e-6


def test_mtsp_cli(tmp_path, capsys):
    from robocell.cli import main
    f = tmp_path / "t.tsp"
    rng = np.random.default_rng(1)
    xy = rng.integers(0, 100, size=(12, 2))
    f.write_text("NAME: t\nTYPE: TSP\nDIMENSION: 12\nEDGE_WEIGHT_TYPE: EUC_2D\nNODE_COORD_SECTION\n"
                 + "".join(f"{i + 1} {x} {y}\n" for i, (x, y) in enumerate(xy)) + "EOF\n")
    assert main(["solve", "mtsp", str(f), "--robots", "3", "--time-limit", "0.5", "--json"]) == 0
    js = json.loads(capsys.readouterr().out)
    nodes = sorted(v for r in js["solution"]["routes"].values() for v in r)
    assert nodes == list(range(2, 13)) and js["bound"] <= js["objective"]


def test_mtsp_bound_valid_without_triangle_inequality():
    """A detour through a cheap hub beats the direct arcs: the bound must not be the direct round trip."""
    from robocell.balancing.mtsp import mtsp_lower_bound
    c = np.full((4, 4), 100.0)
    np.fill_diagonal(c, 0.0)
    c[0, 1] = c[1, 0] = 1.0          # hub 1 next to the depot
    c[1, 2] = c[2, 1] = c[1, 3] = c[3, 1] = 1.0
    c[2, 3] = c[3, 2] = 1.0
    # best single tour 0-1-2-3-0 would use 3->0 = 100; 0-1-2-3-1-0 is not a tour; brute force:
    best = min(sum(c[a, b] for a, b in zip((0,) + q, q + (0,))) for q in itertools.permutations((1, 2, 3)))
    assert mtsp_lower_bound(c, 1) <= best + 1e-9
    r = solve_mtsp(c, 2, time_limit=0.3)
    assert r.bound <= r.objective


def test_heuristic_on_a_work_budget_is_deterministic():
    """max_rounds + a deterministic GTSP method: the same seed gives the same routes, and the
    result says the work budget (not the clock) stopped it."""
    from robocell.balancing.routing import solve_heuristic
    from robocell.pipeline.budget import Budget
    p = random_station_routing(3, 14, seed=4)
    runs = [solve_heuristic(p, time_limit=60, seed=2, max_rounds=5, gtsp_method=Budget().gtsp)
            for _ in range(2)]
    assert runs[0].solution == runs[1].solution
    assert runs[0].limit == "work" and runs[0].stats["iterations"] == 5
    assert check_routing(p, runs[0].solution) == []


def test_lp_bounds_below_brute_force_on_random_matrices():
    """The LP bound and R||Cmax on its additive route bounds hold on random motion-time
    matrices without the triangle inequality, open and closed, with precedences."""
    from robocell.balancing.routing_lp import additive_rcmax_bound, routing_lp
    rng = np.random.default_rng(5)
    for k in range(12):
        p = random_tiny(rng, int(rng.integers(1, 4)), int(rng.integers(1, 6)), k % 2 == 0)
        bf = brute_force(p)
        lp = routing_lp(p, time_limit=20)
        assert lp.bound is not None and lp.bound <= bf + 1e-9, k
        add, _ = additive_rcmax_bound(p, lp, time_limit=10)
        assert add is None or add <= bf + 1e-9, k
