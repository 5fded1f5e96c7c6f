"""A small plan dict (plan.json layout) built from a random coordination instance.

    from robocell.export.fixtures import make_plan
    plan = make_plan(seed=0, num_robots=3, num_tasks=4, num_zones=6)

No geometry: configurations are random joint vectors (within +-pi/2 of a home pose), motion
durations come from the instance; every third motion passes an intermediate waypoint. The
schedule is the earliest one for random acyclic zone orders
(:func:`robocell.sync.instances.random_instance`); synchronization points, delayed execution
and robustness are computed by robocell.sync.  Valid against plan.schema.json.
"""
from __future__ import annotations

import numpy as np

from robocell.export.build import robot_entry
from robocell.sync import robustness, synchronize
from robocell.sync.instances import random_instance


def make_plan(seed: int = 0, *, num_robots: int = 3, num_tasks: int = 4, num_zones: int = 6,
              stop_time: float = 0.1, comm_time: float = 0.05, method: str = "greedy",
              runs: int = 50, idle: float = 0.3) -> dict:
    """A plan dict with every key of the plan.json layout (see the module docstring)."""
    inst = random_instance(seed, num_robots=num_robots, num_tasks=num_tasks, num_zones=num_zones,
                           idle=idle)
    rng = np.random.default_rng(seed + 7)
    plan_sync = synchronize(inst.durations, inst.zones, inst.orders, inst.starts,
                            stop_time=stop_time, comm_time=comm_time, method=method,
                            exact_time_limit=10.0)
    robots = []
    task_no = 0
    for name in inst.durations:
        home = np.round(rng.uniform(-0.3, 0.3, 6), 4)
        configs = [home] + [np.round(home + rng.uniform(-1.5, 1.5, 6), 4) for _ in range(num_tasks)]
        configs.append(home)
        segs = []
        q = home
        t = 0
        for k, (d, kind) in enumerate(zip(inst.durations[name], inst.kinds[name])):
            if kind == "motion":
                t += 1
                q_end = configs[t]
                seg = {"kind": "motion", "duration": d, "q_start": q, "q_end": q_end}
                if k % 6 == 0:
                    seg["waypoints"] = [np.round((q + q_end) / 2 + rng.uniform(-0.2, 0.2, 6), 4)]
                segs.append(seg)
                q = q_end
            else:
                task_no += 1
                segs.append({"kind": "process", "task": f"S{task_no:02d}", "duration": d,
                             "q_start": q, "q_end": q})
        robots.append(robot_entry(name, segs, plan_sync, model="abb_irb2400", home=home, dt=0.1))
    zones = [{"a": a, "a_segments": [af, al], "b": b, "b_segments": [bf, bl],
              "first": inst.orders[z]} for z, (a, af, al, b, bf, bl) in enumerate(inst.zones)]
    robust = robustness(inst.durations, inst.zones, orders=inst.orders, sync=plan_sync,
                        perturbation=0.1, runs=runs, seed=seed, stop_time=stop_time,
                        comm_time=comm_time, kinds=inst.kinds)
    busiest = max(sum(d) for d in inst.durations.values())
    return {
        "robocell_version": "0.1.0",
        "station": f"random-{num_robots}r-seed{seed}",
        "status": "feasible",
        "cycle_time": plan_sync.cycle_time,
        "schedule_makespan": plan_sync.schedule_makespan,
        "lower_bound": busiest,
        "baseline": {"cycle_time": None, "method": "none (fixture)"},
        "robots": robots,
        "zones": zones,
        "sync_points": plan_sync.sync_points_json(),
        "sync": plan_sync.sync_json(),
        "robustness": robust,
        "coordination": {"pairs": [], "num_segment_pairs": 0, "num_checked": 0, "iterations": 0},
        "stages": [{"name": "fixture", "seconds": plan_sync.seconds, "status": "ok"}],
        "counts": {"tasks": task_no, "zones": len(zones), "sync_points": plan_sync.num_points},
    }
