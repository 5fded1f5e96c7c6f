"""Merge a 70-instance run of the dedicated method with runs of HiGHS / CP-SAT on a subset (all
written by rcmax_bench.py in out/): python rcmax_merge.py DEDICATED SOLVERS[+SOLVERS2...] OUT [TITLE].
Writes out/OUT.md: per-instance table (HiGHS/CP-SAT '' where not run), summary over all instances
and over the subset, per-family counts with the LR (300 s) proofs of best_known.csv."""
import csv
import statistics
import sys

from common import OUT, REPO, read_table
from common import parse_cell as parse

FAM = {"JobsCorre": "JobsCorre", "MaqCorre": "MaqCorre", "Instanciasde1000a1100": "U(1000,1100)",
       "instancias100a120": "U(100,120)", "instancias100a200": "U(100,200)",
       "instanciasde10a100": "U(10,100)", "instancias1a100": "U(1,100)"}


def table(name):
    rows, cols, head = read_table(name)
    return {f: {cols[i]: (cells[i], float(cells[i + 1])) for i in range(4, len(cols), 2)}
            for f, cells in rows.items()}, head


def main():
    ded, sol, out_name = sys.argv[1], sys.argv[2], sys.argv[3]
    title = sys.argv[4] if len(sys.argv) > 4 else "R||Cmax — 60 s per instance"
    a, ahead = table(ded)
    b, bhead = {}, []
    for name in sol.split("+"):      # several solver runs: NAME1+NAME2+...
        rows, head = table(name)
        bhead += [f"({name})"] + head
        for f, cells in rows.items():
            b.setdefault(f, {}).update(cells)
    d = REPO.parent / "shared" / "data" / "rcmax_fanjul_ruiz"
    bk = {r["file"]: r for r in csv.DictReader(open(d / "best_known.csv"))}
    methods = [("lagrangian", a), ("HiGHS", b), ("CP-SAT", b)]
    out = [f"## {title}\n", f"Dedicated method (all instances): {' '.join(ahead)}\n",
           f"HiGHS and CP-SAT (subset, same code and settings): {' '.join(bhead)}\n",
           "(The 'Run' lines are the benchmark scripts' headers; see the summary for who shared the "
           "machine.)\n",
           "`bk` = best known (`*` = proven optimal by LR 300 s, Gurobi 300 s or CPLEX 2 h); `P` = "
           "proven optimal in the limit; s = seconds; empty = not run on this instance.\n",
           "| instance | n | m | bk | LR 300 s proved | dedicated | s | HiGHS | s | CP-SAT | s |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    fam = {}
    sub = [f for f in a if f in b and "HiGHS" in b[f] and "CP-SAT" in b[f]]
    for f in a:
        r = bk[f]
        cells = []
        for key, src in methods:
            v, s = src.get(f, {}).get(key, ("", None))
            cells += [v, "" if s is None else f"{s:.1f}"]
        out.append(f"| {f} | {r['n_jobs']} | {r['m_machines']} | {float(r['best_known']):g}"
                   f"{'*' if r['proven_optimal'] == '1' else ''} | {'yes' if r['LR_opt'] == '1' else 'no'} | "
                   + " | ".join(cells) + " |")
        fk = FAM[f.split("/")[0]]
        st = fam.setdefault(fk, {"n": 0, "lr": 0, "reached": 0, "proven": 0})
        val, prov = parse(a[f]["lagrangian"][0])
        st["n"] += 1
        st["lr"] += r["LR_opt"] == "1"
        st["reached"] += val is not None and val <= float(r["best_known"]) + 1e-9
        st["proven"] += prov

    def summary(files, keys):
        lines = ["| method | instances | reached best known | proven optimal | median s (unproven = limit) |"
                 " median s to proof (proven by all three) |", "|---|---|---|---|---|---|"]
        allp = [f for f in files if all(parse(src[f][key][0])[1] for key, src in keys)]
        for key, src in keys:
            reached = sum(1 for f in files if (parse(src[f][key][0])[0] or 1e99) <= float(bk[f]["best_known"]) + 1e-9)
            proven = sum(1 for f in files if parse(src[f][key][0])[1])
            med = statistics.median(src[f][key][1] for f in files)
            medp = statistics.median(src[f][key][1] for f in allp) if allp else float("nan")
            lines.append(f"| {key} | {len(files)} | {reached}/{len(files)} | {proven}/{len(files)} | {med:.2f} | "
                         f"{medp:.2f} ({len(allp)} inst.) |")
        return lines

    out += ["", "**All instances, dedicated method**", ""] + summary(list(a), methods[:1])
    if sub:
        out += ["", f"**Subset run by all three ({len(sub)} instances)**", ""] + summary(sub, methods)
        for key, src in methods[1:]:
            both = [f for f in sub if parse(a[f]["lagrangian"][0])[1] and parse(src[f][key][0])[1]]
            if both:
                out.append(f"\nProven by both the dedicated method and {key}: {len(both)}; median s to proof "
                           f"{statistics.median(a[f]['lagrangian'][1] for f in both):.2f} (dedicated) vs "
                           f"{statistics.median(src[f][key][1] for f in both):.2f} ({key}); dedicated faster on "
                           f"{sum(a[f]['lagrangian'][1] < src[f][key][1] for f in both)}/{len(both)}.")
    out += ["", "**Per family (dedicated method, of 10)**", "",
            "| family | LR 300 s proved | reached best known | proven optimal |", "|---|---|---|---|"]
    for k, st in fam.items():
        out.append(f"| {k} | {st['lr']} | {st['reached']} | {st['proven']} |")
    better = [f for f in a if (parse(a[f]["lagrangian"][0])[0] or 1e99) < float(bk[f]["best_known"]) - 1e-9]
    out.append(f"\nLR (300 s) proved {sum(st['lr'] for st in fam.values())}/{len(a)}. Dedicated method "
               f"below the best known value on: {', '.join(better) or 'none'}.\n")
    text = "\n".join(out) + "\n"
    (OUT / f"{out_name}.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
