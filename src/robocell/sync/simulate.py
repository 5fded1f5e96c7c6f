"""Execution simulator: interlock policies under random motion-time variation (thesis 3.1).

Every run draws each segment's duration as ``nominal * U(1 - p, 1 + p)`` (``p`` =
``perturbation``; only motion segments when ``kinds`` is given) from one seeded generator, so
two policies simulated with the same seed see the same draws.  Policies:

``fixed_order``
    the optimized order: a robot enters a zone only after its predecessor in that order has left
    it.  With a sync plan the programs' own signals and waits are executed (what the exported
    programs do); with ``orders`` only, one interlock per zone.  Delay model at every wait:
    ``stop_time`` + ``comm_time`` per signal (see :mod:`robocell.sync.timing`).
``fifo``
    permissive first-come-first-served interlocks (industry practice): before the first segment
    of a zone the robot requests it from the PLC (``stop_time`` + ``comm_time`` per request); it
    gets it if free, else waits until the other robot releases it after its last segment of the
    zone.  Zones are requested one by one and held (hold and wait), so a cycle of robots waiting
    for each other -- a deadlock -- can happen; it is detected and the run counted, with no cycle
    time (NaN).
``timed``
    no interlocks at all: each robot replays the schedule's idle times as timers.  Shows what
    perturbations do to an unsynchronized plan (collisions).

A *collision* is counted, for every zone in every run, when both robots occupy their segment
ranges of the zone at once (occupation = from the start of the first to the end of the last
segment of the range); this check uses only the simulated times, not the policy's logic.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from robocell.errors import StationError
from robocell.sync.problem import normalize
from robocell.sync.timing import EventGraph

POLICIES = ("fixed_order", "fifo", "timed")


@dataclass(frozen=True)
class SimulationResult:
    """Per-run outcomes of :func:`simulate` (arrays of length ``runs``)."""

    policy: str
    cycle_times: np.ndarray      # s; NaN for a deadlocked run
    collisions: np.ndarray       # number of zones occupied by both robots at once, per run
    deadlocks: np.ndarray        # bool per run
    nominal_cycle_time: float    # the same policy without perturbation
    perturbation: float
    runs: int
    seed: int
    seconds: float

    @property
    def num_collisions(self) -> int:
        return int(self.collisions.sum())

    @property
    def num_collision_runs(self) -> int:
        return int((self.collisions > 0).sum())

    @property
    def num_deadlocks(self) -> int:
        return int(self.deadlocks.sum())

    def stats(self) -> dict:
        """Cycle-time statistics over the runs that finished."""
        ok = self.cycle_times[~np.isnan(self.cycle_times)]
        if ok.size == 0:
            return {"finished": 0}
        q = np.percentile(ok, [5, 50, 95])
        return {"finished": int(ok.size), "mean": float(ok.mean()), "std": float(ok.std()),
                "min": float(ok.min()), "p05": float(q[0]), "median": float(q[1]),
                "p95": float(q[2]), "max": float(ok.max()), "nominal": self.nominal_cycle_time}

    def to_json(self) -> dict:
        """plan.json ``robustness.policies.<policy>`` entry (deadlocked runs: null)."""
        return {"cycle_times": [None if np.isnan(c) else round(float(c), 6) for c in self.cycle_times],
                "collisions": self.num_collisions, "collision_runs": self.num_collision_runs,
                "deadlocks": self.num_deadlocks, "stats": self.stats()}

    def summary(self) -> str:
        s = self.stats()
        if not s["finished"]:
            return f"{self.policy}: all {self.runs} runs deadlocked"
        return (f"{self.policy}: cycle time mean {s['mean']:.3f} s, p95 {s['p95']:.3f} s, max "
                f"{s['max']:.3f} s (nominal {self.nominal_cycle_time:.3f} s); collisions "
                f"{self.num_collisions} in {self.num_collision_runs} runs; deadlocks "
                f"{self.num_deadlocks} / {self.runs}")


def perturbed_durations(flat, perturbation, runs, seed, mask=None) -> np.ndarray:
    """(num_segments, runs) durations ``d * U(1-p, 1+p)``; segments outside ``mask`` unchanged."""
    rng = np.random.default_rng(seed)
    factors = rng.uniform(1.0 - perturbation, 1.0 + perturbation, size=(runs, flat.size)).T
    if mask is not None:
        factors[~mask] = 1.0
    return flat[:, None] * factors


def count_collisions(zone_index, seg_start, seg_end, tol=1e-9) -> np.ndarray:
    """Per run, number of zones whose two segment ranges are occupied at the same time.

    ``zone_index``: rows (a_first_g, a_last_g, b_first_g, b_last_g) of flat segment indices;
    ``seg_start``/``seg_end``: (num_segments, runs).
    """
    out = np.zeros(seg_start.shape[1], dtype=np.int64)
    for af, al, bf, bl in zone_index:
        overlap = (np.minimum(seg_end[al], seg_end[bl]) - np.maximum(seg_start[af], seg_start[bf]))
        out += overlap > tol
    return out


def _sync_arcs(inp, sync):
    pts = getattr(sync, "points", sync)
    arcs = []
    for p in pts:
        if isinstance(p, dict):
            a, i, b, j = p["set_by"], p["after_segment"], p["waited_by"], p["before_segment"]
        elif hasattr(p, "set_by"):
            a, i, b, j = p.set_by, p.after_segment, p.waited_by, p.before_segment
        else:
            a, i, b, j = p
        arcs.append((inp.index(a), int(i), inp.index(b), int(j)))
    return arcs


def simulate(durations, zones, policy: str = "fixed_order", *, orders=None, sync=None,
             starts=None, perturbation: float = 0.1, runs: int = 1000, seed: int = 0,
             stop_time: float = 0.0, comm_time: float = 0.0, kinds=None) -> SimulationResult:
    """Simulate ``runs`` perturbed executions of the programs under an interlock policy.

    ``fixed_order`` needs ``sync`` (a SyncPlan or plan.json ``sync_points``) or ``orders``;
    ``fifo`` needs nothing more (exact ties go to the robot listed first); ``timed`` needs ``starts``.
    ``kinds``: per robot "motion"/"process" per segment; when given only motions are perturbed.
    """
    t0 = time.perf_counter()
    if policy not in POLICIES:
        raise ValueError(f"unknown policy {policy!r}; choose one of: {', '.join(POLICIES)}")
    if not 0 <= perturbation < 1:
        raise StationError("perturbation must be in [0, 1)", key="perturbation", value=perturbation)
    if runs < 1:
        raise StationError("runs must be >= 1", key="runs", value=runs)
    inp = normalize(durations, zones, orders, starts)
    sizes = np.array([d.size for d in inp.durations], dtype=np.int64)
    off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    flat = np.concatenate(inp.durations) if len(sizes) else np.zeros(0)
    mask = None
    if kinds is not None:
        kinds_l = [kinds[n] for n in inp.names] if isinstance(kinds, dict) else list(kinds)
        mask = np.concatenate([np.asarray(k) == "motion" for k in kinds_l])
    D = perturbed_durations(flat, perturbation, runs, seed, mask)
    zone_index = np.array([(off[a] + af, off[a] + al, off[b] + bf, off[b] + bl)
                           for a, af, al, b, bf, bl in inp.zones], dtype=np.int64).reshape(-1, 4)

    if policy == "fixed_order":
        if sync is not None:
            arcs = _sync_arcs(inp, sync)
        elif inp.first is not None:
            arcs = [(p.p, p.p_last, p.q, p.q_first) for p in inp.precedences()]
        else:
            raise StationError("fixed_order needs sync= or orders=", key="policy")
        graph = EventGraph(sizes, arcs, stop_time=stop_time, comm_time=comm_time)
        st = graph.starts(D)
        en = st + D
        nominal = float(np.max(graph.cycle_time(flat))) if flat.size else 0.0
        dead = np.zeros(runs, dtype=bool)
    elif policy == "timed":
        if inp.starts is None:
            raise StationError("the timed policy needs starts=", key="starts")
        st, en = _timed(inp, off, D)
        s0, e0 = _timed(inp, off, flat[:, None])
        nominal = float(_cycle(e0, off, sizes)[0]) if flat.size else 0.0
        dead = np.zeros(runs, dtype=bool)
    else:
        tables = _fifo_tables(inp, off)
        st, en, dead = _fifo_runs(np.ascontiguousarray(D.T), sizes, off, *tables,
                                  float(stop_time), float(comm_time))
        st, en = st.T, en.T
        s0, e0, d0 = _fifo_runs(np.ascontiguousarray(flat[None, :]), sizes, off, *tables,
                                float(stop_time), float(comm_time))
        nominal = float("nan") if d0[0] else float(_cycle(e0.T, off, sizes)[0])
    cycle = _cycle(en, off, sizes)
    cycle[dead] = np.nan
    collisions = count_collisions(zone_index, st, en)
    return SimulationResult(policy, cycle, collisions, dead, nominal, float(perturbation),
                            int(runs), int(seed), time.perf_counter() - t0)


def _cycle(en, off, sizes):
    last = [off[r + 1] - 1 for r in range(len(sizes)) if sizes[r]]
    if not last:
        return np.zeros(en.shape[1])
    return np.max(en[last], axis=0)


def _timed(inp, off, D):
    st = np.zeros_like(D)
    en = np.zeros_like(D)
    for r, (s, d) in enumerate(zip(inp.starts, inp.durations)):
        if not d.size:
            continue
        idle = np.diff(np.concatenate([[0.0], s])) - np.concatenate([[0.0], d[:-1]])
        g = slice(off[r], off[r + 1])
        en[g] = np.cumsum(idle[:, None] + D[g], axis=0)
        st[g] = en[g] - D[g]
    return st, en


def _fifo_tables(inp, off):
    """CSR lists of the zones requested before / released after every flat segment."""
    total = int(off[-1])
    acq = [[] for _ in range(total)]
    rel = [[] for _ in range(total)]
    for z, (a, af, al, b, bf, bl) in enumerate(inp.zones):
        acq[off[a] + af].append(z)
        acq[off[b] + bf].append(z)
        rel[off[a] + al].append(z)
        rel[off[b] + bl].append(z)

    def csr(lists):
        ptr = np.zeros(total + 1, dtype=np.int64)
        for g, lst in enumerate(lists):
            ptr[g + 1] = ptr[g] + len(lst)
        items = np.array([z for lst in lists for z in sorted(lst)], dtype=np.int64)
        return ptr, items

    ap, ai = csr(acq)
    rp, ri = csr(rel)
    return ap, ai, rp, ri, max(len(inp.zones), 1)


try:
    from numba import njit
except ImportError:  # pragma: no cover - numba is a dependency; keep a pure-Python path
    def njit(*args, **kwargs):
        def wrap(f):
            return f
        return wrap


@njit(cache=True)
def _fifo_one(d, sizes, off, ap, ai, rp, ri, num_zones, stop_time, comm_time, st, en):
    """One FIFO run. Returns True on deadlock. st/en (flat segments) are filled (NaN if never)."""
    nr = sizes.shape[0]
    T = np.zeros(nr)
    k = np.zeros(nr, np.int64)
    phase = np.zeros(nr, np.int64)        # 0 arrive (release, delay), 1 acquire, 2 done
    pos = np.zeros(nr, np.int64)          # zones acquired so far before segment k
    blocked = np.full(nr, -1, np.int64)   # zone waited for
    holder = np.full(num_zones, -1, np.int64)
    st[:] = np.nan
    en[:] = np.nan
    for r in range(nr):
        if sizes[r] == 0:
            phase[r] = 2
    while True:
        r = -1
        best = np.inf
        for x in range(nr):
            if phase[x] != 2 and blocked[x] < 0 and T[x] < best:
                best = T[x]
                r = x
        if r < 0:
            for x in range(nr):
                if phase[x] != 2:
                    return True     # everybody left is blocked
            return False
        g = off[r] + k[r]
        if phase[r] == 0:
            if k[r] > 0:                          # release zones left after segment k-1
                for t in range(rp[g - 1], rp[g]):
                    z = ri[t]
                    holder[z] = -1
                    for y in range(nr):
                        if blocked[y] == z:       # the waiting robot gets it now
                            holder[z] = y
                            blocked[y] = -1
                            pos[y] += 1
                            if T[y] < T[r]:
                                T[y] = T[r]
            if k[r] == sizes[r]:
                phase[r] = 2
                continue
            nreq = ap[g + 1] - ap[g]
            if nreq > 0:
                T[r] += (stop_time if k[r] > 0 else 0.0) + comm_time * nreq
            phase[r] = 1
            pos[r] = 0
            continue
        # phase 1: acquire the zones of segment k in order, one by one
        while pos[r] < ap[g + 1] - ap[g]:
            z = ai[ap[g] + pos[r]]
            if holder[z] < 0:
                holder[z] = r
                pos[r] += 1
            else:
                blocked[r] = z
                h = holder[z]
                steps = 0
                while blocked[h] >= 0 and steps <= nr:
                    h = holder[blocked[h]]
                    steps += 1
                    if h == r:
                        return True
                break
        if blocked[r] >= 0:
            continue
        st[g] = T[r]
        T[r] += d[g]
        en[g] = T[r]
        k[r] += 1
        phase[r] = 0


@njit(cache=True)
def _fifo_all(D, sizes, off, ap, ai, rp, ri, num_zones, stop_time, comm_time):
    runs, total = D.shape
    st = np.empty((runs, total))
    en = np.empty((runs, total))
    dead = np.zeros(runs, np.bool_)
    for n in range(runs):
        dead[n] = _fifo_one(D[n], sizes, off, ap, ai, rp, ri, num_zones, stop_time, comm_time,
                            st[n], en[n])
    return st, en, dead


def _fifo_runs(D, sizes, off, ap, ai, rp, ri, num_zones, stop_time, comm_time):
    return _fifo_all(D, sizes, off, ap, ai, rp, ri, num_zones, stop_time, comm_time)


def fifo_schedule(durations, zones, *, stop_time: float = 0.0, comm_time: float = 0.0):
    """Nominal (unperturbed) execution under permissive FIFO interlocks -- the industry baseline.

    Returns ``(starts, orders, cycle_time)``: segment starts per robot, the robot that entered
    each zone first ``{zone: robot}``, and the makespan; ``None`` when FIFO deadlocks."""
    inp = normalize(durations, zones)
    sizes = np.array([d.size for d in inp.durations], dtype=np.int64)
    off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    flat = np.concatenate(inp.durations) if len(sizes) else np.zeros(0)
    st, en, dead = _fifo_runs(np.ascontiguousarray(flat[None, :]), sizes, off,
                              *_fifo_tables(inp, off), float(stop_time), float(comm_time))
    if dead[0]:
        return None
    st = st[0]
    starts = {n: [float(x) for x in st[off[r]:off[r + 1]]] for r, n in enumerate(inp.names)}
    orders = {}
    for z, (a, af, al, b, bf, bl) in enumerate(inp.zones):
        orders[z] = inp.names[a] if st[off[a] + af] <= st[off[b] + bf] else inp.names[b]
    cycle = float(_cycle(en.T, off, sizes)[0]) if flat.size else 0.0
    return starts, orders, cycle
