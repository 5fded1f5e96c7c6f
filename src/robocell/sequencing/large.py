"""Large symmetric GTSP/TSP without a dense matrix: neighbour lists, 2-opt / or-opt, cluster
optimization and an iterated local search, all bounded by the time limit.

Used for GTSP-LIB / TSPLIB coordinate files with more than ``formats.MAX_NODES`` nodes (the dense
matrix would not fit: 85 900 nodes = 59 GB), where distances are computed on the fly from the
coordinates with the TSPLIB rounding rules, and for dense symmetric instances with many clusters
(``auto`` above ``AUTO_CLUSTERS`` clusters), where the GLNS-style ``lns`` does O(m^2) work per
iteration and cannot keep a short time limit.

Search (one node per cluster is chosen, the tour is an array of clusters):

1. Representatives: per cluster the node nearest to the cluster's centroid (coordinates) or its
   first node (matrix). Initial order: a Hilbert space-filling curve over the representatives
   (coordinates) or nearest neighbour (matrix).
2. Local search with don't-look bits (a queue of clusters) and K nearest-neighbour candidate lists
   (K = 8, by the chosen nodes; cKDTree on coordinates): 2-opt in both tour directions, or-opt of
   segments of 1-3 clusters inserted next to a neighbour in either orientation. The tour is an
   array; a reversal or segment move touches the shorter side only.
3. Cluster optimization: for the fixed cluster order, the best node of every cluster by a
   shortest path through the layered graph, from up to a few source nodes of the smallest cluster
   (a bounded amount of work).
4. Iterated local search: a random double bridge on a short window (segments of <= 50 clusters
   swapped), local search from its endpoints, kept when not worse, else undone; cluster
   optimization and fresh neighbour lists between batches.

Every kernel does a bounded amount of work per call and Python checks the clock between calls, so
the time limit is kept up to one call (a few ms to ~0.1 s on 17 000 clusters). Not bounded: reading
the file, building the coordinate arrays and KD-trees (~1 s on 85 900 nodes), and numba loading its
compiled cache (~1 s in a fresh process).

Lower bound (coordinates and matrix): every cluster is entered and left by two tour edges to
other clusters, so tour >= 1/2 sum_k min_{v in k} (d1(v) + d2(v)), with d1 <= d2 the two
smallest distances from v to nodes of other clusters (2 sum_k min_v d1(v) / 2 for m = 2). It is
weak (typically 70-90 % of the tour) but valid; None for GEO coordinates.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from robocell.sequencing._tour_ops import move_segment, qpush, reverse, swap_adjacent
from robocell.sequencing.params import LargeParams

AUTO_CLUSTERS = 1000       # auto sends closed symmetric instances with more clusters here,
# and those where lns's non-interruptible first construction + local search is expected to take
# more than the time limit: about max(0.5e-6 n^2, 1.5e-6 m^2) s (fitted on the CLI sweep)
LNS_START_S_PER_N2 = 0.5e-6
LNS_START_S_PER_M2 = 1.5e-6
# a TSP (one node per cluster) of up to ILS_MAX_NODES nodes goes to `ils` instead (better tours on
# TSPLIB pr1002-pcb3038 at 1 and 10 s, a dense matrix of <= 80 MB) when ils's non-interruptible
# start (nearest neighbour + first local search, about ILS_START_S_PER_N2 n^2 s: 0.45 s on 3038
# nodes) takes at most half the time limit
ILS_MAX_NODES = 3200
ILS_START_S_PER_N2 = 0.05e-6


DENSE, EUC_2D, CEIL_2D, ATT, MAN_2D, MAX_2D, GEO, EUC_3D = range(8)
MODES = {"EUC_2D": EUC_2D, "CEIL_2D": CEIL_2D, "ATT": ATT, "MAN_2D": MAN_2D, "MAX_2D": MAX_2D,
         "GEO": GEO, "EUC_3D": EUC_3D}


# ----------------------------------------------------------------------------- distances

@njit(cache=True)
def _d(i, j, mode, X, M):
    """TSPLIB distance between nodes i and j (same rules as formats._coord_matrix)."""
    if mode == DENSE:
        return M[i, j]
    if i == j:
        return 0.0
    dx = X[i, 0] - X[j, 0]
    dy = X[i, 1] - X[j, 1]
    if mode == EUC_2D:
        return np.floor(np.sqrt(dx * dx + dy * dy) + 0.5)
    if mode == CEIL_2D:
        return np.ceil(np.sqrt(dx * dx + dy * dy))
    if mode == ATT:
        r = np.sqrt((dx * dx + dy * dy) / 10.0)
        t = np.floor(r + 0.5)
        return t + 1.0 if t < r else t
    if mode == MAN_2D:
        return np.floor(abs(dx) + abs(dy) + 0.5)
    if mode == MAX_2D:
        return max(np.floor(abs(dx) + 0.5), np.floor(abs(dy) + 0.5))
    if mode == GEO:        # X = (latitude, longitude) in radians, TSPLIB conversion done
        q1 = np.cos(X[i, 1] - X[j, 1])
        q2 = np.cos(X[i, 0] - X[j, 0])
        q3 = np.cos(X[i, 0] + X[j, 0])
        arg = 0.5 * ((1.0 + q1) * q2 - (1.0 - q1) * q3)
        arg = min(1.0, max(-1.0, arg))
        return np.trunc(6378.388 * np.arccos(arg) + 1.0)
    dz = X[i, 2] - X[j, 2]        # EUC_3D
    return np.floor(np.sqrt(dx * dx + dy * dy + dz * dz) + 0.5)


@njit(cache=True)
def _tour_len(nodes, mode, X, M):
    L = nodes.shape[0]
    c = 0.0
    for k in range(L):
        c += _d(nodes[k], nodes[(k + 1) % L], mode, X, M)
    return c


@njit(cache=True)
def _pair_dists(a, b, mode, X, M):
    out = np.empty(a.shape[0])
    for k in range(a.shape[0]):
        out[k] = _d(a[k], b[k], mode, X, M)
    return out


def geo_radians(xy):
    """TSPLIB GEO: DDD.MM coordinates to radians (PI = 3.141592 as in TSPLIB95)."""
    deg = np.trunc(xy[:, :2])
    mins = xy[:, :2] - deg
    return 3.141592 * (deg + 5.0 * mins / 3.0) / 180.0


@dataclass(frozen=True, eq=False)
class CoordProblem:
    """A closed symmetric GTSP/TSP given by node coordinates (no matrix); the duck type of
    GTSPProblem that check_tour, tour_cost and the CLI need."""

    xy: np.ndarray                  # (n, 2) or (n, 3) file coordinates
    edge_weight_type: str
    clusters: list[list[int]]
    name: str = ""
    precedences: list = field(default_factory=list)
    start_cluster: int | None = None
    closed: bool = True

    def __post_init__(self):
        from robocell.errors import StationError
        etype = self.edge_weight_type
        if etype not in MODES:
            raise StationError("EDGE_WEIGHT_TYPE not supported without a matrix",
                               key="EDGE_WEIGHT_TYPE", value=etype, fix=", ".join(MODES))
        n = len(self.xy)
        flat = [v for c in self.clusters for v in c]
        if (any(not c for c in self.clusters) or len(flat) != n
                or np.any(np.bincount(np.asarray(flat, dtype=np.int64), minlength=n) != 1)):
            raise StationError("clusters must partition the nodes (every node in exactly one "
                               "non-empty cluster)", key="clusters",
                               fix="list every node once in GTSP_SET_SECTION")
        X = np.asarray(self.xy, dtype=np.float64)
        X = geo_radians(X) if etype == "GEO" else X
        object.__setattr__(self, "_X", np.ascontiguousarray(X))
        object.__setattr__(self, "mode", MODES[etype])

    @property
    def num_nodes(self) -> int:
        return self.xy.shape[0]

    @property
    def num_clusters(self) -> int:
        return len(self.clusters)

    def dist(self, i, j) -> float:
        return float(_pair_dists(np.array([i]), np.array([j]), self.mode, self._X, _NOM)[0])

    def tour_cost(self, tour) -> float:
        t = np.asarray(tour, dtype=np.int64)
        if len(t) <= 1:
            return 0.0
        return float(_tour_len(t, self.mode, self._X, _NOM))


_NOM = np.zeros((1, 1))
_NOX = np.zeros((1, 3))


# ----------------------------------------------------------------------------- construction

@njit(cache=True)
def _hilbert_keys(x, y, order):
    """Hilbert curve index of integer grid points (0 <= x, y < 2^order)."""
    n = x.shape[0]
    out = np.empty(n, dtype=np.int64)
    side = 1 << order
    for k in range(n):
        xi = x[k]
        yi = y[k]
        d = 0
        s = side >> 1
        while s > 0:
            rx = 1 if (xi & s) > 0 else 0
            ry = 1 if (yi & s) > 0 else 0
            d += s * s * ((3 * rx) ^ ry)
            if ry == 0:
                if rx == 1:
                    xi = side - 1 - xi
                    yi = side - 1 - yi
                xi, yi = yi, xi
            s >>= 1
        out[k] = d
    return out


@njit(cache=True)
def _nearest_neighbour_order(node, start, mode, X, M):
    """Greedy nearest-neighbour cluster order on the chosen nodes (O(m^2), matrix case)."""
    m = node.shape[0]
    used = np.zeros(m, dtype=np.bool_)
    order = np.empty(m, dtype=np.int64)
    cur = start
    used[cur] = True
    order[0] = cur
    for k in range(1, m):
        best = np.inf
        bc = -1
        for c in range(m):
            if not used[c]:
                dd = _d(node[cur], node[c], mode, X, M)
                if dd < best:
                    best = dd
                    bc = c
        used[bc] = True
        order[k] = bc
        cur = bc
    return order


# ----------------------------------------------------------------------------- local search

@njit(cache=True)
def _dc(a, b, node, mode, X, M):
    return _d(node[a], node[b], mode, X, M)


@njit(cache=True)
def _ls(order, pos, node, nbr, mode, X, M, queue, inq, qs, max_steps, tmp, cptr, cnodes):
    """2-opt + or-opt with neighbour lists, driven by the queue; a single cluster moved by or-opt
    (or left in place) takes its best node for the new neighbours. Returns the gain (<= 0)."""
    m = order.shape[0]
    K = nbr.shape[1]
    total = 0.0
    steps = 0
    while qs[1] > 0 and steps < max_steps:
        steps += 1
        a = queue[qs[0]]
        qs[0] = (qs[0] + 1) % m
        qs[1] -= 1
        inq[a] = False
        improved = False
        # ---- 2-opt, successor then predecessor direction
        for dr in range(2):
            pa = pos[a]
            b = order[(pa + 1) % m] if dr == 0 else order[(pa - 1) % m]
            dab = _dc(a, b, node, mode, X, M)
            for kk in range(K):
                c = nbr[a, kk]
                if c < 0:
                    break
                dac = _dc(a, c, node, mode, X, M)
                if dac >= dab:
                    continue
                pcc = pos[c]
                d = order[(pcc + 1) % m] if dr == 0 else order[(pcc - 1) % m]
                if c == b or d == a:
                    continue
                delta = dac + _dc(b, d, node, mode, X, M) - dab - _dc(c, d, node, mode, X, M)
                if delta < -1e-9:
                    if dr == 0:
                        reverse(order, pos, pos[b], pos[c])
                    else:
                        reverse(order, pos, pos[c], pos[b])
                    total += delta
                    qpush(a, queue, inq, qs)
                    qpush(b, queue, inq, qs)
                    qpush(c, queue, inq, qs)
                    qpush(d, queue, inq, qs)
                    improved = True
                    break
            if improved:
                break
        if improved:
            continue
        # ---- one cluster: best node in place or at an insertion next to a neighbour
        if cptr[a + 1] - cptr[a] > 1 and m >= 3:
            i = pos[a]
            p = order[(i - 1) % m]
            nx = order[(i + 1) % m]
            va = node[a]
            pn = node[p]
            xn = node[nx]
            old = _d(pn, va, mode, X, M) + _d(va, xn, mode, X, M)
            g = old - _d(pn, xn, mode, X, M)
            bestd = -1e-9
            bq = -2
            bv = -1
            for k in range(cptr[a], cptr[a + 1]):           # in place
                v = cnodes[k]
                dlt = _d(pn, v, mode, X, M) + _d(v, xn, mode, X, M) - old
                if dlt < bestd:
                    bestd = dlt
                    bq = -1
                    bv = v
            for kk in range(K):
                c = nbr[a, kk]
                if c < 0:
                    break
                pcc = pos[c]
                for side in range(2):
                    q1 = pcc if side == 0 else (pcc - 1) % m
                    if q1 == i or (q1 + 1) % m == i:
                        continue
                    un = node[order[q1]]
                    wn = node[order[(q1 + 1) % m]]
                    duw = _d(un, wn, mode, X, M)
                    for k in range(cptr[a], cptr[a + 1]):
                        v = cnodes[k]
                        dlt = _d(un, v, mode, X, M) + _d(v, wn, mode, X, M) - duw - g
                        if dlt < bestd:
                            bestd = dlt
                            bq = q1
                            bv = v
            if bv >= 0:
                node[a] = bv
                if bq >= 0:
                    u = order[bq]
                    w = order[(bq + 1) % m]
                    move_segment(order, pos, i, 1, bq, False, tmp)
                    qpush(u, queue, inq, qs)
                    qpush(w, queue, inq, qs)
                total += bestd
                for c in (p, nx, a):
                    qpush(c, queue, inq, qs)
                continue
        # ---- or-opt: segment starting at a, 1..3 clusters forward
        for L in range(1, 4):
            if L + 2 > m:
                break
            i = pos[a]
            s1 = a
            s2 = order[(i + L - 1) % m]
            p = order[(i - 1) % m]
            nx = order[(i + L) % m]
            g = (_dc(p, s1, node, mode, X, M) + _dc(s2, nx, node, mode, X, M)
                 - _dc(p, nx, node, mode, X, M))
            if g <= 1e-9:
                continue
            bestd = -1e-9
            bpc = -1
            brev = False
            for end in range(2):
                s = s1 if end == 0 else s2
                for kk in range(K):
                    c = nbr[s, kk]
                    if c < 0:
                        break
                    if _dc(s, c, node, mode, X, M) >= g:
                        continue
                    pcc = pos[c]
                    if (pcc - i) % m < L:
                        continue                       # c inside the segment
                    for side in range(2):
                        q1 = pcc if side == 0 else (pcc - 1) % m     # insert between q1, q1+1
                        u = order[q1]
                        w = order[(q1 + 1) % m]
                        if (q1 - i) % m < L or ((q1 + 1) % m - i) % m < L:
                            continue
                        duw = _dc(u, w, node, mode, X, M)
                        f = _dc(u, s1, node, mode, X, M) + _dc(s2, w, node, mode, X, M)
                        r = _dc(u, s2, node, mode, X, M) + _dc(s1, w, node, mode, X, M)
                        dlt = min(f, r) - duw - g
                        if dlt < bestd:
                            bestd = dlt
                            bpc = q1
                            brev = r < f
            if bpc >= 0:
                u = order[bpc]
                w = order[(bpc + 1) % m]
                move_segment(order, pos, i, L, bpc, brev, tmp)
                total += bestd
                for c in (p, nx, s1, s2, u, w):
                    qpush(c, queue, inq, qs)
                improved = True
                break
    return total


@njit(cache=True)
def _kick(order, pos, node, mode, X, M, queue, inq, qs, maxw, tmp):
    """Random double bridge on a window: ... a | B | C | d ... -> ... a | C | B | d ...
    Returns the cost change."""
    m = order.shape[0]
    lb = 1 + np.random.randint(maxw)
    lc = 1 + np.random.randint(maxw)
    if lb + lc + 2 > m:
        return 0.0
    i = np.random.randint(m)                       # B starts at i
    a = order[(i - 1) % m]
    b1 = order[i]
    b2 = order[(i + lb - 1) % m]
    c1 = order[(i + lb) % m]
    c2 = order[(i + lb + lc - 1) % m]
    d = order[(i + lb + lc) % m]
    delta = (_dc(a, c1, node, mode, X, M) + _dc(c2, b1, node, mode, X, M)
             + _dc(b2, d, node, mode, X, M) - _dc(a, b1, node, mode, X, M)
             - _dc(b2, c1, node, mode, X, M) - _dc(c2, d, node, mode, X, M))
    swap_adjacent(order, pos, i, lb, lc, tmp)
    for c in (a, b1, b2, c1, c2, d):
        qpush(c, queue, inq, qs)
    return delta


@njit(cache=True)
def _ils(order, pos, node, nbr, mode, X, M, n_iter, seed, it0, maxw, cptr, cnodes):
    """n_iter kick + local search iterations, each kept when not worse, else undone.
    Returns the total cost change (<= 0)."""
    m = order.shape[0]
    queue = np.empty(m, dtype=np.int64)
    inq = np.zeros(m, dtype=np.bool_)
    qs = np.zeros(2, dtype=np.int64)
    tmp = np.empty(m, dtype=np.int64)
    save_o = order.copy()
    save_n = node.copy()
    total = 0.0
    for it in range(n_iter):
        np.random.seed(seed + it0 + it)
        dk = _kick(order, pos, node, mode, X, M, queue, inq, qs, maxw, tmp)
        dl = _ls(order, pos, node, nbr, mode, X, M, queue, inq, qs, 1 << 40, tmp, cptr, cnodes)
        if dk + dl <= 1e-9:
            total += dk + dl
            save_o[:] = order
            save_n[:] = node
        else:
            order[:] = save_o
            node[:] = save_n
            for k in range(m):
                pos[order[k]] = k
    return total


# ----------------------------------------------------------------------------- cluster opt

@njit(cache=True)
def _cluster_opt(order, node, cptr, cnodes, mode, X, M, max_work):
    """Best node per cluster for the fixed order (layered shortest path), from the current node
    of the smallest cluster and further nodes of it while the work budget lasts. Updates node in
    place; returns the cost change (<= 0)."""
    m = order.shape[0]
    if m < 2:
        return 0.0
    r = 0
    smallest = 1 << 60
    work = 0
    for t in range(m):
        c = order[t]
        sz = cptr[c + 1] - cptr[c]
        work += sz * (cptr[order[(t + 1) % m] + 1] - cptr[order[(t + 1) % m]])
        if sz < smallest:
            smallest = sz
            r = t
    n = X.shape[0] if mode != DENSE else M.shape[0]
    cur_nodes = np.empty(m, dtype=np.int64)
    for t in range(m):
        cur_nodes[t] = node[order[t]]
    old = _tour_len(cur_nodes, mode, X, M)
    c0 = order[r]
    dist = np.empty(n)
    par = np.empty(n, dtype=np.int64)
    best = old
    bestv = np.empty(m, dtype=np.int64)
    found = False
    nsrc = cptr[c0 + 1] - cptr[c0]
    # the current node first, then the others
    srcs = np.empty(nsrc, dtype=np.int64)
    srcs[0] = node[c0]
    k2 = 1
    for k in range(cptr[c0], cptr[c0 + 1]):
        if cnodes[k] != node[c0]:
            srcs[k2] = cnodes[k]
            k2 += 1
    done = 0
    for si in range(nsrc):
        if si > 0 and done + work > max_work:
            break
        done += work
        s = srcs[si]
        dist[s] = 0.0
        prev_c = c0
        for t in range(1, m):
            cc = order[(r + t) % m]
            for k in range(cptr[cc], cptr[cc + 1]):
                u = cnodes[k]
                bd = np.inf
                bw = -1
                if t == 1:
                    bd = _d(s, u, mode, X, M)
                    bw = s
                else:
                    for kk in range(cptr[prev_c], cptr[prev_c + 1]):
                        w = cnodes[kk]
                        val = dist[w] + _d(w, u, mode, X, M)
                        if val < bd:
                            bd = val
                            bw = w
                dist[u] = bd
                par[u] = bw
            prev_c = cc
        bt = np.inf
        bu = -1
        for k in range(cptr[prev_c], cptr[prev_c + 1]):
            u = cnodes[k]
            val = dist[u] + _d(u, s, mode, X, M)
            if val < bt:
                bt = val
                bu = u
        if bt < best - 1e-9:
            best = bt
            found = True
            u = bu
            for t in range(m - 1, 0, -1):
                bestv[t] = u
                u = par[u]
            bestv[0] = s
    if not found:
        return 0.0
    for t in range(m):
        node[order[(r + t) % m]] = bestv[t]
    return best - old


def prefer_large(num_nodes: int, num_clusters: int, time_limit: float) -> bool:
    """auto's rule (for closed symmetric instances without precedences), see AUTO_CLUSTERS and
    ILS_MAX_NODES."""
    if (num_nodes == num_clusters and num_nodes <= ILS_MAX_NODES
            and ILS_START_S_PER_N2 * num_nodes ** 2 <= 0.5 * time_limit):
        return False
    if num_clusters > AUTO_CLUSTERS:
        return True
    est = max(LNS_START_S_PER_N2 * num_nodes ** 2, LNS_START_S_PER_M2 * num_clusters ** 2)
    return est > time_limit


@njit(cache=True)
def symmetric(M):
    n = M.shape[0]
    for i in range(n):
        for j in range(i + 1, n):
            if M[i, j] != M[j, i]:
                return False
    return True


@njit(cache=True)
def _integral(M):
    n = M.shape[0]
    for i in range(n):
        for j in range(n):
            if M[i, j] != np.floor(M[i, j]):
                return False
    return True


# ----------------------------------------------------------------------------- bound

@njit(cache=True)
def _dense_two_nearest(M, node_cl):
    n = M.shape[0]
    d1 = np.full(n, np.inf)
    d2 = np.full(n, np.inf)
    for i in range(n):
        for j in range(n):
            if node_cl[j] == node_cl[i]:
                continue
            v = M[i, j]
            if v < d1[i]:
                d2[i] = d1[i]
                d1[i] = v
            elif v < d2[i]:
                d2[i] = v
    return d1, d2


def _two_nearest_coords(prob: CoordProblem, node_cl, k=16):
    """Lower bounds on the (TSPLIB-rounded) distances from every node to its two nearest nodes of
    other clusters, by one KD-tree query of k neighbours in the metric of the rounding (L2, L1 for
    MAN_2D, Linf for MAX_2D; the rounding is monotone in it). When fewer than two of the k nearest
    are in other clusters, the distance to the k-th nearest node bounds the missing ones."""
    from scipy.spatial import cKDTree
    p = {MAN_2D: 1, MAX_2D: np.inf}.get(prob.mode, 2)
    pts = prob.xy
    n = len(pts)
    k = min(k, n)
    _, idx = cKDTree(pts).query(pts, k=k, p=p)
    idx = np.asarray(idx, dtype=np.int64).reshape(n, k)
    v = np.arange(n, dtype=np.int64)
    other = node_cl[idx] != node_cl[:, None]
    far = _pair_dists(v, idx[:, -1].copy(), prob.mode, prob._X, _NOM)   # k-th nearest
    d1 = far.copy()
    d2 = far.copy()
    has1 = other.any(axis=1)
    a1 = np.argmax(other, axis=1)                  # KD-tree order = increasing distance
    d1[has1] = _pair_dists(v[has1], idx[has1, a1[has1]].copy(), prob.mode, prob._X, _NOM)
    other[np.arange(n), a1] = False
    has2 = has1 & other.any(axis=1)
    a2 = np.argmax(other, axis=1)
    d2[has2] = _pair_dists(v[has2], idx[has2, a2[has2]].copy(), prob.mode, prob._X, _NOM)
    return d1, d2


def lower_bound(d1, d2, node_cl, m, integral):
    if m < 2:
        return 0.0
    per = d1 + d2 if m >= 3 else 2.0 * d1
    best = np.full(m, np.inf)
    np.minimum.at(best, node_cl, per)
    if not np.all(np.isfinite(best)):
        return None
    lb = 0.5 * float(best.sum())
    return float(math.ceil(lb - 1e-9)) if integral else lb


# ----------------------------------------------------------------------------- driver

def _neighbours(points, K):
    from scipy.spatial import cKDTree
    m = len(points)
    k = min(K + 1, m)
    _, idx = cKDTree(points).query(points, k=k)
    idx = np.asarray(idx, dtype=np.int64).reshape(m, k)
    out = np.full((m, K), -1, dtype=np.int64)
    notself = idx != np.arange(m)[:, None]      # self is usually column 0; ties can reorder
    simple = notself[:, 1:].all(axis=1)
    kk = min(K, k - 1)
    out[simple, :kk] = idx[simple, 1:1 + kk]
    for i_row in np.flatnonzero(~simple):
        row = idx[i_row][notself[i_row]][:K]
        out[i_row, :len(row)] = row
    return out


def _dense_neighbours(M, node, K):
    m = len(node)
    out = np.full((m, K), -1, dtype=np.int64)
    k = min(K, m - 1)
    for s in range(0, m, 512):
        rows = node[s:s + 512]
        sub = M[np.ix_(rows, node)].copy()
        sub[np.arange(len(rows)), np.arange(s, s + len(rows))] = np.inf
        part = np.argpartition(sub, k - 1, axis=1)[:, :k] if k > 0 else np.zeros((len(rows), 0))
        vals = np.take_along_axis(sub, part, axis=1)
        o = np.argsort(vals, axis=1)
        out[s:s + len(rows), :k] = np.take_along_axis(part, o, axis=1)
    return out


def solve_large(problem, *, time_limit: float = 10.0, seed: int = 0,
                params: LargeParams = LargeParams()):
    """Tour for a closed symmetric GTSP given as a CoordProblem (coordinates) or a GTSPProblem
    (dense matrix). Returns (tour as node indices, objective, bound | None, stats). ``params``:
    LargeParams."""
    t0 = time.perf_counter()
    if not isinstance(params, LargeParams):
        raise TypeError("params must be a LargeParams")
    deadline = t0 + time_limit
    m = problem.num_clusters
    clusters = problem.clusters
    n = problem.num_nodes
    cptr = np.zeros(m + 1, dtype=np.int64)
    cptr[1:] = np.cumsum([len(c) for c in clusters])
    cnodes = np.fromiter((v for c in clusters for v in c), dtype=np.int64, count=int(cptr[-1]))
    node_cl = np.empty(n, dtype=np.int64)
    node_cl[cnodes] = np.repeat(np.arange(m), np.diff(cptr))
    coords = isinstance(problem, CoordProblem)
    if coords:
        mode, X, M = problem.mode, problem._X, _NOM
        pts = problem.xy if problem.mode != GEO else _sphere(problem._X)
    else:
        mode, X, M = DENSE, _NOX, np.ascontiguousarray(problem.cost)
    stats = {"iterations": 0}
    if m == 1:
        return [int(clusters[0][0])], 0.0, 0.0, stats
    # cheap valid lower bound (module docstring), computed first when it costs (about 1 us per
    # node for the KD-tree query) at most ~10 % of the time limit
    bound = None
    if coords and problem.mode != GEO and n <= params.bound_nodes_per_s * time_limit:
        d1, d2 = _two_nearest_coords(problem, node_cl)
        bound = lower_bound(d1, d2, node_cl, m, True)
    elif not coords:
        d1, d2 = _dense_two_nearest(M, node_cl)
        bound = lower_bound(d1, d2, node_cl, m, bool(_integral(M)))
    # representatives and initial order
    if coords:
        cent = np.zeros((m, pts.shape[1]))
        np.add.at(cent, node_cl, pts)
        cent /= np.diff(cptr)[:, None]
        dd = ((pts - cent[node_cl]) ** 2).sum(axis=1)
        o = np.lexsort((dd, node_cl))                 # by cluster, then distance to centroid
        first = np.searchsorted(node_cl[o], np.arange(m))
        node = o[first].astype(np.int64)
        P = pts[node][:, :2]
        lo, hi = P.min(axis=0), P.max(axis=0)
        q = ((P - lo) / np.maximum(hi - lo, 1e-12) * (2 ** 16 - 1)).astype(np.int64)
        order = np.argsort(_hilbert_keys(q[:, 0], q[:, 1], 16), kind="stable").astype(np.int64)
    else:
        node = cnodes[cptr[:-1]].copy()
        order = _nearest_neighbour_order(node, 0, mode, X, M)
    pos = np.empty(m, dtype=np.int64)
    pos[order] = np.arange(m)

    def nbrs():
        return _neighbours(pts[node], params.k_neighbours) if coords else _dense_neighbours(
            M, node, params.k_neighbours)

    nbr = nbrs()
    queue = np.empty(m, dtype=np.int64)
    inq = np.zeros(m, dtype=np.bool_)
    qs = np.zeros(2, dtype=np.int64)
    tmp = np.empty(m, dtype=np.int64)

    def full_ls():
        queue[:] = order
        inq[:] = True
        qs[0], qs[1] = 0, m
        while qs[1] > 0 and time.perf_counter() < deadline:
            _ls(order, pos, node, nbr, mode, X, M, queue, inq, qs, 2000, tmp, cptr, cnodes)
        inq[:] = False
        qs[1] = 0

    avg = cptr[-1] / m
    copt_work = int(max(4 * m * avg * avg, 2e6))
    one_source = m * avg * avg               # distance evaluations of one layered shortest path

    def copt():
        """Cluster optimization within the remaining time (about copt_rate evaluations/s): skipped
        when even one source would not fit, fewer sources when time is short."""
        rem = deadline - time.perf_counter()
        if one_source > params.copt_rate * rem:
            return 0.0
        return _cluster_opt(order, node, cptr, cnodes, mode, X, M,
                            int(min(copt_work, params.copt_rate * rem)))
    full_ls()
    rounds = 0
    while time.perf_counter() < deadline and rounds < 5:
        rounds += 1
        d = copt()
        if d >= -1e-9:
            break
        nbr = nbrs()
        full_ls()
    # iterated local search
    it = 0
    batch = 16
    maxw = max(1, min(params.max_window, (m - 2) // 3))
    since_copt = 0.0
    while m >= 8 and time.perf_counter() < deadline:
        tb = time.perf_counter()
        _ils(order, pos, node, nbr, mode, X, M, batch, seed * 1_000_003, it, maxw, cptr, cnodes)
        it += batch
        dt = time.perf_counter() - tb
        since_copt += dt
        if dt < 0.02:
            batch = min(batch * 2, 1 << 20)
        elif dt > 0.08 and batch > 1:
            batch //= 2
        if since_copt > 0.1 * time_limit and time.perf_counter() < deadline:
            since_copt = 0.0
            if copt() < -1e-9:
                nbr = nbrs()
    stats["iterations"] = it
    stats["time_limit_hit"] = True
    tour_nodes = node[order]
    tour = [int(v) for v in tour_nodes]
    obj = problem.tour_cost(tour)
    stats["seconds_search"] = time.perf_counter() - t0
    return tour, obj, bound, stats


def _sphere(rad):
    lat, lon = rad[:, 0], rad[:, 1]
    return np.column_stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])


def compile_kernels():
    """Call every kernel once on a tiny instance (coordinates and a read-only matrix), so numba
    compiles them into its on-disk cache; a later process then only loads them."""
    rng = np.random.default_rng(0)
    xy = rng.uniform(0, 100, (24, 2))
    clusters = [[2 * k, 2 * k + 1] for k in range(12)]
    p = CoordProblem(xy, "EUC_2D", clusters)
    D = np.floor(np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1)) + 0.5)
    D.setflags(write=False)
    cptr = np.arange(0, 25, 2, dtype=np.int64)
    cnodes = np.arange(24, dtype=np.int64)
    node_cl = np.repeat(np.arange(12), 2)
    for mode, X, M in ((p.mode, p._X, _NOM), (DENSE, _NOX, D)):
        node = cnodes[cptr[:-1]].copy()
        order = _nearest_neighbour_order(node, 0, mode, X, M)
        pos = np.empty(12, dtype=np.int64)
        pos[order] = np.arange(12)
        nbr = _dense_neighbours(np.ascontiguousarray(D), node, LargeParams().k_neighbours)
        queue = order.copy()
        inq = np.ones(12, dtype=np.bool_)
        qs = np.array([0, 12], dtype=np.int64)
        _ls(order, pos, node, nbr, mode, X, M, queue, inq, qs, 1000, np.empty(12, np.int64),
            cptr, cnodes)
        _cluster_opt(order, node, cptr, cnodes, mode, X, M, 10 ** 6)
        _ils(order, pos, node, nbr, mode, X, M, 5, 0, 0, 2, cptr, cnodes)
        _tour_len(node[order], mode, X, M)
        _pair_dists(np.arange(3), np.arange(3), mode, X, M)
    symmetric(D)
    _integral(D)
    _dense_two_nearest(D, node_cl)
    _hilbert_keys(np.arange(4, dtype=np.int64), np.arange(4, dtype=np.int64), 16)
    _two_nearest_coords(p, node_cl)
