"""`run_optimize`: optimize a station and write its outputs (plan.json, programs/, report.html).

Everything is written into a temporary folder beside DIR and moved into place at the end, so a
failed run leaves no half-written output. An existing DIR is replaced only when the run succeeds,
and only when it is empty or an earlier output folder (it has a plan.json).
"""
from __future__ import annotations

import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from robocell.progress import stage
from robocell.result import above_bound


@dataclass
class RunOutput:
    out_dir: Path
    plan: dict
    summary: str


def summarize(plan: dict, out_dir: Path) -> str:
    ct = plan["cycle_time"]
    lb = plan.get("lower_bound")
    base = (plan.get("baseline") or {}).get("cycle_time")
    lines = [f"station {plan['station']}: cycle time {ct:.2f} s ({plan['status']} coordination)"]
    if lb:
        lines.append(f"  lower bound {lb:.2f} s: the cycle is {100 * above_bound(ct, lb):.1f} % "
                     "above it")
    if base:
        lines.append(f"  baseline {base:.2f} s -> {100 * (base - ct) / base:.1f} % shorter")
    c = plan["counts"]
    lines.append(f"  {c['tasks']} tasks, {c['zones']} zones, {c['sync_points']} synchronization points")
    rob = plan.get("robustness", {}).get("policies", {})
    runs = plan.get("robustness", {}).get("runs")
    for name, r in rob.items():
        mean = r.get("stats", {}).get("mean")
        if mean is None or mean != mean:   # no run finished (all deadlocked)
            lines.append(f"  {name}: deadlocked in {r.get('deadlocks')} of {runs} runs, "
                         f"collisions {r.get('collisions')}")
            continue
        lines.append(f"  {name}: mean cycle {mean:.2f} s over {runs} runs, collisions "
                     f"{r.get('collisions')}, deadlocks {r.get('deadlocks')}")
    if plan.get("limits_hit"):
        lines.append("  not reproducible: time caps cut " + "; ".join(plan["limits_hit"]))
    lines.append(f"  written to {out_dir}/ (plan.json, programs/, report.html) in {plan['seconds']:.1f} s")
    return "\n".join(lines)


def write_outputs(plan: dict, out_dir: Path, station=None) -> None:
    from robocell.export.plan import write_plan
    write_plan(plan, out_dir / "plan.json")
    with stage("programs"):
        from robocell.export import export_programs
        export_programs(plan, out_dir)
    with stage("report"):
        from robocell.report import write_report
        write_report(plan, out_dir, station=station)


def run_optimize(station, out_dir: Path, *, time_limit: float = 120.0, seed: int = 0,
                 runs: int = 1000, perturbation: float = 0.1) -> RunOutput:
    from robocell.errors import StationError
    from robocell.pipeline.optimize import optimize
    out_dir = Path(out_dir)
    if out_dir.exists() and (not out_dir.is_dir() or (
            any(out_dir.iterdir()) and not (out_dir / "plan.json").exists())):
        raise StationError("exists and is not an earlier robocell output folder (no plan.json)",
                           file=str(out_dir), fix="choose a new or empty folder for --out")
    t0 = time.perf_counter()
    result = optimize(station, time_limit=time_limit, seed=seed, runs=runs, perturbation=perturbation)
    plan = result.plan
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}-", dir=out_dir.parent))
    try:
        write_outputs(plan, tmp, station=station)
        plan["stages"].append({"name": "export", "seconds": round(time.perf_counter() - t0 - plan["seconds"], 3),
                               "status": "ok"})
        from robocell.export.plan import write_plan
        write_plan(plan, tmp / "plan.json")
        if out_dir.exists():
            old = out_dir.with_name(f".{out_dir.name}-old")
            shutil.rmtree(old, ignore_errors=True)
            out_dir.rename(old)
            tmp.rename(out_dir)
            shutil.rmtree(old, ignore_errors=True)
        else:
            tmp.rename(out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return RunOutput(out_dir, plan, summarize(plan, out_dir))
