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


@numba.njit(cache=True)
def pair_margin_bound(a0, a1, ra, b0, b1, rb, clearance, sig_a, sig_b, ha, hb):
    """One query of the two-robot check: (min margin, lower bound of the margin on the rectangle).

    margin_ij = d_ij - clearance at the rectangle centre; the bound is
    min_ij margin_ij - sig_a[i] * ha - sig_b[j] * hb (sig: per-capsule motion bounds, m per unit s).
    """
    m = np.inf
    lb = np.inf
    for i in range(a0.shape[0]):
        for j in range(b0.shape[0]):
            d = _segment_distance(a0[i], a1[i], b0[j], b1[j]) - ra[i] - rb[j] - clearance
            if d < m:
                m = d
            v = d - sig_a[i] * ha - sig_b[j] * hb
            if v < lb:
                lb = v
    return m, lb


# ---- capsule vs primitive environment shapes (box, sphere, capsule) ------------------------------
PRIM_BOX, PRIM_SPHERE, PRIM_CAPSULE = 0, 1, 2


@numba.njit(cache=True)
def _segment_box_sq(p0, d, h):
    """Squared distance between the segment p0 + t d (t in [0,1]) and the box |x_k| <= h_k, in the
    box frame. Exact: between consecutive breakpoints (where a coordinate crosses a face plane) the
    squared distance is one quadratic in t, minimized in closed form on each piece."""
    ts = np.empty(8)
    n = 0
    ts[n] = 0.0; n += 1
    ts[n] = 1.0; n += 1
    for k in range(3):
        if d[k] != 0.0:
            for sgn in (-1.0, 1.0):
                t = (sgn * h[k] - p0[k]) / d[k]
                if 0.0 < t < 1.0:
                    ts[n] = t; n += 1
    # insertion sort of the n breakpoints
    for i in range(1, n):
        v = ts[i]
        j = i - 1
        while j >= 0 and ts[j] > v:
            ts[j + 1] = ts[j]
            j -= 1
        ts[j + 1] = v
    best = np.inf
    for s in range(n - 1):
        lo = ts[s]
        hi = ts[s + 1]
        tm = 0.5 * (lo + hi)
        A = 0.0; B = 0.0; C = 0.0
        for k in range(3):
            x = p0[k] + tm * d[k]
            if x > h[k]:
                al = p0[k] - h[k]
            elif x < -h[k]:
                al = p0[k] + h[k]
            else:
                continue
            be = d[k]
            A += be * be; B += 2.0 * al * be; C += al * al
        if A > 0.0:
            t = min(max(-B / (2.0 * A), lo), hi)
        else:
            t = lo
        f = (A * t + B) * t + C
        if f < best:
            best = f
    return max(best, 0.0)


@numba.njit(cache=True)
def env_prim_bounds(a, b, r, caps_idx, kind, R, t, h, lo, hi, cap, stop_below):
    """Lower bounds on capsule-vs-primitive distances (m), per capsule -> (len(a),) (+inf for
    capsules not in caps_idx).

    a, b (k,3), r (k,): world capsules; shapes j: kind[j] (PRIM_*), world pose R[j] (3,3), t[j] (3,),
    h[j] (3,) = box half sizes | (radius, 0, 0) sphere | (radius, 0, half length) capsule along z;
    lo, hi (n,3): world AABBs. Exact where below cap[i] (the AABB gap bounds the rest). Once a
    capsule is below stop_below the remaining capsules are skipped (+inf): callers then only use
    the fact that a violation exists.
    """
    k = a.shape[0]
    out = np.full(k, np.inf)
    n = kind.shape[0]
    pa = np.empty(3)
    dd = np.empty(3)
    for ii in range(caps_idx.shape[0]):
        i = caps_idx[ii]
        best = np.inf
        ri = r[i]
        for j in range(n):
            g2 = 0.0
            for c in range(3):
                l = min(a[i, c], b[i, c]) - ri
                u = max(a[i, c], b[i, c]) + ri
                gap = max(lo[j, c] - u, l - hi[j, c], 0.0)
                g2 += gap * gap
            g = np.sqrt(g2)
            if g >= best:
                continue
            if g >= cap[i]:
                best = g
                continue
            # capsule segment in the shape frame
            for c in range(3):
                s0 = 0.0
                s1 = 0.0
                for m in range(3):
                    s0 += R[j, m, c] * (a[i, m] - t[j, m])
                    s1 += R[j, m, c] * (b[i, m] - t[j, m])
                pa[c] = s0
                dd[c] = s1 - s0
            if kind[j] == 0:
                dist = np.sqrt(_segment_box_sq(pa, dd, h[j])) - ri
            elif kind[j] == 1:
                z0 = np.zeros(3)
                dist = _segment_distance(pa, pa + dd, z0, z0) - ri - h[j, 0]
            else:
                e0 = np.zeros(3)
                e1 = np.zeros(3)
                e0[2] = -h[j, 2]
                e1[2] = h[j, 2]
                dist = _segment_distance(pa, pa + dd, e0, e1) - ri - h[j, 0]
            if dist < best:
                best = dist
        out[i] = best
        if best < stop_below:
            break
    return out
