"""Sequencing benchmark: GTSP-LIB (vs best-known and vs OR-Tools routing), exact small GTSP-LIB,
TSPLIB <= 200 nodes (ils / lns), SOP (TSPLIB + SOPLIB2006).

    .venv/bin/python benchmarks/sequencing/run.py [--data-dir ../shared/data] [--sets gtsp,exact,tsp,sop]
        [--time-limit 5] [--seeds 0] [--tsp-method auto|lns] [--exact-time-limit 20] [--out benchmarks/results/sequencing.md]

Every objective printed here is recomputed from the file by GTSPProblem.tour_cost after
check_tour validated the tour. The heuristic stops early when it reaches the best-known value
(time-to-target); OR-Tools gets the full time limit.
"""
from __future__ import annotations

import argparse
import csv
import datetime
import os
import platform
import re
import sys
import time
from pathlib import Path

import numpy as np

from robocell.sequencing import GTSPProblem, check_tour, solve_gtsp
from robocell.sequencing.formats import read_problem
from robocell.sequencing.lns import lns

REPO = Path(__file__).resolve().parents[2]


def ortools_gtsp(problem: GTSPProblem, time_limit: float, seed: int = 0):
    """OR-Tools routing with one AddDisjunction per cluster (exactly one node visited).

    Routing needs a depot node: the depot is each node of the smallest cluster in turn (time split
    evenly), the other nodes of that cluster are left out. Returns (tour, objective)."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    sizes = [len(c) for c in problem.clusters]
    k0 = int(np.argmin(sizes))
    best = (None, np.inf)
    C = np.rint(problem.cost).astype(np.int64)
    for depot in problem.clusters[k0]:
        nodes = [depot] + [v for k, c in enumerate(problem.clusters) if k != k0 for v in c]
        sub = C[np.ix_(nodes, nodes)]
        np.fill_diagonal(sub, 0)
        if not problem.closed:
            sub[:, 0] = 0
        mgr = pywrapcp.RoutingIndexManager(len(nodes), 1, 0)
        routing = pywrapcp.RoutingModel(mgr)
        cb = routing.RegisterTransitMatrix(sub.tolist())
        routing.SetArcCostEvaluatorOfAllVehicles(cb)
        pos = {v: i for i, v in enumerate(nodes)}
        for k, c in enumerate(problem.clusters):
            if k != k0:
                routing.AddDisjunction([mgr.NodeToIndex(pos[v]) for v in c])
        params = pywrapcp.DefaultRoutingSearchParameters()
        params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
        params.local_search_metaheuristic = (
            routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH)
        params.time_limit.FromMilliseconds(int(1000 * time_limit / len(problem.clusters[k0])))
        sol = routing.SolveWithParameters(params)
        if sol is None:
            continue
        idx, tour = routing.Start(0), []
        while not routing.IsEnd(idx):
            tour.append(nodes[mgr.IndexToNode(idx)])
            idx = sol.Value(routing.NextVar(idx))
        obj = problem.tour_cost(tour)
        if obj < best[1]:
            best = (tour, obj)
    return best


def verified(pf, tour):
    errs = check_tour(pf.problem, tour)
    if errs:
        raise AssertionError(f"{pf.name}: invalid tour: {errs[0]}")
    return pf.problem.tour_cost(tour)


def warm_up():
    rng = np.random.default_rng(0)
    c = rng.uniform(0, 10, (12, 12))
    p = GTSPProblem(c, [[i, i + 1] for i in range(0, 12, 2)])
    lns(p, time_limit=1.0, max_iterations=20)
    solve_gtsp(p, method="held_karp")
    from robocell.sequencing.ils import compile_kernels
    compile_kernels()
    lns(GTSPProblem(c, [[i] for i in range(12)], precedences=[(1, 2)], start_cluster=0,
                    closed=False), time_limit=1.0, max_iterations=20)


def bench_gtsp(data, tl, seeds, lines, ortools_tl=None):
    ortools_tl = tl if ortools_tl is None else ortools_tl
    ref = {r["Name"]: float(r["BestKnown"]) for r in csv.DictReader(open(data / "gtsplib/reference.csv"))}
    rows = []
    lines += ["## GTSP-LIB, 45 instances with best-known values", "",
              f"lns: time limit {tl} s per run (stops early at the best-known value), seeds "
              f"{seeds}; OR-Tools routing (AddDisjunction per cluster, PATH_CHEAPEST_ARC + "
              f"GUIDED_LOCAL_SEARCH): {ortools_tl} s, one run (0 = not run). Gaps in % of best-known.", "",
              "| instance | best-known | lns best | lns mean gap % | lns mean s | hit BK | OR-Tools | OR-Tools gap % | lns better |",
              "|---|---|---|---|---|---|---|---|---|"]
    for name in sorted(ref, key=lambda s: (int(re.match(r"\d+", s).group()), s)):
        pf = read_problem(data / "gtsplib" / f"{name}.gtsp")
        bk = ref[name]
        objs, secs = [], []
        for s in seeds:
            t0 = time.perf_counter()
            tour, _, _ = lns(pf.problem, time_limit=tl, seed=s, max_stall=0, target=bk)
            secs.append(time.perf_counter() - t0)
            objs.append(verified(pf, tour))
        ot, oobj = ortools_gtsp(pf.problem, ortools_tl) if ortools_tl > 0 else (None, np.inf)
        if ot is not None:
            oobj = verified(pf, ot)
        gaps = [100 * (o - bk) / bk for o in objs]
        ogap = 100 * (oobj - bk) / bk
        better = min(objs) < oobj
        rows.append((name, bk, min(objs), float(np.mean(gaps)), float(np.mean(secs)),
                     any(o <= bk for o in objs), oobj, ogap, better, np.mean(objs) < oobj))
        r = rows[-1]
        ocols = (f"{oobj:.0f} | {ogap:.3f} | "
                 f"{'yes' if r[8] else ('tie' if min(objs) == oobj else 'no')}"
                 if ortools_tl > 0 else "- | - | -")
        lines.append(f"| {name} | {bk:.0f} | {r[2]:.0f} | {r[3]:.3f} | {r[4]:.1f} | "
                     f"{'yes' if r[5] else 'no'} | {ocols} |")
        print(lines[-1], flush=True)
    mg = np.mean([r[3] for r in rows])
    hits = sum(r[5] for r in rows)
    og = np.mean([r[7] for r in rows])
    better = sum(r[9] for r in rows)
    ties = sum(r[2] == r[6] for r in rows)
    vs = (f"OR-Tools mean gap {og:.3f} %; lns (mean over seeds) strictly better than OR-Tools "
          f"on {better}/{len(rows)} (target >= 90 %), best of lns equal to OR-Tools on {ties}"
          if ortools_tl > 0 else "OR-Tools not run")
    lines += ["", f"**Summary:** lns mean gap {mg:.3f} % (target <= 0.05 %), best-known hit on "
              f"{hits}/{len(rows)} (target >= 40), mean time {np.mean([r[4] for r in rows]):.1f} s; "
              f"{vs}.", ""]


def bench_exact(data, tl, lines):
    rows = list(csv.DictReader(open(data / "gtsplib/index.csv")))
    lines += ["## GTSP-LIB, instances with <= 40 clusters: exact methods", "",
              f"method held_karp when the DP is small, else milp (HiGHS: root LP with cluster-union "
              f"and cluster-pair subtour cuts, lns incumbent, then MILP); time "
              f"limit {tl} s each. 'optimal' = proven.", "",
              "| instance | clusters | nodes | method | status | objective | bound | s |",
              "|---|---|---|---|---|---|---|---|"]
    nopt, ntot = 0, 0
    from robocell.sequencing.held_karp import held_karp_size
    for r in sorted(rows, key=lambda r: (int(r["gtsp_sets"]), r["file"])):
        m, n = int(r["gtsp_sets"]), int(r["dimension"])
        if m > 40 or n > 6000:
            continue
        pf = read_problem(data / "gtsplib" / r["file"])
        states, work = held_karp_size(pf.problem)
        method = "held_karp" if states <= 1 << 24 and work <= 3e9 else "milp"
        res = solve_gtsp(pf.problem, method=method, time_limit=tl)
        obj = verified(pf, res.solution["tour"])
        ntot += 1
        nopt += res.status.value == "optimal"
        bnd = "-" if res.bound is None else f"{res.bound:.0f}"
        lines.append(f"| {r['file'][:-5]} | {m} | {n} | {res.method} | {res.status.value} | "
                     f"{obj:.0f} | {bnd} | {res.seconds:.1f} |")
        print(lines[-1], flush=True)
    lines += ["", f"**Summary:** proven optimal on {nopt}/{ntot} instances with <= 40 clusters "
              f"(target: all, each within 60 s).", ""]


def bench_tsp(data, tl, lines, method="auto"):
    """method auto: the heuristic auto picks above the Held-Karp size (ils for the symmetric
    instances, lns for the asymmetric ones), used here on every instance; lns: lns on all."""
    from robocell.sequencing.ils import applicable, ils
    best = {}
    for sub in ("tsp", "atsp"):
        for line in open(data / "tsplib" / sub / "bestSolutions.txt"):
            if ":" in line:
                k, v = line.split(":")[:2]
                try:
                    best[k.strip()] = float(v.split()[0])
                except (ValueError, IndexError):
                    pass
    lines += ["## TSPLIB symmetric and asymmetric, <= 200 nodes", "",
              f"{'ils (symmetric) / lns (asymmetric)' if method != 'lns' else 'lns'}, seed 0, "
              f"time limit {tl} s (stops at the optimal value).", "",
              "| instance | n | optimal | method | objective | reached | s |",
              "|---|---|---|---|---|---|---|"]
    reached, tot = 0, 0
    files = sorted((data / "tsplib/tsp").glob("*.tsp")) + sorted((data / "tsplib/atsp").glob("*.atsp"))
    for f in files:
        name = f.stem
        pf = read_problem(f)
        if pf.problem.num_nodes > 200 or name not in best:
            continue
        use_ils = method != "lns" and applicable(pf.problem)
        t0 = time.perf_counter()
        if use_ils:
            tour, _, _ = ils(pf.problem, time_limit=tl, seed=0, target=best[name])
        else:
            tour, _, _ = lns(pf.problem, time_limit=tl, seed=0, max_stall=0, target=best[name])
        sec = time.perf_counter() - t0
        obj = verified(pf, tour)
        ok = obj <= best[name]
        reached += ok
        tot += 1
        lines.append(f"| {name} | {pf.problem.num_nodes} | {best[name]:.0f} | "
                     f"{'ils' if use_ils else 'lns'} | {obj:.0f} | "
                     f"{'yes' if ok else 'no'} | {sec:.2f} |")
        print(lines[-1], flush=True)
    lines += ["", f"**Summary:** optimal value reached on {reached}/{tot} (target: all within "
              f"10 s).", ""]


def bench_sop(data, tl, lines, method="sop"):
    from robocell.sequencing.sop import sop_ils
    rows = list(csv.DictReader(open(data / "soplib/best_known.csv")))
    lines += ["## SOP (TSPLIB SOP and SOPLIB2006 R.200/300/400 present in the data)", "",
              f"{method}, seed 0, time limit {tl} s (stops at the best-known value).", "",
              f"| instance | n | best-known | {method} | gap % | s |", "|---|---|---|---|---|---|"]
    small, allg = [], []
    warm = GTSPProblem(np.arange(36.0).reshape(6, 6) % 7, [[v] for v in range(6)], [(1, 2)], 0,
                       False)
    sop_ils(warm, time_limit=1.0, seed=0, max_iterations=20)      # numba compilation
    for r in sorted(rows, key=lambda r: r["file"]):
        f = data / "soplib" / r["file"]
        if not r["file"] or not f.is_file():
            continue
        pf = read_problem(f)
        bk = float(r["best_known"])
        t0 = time.perf_counter()
        if method == "sop":
            tour, _, _ = sop_ils(pf.problem, time_limit=tl, seed=0, target=bk)
        else:
            tour, _, _ = lns(pf.problem, time_limit=tl, seed=0, max_stall=0, target=bk)
        sec = time.perf_counter() - t0
        obj = verified(pf, tour)
        gap = 100 * (obj - bk) / bk if bk else 0.0
        allg.append(gap)
        if pf.problem.num_nodes <= 100:
            small.append(gap)
        lines.append(f"| {r['instance']} | {pf.problem.num_nodes} | {bk:.0f} | {obj:.0f} | "
                     f"{gap:.2f} | {sec:.1f} |")
        print(lines[-1], flush=True)
    lines += ["", f"**Summary:** mean gap {np.mean(small):.2f} % on the {len(small)} instances "
              f"with <= 100 nodes (target <= 1 %); {np.mean(allg):.2f} % over all {len(allg)}.", ""]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data-dir", default=os.environ.get("ROBOCELL_DATA",
                                                         str(REPO / "../shared/data")))
    ap.add_argument("--sets", default="gtsp,exact,tsp,sop")
    ap.add_argument("--time-limit", type=float, default=5.0)
    ap.add_argument("--tsp-time-limit", type=float, default=10.0)
    ap.add_argument("--exact-time-limit", type=float, default=20.0)
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--ortools-time-limit", type=float, default=None,
                    help="OR-Tools time limit per GTSP instance (default: --time-limit; 0 = skip)")
    ap.add_argument("--sop-method", default="sop", choices=["sop", "lns"],
                    help="SOP heuristic: sop (iterated SOP-3-exchange, the default of auto) or lns")
    ap.add_argument("--tsp-method", default="auto", choices=["auto", "lns"],
                    help="TSPLIB heuristic: auto (ils on symmetric, lns on asymmetric, the "
                         "choice of auto above the Held-Karp size) or lns for comparison")
    ap.add_argument("--out", default=str(REPO / "benchmarks/results/sequencing.md"))
    args = ap.parse_args(argv)
    data = Path(args.data_dir)
    if not (data / "gtsplib").is_dir():
        sys.exit(f"data directory {data} has no gtsplib/; pass --data-dir")
    seeds = [int(s) for s in args.seeds.split(",")]
    sets = args.sets.split(",")
    warm_up()
    lines = ["# Sequencing benchmark", "",
             f"Date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC. Machine: "
             f"{platform.machine()}, {os.cpu_count()} cores, shared with other engineers "
             f"running jobs at the same time (timings are noisy and pessimistic). Python "
             f"{platform.python_version()}. Command: `benchmarks/sequencing/run.py "
             f"{' '.join(argv if argv is not None else sys.argv[1:])}`.", ""]
    t0 = time.perf_counter()
    if "gtsp" in sets:
        bench_gtsp(data, args.time_limit, seeds, lines, args.ortools_time_limit)
    if "tsp" in sets:
        bench_tsp(data, args.tsp_time_limit, lines, args.tsp_method)
    if "sop" in sets:
        bench_sop(data, args.time_limit, lines, args.sop_method)
    if "exact" in sets:
        bench_exact(data, args.exact_time_limit, lines)
    lines.append(f"Total benchmark time {time.perf_counter() - t0:.0f} s.")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
