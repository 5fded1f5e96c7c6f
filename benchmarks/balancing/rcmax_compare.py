"""Before/after table of the dedicated R||Cmax method from two rcmax_bench.py outputs in out/
(the 'before' run also holds HiGHS and CP-SAT): python rcmax_compare.py BEFORE AFTER [TITLE]."""
import csv
import statistics
import sys

from common import OUT, REPO, read_table
from common import parse_cell as parse


def table(name):
    rows, cols, _ = read_table(name)
    return rows, cols


def main():
    before, after = sys.argv[1], sys.argv[2]
    title = sys.argv[3] if len(sys.argv) > 3 else "R||Cmax — dedicated method before/after"
    b, bcols = table(before)
    a, acols = table(after)
    d = REPO.parent / "shared" / "data" / "rcmax_fanjul_ruiz"
    bk = {r["file"]: r for r in csv.DictReader(open(d / "best_known.csv"))}
    others = [c for c in bcols[4::2] if c != "lagrangian"]
    out = [f"## {title}\n",
           f"Same instances and limit; `before` = lagrangian column of out/{before}.md, `after` = "
           f"out/{after}.md; {', '.join(others)} from out/{before}.md (code unchanged). `P` = proven "
           "optimal, s = seconds.\n",
           "| instance | bk | before | s | after | s | " + " | ".join(f"{o} | s" for o in others) + " |",
           "|---|---|---|---|---|---|" + "---|---|" * len(others)]
    stat = {k: {"reached": 0, "proven": 0, "secs": []} for k in ["before", "after"] + others}
    for f in b:
        if f not in a:
            continue
        ref = float(bk[f]["best_known"])
        def cell(row, cols, key):
            i = cols.index(key)
            return row[i], float(row[i + 1])
        bl, bs = cell(b[f], bcols, "lagrangian")
        al, as_ = cell(a[f], acols, "lagrangian")
        line = [f, b[f][3], bl, f"{bs:.1f}", al, f"{as_:.1f}"]
        for key, (v, s) in [("before", (bl, bs)), ("after", (al, as_))] + [(o, cell(b[f], bcols, o)) for o in others]:
            val, proven = parse(v)
            st = stat[key]
            st["reached"] += val is not None and val <= ref + 1e-9
            st["proven"] += proven
            st["secs"].append(s)
            if key in others:
                line += [v, f"{s:.1f}"]
        out.append("| " + " | ".join(line) + " |")
    n = len(stat["after"]["secs"])
    out += ["", "| run | reached best known | proven optimal | median s (unproven at the limit) |",
            "|---|---|---|---|"]
    for k, st in stat.items():
        out.append(f"| {k} | {st['reached']}/{n} | {st['proven']}/{n} | {statistics.median(st['secs']):.2f} |")
    text = "\n".join(out) + "\n"
    (OUT / f"{after}_compare.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
