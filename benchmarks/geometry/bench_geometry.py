"""Geometry and motion benchmarks (figures recorded in benchmarks/results/geometry.md).

    .venv/bin/python benchmarks/geometry/bench_geometry.py [--quick] [--seed 0]

1. distance queries per second: capsule-capsule (compiled), robot-environment per configuration
   (compiled box path vs coal), capsule-mesh (coal BVH);
2. certified checks vs uniform sampling at the same guarantee (tol 1 mm: "free" = distance >=
   clearance everywhere; otherwise a configuration with margin < tol), on the built-in stations:
   robot-environment segments between task configurations and robot-robot segment pairs (all
   relative timings);
3. motion planning success rate and time per motion on the built-in stations.
Times are process CPU times (the machine is shared).
"""
from __future__ import annotations

import argparse
import platform
import time

import coal
import numpy as np

from robocell.geometry import CollisionWorld, capsule_distance_matrix, uniform_grid_count, uniform_sample_count
from robocell.kinematics import build_robot_model
from robocell.station import load_station


def cpu():
    return time.process_time()


def setup(name):
    st = load_station(name)
    models = {r.name: build_robot_model(r) for r in st.robots}
    from robocell.taskplan.plan import plan_tasks
    world = CollisionWorld(st, models)
    tp = plan_tasks(st, models)
    configs = {r.name: np.array([q for (tn, rn), Q in tp.configs.items() if rn == r.name for q in Q])
               for r in st.robots}
    return st, models, world, configs


def bench_distance(rng, n):
    rows = []
    a0, a1 = rng.uniform(-1, 1, (2, 10, 3))
    b0, b1 = rng.uniform(-1, 1, (2, 10, 3))
    r = np.full(10, 0.05)
    capsule_distance_matrix(a0, a1, r, b0, b1, r)
    t = cpu()
    for _ in range(n):
        capsule_distance_matrix(a0, a1, r, b0, b1, r)
    dt = cpu() - t
    rows.append(("capsule-capsule, compiled (10x10 matrix per call)", 100 * n / dt, "pairs/s"))
    rows.append(("robot-robot query (10x10 capsules), compiled", n / dt, "queries/s"))
    st, models, world, configs = setup("stud-welding-4r")
    wc = CollisionWorld(st, models, use_coal=True)
    name = st.robots[0].name
    m = models[name]
    Q = rng.uniform(m.q_min, m.q_max, (n // 10, 6))
    d = world.create_data()
    world.env_distance(name, Q[0], d)
    for label, w in (("compiled capsule-box", world), ("coal capsule-box", wc)):
        dd = w.create_data()
        t = cpu()
        for q in Q:
            w.env_distance(name, q, dd)
        dt = cpu() - t
        rows.append((f"robot-environment query, stud-welding-4r ({len(st.environment)} boxes, "
                     f"{len(m.capsules)} capsules), {label}", len(Q) / dt, "queries/s"))
        if label.startswith("coal"):
            rows.append(("  coal capsule-box calls (after AABB broad phase)", dd.num_coal_calls / dt, "calls/s"))
    # capsule vs triangle mesh (coal BVH): an icosphere-like closed mesh of a car-body size
    import trimesh
    mesh = trimesh.creation.icosphere(subdivisions=4, radius=1.0)
    mesh.apply_scale([2.0, 0.8, 0.6])
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(mesh.faces), len(mesh.vertices))
    bvh.addVertices(np.asarray(mesh.vertices, float))
    bvh.addTriangles(np.asarray(mesh.faces, np.int64))
    bvh.endModel()
    cap = coal.Capsule(0.08, 0.5)
    req = coal.DistanceRequest()
    res = coal.DistanceResult()
    P = rng.uniform(-2.5, 2.5, (n, 3))
    Tm = coal.Transform3s()
    t = cpu()
    for p in P:
        res.clear()
        coal.distance(cap, coal.Transform3s(np.eye(3), p), bvh, Tm, req, res)
    dt = cpu() - t
    rows.append((f"capsule-mesh, coal BVH ({len(mesh.faces)} triangles)", n / dt, "queries/s"))
    return rows


def bench_certified(rng, station, num_env, num_pair, tol=1e-3):
    st, models, world, configs = setup(station)
    data = world.create_data()
    c_env = st.requirements.clearance_robot_env
    c_rr = st.requirements.clearance_robot_robot
    out = {"station": station}
    free_ratio, free_q, coll_q, n_free, n_coll, t_env = [], [], [], 0, 0, 0.0
    names = [r.name for r in st.robots]
    for _ in range(num_env):
        r = names[rng.integers(len(names))]
        C = configs[r]
        q0, q1 = C[rng.choice(len(C), 2, replace=False)]
        t = cpu()
        res = world.check_segment_env(r, q0, q1, c_env, data, tol=tol)
        t_env += cpu() - t
        sig = world.motion_bounds(r, q0, q1).max()
        uni = uniform_sample_count(2 * sig, tol)   # self pairs move with both links
        if res.free:
            n_free += 1
            free_q.append(res.num_queries)
            free_ratio.append(uni / res.num_queries)
        else:
            n_coll += 1
            coll_q.append(res.num_queries)
    out["env"] = dict(n=num_env, free=n_free, colliding=n_coll,
                      adaptive_mean_free=float(np.mean(free_q)) if free_q else np.nan,
                      uniform_ratio_median=float(np.median(free_ratio)) if free_ratio else np.nan,
                      uniform_ratio_min=float(np.min(free_ratio)) if free_ratio else np.nan,
                      share_5x=float(np.mean(np.array(free_ratio) >= 5)) if free_ratio else np.nan,
                      total_adaptive=int(np.sum(free_q)), total_uniform=int(np.sum(
                          [r_ * q_ for r_, q_ in zip(free_ratio, free_q)])),
                      adaptive_mean_colliding=float(np.mean(coll_q)) if coll_q else np.nan,
                      ms_per_check=1e3 * t_env / num_env)
    # robot-robot: segment pairs between task configurations of neighbouring robots
    pairs = [(a, b) for i, a in enumerate(names) for b in names[i + 1:]]
    ratios, fq, cq, nf, nc, t_pair, tot_a, tot_u = [], [], [], 0, 0, 0.0, 0, 0
    for _ in range(num_pair):
        a, b = pairs[rng.integers(len(pairs))]
        qa0, qa1 = configs[a][rng.choice(len(configs[a]), 2, replace=False)]
        qb0, qb1 = configs[b][rng.choice(len(configs[b]), 2, replace=False)]
        t = cpu()
        res = world.check_segment_pair(a, qa0, qa1, b, qb0, qb1, c_rr, data, tol=tol)
        t_pair += cpu() - t
        uni = uniform_grid_count(world.motion_bounds(a, qa0, qa1).max(),
                                 world.motion_bounds(b, qb0, qb1).max(), tol)
        if res.free:
            nf += 1
            fq.append(res.num_queries)
            ratios.append(uni / res.num_queries)
            tot_a += res.num_queries
            tot_u += uni
        else:
            nc += 1
            cq.append(res.num_queries)
    out["pair"] = dict(n=num_pair, free=nf, colliding=nc,
                       adaptive_mean_free=float(np.mean(fq)) if fq else np.nan,
                       uniform_ratio_median=float(np.median(ratios)) if ratios else np.nan,
                       uniform_ratio_min=float(np.min(ratios)) if ratios else np.nan,
                       share_5x=float(np.mean(np.array(ratios) >= 5)) if ratios else np.nan,
                       total_adaptive=tot_a, total_uniform=tot_u,
                       adaptive_mean_colliding=float(np.mean(cq)) if cq else np.nan,
                       ms_per_check=1e3 * t_pair / num_pair)
    return out


def bench_planning(rng, station, per_robot, time_limit, timing="ptp"):
    from robocell.errors import NoPathError
    from robocell.motion import plan_motion
    st, models, world, configs = setup(station)
    data = world.create_data()
    rows = []
    for r in st.robots:
        C = np.vstack([r.q_home[None], configs[r.name]])
        n_ok = n_straight = n_fail = 0
        times, planned_times, q_counts, stretch = [], [], [], []
        from robocell.motion import ptp_lower_bound
        for _ in range(per_robot):
            i, j = rng.choice(len(C), 2, replace=False)
            t = cpu()
            try:
                m = plan_motion(world, r.name, C[i], C[j], time_limit=time_limit, data=data,
                                seed=int(rng.integers(1 << 30)), timing=timing)
                dt = cpu() - t
                n_ok += 1
                q_counts.append(m.num_queries)
                lb = ptp_lower_bound(r.qd_max, r.qdd_max, C[i][None], C[j][None])[0, 0]
                stretch.append(m.duration / lb)
                if m.method == "straight":
                    n_straight += 1
                else:
                    planned_times.append(dt)
                times.append(dt)
            except NoPathError:
                n_fail += 1
                times.append(cpu() - t)
        rows.append(dict(robot=r.name, n=per_robot, ok=n_ok, straight=n_straight, failed=n_fail,
                         ms_mean=1e3 * float(np.mean(times)),
                         ms_planned_mean=1e3 * float(np.mean(planned_times)) if planned_times else np.nan,
                         ms_planned_max=1e3 * float(np.max(planned_times)) if planned_times else np.nan,
                         queries_mean=float(np.mean(q_counts)) if q_counts else np.nan,
                         stretch=float(np.mean(stretch)) if stretch else np.nan))
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", choices=["distance", "certified", "planning"], default=None)
    ap.add_argument("--timing", choices=["ptp", "toppra"], default="ptp")
    args = ap.parse_args()
    only = args.only
    q = args.quick
    print(f"# geometry benchmarks  seed={args.seed}  {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}"
          f"  python {platform.python_version()}  (CPU time, shared 2-core machine)\n")
    # one generator per section: a section's cases do not depend on which others run
    if only in (None, "distance"):
        print("## distance queries\n\n| query | rate | unit |\n|---|---:|---|")
        for label, rate, unit in bench_distance(np.random.default_rng([args.seed, 1]), 2000 if q else 20000):
            print(f"| {label} | {rate:,.0f} | {unit} |")
    if only in (None, "certified"):
        certified(np.random.default_rng([args.seed, 2]), q)
    if only in (None, "planning"):
        planning(np.random.default_rng([args.seed, 3]), q, args.timing)


def certified(rng, q):
    print("\n## certified checks vs uniform sampling (tol 1 mm, same guarantee)\n")
    print("| station | kind | cases | free | colliding | adaptive queries/free case | uniform/adaptive "
          "(median, min) | free cases >= 5x | total uniform / total adaptive (free) | adaptive queries/colliding case "
          "| ms/check |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for station in ("cell-2r", "stud-welding-4r"):
        res = bench_certified(rng, station, 60 if q else 300, 40 if q else 200)
        for kind in ("env", "pair"):
            e = res[kind]
            tot = e["total_uniform"] / max(e["total_adaptive"], 1)
            print(f"| {station} | {kind} | {e['n']} | {e['free']} | {e['colliding']} | "
                  f"{e['adaptive_mean_free']:.1f} | {e['uniform_ratio_median']:.0f}x, "
                  f"{e['uniform_ratio_min']:.1f}x | {100 * e['share_5x']:.0f}% | {tot:.0f}x | {e['adaptive_mean_colliding']:.1f} | "
                  f"{e['ms_per_check']:.2f} |")


def planning(rng, q, timing):
    print(f"\n## motion planning (random pairs of home/task configurations, time limit 5 s, "
          f"timing {timing})\n")
    print("| station | robot | motions | found | straight | failed | ms/motion (all) | ms/planned motion "
          "(mean, max) | queries/motion | mean duration / PTP lower bound |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for station in ("cell-2r", "stud-welding-4r"):
        for row in bench_planning(rng, station, 8 if q else 40, 5.0, timing):
            print(f"| {station} | {row['robot']} | {row['n']} | {row['ok']} | {row['straight']} | "
                  f"{row['failed']} | {row['ms_mean']:.0f} | {row['ms_planned_mean']:.0f}, "
                  f"{row['ms_planned_max']:.0f} | {row['queries_mean']:.0f} | {row['stretch']:.2f} |")


if __name__ == "__main__":
    main()
