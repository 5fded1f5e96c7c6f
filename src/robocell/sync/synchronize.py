"""`synchronize`: the synchronization points (signals and waits) of a coordinated schedule."""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robocell.errors import StationError
from robocell.result import Status, resolve_method
from robocell.sync import cover
from robocell.sync.problem import TIME_TOL, SyncInput, normalize
from robocell.sync.timing import EventGraph


@dataclass(frozen=True)
class SyncPoint:
    """Robot ``set_by`` sets ``signal`` after its segment ``after_segment``; robot ``waited_by``
    waits for it before its segment ``before_segment``.  ``zones``: the zones whose order this
    point helps to enforce."""

    signal: str
    set_by: Any
    after_segment: int
    waited_by: Any
    before_segment: int
    zones: tuple

    def to_json(self) -> dict:
        return {"signal": self.signal, "set_by": self.set_by, "after_segment": self.after_segment,
                "waited_by": self.waited_by, "before_segment": self.before_segment,
                "zones": list(self.zones)}


@dataclass(frozen=True)
class SyncPlan:
    """Result of :func:`synchronize`.

    ``starts``/``cycle_time``: the synchronized programs executed as early as possible with the
    delay model (stop + PLC communication at every wait); ``schedule_makespan``: the input
    schedule's makespan (no delays).  ``status`` is "optimal" only when the number of points is
    proven minimal (MILP, or the trivial bound); ``bound`` is the proven lower bound on it.
    """

    names: tuple
    points: tuple
    method: str
    status: Status               # a str enum: compares and serializes as "optimal", ...
    bound: int | None
    num_zones: int
    starts: dict
    cycle_time: float
    schedule_makespan: float
    stop_time: float
    comm_time: float
    seconds: float
    stats: dict = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "status", Status(self.status))

    @property
    def num_points(self) -> int:
        return len(self.points)

    @property
    def delay_per_point(self) -> float:
        return self.stop_time + self.comm_time

    def arcs(self) -> list[tuple]:
        """Synchronization arcs as ``(set_by, after_segment, waited_by, before_segment)`` names."""
        return [(p.set_by, p.after_segment, p.waited_by, p.before_segment) for p in self.points]

    def robot_sync(self, robot) -> list[dict]:
        """plan.json ``robots[].sync`` of one robot, in program order (waits before segment k
        come before the signals set after segment k-1 ... i.e. sorted by program position)."""
        out = []
        for p in self.points:
            if p.set_by == robot:
                out.append((p.after_segment + 1, 0, {"kind": "signal", "segment": p.after_segment,
                                                      "signal": p.signal}))
            if p.waited_by == robot:
                out.append((p.before_segment, 1, {"kind": "wait", "segment": p.before_segment,
                                                   "signal": p.signal}))
        # at a via-point v (between segments v-1 and v): set signals first, then wait
        return [x[2] for x in sorted(out, key=lambda x: (x[0], x[1], x[2]["signal"]))]

    def waits(self, robot, durations) -> list[dict]:
        """plan.json ``robots[].waits``: idle time before each segment in the executed plan."""
        st = np.asarray(self.starts[robot], dtype=float)
        d = np.asarray(durations, dtype=float)
        prev_end = np.concatenate([[0.0], st[:-1] + d[:-1]])
        return [{"before_segment": int(k), "start": float(prev_end[k]),
                 "duration": float(st[k] - prev_end[k])}
                for k in np.flatnonzero(st - prev_end > 1e-9)]

    def sync_json(self) -> dict:
        """plan.json ``sync`` summary."""
        out = {"num_points": self.num_points, "num_zones": self.num_zones, "method": self.method,
               "status": self.status.value, "bound": self.bound,
               "delay_per_point": self.delay_per_point, "stop_time": self.stop_time,
               "comm_time": self.comm_time}
        if "exact_num_points" in self.stats:
            out["exact_num_points"] = self.stats["exact_num_points"]
            out["exact_status"] = self.stats["exact_status"]
        return out

    def sync_points_json(self) -> list[dict]:
        """plan.json ``sync_points``."""
        return [p.to_json() for p in self.points]

    def to_json(self) -> dict:
        """Everything as plain JSON: summary, points, executed starts, times, stats."""
        return {"sync": self.sync_json(), "sync_points": self.sync_points_json(),
                "starts": self.starts, "cycle_time": self.cycle_time,
                "schedule_makespan": self.schedule_makespan, "seconds": self.seconds,
                "stats": dict(self.stats)}

    def summary(self) -> str:
        return (f"sync [{self.method}] {self.status}: {self.num_points} points for {self.num_zones} "
                f"zones (bound {self.bound}); cycle time {self.cycle_time:.3f} s "
                f"(schedule {self.schedule_makespan:.3f} s), {self.seconds:.3f} s")


def _greedy(inp, cands, time_limit, seed):
    return cover.cover_greedy(inp, cands, time_limit=time_limit, seed=seed), "feasible", None


def _milp(inp, cands, time_limit, seed):
    warm = cover.cover_greedy(inp, cands, time_limit=min(time_limit, 5.0), seed=seed)
    chosen, status, obj, bound = cover.cover_milp(inp, cands, time_limit=time_limit, seed=seed,
                                                  warm=warm)
    if chosen is None or len(chosen) > len(warm):
        chosen, status = warm, "feasible"
    return chosen, status, bound


METHODS = {"greedy": _greedy, "milp": _milp}


def synchronize(durations, zones, orders, starts, *, stop_time: float = 0.0,
                comm_time: float = 0.0, method="greedy", time_limit: float = 10.0, seed: int = 0,
                exact_time_limit: float | None = None) -> SyncPlan:
    """Fewest synchronization points that keep every zone order of the schedule.

    Parameters are plain data (see :mod:`robocell.sync.problem`): per robot segment
    ``durations``, ``zones``, zone ``orders`` (first robot per zone) and segment ``starts`` of a
    schedule that respects the orders.  ``method``: "greedy" (heuristic with seeded randomized
    restarts; ``time_limit`` bounds its improvement phase), "milp" (exact, HiGHS, ``time_limit`` s)
    or a callable ``(SyncInput, candidates, time_limit, seed) -> (chosen,
    status, bound)``.  ``exact_time_limit``: also solve the MILP to record its count
    (``stats["exact_num_points"]``) next to the heuristic's.  ``stop_time``/``comm_time``: the delay
    model (s) used to compute the synchronized cycle time.
    """
    t0 = time.perf_counter()
    inp = normalize(durations, zones, orders, starts, positive=True)
    if inp.first is None or inp.starts is None:
        raise StationError("synchronize needs zone orders and segment starts", key="orders")
    if stop_time < 0 or comm_time < 0:
        raise StationError("delays must be >= 0", key="stop_time", value=(stop_time, comm_time))
    precs = inp.precedences()
    ends = inp.ends()
    for pr in precs:
        if ends[pr.p][pr.p_last] > inp.starts[pr.q][pr.q_first] + TIME_TOL:
            raise StationError("the schedule violates the order of a zone", key=f"zones[{pr.zone}]",
                               value=(inp.names[pr.p], float(ends[pr.p][pr.p_last]),
                                      inp.names[pr.q], float(inp.starts[pr.q][pr.q_first])),
                               fix="pass the orders the schedule was computed with")
    cands = cover.candidates(inp)
    name, fn = resolve_method(method, METHODS, "synchronization")
    if precs:
        chosen, status, bound = fn(inp, cands, time_limit, seed)
    else:
        chosen, status, bound = [], "optimal", 0
    if precs and len(chosen) == 1:
        status, bound = "optimal", 1            # one zone needs at least one point
    if bound is None:
        bound = 1 if precs else 0
    stats = {"num_candidates": len(cands)}
    if exact_time_limit is not None and precs:
        if name == "milp":
            stats["exact_num_points"], stats["exact_status"] = len(chosen), status
        else:
            ex, ex_status, _, ex_bound = cover.cover_milp(inp, cands, time_limit=exact_time_limit,
                                                          seed=seed, warm=chosen)
            stats["exact_num_points"] = None if ex is None else len(ex)
            stats["exact_status"] = ex_status
            if ex_bound is not None:
                bound = max(bound, int(ex_bound))
            if ex_status == "optimal" and len(ex) == len(chosen):
                status = "optimal"
    plan = _build(inp, chosen, name, status, bound, stop_time, comm_time, stats)
    return _with_seconds(plan, time.perf_counter() - t0)


def _with_seconds(plan, seconds):
    from dataclasses import replace
    return replace(plan, seconds=seconds)


def _build(inp: SyncInput, chosen, method, status, bound, stop_time, comm_time, stats):
    arcs = [(c.a, c.i, c.b, c.j) for c in chosen]
    precs = inp.precedences()
    R = cover.reach_table(inp, arcs)
    ends = inp.ends()
    # name signals in the order they are set in the schedule
    order = sorted(range(len(chosen)), key=lambda k: (ends[chosen[k].a][chosen[k].i], k))
    width = max(2, len(str(len(chosen))))
    points = []
    for num, k in enumerate(order, start=1):
        c = chosen[k]
        on_path = []
        for pr in precs:
            src_ok = pr.p_last <= c.i if pr.p == c.a else R[pr.p][pr.p_last, c.a] <= c.i
            if c.b == pr.q:
                dst_ok = c.j <= pr.q_first
            else:
                dst_ok = R[c.b][c.j, pr.q] <= pr.q_first
            if src_ok and dst_ok:
                on_path.append(pr.zone)
        points.append(SyncPoint(f"SIG{num:0{width}d}", inp.names[c.a], c.i, inp.names[c.b], c.j,
                                tuple(on_path)))
    sizes = [d.size for d in inp.durations]
    graph = EventGraph(sizes, arcs, stop_time=stop_time, comm_time=comm_time)
    flat = np.concatenate(inp.durations) if sizes else np.zeros(0)
    st = graph.starts(flat)
    per = graph.split(st)
    makespan = max((float(e[-1]) for e in ends if e.size), default=0.0)
    cycle = max((float(s[-1] + d[-1]) for s, d in zip(per, inp.durations) if d.size), default=0.0)
    via = {(c.a, c.i + 1) for c in chosen} | {(c.b, c.j) for c in chosen}
    stats = dict(stats, num_via_points=len(via),
                 num_wait_via_points=len({(c.b, c.j) for c in chosen}))
    return SyncPlan(
        names=inp.names, points=tuple(points), method=method, status=status,
        bound=None if bound is None else int(bound), num_zones=inp.num_zones,
        starts={n: [float(x) for x in s] for n, s in zip(inp.names, per)},
        cycle_time=cycle, schedule_makespan=makespan, stop_time=float(stop_time),
        comm_time=float(comm_time), seconds=0.0, stats=stats)
