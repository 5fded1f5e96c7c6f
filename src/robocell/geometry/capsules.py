"""Capsule and segment distances, compiled with numba (the inner loop of every robot-robot query).

A capsule is the set of points within `radius` of the segment [p0, p1]. The distance between two
capsules is the distance between their segments minus both radii; it is negative when they overlap
(then it is a lower bound on minus the penetration depth, which is all the certified checks need).
Units: metres. These functions are cross-tested against coal in tests/geometry.
"""
from __future__ import annotations

import numba
import numpy as np

_EPS = 1e-12


@numba.njit(cache=True, fastmath=False)
def _segment_distance(p0, p1, q0, q1):
    """Distance between segments [p0,p1] and [q0,q1] (closest points, Ericson 5.1.9)."""
    d1x = p1[0] - p0[0]; d1y = p1[1] - p0[1]; d1z = p1[2] - p0[2]
    d2x = q1[0] - q0[0]; d2y = q1[1] - q0[1]; d2z = q1[2] - q0[2]
    rx = p0[0] - q0[0]; ry = p0[1] - q0[1]; rz = p0[2] - q0[2]
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    if a <= _EPS and e <= _EPS:
        s = 0.0
        t = 0.0
    elif a <= _EPS:
        s = 0.0
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = d1x * rx + d1y * ry + d1z * rz
        if e <= _EPS:
            t = 0.0
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = d1x * d2x + d1y * d2y + d1z * d2z
            denom = a * e - b * b
            if denom > _EPS * a * e:
                s = min(max((b * f - c * e) / denom, 0.0), 1.0)
            else:
                s = 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t = 1.0
                s = min(max((b - c) / a, 0.0), 1.0)
    dx = rx + d1x * s - d2x * t
    dy = ry + d1y * s - d2y * t
    dz = rz + d1z * s - d2z * t
    return np.sqrt(dx * dx + dy * dy + dz * dz)


@numba.njit(cache=True)
def segment_distance(p0, p1, q0, q1):
    """Distance (m) between the segments [p0, p1] and [q0, q1], each (3,)."""
    return _segment_distance(p0, p1, q0, q1)


@numba.njit(cache=True)
def capsule_distance_matrix(a0, a1, ra, b0, b1, rb):
    """Signed distances (m) between every capsule of set A and of set B -> (ka, kb).

    a0, a1: (ka, 3) segment ends, ra: (ka,) radii; likewise for B.
    """
    ka = a0.shape[0]
    kb = b0.shape[0]
    out = np.empty((ka, kb))
    for i in range(ka):
        for j in range(kb):
            out[i, j] = _segment_distance(a0[i], a1[i], b0[j], b1[j]) - ra[i] - rb[j]
    return out


@numba.njit(cache=True)
def capsule_pair_distances(a0, a1, ra, b0, b1, rb, ia, ib):
    """Signed distances (m) of the listed capsule pairs (ia[k] of A, ib[k] of B) -> (len(ia),)."""
    n = ia.shape[0]
    out = np.empty(n)
    for k in range(n):
        i = ia[k]
        j = ib[k]
        out[k] = _segment_distance(a0[i], a1[i], b0[j], b1[j]) - ra[i] - rb[j]
    return out


@numba.njit(cache=True)
def batched_pair_min(A0, A1, ra, B0, B1, rb, ia, ib):
    """Minimum signed distance of listed capsule pairs for many configurations.

    A0, A1: (n, ka, 3), B0, B1: (n, kb, 3) capsule ends per configuration -> (n,).
    """
    n = A0.shape[0]
    out = np.empty(n)
    for c in range(n):
        best = np.inf
        for k in range(ia.shape[0]):
            i = ia[k]
            j = ib[k]
            d = _segment_distance(A0[c, i], A1[c, i], B0[c, j], B1[c, j]) - ra[i] - rb[j]
            if d < best:
                best = d
        out[c] = best
    return out
