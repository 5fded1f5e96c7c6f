"""The baseline: what a cell would run without robocell, computed on the same task plan."""
from __future__ import annotations

import numpy as np

from robocell.pipeline.context import ArcNotFound, Context, build_program
from robocell.pipeline.coordinate import candidate_pairs, make_oracle


# ----------------------------------------------------------------------------------------------
# the baseline: what a cell would run without robocell

BASELINE_METHOD = ("nearest capable robot with greedy balancing, nearest-neighbour order, one "
                   "configuration per task, interlocks on every shared zone, FIFO allocation")


def baseline_routes(ctx: Context, graphs) -> dict:
    st = ctx.station
    load = {r: 0.0 for r in st.robot_names}
    assign = {r: [] for r in st.robot_names}
    # tasks with the fewest capable robots first, then longest process time first
    capable = {}
    for task in st.tasks:
        capable[task.name] = [r for r in st.allowed(task) if task.name in graphs[r].node_task]
    order = sorted(st.tasks, key=lambda t: (len(capable[t.name]), -max(
        t.time_for(r) for r in capable[t.name]) if capable[t.name] else 0))
    forced = {}   # same_robot precedences: the partner's robot, once it is assigned
    for task in order:
        best = None
        for r in capable[task.name]:
            if task.name in forced and forced[task.name] != r and forced[task.name] in capable[task.name]:
                continue
            dist = float(np.linalg.norm(task.position - st.robot(r).T_world_base[:3, 3]))
            key = (round(load[r] + task.time_for(r), 6), dist)
            if best is None or key < best[0]:
                best = (key, r)
        r = best[1]
        load[r] += task.time_for(r) + 0.5   # rough motion allowance of a planner by hand
        assign[r].append(task.name)
        for p in st.precedences:
            if p.same_robot and task.name in (p.before, p.after):
                forced[p.after if task.name == p.before else p.before] = r
    routes = {}
    for r in st.robot_names:
        g = graphs[r]
        first_node = {}
        for n, tn in enumerate(g.node_task):
            if tn is not None and tn not in first_node:
                first_node[tn] = n
        left = list(assign[r])
        cur = 0
        seq = []
        while left:
            nxt = min(left, key=lambda t: g.cost[cur, first_node[t]])
            seq.append((nxt, g.configs[first_node[nxt]]))
            cur = first_node[nxt]
            left.remove(nxt)
        routes[r] = _repair_precedences(st, seq)
    return routes


def _repair_precedences(st, seq):
    """Move tasks later in a route until same-robot precedences hold (stable)."""
    names = [t for t, _ in seq]
    changed = True
    while changed:
        changed = False
        for p in st.precedences:
            if p.before in names and p.after in names:
                ia, ib = names.index(p.before), names.index(p.after)
                if ia > ib:
                    item = seq.pop(ib)
                    seq.insert(ia, item)
                    names = [t for t, _ in seq]
                    changed = True
    return seq


def interlock_zones(cells: dict, *, per_pair: bool):
    """Interlock zones as a cell programmer sets them up from the colliding cells
    {(ra, rb): [(i, j), ...]}: one per connected block of cells (its bounding rectangle: the robot
    holds the shared area from entering to leaving it), or one per robot pair (per_pair)."""
    from robocell.coordination import Zone
    zones = []
    for (ra, rb), c in cells.items():
        if per_pair:
            groups = [c]
        else:
            left = set(c)
            groups = []
            while left:
                stack = [left.pop()]
                comp = []
                while stack:
                    i, j = stack.pop()
                    comp.append((i, j))
                    for di in (-1, 0, 1):
                        for dj in (-1, 0, 1):
                            n = (i + di, j + dj)
                            if n in left:
                                left.remove(n)
                                stack.append(n)
                groups.append(comp)
        for comp in groups:
            ii = [i for i, _ in comp]
            jj = [j for _, j in comp]
            zones.append(Zone(ra, min(ii), max(ii), rb, min(jj), max(jj)))
    return zones


def run_baseline(ctx: Context, graphs) -> dict:
    """The baseline's cycle time. It plans its own motions and checks (fresh caches), so that its
    figure does not depend on which motions the optimizer happened to plan first."""
    import dataclasses
    from robocell.pipeline.budget import Budget
    from robocell.sync import simulate
    ctx = dataclasses.replace(ctx, motion_cache={}, pair_cache={}, blocked=set(), budget=Budget(),
                              no_path={}, isolated=set(), restarted=set(), no_path_quick={})
    req = ctx.station.requirements
    routes = baseline_routes(ctx, graphs)
    # a cell programmer interlocks whole motions (no waiting at the via-points of a motion)
    try:
        programs = {r: build_program(ctx, r, routes[r], split=False)
                    for r in ctx.station.robot_names}
    except ArcNotFound as exc:   # its nearest-neighbour order needs a motion no planner found
        return {"cycle_time": None, "method": BASELINE_METHOD, "num_zones": 0, "deadlock": False,
                "programs": {}, "makespan_no_interlocks": None,
                "error": f"no baseline: {exc}"}
    cands = candidate_pairs(ctx, programs)
    oracle = make_oracle(ctx, programs)
    cells: dict = {}
    for ra, i, rb, j in cands:
        if oracle(ra, i, rb, j):
            cells.setdefault((ra, rb), []).append((i, j))
    # interlock zones as a cell programmer sets them up: one per connected block of colliding
    # segment pairs (its bounding rectangle: the robot holds the shared area from entering to
    # leaving it); if FIFO allocation deadlocks on them, one zone per robot pair.
    durations = {r: p.durations for r, p in programs.items()}
    sim = None
    for coarse in (False, True):
        zones = interlock_zones(cells, per_pair=coarse)
        sim = simulate(durations, zones, "fifo", perturbation=0.0, runs=1, seed=ctx.seed,
                       stop_time=req.sync_stop_time, comm_time=req.sync_comm_time)
        if sim.num_deadlocks == 0:
            break
    deadlock = sim.num_deadlocks > 0
    ct = float(sim.nominal_cycle_time)
    return {"cycle_time": None if not np.isfinite(ct) else ct, "method": BASELINE_METHOD,
            "num_zones": len(zones), "deadlock": deadlock, "programs": programs,
            "makespan_no_interlocks": max(sum(p.durations) for p in programs.values())}
