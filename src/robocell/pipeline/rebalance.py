"""Feedback of the planned programs into balancing (thesis 2.5, 3.4): once motions are planned,
the programs are longer than the balancing estimated (motions detour around the part and fixture;
the routes' arcs are not the cheapest ones), and unevenly so. Move tasks off the robot that ends
the cycle onto a robot that can do them, where the estimate says the cycle gets shorter; plan the
two changed programs (lazy sequencing: re-sequenced on planned times), coordinate, and keep a move
only when the coordinated makespan drops. Swaps (a task each way) keep the loads even where a
single move would overload the receiving robot. On stud-welding-4r: 39.46 -> 38.84 s schedule
makespan in 8 trials."""
from __future__ import annotations

import numpy as np

from robocell.pipeline.context import Context, cached_motion, ptp_times


def _arc_time(ctx: Context, robot: str, qa, qb) -> float:
    """The planned motion time when the motion is planned (either way round), else its lower
    bound (synchronized PTP)."""
    m = cached_motion(ctx, robot, qa, qb)
    if m is not None:
        return float(m.duration)
    return float(ptp_times(ctx.models[robot], np.asarray(qa)[None], np.asarray(qb)[None])[0, 0])


def _stops(ctx: Context, robot: str, route) -> list:
    home = np.asarray(ctx.station.robot(robot).q_home, float)
    return [home] + [np.asarray(q) for _, q in route] + [home]


def removal_saving(ctx: Context, robot: str, route, k: int) -> float:
    """Program time saved by taking the k-th task out of the route (process + the detour)."""
    s = _stops(ctx, robot, route)
    task = route[k][0]
    return (ctx.station.task(task).time_for(robot) + _arc_time(ctx, robot, s[k], s[k + 1])
            + _arc_time(ctx, robot, s[k + 1], s[k + 2]) - _arc_time(ctx, robot, s[k], s[k + 2]))


def best_insertion(ctx: Context, graph, robot: str, route, task: str):
    """Cheapest insertion of `task` into the route of `robot` over every position and every
    configuration of the robot's routing graph: (added time incl. process, position, config),
    or None when the robot has no configuration for the task."""
    nodes = [n for n, t in enumerate(graph.node_task) if t == task]
    if not nodes:
        return None
    s = _stops(ctx, robot, route)
    proc = ctx.station.task(task).time_for(robot)
    best = None
    for k in range(len(s) - 1):
        base = _arc_time(ctx, robot, s[k], s[k + 1])
        for n in nodes:
            q = graph.configs[n]
            add = proc + _arc_time(ctx, robot, s[k], q) + _arc_time(ctx, robot, q, s[k + 1]) - base
            if best is None or add < best[0] - 1e-12:
                best = (add, k, q)
    return best


def rebalance(ctx: Context, graphs, current, *, max_trials: int, deadline: float,
              conflicts=(), moves_per_round: int = 10, direction_trials: int = 8):
    """Move single tasks off the robot whose program ends the schedule (see the module
    docstring). `current` is a Coordinated (complete=False is enough); returns the best
    Coordinated found (the same object when no move helped) and the number of trials. A trial
    plans the two changed programs and coordinates them; at most `max_trials` (the work budget),
    stops at `deadline` (a cap, recorded in ctx.budget). `conflicts`: partitioning conflicts
    (task i, robot a, task j, robot b) as from balance.task_conflict_sets; moves that break more
    of them than they mend (robots working closer to each other) are tried last. A trial whose
    programs are shorter but whose robots wait longer gets the route-direction search
    (coordinate.improve_directions, `direction_trials` variants)."""
    import time
    from robocell.pipeline.balance import same_robot_rules_hold
    from robocell.pipeline.coordinate import (CoordinationFailed, coordinate_programs,
                                              improve_directions)
    from robocell.pipeline.sequence import plan_programs
    from robocell.pipeline.context import ArcNotFound
    st = ctx.station
    tindex = {t: k for k, t in enumerate(st.task_names)}
    partners = {}          # (task index, robot) -> [(task index, robot)] in conflict with it
    for i, a, j, b in conflicts:
        partners.setdefault((i, a), []).append((j, b))
        partners.setdefault((j, b), []).append((i, a))
    trials = 0
    tabu = set()       # (task, from, to) moves tried without success on the current programs
    while trials < max_trials:
        programs = current.programs
        routes = {r: list(p.route) for r, p in programs.items()}
        ends = {r: current.starts[r][-1] + programs[r].durations[-1] for r in programs}
        length = {r: sum(p.durations) for r, p in programs.items()}
        crit = max(programs, key=lambda r: (ends[r], length[r], r))
        robot_of = {tindex[t]: r for r, route in routes.items() for t, _ in route}

        def broken(task, r):
            return sum(1 for j, b in partners.get((tindex[task], r), ()) if robot_of.get(j) == b)

        bar = current.makespan - 1e-3
        moves = [m for m in _moves(ctx, graphs, routes, length, crit, broken, bar)
                 if m[3] not in tabu]
        moves.sort(key=lambda m: m[:3])
        improved = False
        for extra, est, label, key, new in moves[:moves_per_round]:
            if trials >= max_trials:
                break
            if time.perf_counter() > deadline:
                ctx.budget.hit("rebalancing (cut by the time cap)")
                return current, trials
            tabu.add(key)
            if not same_robot_rules_hold(ctx, {**routes, **new}):
                continue
            trials += 1
            try:
                planned = plan_programs(ctx, graphs, new, robots=list(new), effort="quick")
            except ArcNotFound:
                continue
            trial = {**programs, **planned}
            if max(sum(trial[r].durations) for r in new) >= bar:
                continue
            try:
                co = coordinate_programs(ctx, trial, complete=False, exact_sync=False,
                                         time_limit=max(1.0, min(10.0, deadline - time.perf_counter())))
            except CoordinationFailed:
                continue
            if co.makespan >= current.makespan - 1e-3 and direction_trials:
                # the programs are shorter but the robots wait for each other: the route
                # directions and starting tasks decide where each robot is when
                trial_routes = {r: list(p.route) for r, p in trial.items()}
                _, _, co = improve_directions(ctx, trial_routes, trial, co, deadline=deadline,
                                              max_trials=direction_trials)
            if co.makespan < current.makespan - 1e-3:
                co.candidate = current.candidate
                current = co
                improved = True
                tabu.clear()
                break
        if not improved:
            break
    return current, trials


def _moves(ctx: Context, graphs, routes, length, crit, broken, bar):
    """Candidate moves off robot `crit`, with estimated program times (planned motion times
    where known, else lower bounds): a task to another robot, or a task swapped with one of
    another robot, when the estimate is below `bar`. Yields (conflicts added, estimated longer
    program of the two, label, tabu key, {robot: new route})."""
    st = ctx.station
    for k, (task, _) in enumerate(routes[crit]):
        rest = routes[crit][:k] + routes[crit][k + 1:]
        short = length[crit] - removal_saving(ctx, crit, routes[crit], k)
        for q in routes:
            if q == crit or q not in st.allowed(st.task(task)):
                continue
            ins = best_insertion(ctx, graphs[q], q, routes[q], task)
            if ins is None:
                continue
            extra = max(0, broken(task, q) - broken(task, crit))
            est = max(short, length[q] + ins[0])
            if est < bar:
                yield (extra, est, f"move {task} {crit}->{q}", (task, crit, q),
                       {crit: rest, q: routes[q][:ins[1]] + [(task, ins[2])] + routes[q][ins[1]:]})
            # swaps: a task of q comes back to crit
            for m, (other, _) in enumerate(routes[q]):
                if crit not in st.allowed(st.task(other)):
                    continue
                q_rest = routes[q][:m] + routes[q][m + 1:]
                back = best_insertion(ctx, graphs[crit], crit, rest, other)
                there = best_insertion(ctx, graphs[q], q, q_rest, task)
                if back is None or there is None:
                    continue
                est = max(short + back[0],
                          length[q] - removal_saving(ctx, q, routes[q], m) + there[0])
                if est >= bar:
                    continue
                extra = max(0, broken(task, q) - broken(task, crit)
                            + broken(other, crit) - broken(other, q))
                yield (extra, est, f"swap {task} {crit}->{q}, {other} {q}->{crit}",
                       (task, crit, q, other),
                       {crit: rest[:back[1]] + [(other, back[2])] + rest[back[1]:],
                        q: q_rest[:there[1]] + [(task, there[2])] + q_rest[there[1]:]})
