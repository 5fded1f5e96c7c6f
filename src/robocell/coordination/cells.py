"""Colliding cells of a pairwise coordination diagram -> rectangular zones, without loss.

Cell (i, j) of robots a, b is the closed set {segment i of a} x {segment j of b}; a certified check
says it is free (no collision anywhere in the closed cell, both end configurations included) or
colliding. A schedule is certified only if every point of its path in the diagram lies in some
*free* closed cell. A point strictly inside cell (i, j) lies only in that cell; a point where robot a
stands at via-point i (between segments i-1 and i) while b runs segment j lies in cells (i-1, j)
and (i, j); a point where both stand lies in up to four cells.

Hence two *consecutive* colliding cells (i-1, j), (i, j) must be merged into one zone a: [i-1, i],
b: [j, j]: kept as two zones, they would allow robot a to wait at via-point i while b runs segment
j, a situation no free cell certifies (the segment-pair checks cannot tell whether the standing
configuration collides). Merging loses nothing that the checks could certify. Conversely a
rectangle may only contain colliding cells: a zone over a free cell would forbid a certified
schedule. The exact forbidden set is therefore the union of the open rectangles of all *maximal*
all-colliding rectangles, which is what ``zones_from_cells`` returns (one zone per maximal
rectangle; zones may overlap).

Caveat at the diagram border: a robot standing at its start (before segment 0) or at its end (after
its last segment) lies in a single column of cells; a zone does not forbid waiting there, so the
lazy loop reports such waits against a colliding cell as uncertified instead of hiding them.
"""
from __future__ import annotations

from typing import Iterable

import numpy as np
from numba import njit


def maximal_rectangles(mask: np.ndarray) -> list[tuple[int, int, int, int]]:
    """All maximal all-True axis-aligned rectangles of a boolean matrix, as (i0, i1, j0, j1)
    inclusive (compiled; `maximal_rectangles_reference` is the plain version it is tested on)."""
    mask = np.ascontiguousarray(mask, dtype=np.bool_)
    if mask.size == 0 or not mask.any():
        return []
    return [tuple(int(v) for v in row) for row in _maximal_rectangles(mask)]


@njit(cache=True)
def _all_true(mask, i0, i1, j):
    for r in range(i0, i1 + 1):
        if not mask[r, j]:
            return False
    return True


@njit(cache=True)
def _maximal_rectangles(mask):
    n, m = mask.shape
    out = np.empty((16, 4), np.int64)
    k = 0
    col_and = np.empty(n, np.bool_)
    for j0 in range(m):
        col_and[:] = True
        for j1 in range(j0, m):
            any_row = False
            for i in range(n):
                col_and[i] = col_and[i] and mask[i, j1]
                any_row = any_row or col_and[i]
            if not any_row:
                break
            i = 0
            while i < n:       # maximal runs of rows where columns j0..j1 all collide
                if not col_and[i]:
                    i += 1
                    continue
                i0 = i
                while i < n and col_and[i]:
                    i += 1
                i1 = i - 1
                left = j0 > 0 and _all_true(mask, i0, i1, j0 - 1)
                right = j1 + 1 < m and _all_true(mask, i0, i1, j1 + 1)
                if not left and not right:
                    if k == out.shape[0]:
                        grown = np.empty((2 * k, 4), np.int64)
                        grown[:k] = out
                        out = grown
                    out[k, 0] = i0
                    out[k, 1] = i1
                    out[k, 2] = j0
                    out[k, 3] = j1
                    k += 1
    return out[:k]


def maximal_rectangles_reference(mask: np.ndarray) -> list[tuple[int, int, int, int]]:
    """maximal_rectangles in plain numpy (the reference of the compiled version)."""
    mask = np.asarray(mask, dtype=bool)
    n, m = mask.shape
    out = []
    if not mask.any():
        return out
    for j0 in range(m):
        col_and = np.ones(n, dtype=bool)
        for j1 in range(j0, m):
            col_and &= mask[:, j1]
            if not col_and.any():
                break
            # maximal runs of rows where columns j0..j1 are all colliding
            padded = np.concatenate(([False], col_and, [False]))
            d = np.diff(padded.astype(np.int8))
            for i0, i1 in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1):
                left = j0 > 0 and mask[i0:i1 + 1, j0 - 1].all()
                right = j1 + 1 < m and mask[i0:i1 + 1, j1 + 1].all()
                if not left and not right:
                    out.append((int(i0), int(i1), int(j0), int(j1)))
    return out


def zones_from_cells(a: str, b: str, colliding: Iterable[tuple[int, int]]):
    """Zones (one per maximal rectangle) for the colliding cells (i of a, j of b)."""
    from .problem import Zone

    cells = sorted(set((int(i), int(j)) for i, j in colliding))
    if not cells:
        return []
    i_min = min(i for i, _ in cells)
    j_min = min(j for _, j in cells)
    i_max = max(i for i, _ in cells)
    j_max = max(j for _, j in cells)
    mask = np.zeros((i_max - i_min + 1, j_max - j_min + 1), dtype=bool)
    for i, j in cells:
        mask[i - i_min, j - j_min] = True
    return [Zone(a, i0 + i_min, i1 + i_min, b, j0 + j_min, j1 + j_min)
            for i0, i1, j0, j1 in maximal_rectangles(mask)]
