"""Min-max mTSP (depot = node 1) against the LKH-3 values (lkh3_runall_targets.csv, sets
MTSP_MINMAX_3/5/10 = TSPLIB instances with integer TSPLIB distances)."""
import csv
import statistics
import sys
from pathlib import Path

from common import header, parser, write

from robocell.balancing.mtsp import check_mtsp, solve_mtsp
from robocell.errors import StationError
from robocell.sequencing.formats import read_problem

MAX_N = 200


def main():
    ap = parser(__doc__, 5.0)
    args = ap.parse_args()
    d = Path(args.data_dir) / "mtsp_lkh3"
    if not d.exists():
        sys.exit(f"no data at {d}; use --data-dir")
    tgt = {}
    for r in csv.DictReader(open(d / "lkh3_runall_targets.csv")):
        if r["lkh3_set"] in ("MTSP_MINMAX_3", "MTSP_MINMAX_5", "MTSP_MINMAX_10"):
            tgt[(r["instance"], int(r["salesmen"]))] = float(r["best_known"])
    lines = [header("Min-max mTSP vs LKH-3", args),
             "Instances: every TSPLIB instance with n <= 200 of the LKH-3 MINMAX_3/5/10 sets (`lkh3_runall_targets.csv`, "
             "value = LKH-3 target there, which agrees with the PDF tables). Ours = ruin-and-recreate (remove a "
             "city and its neighbours, reinsert where the longest tour grows least, 2-opt/or-opt, annealing); "
             "LB = max(farthest round trip, Held-Karp 1-tree bound / m).\n",
             "| instance | m | LKH-3 | ours | gap % | LB | s |", "|---|---|---|---|---|---|---|"]
    gaps = []
    skipped = []
    insts = sorted({i for i, _ in tgt})
    for inst in insts:
        f = d / "INSTANCES" / "TSP" / f"{inst}.tsp"
        if not f.exists():
            continue
        dim = next((int(ln.split(":")[1]) for ln in f.read_text(errors="replace").splitlines()[:12]
                    if ln.strip().upper().startswith("DIMENSION")), 10 ** 9)
        if dim > MAX_N:
            continue
        try:
            pf = read_problem(f)
        except StationError as exc:
            skipped.append(f"{inst} ({exc})")
            continue
        for m in (3, 5, 10):
            if (inst, m) not in tgt:
                continue
            r = solve_mtsp(pf.problem.cost, m, time_limit=args.time_limit, seed=args.seed)
            errs, mk = check_mtsp(pf.problem.cost, m, r.solution)
            assert not errs and abs(mk - r.objective) < 1e-6
            bk = tgt[(inst, m)]
            gap = 100 * (r.objective - bk) / bk
            gaps.append((m, gap))
            lines.append(f"| {inst} | {m} | {bk:g} | {r.objective:g} | {gap:.2f} | {r.bound:g} | {r.seconds:.1f} |")
            print(lines[-1], flush=True)
    for m in (3, 5, 10):
        g = [x for mm, x in gaps if mm == m]
        if g:
            lines.append(f"\nm = {m}: mean gap {statistics.mean(g):.2f} %, max {max(g):.2f} %")
    lines.append(f"\nAll: mean gap {statistics.mean(x for _, x in gaps):.2f} % over {len(gaps)} runs "
                 "(target of the issue: <= 2 %).\n")
    if skipped:
        lines.append("Skipped (reader): " + "; ".join(skipped) + "\n")
    write("mtsp", "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
