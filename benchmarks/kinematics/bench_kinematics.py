"""Timings of the kinematics hot paths (one core). Run: .venv/bin/python benchmarks/kinematics/bench_kinematics.py

Prints microseconds per call for fk, link_poses, capsules_world, ik, motion_bound, Pinocchio FK,
and per configuration for the batch versions. Results recorded in docs/robots.md.
"""
import time

import numpy as np
import pinocchio as pin

from robocell.kinematics import build_robot_model
from robocell.robots import catalog
from robocell.station.model import Shape, Tool


def per_call(f, n):
    f()
    t = time.perf_counter()
    for _ in range(n):
        f()
    return (time.perf_counter() - t) / n * 1e6


def main(name="abb_irb2400"):
    T = np.eye(4)
    T[2, 3] = 0.2
    tool = Tool("gun", T, (Shape("gun", "cylinder", np.eye(4), radius=0.04, length=0.2),))
    m = build_robot_model(catalog.default_setup(name, tool=tool))
    d = m.create_data()
    rng = np.random.default_rng(0)
    q = rng.uniform(m.q_min, m.q_max)
    Tq = m.fk(q, d)
    Q = rng.uniform(m.q_min, m.q_max, (10000, 6))
    n = 20000
    rows = [
        ("fk", per_call(lambda: m.fk(q, d), n)),
        ("link_poses", per_call(lambda: m.link_poses(q, d), n)),
        ("capsules_world", per_call(lambda: m.capsules_world(q, d), n)),
        ("motion_bound", per_call(lambda: m.motion_bound(q, Q[0]), n)),
        ("ik (all branches, verified)", per_call(lambda: m.ik(Tq, data=d), 2000)),
        ("ik_branches (py-opw only)", per_call(lambda: m.ik_branches(Tq), 5000)),
        ("pinocchio framesForwardKinematics",
         per_call(lambda: pin.framesForwardKinematics(m.pin_model, d.pin_data, q), n)),
        ("jacobian (pinocchio)", per_call(lambda: m.jacobian(q, d), n)),
    ]
    t = time.perf_counter()
    m.link_poses_batch(Q)
    rows.append(("link_poses_batch, per config (10000)", (time.perf_counter() - t) / len(Q) * 1e6))
    t = time.perf_counter()
    m.capsules_world_batch(Q)
    rows.append(("capsules_world_batch, per config (10000)",
                 (time.perf_counter() - t) / len(Q) * 1e6))
    Ts = m.fk_batch(Q[:2000])
    m.ik_many(Ts[:2])
    t = time.perf_counter()
    m.ik_many(Ts)
    rows.append(("ik_many, per pose (2000)", (time.perf_counter() - t) / len(Ts) * 1e6))
    print(f"{name}, {len(m.capsules)} capsules")
    for k, v in rows:
        print(f"  {k:42s} {v:8.2f} us")


if __name__ == "__main__":
    main()
