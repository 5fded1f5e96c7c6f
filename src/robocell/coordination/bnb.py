"""Exact branch and bound on the disjunctive graph (thesis 3.2, Paper B).

Graph: node (r, k) = start of segment k of robot r, k = n_r is the end of the program. Fixed arcs
(r, k) -> (r, k+1) of weight d_k; a zone's two orders are the disjunction
  a first: (a, a_last) -> (b, b_first), weight d_a[a_last]
  b first: (b, b_last) -> (a, a_first), weight d_b[b_last].
head[v] = longest path from time 0 (earliest start), tail[v] = longest path from v to the end of a
program; the lower bound of a node is max_r head[(r, n_r)]. Arcs are added incrementally (label
correcting from the arc's head forwards and from its tail backwards, Katriel et al. 2005 in spirit)
with a trail for undo; with positive durations an added arc closes a cycle (deadlocking orders)
exactly when the propagation reaches the arc's own tail, which is detected immediately.

At a node: (1) orders whose exact bound increase head[u] + w + tail[v] reaches the incumbent are
excluded, which fixes the other order (repeated to a fixpoint); (2) the remaining zones are fixed
greedily by orders that do not raise the bound: if all can be fixed the node is solved (its bound is
attained) and the whole branch is pruned; (3) otherwise branch on the zone that most degrades the
bound (max over zones of the smaller of its two increases), better child first. Exact two-robot
makespans (coordination diagram DP, ``twobot.pair_dp``) of every robot pair, with the orders already
fixed in that pair, strengthen the bound. Depth first, anytime incumbent, a time limit; the
reported bound is the minimum over the unexplored nodes.
"""
from __future__ import annotations

import sys
import time

import numpy as np
from numba import njit

from robocell.result import SolveResult, Status

from .problem import CoordinationProblem, earliest_starts, makespan, solution_dict
from .twobot import pair_rectangles, path_sides, solve_diagram


# ------------------------------------------------------------------ compiled kernels
@njit(cache=True)
def _add_arc(arc, src, dst, w, active, out_ptr, out_arc, in_ptr, in_arc, head, tail,
             tr_kind, tr_node, tr_val, tr_len, stack, on_stack):
    """Activate `arc`, propagate heads forward and tails backward. False if it closes a cycle."""
    n = tr_len[0]
    if n + 3 >= tr_kind.shape[0]:  # no room for the first entries: report overflow
        tr_len[1] = 1
        return False
    tr_kind[n] = 2
    tr_node[n] = arc
    n += 1
    active[arc] = True
    u = src[arc]
    v = dst[arc]
    # heads forward from v
    if head[u] + w[arc] > head[v]:
        tr_kind[n] = 0
        tr_node[n] = v
        tr_val[n] = head[v]
        n += 1
        head[v] = head[u] + w[arc]
        sp = 0
        stack[sp] = v
        sp += 1
        on_stack[v] = True
        while sp > 0:
            sp -= 1
            x = stack[sp]
            on_stack[x] = False
            for e in range(out_ptr[x], out_ptr[x + 1]):
                a = out_arc[e]
                if not active[a]:
                    continue
                y = dst[a]
                c = head[x] + w[a]
                if c > head[y]:
                    if y == u:
                        for q in range(sp):
                            on_stack[stack[q]] = False
                        tr_len[0] = n
                        return False
                    if n >= tr_kind.shape[0] - 1:
                        tr_len[1] = 1
                        tr_len[0] = n
                        return False
                    tr_kind[n] = 0
                    tr_node[n] = y
                    tr_val[n] = head[y]
                    n += 1
                    head[y] = c
                    if not on_stack[y]:
                        stack[sp] = y
                        sp += 1
                        on_stack[y] = True
    # tails backward from u
    if tail[v] + w[arc] > tail[u]:
        if n + 1 >= tr_kind.shape[0]:
            tr_len[1] = 1
            tr_len[0] = n
            return False
        tr_kind[n] = 1
        tr_node[n] = u
        tr_val[n] = tail[u]
        n += 1
        tail[u] = tail[v] + w[arc]
        sp = 0
        stack[sp] = u
        sp += 1
        on_stack[u] = True
        while sp > 0:
            sp -= 1
            x = stack[sp]
            on_stack[x] = False
            for e in range(in_ptr[x], in_ptr[x + 1]):
                a = in_arc[e]
                if not active[a]:
                    continue
                y = src[a]
                c = tail[x] + w[a]
                if c > tail[y]:
                    if n >= tr_kind.shape[0] - 1:
                        tr_len[1] = 1
                        tr_len[0] = n
                        return False
                    tr_kind[n] = 1
                    tr_node[n] = y
                    tr_val[n] = tail[y]
                    n += 1
                    tail[y] = c
                    if not on_stack[y]:
                        stack[sp] = y
                        sp += 1
                        on_stack[y] = True
    tr_len[0] = n
    return True


@njit(cache=True)
def _fix_lit(lit, fixed, imp_ptr, imp_lit, queue, src, dst, w, active, out_ptr, out_arc, in_ptr,
             in_arc, head, tail, tr_kind, tr_node, tr_val, tr_len, stack, on_stack):
    """Fix literal lit = 2 z + side (side 0: robot a first, 1: b first) and every literal it implies
    (two zones of one robot pair whose opposite orders deadlock). False on a deadlock; the caller
    undoes the trail."""
    qn = 0
    queue[qn] = lit
    qn += 1
    while qn > 0:
        qn -= 1
        l = queue[qn]
        z = l // 2
        want = 1 if l % 2 == 0 else -1
        if fixed[z] == want:
            continue
        if fixed[z] == -want:
            return False
        n = tr_len[0]
        if n + 1 >= tr_kind.shape[0]:
            tr_len[1] = 1
            return False
        tr_kind[n] = 3
        tr_node[n] = z
        tr_len[0] = n + 1
        fixed[z] = want
        if not _add_arc(l, src, dst, w, active, out_ptr, out_arc, in_ptr, in_arc, head, tail,
                        tr_kind, tr_node, tr_val, tr_len, stack, on_stack):
            return False
        for e in range(imp_ptr[l], imp_ptr[l + 1]):
            m = imp_lit[e]
            if fixed[m // 2] != (1 if m % 2 == 0 else -1):
                queue[qn] = m
                qn += 1
    return True


@njit(cache=True)
def _bound(head, ends):
    b = 0.0
    for e in ends:
        if head[e] > b:
            b = head[e]
    return b


@njit(cache=True)
def _estimates(zs, src, dst, w, head, tail, est):
    """est[k, 0/1] = bound through the a-first / b-first arc of unfixed zone zs[k]."""
    for k in range(zs.shape[0]):
        z = zs[k]
        a0 = 2 * z
        a1 = 2 * z + 1
        est[k, 0] = head[src[a0]] + w[a0] + tail[dst[a0]]
        est[k, 1] = head[src[a1]] + w[a1] + tail[dst[a1]]


@njit(cache=True)
def _propagate_node(fixed, imp_ptr, imp_lit, queue, src, dst, w, active, out_ptr, out_arc, in_ptr,
                    in_arc, head, tail, tr_kind, tr_node, tr_val, tr_len, stack, on_stack, ends, ub,
                    eps, lb_extra):
    """Fix orders excluded by the incumbent (their exact bound reaches ub) to a fixpoint.
    Returns 0 ok, 1 pruned (bound >= ub or deadlock). Changes are on the trail."""
    changed = True
    while changed:
        changed = False
        lb = max(_bound(head, ends), lb_extra)
        if lb >= ub - eps:
            return 1
        for z in range(fixed.shape[0]):
            if fixed[z] != 0:
                continue
            a0 = 2 * z
            a1 = a0 + 1
            e0 = head[src[a0]] + w[a0] + tail[dst[a0]]
            e1 = head[src[a1]] + w[a1] + tail[dst[a1]]
            bad0 = e0 >= ub - eps
            bad1 = e1 >= ub - eps
            if bad0 and bad1:
                return 1
            if bad0 or bad1:
                if not _fix_lit(a1 if bad0 else a0, fixed, imp_ptr, imp_lit, queue, src, dst, w,
                                active, out_ptr, out_arc, in_ptr, in_arc, head, tail, tr_kind,
                                tr_node, tr_val, tr_len, stack, on_stack):
                    return 1
                changed = True
    return 0


@njit(cache=True)
def _undo_all(mark, active, head, tail, fixed, tr_kind, tr_node, tr_val, tr_len):
    n = tr_len[0]
    while n > mark:
        n -= 1
        k = tr_kind[n]
        if k == 0:
            head[tr_node[n]] = tr_val[n]
        elif k == 1:
            tail[tr_node[n]] = tr_val[n]
        elif k == 2:
            active[tr_node[n]] = False
        else:
            fixed[tr_node[n]] = 0
    tr_len[0] = n


@njit(cache=True)
def _greedy_complete(fixed, imp_ptr, imp_lit, queue, src, dst, w, active, out_ptr, out_arc, in_ptr,
                     in_arc, head, tail, tr_kind, tr_node, tr_val, tr_len, stack, on_stack, ends,
                     limit, eps, pref):
    """Fix every free zone by an order keeping the bound <= limit: the preferred order pref[z]
    (+1 a first, -1 b first: from the optimal two-robot paths) first if set, else the smaller
    increase first. True if all were fixed; the caller undoes the trail either way."""
    for z in range(fixed.shape[0]):
        if fixed[z] != 0:
            continue
        a0 = 2 * z
        a1 = a0 + 1
        e0 = head[src[a0]] + w[a0] + tail[dst[a0]]
        e1 = head[src[a1]] + w[a1] + tail[dst[a1]]
        take_a = e0 <= e1
        if pref[z] != 0:
            take_a = pref[z] > 0
        first = a0 if take_a else a1
        second = a1 if take_a else a0
        ok = False
        for lit in (first, second):
            e = head[src[lit]] + w[lit] + tail[dst[lit]]
            if e > limit + eps:
                continue
            mark = tr_len[0]
            if _fix_lit(lit, fixed, imp_ptr, imp_lit, queue, src, dst, w, active, out_ptr, out_arc,
                        in_ptr, in_arc, head, tail, tr_kind, tr_node, tr_val, tr_len, stack, on_stack):
                if _bound(head, ends) <= limit + eps:
                    ok = True
                    break
            _undo_all(mark, active, head, tail, fixed, tr_kind, tr_node, tr_val, tr_len)
        if not ok:
            return False
    return True


# ------------------------------------------------------------------ solver
class _Graph:
    """Arrays of the disjunctive graph of a problem (built once)."""

    def __init__(self, problem: CoordinationProblem):
        offs, n = [], 0
        for d in problem.durations:
            offs.append(n)
            n += len(d) + 1
        self.offs = offs
        self.num_nodes = n
        self.ends = np.array([offs[r] + len(d) for r, d in enumerate(problem.durations)], dtype=np.int64)
        src, dst, w = [], [], []
        for z in problem.zones:  # zone arcs first: arc 2z (a first), 2z+1 (b first)
            a, b = problem.robot_index(z.a), problem.robot_index(z.b)
            src += [offs[a] + z.a_last, offs[b] + z.b_last]
            dst += [offs[b] + z.b_first, offs[a] + z.a_first]
            w += [problem.durations[a][z.a_last], problem.durations[b][z.b_last]]
        self.num_zone_arcs = len(src)
        for r, d in enumerate(problem.durations):
            for k in range(len(d)):
                src.append(offs[r] + k)
                dst.append(offs[r] + k + 1)
                w.append(d[k])
        self.src = np.array(src, dtype=np.int64)
        self.dst = np.array(dst, dtype=np.int64)
        self.w = np.array(w, dtype=np.float64)
        A = len(src)
        self.active = np.zeros(A, dtype=np.bool_)
        self.active[self.num_zone_arcs:] = True
        order = np.argsort(self.src, kind="stable")
        self.out_arc = order.astype(np.int64)
        self.out_ptr = np.searchsorted(self.src[order], np.arange(n + 1)).astype(np.int64)
        order = np.argsort(self.dst, kind="stable")
        self.in_arc = order.astype(np.int64)
        self.in_ptr = np.searchsorted(self.dst[order], np.arange(n + 1)).astype(np.int64)
        # initial heads / tails: robots alone
        self.head = np.zeros(n)
        self.tail = np.zeros(n)
        for r, d in enumerate(problem.durations):
            c = np.concatenate(([0.0], np.cumsum(d)))
            self.head[offs[r]:offs[r] + len(d) + 1] = c
            self.tail[offs[r]:offs[r] + len(d) + 1] = c[-1] - c
        cap = 4 * (n + A) + 64
        self.tr_kind = np.zeros(cap * 4, dtype=np.int8)
        self.tr_node = np.zeros(cap * 4, dtype=np.int64)
        self.tr_val = np.zeros(cap * 4)
        self.tr_len = np.zeros(2, dtype=np.int64)  # [length, overflow flag]
        self.stack = np.zeros(n + 1, dtype=np.int64)
        self.on_stack = np.zeros(n + 1, dtype=np.bool_)

    def ensure_trail(self, extra: int):
        if self.tr_len[1]:
            raise RuntimeError("branch and bound trail overflow (increase the trail capacity)")
        if self.tr_len[0] + extra >= self.tr_kind.shape[0]:
            cap = 2 * self.tr_kind.shape[0] + extra
            for name in ("tr_kind", "tr_node", "tr_val"):
                old = getattr(self, name)
                new = np.zeros(cap, dtype=old.dtype)
                new[:old.shape[0]] = old
                setattr(self, name, new)


class _Search:
    def __init__(self, problem, time_limit, pair_bounds=True, branching="maxmin"):
        if branching not in ("maxmin", "maxmax", "maxsum"):
            raise ValueError(f"unknown branching {branching!r}; choose maxmin, maxmax or maxsum")
        self.branch_rule = branching
        self.p = problem
        self.g = _Graph(problem)
        self.Z = problem.num_zones
        self.fixed = np.zeros(self.Z, dtype=np.int64)
        self.deadline = time.perf_counter() + time_limit
        horizon = problem.horizon()
        self.eps = 1e-9 * max(1.0, horizon)
        self.ub = np.inf
        self.best_fixed = None
        self.nodes = 0
        self.open_bounds: list[float] = []
        self.pair_calls = 0
        self.pair_reused = 0
        # robot pairs with zones: cumulative times, zone tuples oriented (lower robot index = x)
        self.pairs = {}
        for zi, z in enumerate(problem.zones):
            ra, rb = problem.robot_index(z.a), problem.robot_index(z.b)
            if ra < rb:
                t, sign = (z.a_first, z.a_last, z.b_first, z.b_last), 1
            else:
                t, sign = (z.b_first, z.b_last, z.a_first, z.a_last), -1
            key = (min(ra, rb), max(ra, rb))
            self.pairs.setdefault(key, []).append((zi, t, sign))
        self.cum = [np.concatenate(([0.0], np.cumsum(d))) for d in problem.durations]
        self.use_pairs = pair_bounds
        self.zone_pair = {}
        for key, lst in self.pairs.items():
            for zi, _, _ in lst:
                self.zone_pair[zi] = key
        self.pair_arrays = {key: (np.array([zi for zi, _, _ in lst], dtype=np.int64),
                                  np.array([sg for _, _, sg in lst], dtype=np.int64),
                                  np.array([t for _, t, _ in lst], dtype=np.int64).reshape(-1, 4))
                            for key, lst in self.pairs.items()}
        self._implications()

    def _implications(self):
        """Literal 2z (a first) / 2z+1 (b first). Two zones k, m of one robot pair (oriented x, y):
        "k x-first and m y-first" deadlocks iff m.x_first <= k.x_last and k.y_first <= m.y_last;
        so k x-first implies m x-first, and m y-first implies k y-first."""
        imp = [[] for _ in range(2 * self.Z)]
        for lst in self.pairs.values():
            for zk, (kaf, kal, kbf, kbl), sk in lst:
                for zm, (maf, mal, mbf, mbl), sm in lst:
                    if zk == zm or not (maf <= kal and kbf <= mbl):
                        continue
                    # literal "zone z has the pair's x robot first": 2z if sign=+1 else 2z+1
                    kx = 2 * zk + (0 if sk > 0 else 1)
                    mx = 2 * zm + (0 if sm > 0 else 1)
                    imp[kx].append(mx)
                    imp[mx ^ 1].append(kx ^ 1)
        self.imp_ptr = np.zeros(2 * self.Z + 1, dtype=np.int64)
        self.imp_ptr[1:] = np.cumsum([len(x) for x in imp])
        self.imp_lit = np.array([l for x in imp for l in x], dtype=np.int64)
        self.num_implications = int(self.imp_ptr[-1])
        self.queue = np.zeros(2 * self.Z + self.num_implications + 4, dtype=np.int64)

    def pair_bound(self, key, parent=None):
        """(bound, sides): exact makespan of the robot pair `key` alone with the orders fixed so
        far, and the zone orders (+1 a first / -1 b first, as problem zone signs) of its optimal
        path. If the parent's optimal path already respects every fixed order, it stays optimal."""
        idx, signs, tuples = self.pair_arrays[key]
        f = self.fixed[idx]
        if parent is not None:
            sides = parent[1]
            if np.all((f == 0) | (f == sides)):
                self.pair_reused += 1
                return parent
        ra, rb = key
        X, Y = self.cum[ra], self.cum[rb]
        R = pair_rectangles(X, Y, tuples, f * signs)
        self.pair_calls += 1
        value, dist, pi, pj, I, J = solve_diagram(X, Y, R)
        sides = path_sides(X, Y, I, J, dist, pi, pj, tuples) * signs
        return value, sides

    def lits(self):
        return (self.fixed, self.imp_ptr, self.imp_lit, self.queue)

    def args(self):
        g = self.g
        return (g.src, g.dst, g.w, g.active, g.out_ptr, g.out_arc, g.in_ptr, g.in_arc, g.head, g.tail,
                g.tr_kind, g.tr_node, g.tr_val, g.tr_len, g.stack, g.on_stack)

    def lb(self) -> float:
        return _bound(self.g.head, self.g.ends)

    def record(self, value):
        if value < self.ub - self.eps:
            self.ub = value
            self.best_fixed = self.fixed.copy()

    def preferred(self, pairs: dict) -> np.ndarray:
        """Orders of the optimal two-robot paths known at a node (0 where none)."""
        pref = np.zeros(self.Z, dtype=np.int64)
        for key, (_, sides) in pairs.items():
            pref[self.pair_arrays[key][0]] = sides
        return pref

    def greedy_initial(self, pref=None):
        """Full greedy completion (preferred order, else smallest bound increase) for an incumbent."""
        if pref is None:
            pref = np.zeros(self.Z, dtype=np.int64)
        g = self.g
        g.ensure_trail((self.Z + 1) * (g.num_nodes + 2))
        mark = g.tr_len[0]
        ok = _greedy_complete(*self.lits(), *self.args(), g.ends, np.inf, self.eps, pref)
        if ok:
            self.record(self.lb())
        _undo_all(mark, g.active, g.head, g.tail, self.fixed, g.tr_kind, g.tr_node, g.tr_val, g.tr_len)

    def dfs(self, lb_pairs: dict, depth: int):
        """Explore the current node. Returns False when the time limit stopped the search."""
        g = self.g
        self.nodes += 1
        if self.nodes % 64 == 0 and time.perf_counter() > self.deadline:
            self.open_bounds.append(max(self.lb(), max((v[0] for v in lb_pairs.values()), default=0.0)))
            return False
        g.ensure_trail((self.Z + 1) * (g.num_nodes + 2))
        mark = g.tr_len[0]
        extra = max((v[0] for v in lb_pairs.values()), default=0.0)
        if _propagate_node(*self.lits(), *self.args(), g.ends, self.ub, self.eps, extra):
            _undo_all(mark, g.active, g.head, g.tail, self.fixed, g.tr_kind, g.tr_node, g.tr_val, g.tr_len)
            return True
        lb = max(self.lb(), extra)
        free = np.flatnonzero(self.fixed == 0)
        if free.size == 0:
            self.record(self.lb())
            _undo_all(mark, g.active, g.head, g.tail, self.fixed, g.tr_kind, g.tr_node, g.tr_val, g.tr_len)
            return True
        # try to fix all remaining zones without raising the bound
        m2 = g.tr_len[0]
        if _greedy_complete(*self.lits(), *self.args(), g.ends, lb, self.eps, self.preferred(lb_pairs)):
            self.record(self.lb())
            _undo_all(mark, g.active, g.head, g.tail, self.fixed, g.tr_kind, g.tr_node, g.tr_val, g.tr_len)
            return True
        _undo_all(m2, g.active, g.head, g.tail, self.fixed, g.tr_kind, g.tr_node, g.tr_val, g.tr_len)
        est = np.empty((free.size, 2))
        _estimates(free, g.src, g.dst, g.w, g.head, g.tail, est)
        lo = est.min(axis=1)
        if self.branch_rule == "maxmin":
            k = int(np.argmax(lo + 1e-12 * est.max(axis=1)))
        elif self.branch_rule == "maxmax":
            k = int(np.argmax(est.max(axis=1) + 1e-12 * lo))
        else:
            k = int(np.argmax(est.sum(axis=1)))
        z = int(free[k])
        children = [(max(est[k, 0], lb), 0), (max(est[k, 1], lb), 1)]
        children.sort()
        key = self.zone_pair.get(z)
        for idx, (child_lb, side) in enumerate(children):
            if child_lb >= self.ub - self.eps:
                continue
            cm = g.tr_len[0]
            ok = _fix_lit(2 * z + side, *self.lits(), *self.args())
            if ok:
                pairs = lb_pairs
                if self.use_pairs and key is not None and self.lb() < self.ub - self.eps:
                    pb = self.pair_bound(key, lb_pairs.get(key))
                    if pb is not lb_pairs.get(key):
                        pairs = dict(lb_pairs)
                        pairs[key] = pb
                if max(self.lb(), max((v[0] for v in pairs.values()), default=0.0)) < self.ub - self.eps:
                    if not self.dfs(pairs, depth + 1):
                        for later_lb, _ in children[idx + 1:]:
                            if later_lb < self.ub - self.eps:
                                self.open_bounds.append(later_lb)
                        _undo_all(mark, g.active, g.head, g.tail, self.fixed, g.tr_kind, g.tr_node,
                                  g.tr_val, g.tr_len)
                        return False
            _undo_all(cm, g.active, g.head, g.tail, self.fixed, g.tr_kind, g.tr_node, g.tr_val, g.tr_len)
        _undo_all(mark, g.active, g.head, g.tail, self.fixed, g.tr_kind, g.tr_node, g.tr_val, g.tr_len)
        return True


def solve_bnb(problem: CoordinationProblem, *, time_limit: float = 10.0, seed: int = 0,
              pair_bounds: bool = True, branching: str = "maxmin", **_) -> SolveResult:
    """Exact branch and bound (deterministic; `seed` unused). See the module docstring.

    branching: "maxmin" (default: the zone whose better order raises the bound most), "maxmax"
    (the zone whose worse order raises it most) or "maxsum". Measured on the benchmark's hardest
    instances: maxmax solved the hardest lazy-loop relaxation 60x faster but timed out on a
    12-robot instance that maxmin solves in 0.4 s; maxmin is the robust default.
    pair_bounds=False switches the two-robot bounds off (ablation)."""
    t0 = time.perf_counter()
    s = _Search(problem, time_limit, pair_bounds=pair_bounds, branching=branching)
    for z, f in enumerate(problem.fixed_orders()):  # orders fixed by the problem: permanent
        if f and not _fix_lit(2 * z + (0 if f > 0 else 1), *s.lits(), *s.args()):
            s.g.ensure_trail(0)
            return SolveResult("coordination", Status.INFEASIBLE, None, None, time.perf_counter() - t0,
                               {}, "bnb", None, {"nodes": 0})
    s.greedy_initial()
    root_pairs = {}
    if pair_bounds:
        # pairs with the longest programs first; stop once the bound meets the incumbent
        keys = sorted(s.pairs, key=lambda k: -max(s.cum[k[0]][-1], s.cum[k[1]][-1]))
        for key in keys:
            if max(s.lb(), max((v[0] for v in root_pairs.values()), default=0.0)) >= s.ub - s.eps:
                break
            root_pairs[key] = s.pair_bound(key)
    root_lb = max(s.lb(), max((v[0] for v in root_pairs.values()), default=0.0))
    if root_pairs and s.ub > root_lb + s.eps:
        s.greedy_initial(s.preferred(root_pairs))
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, 4 * problem.num_zones + 1000))
    try:
        if s.ub > root_lb + s.eps:
            complete = s.dfs(root_pairs, 0)
        else:
            complete = True
    finally:
        sys.setrecursionlimit(old)
    s.g.ensure_trail(0)  # raises if the trail ever overflowed (never silently wrong)
    seconds = time.perf_counter() - t0
    stats = {"nodes": s.nodes, "pair_dp_calls": s.pair_calls, "pair_reused": s.pair_reused, "root_bound": root_lb, "implications": s.num_implications}
    if s.best_fixed is None:  # only with fixed orders: exhausted = infeasible
        if complete:
            return SolveResult("coordination", Status.INFEASIBLE, None, None, seconds, {}, "bnb", None, stats)
        return SolveResult("coordination", Status.NO_SOLUTION, None, root_lb, seconds, {}, "bnb",
                           "time", stats)
    starts = earliest_starts(problem, [bool(f > 0) for f in s.best_fixed])
    obj = makespan(problem, starts)
    if complete:
        bound, status, limit = obj, Status.OPTIMAL, None
    else:
        bound = min([obj] + s.open_bounds)
        bound = max(bound, root_lb) if root_lb <= obj else obj
        status = Status.OPTIMAL if bound >= obj - s.eps else Status.FEASIBLE
        limit = None if status is Status.OPTIMAL else "time"
    return SolveResult("coordination", status, obj, bound, seconds, solution_dict(problem, starts),
                       "bnb", limit, stats)
