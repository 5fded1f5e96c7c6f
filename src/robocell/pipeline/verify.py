"""`verify(station, plan)`: an independent check of a plan.

It shares nothing with the optimizer's code path but the station model and the geometry layer
(robot models, distance queries, motion bounds). It replays every robot's trajectory on one time
line (linear interpolation in joint space between the rows of `trajectory`) and checks:

- clearance robot-robot and robot-environment, *certified between samples*: on a time interval
  where the distance at the midpoint exceeds the required clearance by more than the sum of the
  certified motion bounds of the robots over half the interval, no point can have come closer;
  otherwise the interval is bisected (down to `min_dt` seconds); an interval whose certified
  lower bound stays more than `tol` (m) below the clearance is a violation;
- every task done exactly once, by an allowed robot, at the task frame (tool z on the approach
  axis, TCP on the task point), held still for its process time;
- precedences between tasks (end of `before` <= start of `after`; same/different robot);
- joint limits and joint speeds between trajectory rows;
- interlocks: every wait is for a signal that some robot sets; the event graph (program order +
  signals) has no cycle (no deadlock); every zone's order is implied by it (so the order holds
  whatever the timing); the schedule's times respect the signals;
- the headline figures (what `robocell report` and the summary show) are recomputed from the
  segments, trajectories and signals: `cycle_time` (the latest end of any robot's program, which
  its trajectory must reach too), `schedule_makespan` (at least the earliest schedule under the
  program order and the signals without delays, and equal to it when the coordination is
  optimal), `lower_bound` (the best of the recorded `bounds`, and not above the cycle time), `counts` and `sync` (tasks, robots, zones,
  synchronization points), tasks' and waits' times (those of their segments), the segments on the
  trajectory, the robustness statistics (from the recorded cycle times).

Returns a list of violations (strings); empty means the plan is verified.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robocell.station.model import Station


@dataclass
class VerifyReport:
    violations: list[str] = field(default_factory=list)
    num_distance_queries: int = 0
    checks: dict[str, int] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.violations

    def add(self, msg: str) -> None:
        if len(self.violations) < 200:
            self.violations.append(msg)


class _Traj:
    """Piecewise-linear joint trajectory of one robot, held at its ends."""

    def __init__(self, rows):
        a = np.asarray(rows, dtype=float)
        if a.ndim != 2 or a.shape[0] < 1:
            raise ValueError("empty trajectory")
        self.t = a[:, 0]
        self.q = a[:, 1:]

    def at(self, t: float) -> np.ndarray:
        t_arr, q = self.t, self.q
        if t <= t_arr[0]:
            return q[0]
        if t >= t_arr[-1]:
            return q[-1]
        k = int(np.searchsorted(t_arr, t, side="right")) - 1
        k = min(max(k, 0), len(t_arr) - 2)
        dt = t_arr[k + 1] - t_arr[k]
        w = 0.0 if dt <= 0 else (t - t_arr[k]) / dt
        return q[k] + w * (q[k + 1] - q[k])


def verify(station: Station, plan: dict, *, models=None, world=None, min_dt: float = 1e-5,
           tol: float = 1e-3,
           pos_tol: float = 1e-4, ang_tol: float = 1e-3, speed_tol: float = 1.02) -> VerifyReport:
    from robocell.geometry import CollisionWorld
    from robocell.kinematics import build_robot_model

    rep = VerifyReport()
    made_for = str(plan.get("station", ""))
    known = {station.name, str(station.source or "").removeprefix("builtin:")}
    if made_for and made_for not in known and not made_for.endswith(Path(str(station.source)).name):
        rep.add(f"the plan was made for station {made_for!r}, not {station.name!r}")
    robots_plan = {r["name"]: r for r in plan.get("robots", [])}
    for name in robots_plan:
        if name not in station.robot_names:
            rep.add(f"plan robot {name!r} is not in the station")
    if rep.violations:
        return rep
    if models is None:
        models = {r.name: build_robot_model(r) for r in station.robots}
    if world is None:
        world = CollisionWorld(station, models)
    data = world.create_data()
    trajs = {}
    for name, r in robots_plan.items():
        try:
            trajs[name] = _Traj(r["trajectory"])
        except (ValueError, KeyError):
            rep.add(f"{name}: no trajectory")
    if rep.violations:
        return rep

    _check_headlines(rep, plan, trajs)
    _check_limits(rep, models, trajs, speed_tol)
    _check_tasks(rep, station, models, robots_plan, trajs, pos_tol, ang_tol)
    _check_interlocks(rep, plan)
    _check_clearance(rep, station, models, world, data, trajs, min_dt, tol)
    return rep


# ---------------------------------------------------------------------------------------------

HEADLINE_TOL = 1e-4     # s: plan.json rounds times to 1 us, trajectories to 1 ns


def _num(x):
    """A finite float, or None (a missing or non-numeric value)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return None
    x = float(x)
    return x if np.isfinite(x) else None


def _differs(a, b, tol=HEADLINE_TOL) -> bool:
    return not abs(a - b) <= tol


def _earliest_makespan(robots: dict, sync_points: list) -> float | None:
    """Makespan of the earliest schedule under program order and the signals, no delays: the
    longest path through the segment durations (None when the signals form a cycle)."""
    durs = {n: [float(s["duration"]) for s in r.get("segments", [])] for n, r in robots.items()}
    preds: dict[tuple, list] = {}
    for sp in sync_points:
        a, ka, b, kb = sp.get("set_by"), sp.get("after_segment"), sp.get("waited_by"), sp.get("before_segment")
        if a in durs and b in durs and isinstance(ka, int) and isinstance(kb, int) \
                and 0 <= ka < len(durs[a]) and 0 <= kb < len(durs[b]):
            preds.setdefault((b, kb), []).append((a, ka))
    start: dict[tuple, float] = {}
    state: dict[tuple, int] = {}

    def visit(node):         # iterative DFS: start(node) = max(end of predecessors)
        stack = [node]
        while stack:
            u = stack[-1]
            if u in start:
                stack.pop()
                continue
            r, k = u
            deps = ([(r, k - 1)] if k > 0 else []) + preds.get(u, [])
            todo = [d for d in deps if d not in start]
            if todo:
                if state.get(u) == 1:
                    return False
                state[u] = 1
                for d in todo:
                    if state.get(d) == 1:
                        return False
                    stack.append(d)
                continue
            start[u] = max((start[d] + durs[d[0]][d[1]] for d in deps), default=0.0)
            state[u] = 2
            stack.pop()
        return True

    end = 0.0
    for n, d in durs.items():
        if d:
            if not visit((n, len(d) - 1)):
                return None
            end = max(end, start[(n, len(d) - 1)] + d[-1])
    return end


def check_headlines(plan: dict) -> list[str]:
    """The headline checks alone (no station, no geometry): the violations, [] when the figures
    are those of the programs. Used by the report for its banner."""
    rep = VerifyReport()
    trajs = {}
    for r in plan.get("robots", []):
        try:
            trajs[r["name"]] = _Traj(r["trajectory"])
        except (ValueError, KeyError, TypeError):
            rep.add(f"{r.get('name')}: no trajectory")
    _check_headlines(rep, plan, trajs)
    return rep.violations


def _check_headlines(rep, plan, trajs):
    """The figures a reader sees first, recomputed from the programs (see the module docstring)."""
    robots = {r["name"]: r for r in plan.get("robots", [])}
    ends = {}
    for name, r in robots.items():
        segs = r.get("segments", [])
        if not segs:
            rep.add(f"{name}: no segments")
            continue
        try:
            ends[name] = max(float(s["start"]) + float(s["duration"]) for s in segs)
        except (KeyError, TypeError, ValueError):
            rep.add(f"{name}: a segment without a numeric start or duration")
            continue
        tr = trajs.get(name)
        if tr is not None and _differs(float(tr.t[-1]), ends[name], 1e-3):
            rep.add(f"{name}: the trajectory ends at {tr.t[-1]:.4f} s, the program at "
                    f"{ends[name]:.4f} s")
        if tr is not None:
            for s in segs:
                for t, key in ((float(s["start"]), "q_start"), (float(s["start"]) + float(s["duration"]), "q_end")):
                    q = s.get(key)
                    if q is not None and np.abs(tr.at(t) - np.asarray(q, dtype=float)).max() > 1e-5:
                        rep.add(f"{name}: segment {s.get('index')} is not on the trajectory "
                                f"({key} at t={t:.3f} s)")
                        break
                else:
                    continue
                break
        by_index = {s.get("index"): s for s in segs}
        for t in r.get("tasks", []):
            s = by_index.get(t.get("segment"))
            if s is None:
                continue
            if _num(t.get("start")) is None or _differs(float(t["start"]), float(s["start"])):
                rep.add(f"task {t.get('name')!r}: start {t.get('start')} is not that of its "
                        f"segment {s.get('index')} ({s['start']})")
            pt = t.get("process_time")
            if pt is not None and (_num(pt) is None or _differs(float(pt), float(s["duration"]))):
                rep.add(f"task {t.get('name')!r}: process time {pt} is not the duration of its "
                        f"segment {s.get('index')} ({s['duration']})")
        prev_end = 0.0
        gaps = {}
        for k, s in enumerate(segs):
            if float(s["start"]) > prev_end + 1e-6:
                gaps[k] = float(s["start"]) - prev_end
            prev_end = float(s["start"]) + float(s["duration"])
        for w in r.get("waits", []):
            k = w.get("before_segment")
            d = _num(w.get("duration"))
            if d is None or k not in gaps or _differs(d, gaps[k], 1e-3):
                rep.add(f"{name}: wait before segment {k} of {w.get('duration')} s is not in the "
                        f"program (gap {gaps.get(k, 0.0):.4f} s)")
    if not ends:
        return
    cycle = max(ends.values())
    ct = _num(plan.get("cycle_time"))
    if ct is None or _differs(ct, cycle):
        rep.add(f"cycle_time {plan.get('cycle_time')} is not the end of the programs "
                f"({cycle:.6f} s)")
    ms = _num(plan.get("schedule_makespan"))
    if "schedule_makespan" in plan:
        earliest = _earliest_makespan(robots, plan.get("sync_points", []))
        if ms is None:
            rep.add(f"schedule_makespan {plan.get('schedule_makespan')!r} is not a number")
        elif earliest is not None and ms < earliest - HEADLINE_TOL:
            rep.add(f"schedule_makespan {ms} is below {earliest:.6f} s, the earliest schedule under "
                    f"the program order and the signals (without delays)")
        elif earliest is not None and plan.get("status") == "optimal" \
                and ms > earliest * (1 + 1e-4) + HEADLINE_TOL:
            # that schedule keeps every zone order, so an optimal coordination is no longer
            rep.add(f"schedule_makespan {ms} is above {earliest:.6f} s, the earliest schedule under "
                    f"the program order and the signals, which an optimal coordination cannot exceed")
    lb = _num(plan.get("lower_bound"))
    if plan.get("lower_bound") is not None:
        if lb is None:
            rep.add(f"lower_bound {plan.get('lower_bound')!r} is not a number")
        else:
            if lb > cycle + HEADLINE_TOL:
                rep.add(f"lower_bound {lb} is above the plan's own cycle time ({cycle:.6f} s)")
            bounds = plan.get("bounds")
            if isinstance(bounds, dict):
                recorded = {k: _num(v) for k, v in bounds.items() if k.startswith("routing_")
                            and k not in ("routing_objective", "routing_status")}
                recorded = {k: v for k, v in recorded.items() if v is not None}
                best = max(recorded.values()) if recorded else _num(bounds.get("routing"))
                if best is not None and _differs(lb, best):
                    rep.add(f"lower_bound {lb} is not the best recorded bound ({best} = max of "
                            f"{', '.join(sorted(recorded)) or 'routing'})")
                if _num(bounds.get("routing")) is not None and _differs(lb, float(bounds["routing"])):
                    rep.add(f"lower_bound {lb} differs from bounds.routing {bounds['routing']}")
            if "above_lower_bound" in plan:
                from robocell.result import above_bound
                above, recorded_above = above_bound(cycle, lb), _num(plan.get("above_lower_bound"))
                if (above is None) != (recorded_above is None) or (
                        above is not None and abs(above - recorded_above) > 1e-4):
                    rep.add(f"above_lower_bound {plan.get('above_lower_bound')!r} is not "
                            f"(cycle_time - lower_bound) / lower_bound = "
                            f"{'none' if above is None else f'{above:.6f}'}")
    num_tasks = sum(len(r.get("tasks", [])) for r in robots.values())
    actual = {"tasks": num_tasks, "robots": len(robots), "zones": len(plan.get("zones", [])),
              "sync_points": len(plan.get("sync_points", []))}
    for key, value in (plan.get("counts") or {}).items():
        if key in actual and value != actual[key]:
            rep.add(f"counts.{key} is {value!r}, the plan has {actual[key]}")
    sync = plan.get("sync") or {}
    for key, what in (("num_points", "sync_points"), ("num_zones", "zones")):
        if key in sync and sync[key] != actual[what]:
            rep.add(f"sync.{key} is {sync[key]!r}, the plan has {actual[what]}")
    for pname, pol in ((plan.get("robustness") or {}).get("policies") or {}).items():
        times = [x for x in pol.get("cycle_times") or [] if x is not None]
        st = pol.get("stats") or {}
        if not times:
            continue
        arr = np.asarray(times, dtype=float)
        nulls = sum(1 for x in pol.get("cycle_times") or [] if x is None)
        if "deadlocks" in pol and pol["deadlocks"] != nulls:
            rep.add(f"robustness.policies.{pname}.deadlocks is {pol['deadlocks']!r}, the recorded "
                    f"cycle times have {nulls} deadlocked runs")
        for key, val in (("mean", arr.mean()), ("min", arr.min()), ("max", arr.max()),
                         ("finished", len(times))):
            v = _num(st.get(key))
            if key in st and (v is None or _differs(v, float(val), 1e-5 * max(1.0, abs(val)))):
                rep.add(f"robustness.policies.{pname}.stats.{key} is {st.get(key)!r}, the recorded "
                        f"cycle times give {val:.6g}")


def _check_limits(rep, models, trajs, speed_tol):
    for name, tr in trajs.items():
        m = models[name]
        lo = m.q_min - 1e-9
        hi = m.q_max + 1e-9
        bad = np.where((tr.q < lo) | (tr.q > hi))
        if bad[0].size:
            i, j = bad[0][0], bad[1][0]
            rep.add(f"{name}: joint {j + 1} = {tr.q[i, j]:.4f} rad at t={tr.t[i]:.3f} s outside "
                    f"[{m.q_min[j]:.4f}, {m.q_max[j]:.4f}]")
        dt = np.diff(tr.t)
        if np.any(dt < -1e-12):
            rep.add(f"{name}: trajectory times decrease")
            continue
        moving = dt > 1e-9
        if np.any(moving):
            v = np.abs(np.diff(tr.q, axis=0)[moving]) / dt[moving, None]
            over = v > m.qd_max * speed_tol
            if np.any(over):
                i, j = np.argwhere(over)[0]
                rep.add(f"{name}: joint {j + 1} speed {v[i, j]:.3f} rad/s exceeds "
                        f"{m.qd_max[j]:.3f} rad/s")
        jumps = (~moving) & (np.abs(np.diff(tr.q, axis=0)).max(axis=1) > 1e-9)
        if np.any(jumps):
            rep.add(f"{name}: configuration jumps without time between rows")
        rep.checks["limit_rows"] = rep.checks.get("limit_rows", 0) + len(tr.t)


def _rot_about_z_ok(T_tcp, T_task, ang_tol):
    """TCP z axis on the task approach axis (rotation about z is the task's freedom)."""
    return float(np.dot(T_tcp[:3, 2], T_task[:3, 2])) >= np.cos(ang_tol)


def _check_tasks(rep, station, models, robots_plan, trajs, pos_tol, ang_tol):
    done: dict[str, list] = {}
    for name, r in robots_plan.items():
        for t in r.get("tasks", []):
            done.setdefault(t["name"], []).append((name, t))
    for task in station.tasks:
        entries = done.get(task.name, [])
        if len(entries) != 1:
            rep.add(f"task {task.name!r} done {len(entries)} times (expected once)")
            continue
        robot, t = entries[0]
        if robot not in station.allowed(task):
            rep.add(f"task {task.name!r} done by {robot!r}, not an allowed robot")
            continue
        q = np.asarray(t["config"], dtype=float)
        T = models[robot].fk(q)
        if task.kind == "inspect" and task.standoff > 0:
            # camera: the feature must lie on the view axis at the stand-off distance
            feature = task.T_world_task[:3, 3] + task.standoff * task.T_world_task[:3, 2]
            on_axis = T[:3, 3] + task.standoff * T[:3, 2]
            if np.linalg.norm(on_axis - feature) > max(pos_tol, 1e-3):
                rep.add(f"task {task.name!r}: camera does not look at the feature "
                        f"({np.linalg.norm(on_axis - feature):.4f} m off)")
            cone = np.dot(T[:3, 2], task.T_world_task[:3, 2])
            if cone < np.cos(task.cone_angle + ang_tol):
                rep.add(f"task {task.name!r}: view direction outside the allowed cone")
        else:
            err = np.linalg.norm(T[:3, 3] - task.T_world_task[:3, 3])
            if err > pos_tol:
                rep.add(f"task {task.name!r}: TCP {err * 1000:.2f} mm from the task point")
            if not _rot_about_z_ok(T, task.T_world_task, ang_tol):
                rep.add(f"task {task.name!r}: tool axis not on the approach direction")
        p = task.time_for(robot)
        start = float(t["start"])
        tr = trajs[robot]
        for tt in np.linspace(start, start + p, 5):
            if np.abs(tr.at(tt) - q).max() > 1e-6:
                rep.add(f"task {task.name!r}: {robot} not held at the task configuration during "
                        f"its process time (t={tt:.3f} s)")
                break
        done[task.name] = [(robot, start, start + p)]
    for pr in station.precedences:
        a = done.get(pr.before)
        b = done.get(pr.after)
        if not a or not b or len(a[0]) != 3 or len(b[0]) != 3:
            continue
        (ra, _, ea), (rb, sb, _) = a[0], b[0]
        if ea > sb + 1e-6:
            rep.add(f"precedence {pr.before} -> {pr.after} violated ({pr.before} ends {ea:.3f} s, "
                    f"{pr.after} starts {sb:.3f} s)")
        if pr.same_robot is True and ra != rb:
            rep.add(f"precedence {pr.before} -> {pr.after} requires the same robot")
        if pr.same_robot is False and ra == rb:
            rep.add(f"precedence {pr.before} -> {pr.after} requires different robots")


def _check_interlocks(rep, plan):
    """Event graph: node (robot, k, 's'|'e') = start/end of segment k. Arcs: program order, and
    signal (end of set_by's segment) -> (start of waiter's segment). Must be acyclic and imply every
    zone order; the schedule's times must respect every signal."""
    robots = {r["name"]: r for r in plan.get("robots", [])}
    nseg = {n: len(r.get("segments", [])) for n, r in robots.items()}
    starts = {n: [s["start"] for s in r.get("segments", [])] for n, r in robots.items()}
    ends = {n: [s["start"] + s["duration"] for s in r.get("segments", [])] for n, r in robots.items()}
    nodes = {}
    for n in robots:
        for k in range(nseg[n]):
            nodes[(n, k, "s")] = len(nodes)
            nodes[(n, k, "e")] = len(nodes)
    adj = [[] for _ in nodes]
    for n in robots:
        for k in range(nseg[n]):
            adj[nodes[(n, k, "s")]].append(nodes[(n, k, "e")])
            if k + 1 < nseg[n]:
                adj[nodes[(n, k, "e")]].append(nodes[(n, k + 1, "s")])
    for sp in plan.get("sync_points", []):
        a, ka, b, kb = sp["set_by"], sp["after_segment"], sp["waited_by"], sp["before_segment"]
        if a not in robots or b not in robots or not (0 <= ka < nseg[a]) or not (0 <= kb < nseg[b]):
            rep.add(f"sync point {sp.get('signal')}: refers to an unknown robot or segment")
            continue
        adj[nodes[(a, ka, "e")]].append(nodes[(b, kb, "s")])
        if ends[a][ka] > starts[b][kb] + 1e-6:
            rep.add(f"sync point {sp.get('signal')}: {b} starts segment {kb} at {starts[b][kb]:.3f} s "
                    f"before {a} ends segment {ka} at {ends[a][ka]:.3f} s")
    # cycle detection (iterative DFS) and reachability for zone orders
    order = _topological_order(adj)
    if order is None:
        rep.add("interlocks deadlock: the signals and program order form a cycle")
        return
    rank = np.empty(len(adj), dtype=int)
    rank[order] = np.arange(len(order))
    for zi, z in enumerate(plan.get("zones", [])):
        first = z.get("first")
        if first is None:
            continue
        if first == z["a"]:
            f, fs, s, ss = z["a"], z["a_segments"], z["b"], z["b_segments"]
        else:
            f, fs, s, ss = z["b"], z["b_segments"], z["a"], z["a_segments"]
        if f not in robots or s not in robots:
            continue
        src = nodes[(f, fs[1], "e")]
        dst = nodes[(s, ss[0], "s")]
        if not _reaches(adj, src, dst, rank):
            rep.add(f"zone {zi} ({f} before {s}): order not enforced by the interlocks")
        if ends[f][fs[1]] > starts[s][ss[0]] + 1e-6:
            rep.add(f"zone {zi}: schedule overlaps ({f} leaves at {ends[f][fs[1]]:.3f} s, "
                    f"{s} enters at {starts[s][ss[0]]:.3f} s)")


def _topological_order(adj):
    n = len(adj)
    indeg = np.zeros(n, dtype=int)
    for u in range(n):
        for v in adj[u]:
            indeg[v] += 1
    stack = [u for u in range(n) if indeg[u] == 0]
    out = []
    while stack:
        u = stack.pop()
        out.append(u)
        for v in adj[u]:
            indeg[v] -= 1
            if indeg[v] == 0:
                stack.append(v)
    return out if len(out) == n else None


def _reaches(adj, src, dst, rank):
    if src == dst:
        return True
    seen = {src}
    stack = [src]
    while stack:
        u = stack.pop()
        for v in adj[u]:
            if v == dst:
                return True
            if v not in seen and rank[v] <= rank[dst]:
                seen.add(v)
                stack.append(v)
    return False


def _check_clearance(rep, station, models, world, data, trajs, min_dt, tol):
    req = station.requirements
    names = list(trajs)
    times = np.unique(np.concatenate([trajs[n].t for n in names]))
    if times.size == 1:
        times = np.array([times[0], times[0]])

    def bound(n, q0, q1):
        return float(np.max(models[n].motion_bound(q0, q1)))

    def certify(dist_fn, movers, t0, t1, clearance, what):
        stack = [(t0, t1)]
        while stack:
            a, b = stack.pop()
            tm = 0.5 * (a + b)
            qm = {n: trajs[n].at(tm) for n in movers}
            d = dist_fn(qm)
            rep.num_distance_queries += 1
            slack = sum(max(bound(n, qm[n], trajs[n].at(a)), bound(n, qm[n], trajs[n].at(b)))
                        for n in movers)
            if d - slack > clearance:
                continue
            if d < clearance - 1e-9:
                rep.add(f"{what}: distance {d * 1000:.1f} mm < clearance {clearance * 1000:.1f} mm "
                        f"at t={tm:.3f} s")
                return
            if b - a <= min_dt:
                # the certified lower bound d - slack is within `tol` of the clearance
                if d - slack < clearance - tol:
                    rep.add(f"{what}: clearance not certified near t={tm:.3f} s (distance "
                            f"{d * 1000:.1f} mm, certified lower bound {(d - slack) * 1000:.1f} mm)")
                    return
                rep.checks["tight_intervals"] = rep.checks.get("tight_intervals", 0) + 1
                continue
            stack.append((tm, b))
            stack.append((a, tm))

    for n in names:
        for k in range(len(times) - 1):
            t0, t1 = times[k], times[k + 1]
            if t1 - t0 <= 0:
                continue
            certify(lambda qm, n=n: world.env_distance(n, qm[n], data), [n], t0, t1,
                    req.clearance_robot_env, f"{n} vs environment")
            if len(rep.violations) > 50:
                return
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            for k in range(len(times) - 1):
                t0, t1 = times[k], times[k + 1]
                if t1 - t0 <= 0:
                    continue
                certify(lambda qm, a=a, b=b: world.pair_distance(a, qm[a], b, qm[b], data), [a, b],
                        t0, t1, req.clearance_robot_robot, f"{a} vs {b}")
                if len(rep.violations) > 50:
                    return
