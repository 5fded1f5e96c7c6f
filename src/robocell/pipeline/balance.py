"""Balancing and sequencing for the station pipeline: the routing problem on motion-time lower
bounds, the proven lower bound, partitioning conflicts (thesis model 3.3) and the balancing
feedback from coordination waits."""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from robocell.pipeline.segments import RobotProgram
from robocell.pipeline.context import Context, RobotGraph

if TYPE_CHECKING:
    from robocell.pipeline.coordinate import Coordinated


# ----------------------------------------------------------------------------------------------
# routing (balancing + sequencing)

def routing_problem(ctx: Context, graphs: dict[str, RobotGraph]):
    from robocell.balancing import RoutingProblem
    st = ctx.station
    robots = list(st.robot_names)
    tasks = list(st.task_names)
    alternatives = []
    process = np.full((len(tasks), len(robots)), np.inf)
    for ti, task in enumerate(st.tasks):
        row = []
        for ri, r in enumerate(robots):
            g = graphs[r]
            nodes = [n for n, tn in enumerate(g.node_task) if tn == task.name]
            if r not in st.allowed(task):
                nodes = []
            row.append(nodes)
            if nodes:
                process[ti, ri] = task.time_for(r)
        alternatives.append(row)
    prec = [(tasks.index(p.before), tasks.index(p.after)) for p in st.precedences]
    return RoutingProblem(robots=robots, start_node=[0] * len(robots),
                          cost=[graphs[r].cost for r in robots], alternatives=alternatives,
                          process_time=process, precedences=prec, closed=True)


def routing_lower_bound(problem, *, time_limit: float = 10.0, seed: int = 0):
    """A proven lower bound on the min-max routing makespan by R||Cmax with alternatives.

    Every task a robot does at node v is entered by exactly one arc, whose motion time is at least
    the cheapest arc into v from a node of another task or home. A robot that does any task also
    returns home, by an arc at least its cheapest arc into home: one extra job per robot, allowed
    on that robot only, with that time (capped by the shortest possible non-empty route of any
    robot, so that the bound stays valid when the optimum leaves a robot idle). Times are rounded
    down to integer milliseconds: the bound stays valid, and the R||Cmax proof is exact and fast.
    Returns (bound in s or None, SolveResult)."""
    from robocell.balancing import RcmaxProblem, solve_rcmax
    from robocell.pipeline.budget import TIME_UNIT, to_units
    R = len(problem.robots)
    alts = _min_in_times(problem)
    back, single = _return_times(problem)
    ret = [min(b, single) for b in back]
    alts = alts + [[[ret[r]] if r == k else [] for r in range(R)] for k in range(R)]
    ualts = [[[float(v) for v in to_units(a, floor=True)] for a in row] for row in alts]
    times = np.array([[min(a) if a else np.inf for a in row] for row in ualts])
    res = solve_rcmax(RcmaxProblem(times, alternatives=ualts), time_limit=time_limit, seed=seed)
    return (None if res.bound is None else float(res.bound) * TIME_UNIT), res


def _return_times(problem):
    """Per robot the cheapest arc from one of its task nodes into home, and over all robots the
    shortest route home -> one task -> home (process included)."""
    back, single = [], np.inf
    for r in range(len(problem.robots)):
        C = np.asarray(problem.cost[r])
        h = problem.start_node[r]
        nodes = sorted({v for row in problem.alternatives for v in row[r]})
        back.append(float(C[nodes, h].min()) if nodes else 0.0)
        for i, row in enumerate(problem.alternatives):
            for v in row[r]:
                single = min(single, C[h, v] + problem.process_time[i, r] + C[v, h])
    return back, float(single)


def _min_in_times(problem):
    """Per task, robot and alternative node: process time + the cheapest arc into the node."""
    R = len(problem.robots)
    alts = []
    for i, row in enumerate(problem.alternatives):
        out = []
        for r in range(R):
            C = np.asarray(problem.cost[r])
            nodes = list(row[r])
            mask = np.ones(len(C), dtype=bool)
            mask[nodes] = False
            out.append([float(problem.process_time[i, r] + C[mask, v].min()) for v in nodes])
        alts.append(out)
    return alts


def task_conflicts(ctx: Context, graphs, *, margin: float = 0.05):
    """Pairs (task i by robot r, task j by robot s), r != s, whose robots come closer than the
    robot-robot clearance + `margin` for some choice of their configurations: the partitioning
    conflicts of thesis model 3.3, which keep two robots out of each other's working area."""
    return task_conflict_sets(ctx, graphs, (margin,))[0]


def task_conflict_sets(ctx: Context, graphs, margins) -> list[list]:
    """`task_conflicts` for several margins at once (one list per margin, in order): each pair of
    task configurations is measured once, and a pair closer than the smallest threshold is a
    conflict at every margin."""
    from robocell.geometry import capsule_distance_matrix
    st = ctx.station
    thrs = np.asarray([st.requirements.clearance_robot_robot + m for m in margins], dtype=float)
    lo_thr, thr = float(thrs.min()), float(thrs.max())
    caps = {}
    for r, g in graphs.items():
        for n in range(1, len(g.configs)):
            a, b, rad, _ = ctx.world.capsules(r, g.configs[n])
            lo = np.minimum(a, b).min(axis=0) - rad.max()
            hi = np.maximum(a, b).max(axis=0) + rad.max()
            caps[(r, n)] = (a.copy(), b.copy(), rad, lo, hi)
    nodes_of = {r: {} for r in graphs}
    for r, g in graphs.items():
        for n, t in enumerate(g.node_task):
            if t is not None:
                nodes_of[r].setdefault(t, []).append(n)
    box = {}
    for r in graphs:
        for t, ns in nodes_of[r].items():
            box[(r, t)] = (np.min([caps[(r, n)][3] for n in ns], axis=0),
                           np.max([caps[(r, n)][4] for n in ns], axis=0))
    tasks = list(st.task_names)
    out = [[] for _ in margins]
    robots = list(st.robot_names)
    for ri, r in enumerate(robots):
        for s in robots[ri + 1:]:
            for i, ti in enumerate(tasks):
                for j, tj in enumerate(tasks):
                    if i == j or ti not in nodes_of[r] or tj not in nodes_of[s]:
                        continue
                    (alo, ahi), (blo, bhi) = box[(r, ti)], box[(s, tj)]
                    if np.any(alo - thr > bhi) or np.any(blo - thr > ahi):
                        continue
                    dmin = np.inf
                    for n in nodes_of[r][ti]:
                        a0, a1, ra, alo, ahi = caps[(r, n)]
                        for m in nodes_of[s][tj]:
                            b0, b1, rb, blo, bhi = caps[(s, m)]
                            if np.any(alo - thr > bhi) or np.any(blo - thr > ahi):
                                continue
                            dmin = min(dmin, float(capsule_distance_matrix(a0, a1, ra, b0, b1, rb).min()))
                            if dmin < lo_thr:
                                break
                        if dmin < lo_thr:
                            break
                    for k, t in enumerate(thrs):
                        if dmin < t:
                            out[k].append((i, r, j, s))
    return out


def _segment_tasks(prog: RobotProgram, first: int, last: int) -> set:
    """Tasks a robot works on or moves to in segments first..last."""
    out = set()
    segs = prog.segments
    for k in range(first, last + 1):
        if segs[k].task is not None:
            out.add(segs[k].task)
        elif k + 1 < len(segs) and segs[k + 1].task is not None:
            out.add(segs[k + 1].task)
        elif k > 0 and segs[k - 1].task is not None:
            out.add(segs[k - 1].task)
    return out


def conflicts_from_core(ctx: Context, programs: dict, core) -> list:
    """Coordination feedback into balancing when the coordination is infeasible: every zone of
    the infeasible core that is not a fixed order names tasks of two robots that should not be
    split between those robots this way; returned as conflicts (task i, robot r, task j, robot s)
    as conflicts_from_waits does."""
    tasks = list(ctx.station.task_names)
    out = set()
    for z in core:
        if z.first is not None:
            continue
        for ta in _segment_tasks(programs[z.a], z.a_first, z.a_last):
            for tb in _segment_tasks(programs[z.b], z.b_first, z.b_last):
                if ta != tb:
                    out.add((tasks.index(ta), z.a, tasks.index(tb), z.b))
    return sorted(out)


def conflicts_from_waits(ctx: Context, co: "Coordinated", *, min_wait: float = 0.3) -> list:
    """Coordination feedback into balancing: for every wait of the schedule, the zone that binds
    it (the waiting robot enters when the other leaves) names two tasks of two robots that should
    not be split between those robots; returned as conflicts (task i, robot r, task j, robot s)."""
    tasks = list(ctx.station.task_names)
    out = set()
    ends = {r: [st + d for st, d in zip(co.starts[r], co.programs[r].durations)] for r in co.programs}
    first = {int(z): f for z, f in co.orders}
    for zi, z in enumerate(co.zones):
        f = first.get(zi)
        if f is None:
            continue
        if f == z.a:
            p, pf, pl, q, qf, ql = z.a, z.a_first, z.a_last, z.b, z.b_first, z.b_last
        else:
            p, pf, pl, q, qf, ql = z.b, z.b_first, z.b_last, z.a, z.a_first, z.a_last
        start_q = co.starts[q][qf]
        prev_end = ends[q][qf - 1] if qf > 0 else 0.0
        if start_q - prev_end < min_wait or abs(start_q - ends[p][pl]) > 1e-6:
            continue  # no wait here, or the wait is not bound by this zone
        for tp in _segment_tasks(co.programs[p], pf, pl):
            for tq in _segment_tasks(co.programs[q], qf, ql):
                if tp != tq:
                    out.add((tasks.index(tp), p, tasks.index(tq), q))
    return sorted(out)


def precedence_conflicts(ctx: Context, problem) -> list:
    """The station's same-robot / different-robot precedences as hard R||Cmax conflicts
    (task i by robot r, task j by robot s): same_robot=True forbids every r != s, False every
    r == s. Only pairs of options that exist (robot r can do task i and s can do j): a robot that
    cannot do a task has no option to forbid."""
    tasks = list(ctx.station.task_names)
    robots = list(problem.robots)
    can = np.isfinite(balancing_times(problem))       # (tasks, robots)
    out = []
    for p in ctx.station.precedences:
        if p.same_robot is None:
            continue
        i, j = tasks.index(p.before), tasks.index(p.after)
        for ri, r in enumerate(robots):
            for si, s in enumerate(robots):
                if not (can[i, ri] and can[j, si]):
                    continue
                if (r != s) == bool(p.same_robot):
                    out.append((i, r, j, s))
    return out


def same_robot_rules_hold(ctx: Context, routes: dict) -> bool:
    """Whether an assignment keeps the station's same_robot flags of its precedences."""
    robot_of = {t: r for r, route in routes.items() for t, _ in route}
    for p in ctx.station.precedences:
        if p.same_robot is None:
            continue
        if (robot_of.get(p.before) == robot_of.get(p.after)) != bool(p.same_robot):
            return False
    return True


def balance_with_conflicts(ctx: Context, graphs, problem, conflicts, *, time_limit: float):
    """Load balancing with partitioning conflicts (R||Cmax, thesis 2.2.1 + model 3.3) on motion-
    time lower bounds, then one GTSP per robot (home fixed, closed, precedences): a routing
    solution in the layout of solve_routing. The R||Cmax is solved by HiGHS on integer
    milliseconds: exact, and deterministic when it finishes within `time_limit`."""
    from robocell.balancing import RcmaxProblem
    from robocell.balancing.rcmax import solve_milp
    from robocell.pipeline.budget import BALANCING_NODES
    robots = list(problem.robots)
    times = balancing_times(problem)
    ok = lambda i, r: bool(problem.alternatives[i][robots.index(r)])  # noqa: E731
    others = lambda i, r: any(ok(i, q) for q in robots if q != r)  # noqa: E731
    # a conflict must be avoidable: first keep those where either task has another robot, and if
    # that leaves no feasible assignment, only those one robot resolves by doing both tasks
    loose = [c for c in conflicts if c[1] != c[3] and (others(c[0], c[1]) or others(c[2], c[3]))]
    strict = [c for c in loose if ok(c[0], c[3]) and ok(c[2], c[1])]
    hard = precedence_conflicts(ctx, problem)
    for chosen in (loose, strict):
        conf = [((i, robots.index(r), 0), (j, robots.index(s), 0)) for i, r, j, s in chosen + hard]
        res = solve_milp(RcmaxProblem(times, conflicts=tuple(conf)), time_limit=max(time_limit, 30.0),
                         seed=ctx.seed, max_nodes=BALANCING_NODES)
        ctx.budget.note(res, "balancing with conflicts (HiGHS cut by the time limit)")
        if res.objective is not None:
            break
    if res.objective is None:
        return None, res
    return sequence_assignment(ctx, graphs, problem, res.solution["machines"],
                               time_limit=time_limit), res


def balancing_times(problem) -> np.ndarray:
    """(tasks, robots) times of the balancing models in integer ms: process time + the cheapest
    arc into the task's cheapest configuration (motion-time lower bounds; inf = not allowed)."""
    from robocell.pipeline.budget import to_units
    alts = _min_in_times(problem)
    return to_units(np.array([[min(a) if a else np.inf for a in row] for row in alts]))


def free_makespan(ctx: Context, problem, *, time_limit: float) -> float | None:
    """The R||Cmax makespan without conflicts on `balancing_times` (HiGHS with a node limit:
    deterministic): the reference of the soft partition's load budget."""
    from robocell.balancing import RcmaxProblem
    from robocell.balancing.rcmax import solve_milp
    from robocell.pipeline.budget import BALANCING_NODES
    res = solve_milp(RcmaxProblem(balancing_times(problem)), time_limit=max(time_limit, 30.0),
                     seed=ctx.seed, max_nodes=BALANCING_NODES)
    ctx.budget.note(res, "balancing without conflicts (HiGHS cut by the time limit)")
    return res.objective


def balance_soft_conflicts(ctx: Context, graphs, problem, conflicts, *, reference: float,
                           slack: float, time_limit: float):
    """Load balancing that keeps as many partitioning conflicts as a makespan budget allows
    (thesis model 3.3 with the conflicts made soft, `soft_partition`) on `balancing_times`, with
    loads <= (1 + slack) x `reference` (the makespan without conflicts, `free_makespan`);
    precedences across robots stay hard. Useful when the conflicts cannot all hold:
    `balance_with_conflicts` then keeps only those that one robot resolves by doing both tasks,
    and the robots may still work in each other's areas.
    Returns (routing solution or None, number of conflicts kept or None)."""
    from robocell.pipeline.budget import BALANCING_NODES
    robots = list(problem.robots)
    ix = lambda c: (c[0], robots.index(c[1]), c[2], robots.index(c[3]))  # noqa: E731
    stats = {}
    machine, kept = soft_partition(balancing_times(problem), [ix(c) for c in conflicts],
                                   [ix(c) for c in precedence_conflicts(ctx, problem)],
                                   float(np.floor((1.0 + slack) * reference)),
                                   seed=ctx.seed, max_nodes=BALANCING_NODES,
                                   time_limit=max(time_limit, 30.0), stats=stats)
    if stats["time_limit_hit"]:
        ctx.budget.hit("soft-partitioned balancing (HiGHS cut by the time limit)")
    if machine is None:
        return None, None
    return sequence_assignment(ctx, graphs, problem, machine, time_limit=time_limit), kept


def soft_partition(times, soft, hard, cap: float, *, seed: int = 0, max_nodes: int | None = None,
                   time_limit: float = 30.0, stats: dict | None = None):
    """Assignment of tasks to robots (times[task, robot], inf = not allowed) with every load
    <= cap that breaks the fewest `soft` conflicts (i, r, j, s) (task i on robot r together with
    task j on robot s), never a `hard` one, and among those has the smallest makespan; one MILP on
    HiGHS: min cap * sum(v) + c, v_ij >= x_ir + x_js - 1. Returns (robot index per task, number
    of soft conflicts kept) or (None, None) when no assignment fits under cap (or HiGHS found
    none within its node / time limit). `stats`, when given, gets "time_limit_hit" (HiGHS stopped
    by `time_limit`: the result then depends on the machine's speed)."""
    import highspy
    from robocell.highs import new_highs
    times = np.asarray(times, dtype=float)
    n, R = times.shape
    col = {key: c for c, key in enumerate((i, r) for i in range(n) for r in range(R)
                                           if np.isfinite(times[i, r]) and times[i, r] <= cap)}
    k = len(col)
    pairs = lambda cs: [(col[(i, r)], col[(j, s)]) for i, r, j, s in cs  # noqa: E731
                        if (i, r) in col and (j, s) in col]
    sp, hp = pairs(soft), pairs(hard)
    h = new_highs()
    h.setOptionValue("threads", 1)
    h.setOptionValue("random_seed", int(seed))
    h.setOptionValue("time_limit", float(time_limit))
    h.setOptionValue("mip_rel_gap", 0.0)
    h.setOptionValue("mip_abs_gap", 0.999)
    if max_nodes is not None:
        h.setOptionValue("mip_max_nodes", int(max_nodes))
    inf = highspy.kHighsInf
    ncol = k + len(sp) + 1          # x per (task, robot), v per soft conflict, the makespan c
    upper = np.ones(ncol)
    upper[-1] = cap
    h.addVars(ncol, np.zeros(ncol), upper)
    h.changeColsCost(ncol, np.arange(ncol, dtype=np.int32),
                     np.concatenate([np.zeros(k), np.full(len(sp), cap), [1.0]]))
    h.changeColsIntegrality(k, np.arange(k, dtype=np.int32),
                            np.full(k, highspy.HighsVarType.kInteger))

    def row(lo, hi, idx, val):
        h.addRow(lo, hi, len(idx), np.asarray(idx, dtype=np.int32), np.asarray(val, dtype=float))

    for i in range(n):
        idx = [col[(i, r)] for r in range(R) if (i, r) in col]
        if not idx:
            return None, None
        row(1.0, 1.0, idx, [1.0] * len(idx))
    for r in range(R):
        mine = [i for i in range(n) if (i, r) in col]
        if mine:
            row(-inf, 0.0, [col[(i, r)] for i in mine] + [ncol - 1],
                [float(times[i, r]) for i in mine] + [-1.0])
    for c, (a, b) in enumerate(sp):
        row(-inf, 1.0, [a, b, k + c], [1.0, 1.0, -1.0])
    for a, b in hp:
        row(-inf, 1.0, [a, b], [1.0, 1.0])
    h.run()
    if stats is not None:
        stats["time_limit_hit"] = h.getModelStatus() == highspy.HighsModelStatus.kTimeLimit
    if h.getInfo().primal_solution_status != 2:      # no feasible point
        return None, None
    x = np.asarray(h.getSolution().col_value)
    machine = [0] * n
    for (i, r), c in col.items():
        if x[c] > 0.5:
            machine[i] = r
    broken = sum(1 for a, b in sp if x[a] > 0.5 and x[b] > 0.5)
    return machine, len(soft) - broken


def sequence_assignment(ctx: Context, graphs, problem, machine, *, time_limit: float) -> dict:
    """One GTSP per robot (home fixed, closed tour, precedences among its tasks) for a given
    assignment `machine[task] = robot index`: a routing solution in the layout of solve_routing."""
    from robocell.sequencing import GTSPProblem, solve_gtsp
    robots = list(problem.robots)
    routes = {}
    tasks = list(ctx.station.task_names)
    for ri, r in enumerate(robots):
        mine = [i for i, m in enumerate(machine) if int(m) == ri]
        if not mine:
            routes[r] = []
            continue
        g = graphs[r]
        clusters = [[0]] + [list(problem.alternatives[i][ri]) for i in mine]
        nodes = sorted({n for c in clusters for n in c})
        pos = {n: k for k, n in enumerate(nodes)}
        C = g.cost[np.ix_(nodes, nodes)]
        tpos = {i: k + 1 for k, i in enumerate(mine)}
        prec = [(tpos[a], tpos[b]) for a, b in problem.precedences if a in tpos and b in tpos]
        gres = solve_gtsp(GTSPProblem(C, [[pos[n] for n in c] for c in clusters], precedences=prec,
                                      start_cluster=0, closed=True),
                          method=ctx.budget.gtsp, time_limit=max(0.5, time_limit / len(robots)),
                          seed=ctx.seed)
        tour = [nodes[k] for k in gres.solution["tour"]]
        routes[r] = [[tasks.index(g.node_task[n]), n] for n in tour if n != 0]
    return {"routes": routes}


def repair_same_robot(ctx: Context, graphs, problem, solution, *, time_limit: float):
    """A routing solution whose assignment breaks same_robot flags, repaired: the `after` task
    (or else the `before` task) moves to its partner's robot (same_robot=True), or to another
    capable robot (False), and the changed robots are sequenced again. None if impossible."""
    tasks = list(ctx.station.task_names)
    robots = list(problem.robots)
    machine = [None] * len(tasks)
    for r, route in solution["routes"].items():
        for t, _ in route:
            machine[t if isinstance(t, (int, np.integer)) else tasks.index(t)] = robots.index(r)
    ok = lambda i, ri: bool(problem.alternatives[i][ri])  # noqa: E731
    for p in ctx.station.precedences:
        if p.same_robot is None:
            continue
        i, j = tasks.index(p.before), tasks.index(p.after)
        if p.same_robot and machine[i] != machine[j]:
            if ok(j, machine[i]):
                machine[j] = machine[i]
            elif ok(i, machine[j]):
                machine[i] = machine[j]
            else:
                return None
        elif p.same_robot is False and machine[i] == machine[j]:
            other = [ri for ri in range(len(robots)) if ri != machine[i] and ok(j, ri)]
            if not other:
                return None
            machine[j] = other[0]
    return sequence_assignment(ctx, graphs, problem, machine, time_limit=time_limit)


def routes_from_solution(ctx, graphs, solution) -> dict[str, list[tuple[str, np.ndarray]]]:
    tasks = list(ctx.station.task_names)
    out = {}
    for r, route in solution["routes"].items():
        g = graphs[r]
        seq = []
        for task, node in route:
            name = tasks[task] if isinstance(task, (int, np.integer)) else task
            seq.append((name, g.configs[int(node)]))
        out[r] = seq
    return out


def idle_blockers_get_work(ctx: Context, graphs, routes: dict) -> dict:
    """Routes in which no robot that stays home blocks another robot's work. Robots start and end
    their cycle at home; a robot without tasks stays there the whole cycle, so another robot's
    task configuration closer than the robot-robot clearance to it can never be reached (an
    infeasible coordination). Such an idle robot takes over the cheapest task it can do (process
    time plus the arc from its home, a task in no precedence) from the robot that had it, so
    that it leaves home and the coordination can let the other robot in meanwhile."""
    st = ctx.station
    c = st.requirements.clearance_robot_robot
    data = ctx.world.create_data()
    routes = {r: list(routes.get(r, [])) for r in st.robot_names}
    in_precedence = {t for p in st.precedences for t in (p.before, p.after)}
    for o in st.robot_names:
        if routes[o]:
            continue
        home = np.asarray(st.robot(o).q_home, float)
        blocks = any(ctx.world.pair_distance(r, q, o, home, data) < c
                     for r in st.robot_names if r != o for _, q in routes[r])
        if not blocks:
            continue
        g = graphs[o]
        owner = {t: r for r, route in routes.items() for t, _ in route}
        best = None
        for n, t in enumerate(g.node_task):
            if t is None or t in in_precedence or owner.get(t) is None or \
                    len(routes[owner[t]]) < 2 or o not in st.allowed(st.task(t)):
                continue
            cost = st.task(t).time_for(o) + float(g.cost[0, n])
            if best is None or cost < best[0]:
                best = (cost, t, n)
        if best is None:
            continue
        _, t, n = best
        routes[owner[t]] = [(x, q) for x, q in routes[owner[t]] if x != t]
        routes[o] = [(t, g.configs[n])]
    return routes
