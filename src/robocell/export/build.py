"""Build the per-robot part of plan.json from segments and a SyncPlan.

    robot_entry(name, segments, sync_plan, *, model="", home=None, dt=0.05) -> dict

``segments``: the robot's program in order, dicts with ``kind`` ("motion" | "process"),
``duration`` (s), ``q_start``, ``q_end`` (rad), optional ``task`` (process segments), optional
``waypoints`` (intermediate configurations of a non-straight motion) and optional ``path``: rows
``[t, q1..qn]`` with ``t`` from 0 to ``duration`` (the timed motion, e.g. ``Motion.sample(dt)``
stacked); without ``path`` a motion is interpolated linearly through its waypoints.
Start times come from ``sync_plan.starts`` (the executed, delayed program), so ``waits``,
``trajectory`` and ``sync`` are mutually consistent.
"""
from __future__ import annotations

import numpy as np


def _linear_path(seg, dt):
    pts = [np.asarray(seg["q_start"], float)]
    pts += [np.asarray(w, float) for w in seg.get("waypoints") or []]
    pts.append(np.asarray(seg["q_end"], float))
    pts = np.array(pts)
    dist = np.abs(np.diff(pts, axis=0)).max(axis=1)
    total = dist.sum()
    T = float(seg["duration"])
    knots = np.concatenate([[0.0], np.cumsum(dist) / total * T]) if total > 0 else \
        np.linspace(0.0, T, len(pts))
    n = max(2, int(np.ceil(T / dt)) + 1)
    t = np.union1d(np.linspace(0.0, T, n), knots)
    q = np.stack([np.interp(t, knots, pts[:, j]) for j in range(pts.shape[1])], axis=1)
    return np.column_stack([t, q])


def robot_entry(name, segments, sync_plan, *, model: str = "", home=None, dt: float = 0.05) -> dict:
    """plan.json ``robots[]`` entry: tasks, segments with executed starts, trajectory, waits, sync."""
    starts = sync_plan.starts[name]
    if len(starts) != len(segments):
        raise ValueError(f"robot {name}: {len(segments)} segments but {len(starts)} start times")
    segs, tasks, rows = [], [], []
    prev_end = 0.0
    for k, (seg, t0) in enumerate(zip(segments, starts)):
        q0 = [float(x) for x in seg["q_start"]]
        q1 = [float(x) for x in seg["q_end"]]
        entry = {"index": k, "kind": seg["kind"], "task": seg.get("task"), "start": float(t0),
                 "duration": float(seg["duration"]), "q_start": q0, "q_end": q1}
        if seg.get("waypoints"):
            entry["waypoints"] = [[float(x) for x in w] for w in seg["waypoints"]]
        segs.append(entry)
        if seg["kind"] == "process":
            tasks.append({"name": seg.get("task"), "config": q0, "segment": k, "start": float(t0),
                          "process_time": float(seg["duration"])})
        if t0 - prev_end > 1e-9 or not rows:
            rows.append([prev_end, *q0])            # standing still while waiting
        if seg["kind"] == "process":
            path = np.array([[0.0, *q0], [float(seg["duration"]), *q0]])
        elif seg.get("path") is not None:
            path = np.asarray(seg["path"], float)
        else:
            path = _linear_path(seg, dt)
        for row in path:
            t = float(t0 + row[0])
            if rows and abs(rows[-1][0] - t) < 1e-12:
                rows[-1] = [t, *map(float, row[1:])]
            else:
                rows.append([t, *map(float, row[1:])])
        prev_end = float(t0 + seg["duration"])
    out = {"name": name, "model": model,
           "home": [float(x) for x in (home if home is not None else segments[0]["q_start"])],
           "tasks": tasks, "segments": segs, "trajectory": rows,
           "waits": sync_plan.waits(name, [s["duration"] for s in segments]),
           "sync": sync_plan.robot_sync(name)}
    return out
