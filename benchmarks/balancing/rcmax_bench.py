"""R||Cmax on a sample of the Fanjul-Peyro & Ruiz instances: dedicated Lagrangian method vs HiGHS vs
CP-SAT in the same run. Sample: replicate --rep (default 1) of every family x n x m (70 instances)."""
import csv
import statistics
import sys
from pathlib import Path

from common import header, parser, write

from robocell.balancing.rcmax import check_rcmax, rcmax_makespan, read_fanjul_ruiz, solve_rcmax

METHODS = ["lagrangian", "milp", "cpsat"]
NAMES = {"lagrangian": "lagrangian", "milp": "HiGHS", "cpsat": "CP-SAT"}


def main():
    ap = parser(__doc__, 5.0)
    ap.add_argument("--reps", default="1", help="replicates, e.g. 1 or 1,2")
    ap.add_argument("--methods", default=",".join(METHODS), help="comma list of methods")
    ap.add_argument("--size", default=None, help="only this n:m, e.g. 200:20")
    ap.add_argument("--files", default=None,
                    help="only these instances (comma list of family/NNN.txt, or @FILE with one per line)")
    ap.add_argument("--out", default="rcmax", help="name of the section file in out/")
    ap.add_argument("--save-solutions", action="store_true",
                    help="also write out/<out>_solutions.json (machine per job, per method) for re-checking")
    args = ap.parse_args()
    methods = args.methods.split(",")
    d = Path(args.data_dir) / "rcmax_fanjul_ruiz"
    if not d.exists():
        sys.exit(f"no data at {d}; use --data-dir")
    bk = {r["file"]: r for r in csv.DictReader(open(d / "best_known.csv"))}
    reps = [int(x) for x in args.reps.split(",")]
    files = []
    for f, r in bk.items():
        rep = int(Path(f).stem) % 10 or 10
        if rep in reps and (args.size is None or args.size == f"{r['n_jobs']}:{r['m_machines']}"):
            files.append(f)
    if args.files:
        want = (Path(args.files[1:]).read_text().split() if args.files.startswith("@")
                else args.files.split(","))
        files = [f for f in want if f in bk]
    files.sort(key=lambda f: (bk[f]["type"], int(bk[f]["n_jobs"]), int(bk[f]["m_machines"])))
    if files and "lagrangian" in methods:
        # Compile the numba kernels outside the timed runs (a fresh install compiles them on first use).
        print("warm-up (compiling kernels, not timed) ...", flush=True)
        for f in ("JobsCorre/131.txt", files[0]):
            if (d / f).exists():
                solve_rcmax(read_fanjul_ruiz(d / f), method="lagrangian", time_limit=10.0, seed=args.seed)
    rows = []
    for f in files:
        p = read_fanjul_ruiz(d / f)
        row = {"file": f, "bk": float(bk[f]["best_known"]), "bk_opt": bk[f]["proven_optimal"] == "1",
               "lr_opt": bk[f]["LR_opt"] == "1"}
        for m in methods:
            r = solve_rcmax(p, method=m, time_limit=args.time_limit, seed=args.seed)
            if r.objective is not None:
                assert not check_rcmax(p, r.solution), (f, m)
                assert abs(rcmax_makespan(p, r.solution["machines"], r.solution["alternatives"]) - r.objective) < 1e-6
            row[m] = r
            print(f, m, r.status.value, r.objective, r.bound, round(r.seconds, 2), flush=True)
        rows.append(row)
    if args.save_solutions:
        import json
        from common import OUT
        OUT.mkdir(exist_ok=True)
        sols = {row["file"]: {m: {"objective": row[m].objective, "status": row[m].status.value,
                                  "machines": row[m].solution.get("machines")} for m in methods}
                for row in rows}
        (OUT / f"{args.out}_solutions.json").write_text(json.dumps(sols))
    lines = [header("R||Cmax — Fanjul-Peyro & Ruiz sample" + ("" if args.out == "rcmax" else f" ({args.out})"), args),
             f"Sample: replicate(s) {args.reps} of each of the 7 families x n in {{100, 200}} x m in "
             f"{{10..50}}{'' if args.size is None else f' restricted to n:m = {args.size}'} = {len(rows)} instances. `bk` = best known (min of LR 300 s, Gurobi 300 s, "
             "CPLEX 2 h; `*` = proven optimal by one of them). Per method: makespan, `P` = proven "
             "optimal in the limit, seconds.\n",
             "| instance | n | m | bk | " + " | ".join(f"{NAMES[m]} | s" for m in methods) + " |",
             "|---|---|---|---|" + "---|---|" * len(methods)]
    for row in rows:
        cells = []
        for m in methods:
            r = row[m]
            v = "-" if r.objective is None else f"{r.objective:g}{' P' if r.status.value == 'optimal' else ''}"
            cells += [v, f"{r.seconds:.1f}"]
        b = bk[row["file"]]
        lines.append(f"| {row['file']} | {b['n_jobs']} | {b['m_machines']} | {row['bk']:g}{'*' if row['bk_opt'] else ''} | "
                     + " | ".join(cells) + " |")
    lines.append("\n**Summary**\n")
    lines.append("| method | reached best known | proven optimal | median s (all) | median s to proof (proven by all three) |")
    lines.append("|---|---|---|---|---|")
    allp = [row for row in rows if all(row[m].status.value == "optimal" for m in methods)]
    for m in methods:
        reached = sum(1 for row in rows if row[m].objective is not None and row[m].objective <= row["bk"] + 1e-9)
        proven = sum(1 for row in rows if row[m].status.value == "optimal")
        med = statistics.median(row[m].seconds for row in rows)
        medp = statistics.median(row[m].seconds for row in allp) if allp else float("nan")
        lines.append(f"| {m} | {reached}/{len(rows)} | {proven}/{len(rows)} | {med:.2f} | {medp:.2f} ({len(allp)} inst.) |")
    lr300 = sum(1 for row in rows if row["lr_opt"])
    better = sum(1 for row in rows if "lagrangian" in row and row["lagrangian"].objective is not None and row["lagrangian"].objective < row["bk"] - 1e-9)
    lines.append(f"\nÅblad et al.'s LR method (300 s, Ryzen 3900X) proved optimality on {lr300}/{len(rows)} of these "
                 f"instances. Instances where our dedicated method beat the best known value: {better}.\n")
    write(args.out, "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
