"""Benchmark: refine_ptp (time-aware refinement of planned detours) on the built-in stations.

    python benchmarks/motion/bench_refine.py [--stations a,b] [--pairs 60] [--seed 0]

For random pairs of a robot's task configurations (and its home) whose straight motion is NOT
certified free, plan_motion with refine=False (OMPL + shortcut) and with the default refinement,
same seed. Reports per station: the number of planned motions, mean duration / PTP lower bound,
the summed excess over the lower bounds, how many got faster / slower, CPU ms per motion and
distance queries per motion. Every refined piece is re-certified here (check_segment_env).
Times are process CPU times (the machine is shared).
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from robocell.geometry import CollisionWorld
from robocell.kinematics import build_robot_model
from robocell.motion import plan_motion, ptp_lower_bound
from robocell.station import builtin_names, load_station
from robocell.taskplan.plan import plan_tasks


def detour_pairs(st, world, tp, num_pairs, rng):
    """Up to num_pairs (robot, q0, q1) with both ends free and the straight motion not free."""
    configs = {r.name: np.array([r.q_home] + [q for (tn, rn), Q in tp.configs.items()
                                              if rn == r.name for q in Q]) for r in st.robots}
    out = []
    for _ in range(50 * num_pairs):
        if len(out) == num_pairs:
            break
        r = st.robots[rng.integers(len(st.robots))].name
        C = configs[r]
        i, j = rng.choice(len(C), 2, replace=False)
        if not (world.is_free(r, C[i]) and world.is_free(r, C[j])):
            continue
        if not world.check_segment_env(r, C[i], C[j]).free:
            out.append((r, C[i], C[j]))
    return out


def run(name, num_pairs, seed):
    st = load_station(name)
    models = {r.name: build_robot_model(r) for r in st.robots}
    world = CollisionWorld(st, models)
    tp = plan_tasks(st, models, seed=seed)
    data = world.create_data()
    rows = []
    for r, q0, q1 in detour_pairs(st, world, tp, num_pairs, np.random.default_rng(seed)):
        m = models[r]
        lb = ptp_lower_bound(m.qd_max, m.qdd_max, q0[None], q1[None])[0, 0]
        row = [lb]
        for refine in (False, True):
            t0 = time.process_time()
            mo = plan_motion(world, r, q0, q1, seed=seed, data=data, refine=refine)
            row += [mo.duration, time.process_time() - t0, mo.num_queries]
        W = mo.waypoints
        assert all(world.check_segment_env(r, W[k], W[k + 1], data=data).free
                   for k in range(len(W) - 1))
        rows.append(row)
    if not rows:
        return f"| {name} | 0 | | | | | | |"
    lb, d0, t0, n0, d1, t1, n1 = np.array(rows).T
    return (f"| {name} | {len(rows)} | {np.mean(d0 / lb):.3f} -> {np.mean(d1 / lb):.3f} | "
            f"{np.sum(d0 - lb):.2f} -> {np.sum(d1 - lb):.2f} | {(d1 < d0 - 1e-9).sum()} / "
            f"{(d1 > d0 + 1e-9).sum()} | {1e3 * t0.mean():.0f} -> {1e3 * t1.mean():.0f} | "
            f"{n0.mean():.0f} -> {n1.mean():.0f} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stations", default=",".join(builtin_names()))
    ap.add_argument("--pairs", type=int, default=60)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    print("| station | planned motions | mean duration / lower bound | sum excess over bounds (s) "
          "| faster / slower | CPU ms per motion | queries per motion |")
    print("|---|---|---|---|---|---|---|")
    for name in args.stations.split(","):
        print(run(name, args.pairs, args.seed), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
