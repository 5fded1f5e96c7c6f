"""Random station-like coordination instances (documented in docs/coordination.md).

``random_instance(num_robots, num_segments, seed, near_width=0.2, num_random_zones=0)``:
robots stand around a car body in a ring; robot r shares a border with robots r-1 and r+1. Each
segment k of robot r has a lateral position p in [0, 1] (0 = at the left neighbour's border,
1 = at the right neighbour's), a smooth random walk along the program (real paths are
continuous). Segment i of r and segment j of r+1 collide when p_r[i] > 1 - near_width and
p_{r+1}[j] < near_width (both work near their shared border); the colliding cells become zones by
``zones_from_cells`` (maximal rectangles, lossless). With two robots there is one border.
``num_random_zones`` further zones join random robot pairs on random short segment ranges (1-3
segments each side), spread uniformly. Durations: motion/process-like values 0.3-2.0 s rounded to
milliseconds. Deterministic for a given seed.
"""
from __future__ import annotations

import numpy as np

from .cells import zones_from_cells
from .problem import CoordinationProblem, Zone


def random_instance(num_robots: int, num_segments: int | tuple[int, int], seed: int = 0, *,
                    near_width: float = 0.2, num_random_zones: int = 0) -> CoordinationProblem:
    rng = np.random.default_rng(seed)
    names = [f"R{r + 1}" for r in range(num_robots)]
    lens = []
    for _ in range(num_robots):
        if isinstance(num_segments, tuple):
            lens.append(int(rng.integers(num_segments[0], num_segments[1] + 1)))
        else:
            lens.append(int(num_segments))
    durations = [np.round(rng.uniform(0.3, 2.0, n), 3).tolist() for n in lens]
    pos = []
    for n in lens:
        p = np.empty(n)
        p[0] = rng.uniform(0.2, 0.8)
        for k in range(1, n):
            p[k] = np.clip(p[k - 1] + rng.normal(0, 0.25), 0.0, 1.0)
        pos.append(p)
    zones: list[Zone] = []
    borders = [(r, (r + 1) % num_robots) for r in range(num_robots)] if num_robots > 2 else (
        [(0, 1)] if num_robots == 2 else [])
    for r, s in borders:
        near_r = np.flatnonzero(pos[r] > 1 - near_width)
        near_s = np.flatnonzero(pos[s] < near_width)
        cells = [(int(i), int(j)) for i in near_r for j in near_s]
        zones += zones_from_cells(names[r], names[s], cells)
    for _ in range(num_random_zones if num_robots >= 2 else 0):
        r, s = rng.choice(num_robots, 2, replace=False)
        la, lb = rng.integers(1, 4, size=2)
        a0 = int(rng.integers(0, max(1, lens[r] - la + 1)))
        b0 = int(rng.integers(0, max(1, lens[s] - lb + 1)))
        zones.append(Zone(names[r], a0, min(lens[r] - 1, a0 + int(la) - 1),
                          names[s], b0, min(lens[s] - 1, b0 + int(lb) - 1)))
    return CoordinationProblem(zip(names, durations), zones)
