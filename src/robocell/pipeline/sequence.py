"""Lazy sequencing (thesis 2.5): plan the motions of a route, re-sequence on what was learned
(planned times, motions blocked by another robot standing at home), repeat."""
from __future__ import annotations

import numpy as np

from robocell.pipeline.segments import RobotProgram
from robocell.pipeline.context import (HOLD_TIME, ArcNotFound, Context, blocked_at_home,
                                      build_program)


# ----------------------------------------------------------------------------------------------
# sequencing on planned motion times (lazy sequencing, thesis 2.5)

def resequence(ctx: Context, graphs, robot: str, route, *, time_limit: float,
               effort: str = "full"):
    """Re-solve one robot's GTSP (home fixed, closed tour, precedences on its tasks) with the PTP
    lower bounds replaced by planned times for the arcs already planned; returns the new route."""
    from robocell.sequencing import GTSPProblem, solve_gtsp
    g = graphs[robot]
    tasks = [t for t, _ in route]
    clusters = [[0]] + [[n for n, tn in enumerate(g.node_task) if tn == t] for t in tasks]
    nodes = sorted({n for c in clusters for n in c})
    pos = {n: k for k, n in enumerate(nodes)}
    C = g.cost[np.ix_(nodes, nodes)].copy()
    for a_i, na in enumerate(nodes):
        for b_i, nb in enumerate(nodes):
            key = (robot, np.round(g.configs[na], 9).tobytes(), np.round(g.configs[nb], 9).tobytes())
            m = ctx.motion_cache.get(key)
            if m is not None:
                C[a_i, b_i] = m.duration
            if (robot, key[1], key[2]) in ctx.blocked:
                C[a_i, b_i] += BLOCKED_PENALTY
            quick = effort == "quick" and (key in ctx.no_path_quick or
                                           (robot, key[2], key[1]) in ctx.no_path_quick)
            if quick or key in ctx.no_path or (robot, key[2], key[1]) in ctx.no_path or \
                    (robot, key[1]) in ctx.isolated or (robot, key[2]) in ctx.isolated:
                C[a_i, b_i] = NO_PATH_COST
    tindex = {t: k + 1 for k, t in enumerate(tasks)}
    prec = [(tindex[p.before], tindex[p.after]) for p in ctx.station.precedences
            if p.before in tindex and p.after in tindex]
    prob = GTSPProblem(C, [[pos[n] for n in c] for c in clusters], precedences=prec,
                       start_cluster=0, closed=True)
    res = solve_gtsp(prob, method=ctx.budget.gtsp, time_limit=time_limit, seed=ctx.seed)
    tour = [nodes[k] for k in res.solution["tour"]]
    return [(g.node_task[n], g.configs[n]) for n in tour if n != 0], res


def _program_cost(ctx: Context, prog: RobotProgram) -> float:
    return sum(prog.durations) + BLOCKED_PENALTY * len(blocked_motions(ctx, prog))


BLOCKED_PENALTY = 1000.0   # s added to a motion that another robot standing at home blocks
NO_PATH_COST = 1e6         # s: an arc no motion planner found (infinite; finite for the solvers)
MAX_ARC_ROUNDS = 8         # re-sequencing rounds around arcs without a motion, per program


def blocked_motions(ctx: Context, prog: RobotProgram) -> list:
    """Motion segments of `prog` that collide with another robot standing at its home: such a
    motion can only run while that robot is away, which robots starting and ending at home may
    make impossible. Certified checks of the motion against the static home configurations."""
    out = []
    for seg in prog.segments:
        if seg.kind != "motion" or seg.duration <= HOLD_TIME:
            continue
        for o in ctx.station.robots:
            if o.name == prog.robot:
                continue
            key = ("home", prog.robot, seg.q_start.tobytes(), seg.q_end.tobytes(), o.name)
            hit = ctx.pair_cache.get(key)
            if hit is None:
                hit = blocked_at_home(ctx, prog.robot, seg.pieces(), o.name)
                ctx.pair_cache[key] = hit
            if hit:
                out.append(seg)
                break
    return out


def plan_programs(ctx: Context, graphs, routes, *, resequence_time: float = 1.0, max_rounds: int = 4,
                  robots=None, effort: str = "full"):
    """Plan motions along each route; where planned times exceed the lower bounds, or a motion is
    blocked by another robot standing at home, re-sequence with what was learned and plan again,
    until the route is stable (lazy sequencing, thesis 2.5). Programs for every robot of the
    station (a robot without a route stays at home), or for `robots` only."""
    programs = {}
    for r in (ctx.station.robot_names if robots is None else robots):
        route, prog = program_around_missing_arcs(ctx, graphs, r, routes.get(r, []),
                                                  resequence_time=resequence_time, effort=effort)
        for _ in range(max_rounds):
            if len(route) < 2:
                break
            for seg in blocked_motions(ctx, prog):
                ctx.blocked.add((r, np.round(seg.q_start, 9).tobytes(), np.round(seg.q_end, 9).tobytes()))
                ctx.blocked.add((r, np.round(seg.q_end, 9).tobytes(), np.round(seg.q_start, 9).tobytes()))
            new_route, _res = resequence(ctx, graphs, r, route, time_limit=resequence_time,
                                         effort=effort)
            if [t for t, _ in new_route] == [t for t, _ in route] and all(
                    np.allclose(a, b) for (_, a), (_, b) in zip(new_route, route)):
                break
            try:
                new_prog = build_program(ctx, r, new_route, effort=effort)
            except ArcNotFound:
                continue            # remembered (ctx.no_path): the next round plans around it
            if _program_cost(ctx, new_prog) < _program_cost(ctx, prog) - 1e-9:
                route, prog = new_route, new_prog
            else:
                break
        programs[r] = prog
    return programs


def program_around_missing_arcs(ctx: Context, graphs, robot: str, route, *,
                                resequence_time: float = 1.0, effort: str = "full"):
    """(route, program) of `robot`: its program on `route`; when a motion between two stops is
    not found (ArcNotFound), that arc gets infinite cost and the route is re-sequenced (other
    order, other configurations of the same tasks) and planned again, up to MAX_ARC_ROUNDS times.
    Raises the last ArcNotFound when no order of the route's tasks avoids the missing arcs."""
    for _ in range(MAX_ARC_ROUNDS):
        try:
            return route, build_program(ctx, robot, route, effort=effort)
        except ArcNotFound as exc:
            last = exc
        if not route:
            raise last
        new_route, res = resequence(ctx, graphs, robot, route, time_limit=resequence_time,
                                    effort=effort)
        if res.objective is None or res.objective >= NO_PATH_COST:
            raise last          # every order of these tasks needs an arc without a motion
        route = new_route
    raise last
