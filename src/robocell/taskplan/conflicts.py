"""Conflicting task configurations of different robots (the set D of the thesis, section 3.5).

Two configurations (task i1, robot r1, configuration j1) and (task i2, robot r2, configuration j2)
with i1 != i2 and r1 != r2 conflict when the two robots, standing at them, are closer than the
required robot-robot clearance: they cannot both hold their process configuration at the same time.
A balancing model may forbid choosing both (`robocell.balancing` takes such pairs as conflicts).

Distances are the capsule distances of `robocell.geometry` (links and tools, bases included), in m.
An AABB broad phase skips configuration pairs whose bounding boxes are farther apart than the
clearance; the remaining pairs get the exact minimum capsule-capsule distance (compiled loop that
skips capsule pairs whose AABB gap cannot beat the best distance found).
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from robocell.geometry.capsules import _segment_distance


@numba.njit(cache=True)
def _pair_min_pruned(A0, A1, ra, loA, hiA, B0, B1, rb, loB, hiB, I, J):
    """Exact minimum capsule distance (m) of configuration pairs (I[k] of A, J[k] of B), skipping
    capsule pairs whose AABB gap (a lower bound) is not below the best distance found so far."""
    n = I.shape[0]
    out = np.empty(n)
    for k in range(n):
        i = I[k]
        j = J[k]
        best = np.inf
        for p in range(ra.shape[0] - 1, -1, -1):       # tool and wrist first: close pairs early
            for q in range(rb.shape[0] - 1, -1, -1):
                g2 = 0.0
                for x in range(3):
                    g = max(loB[j, q, x] - hiA[i, p, x], loA[i, p, x] - hiB[j, q, x], 0.0)
                    g2 += g * g
                # the AABB gap bounds the distance from below (distance >= gap > 0 if apart)
                if (best > 0 and g2 >= best * best) or (best <= 0 and g2 > 0):
                    continue
                d = _segment_distance(A0[i, p], A1[i, p], B0[j, q], B1[j, q]) - ra[p] - rb[q]
                if d < best:
                    best = d
        out[k] = best
    return out


@dataclass(frozen=True)
class Conflict:
    """(task_a, robot_a, index into plan.configs[(task_a, robot_a)]) vs the same for b;
    distance: their capsule distance (m), below the clearance."""
    task_a: str
    robot_a: str
    config_a: int
    task_b: str
    robot_b: str
    config_b: int
    distance: float


def find_conflicts(station, plan, models: dict, *, clearance: float | None = None) -> list[Conflict]:
    """Every pair of task configurations of two different robots at two different tasks that are
    closer than `clearance` (default: the station's clearance_robot_robot), in a deterministic order
    (robot pair, task a, config a, task b, config b)."""
    c = station.requirements.clearance_robot_robot if clearance is None else float(clearance)
    # capsules of every kept configuration, per robot
    per_robot = {}
    for r in plan.robots:
        keys = [(t, k) for t in plan.tasks for k in range(len(plan.configs_for(t, r)))]
        if not keys:
            continue
        Q = np.array([plan.configs[(t, r)][k] for t, k in keys])
        a, b, rad = models[r].capsules_world_batch(Q)
        rad = np.asarray(rad, float)
        lo = np.minimum(a, b) - rad[None, :, None]        # (n, k, 3) capsule AABBs
        hi = np.maximum(a, b) + rad[None, :, None]
        per_robot[r] = (keys, a, b, rad, lo, hi)
    out: list[Conflict] = []
    names = [r for r in plan.robots if r in per_robot]
    for ia, ra in enumerate(names):
        ka, A0, A1, rad_a, cl_a, ch_a = per_robot[ra]
        lo_a, hi_a = cl_a.min(axis=1), ch_a.max(axis=1)          # (n, 3) robot AABBs
        for rb in names[ia + 1:]:
            kb, B0, B1, rad_b, cl_b, ch_b = per_robot[rb]
            lo_b, hi_b = cl_b.min(axis=1), ch_b.max(axis=1)
            gap = np.maximum(np.maximum(lo_b[None] - hi_a[:, None], lo_a[:, None] - hi_b[None]), 0)
            near = np.sqrt((gap * gap).sum(axis=2)) < c
            task_a = np.array([t for t, _ in ka])
            task_b = np.array([t for t, _ in kb])
            near &= task_a[:, None] != task_b[None, :]
            I, J = np.nonzero(near)
            if len(I) == 0:
                continue
            d = _pair_min_pruned(A0, A1, rad_a, cl_a, ch_a, B0, B1, rad_b, cl_b, ch_b,
                                 I.astype(np.int64), J.astype(np.int64))
            for i, j, dist in zip(I, J, d):
                if dist < c:
                    out.append(Conflict(ka[i][0], ra, ka[i][1], kb[j][0], rb, kb[j][1], float(dist)))
    return out
