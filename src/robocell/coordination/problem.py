"""The path coordination problem (thesis sections 2.3 and 3.2, Paper B).

Robot r runs its segments 0..n-1 in order. Segment k takes exactly ``durations[k]`` seconds once
started and cannot be interrupted; the robot may wait only *before* a segment (at a via-point),
including before the first. A zone between robots a and b is *held* by a from the start of segment
``a_first`` to the end of segment ``a_last`` (waits inside included), likewise by b; the two holdings
must not overlap in time, either robot may go first. Objective: the makespan (latest end of any
robot's last segment). Times in seconds.

Everything here is independent of the solvers: ``check_schedule`` only reads the problem and a
schedule, ``earliest_starts`` computes the (optimal for fixed orders) earliest-start schedule by a
longest path in the disjunctive graph.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping, Sequence

from robocell.errors import StationError
from robocell.files import read_input

TOL = 1e-6  # s, tolerance of the schedule checker


@dataclass(frozen=True)
class Zone:
    """Robot ``a`` holds segments ``a_first..a_last`` (inclusive), robot ``b`` holds ``b_first..b_last``;
    the two holdings must not overlap in time. ``first`` (optional, ``a`` or ``b``'s name) fixes
    which robot holds it first (used for a robot standing at its start or end, see ``lazy``)."""

    a: str
    a_first: int
    a_last: int
    b: str
    b_first: int
    b_last: int
    first: str | None = None  # optional fixed order: the robot that must hold the zone first

    def to_json(self) -> dict:
        d = {"a": self.a, "a_segments": [self.a_first, self.a_last],
             "b": self.b, "b_segments": [self.b_first, self.b_last]}
        if self.first is not None:
            d["first"] = self.first
        return d


class CoordinationProblem:
    """Immutable coordination problem: robots with segment durations (s) and zones.

    ``CoordinationProblem(robots=[("R1", [0.8, 1.2]), ...], zones=[Zone(...), ...])``.
    Raises StationError for bad input (unknown robot, segment out of range, non-positive duration).
    """

    __slots__ = ("robots", "durations", "zones", "source", "_index")

    def __init__(self, robots: Iterable[tuple[str, Sequence[float]]], zones: Iterable[Zone] = (),
                 *, source: str | None = None):
        names, durs = [], []
        for i, item in enumerate(robots):
            name, d = item
            key = f"robots[{i}]"
            if not isinstance(name, str) or not name:
                raise StationError("robot name must be a non-empty string", file=source,
                                   key=f"{key}.name", value=name)
            if name in names:
                raise StationError("duplicate robot name", file=source, key=f"{key}.name",
                                   value=name, fix="give every robot a unique name")
            try:
                d = tuple(float(x) for x in d)
            except (TypeError, ValueError):
                raise StationError("durations must be a list of numbers", file=source,
                                   key=f"{key}.durations", value=d) from None
            for k, x in enumerate(d):
                if not math.isfinite(x) or x <= 0:
                    raise StationError("segment duration must be a finite positive number of seconds",
                                       file=source, key=f"{key}.durations[{k}]", value=x,
                                       fix="remove zero-length segments or merge them with a neighbour")
            names.append(name)
            durs.append(d)
        if not names:
            raise StationError("no robots", file=source, key="robots", fix="list at least one robot")
        index = {n: i for i, n in enumerate(names)}
        zs = []
        for z_i, z in enumerate(zones):
            key = f"zones[{z_i}]"
            for side in ("a", "b"):
                r = getattr(z, side)
                if r not in index:
                    raise StationError("unknown robot", file=source, key=f"{key}.{side}", value=r,
                                       fix=f"use one of {names}")
                first, last = getattr(z, f"{side}_first"), getattr(z, f"{side}_last")
                n = len(durs[index[r]])
                if not (isinstance(first, int) and isinstance(last, int) and 0 <= first <= last < n):
                    raise StationError(f"segment range must satisfy 0 <= first <= last < {n}",
                                       file=source, key=f"{key}.{side}_segments", value=[first, last])
            if z.a == z.b:
                raise StationError("a zone needs two different robots", file=source, key=f"{key}.b",
                                   value=z.b)
            if z.first is not None and z.first not in (z.a, z.b):
                raise StationError("'first' must be one of the zone's two robots", file=source,
                                   key=f"{key}.first", value=z.first, fix=f"use {z.a!r} or {z.b!r}")
            zs.append(z)
        self.robots: tuple[str, ...] = tuple(names)
        self.durations: tuple[tuple[float, ...], ...] = tuple(durs)
        self.zones: tuple[Zone, ...] = tuple(zs)
        self.source = source
        self._index = index

    def __setattr__(self, key, value):
        if hasattr(self, "_index") and key != "_index":
            raise AttributeError("CoordinationProblem is immutable")
        object.__setattr__(self, key, value)

    # ------------------------------------------------------------------ helpers
    def robot_index(self, name: str) -> int:
        return self._index[name]

    def durations_of(self, name: str) -> tuple[float, ...]:
        return self.durations[self._index[name]]

    @property
    def num_robots(self) -> int:
        return len(self.robots)

    @property
    def num_zones(self) -> int:
        return len(self.zones)

    def fixed_orders(self) -> list[int]:
        """Per zone: +1 robot a must go first, -1 robot b must, 0 free."""
        return [0 if z.first is None else (1 if z.first == z.a else -1) for z in self.zones]

    def trivial_bound(self) -> float:
        """Longest robot program without any waiting: a lower bound on the makespan."""
        return max(sum(d) for d in self.durations)

    def horizon(self) -> float:
        """Sum of all durations: robots running one after the other never conflict (an upper bound
        of the optimum when no order is fixed; with fixed orders the problem may be infeasible)."""
        return sum(sum(d) for d in self.durations)

    def with_zones(self, zones: Iterable[Zone]) -> "CoordinationProblem":
        return CoordinationProblem(zip(self.robots, self.durations), zones, source=self.source)

    def to_json(self) -> dict:
        return {"robots": [{"name": n, "durations": list(d)} for n, d in zip(self.robots, self.durations)],
                "zones": [z.to_json() for z in self.zones]}

    def __repr__(self) -> str:
        return (f"CoordinationProblem({self.num_robots} robots, "
                f"{sum(len(d) for d in self.durations)} segments, {self.num_zones} zones)")


# ---------------------------------------------------------------------- file I/O
def problem_from_json(data: Mapping, source: str | None = None) -> CoordinationProblem:
    """Build a problem from the JSON object of the file format (see coordination.schema.json)."""
    if not isinstance(data, Mapping):
        raise StationError("top level must be an object with 'robots' and 'zones'", file=source,
                           value=type(data).__name__)
    robots_data = data.get("robots")
    if not isinstance(robots_data, list):
        raise StationError("'robots' must be a list of {name, durations}", file=source, key="robots",
                           value=robots_data)
    robots = []
    for i, r in enumerate(robots_data):
        if not isinstance(r, Mapping) or "name" not in r or "durations" not in r:
            raise StationError("robot entry needs 'name' and 'durations'", file=source,
                               key=f"robots[{i}]", value=r)
        if not isinstance(r["durations"], list):
            raise StationError("durations must be a list of numbers", file=source,
                               key=f"robots[{i}].durations", value=r["durations"])
        robots.append((r["name"], r["durations"]))
    zones_data = data.get("zones", [])
    if not isinstance(zones_data, list):
        raise StationError("'zones' must be a list", file=source, key="zones", value=zones_data)
    zones = []
    for i, z in enumerate(zones_data):
        key = f"zones[{i}]"
        if not isinstance(z, Mapping):
            raise StationError("zone must be an object", file=source, key=key, value=z)
        for f in ("a", "a_segments", "b", "b_segments"):
            if f not in z:
                raise StationError(f"zone is missing '{f}'", file=source, key=key, value=z,
                                   fix='write {"a": "R1", "a_segments": [first, last], "b": ..., "b_segments": [...]}')
        for side in ("a", "b"):
            seg = z[f"{side}_segments"]
            if (not isinstance(seg, list) or len(seg) != 2
                    or not all(isinstance(x, int) and not isinstance(x, bool) for x in seg)):
                raise StationError("segments must be [first, last] integers", file=source,
                                   key=f"{key}.{side}_segments", value=seg)
        first = z.get("first")
        if first is not None and not isinstance(first, str):
            raise StationError("'first' must be a robot name", file=source, key=f"{key}.first", value=first)
        zones.append(Zone(z["a"], z["a_segments"][0], z["a_segments"][1],
                          z["b"], z["b_segments"][0], z["b_segments"][1], first))
    return CoordinationProblem(robots, zones, source=source)


def read_problem(path: str | Path) -> CoordinationProblem:
    """Read a coordination problem file (JSON). Bad input raises StationError naming file and key."""
    path = Path(path)
    text = read_input(path)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise StationError(f"invalid JSON: {exc.msg}", file=str(path), key=f"line {exc.lineno}",
                           fix="fix the JSON syntax") from None
    return problem_from_json(data, source=str(path))


def write_problem(problem: CoordinationProblem, path: str | Path) -> None:
    """Write atomically (temporary file, then rename)."""
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(problem.to_json(), indent=1))
    tmp.replace(path)


def schema_path() -> Path:
    return Path(__file__).with_name("coordination.schema.json")


# ---------------------------------------------------------------------- schedules
def makespan(problem: CoordinationProblem, starts: Mapping[str, Sequence[float]]) -> float:
    """Latest end of any robot's last segment (s)."""
    return max(starts[r][-1] + d[-1] for r, d in zip(problem.robots, problem.durations))


def check_schedule(problem: CoordinationProblem, starts: Mapping[str, Sequence[float]],
                   tol: float = TOL) -> list[str]:
    """Every violation of the problem's rules by ``starts`` (robot -> start time of each segment).

    Independent of the solvers: checks the count of start times, start >= 0, no segment starting
    before its predecessor ended, and, for every zone, that the holdings [start of first, end of last]
    of the two robots do not overlap (tolerance ``tol`` s). Empty list = feasible.
    """
    out: list[str] = []
    for r, d in zip(problem.robots, problem.durations):
        s = starts.get(r)
        if s is None:
            out.append(f"robot {r}: no start times")
            continue
        if len(s) != len(d):
            out.append(f"robot {r}: {len(s)} start times for {len(d)} segments")
            continue
        if not all(math.isfinite(float(x)) for x in s):
            out.append(f"robot {r}: non-finite start time")
            continue
        if s[0] < -tol:
            out.append(f"robot {r}: segment 0 starts at {s[0]:.6g} < 0")
        for k in range(1, len(d)):
            if s[k] < s[k - 1] + d[k - 1] - tol:
                out.append(f"robot {r}: segment {k} starts at {s[k]:.6g} before segment {k - 1} "
                           f"ends at {s[k - 1] + d[k - 1]:.6g}")
    if out:
        return out
    for i, z in enumerate(problem.zones):
        sa, da = starts[z.a], problem.durations_of(z.a)
        sb, db = starts[z.b], problem.durations_of(z.b)
        a0, a1 = sa[z.a_first], sa[z.a_last] + da[z.a_last]
        b0, b1 = sb[z.b_first], sb[z.b_last] + db[z.b_last]
        a_before, b_before = a1 <= b0 + tol, b1 <= a0 + tol
        if not (a_before or b_before):
            out.append(f"zone {i}: {z.a} holds [{a0:.6g}, {a1:.6g}] and {z.b} holds "
                       f"[{b0:.6g}, {b1:.6g}] at the same time")
        elif z.first == z.a and not a_before:
            out.append(f"zone {i}: {z.a} must hold it first but {z.b} holds it [{b0:.6g}, {b1:.6g}] "
                       f"before {z.a} [{a0:.6g}, {a1:.6g}]")
        elif z.first == z.b and not b_before:
            out.append(f"zone {i}: {z.b} must hold it first but {z.a} holds it [{a0:.6g}, {a1:.6g}] "
                       f"before {z.b} [{b0:.6g}, {b1:.6g}]")
    return out


def orders_of(problem: CoordinationProblem, starts: Mapping[str, Sequence[float]],
              tol: float = TOL) -> list[list]:
    """The order in every zone of a feasible schedule: [[zone_index, first_robot], ...]."""
    out = []
    for i, z in enumerate(problem.zones):
        a1 = starts[z.a][z.a_last] + problem.durations_of(z.a)[z.a_last]
        b0 = starts[z.b][z.b_first]
        first = z.a if a1 <= b0 + tol else z.b
        out.append([i, z.first if z.first is not None else first])
    return out


def earliest_starts(problem: CoordinationProblem, a_first: Sequence[bool]) -> dict[str, list[float]] | None:
    """Earliest-start schedule for fixed zone orders (``a_first[z]``: robot a of zone z goes first).

    Longest paths from time 0 in the disjunctive graph (nodes = segment starts, arcs = durations and
    the chosen zone orders), by Kahn's topological order. None if the orders deadlock (a cycle).
    For fixed orders this schedule minimizes every start time, hence the makespan.
    Zones with a fixed ``first`` use it whatever ``a_first`` says.
    """
    offs, n_nodes = [], 0
    for d in problem.durations:
        offs.append(n_nodes)
        n_nodes += len(d)
    succ: list[list[tuple[int, float]]] = [[] for _ in range(n_nodes)]
    indeg = [0] * n_nodes
    for r, d in enumerate(problem.durations):
        for k in range(len(d) - 1):
            succ[offs[r] + k].append((offs[r] + k + 1, d[k]))
            indeg[offs[r] + k + 1] += 1
    for z, first in zip(problem.zones, a_first):
        if z.first is not None:
            first = z.first == z.a
        ra, rb = problem.robot_index(z.a), problem.robot_index(z.b)
        if first:
            u, v, w = offs[ra] + z.a_last, offs[rb] + z.b_first, problem.durations[ra][z.a_last]
        else:
            u, v, w = offs[rb] + z.b_last, offs[ra] + z.a_first, problem.durations[rb][z.b_last]
        succ[u].append((v, w))
        indeg[v] += 1
    t = [0.0] * n_nodes
    stack = [v for v in range(n_nodes) if indeg[v] == 0]
    seen = 0
    while stack:
        u = stack.pop()
        seen += 1
        for v, w in succ[u]:
            if t[u] + w > t[v]:
                t[v] = t[u] + w
            indeg[v] -= 1
            if indeg[v] == 0:
                stack.append(v)
    if seen < n_nodes:
        return None
    return {name: t[offs[r]:offs[r] + len(d)]
            for r, (name, d) in enumerate(zip(problem.robots, problem.durations))}


def solution_dict(problem: CoordinationProblem, starts: Mapping[str, Sequence[float]]) -> dict:
    """The ``solution`` of a SolveResult: {"starts": {robot: [...]}, "orders": [[zone, first], ...]}."""
    return {"starts": {r: [round(float(x), 9) for x in starts[r]] for r in problem.robots},
            "orders": orders_of(problem, starts)}


def fixed_order_cycle(problem: CoordinationProblem) -> list[Zone] | None:
    """The zones of fixed order (``first`` set) that, with the robots' program order, form a
    cycle: no schedule can keep them all, whatever the other zones' orders (the reason a
    coordination problem is infeasible: without fixed orders, robots taking turns one after the
    other is always a schedule). None when the fixed orders are acyclic.

    Events are segment starts and ends; edges: start -> end of a segment, end of a segment ->
    start of the next, and for a zone held first by robot x: end of x's last held segment ->
    start of the other robot's first held segment. Iterative DFS, O(segments + zones)."""
    out_edges: dict = {}

    def edge(u, v, zone=None):
        out_edges.setdefault(u, []).append((v, zone))

    for r, d in zip(problem.robots, problem.durations):
        for k in range(len(d)):
            edge((r, k, "S"), (r, k, "E"))
            if k + 1 < len(d):
                edge((r, k, "E"), (r, k + 1, "S"))
    for z in problem.zones:
        if z.first is None:
            continue
        if z.first == z.a:
            edge((z.a, z.a_last, "E"), (z.b, z.b_first, "S"), z)
        else:
            edge((z.b, z.b_last, "E"), (z.a, z.a_first, "S"), z)
    WHITE, GREY, BLACK = 0, 1, 2
    color: dict = {}
    for root in list(out_edges):
        if color.get(root, WHITE) != WHITE:
            continue
        stack = [(root, iter(out_edges.get(root, ())))]
        path_zones: list = [None]
        color[root] = GREY
        on_path = [root]
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                color[node] = BLACK
                stack.pop()
                on_path.pop()
                path_zones.pop()
                continue
            v, zone = nxt
            c = color.get(v, WHITE)
            if c == GREY:           # a cycle: the path from v to node, then node -> v
                i = on_path.index(v)
                zs = [z for z in path_zones[i + 1:] if z is not None]
                return zs + ([zone] if zone is not None else [])
            if c == WHITE:
                color[v] = GREY
                stack.append((v, iter(out_edges.get(v, ()))))
                on_path.append(v)
                path_zones.append(zone)
    return None
