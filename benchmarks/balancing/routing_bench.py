"""Routing (min-max heterogeneous GVRP) on generated station-like instances
(robocell.balancing.random_station_routing): Paper E B&B proofs on small ones; heuristic vs
OR-Tools routing at equal time on larger ones."""
import statistics

from common import header, parser, write

from robocell.balancing import check_routing, random_station_routing, routing_makespan, solve_routing

SMALL = [(2, 8), (3, 10), (4, 12), (5, 14), (4, 16), (4, 20), (6, 16)]
LARGE = [(4, 20), (6, 40), (8, 60)]


def run(p, m, t, seed):
    r = solve_routing(p, method=m, time_limit=t, seed=seed)
    assert not check_routing(p, r.solution), (p.name, m)
    assert abs(routing_makespan(p, r.solution) - r.objective) < 1e-6
    return r


def main():
    ap = parser(__doc__, 5.0)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--bnb-limit", type=float, default=20.0)
    args = ap.parse_args()
    lines = [header("Routing — generated station-like instances", args),
             f"Instances: `random_station_routing(R, n, seed)` seeds 0..{args.seeds - 1}: robots around a car body, "
             "~70 % of tasks reachable per robot with 1-2 configurations each, motion time = distance/speed + "
             "configuration change, process 0.5-1.5 s, closed routes.\n",
             f"### Paper E branch and bound (limit {args.bnb_limit:g} s) vs heuristic and OR-Tools ({args.time_limit:g} s each)\n",
             "| R x n | seed | B&B | status | s | nodes | heuristic | OR-Tools |", "|---|---|---|---|---|---|---|---|"]
    hgap = []
    proven = total = 0
    for R, n in SMALL:
        for s in range(args.seeds):
            p = random_station_routing(R, n, seed=s)
            b = run(p, "bnb", args.bnb_limit, args.seed)
            o = run(p, "ortools", args.time_limit, args.seed)
            h = run(p, "heuristic", args.time_limit, args.seed)
            total += 1
            proven += b.status.value == "optimal"
            if b.status.value == "optimal":
                hgap.append(100 * (h.objective - b.objective) / b.objective)
            lines.append(f"| {R}x{n} | {s} | {b.objective:.3f} | {b.status.value} | {b.seconds:.2f} | "
                         f"{b.stats.get('nodes')} | {h.objective:.3f} | {o.objective:.3f} |")
            print(lines[-1], flush=True)
    lines.append(f"\nB&B proved optimality on {proven}/{total}. Heuristic gap to the proven optimum: mean "
                 f"{statistics.mean(hgap):.2f} %, max {max(hgap):.2f} %, optimal on "
                 f"{sum(g < 1e-6 for g in hgap)}/{len(hgap)}.\n")
    lines += [f"### Heuristic vs OR-Tools routing, both {args.time_limit:g} s\n",
              "| R x n | seed | heuristic | OR-Tools | heuristic better | lower bound |", "|---|---|---|---|---|---|"]
    wins = ties = cnt = 0
    ratios = []
    for R, n in LARGE:
        for s in range(args.seeds):
            p = random_station_routing(R, n, seed=s)
            h = run(p, "heuristic", args.time_limit, args.seed)
            o = run(p, "ortools", args.time_limit, args.seed)
            cnt += 1
            win = h.objective < o.objective - 1e-6
            tie = abs(h.objective - o.objective) <= 1e-6
            wins += win
            ties += tie
            ratios.append(h.objective / o.objective)
            lines.append(f"| {R}x{n} | {s} | {h.objective:.3f} | {o.objective:.3f} | {'yes' if win else ('tie' if tie else 'no')} | {h.bound:.3f} |")
            print(lines[-1], flush=True)
    lines.append(f"\nHeuristic strictly better on {wins}/{cnt}, ties {ties}; mean ratio heuristic/OR-Tools "
                 f"{statistics.mean(ratios):.3f} (target: better on >= 80 %).\n")
    write("routing", "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
