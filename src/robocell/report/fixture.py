"""A small, self-made example cell and plan (plan.json layout of docs/contracts.md).

Used by the tests of the report and the viewer, and handy in a notebook:

    from robocell.report.fixture import example_station, example_plan
    station = example_station()
    plan = example_plan(station)          # a dict with the plan.json layout
    write_report(plan, "out", station=station)

How it is made (deliberately simple, *not* the optimizer): three schematic arms around a part
(robocell.report.arm), five welds each at configurations drawn at random, motions as straight
joint-space moves, collisions between segment pairs from capsule distances, zones as bounding
boxes of colliding cells, orders of the zones from a first-come-first-served simulation with
nominal times, and the schedule from the same simulation with those orders fixed. One
synchronization point per zone. Robustness: Monte Carlo over perturbed motion times, fixed order
vs FIFO.
"""
from __future__ import annotations

import numpy as np

from robocell.report.arm import schematic_capsules, schematic_points, segment_distance

EXAMPLE_NAME = "robocell-example-3r"   # the default; others: robocell-example-<n>r[-seed<k>]
EXAMPLE_PREFIX = "robocell-example-"
CLEARANCE = 0.03        # m, required distance between two robots' capsules
DELAY_PER_POINT = 0.2   # s, stop + restart + PLC communication at a synchronization point


def _pose(x, y, z, yaw=0.0):
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = (x, y, z)
    return T


def example_station(num_robots: int = 3, seed: int = 0, tasks_per_robot: int = 5):
    """A Station: `num_robots` (2 or 3) schematic arms around a part on two fixtures, with
    `tasks_per_robot` welds each, at TCP positions the schematic arm reaches."""
    from robocell.station.model import RobotSetup, Shape, Station, Task, Tool

    rng = np.random.default_rng(seed)
    bases = [("R1", _pose(-0.55, -1.45, 0, np.pi / 2)), ("R2", _pose(0.55, -1.45, 0, np.pi / 2)),
             ("R3", _pose(0.0, 1.2, 0, -np.pi / 2))][:num_robots]
    tool = Tool("stud_gun", _pose(0, 0, 0.25))
    robots, tasks = [], []
    for name, T in bases:
        home = np.array([0.0, -0.3, 0.2, 0.0, np.pi / 2 + 0.1, 0.0])
        robots.append(RobotSetup(
            name=name, model="schematic_opw", T_world_base=T, tool=tool,
            q_min=np.full(6, -np.pi), q_max=np.full(6, np.pi), qd_max=np.full(6, 2.0),
            qdd_max=np.full(6, 8.0), q_home=home))
    configs = {}
    for setup in robots:
        for k in range(tasks_per_robot):
            q2 = rng.uniform(0.35, 0.95)
            q3 = rng.uniform(-0.45, 0.05)
            q = np.array([rng.uniform(-0.75, 0.75), q2, q3, 0.0, np.pi / 2 - q2 - q3, 0.0])
            name = f"S{len(tasks) + 1:02d}"
            configs[name] = q
            T = np.eye(4)
            T[:3, 3] = schematic_points(q, setup.T_world_base)[-1]
            T[:3, :3] = np.diag([1.0, -1.0, -1.0])      # approach straight down
            tasks.append(Task(name=name, T_world_task=T,
                              process_time={"*": float(np.round(rng.uniform(0.8, 1.6), 2))},
                              allowed_robots=(setup.name,), group=setup.name))
    env = (
        Shape("floor", "box", _pose(0, 0, -0.01), size=(5.0, 4.5, 0.02), role="floor"),
        Shape("car_floor", "box", _pose(0, 0, 0.42), size=(3.2, 1.3, 0.06), role="part"),
        Shape("fixture_front", "box", _pose(-1.2, 0, 0.19), size=(0.3, 1.1, 0.38), role="fixture"),
        Shape("fixture_rear", "box", _pose(1.2, 0, 0.19), size=(0.3, 1.1, 0.38), role="fixture"),
        Shape("clamp", "cylinder", _pose(0, 0.75, 0.3), radius=0.06, length=0.6, role="clamp"),
    )
    name = f"{EXAMPLE_PREFIX}{num_robots}r" + (f"-seed{seed}" if seed else "")
    station = Station(name=name, robots=tuple(robots), environment=env, tasks=tuple(tasks),
                      description="Example cell made by robocell.report.fixture (schematic arms)",
                      source=f"builtin:{name}")
    # the joint configurations of the welds travel with the station (example_plan needs them; a
    # real plan gets them from task planning)
    object.__setattr__(station, "_example_configs", configs)
    return station


# ---------------------------------------------------------------------------------------------
# Execution simulation (zones protected by interlocks), used for the schedule and for robustness.

def simulate(durations: dict[str, list[float]], zones: list[dict], orders: list[str] | None = None,
             delay: float = 0.0):
    """Run the robots' segment sequences with every zone used by one robot at a time.

    `zones`: dicts with a, a_segments [first, last], b, b_segments. `orders`: the robot that
    enters each zone first (fixed-order policy; the other robot waits for it to leave), or None for
    first-come-first-served (FIFO). `delay`: time lost at each interlock where a robot has to
    check a signal (fixed order: always before the zones it enters second; FIFO: when it waits).
    Returns (starts per robot, the robot that entered each zone first), or None on a deadlock."""
    names = list(durations)
    entering = {r: {} for r in names}          # robot -> segment -> [zone]
    leaving = {r: {} for r in names}
    for zi, z in enumerate(zones):
        for side in ("a", "b"):
            r, (f, l) = z[side], z[side + "_segments"]
            entering[r].setdefault(f, []).append(zi)
            leaving[r].setdefault(l, []).append(zi)
    k = {r: 0 for r in names}
    ready = {r: 0.0 for r in names}
    starts = {r: [] for r in names}
    holder, release, first = {}, {}, {}
    while True:
        best = None
        for r in names:
            if k[r] >= len(durations[r]):
                continue
            t, blocked, checks = ready[r], False, False
            for zi in entering[r].get(k[r], []):
                z = zones[zi]
                other = z["b"] if z["a"] == r else z["a"]
                must_follow = orders is not None and orders[zi] == other
                checks = checks or must_follow
                if holder.get(zi) == other or (must_follow and zi not in first):
                    if holder.get(zi) == other and zi in release:
                        t = max(t, release[zi])
                    else:
                        blocked = True
            if blocked:
                continue
            if orders is not None and checks:
                t += delay
            elif orders is None and t > ready[r]:
                t += delay
            if best is None or t < best[0]:
                best = (t, r)
        if best is None:
            if all(k[r] >= len(durations[r]) for r in names):
                return starts, [first.get(zi) for zi in range(len(zones))]
            return None                                 # every remaining robot blocked: deadlock
        t, r = best
        seg = k[r]
        for zi in entering[r].get(seg, []):
            holder[zi] = r
            release.pop(zi, None)
            first.setdefault(zi, r)
        for zi in leaving[r].get(seg, []):
            release[zi] = t + durations[r][seg]
        starts[r].append(t)
        ready[r] = t + durations[r][seg]
        k[r] += 1


def _components(mask: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Bounding boxes (i0, i1, j0, j1) of 4-connected True regions of a 2D mask."""
    seen = np.zeros_like(mask, dtype=bool)
    boxes = []
    for i, j in zip(*np.nonzero(mask)):
        if seen[i, j]:
            continue
        stack, cells = [(i, j)], []
        seen[i, j] = True
        while stack:
            a, b = stack.pop()
            cells.append((a, b))
            for da, db in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                x, y = a + da, b + db
                if 0 <= x < mask.shape[0] and 0 <= y < mask.shape[1] and mask[x, y] and not seen[x, y]:
                    seen[x, y] = True
                    stack.append((x, y))
        c = np.array(cells)
        boxes.append((int(c[:, 0].min()), int(c[:, 0].max()), int(c[:, 1].min()), int(c[:, 1].max())))
    return boxes


def example_plan(station=None, seed: int = 0, robustness_runs: int = 200) -> dict:
    """A plan dict (plan.json layout) for `station` (default: example_station())."""
    station = station if station is not None else example_station(seed=seed)
    configs = getattr(station, "_example_configs")
    rng = np.random.default_rng(seed + 1)
    names = list(station.robot_names)
    segs = {}
    for setup in station.robots:
        qs = [setup.q_home] + [configs[t.name] for t in station.tasks if t.allowed_robots == (setup.name,)]
        tasks = [t for t in station.tasks if t.allowed_robots == (setup.name,)]
        out = []
        for k, task in enumerate(tasks):
            q0, q1 = qs[k], qs[k + 1]
            dur = float(np.max(np.abs(q1 - q0) / setup.qd_max)) + 0.3
            out.append(dict(kind="motion", task=None, duration=round(dur, 3), q_start=q0, q_end=q1))
            out.append(dict(kind="process", task=task.name, duration=task.time_for(setup.name),
                            q_start=q1, q_end=q1))
        q0, q1 = qs[-1], setup.q_home
        out.append(dict(kind="motion", task=None, duration=round(float(np.max(np.abs(q1 - q0) / 2.0)) + 0.3, 3),
                        q_start=q0, q_end=q1))
        segs[setup.name] = out

    # capsules along each segment (a few samples for motions)
    def samples(r, s):
        n = 1 if s["kind"] == "process" else 7
        T = station.robot(r).T_world_base
        caps = [schematic_capsules(s["q_start"] + (s["q_end"] - s["q_start"]) * u, T)
                for u in np.linspace(0, 1, n)]
        a = np.concatenate([c[0] for c in caps])
        b = np.concatenate([c[1] for c in caps])
        rad = np.concatenate([c[2] for c in caps])
        return a, b, rad
    caps = {r: [samples(r, s) for s in segs[r]] for r in names}

    pairs, zones = [], []
    num_pairs = 0
    for ia in range(len(names)):
        for ib in range(ia + 1, len(names)):
            ra, rb = names[ia], names[ib]
            na, nb = len(segs[ra]), len(segs[rb])
            mask = np.zeros((na, nb), dtype=bool)
            for i in range(na):
                a0, a1, r_a = caps[ra][i]
                for j in range(nb):
                    b0, b1, r_b = caps[rb][j]
                    d = segment_distance(a0, a1, b0, b1) - r_a[:, None] - r_b[None, :]
                    mask[i, j] = d.min() < CLEARANCE
            num_pairs += na * nb
            pairs.append({"a": ra, "b": rb,
                          "cells": [[i, j, bool(mask[i, j])] for i in range(na) for j in range(nb)]})
            for i0, i1, j0, j1 in _components(mask):
                zones.append({"a": ra, "a_segments": [i0, i1], "b": rb, "b_segments": [j0, j1]})

    durations = {r: [s["duration"] for s in segs[r]] for r in names}
    _, orders = simulate(durations, zones)                       # FIFO with nominal times
    schedule, _ = simulate(durations, zones, orders)            # fixed order, no sync delays
    executed, _ = simulate(durations, zones, orders, DELAY_PER_POINT)
    for z, first in zip(zones, orders):
        z["first"] = first

    def makespan(starts):
        return max(starts[r][-1] + durations[r][-1] for r in names)

    sync_points = []
    sync_by_robot = {r: [] for r in names}
    for zi, z in enumerate(zones):
        first = z["first"]
        second = z["b"] if first == z["a"] else z["a"]
        f_side, s_side = ("a", "b") if first == z["a"] else ("b", "a")
        sig = f"SIG{zi + 1:02d}"
        after, before = z[f_side + "_segments"][1], z[s_side + "_segments"][0]
        sync_points.append({"signal": sig, "set_by": first, "after_segment": after,
                            "waited_by": second, "before_segment": before, "zones": [zi]})
        sync_by_robot[first].append({"kind": "signal", "segment": after, "signal": sig})
        sync_by_robot[second].append({"kind": "wait", "segment": before, "signal": sig})

    robots = []
    for setup in station.robots:
        r = setup.name
        st = executed[r]
        seg_rows, tasks, waits, traj = [], [], [], []
        t_prev = 0.0
        for k, (s, t0) in enumerate(zip(segs[r], st)):
            if t0 - t_prev > 1e-9:
                waits.append({"before_segment": k, "start": round(t_prev, 4), "duration": round(t0 - t_prev, 4)})
                traj.append([t_prev, *s["q_start"]])
            seg_rows.append({"index": k, "kind": s["kind"], "task": s["task"], "start": round(t0, 4),
                             "duration": s["duration"], "q_start": list(map(float, s["q_start"])),
                             "q_end": list(map(float, s["q_end"]))})
            if s["kind"] == "process":
                tasks.append({"name": s["task"], "config": list(map(float, s["q_start"])), "segment": k,
                              "start": round(t0, 4), "process_time": s["duration"]})
            n = max(2, int(np.ceil(s["duration"] / 0.1)) + 1) if s["kind"] == "motion" else 2
            for u in np.linspace(0, 1, n):
                if traj and abs(traj[-1][0] - (t0 + u * s["duration"])) < 1e-9:
                    continue
                traj.append([t0 + u * s["duration"], *(s["q_start"] + (s["q_end"] - s["q_start"]) * u)])
            t_prev = t0 + s["duration"]
        robots.append({"name": r, "model": setup.model, "home": list(map(float, setup.q_home)),
                       "tasks": tasks, "segments": seg_rows,
                       "trajectory": _strictly_increasing([[round(float(x), 5) for x in row] for row in traj]),
                       "waits": waits, "sync": sorted(sync_by_robot[r], key=lambda e: e["segment"])})

    policies = {}
    for policy, ords in (("fixed_order", orders), ("fifo", None)):
        times, deadlocks = [], 0
        for _ in range(robustness_runs):
            d = {r: [x * (1 + rng.uniform(-0.1, 0.1)) if segs[r][i]["kind"] == "motion" else x
                     for i, x in enumerate(durations[r])] for r in names}
            res = simulate(d, zones, ords, DELAY_PER_POINT)
            if res is None:
                deadlocks += 1
            else:
                times.append(round(max(res[0][r][-1] + d[r][-1] for r in names), 4))
        policies[policy] = {"cycle_times": times, "collisions": 0, "deadlocks": deadlocks}

    busy = max(sum(durations[r]) for r in names)
    return {
        "robocell_version": "0.1.0",
        "station": station.name,
        "status": "feasible",
        "cycle_time": round(makespan(executed), 4),
        "schedule_makespan": round(makespan(schedule), 4),
        "lower_bound": round(busy, 4),
        "baseline": {"cycle_time": round(busy + _serial_baseline(durations, zones), 4),
                     "method": "zones given in robot-list order (example baseline)"},
        "robots": robots,
        "zones": zones,
        "sync_points": sync_points,
        "sync": {"num_points": len(sync_points), "num_zones": len(zones), "method": "one per zone",
                 "exact_num_points": None, "delay_per_point": DELAY_PER_POINT},
        "robustness": {"perturbation": 0.1, "runs": robustness_runs, "seed": seed, "policies": policies},
        "coordination": {"pairs": pairs, "num_segment_pairs": num_pairs, "num_checked": num_pairs,
                         "iterations": 1},
        "stages": [{"name": "example taskplan", "seconds": 0.01, "status": "ok"},
                   {"name": "example zones", "seconds": 0.2, "status": "ok"},
                   {"name": "example schedule", "seconds": 0.01, "status": "ok"}],
        "counts": {"tasks": len(station.tasks), "zones": len(zones), "sync_points": len(sync_points)},
    }


def _serial_baseline(durations, zones) -> float:
    """Extra time of a naive baseline over the busiest robot: every zone given to the robot that
    comes first in the robot list (a fixed, unoptimized order)."""
    names = list(durations)
    orders = [z["a"] if names.index(z["a"]) < names.index(z["b"]) else z["b"] for z in zones]
    res = simulate(durations, zones, orders, DELAY_PER_POINT)
    busy = max(sum(d) for d in durations.values())
    if res is None:
        return busy
    return max(res[0][r][-1] + durations[r][-1] for r in names) - busy


def _strictly_increasing(rows: list[list[float]]) -> list[list[float]]:
    """Drop rows whose time does not increase (duplicates after rounding)."""
    out = []
    for row in rows:
        if not out or row[0] > out[-1][0]:
            out.append(row)
    return out


def example_station_from_name(name: str):
    """The example station a plan names (robocell-example-<n>r[-seed<k>]), or None."""
    import re
    m = re.fullmatch(r"robocell-example-(\d)r(?:-seed(\d+))?", name)
    if not m:
        return None
    return example_station(num_robots=int(m.group(1)), seed=int(m.group(2) or 0))
