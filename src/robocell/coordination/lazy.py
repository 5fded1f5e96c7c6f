"""The lazy coordination loop (thesis section 2.5, Fig. 2.8), against an abstract collision oracle.

    solve with the zones known so far (unknown segment pairs are optimistically free)
    -> for every robot pair, the pieces of the schedule's path in the coordination diagram:
       both robots running (cell (i, j)), one standing at a via-point while the other runs
       (cells (i-1, j) and (i, j)), both standing (up to four cells)
    -> a piece is certified when one closed cell containing it is known free; otherwise ask the
       oracle about the unknown cells containing it, until one is free
    -> colliding cells become zones (maximal rectangles, lossless, see ``cells``); repeat until
       every piece is certified.
A piece whose cells are all colliding is impossible inside the diagram (the zones forbid it) but
can occur on its border: a robot standing at its start before segment 0, or at its end after its
last segment, while the other runs a segment colliding with that first/last segment. A plain zone
cannot forbid those waits; a zone with a fixed order does exactly (``_border_zone``), so the loop
adds one and repeats. ``uncertified`` stays empty unless that ever fails (it would be a bug).

By the relaxation theorem (thesis eq. 2.3/2.4) a certified schedule that is optimal for the relaxed
problem is optimal for the full one.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Iterable, Mapping, Sequence

import numpy as np

from robocell.result import SolveResult

from .cells import zones_from_cells
from .problem import CoordinationProblem, Zone, check_schedule
from .solve import solve_coordination

Oracle = Callable[[str, int, str, int], bool]  # (robot_a, seg_a, robot_b, seg_b) -> colliding?


@dataclass(frozen=True)
class LazyResult:
    result: SolveResult                                  # the last solve (certified schedule if certified)
    zones: list[Zone]                                    # zones from every colliding cell found
    checked: dict[tuple[str, str], dict[tuple[int, int], bool]]  # oracle answers, True = colliding
    iterations: int
    certified: bool = True                               # every piece of the path covered by a free cell
    uncertified: list = field(default_factory=list)
    # pieces no zone could forbid: ((ra, rb), (side, via-point), cells of ra, cells of rb)
    num_segment_pairs: int = 0
    problem: CoordinationProblem | None = None           # the problem with all zones found

    @property
    def num_checked(self) -> int:
        return sum(len(v) for v in self.checked.values())

    def plan_json(self) -> dict:
        """The "coordination" block of plan.json (docs/contracts.md)."""
        return {"pairs": [{"a": a, "b": b, "cells": [[i, j, bool(c)] for (i, j), c in sorted(cells.items())]}
                          for (a, b), cells in self.checked.items() if cells],
                "num_segment_pairs": self.num_segment_pairs, "num_checked": self.num_checked,
                "iterations": self.iterations}


def path_pieces(sa: Sequence[float], da: Sequence[float], sb: Sequence[float], db: Sequence[float],
                tol: float = 1e-9):
    """Pieces of the two robots' joint timeline: list of (cells_a, cells_b, border) where cells_x are
    the segment indices of robot x whose closed cells contain the piece, border = (robot side 'a' or
    'b', via-point) when that robot stands at its start or end, else None. Time intervals shorter
    than `tol` are ignored."""
    sa, da, sb, db = (np.asarray(x, dtype=float) for x in (sa, da, sb, db))
    ea, eb = sa + da, sb + db
    t = np.unique(np.concatenate(([0.0], sa, ea, sb, eb)))
    t = t[t <= max(ea[-1], eb[-1]) + tol]
    lengths = np.diff(t)
    mids = (t[:-1] + t[1:])[lengths > tol] / 2

    def state(s, e, tm):
        n = len(s)
        idx = np.searchsorted(s, tm, side="right") - 1
        out = []
        for k, x in zip(idx, tm):
            if k >= 0 and x < e[k]:
                out.append(((int(k),), None))                   # running segment k
            else:
                v = int(k) + 1                                  # standing at via-point v
                cells = tuple(c for c in (v - 1, v) if 0 <= c < n)
                out.append((cells, v if v in (0, n) else None))
        return out

    A, B = state(sa, ea, mids), state(sb, eb, mids)
    pieces = []
    for (ca, border_a), (cb, border_b) in zip(A, B):
        border = ("a", border_a) if border_a is not None else (("b", border_b) if border_b is not None else None)
        pieces.append((ca, cb, border))
    # consecutive identical pieces are the same check
    out = []
    for p in pieces:
        if not out or out[-1] != p:
            out.append(p)
    return out


def _border_zone(pair, border, ca, cb, na, nb) -> Zone:
    """Fixed-order zone forbidding a robot to stand at its start (end) while the other runs (or
    stands before) a segment whose cell with the first (last) segment collides.

    Standing at the start is covered only by the cells of segment 0: the other robot's segment j
    must then start after segment 0 ends ("first" = the standing robot), exactly what the
    collision requires. Standing at the end (after segment n-1): the other's segment must end
    before segment n-1 starts."""
    side, v = border
    x, nx, cy = (pair[0], na, cb) if side == "a" else (pair[1], nb, ca)
    y = pair[1] if side == "a" else pair[0]
    at_start = v == 0
    # the other robot runs segment cy[0], or stands between cy[0] and cy[1]: then take the segment
    # it just finished (start case) or is about to run (end case)
    j = cy[0] if len(cy) == 1 or at_start else cy[1]
    i = 0 if at_start else nx - 1
    first = x if at_start else y
    if side == "a":
        return Zone(pair[0], i, i, pair[1], j, j, first)
    return Zone(pair[0], j, j, pair[1], i, i, first)


def coordinate_lazy(durations: Mapping[str, Sequence[float]], oracle: Oracle,
                    candidates: Iterable[tuple[str, int, str, int]] | None = None, *,
                    method: str | Callable = "bnb", time_limit: float = 30.0, seed: int = 0,
                    max_iterations: int = 1000,
                    known: Mapping[tuple[str, int, str, int], bool] | None = None,
                    fixed_zones: Sequence[Zone] = ()) -> LazyResult:
    """Lazy loop: ask `oracle` only about segment pairs the schedule needs (see module docstring).

    durations: robot -> segment durations (s), in a fixed robot order; pairs are (earlier, later).
    candidates: the segment pairs that may collide; all others are known free (never asked).
    time_limit: total seconds for all solves.
    known: oracle answers already known (True = colliding); their colliding cells are zones from
    the first solve on, and they are never asked again.
    fixed_zones: zones that hold whatever the oracle says, e.g. precedences between tasks of two
    robots as zones with a fixed order; they come first in every problem solved.
    """
    robots = list(durations)
    rindex = {r: k for k, r in enumerate(robots)}
    pairs = [(robots[x], robots[y]) for x in range(len(robots)) for y in range(x + 1, len(robots))]
    cand: dict[tuple[str, str], set] | None = None
    if candidates is not None:
        cand = {p: set() for p in pairs}
        for ra, i, rb, j in candidates:
            if rindex[ra] > rindex[rb]:
                ra, i, rb, j = rb, j, ra, i
            cand[(ra, rb)].add((int(i), int(j)))
    checked: dict[tuple[str, str], dict[tuple[int, int], bool]] = {p: {} for p in pairs}
    zones_by_pair: dict[tuple[str, str], list[Zone]] = {p: [] for p in pairs}
    forced: dict[tuple[str, str], set[Zone]] = {p: set() for p in pairs}
    for (ra, i, rb, j), coll in (known or {}).items():
        if rindex[ra] > rindex[rb]:
            ra, i, rb, j = rb, j, ra, i
        checked[(ra, rb)][(int(i), int(j))] = bool(coll)
    for pair in pairs:
        coll = [c for c, v in checked[pair].items() if v]
        if coll:
            zones_by_pair[pair] = zones_from_cells(pair[0], pair[1], coll)
    deadline = time.perf_counter() + time_limit
    base = [(r, list(durations[r])) for r in robots]

    def free(pair, cell):
        if cand is not None and cell not in cand[pair]:
            return True
        v = checked[pair].get(cell)
        return None if v is None else (not v)

    it = 0
    while True:
        it += 1
        zones = list(fixed_zones) + [z for p in pairs for z in zones_by_pair[p]]
        problem = CoordinationProblem(base, zones)
        res = solve_coordination(problem, method=method, seed=seed,
                                 time_limit=max(0.1, deadline - time.perf_counter()))
        if not res.solution:  # infeasible (fixed border orders that deadlock) or no solution in time
            num_pairs = sum(len(durations[a]) * len(durations[b]) for a, b in pairs)
            return LazyResult(res, list(problem.zones), checked, it, False, [], num_pairs, problem)
        starts = res.solution["starts"]
        changed, uncertified = set(), []
        for pair in pairs:
            ra, rb = pair
            # pieces in one cell first: their answers often certify the multi-cell pieces too
            pieces = sorted(path_pieces(starts[ra], durations[ra], starts[rb], durations[rb]),
                            key=lambda piece: len(piece[0]) * len(piece[1]))
            for ca, cb, border in pieces:
                cells = [(i, j) for i in ca for j in cb]
                status = [free(pair, c) for c in cells]
                if any(s is True for s in status):
                    continue
                covered = False
                for c, s in zip(cells, status):
                    if s is None:
                        coll = bool(oracle(ra, c[0], rb, c[1]))
                        checked[pair][c] = coll
                        if not coll:
                            covered = True
                            break
                        changed.add(pair)
                if not covered and pair not in changed:
                    # all cells known colliding before this solve: only possible on the border,
                    # a robot standing at its start / end; fix the order that forbids it
                    if border is None:  # pragma: no cover - would be a solver or zone bug
                        raise AssertionError(f"schedule violates the zones of {pair}: cells {ca} x {cb}")
                    z = _border_zone(pair, border, ca, cb, len(durations[ra]), len(durations[rb]))
                    if z in forced[pair]:  # both robots standing at their starts, say: report it
                        uncertified.append((pair, border, ca, cb))
                    else:
                        forced[pair].add(z)
                        changed.add(pair)
        for pair in changed:
            coll = [c for c, v in checked[pair].items() if v]
            zones_by_pair[pair] = zones_from_cells(pair[0], pair[1], coll) + sorted(
                forced[pair], key=lambda z: (z.a_first, z.b_first))
        if not changed or it >= max_iterations or time.perf_counter() > deadline:
            break
    zones = list(fixed_zones) + [z for p in pairs for z in zones_by_pair[p]]
    full = CoordinationProblem(base, zones)
    certified = not changed and not uncertified
    assert not certified or check_schedule(full, starts) == []
    num_pairs = sum(len(durations[a]) * len(durations[b]) for a, b in pairs)
    return LazyResult(res, zones, checked, it, certified, uncertified, num_pairs, full)


def zones_from_oracle(durations: Mapping[str, Sequence[float]], oracle: Oracle,
                      candidates: Iterable[tuple[str, int, str, int]] | None = None):
    """The eager alternative to the lazy loop: ask `oracle` about every (candidate) segment pair.

    Returns (zones, checked) in the formats of LazyResult: zones from maximal rectangles of the
    colliding cells, checked = {(ra, rb): {(i, j): colliding}}.
    """
    robots = list(durations)
    rindex = {r: k for k, r in enumerate(robots)}
    checked: dict[tuple[str, str], dict[tuple[int, int], bool]] = {}
    if candidates is None:
        todo = [(a, i, b, j) for x, a in enumerate(robots) for b in robots[x + 1:]
                for i in range(len(durations[a])) for j in range(len(durations[b]))]
    else:
        todo = []
        for ra, i, rb, j in candidates:
            if rindex[ra] > rindex[rb]:
                ra, i, rb, j = rb, j, ra, i
            todo.append((ra, int(i), rb, int(j)))
    for x, a in enumerate(robots):
        for b in robots[x + 1:]:
            checked[(a, b)] = {}
    for ra, i, rb, j in todo:
        if (i, j) not in checked[(ra, rb)]:
            checked[(ra, rb)][(i, j)] = bool(oracle(ra, i, rb, j))
    zones = [z for (a, b), cells in checked.items()
             for z in zones_from_cells(a, b, [c for c, v in cells.items() if v])]
    return zones, checked
