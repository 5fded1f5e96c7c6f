"""Benchmark: `robocell optimize` on every built-in station, then `robocell verify` on its plan.

Records per station: cycle time, proven lower bound and gap, baseline and improvement, zones,
synchronization points (greedy and exact MILP), the robustness study (fixed order vs FIFO over
perturbed runs), the share of segment pairs whose collision status was computed (lazy loop alone
and with the robustness completion), runtime per stage, and whether verify passed.

    python benchmarks/pipeline/run_stations.py [--stations a,b] [--time-limit 120] [--seed 0]
        [--out benchmarks/results/pipeline.md]
"""
from __future__ import annotations

import argparse
import datetime
import os
import platform
import time
from pathlib import Path

import numpy as np

from robocell.pipeline.run import run_optimize
from robocell.pipeline.verify import verify
from robocell.station import builtin_names, load_station


def dependency_versions() -> str:
    """Installed versions of the libraries whose results shape a plan."""
    from importlib import metadata
    out = []
    for pkg in ("numpy", "scipy", "numba", "pin", "coal", "ompl", "toppra", "py-opw-kinematics",
                "highspy", "ortools"):
        try:
            out.append(f"{pkg} {metadata.version(pkg)}")
        except metadata.PackageNotFoundError:
            out.append(f"{pkg} (not installed)")
    return ", ".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stations", default=",".join(builtin_names()))
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--work", default="/tmp/robocell-bench-pipeline")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "results" / "pipeline.md"))
    args = ap.parse_args(argv)
    rows = []
    stage_rows = []
    for name in args.stations.split(","):
        st = load_station(name)
        t0 = time.perf_counter()
        out = run_optimize(st, Path(args.work) / name, time_limit=args.time_limit, seed=args.seed,
                           runs=args.runs)
        wall = time.perf_counter() - t0
        plan = out.plan
        rep = verify(st, plan)
        ct, lb = plan["cycle_time"], plan["lower_bound"]
        base = plan["baseline"]["cycle_time"] if plan.get("baseline") else None
        pol = plan["robustness"]["policies"]
        co = plan["coordination"]
        rows.append({
            "station": name, "robots": len(st.robots), "tasks": len(st.tasks),
            "cycle": ct, "lb": lb, "gap": 100 * (ct - lb) / ct if lb else None,
            "coord_bound": plan["bounds"]["coordination"], "base": base,
            "impr": 100 * (base - ct) / base if base else None,
            "zones": plan["counts"]["zones"], "sync": plan["counts"]["sync_points"],
            "sync_exact": plan["sync"].get("exact_num_points"),
            "fixed_mean": pol["fixed_order"]["stats"].get("mean"),
            "fixed_p95": pol["fixed_order"]["stats"].get("p95"),
            "fixed_coll": pol["fixed_order"]["collisions"],
            "fifo_mean": pol["fifo"]["stats"].get("mean"), "fifo_p95": pol["fifo"]["stats"].get("p95"),
            "fifo_dead": pol["fifo"]["deadlocks"], "fifo_coll": pol["fifo"]["collisions"],
            "fb_mean": pol.get("fifo_blocks", {}).get("stats", {}).get("mean"),
            "fb_p95": pol.get("fifo_blocks", {}).get("stats", {}).get("p95"),
            "fb_dead": pol.get("fifo_blocks", {}).get("deadlocks"),
            "limits": plan.get("limits_hit", []),
            "pairs": co["num_segment_pairs"], "lazy": co["num_checked_lazy"], "checked": co["num_checked"],
            "wall": wall, "verified": rep.ok, "violations": len(rep.violations),
        })
        stage_rows.append((name, plan["stages"]))
        print(rows[-1], flush=True)
    f = lambda x, d=2: "-" if x is None else (f"{x:.{d}f}" if isinstance(x, float) else str(x))  # noqa: E731
    lines = [
        "# `robocell optimize` on the built-in stations",
        "",
        f"Date {datetime.date.today()}, machine: {platform.machine()}, {os.cpu_count()} cores "
        f"(shared with other work while it ran), Python {platform.python_version()}; seed "
        f"{args.seed}, `--time-limit {args.time_limit:g}`, robustness {args.runs} runs at ±10 % "
        "motion time. Produced by `benchmarks/pipeline/run_stations.py`.",
        "",
        "Dependency versions: " + dependency_versions() + " (plans can differ between versions, "
        "e.g. of OMPL's planners).",
        "",
        "| station | robots × tasks | cycle (s) | lower bound (s) | gap | coordination optimum of the chosen programs (s) | baseline (s) | improvement | zones | sync points (greedy / MILP) | fixed order mean / p95 (s), collisions | FIFO mean / p95 (s), deadlocks | FIFO on block zones mean / p95 (s), deadlocks | segment pairs: lazy / with completion / all | wall (s) | verify |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['station']} | {r['robots']} × {r['tasks']} | {f(r['cycle'])} | {f(r['lb'])} | {f(r['gap'], 1)} % | "
            f"{f(r['coord_bound'])} | {f(r['base'])} | {f(r['impr'], 1)} % | {r['zones']} | {r['sync']} / {f(r['sync_exact'])} | "
            f"{f(r['fixed_mean'])} / {f(r['fixed_p95'])}, {r['fixed_coll']} | {f(r['fifo_mean'])} / {f(r['fifo_p95'])}, {r['fifo_dead']} | "
            f"{f(r['fb_mean'])} / {f(r['fb_p95'])}, {r['fb_dead']} | "
            f"{r['lazy']} ({100 * r['lazy'] / r['pairs']:.0f} %) / {r['checked']} ({100 * r['checked'] / r['pairs']:.0f} %) / {r['pairs']} | "
            f"{r['wall']:.0f} | {'pass' if r['verified'] else 'FAIL (' + str(r['violations']) + ')'} |")
    lines += ["", "## Runtime per stage (s)", ""]
    for name, stages in stage_rows:
        lines.append(f"- {name}: " + ", ".join(f"{s['name']} {s['seconds']:.1f}" for s in stages))
    lines += ["", "Searches cut by a time cap (empty = the run is reproducible with its seed): " + "; ".join(
        f"{r['station']}: {', '.join(r['limits']) or 'none'}" for r in rows)]
    lines += ["", "The lower bound is the best routing bound (R‖Cmax on process time plus the cheapest arc "
              "into each configuration plus one return arc per robot, in integer ms; the LP over the "
              "robots' routes with subtour cuts; R‖Cmax on the LP's additive route bounds; the exact "
              "routing optimum on small stations); it "
              "ignores waiting between robots and the detours of planned motions, so the gap holds "
              "both and the relaxations' own slack. The coordination of the chosen programs "
              "is solved to proven optimality. FIFO runs on the optimizer's zones (maximal rectangles, "
              "which overlap) and on one zone per block of colliding cells, as a cell programmer would "
              "set interlocks.", ""]
    Path(args.out).write_text("\n".join(lines))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
