"""CLI sweep: `robocell solve KIND FILE --time-limit S --json` on every instance file of gtsplib/,
tsplib/tsp, tsplib/atsp and soplib/*/, in one process (numba compiled once), each answer checked.

    .venv/bin/python benchmarks/sequencing/cli_sweep.py [--data-dir ../shared/data] [--time-limit 1]
        [--out benchmarks/results/sequencing_cli_sweep.md] [--fresh-large]

Check per file: exit code 0, JSON with status feasible/optimal, a tour that check_tour accepts (one
node per cluster, precedences), and its objective recomputed from the file: from the reader's
matrix, or for files above the dense-matrix limit from the coordinates with numpy (EUC_2D,
CEIL_2D), independently of the solver's on-the-fly distances. ``--fresh-large`` also runs each
file above the limit in a fresh process and records its wall time (reading, numba cache loading
and the solve) against the time limit. The large method's kernels are compiled into numba's cache
first (`large.compile_kernels`), so no timing includes a first compilation (10-20 s after an edit
or a fresh install).
"""
from __future__ import annotations

import argparse
import contextlib
import datetime
import io
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from robocell.cli import main as cli_main
from robocell.sequencing.formats import MAX_NODES, read_problem
from robocell.sequencing.problem import check_tour

REPO = Path(__file__).resolve().parents[2]


def files(data: Path):
    out = [("gtsp", f) for f in sorted((data / "gtsplib").glob("*.gtsp"))]
    out += [("tsp", f) for f in sorted((data / "tsplib/tsp").glob("*.tsp"))]
    out += [("atsp", f) for f in sorted((data / "tsplib/atsp").glob("*.atsp"))]
    out += [("sop", f) for f in sorted((data / "soplib").glob("*/*.sop"))]
    return out


def coord_objective(pf, tour):
    """Objective from the coordinates with numpy (TSPLIB nint / ceil), closed tour."""
    etype = pf.problem.edge_weight_type
    P = np.asarray(pf.problem.xy)[tour]
    d = np.sqrt(((P - np.roll(P, -1, axis=0)) ** 2).sum(axis=1))
    if etype == "EUC_2D":
        return float(np.floor(d + 0.5).sum())
    if etype == "CEIL_2D":
        return float(np.ceil(d).sum())
    return None


def run_one(kind, f, tl):
    buf = io.StringIO()
    err = io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(err):
        try:
            rc = cli_main(["solve", kind, str(f), "--time-limit", str(tl), "--json"])
        except Exception as exc:                  # a crash is recorded, not hidden
            rc = f"crash: {type(exc).__name__}: {exc}"
    wall = time.perf_counter() - t0
    row = {"kind": kind, "file": f.name, "rc": rc, "wall": wall, "stderr": err.getvalue().strip()}
    if rc != 0:
        row["ok"] = False
        return row
    res = json.loads(buf.getvalue())
    row.update(status=res["status"], objective=res["objective"], bound=res["bound"],
               seconds=res["seconds"], method=res["method"])
    pf = read_problem(f, kind="gtsp" if kind == "gtsp" else None, allow_large=True)
    idx = {int(lab): k for k, lab in enumerate(pf.labels)}
    tour = [idx[v] for v in res["solution"]["tour"]]
    errs = check_tour(pf.problem, tour)
    if hasattr(pf.problem, "cost"):
        obj = pf.problem.tour_cost(tour)
    else:
        obj = coord_objective(pf, tour)
        obj = pf.problem.tour_cost(tour) if obj is None else obj
    row["nodes"] = pf.problem.num_nodes
    row["clusters"] = pf.problem.num_clusters
    row["errors"] = errs[:2]
    row["ok"] = (not errs and res["status"] in ("feasible", "optimal")
                 and abs(obj - res["objective"]) <= 1e-6 * max(1.0, abs(obj)))
    return row


def fresh(kind, f, tl):
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "robocell.cli", "solve", kind, str(f),
                          "--time-limit", str(tl), "--json"], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    sec = json.loads(out.stdout)["seconds"] if out.returncode == 0 else None
    return out.returncode, wall, sec


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data-dir", default=os.environ.get("ROBOCELL_DATA",
                                                         str(REPO / "../shared/data")))
    ap.add_argument("--time-limit", type=float, default=1.0)
    ap.add_argument("--only-large", action="store_true", help="files above the node limit only")
    ap.add_argument("--fresh-large", action="store_true")
    ap.add_argument("--out", default=str(REPO / "benchmarks/results/sequencing_cli_sweep.md"))
    args = ap.parse_args(argv)
    data = Path(args.data_dir)
    from robocell.sequencing.large import compile_kernels
    compile_kernels()            # numba's on-disk cache filled before anything is timed
    start = datetime.datetime.now(datetime.timezone.utc)
    rows = []
    todo = files(data)
    if args.only_large:
        todo = [(k, f) for k, f in todo if _dimension(f) > MAX_NODES]
    for kind, f in todo:
        r = run_one(kind, f, args.time_limit)
        r["large"] = _dimension(f) > MAX_NODES
        rows.append(r)
        print(json.dumps({k: v for k, v in r.items() if k != "stderr"}), flush=True)
    lines = [f"# CLI sweep, `robocell solve KIND FILE --time-limit {args.time_limit} --json`", "",
             f"Run {start:%Y-%m-%d %H:%M}-{datetime.datetime.now(datetime.timezone.utc):%H:%M} "
             f"UTC, one process, {os.cpu_count()} cores shared with other engineers' jobs.", ""]
    ok = [r for r in rows if r["ok"]]
    bad = [r for r in rows if not r["ok"]]
    lines.append(f"**{len(ok)}/{len(rows)} files answered with exit 0 and a valid tour whose "
                 f"objective was recomputed from the file.**")
    for r in bad:
        lines.append(f"* FAILED {r['kind']} {r['file']}: rc={r['rc']} {r.get('errors', '')} "
                     f"{r['stderr'][:200]}")
    over = sorted((r for r in ok), key=lambda r: -(r["seconds"] - args.time_limit))[:10]
    lines += ["", "Largest overruns of the time limit (solve seconds as reported in the JSON):", "",
              "| file | nodes | clusters | method | seconds | wall in sweep |", "|---|---|---|---|---|---|"]
    for r in over:
        lines.append(f"| {r['file']} | {r['nodes']} | {r['clusters']} | {r['method']} | "
                     f"{r['seconds']:.2f} | {r['wall']:.2f} |")
    big = [r for r in rows if r["large"]]
    if big:
        lines += ["", f"Files above {MAX_NODES} nodes (no dense matrix, method large):", "",
                  "| file | nodes | clusters | objective | bound | seconds (JSON) | wall in sweep |"
                  + (" fresh-process wall |" if args.fresh_large else ""),
                  "|---|---|---|---|---|---|---|" + ("---|" if args.fresh_large else "")]
        for r in big:
            extra = ""
            if args.fresh_large:
                rc, wall, sec = fresh(r["kind"], data / "gtsplib" / r["file"], args.time_limit)
                extra = f" {wall:.1f} (rc {rc}) |"
            lines.append(f"| {r['file']} | {r.get('nodes', '-')} | {r.get('clusters', '-')} | "
                         f"{r.get('objective', '-')} | {r.get('bound', '-')} | "
                         f"{r.get('seconds', float('nan')):.2f} | {r['wall']:.2f} |" + extra)
    methods = {}
    for r in ok:
        methods[r["method"]] = methods.get(r["method"], 0) + 1
    lines += ["", "Methods chosen by auto: " + ", ".join(f"{k} {v}" for k, v in
                                                       sorted(methods.items())), ""]
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def _dimension(f: Path) -> int:
    with open(f, errors="replace") as fh:
        for line in fh:
            if line.upper().startswith("DIMENSION"):
                return int(line.replace(":", " ").split()[1])
            if "SECTION" in line:
                break
    return 0


if __name__ == "__main__":
    main()
