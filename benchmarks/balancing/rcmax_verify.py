"""Re-check saved R||Cmax solutions (rcmax_bench.py --save-solutions) without robocell code: parse
the Fanjul-Peyro & Ruiz file directly, check one allowed machine per job, recompute the makespan
and compare with the reported objective and with best_known.csv."""
import csv
import json
import sys
from pathlib import Path

from common import OUT, parser


def read(path):
    tok = Path(path).read_text().split()
    n, m = int(tok[0]), int(tok[1])
    pos = 3 + 1  # "n m 1" then "m"
    p = [dict() for _ in range(n)]
    for j in range(n):
        for _ in range(m):
            p[j][int(tok[pos])] = int(tok[pos + 1])
            pos += 2
    return n, m, p


def main():
    ap = parser(__doc__, 0)
    ap.add_argument("--name", default="rcmax", help="the --out name of the benchmark run")
    args = ap.parse_args()
    d = Path(args.data_dir) / "rcmax_fanjul_ruiz"
    bk = {r["file"]: float(r["best_known"]) for r in csv.DictReader(open(d / "best_known.csv"))}
    sols = json.loads((OUT / f"{args.name}_solutions.json").read_text())
    bad = 0
    for f, per in sols.items():
        n, m, p = read(d / f)
        for meth, s in per.items():
            if s["machines"] is None:
                continue
            loads = [0] * m
            for j, r in enumerate(s["machines"]):
                if r not in p[j]:
                    print(f, meth, "job", j, "on a machine it may not use"); bad += 1
                    break
                loads[r] += p[j][r]
            cmax = max(loads)
            if cmax != s["objective"]:
                print(f, meth, "reported", s["objective"], "recomputed", cmax); bad += 1
            if cmax < bk[f]:
                print(f"{f} {meth}: {cmax} below best known {bk[f]:g} (re-checked)")
    print("violations:", bad, "of", sum(len(v) for v in sols.values()), "solutions")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
