"""plan.json assembly from the pipeline's results (layout: docs/contracts.md, schema:
src/robocell/export/plan.schema.json)."""
from __future__ import annotations

from robocell import __version__
from robocell.result import above_bound
from robocell.pipeline.segments import RobotProgram
from robocell.pipeline.context import Context, StageLog
from robocell.pipeline.coordinate import Coordinated


# ----------------------------------------------------------------------------------------------
# plan.json

def _r(x, nd=6):
    return None if x is None else round(float(x), nd)


def _program_json(ctx, prog: RobotProgram, starts, sync_entries, dt):
    segs = []
    tasks = []
    for k, (seg, t0) in enumerate(zip(prog.segments, starts)):
        segs.append({"index": k, "kind": seg.kind, "task": seg.task, "start": _r(t0),
                     "duration": _r(seg.duration), "q_start": [_r(v, 9) for v in seg.q_start],
                     "q_end": [_r(v, 9) for v in seg.q_end],
                     # planned around an obstacle (one piece of it, or all its via-points)
                     "planned": bool(seg.motion is not None and (len(seg.motion.waypoints) > 2
                                                                 or seg.motion.method != "straight"))})
        if seg.motion is not None and len(seg.motion.waypoints) > 2:
            segs[-1]["waypoints"] = [[_r(v, 9) for v in w] for w in seg.motion.waypoints[1:-1]]
        if seg.kind == "process":
            tasks.append({"name": seg.task, "config": [_r(v, 9) for v in seg.q_start], "segment": k,
                          "start": _r(t0), "process_time": _r(seg.duration)})
    waits = []
    prev_end = 0.0
    for k, (seg, t0) in enumerate(zip(prog.segments, starts)):
        if t0 > prev_end + 1e-9:
            waits.append({"before_segment": k, "start": _r(prev_end), "duration": _r(t0 - prev_end)})
        prev_end = t0 + seg.duration
    traj = prog.trajectory(starts, dt=dt)
    setup = ctx.station.robot(prog.robot)
    return {"name": prog.robot, "model": setup.model, "home": [_r(v, 9) for v in prog.home],
            "tasks": tasks, "segments": segs, "waits": waits,
            "trajectory": [[_r(v, 9) for v in row] for row in traj], "sync": sync_entries}


def _station_ref(st) -> str:
    """The built-in name, or the station file as an absolute path (so that report, viewer and
    verify find it from any folder)."""
    from pathlib import Path
    src = st.source or st.name
    if src.startswith("builtin:"):
        return src.removeprefix("builtin:")
    p = Path(src)
    return str(p.resolve()) if p.exists() else src


def build_plan(ctx: Context, co: Coordinated, baseline, rob, log: StageLog, *, lower_bound,
               routing, seconds, dt: float = 0.05, bounds: dict | None = None) -> dict:
    st = ctx.station
    sync = co.sync
    exec_starts = sync.starts        # the synchronized programs with the delay model
    robots = []
    for r, prog in co.programs.items():
        robots.append(_program_json(ctx, prog, list(exec_starts[r]), sync.robot_sync(r), dt))
    zones = []
    first = {int(z): f for z, f in co.orders}
    for zi, z in enumerate(co.zones):
        zones.append({"a": z.a, "a_segments": [z.a_first, z.a_last], "b": z.b,
                      "b_segments": [z.b_first, z.b_last], "first": first.get(zi)})
    pairs = []
    for (ra, rb), cells in co.lazy.checked.items():
        pairs.append({"a": ra, "b": rb, "cells": [[i, j, bool(v)] for (i, j), v in sorted(cells.items())]})
    plan = {
        "robocell_version": __version__,
        "station": _station_ref(st),
        "station_name": st.name,
        "status": co.status,
        "cycle_time": _r(co.cycle_time),
        "schedule_makespan": _r(co.makespan),
        "lower_bound": _r(lower_bound),
        # (cycle - bound) / bound, the one definition of the gap (robocell.result.above_bound)
        "above_lower_bound": None if above_bound(co.cycle_time, lower_bound) is None
        else round(above_bound(co.cycle_time, lower_bound), 6),
        "bounds": {"routing": _r(lower_bound),
                   **{f"routing_{k}": _r(b) for k, b in (bounds or {}).items() if b is not None},
                   "routing_objective": _r(routing.objective),
                   "routing_status": routing.status.value, "coordination": _r(co.bound),
                   "coordination_status": co.status},
        "baseline": None if baseline is None else {
            "cycle_time": _r(baseline["cycle_time"]), "method": baseline["method"],
            "num_zones": baseline["num_zones"], "deadlock": baseline["deadlock"],
            **({"error": baseline["error"]} if baseline.get("error") else {})},
        "robots": robots,
        "zones": zones,
        "sync_points": [p.to_json() for p in sync.points],
        "sync": {"num_points": sync.num_points, "num_zones": len(co.zones), "method": sync.method,
                 "status": sync.status, "bound": sync.bound,
                 "exact_num_points": sync.stats.get("exact_num_points"),
                 "exact_status": sync.stats.get("exact_status"),
                 "delay_per_point": _r(sync.delay_per_point)},
        "robustness": rob,
        "coordination": {"pairs": pairs, "num_segment_pairs": co.num_segment_pairs,
                         "num_checked": co.num_checked, "num_checked_lazy": co.num_checked_lazy,
                         "iterations": co.iterations, "rounds": co.rounds},
        "stages": log.entries,
        "counts": {"tasks": len(st.tasks), "zones": len(co.zones), "sync_points": sync.num_points,
                   "robots": len(st.robots), "motions_planned": len(ctx.motion_cache),
                   "distance_queries": ctx.num_distance_queries},
        "seconds": _r(seconds, 3),
        "seed": ctx.seed,
        # searches the clock cut (empty: the plan depends only on the station and the seed)
        "limits_hit": list(ctx.budget.hits),
    }
    return plan
