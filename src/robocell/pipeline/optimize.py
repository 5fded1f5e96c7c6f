"""`optimize(station)`: the whole station pipeline (DESIGN.md).

    plan_tasks -> routing (balancing + sequencing on motion-time lower bounds)
      -> plan_motions (certified, OMPL where the straight motion collides; route re-sequenced on
         the planned times: the lazy sequencing of thesis 2.5)
      -> coordinate (lazy loop: collision information only for segment pairs the schedule runs
         at the same time)  -> synchronize -> robustness study -> plan dict

The loop over candidate routings is the thesis' feedback: a routing whose coordination needs long
waits is replaced by the next candidate when that one coordinates to a shorter cycle.
The baseline (industry practice without robocell) is computed in the same run.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

from robocell.errors import RobocellError
from robocell.progress import stage
from robocell.station.model import Station
from robocell.pipeline.balance import (balance_soft_conflicts, balance_with_conflicts,
                                      conflicts_from_core, conflicts_from_waits,
                                      idle_blockers_get_work, free_makespan,
                                      repair_same_robot, same_robot_rules_hold,
                                      routes_from_solution, routing_lower_bound, routing_problem,
                                      task_conflict_sets)
from robocell.pipeline.baseline import run_baseline
from robocell.pipeline.budget import (DIRECTIONS_WITHIN, LP_BOUND_CAP, MAX_FEEDBACK,
                                      MOTION_RESTARTS, PARTITION_MARGINS, REBALANCE_TRIALS,
                                      REPAIR_TRIALS,
                                      SOFT_SLACK, direction_trials, routing_rounds)
from robocell.pipeline.context import (ArcNotFound, Context, StageLog, build_graphs,
                                      build_program, forget_detours, put_back_motions)
from robocell.pipeline.coordinate import (CoordinationFailed, Coordinated, _Candidate,
                                          coordinate_programs, improve_directions, repair_routes)
from robocell.pipeline.planjson import build_plan
from robocell.pipeline.sequence import plan_programs
from robocell.pipeline.strategies import get_strategy, register_strategy


# ----------------------------------------------------------------------------------------------
# the whole pipeline

@dataclass
class Optimized:
    plan: dict
    coordinated: Coordinated
    baseline: dict
    context: Context


def optimize(station: Station, *, strategy="coordinate", time_limit: float = 120.0, seed: int = 0,
             perturbation: float = 0.1, runs: int = 1000, with_baseline: bool = True) -> Optimized:
    """Run the whole pipeline on `station` with a global `strategy` (a registered name, see
    robocell.pipeline.strategies, or a callable) and return the plan (a plan.json dict) and the
    pieces. Deterministic for a given seed."""
    name, fn = get_strategy(strategy)
    result = fn(station, time_limit=time_limit, seed=seed, perturbation=perturbation, runs=runs,
                with_baseline=with_baseline)
    result.plan.setdefault("strategy", name)
    return result


@register_strategy("coordinate", "balance and sequence, then coordinate by waiting, with "
                                 "feedback (thesis 2.5)")
def optimize_coordinate(station: Station, *, time_limit: float = 120.0, seed: int = 0,
                        perturbation: float = 0.1, runs: int = 1000,
                        with_baseline: bool = True) -> Optimized:
    """The `coordinate` strategy: the stages chained with the candidate loop and its feedback.

    time_limit bounds the optimization stages (routing, coordination); task planning and motion
    planning run to completion. Deterministic for a given seed."""
    from robocell.balancing import solve_routing
    from robocell.balancing.routing import bnb_practical
    from robocell.balancing.routing_lp import additive_rcmax_bound, routing_lp
    from robocell.geometry import CollisionWorld
    from robocell.kinematics import build_robot_model
    from robocell.sync import robustness
    from robocell.taskplan import plan_tasks

    log = StageLog()
    t_all = time.perf_counter()

    with stage("task planning"):
        t0 = time.perf_counter()
        models = {r.name: build_robot_model(r) for r in station.robots}
        world = CollisionWorld(station, models)
        taskplan = plan_tasks(station, models, seed=seed)
        ctx = Context(station, models, world, taskplan, seed)
        from robocell.pipeline.diagnose import NoPlanError, precedence_problems
        problems = precedence_problems(station, taskplan)
        if problems:
            raise NoPlanError("no plan exists: " + "; ".join(problems))
        log.add("taskplan", time.perf_counter() - t0, configurations=int(sum(
            len(v) for v in taskplan.configs.values())))

    with stage("routing (balancing + sequencing)"):
        t0 = time.perf_counter()
        graphs = build_graphs(ctx)
        problem = routing_problem(ctx, graphs)
        budget = max(2.0, 0.15 * time_limit)
        candidates = []
        small = bnb_practical(problem)
        if small:   # exact (Paper E branch and bound)
            first = solve_routing(problem, method="bnb", time_limit=budget, seed=seed)
        else:       # local search on a work budget
            first = solve_routing(problem, method="heuristic", time_limit=max(budget, 60.0),
                                  bound="simple",     # (the LP bounds are computed below)
                                  seed=seed, gtsp_method=ctx.budget.gtsp,
                                  max_rounds=routing_rounds(problem.num_tasks, problem.num_robots))
        ctx.budget.note(first, "routing (cut by its time cap)")
        if first.objective is None:
            raise RobocellError(f"routing found no solution: {first.summary()}")
        sol = first.solution
        if not same_robot_rules_hold(ctx, routes_from_solution(ctx, graphs, sol)):
            sol = repair_same_robot(ctx, graphs, problem, sol, time_limit=max(1.0, budget / 4))
        if sol is not None:
            candidates.append(_Candidate("routing", sol))
        rc_bound, rc_res = routing_lower_bound(problem, time_limit=max(5.0, budget / 2), seed=seed)
        lp_bound = lp_rcmax = None
        lp_stats: dict = {}
        if not small:
            lp = routing_lp(problem, time_limit=max(LP_BOUND_CAP, budget), stats=lp_stats)
            if lp_stats.get("time_limit_hit"):
                ctx.budget.hit("routing LP bound (cut by its time cap)")
            lp_bound = lp.bound
            lp_rcmax, res = additive_rcmax_bound(problem, lp, time_limit=max(LP_BOUND_CAP, budget),
                                                 seed=seed, beat=max(lp_bound or 0.0, rc_bound or 0.0))
            ctx.budget.note(res, "routing LP + R||Cmax bound (cut by its time cap)")
        # proven bounds, the best is reported: R||Cmax on cheapest in-arcs (integer ms, proven
        # fast), the LP with subtour cuts (robocell.balancing.routing_lp: the routes' structure,
        # fractional assignment), R||Cmax on the LP's additive route bounds (whole tasks per
        # robot), and the exact routing optimum when the branch and bound finished (the
        # heuristic's own bound is weaker and depends on a time-limited call)
        bounds = {"rcmax": rc_bound, "lp": lp_bound, "lp_rcmax": lp_rcmax,
                  "exact": first.bound if small and first.limit is None else None}
        routing_bound = max((b for b in bounds.values() if b is not None), default=0.0)
        # the feedback of coordination into balancing (thesis 3.4, model 3.3): assignments that
        # keep robots out of each other's working areas are coordinated too, and the best cycle
        # time wins. "partitioned": only the conflicts one robot resolves by doing both tasks when
        # not all can hold (balance_with_conflicts); "soft-partitioned": as many conflicts as a
        # load budget allows, at each partition margin (a wider margin keeps robots further apart
        # at the price of a less even balance; which wins depends on the cell)
        conflict_sets = task_conflict_sets(ctx, graphs, PARTITION_MARGINS)
        part, _ = balance_with_conflicts(ctx, graphs, problem, conflict_sets[0],
                                         time_limit=max(1.0, budget / 2))
        if part is not None:
            candidates.append(_Candidate("partitioned", part, tuple(conflict_sets[0])))
        free = free_makespan(ctx, problem, time_limit=max(1.0, budget / 2))
        for margin, conflicts in zip(PARTITION_MARGINS, conflict_sets if free else ()):
            soft, _ = balance_soft_conflicts(ctx, graphs, problem, conflicts, reference=free,
                                             slack=SOFT_SLACK, time_limit=max(1.0, budget / 2))
            if soft is not None:
                candidates.append(_Candidate(f"soft-partitioned+{margin:g}m", soft,
                                             tuple(conflicts), True))
        # soft-partitioned first: they usually coordinate best, and candidates far behind the
        # best so far skip the route-direction search (work saved)
        candidates.sort(key=lambda c: not c.soft)
        log.add("routing", time.perf_counter() - t0, status=first.status.value,
                objective=first.objective, bound=routing_bound, method=first.method,
                bound_status=rc_res.status.value,
                bounds={k: None if b is None else round(b, 4) for k, b in bounds.items()},
                lp_bound=lp_stats or None)

    best = None
    t_mot = t_coord = 0.0
    coord_budget = max(5.0, 0.5 * time_limit)
    seen = set()
    tried = []
    cores = []                    # infeasible cores of the candidates that failed (diagnosis)
    learned: set = set()          # balancing conflicts learned from coordination waits
    tried_conflicts: set = set()
    deadline_all = t_all + time_limit

    def feed_back(base_name: str) -> None:
        """A new candidate: balancing with the conflicts of candidate `base_name` and all the
        conflicts learned so far (at most MAX_FEEDBACK such candidates, each set of conflicts
        once)."""
        feedback = sum(1 for c in candidates if c.name.startswith("feedback"))
        if feedback >= MAX_FEEDBACK:
            return
        base = next(c for c in candidates if c.name == base_name)
        extra = tuple(sorted(set(base.conflicts) | learned))
        if extra in tried_conflicts:
            return
        tried_conflicts.add(extra)
        if base.soft:     # as many of them as the load budget allows
            sol, _ = balance_soft_conflicts(ctx, graphs, problem, list(extra), reference=free,
                                            slack=SOFT_SLACK, time_limit=max(1.0, budget / 2))
        else:
            sol, _ = balance_with_conflicts(ctx, graphs, problem, list(extra),
                                            time_limit=max(1.0, budget / 2))
        if sol is not None:
            candidates.append(_Candidate(f"feedback{feedback + 1}", sol, extra, base.soft))

    with stage("motions and coordination", total=len(candidates) + MAX_FEEDBACK) as advance:
        k = -1
        while k + 1 < len(candidates):
            k += 1
            cand = candidates[k]
            routes = idle_blockers_get_work(ctx, graphs,
                                            routes_from_solution(ctx, graphs, cand.solution))
            if not same_robot_rules_hold(ctx, routes):
                tried.append({"candidate": cand.name,
                              "error": "breaks a same_robot precedence flag (routing ignores them)"})
                advance()
                continue
            sig = tuple((r, tuple(t for t, _ in routes[r])) for r in sorted(routes))
            if sig in seen:
                advance()
                continue
            seen.add(sig)
            t0 = time.perf_counter()
            try:
                programs = plan_programs(ctx, graphs, routes)
            except ArcNotFound as exc:
                tried.append({"candidate": cand.name, "error": str(exc), "arc": {
                    "robot": exc.robot, "from_task": exc.from_task, "to_task": exc.to_task,
                    "detail": exc.detail}})
                t_mot += time.perf_counter() - t0
                advance()
                continue
            t_mot += time.perf_counter() - t0
            t0 = time.perf_counter()
            per = coord_budget / (2 + MAX_FEEDBACK)
            try:
                try:
                    co = coordinate_programs(ctx, programs, time_limit=per, exact_sync=False,
                                             complete=False)
                except CoordinationFailed as exc:
                    # infeasible orders: repair the routes of the robots in the infeasible core
                    routes, programs, co = repair_routes(ctx, routes, programs, exc,
                                                         deadline=time.perf_counter() + 4 * per,
                                                         max_trials=REPAIR_TRIALS)
                    if co is None:
                        raise
                # route directions only for candidates near the best so far (work saved where
                # they could not win)
                if best is None or co.makespan < DIRECTIONS_WITHIN * best.cycle_time:
                    routes, programs, co = improve_directions(
                        ctx, routes, programs, co, deadline=time.perf_counter() + 4 * per,
                        max_trials=direction_trials(sum(len(p.segments) for p in programs.values())))
                co = coordinate_programs(ctx, programs, time_limit=per, exact_sync=False)
            except CoordinationFailed as exc:
                tried.append({"candidate": cand.name, "error": str(exc)})
                if exc.core_problem is not None:
                    cores.append({"candidate": cand.name, "explanation": str(exc),
                                  "problem": exc.core_problem})
                t_coord += time.perf_counter() - t0
                advance()
                if exc.core and exc.programs and (best is None or
                                                  time.perf_counter() < deadline_all - per):
                    # what made it infeasible goes back into balancing, as waits do below (while
                    # there is no plan at all, past the time limit too: MAX_FEEDBACK bounds it)
                    learned |= set(conflicts_from_core(ctx, exc.programs, exc.core))
                    feed_back(best.candidate if best is not None else cand.name)
                continue
            t_coord += time.perf_counter() - t0
            co.candidate = cand.name
            tried.append({"candidate": cand.name, "schedule_makespan": round(co.makespan, 4),
                          "cycle_time": round(co.cycle_time, 4), "zones": len(co.zones)})
            if best is None or co.cycle_time < best.cycle_time - 1e-9:
                best = co
            advance()
            if time.perf_counter() > deadline_all:
                ctx.budget.hit("candidate loop (stopped by --time-limit)")
                break
            # feedback: the waits of every schedule so far become balancing conflicts, added to
            # those of the best candidate, for a new candidate (thesis 2.5: what coordination
            # learned goes back into balancing)
            learned |= set(conflicts_from_waits(ctx, co))
            if time.perf_counter() >= deadline_all - per:
                if sum(1 for c in candidates if c.name.startswith("feedback")) < MAX_FEEDBACK:
                    ctx.budget.hit("candidate loop (stopped by --time-limit)")
            else:
                feed_back(best.candidate)
    if best is None:
        from robocell.pipeline.diagnose import NoPlanError, home_blocking, no_plan_message
        blocks = home_blocking(station, world, taskplan)
        raise NoPlanError(no_plan_message(tried, blocks), tried=tried, blocks=blocks,
                          cores=cores)
    with stage("detours of the best candidate re-planned"):
        t0 = time.perf_counter()
        before_polish = best.cycle_time
        best, n_detours = _polished(ctx, graphs, best, coord_budget)
        t_polish = time.perf_counter() - t0
    with stage("rebalancing on planned programs"):
        t0 = time.perf_counter()
        before = best.cycle_time
        best, n_trials = _rebalanced(ctx, graphs, best, coord_budget, conflict_sets[0])
        t_rebalance = time.perf_counter() - t0
    with stage("detours of the rebalanced programs re-planned"):
        t0 = time.perf_counter()
        before_polish2 = best.cycle_time
        best, n_detours2 = _polished(ctx, graphs, best, coord_budget)
        t_polish += time.perf_counter() - t0
    log.add("motions", t_mot, num_motions=len(ctx.motion_cache))
    log.add("coordination", t_coord, status=best.status, iterations=best.iterations,
            rounds=best.rounds, checked_pairs=best.num_checked, segment_pairs=best.num_segment_pairs,
            candidates=tried, chosen=best.candidate)
    log.add("detours", t_polish, robots_changed=n_detours, restarts=MOTION_RESTARTS,
            cycle_before=round(before_polish, 4), cycle_after=round(before, 4),
            robots_changed_after_rebalancing=n_detours2,
            cycle_after_rebalancing=round(best.cycle_time, 4))
    log.add("rebalancing", t_rebalance, trials=n_trials, cycle_before=round(before, 4),
            cycle_after=round(before_polish2, 4))

    with stage("synchronization"):
        t0 = time.perf_counter()
        from robocell.sync import synchronize
        req = station.requirements
        durations = {r: p.durations for r, p in best.programs.items()}
        sync = synchronize(durations, best.zones, best.orders, best.starts,
                           stop_time=req.sync_stop_time, comm_time=req.sync_comm_time,
                           method="greedy", exact_time_limit=20.0, seed=seed)
        best.sync = sync
        best.cycle_time = float(sync.cycle_time)
        log.add("synchronization", time.perf_counter() - t0, status=sync.status,
                num_points=sync.num_points, exact_num_points=sync.stats.get("exact_num_points"))

    with stage("robustness study"):
        t0 = time.perf_counter()
        kinds = {r: [s.kind for s in p.segments] for r, p in best.programs.items()}
        rob = robustness(durations, best.zones, orders=best.orders, sync=sync, starts=best.starts,
                         perturbation=perturbation, runs=runs, seed=seed,
                         stop_time=req.sync_stop_time, comm_time=req.sync_comm_time, kinds=kinds)
        # FIFO on the zones a cell programmer would set (one per block of colliding cells, a
        # superset of the exact zones): FIFO on the exact, overlapping zones often deadlocks
        from robocell.pipeline.baseline import interlock_zones
        from robocell.sync import simulate
        cells = {pair: [c for c, v in cs.items() if v] for pair, cs in best.lazy.checked.items()}
        blocks = interlock_zones({p: c for p, c in cells.items() if c}, per_pair=False)
        rob["policies"]["fifo_blocks"] = simulate(
            durations, blocks, "fifo", perturbation=perturbation, runs=runs, seed=seed,
            stop_time=req.sync_stop_time, comm_time=req.sync_comm_time, kinds=kinds).to_json()
        log.add("robustness", time.perf_counter() - t0)

    baseline = None
    if with_baseline:
        with stage("baseline"):
            t0 = time.perf_counter()
            baseline = run_baseline(ctx, graphs)
            log.add("baseline", time.perf_counter() - t0)

    # A proven lower bound on the cycle time over every assignment, sequence and configuration choice
    # of the task plan: the best routing bound (motion times there are lower bounds of the planned
    # ones, and waiting only adds). The coordination bound holds for the chosen paths only.
    lower_bound = routing_bound
    plan = build_plan(ctx, best, baseline, rob, log, lower_bound=lower_bound, bounds=bounds,
                      routing=first, seconds=time.perf_counter() - t_all)
    return Optimized(plan, best, baseline, ctx)


def _polished(ctx, graphs, best: Coordinated, coord_budget: float):
    """The best candidate with its detours (the motions OMPL planned) planned again with
    MOTION_RESTARTS seeds and the fastest kept (the first seed gives the path it has, so no
    motion gets slower), one robot at a time, longest program first: the robot's program is
    rebuilt on its route and coordinated with the others', and kept unless the cycle gets
    longer (a faster detour may pass where another robot works: then the old motions are put
    back). Detours planned with restarts already are not planned again. The candidate loop plans
    with one seed: restarts there would cost their time on every candidate. Returns
    (Coordinated, number of robots whose programs changed)."""
    changed = 0
    if MOTION_RESTARTS <= 1:
        return best, changed
    deadline = time.perf_counter() + coord_budget    # a cap (a station with many detours)
    for r in sorted(best.programs, key=lambda r: -sum(best.programs[r].durations)):
        if time.perf_counter() > deadline:
            ctx.budget.hit("detours (cut by the time cap)")
            break
        route = list(best.programs[r].route)
        dropped = forget_detours(ctx, {r: route})
        if not dropped:
            continue
        try:
            prog = build_program(ctx, r, route, restarts=MOTION_RESTARTS, effort="quick")
        except ArcNotFound:      # (restarts plan with other seeds: one may miss a path)
            put_back_motions(ctx, dropped)
            continue
        co = None
        if sum(prog.durations) < sum(best.programs[r].durations) - 1e-9:
            try:
                co = coordinate_programs(ctx, {**best.programs, r: prog},
                                         time_limit=max(1.0, coord_budget / 8), exact_sync=False)
            except CoordinationFailed:
                co = None
        if co is not None and co.cycle_time < best.cycle_time + 1e-9:
            # (a tie is kept too: a shorter program leaves rebalancing room on that robot)
            co.candidate = best.candidate
            best = co
            changed += 1
        else:
            put_back_motions(ctx, dropped)
    return best, changed


def _rebalanced(ctx, graphs, best: Coordinated, coord_budget: float, conflicts):
    """The best candidate after moving tasks off the robot that ends its schedule
    (pipeline.rebalance), with the robustness completion; the candidate itself when that does
    not shorten the cycle."""
    from robocell.pipeline.rebalance import rebalance
    # the cap against runaway work is twice the coordination budget: the 8 trials take 45-60 s
    # on stud-welding-4r on the 2-core reference machine, and a cap that cuts them makes the plan
    # depend on the machine's load
    deadline = time.perf_counter() + 2 * coord_budget
    first = coordinate_programs(ctx, best.programs, time_limit=max(1.0, coord_budget / 8),
                                exact_sync=False, complete=False)
    first.candidate = best.candidate
    moved, trials = rebalance(ctx, graphs, first, max_trials=REBALANCE_TRIALS, deadline=deadline,
                              conflicts=conflicts)
    if moved is first:
        return best, trials
    try:
        co = coordinate_programs(ctx, moved.programs, time_limit=max(1.0, coord_budget / 8),
                                 exact_sync=False)
    except CoordinationFailed:
        return best, trials
    co.candidate = best.candidate
    return (co, trials) if co.cycle_time < best.cycle_time - 1e-9 else (best, trials)
