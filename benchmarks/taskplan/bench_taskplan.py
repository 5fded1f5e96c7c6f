"""Task-planning timings and figures for the built-in stations.

    .venv/bin/python benchmarks/taskplan/bench_taskplan.py [--repeat 3] [--out benchmarks/results/taskplan.md]

Per station: wall time of `plan_tasks` (models and collision world prebuilt; median of --repeat
runs after one warm-up), IK calls, collision checks, configurations per (task, robot) pair,
robots per task, and the reasons of the unreachable pairs.
"""
from __future__ import annotations

import argparse
import collections
import os
import platform
import statistics
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default=None, help="write a Markdown table here")
    args = ap.parse_args()

    t0 = time.perf_counter()
    from robocell.geometry import CollisionWorld
    from robocell.kinematics import build_robot_model
    from robocell.station import builtin, load_station
    from robocell.taskplan import find_conflicts, plan_tasks
    t_import = time.perf_counter() - t0

    rows = []
    for name in builtin.builtin_names():
        t0 = time.perf_counter()
        st = load_station(name)
        models = {r.name: build_robot_model(r) for r in st.robots}
        world = CollisionWorld(st, models)
        t_setup = time.perf_counter() - t0
        plan_tasks(st, models, world=world)                     # warm-up (numba caches, ...)
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            plan = plan_tasks(st, models, world=world)
            times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        conflicts = find_conflicts(st, plan, models)
        t_conf = time.perf_counter() - t0
        per_pair = np.array([len(q) for q in plan.configs.values()])
        cands = np.array(list(plan.num_candidates.values()))
        robots_per_task = plan.reachable.sum(axis=1)
        reasons = collections.Counter(m.reason for m in plan.misses.values())
        rows.append({
            "station": name, "tasks": len(st.tasks), "robots": len(st.robots),
            "frames": int(np.mean(plan.stats["frames_per_task"])),
            "seconds": statistics.median(times), "setup": t_setup,
            "ik": plan.num_ik_calls, "checks": plan.num_collision_checks,
            "pairs": int(plan.reachable.sum()), "configs": int(per_pair.sum()),
            "per_pair": f"{per_pair.min()}-{per_pair.max()} (mean {per_pair.mean():.1f})",
            "cands": f"{cands.min()}-{cands.max()} (median {int(np.median(cands))})",
            "rpt": f"{robots_per_task.min()}-{robots_per_task.max()} "
                   f"(hist {dict(sorted(collections.Counter(robots_per_task.tolist()).items()))})",
            "misses": ", ".join(f"{k} {v}" for k, v in sorted(reasons.items())),
            "conflicts": f"{len(conflicts)} ({t_conf:.2f} s)",
        })
        print(rows[-1], flush=True)

    head = ("| station | tasks x robots | frames/task | taskplan s (median) | setup s | IK calls | "
            "collision checks | reachable pairs | configs | configs/pair | IK candidates/pair | "
            "robots/task | unreachable pairs | conflicts (find_conflicts s) |")
    lines = [head, "|" + "---|" * 14]
    for r in rows:
        lines.append(f"| {r['station']} | {r['tasks']} x {r['robots']} | {r['frames']} | "
                     f"{r['seconds']:.2f} | {r['setup']:.2f} | {r['ik']} | {r['checks']} | "
                     f"{r['pairs']} | {r['configs']} | {r['per_pair']} | {r['cands']} | "
                     f"{r['rpt']} | {r['misses']} | {r['conflicts']} |")
    table = "\n".join(lines)
    print(table)
    if args.out:
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        text = (f"# Task planning timings\n\n"
                f"`python benchmarks/taskplan/bench_taskplan.py --repeat {args.repeat}` on "
                f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
                f"load average {load:.1f} at the start (a shared machine: other jobs ran), "
                f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}. max_configs = 8.\n\n"
                f"- taskplan s: `plan_tasks` with the robot models and collision world prebuilt "
                f"(median of {args.repeat} runs after a warm-up).\n"
                f"- setup s: loading the station, building the models and the collision world "
                f"(the first station also pays Pinocchio/numba start-up); imports took "
                f"{t_import:.2f} s.\n"
                f"- IK candidates/pair: solutions within the joint limits after deduplication, "
                f"before the collision check and the max_configs limit.\n\n{table}\n")
        with open(args.out, "w") as fh:
            fh.write(text)


if __name__ == "__main__":
    main()
