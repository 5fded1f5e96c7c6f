"""Random coordination instances with a feasible schedule (for tests, fixtures and benchmarks)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robocell.sync.timing import EventGraph


@dataclass(frozen=True)
class Instance:
    """Plain-data coordination instance and a schedule that respects its zone orders."""

    durations: dict        # name -> list of segment durations (motion, process, motion, ...)
    kinds: dict            # name -> list of "motion" | "process"
    zones: list            # (a, a_first, a_last, b, b_first, b_last)
    orders: dict           # zone index -> first robot name
    starts: dict           # name -> list of segment start times


def random_instance(seed: int = 0, *, num_robots: int = 3, num_tasks: int = 4,
                    num_zones: int = 5, max_zone_len: int = 3, idle: float = 0.0) -> Instance:
    """Robots alternate motion and process segments (``2 * num_tasks + 1`` segments: motions to
    each task and back home).  Zones join random segment ranges of random robot pairs; orders
    are random but acyclic; starts are the earliest schedule with those orders, plus (``idle`` >
    0) random idle times before some segments."""
    rng = np.random.default_rng(seed)
    names = [f"R{r + 1}" for r in range(num_robots)]
    durations, kinds = {}, {}
    for n in names:
        d, k = [], []
        for t in range(num_tasks):
            d += [round(float(rng.uniform(0.4, 2.0)), 3), round(float(rng.uniform(0.5, 1.5)), 3)]
            k += ["motion", "process"]
        d.append(round(float(rng.uniform(0.4, 2.0)), 3))
        k.append("motion")
        durations[n], kinds[n] = d, k
    m = 2 * num_tasks + 1
    zones = []
    for _ in range(num_zones if num_robots >= 2 else 0):
        a, b = rng.choice(num_robots, size=2, replace=False)
        la, lb = rng.integers(1, max_zone_len + 1, size=2)
        fa, fb = rng.integers(0, m - la + 1), rng.integers(0, m - lb + 1)
        zones.append((names[a], int(fa), int(fa + la - 1), names[b], int(fb), int(fb + lb - 1)))
    sizes = [m] * num_robots
    idx = {n: r for r, n in enumerate(names)}
    for attempt in range(50):
        if attempt < 49:
            first = [z[0] if rng.random() < 0.5 else z[3] for z in zones]
        else:  # fall back to a robot priority order: always acyclic
            first = [min(z[0], z[3], key=idx.get) for z in zones]
        arcs = []
        for z, f in zip(zones, first):
            a, af, al, b, bf, bl = z
            arcs.append((idx[a], al, idx[b], bf) if f == a else (idx[b], bl, idx[a], af))
        try:
            graph = EventGraph(sizes, arcs)
            break
        except RuntimeError:
            continue
    flat = np.concatenate([durations[n] for n in names]) if names else np.zeros(0)
    st = graph.starts(flat)
    if idle > 0:
        # delay segments by random idle times, keeping every precedence (re-propagate)
        extra = np.where(rng.random(flat.size) < 0.3, rng.uniform(0, idle, flat.size), 0.0)
        st = _propagate(graph, flat, extra)
    per = graph.split(st)
    starts = {n: [float(x) for x in per[r]] for r, n in enumerate(names)}
    return Instance(durations, kinds, zones, dict(enumerate(first)), starts)


def _propagate(graph: EventGraph, d, extra):
    st = np.zeros_like(d)
    en = np.zeros_like(d)
    off = graph.offsets
    for r, k in graph.order:
        g = off[r] + k
        t = en[g - 1] if k > 0 else 0.0
        for s in graph.incoming.get((r, k), []):
            t = max(t, en[s])
        st[g] = t + extra[g]
        en[g] = st[g] + d[g]
    return st
