"""Plain-data input of the synchronization stage and the simulator.

Everything in `robocell.sync` works on the coordination problem as plain data:

* ``durations``: per robot the durations (s) of its segments, in program order.  Accepted as a
  mapping ``{name: [d0, d1, ...]}``, a list of ``(name, [d0, ...])`` pairs (the
  ``CoordinationProblem.robots`` layout) or a list of lists (robots are then named 0, 1, ...).
* ``zones``: each zone a pair of segment ranges of two robots that must not be occupied at the
  same time: ``(a, a_first, a_last, b, b_first, b_last)``, ``(a, [a_first, a_last], b,
  [b_first, b_last])``, a plan.json zone dict (``{"a", "a_segments", "b", "b_segments"}``) or
  any object with attributes ``a, a_first, a_last, b, b_first, b_last`` (``coordination.Zone``).
* ``orders``: which robot enters each zone first: ``{zone_index: first_robot}``, a list of
  ``[zone_index, first_robot]`` pairs (the ``solve_coordination`` solution layout), a list with
  the first robot of every zone, or ``None`` to read ``"first"`` from plan.json zone dicts.
* ``starts``: the start time of every segment, ``{name: [s0, s1, ...]}`` or a list of lists.

:func:`normalize` turns these into a :class:`SyncInput` with integer robot indices; robot names
are kept for output.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from robocell.errors import StationError

#: Two times closer than this (s) count as equal when checking a schedule.
TIME_TOL = 1e-7


@dataclass(frozen=True)
class Precedence:
    """Zone ``zone`` ordered: robot ``p`` finishes segment ``p_last`` before robot ``q`` starts
    segment ``q_first`` (``p`` is the robot that enters first)."""

    zone: int
    p: int
    p_first: int
    p_last: int
    q: int
    q_first: int
    q_last: int


@dataclass(frozen=True)
class SyncInput:
    """Normalized input: robot names, durations, zones and (when given) orders and starts."""

    names: tuple
    durations: tuple            # tuple of 1-d float arrays, one per robot
    zones: tuple                # tuple of (a, a_first, a_last, b, b_first, b_last), indices
    first: tuple | None         # per zone the index of the robot entering first
    starts: tuple | None        # tuple of 1-d float arrays

    @property
    def num_robots(self) -> int:
        return len(self.names)

    @property
    def num_zones(self) -> int:
        return len(self.zones)

    def precedences(self) -> list[Precedence]:
        """One precedence per zone (requires orders)."""
        if self.first is None:
            raise StationError("zone orders are needed", key="orders",
                                fix="pass orders= (zone index -> first robot)")
        out = []
        for z, (a, af, al, b, bf, bl) in enumerate(self.zones):
            if self.first[z] == a:
                out.append(Precedence(z, a, af, al, b, bf, bl))
            else:
                out.append(Precedence(z, b, bf, bl, a, af, al))
        return out

    def ends(self) -> tuple:
        """End time of every segment in the schedule."""
        return tuple(s + d for s, d in zip(self.starts, self.durations))

    def index(self, robot) -> int:
        return _robot_index(self.names, robot)


def _robot_index(names, robot) -> int:
    if robot in names:
        return names.index(robot)
    if isinstance(robot, (int, np.integer)) and not isinstance(robot, bool) and 0 <= robot < len(names):
        return int(robot)
    raise StationError("unknown robot", key="robot", value=robot,
                       fix=f"use one of {list(names)}")


def _parse_durations(durations):
    if isinstance(durations, Mapping):
        names = tuple(durations.keys())
        lists = [durations[n] for n in names]
    else:
        items = list(durations)
        if items and all(isinstance(it, Sequence) and len(it) == 2 and isinstance(it[0], str)
                         for it in items):
            names = tuple(it[0] for it in items)
            lists = [it[1] for it in items]
        else:
            names = tuple(range(len(items)))
            lists = items
    arrays = []
    for name, lst in zip(names, lists):
        arr = np.asarray(lst, dtype=float).reshape(-1)
        if arr.size and (not np.all(np.isfinite(arr)) or arr.min() < 0):
            raise StationError("segment durations must be finite and >= 0", key=f"durations[{name}]",
                               value=lst)
        arrays.append(arr)
    if len(set(names)) != len(names):
        raise StationError("robot names must be unique", key="durations", value=names)
    return names, tuple(arrays)


def _parse_zone(names, zone, k):
    if isinstance(zone, Mapping):
        a, b = zone["a"], zone["b"]
        (af, al), (bf, bl) = zone["a_segments"], zone["b_segments"]
    elif hasattr(zone, "a_first"):
        a, af, al, b, bf, bl = zone.a, zone.a_first, zone.a_last, zone.b, zone.b_first, zone.b_last
    else:
        t = list(zone)
        if len(t) == 4:
            a, (af, al), b, (bf, bl) = t
        elif len(t) == 6:
            a, af, al, b, bf, bl = t
        else:
            raise StationError("a zone is (a, a_first, a_last, b, b_first, b_last)",
                               key=f"zones[{k}]", value=zone)
    ia, ib = _robot_index(names, a), _robot_index(names, b)
    if ia == ib:
        raise StationError("a zone joins two different robots", key=f"zones[{k}]", value=zone)
    return ia, int(af), int(al), ib, int(bf), int(bl)


def _parse_first(names, zones, raw_zones, orders):
    nz = len(zones)
    first: list = [None] * nz
    if orders is None:
        for z, zone in enumerate(raw_zones):
            if isinstance(zone, Mapping) and zone.get("first") is not None:
                first[z] = zone["first"]
    elif isinstance(orders, Mapping):
        for z, r in orders.items():
            first[int(z)] = r
    else:
        items = list(orders)
        if items and all(isinstance(it, Sequence) and not isinstance(it, str) and len(it) == 2
                         for it in items):
            for z, r in items:
                first[int(z)] = r
        else:
            if len(items) != nz:
                raise StationError("orders must give the first robot of every zone", key="orders",
                                   value=len(items), fix=f"give {nz} entries")
            first = items
    out = []
    for z, r in enumerate(first):
        if r is None:
            raise StationError("zone has no order", key=f"orders[{z}]",
                               fix="give the robot entering the zone first")
        i = _robot_index(names, r)
        a, _, _, b, _, _ = zones[z]
        if i not in (a, b):
            raise StationError("the first robot of a zone must be one of its two robots",
                               key=f"orders[{z}]", value=r)
        out.append(i)
    return tuple(out)


def _parse_starts(names, durations, starts):
    if isinstance(starts, Mapping):
        lists = [starts[n] if n in starts else starts[str(n)] for n in names]
    else:
        lists = list(starts)
    if len(lists) != len(names):
        raise StationError("starts must be given for every robot", key="starts", value=len(lists))
    arrays = []
    for name, lst, d in zip(names, lists, durations):
        arr = np.asarray(lst, dtype=float).reshape(-1)
        if arr.size != d.size:
            raise StationError("one start time per segment", key=f"starts[{name}]",
                               value=arr.size, fix=f"give {d.size} start times")
        if arr.size and np.any(arr[1:] < arr[:-1] + d[:-1] - TIME_TOL):
            raise StationError("a segment starts before the previous one ends", key=f"starts[{name}]")
        if arr.size and arr[0] < -TIME_TOL:
            raise StationError("start times must be >= 0", key=f"starts[{name}]", value=float(arr[0]))
        arrays.append(arr)
    return tuple(arrays)


def normalize(durations, zones, orders=None, starts=None, *, positive: bool = False) -> SyncInput:
    """Check the plain-data input and return a :class:`SyncInput` (StationError on bad input).

    ``positive``: require every duration > 0 (synchronization needs it: with zero-length segments
    signals set and waited at the same instant could form a cycle)."""
    names, durs = _parse_durations(durations)
    if positive:
        for n, d in zip(names, durs):
            if d.size and d.min() <= 0:
                raise StationError("segment durations must be > 0", key=f"durations[{n}]",
                                   value=float(d.min()),
                                   fix="merge zero-length segments with a neighbour")
    raw_zones = list(zones)
    zs = tuple(_parse_zone(names, zone, k) for k, zone in enumerate(raw_zones))
    for k, (a, af, al, b, bf, bl) in enumerate(zs):
        for r, f, l in ((a, af, al), (b, bf, bl)):
            if not (0 <= f <= l < durs[r].size):
                raise StationError("zone segments out of range", key=f"zones[{k}]", value=(f, l),
                                   fix=f"robot {names[r]} has segments 0..{durs[r].size - 1}")
    first = None
    if orders is not None or any(isinstance(z, Mapping) and z.get("first") is not None
                                 for z in raw_zones):
        first = _parse_first(names, zs, raw_zones, orders)
    st = None if starts is None else _parse_starts(names, durs, starts)
    return SyncInput(names, durs, zs, first, st)


def from_plan(plan: dict) -> dict:
    """Plain-data arguments from a plan.json dict: ``{"durations", "kinds", "zones", "orders",
    "starts"}`` (starts = the executed segment starts of the plan)."""
    robots = plan["robots"]
    durations = {r["name"]: [float(s["duration"]) for s in r["segments"]] for r in robots}
    kinds = {r["name"]: [s["kind"] for s in r["segments"]] for r in robots}
    starts = {r["name"]: [float(s["start"]) for s in r["segments"]] for r in robots}
    zones = list(plan.get("zones", []))
    orders = {z: zone["first"] for z, zone in enumerate(zones) if zone.get("first") is not None}
    return {"durations": durations, "kinds": kinds, "zones": zones,
            "orders": orders if len(orders) == len(zones) else None, "starts": starts}
