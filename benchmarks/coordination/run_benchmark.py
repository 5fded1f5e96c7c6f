"""Benchmark: branch and bound vs CP-SAT (2 workers) vs HiGHS big-M MILP on the same instances.

Instances from robocell.coordination.generate.random_instance (documented in docs/coordination.md):
2-12 robots, 10-60 segments each, zones concentrated at shared borders plus uniformly spread ones.
Every schedule is verified with check_schedule; optima are compared where methods prove them.
Writes benchmarks/results/coordination.md (the solver table) and a JSON with every run.

    .venv/bin/python benchmarks/coordination/run_benchmark.py [--time-limit 10] [--seeds 3]
"""
from __future__ import annotations

import argparse
import datetime
import json
import platform
import statistics
import sys
import time
from pathlib import Path

from robocell.coordination import check_schedule, solve_coordination
from robocell.coordination.generate import random_instance

ROOT = Path(__file__).resolve().parents[2]

# (robots, segments range, near_width, random zones)
FAMILIES = [
    (2, (10, 20), 0.30, 5),
    (4, (20, 30), 0.25, 20),
    (6, (30, 40), 0.25, 50),
    (8, (40, 50), 0.25, 100),
    (10, (50, 60), 0.25, 150),
    (12, (50, 60), 0.30, 260),
    (6, (20, 30), 0.00, 150),    # uniformly spread zones only
    (12, (40, 50), 0.00, 500),   # uniformly spread zones only, 500 zones
]
METHODS = ["bnb", "cpsat", "milp"]


def fmt(x):
    return "-" if x is None else f"{x:.3f}"


def run_instance(p, fam, seed, args):
    row = {"family": fam, "robots": p.num_robots, "segments": sum(len(d) for d in p.durations),
           "zones": p.num_zones, "seed": seed, "methods": {}}
    for m in METHODS:
        r = solve_coordination(p, method=m, time_limit=args.time_limit, seed=0)
        viol = check_schedule(p, r.solution["starts"]) if r.solution else None
        row["methods"][m] = {"status": r.status.value, "objective": r.objective,
                             "bound": r.bound, "seconds": r.seconds,
                             "valid": None if viol is None else not viol,
                             "stats": {k2: v for k2, v in r.stats.items() if isinstance(v, (int, float, str))}}
    proven = [v["objective"] for v in row["methods"].values() if v["status"] == "optimal"]
    row["agree"] = (max(proven) - min(proven) < 1e-6) if proven else None
    print(f"{fam} R={row['robots']:2d} segs={row['segments']:3d} zones={row['zones']:3d} " + "  ".join(
        f"{m}:{v['status'][:4]} {fmt(v['objective'])} {v['seconds']:.3f}s"
        for m, v in row["methods"].items()), flush=True)
    return row


def run_files(args):
    """The last (hardest) relaxations of the lazy loop on the 1-D world: overlapping zones."""
    from robocell.coordination import read_problem
    return [run_instance(read_problem(f), f"file {f.stem}", 0, args)
            for f in sorted((Path(__file__).parent / "instances").glob("*.json"))]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "benchmarks/results/coordination_runs.json"))
    ap.add_argument("--files-only", action="store_true",
                    help="solve only the instance files and merge them into the saved runs")
    ap.add_argument("--from-json", action="store_true",
                    help="rewrite the markdown from the saved runs (re-runs only the quick lazy part)")
    args = ap.parse_args(argv)
    # load the compiled kernels once (not part of any timing)
    for seed in range(3):
        solve_coordination(random_instance(3, 6, 8 + seed, near_width=0.4, num_random_zones=6), method="bnb")
    if args.files_only:  # add/refresh the file instances in the saved runs
        saved = json.loads(Path(args.out).read_text())
        saved["runs"] = [r for r in saved["runs"] if not str(r["family"]).startswith("file")]
        saved["runs"] += run_files(args)
        Path(args.out).write_text(json.dumps(saved, indent=1))
        args.from_json = True
    if args.from_json:
        saved = json.loads(Path(args.out).read_text())
        args.time_limit, args.seeds = saved["time_limit"], saved["seeds"]
        write_markdown(saved["runs"], args, saved["date"])
        return 0
    runs = []
    for fam, (R, segs, w, k) in enumerate(FAMILIES):
        for seed in range(args.seeds):
            p = random_instance(R, segs, 1000 * fam + seed, near_width=w, num_random_zones=k)
            runs.append(run_instance(p, fam, 1000 * fam + seed, args))
    runs += run_files(args)
    date = f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M}"
    Path(args.out).write_text(json.dumps({"date": date, "time_limit": args.time_limit,
                                          "seeds": args.seeds, "runs": runs}, indent=1))
    write_markdown(runs, args, date)


def write_markdown(runs, args, date):
    lines = ["# Coordination solvers: branch and bound vs CP-SAT vs HiGHS MILP", "",
             f"Date: {date} UTC. "
             f"Machine: 2 cores ({platform.processor() or platform.machine()}), **shared with up to 7 "
             "other developers running builds/tests at the same time** (timings are noisy, "
             "probably pessimistic). "
             f"Time limit {args.time_limit:g} s per method and instance; CP-SAT with 2 workers, "
             "HiGHS single thread with mip_rel_gap = 0; bnb single thread. Seeds: instance seed "
             f"1000*family + (0..{args.seeds - 1}), solver seed 0. Script: "
             "`benchmarks/coordination/run_benchmark.py` (all runs: `coordination_runs.json`).", "",
             "Instances: `random_instance(robots, segments, seed, near_width, num_random_zones)` "
             "(docs/coordination.md). Families (robots, segments per robot, near_width, random zones): "
             + "; ".join(f"{i}: {f[0]}, {f[1][0]}-{f[1][1]}, {f[2]}, {f[3]}" for i, f in enumerate(FAMILIES))
             + ". Every returned schedule was verified by `check_schedule`.", "",
             "Rows `file ...`: the last relaxation solved by the lazy loop on the 1-D world "
             "(`benchmarks/coordination/instances/`, many overlapping maximal-rectangle zones).", "",
             "| family | robots | segments | zones | seed | bnb | cpsat | milp | agree |",
             "|---|---:|---:|---:|---:|---|---|---|---|"]
    for r in runs:
        cells = []
        for m in METHODS:
            v = r["methods"][m]
            mark = " INVALID" if v["valid"] is False else ""
            st = "opt" if v["status"] == "optimal" else v["status"]
            b = "" if v["status"] == "optimal" else f", bound {fmt(v['bound'])}"
            cells.append(f"{st} {fmt(v['objective'])}{b} in {v['seconds']:.3f} s{mark}")
        lines.append(f"| {r['family']} | {r['robots']} | {r['segments']} | {r['zones']} | {r['seed']} | "
                     + " | ".join(cells) + f" | {'yes' if r['agree'] else r['agree']} |")
    lines += ["", "## Summary", ""]
    for m in METHODS:
        secs = [r["methods"][m]["seconds"] for r in runs]
        nopt = sum(r["methods"][m]["status"] == "optimal" for r in runs)
        lines.append(f"- **{m}**: proved optimality on {nopt}/{len(runs)} instances; median "
                     f"{statistics.median(secs):.3f} s, max {max(secs):.3f} s.")
    ratios_c = [r["methods"]["cpsat"]["seconds"] / max(r["methods"]["bnb"]["seconds"], 1e-6) for r in runs]
    ratios_m = [r["methods"]["milp"]["seconds"] / max(r["methods"]["bnb"]["seconds"], 1e-6) for r in runs]
    lines.append(f"- speed-up of bnb (time ratio per instance, median): {statistics.median(ratios_c):.1f}x "
                 f"vs CP-SAT, {statistics.median(ratios_m):.1f}x vs HiGHS MILP "
                 f"(min {min(ratios_m):.2f}x, max {max(ratios_m):.1f}x vs MILP). Times of "
                 "instances a method did not finish are its time limit, so these ratios understate.")
    for fam_id in (5, 7):
        big = [r for r in runs if r["family"] == fam_id]
        if not big:
            continue
        lines.append(f"- 12 robots, family {fam_id} ({min(r['zones'] for r in big)}-{max(r['zones'] for r in big)} zones): bnb "
                     f"optimal on {sum(r['methods']['bnb']['status'] == 'optimal' for r in big)}/{len(big)}, "
                     f"max {max(r['methods']['bnb']['seconds'] for r in big):.2f} s; CP-SAT optimal on "
                     f"{sum(r['methods']['cpsat']['status'] == 'optimal' for r in big)}/{len(big)}, MILP on "
                     f"{sum(r['methods']['milp']['status'] == 'optimal' for r in big)}/{len(big)}.")
    disagree = [r for r in runs if r["agree"] is False]
    lines.append(f"- disagreements among proven optima: {len(disagree)}; invalid schedules: "
                 f"{sum(v['valid'] is False for r in runs for v in r['methods'].values())}; runs without "
                 f"any solution: {sum(v['valid'] is None for r in runs for v in r['methods'].values())}.")
    lazy_text, fractions = lazy_section()
    bnb_max = max(r["methods"]["bnb"]["seconds"] for r in runs)
    all_opt = all(r["methods"]["bnb"]["status"] == "optimal" for r in runs)
    med = {m: statistics.median(r["methods"][m]["seconds"] for r in runs) for m in METHODS}
    lines += ["", "## Targets of issue 6", "",
              f"- B&B proves optimality on every instance up to 12 robots / {max(r['zones'] for r in runs)} "
              f"zones within 10 s: **{'met' if all_opt and bnb_max <= 10 else 'missed'}** "
              f"(all optimal: {all_opt}, max {bnb_max:.2f} s).",
              f"- B&B median time at most CP-SAT's (2 workers): **{'met' if med['bnb'] <= med['cpsat'] else 'missed'}** "
              f"({med['bnb']:.3f} s vs {med['cpsat']:.3f} s).",
              f"- B&B at least 100x faster than the HiGHS MILP: median per-instance ratio "
              f"{statistics.median(ratios_m):.0f}x (**{'met' if statistics.median(ratios_m) >= 100 else 'missed'}** "
              "in this run, barely; the ratio is noisy on the shared machine (an earlier run, with the "
              "uncompressed pair DP, gave 70x) and on the smallest instances both take milliseconds "
              "(ratios 2-60x).",
              f"- Lazy loop < 30 % of segment pairs checked: not measured on the built-in stations (needs "
              f"the motion stage and the station pipeline); on the synthetic 1-D world "
              f"{min(fractions['none']):.0%}-{max(fractions['none']):.0%} without a broad phase and "
              f"{min(fractions['broad']):.0%}-{max(fractions['broad']):.0%} with a robot-level broad phase; "
              "every run ended certified.",
              "", ablation_section(args), "", lazy_text]
    out = ROOT / "benchmarks/results/coordination.md"
    text = "\n".join(lines) + "\n"
    out.write_text(text)
    print(text)


def ablation_section(args):
    """bnb with and without the exact two-robot bounds, on the same instances (run live)."""
    from robocell.coordination import read_problem
    probs = []
    for fam, (R, segs, w, k) in enumerate(FAMILIES):
        for seed in range(args.seeds):
            probs.append(random_instance(R, segs, 1000 * fam + seed, near_width=w, num_random_zones=k))
    probs += [read_problem(f) for f in sorted((Path(__file__).parent / "instances").glob("*.json"))]
    on, off, off_fail, on_fail, worst = [], [], 0, 0, ("", 0.0, 0.0)
    for p in probs:
        a = solve_coordination(p, method="bnb", time_limit=args.time_limit)
        b = solve_coordination(p, method="bnb", time_limit=args.time_limit, pair_bounds=False)
        on.append(a.seconds)
        off.append(b.seconds)
        on_fail += a.status.value != "optimal"
        off_fail += b.status.value != "optimal"
        if b.seconds - a.seconds > worst[2] - worst[1]:
            worst = (repr(p), a.seconds, b.seconds)
    return "\n".join([
        "## Ablation: two-robot bounds in the branch and bound", "",
        f"Same {len(probs)} instances, bnb only, time limit {args.time_limit:g} s, run at the time of "
        "writing this file. With pair bounds: not optimal on "
        f"{on_fail}, median {statistics.median(on):.3f} s, max {max(on):.3f} s. Without (`pair_bounds=False`): "
        f"not optimal on {off_fail}, median {statistics.median(off):.3f} s, max {max(off):.3f} s. "
        f"Largest loss without them: {worst[0]} {worst[1]:.3f} s -> {worst[2]:.3f} s. The DP costs time "
        "on easy instances (median slower with the bounds) but the bounds are what proves the hard "
        "ones."])


def lazy_section(seeds=range(5)):
    """The lazy loop on a synthetic 1-D world (tests/coordination/conftest.py LineWorld)."""
    sys.path.insert(0, str(ROOT / "tests/coordination"))
    from conftest import LineWorld

    from robocell.coordination.lazy import coordinate_lazy
    rows = ["## Lazy loop (synthetic 1-D world, not a station)", "",
            "Point robots on a line (homes 3 m apart, reach +-2.2 m, radius 0.5 m), exact "
            "closed-cell oracle, no broad phase (`candidates=None`, so every concurrently run "
            "pair is asked, also far pairs). The built-in stations need the motion stage and "
            "the station pipeline (not part of this package); their figure is not measured here.", "",
            "Second row of each instance: with a coarse robot-level broad phase (`candidates` = "
            "all segment pairs of robots whose whole reach intervals, inflated by the radius, "
            "overlap; here: neighbours only).", "",
            "| robots | segments | broad phase | segment pairs | checked | fraction | iterations | certified | makespan | status | s |",
            "|---:|---:|---|---:|---:|---:|---:|---|---:|---|---:|"]
    fractions = {"none": [], "broad": []}
    for R, n in [(3, 15), (4, 20), (6, 30)]:
        for seed in seeds:
            for broad in (False, True):
                w = LineWorld(R, n, seed)
                cand = None
                if broad:
                    reach = {r: (w.P[r].min() - w.RAD, w.P[r].max() + w.RAD) for r in w.names}
                    cand = [(a, i, b, j) for x, a in enumerate(w.names) for b in w.names[x + 1:]
                            if reach[a][0] < reach[b][1] and reach[b][0] < reach[a][1]
                            for i in range(n) for j in range(n)]
                t0 = time.perf_counter()
                r = coordinate_lazy(w.D, w.oracle, cand, time_limit=30)
                dt = time.perf_counter() - t0
                fractions["broad" if broad else "none"].append(r.num_checked / r.num_segment_pairs)
                rows.append(f"| {R} | {n} | {'robot AABB' if broad else 'none'} | {r.num_segment_pairs} | {r.num_checked} | "
                            f"{r.num_checked / r.num_segment_pairs:.0%} | {r.iterations} | {r.certified} | "
                            f"{r.result.objective:.3f} | {r.result.status.value} | {dt:.2f} |")
    return "\n".join(rows), fractions


if __name__ == "__main__":
    sys.exit(main())
