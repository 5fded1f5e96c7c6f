"""Coordinate path without a dense matrix (sequencing/large.py): on-the-fly TSPLIB distances equal
the reader's matrix, a generated > 6000-node GTSP-LIB file solved through the CLI with the tour and
objective checked independently from the coordinates, the bound checked against brute force, and
auto's choice of `large` on a dense instance with many clusters."""
import itertools
import json
import subprocess
import sys

import numpy as np
import pytest

from robocell.errors import StationError
from robocell.sequencing import GTSPProblem, check_tour, solve_gtsp, solve_tsp
from robocell.sequencing.formats import MAX_NODES, _coord_matrix, read_problem
from robocell.sequencing.large import CoordProblem, _pair_dists


def _coords(rng, etype, n):
    if etype == "GEO":       # DDD.MM
        lat = rng.integers(-80, 80, n) + rng.integers(0, 60, n) / 100.0
        lon = rng.integers(-170, 170, n) + rng.integers(0, 60, n) / 100.0
        return np.column_stack([lat, lon])
    if etype == "EUC_3D":
        return rng.uniform(0, 1000, (n, 3))
    return np.round(rng.uniform(0, 5000, (n, 2)), 2)


@pytest.mark.parametrize("etype", ["EUC_2D", "CEIL_2D", "ATT", "MAN_2D", "MAX_2D", "GEO",
                                   "EUC_3D"])
def test_on_the_fly_distances_equal_the_dense_matrix(etype):
    rng = np.random.default_rng(1)
    n = 120
    xy = _coords(rng, etype, n)
    D = _coord_matrix("x", etype, xy)
    p = CoordProblem(xy, etype, [[v] for v in range(n)])
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    mask = i != j
    got = _pair_dists(i[mask].ravel(), j[mask].ravel(), p.mode, p._X, np.zeros((1, 1)))
    assert np.array_equal(got, D[mask].ravel())


def _write_gtsp(path, xy, clusters):
    lines = [f"NAME : gen{len(xy)}", "TYPE : GTSP", f"DIMENSION : {len(xy)}",
             f"GTSP_SETS : {len(clusters)}", "EDGE_WEIGHT_TYPE : EUC_2D", "NODE_COORD_SECTION"]
    lines += [f"{k + 1} {x:.0f} {y:.0f}" for k, (x, y) in enumerate(xy)]
    lines.append("GTSP_SET_SECTION")
    lines += [f"{s + 1} " + " ".join(str(v + 1) for v in c) + " -1" for s, c in enumerate(clusters)]
    lines.append("EOF")
    path.write_text("\n".join(lines) + "\n")


def test_generated_large_gtsp_through_the_cli(tmp_path):
    rng = np.random.default_rng(3)
    n, m = 6500, 1300
    assert n > MAX_NODES
    xy = np.round(rng.uniform(0, 100000, (n, 2)))
    # spatial clusters: nodes sorted by coarse grid cell, cut into groups of 5
    order = np.lexsort((xy[:, 1] // 5000, xy[:, 0] // 5000))
    clusters = [sorted(int(v) for v in order[5 * k:5 * k + 5]) for k in range(m)]
    f = tmp_path / "gen6500.gtsp"
    _write_gtsp(f, xy, clusters)
    with pytest.raises(StationError, match="dense-matrix limit"):
        read_problem(f)                               # library default: refused, clear fix
    limit = 3.0
    # compile in this process first (numba's on-disk cache), so that the time check below measures
    # the solver and not a first compilation in the subprocess
    from robocell.sequencing.large import compile_kernels
    compile_kernels()
    out = subprocess.run([sys.executable, "-m", "robocell.cli", "solve", "gtsp", str(f),
                          "--time-limit", str(limit), "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["status"] == "feasible" and res["method"] == "large"
    tour = [v - 1 for v in res["solution"]["tour"]]            # file numbers are 1..n
    assert len(tour) == m and len(set(tour)) == m
    cl_of = {v: k for k, c in enumerate(clusters) for v in c}
    assert sorted(cl_of[v] for v in tour) == list(range(m))
    P = xy[tour]
    seg = P - np.roll(P, -1, axis=0)
    obj = float(np.floor(np.sqrt((seg ** 2).sum(axis=1)) + 0.5).sum())   # TSPLIB nint
    assert obj == res["objective"]
    assert res["bound"] is not None and 0 < res["bound"] <= obj
    # a real tour: far shorter than a random order of m of the points
    rnd = xy[rng.permutation(n)[:m]]
    seg = rnd - np.roll(rnd, -1, axis=0)
    assert obj < 0.2 * np.sqrt((seg ** 2).sum(axis=1)).sum()
    assert res["seconds"] < limit + 3.0             # generous: the machine is shared


def test_bound_and_tour_vs_brute_force_on_tiny_coordinate_instances():
    rng = np.random.default_rng(8)
    from robocell.sequencing.large import solve_large
    for trial in range(12):
        m = int(rng.integers(2, 6))
        sizes = rng.integers(1, 4, m)
        n = int(sizes.sum())
        xy = np.round(rng.uniform(0, 100, (n, 2)))
        perm = rng.permutation(n)
        clusters, k = [], 0
        for s in sizes:
            clusters.append([int(v) for v in perm[k:k + s]])
            k += s
        etype = ["EUC_2D", "CEIL_2D", "ATT", "MAN_2D"][trial % 4]
        p = CoordProblem(xy, etype, clusters)
        D = _coord_matrix("x", etype, xy)
        best = np.inf
        for order in itertools.permutations(range(1, m)):
            seq = [0] + list(order)
            for nodes in itertools.product(*[clusters[c] for c in seq]):
                best = min(best, sum(D[nodes[i], nodes[(i + 1) % m]] for i in range(m)))
        tour, obj, bound, _ = solve_large(p, time_limit=0.5, seed=0)
        assert check_tour(p, tour) == []
        assert obj == sum(D[tour[i], tour[(i + 1) % m]] for i in range(m))
        assert obj >= best and bound is not None and bound <= best


def test_auto_on_a_1500_node_tsp_keeps_the_time_limit_and_large_gives_a_bound():
    """auto sends a 1500-node TSP at 1 s to ils (see large.ILS_MAX_NODES); method large on the
    same matrix gives a tour and a valid bound; both keep the time limit."""
    rng = np.random.default_rng(2)
    n = 1500
    pts = rng.uniform(0, 1000, (n, 2))
    cost = np.rint(np.sqrt(((pts[:, None, :] - pts[None, :, :]) ** 2).sum(-1)))
    for method, expect in (("auto", "ils"), ("large", "large")):
        r = solve_tsp(cost, method=method, time_limit=1.0, seed=0)
        assert r.method == expect and r.status.value == "feasible"
        t = r.solution["tour"]
        assert sorted(t) == list(range(n))
        assert r.objective == sum(cost[t[i], t[(i + 1) % n]] for i in range(n))
        assert r.seconds < 3.0
    assert r.bound is not None and r.bound <= r.objective
    # GTSP on a matrix through the registered method
    clusters = [list(range(k, k + 3)) for k in range(0, 300, 3)]
    sub = cost[:300, :300]
    p = GTSPProblem(sub, clusters)
    r = solve_gtsp(p, method="large", time_limit=0.5)
    assert check_tour(p, r.solution["tour"]) == [] and r.bound <= r.objective


def test_huge_explicit_file_is_a_clear_error(tmp_path):
    f = tmp_path / "big.atsp"
    f.write_text(f"NAME: big\nTYPE: ATSP\nDIMENSION: {MAX_NODES + 1}\nEDGE_WEIGHT_TYPE: EXPLICIT\n"
                 "EDGE_WEIGHT_FORMAT: FULL_MATRIX\nEDGE_WEIGHT_SECTION\n0 1\nEOF\n")
    with pytest.raises(StationError, match="needs a dense matrix") as ei:
        read_problem(f, allow_large=True)
    assert str(f) in str(ei.value) and "EDGE_WEIGHT_TYPE" in str(ei.value)
    out = subprocess.run([sys.executable, "-m", "robocell.cli", "solve", "atsp", str(f)],
                         capture_output=True, text=True)
    assert out.returncode == 2 and "Traceback" not in out.stderr


def _write_tsp(path, n, seed):
    rng = np.random.default_rng(seed)
    xy = np.round(rng.uniform(0, 10000, (n, 2)))
    path.write_text(f"NAME : {path.stem}\nTYPE : TSP\nDIMENSION : {n}\nEDGE_WEIGHT_TYPE : EUC_2D\n"
                    "NODE_COORD_SECTION\n" + "".join(f"{k + 1} {x:.0f} {y:.0f}\n"
                                                    for k, (x, y) in enumerate(xy)) + "EOF\n")
    return path


def _cli_tsp(f, limit="1"):
    out = subprocess.run([sys.executable, "-m", "robocell.cli", "solve", "tsp", str(f),
                          "--time-limit", limit, "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    dense = read_problem(f)                       # matrix path, independent distances
    assert hasattr(dense.problem, "cost")
    tour = [v - 1 for v in res["solution"]["tour"]]
    assert check_tour(dense.problem, tour) == []
    assert dense.problem.tour_cost(tour) == res["objective"]
    return res


def test_cli_keeps_coordinates_when_large_would_run_anyway(tmp_path):
    """A 3500-node EUC_2D TSP under the node limit but above large.ILS_MAX_NODES: with auto and a
    1 s limit the CLI solves it on coordinates (no matrix); the tour is checked on the matrix read
    by the library."""
    from robocell.sequencing.large import ILS_MAX_NODES, compile_kernels, prefer_large
    n = 3500
    assert n > ILS_MAX_NODES
    f = _write_tsp(tmp_path / "gen3500.tsp", n, 6)
    compile_kernels()
    assert prefer_large(n, n, 1.0)
    pf = read_problem(f, allow_large=True, prefer_coords=lambda n, m: prefer_large(n, m, 1.0))
    assert isinstance(pf.problem, CoordProblem)
    res = _cli_tsp(f)
    assert res["method"] == "large"
    assert res["bound"] <= res["objective"]


def test_cli_sends_a_mid_size_tsp_to_ils(tmp_path):
    """A 2000-node TSP at 1 s: ils's start fits in half the limit, so auto reads the matrix and
    runs ils (better tours than large on TSPLIB pr1002-pcb3038); a GTSP of the same size with
    1000 clusters still goes to large."""
    from robocell.sequencing.large import prefer_large
    n = 2000
    assert not prefer_large(n, n, 1.0)
    assert prefer_large(n, 1001, 1.0)
    res = _cli_tsp(_write_tsp(tmp_path / "gen2000.tsp", n, 6))
    assert res["method"] == "ils"
