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
from dataclasses import dataclass, field

import numpy as np

from robocell import __version__
from robocell.errors import RobocellError
from robocell.pipeline.segments import RobotProgram, Segment
from robocell.progress import stage
from robocell.station.model import Station


@dataclass
class StageLog:
    entries: list[dict] = field(default_factory=list)

    def add(self, name: str, seconds: float, status: str = "ok", **extra) -> None:
        self.entries.append({"name": name, "seconds": round(seconds, 4), "status": status, **extra})


@dataclass
class Context:
    """What the stages share: the station, robot models, collision world, task plan, caches."""
    station: Station
    models: dict
    world: object
    taskplan: object
    seed: int
    motion_cache: dict = field(default_factory=dict)
    pair_cache: dict = field(default_factory=dict)
    blocked: set = field(default_factory=set)   # (robot, q0, q1) motions blocked by a robot at home
    num_pair_checks: int = 0
    num_distance_queries: int = 0


# ----------------------------------------------------------------------------------------------
# motion-time lower bounds (synchronized trapezoidal PTP) for the routing graph

def ptp_times(model, Q0: np.ndarray, Q1: np.ndarray) -> np.ndarray:
    """Motion-time lower bounds for every pair (rows of Q0 x rows of Q1): the per-axis
    time-optimal PTP time of the slowest axis (robocell.motion.ptp_lower_bound)."""
    from robocell.motion import ptp_lower_bound
    return ptp_lower_bound(model.qd_max, model.qdd_max, Q0, Q1)


@dataclass(frozen=True)
class RobotGraph:
    """Nodes of one robot's routing graph: node 0 = home, then one node per (task, configuration)."""
    robot: str
    configs: np.ndarray          # (n, 6)
    node_task: list              # node -> task name (None for home)
    cost: np.ndarray             # (n, n) PTP lower bounds, s


def usable_configs(ctx: Context) -> dict:
    """The task plan's configurations without those that collide with another robot standing at
    its home: such a configuration could only be used while that robot is away, and robots start
    and end their cycle at home. A (task, robot) pair keeps its configurations when the filter
    would leave the task with no robot at all."""
    st = ctx.station
    clearance = st.requirements.clearance_robot_robot
    data = ctx.world.create_data()
    out = {}
    for task in st.tasks:
        kept = {}
        for r in st.robot_names:
            Q = ctx.taskplan.configs_for(task.name, r)
            if len(Q) == 0:
                continue
            ok = [q for q in Q if all(
                ctx.world.pair_distance(r, q, o.name, o.q_home, data) >= clearance
                for o in st.robots if o.name != r)]
            kept[r] = np.asarray(ok) if ok else np.empty((0, 6))
        if not any(len(v) for v in kept.values()):
            kept = {r: ctx.taskplan.configs_for(task.name, r) for r in kept}
        for r, Q in kept.items():
            if len(Q):
                out[(task.name, r)] = Q
    return out


def build_graphs(ctx: Context) -> dict[str, RobotGraph]:
    configs_of = usable_configs(ctx)
    graphs = {}
    for r in ctx.station.robots:
        configs = [r.q_home]
        node_task = [None]
        for task in ctx.station.tasks:
            Q = configs_of.get((task.name, r.name))
            if Q is None or len(Q) == 0:
                continue
            for q in Q:
                configs.append(np.asarray(q, dtype=float))
                node_task.append(task.name)
        C = np.asarray(configs)
        graphs[r.name] = RobotGraph(r.name, C, node_task, ptp_times(ctx.models[r.name], C, C))
    return graphs


# ----------------------------------------------------------------------------------------------
# motions

def get_motion(ctx: Context, robot: str, q0: np.ndarray, q1: np.ndarray):
    from robocell.motion import plan_motion
    from robocell.motion import reverse_motion
    key = (robot, np.round(q0, 9).tobytes(), np.round(q1, 9).tobytes())
    m = ctx.motion_cache.get(key)
    if m is None:
        back = ctx.motion_cache.get((robot, key[2], key[1]))
        if back is not None:   # the same certified path backwards (keeps segment keys symmetric)
            m = reverse_motion(ctx.models[robot], back)
        else:
            m = plan_motion(ctx.world, robot, np.asarray(q0), np.asarray(q1), seed=ctx.seed)
        ctx.motion_cache[key] = m
    return m


HOLD_TIME = 1e-3   # s: the settle time of the holds at home (segments must have positive length)


def build_program(ctx: Context, robot: str, route: list[tuple[str, np.ndarray]]) -> RobotProgram:
    """The robot's program as segments: a short hold at home (HOLD_TIME), then motion / process pairs
    for the route, the motion back home and a hold at home again.

    The holds make the robot standing at home (before it starts, after it is done) a segment of
    its own, so that the coordination checks "standing at home while the other robot moves"
    exactly (a static configuration against a motion) instead of through the first or last motion."""
    from robocell.motion import static_motion
    setup = ctx.station.robot(robot)
    home = np.asarray(setup.q_home, dtype=float)
    hold = static_motion(robot, home)
    segs = [Segment("motion", HOLD_TIME, home, home, motion=hold)]
    q = home
    for task_name, qt in route:
        m = get_motion(ctx, robot, q, qt)
        segs.append(Segment("motion", float(m.duration), q, qt, motion=m))
        p = ctx.station.task(task_name).time_for(robot)
        segs.append(Segment("process", float(p), qt, qt, task=task_name))
        q = qt
    m = get_motion(ctx, robot, q, home)
    segs.append(Segment("motion", float(m.duration), q, home, motion=m))
    segs.append(Segment("motion", HOLD_TIME, home, home, motion=hold))
    return RobotProgram(robot, home, tuple((t, np.asarray(c)) for t, c in route), tuple(segs))


# ----------------------------------------------------------------------------------------------
# segment-pair collision oracle for the coordination lazy loop

def _segment_aabb(ctx, robot, seg: Segment, clearance: float):
    """A certified axis-aligned box holding the robot over the whole segment: the capsules at each
    piece's start, inflated by the piece's per-link motion bound."""
    model = ctx.models[robot]
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for q0, q1 in seg.pieces():
        a, b, rad = model.capsules_world(q0)
        links = np.array([c.link for c in model.capsules])
        grow = rad + model.motion_bound(q0, q1)[links] + clearance / 2
        pts_lo = np.minimum(a, b) - grow[:, None]
        pts_hi = np.maximum(a, b) + grow[:, None]
        lo = np.minimum(lo, pts_lo.min(axis=0))
        hi = np.maximum(hi, pts_hi.max(axis=0))
    return lo, hi


def candidate_pairs(ctx: Context, programs: dict[str, RobotProgram]):
    """Segment pairs whose certified bounding boxes overlap; all others are certified free."""
    clearance = ctx.station.requirements.clearance_robot_robot
    boxes = {r: [_segment_aabb(ctx, r, s, clearance) for s in p.segments] for r, p in programs.items()}
    names = list(programs)
    out = []
    for i, a in enumerate(names):
        la = np.array([b[0] for b in boxes[a]])
        ha = np.array([b[1] for b in boxes[a]])
        for b in names[i + 1:]:
            lb = np.array([x[0] for x in boxes[b]])
            hb = np.array([x[1] for x in boxes[b]])
            overlap = np.all((la[:, None, :] <= hb[None, :, :]) & (lb[None, :, :] <= ha[:, None, :]), axis=2)
            for si, sj in zip(*np.nonzero(overlap)):
                out.append((a, int(si), b, int(sj)))
    return out


def make_oracle(ctx: Context, programs: dict[str, RobotProgram]):
    clearance = ctx.station.requirements.clearance_robot_robot

    def colliding(ra: str, i: int, rb: str, j: int) -> bool:
        sa = programs[ra].segments[i]
        sb = programs[rb].segments[j]
        # a segment's swept set does not depend on its direction (reversed motions are the same
        # path, see get_motion): order its end configurations in the key
        ka = tuple(sorted((sa.q_start.tobytes(), sa.q_end.tobytes())))
        kb = tuple(sorted((sb.q_start.tobytes(), sb.q_end.tobytes())))
        key = (ra, ka, sa.kind, rb, kb, sb.kind)
        hit = ctx.pair_cache.get(key)
        if hit is None:
            hit = False
            for qa0, qa1 in sa.pieces():
                for qb0, qb1 in sb.pieces():
                    res = ctx.world.check_segment_pair(ra, qa0, qa1, rb, qb0, qb1, clearance)
                    ctx.num_distance_queries += res.num_queries
                    if not res.free:
                        hit = True
                        break
                if hit:
                    break
            ctx.pair_cache[key] = hit
            ctx.num_pair_checks += 1
        return hit

    return colliding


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
    """A proven lower bound on the min-max routing makespan by R||Cmax with alternatives: every
    task a robot does at node v is entered by exactly one arc, whose motion time is at least the
    cheapest arc into v from a node of another task or home. Returns (bound, SolveResult)."""
    from robocell.balancing import RcmaxProblem, solve_rcmax
    alts = _min_in_times(problem)
    times = np.array([[min(a) if a else np.inf for a in row] for row in alts])
    res = solve_rcmax(RcmaxProblem(times, alternatives=alts), time_limit=time_limit, seed=seed)
    return res.bound, res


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


def task_conflicts(ctx: Context, graphs, *, margin: float = float(__import__("os").environ.get("RC_MARGIN", "0.05"))):
    """Pairs (task i by robot r, task j by robot s), r != s, whose robots come closer than the
    robot-robot clearance + `margin` for some choice of their configurations: the partitioning
    conflicts of thesis model 3.3, which keep two robots out of each other's working area."""
    from robocell.geometry import capsule_distance_matrix
    st = ctx.station
    thr = st.requirements.clearance_robot_robot + margin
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
    out = []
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
                    hit = False
                    for n in nodes_of[r][ti]:
                        a0, a1, ra, alo, ahi = caps[(r, n)]
                        for m in nodes_of[s][tj]:
                            b0, b1, rb, blo, bhi = caps[(s, m)]
                            if np.any(alo - thr > bhi) or np.any(blo - thr > ahi):
                                continue
                            if capsule_distance_matrix(a0, a1, ra, b0, b1, rb).min() < thr:
                                hit = True
                                break
                        if hit:
                            break
                    if hit:
                        out.append((i, r, j, s))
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


def balance_with_conflicts(ctx: Context, graphs, problem, conflicts, *, time_limit: float):
    """Load balancing with partitioning conflicts (R||Cmax, thesis 2.2.1 + model 3.3) on motion-
    time lower bounds, then one GTSP per robot (home fixed, closed, precedences): a routing
    solution in the layout of solve_routing."""
    from robocell.balancing import RcmaxProblem, solve_rcmax
    from robocell.sequencing import GTSPProblem, solve_gtsp
    robots = list(problem.robots)
    alts = _min_in_times(problem)
    times = np.array([[min(a) if a else np.inf for a in row] for row in alts])
    ok = lambda i, r: bool(problem.alternatives[i][robots.index(r)])  # noqa: E731
    others = lambda i, r: any(ok(i, q) for q in robots if q != r)  # noqa: E731
    # a conflict must be avoidable: first keep those where either task has another robot, and if
    # that leaves no feasible assignment, only those one robot resolves by doing both tasks
    loose = [c for c in conflicts if c[1] != c[3] and (others(c[0], c[1]) or others(c[2], c[3]))]
    strict = [c for c in loose if ok(c[0], c[3]) and ok(c[2], c[1])]
    for chosen in (loose, strict):
        conf = [((i, robots.index(r), 0), (j, robots.index(s), 0)) for i, r, j, s in chosen]
        res = solve_rcmax(RcmaxProblem(times, conflicts=tuple(conf)), time_limit=time_limit,
                          seed=ctx.seed)
        if res.objective is not None:
            break
    if res.objective is None:
        return None, res
    machine = res.solution["machines"]
    routes = {}
    tasks = list(ctx.station.task_names)
    for ri, r in enumerate(robots):
        mine = [i for i, m in enumerate(machine) if int(m) == ri]
        g = graphs[r]
        clusters = [[0]] + [list(problem.alternatives[i][ri]) for i in mine]
        nodes = sorted({n for c in clusters for n in c})
        pos = {n: k for k, n in enumerate(nodes)}
        C = g.cost[np.ix_(nodes, nodes)]
        tpos = {i: k + 1 for k, i in enumerate(mine)}
        prec = [(tpos[a], tpos[b]) for a, b in problem.precedences if a in tpos and b in tpos]
        if not mine:
            routes[r] = []
            continue
        gres = solve_gtsp(GTSPProblem(C, [[pos[n] for n in c] for c in clusters], precedences=prec,
                                      start_cluster=0, closed=True),
                          time_limit=max(0.5, time_limit / len(robots)), seed=ctx.seed)
        tour = [nodes[k] for k in gres.solution["tour"]]
        routes[r] = [[tasks.index(g.node_task[n]), n] for n in tour if n != 0]
    return {"routes": routes}, res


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


# ----------------------------------------------------------------------------------------------
# robustness completion: every segment pair that may run concurrently under the interlocks

def concurrent_pairs(names, sizes, arcs):
    """Segment pairs ((a, i), (b, j)) that can overlap in time under SOME timing of the programs
    with the given synchronization arcs (a, i, b, j) = end(a, i) before start(b, j).

    F[(r, k)][b] = the first segment of robot b forced to start after segment (r, k) ends, from the
    event graph (program order + arcs) by dynamic programming in reverse topological order. Two
    segments never overlap iff one is forced after the other."""
    from robocell.sync.timing import topological_segments
    idx = {n: x for x, n in enumerate(names)}
    R = len(names)
    order = topological_segments(sizes, [(idx[a], i, idx[b], j) for a, i, b, j in arcs])
    succ = {}
    for a, i, b, j in arcs:
        succ.setdefault((idx[a], i), []).append((idx[b], j))
    big = 1 << 30
    F = {}
    for (r, k) in reversed(order):
        f = np.full(R, big, dtype=np.int64)
        nxt = []
        if k + 1 < sizes[r]:
            nxt.append((r, k + 1))
        nxt.extend(succ.get((r, k), []))
        for (c, m) in nxt:
            f[c] = min(f[c], m)
            np.minimum(f, F[(c, m)], out=f)
        F[(r, k)] = f
    return F


# ----------------------------------------------------------------------------------------------
# coordination of a set of programs (lazy loop + robustness completion + synchronization)

class CoordinationFailed(RobocellError):
    """The coordination of a set of programs found no schedule (e.g. robots standing at home
    in each other's way: fixed orders that cannot all hold)."""


@dataclass(frozen=True)
class _Candidate:
    name: str
    solution: dict
    conflicts: tuple = ()      # the balancing conflicts it was computed with


@dataclass
class Coordinated:
    programs: dict
    lazy: object                  # coordination LazyResult of the last loop
    zones: list                   # coordination Zones (all known colliding cells, merged)
    orders: list                  # [[zone index, first robot]]
    starts: dict                  # schedule (no delays)
    sync: object                  # robocell.sync.SyncPlan
    makespan: float               # schedule makespan (no delays)
    cycle_time: float             # synchronized program with the delay model
    bound: float                  # proven lower bound of the coordination model
    status: str
    num_segment_pairs: int
    num_checked: int
    num_checked_lazy: int
    iterations: int
    rounds: int
    candidate: str = ""


def precedence_zones(ctx: Context, programs: dict) -> list:
    """Precedences between tasks of two robots as zones with a fixed order: the process segment of
    `before` must end before the process segment of `after` starts (same-robot precedences are
    kept by the route order)."""
    from robocell.coordination import Zone
    where = {}
    for r, prog in programs.items():
        for k, seg in enumerate(prog.segments):
            if seg.task is not None:
                where[seg.task] = (r, k)
    out = []
    for p in ctx.station.precedences:
        (ra, ka), (rb, kb) = where[p.before], where[p.after]
        if ra != rb:
            out.append(Zone(ra, ka, ka, rb, kb, kb, first=ra))
    return out


def coordinate_programs(ctx: Context, programs: dict, *, time_limit: float, exact_sync: bool = True,
                        complete: bool = True) -> Coordinated:
    """Lazy coordination of fixed programs, then (complete=True) the robustness completion: every
    candidate segment pair that can run concurrently under the synchronization signals is checked,
    colliding ones become zones, and the loop repeats, so that the zone orders enforced by the
    signals keep the robots apart under any timing variation."""
    from robocell.coordination import coordinate_lazy, orders_of
    from robocell.sync import synchronize

    req = ctx.station.requirements
    durations = {r: p.durations for r, p in programs.items()}
    names = list(programs)
    sizes = [len(durations[r]) for r in names]
    cands = candidate_pairs(ctx, programs)
    oracle_fn = make_oracle(ctx, programs)
    asked: dict = {}

    def oracle(ra, i, rb, j):
        v = oracle_fn(ra, i, rb, j)
        asked[(ra, i, rb, j)] = v
        return v

    known: dict = {}   # forced answers from earlier rounds
    fixed = precedence_zones(ctx, programs)
    deadline = time.perf_counter() + time_limit
    rounds = 0
    lazy_checked = None
    while True:
        rounds += 1

        def oracle_round(ra, i, rb, j):
            key = (ra, i, rb, j)
            if key in known:
                return known[key]
            return oracle(ra, i, rb, j)

        lazy = coordinate_lazy(durations, oracle_round, cands, method="bnb", seed=ctx.seed,
                               time_limit=max(1.0, deadline - time.perf_counter()), known=known,
                               fixed_zones=fixed)
        extra = 0
        while not lazy.certified and extra < 5 and "starts" in lazy.result.solution:
            # the time limit stopped the loop before the schedule was certified: go on with
            # what it learned (never hand on a schedule that ignores a known zone)
            extra += 1
            for (ra, rb), cells in lazy.checked.items():
                for (i, j), v in cells.items():
                    known[(ra, i, rb, j)] = v
            lazy = coordinate_lazy(durations, oracle_round, cands, method="bnb", seed=ctx.seed,
                                   time_limit=max(2.0, time_limit / 2), known=known,
                                   fixed_zones=fixed)
        if not lazy.certified and "starts" in lazy.result.solution:
            raise CoordinationFailed(f"the lazy coordination loop did not certify a schedule "
                                     f"({lazy.iterations} iterations, {len(lazy.zones)} zones)")
        if lazy_checked is None:
            lazy_checked = lazy.num_checked
        res = lazy.result
        if "starts" not in res.solution:
            raise CoordinationFailed(f"coordination found no schedule ({res.summary()}, "
                                f"{len(lazy.zones)} zones, {lazy.iterations} iterations)")
        starts = res.solution["starts"]
        zones = list(lazy.zones)
        orders = orders_of(lazy.problem, starts)
        sync = synchronize(durations, zones, orders, starts, stop_time=req.sync_stop_time,
                           comm_time=req.sync_comm_time, method="greedy",
                           exact_time_limit=10.0 if exact_sync else None, seed=ctx.seed)
        for key, v in asked.items():
            known[key] = v
        if not complete:
            break
        # robustness completion: every candidate pair that may overlap under the interlocks must be
        # known, else a timing variation could bring two robots into an unchecked collision.
        F = concurrent_pairs(names, sizes, sync.arcs())
        new_hit = False
        for (ra, i, rb, j) in cands:
            key = (ra, i, rb, j)
            if key in known or key in asked:
                continue
            if _never(F, names, ra, i, rb, j):
                continue
            v = oracle(ra, i, rb, j)
            if v:
                new_hit = True
        for key, v in asked.items():
            known[key] = v
        if not new_hit or time.perf_counter() > deadline:
            break
        # the new colliding cells become zones in the next round: seed the loop with them
    num_pairs = lazy.num_segment_pairs
    return Coordinated(
        programs=programs, lazy=lazy, zones=zones, orders=orders, starts=starts, sync=sync,
        makespan=float(res.objective), cycle_time=float(sync.cycle_time),
        bound=float(res.bound) if res.bound is not None else float(res.objective),
        status=res.status.value, num_segment_pairs=num_pairs, num_checked=len(known),
        num_checked_lazy=lazy_checked, iterations=lazy.iterations, rounds=rounds)


def _never(F, names, ra, i, rb, j):
    a = names.index(ra)
    b = names.index(rb)
    return j >= F[(a, i)][b] or i >= F[(b, j)][a]


def _route_variants(route: list) -> list:
    """The same closed tour run the other way round, or started at another task: the motion time
    changes only in the arcs to and from home, but where the robot is when changes a lot."""
    n = len(route)
    out = [list(reversed(route))]
    for k in sorted({n // 4, n // 2, (3 * n) // 4} - {0}):
        rot = route[k:] + route[:k]
        out += [rot, list(reversed(rot))]
    return out


def improve_directions(ctx: Context, routes: dict, programs: dict, current: Coordinated, *,
                       deadline: float) -> tuple[dict, dict, Coordinated]:
    """Coordination feedback into sequencing: each robot's closed route may run either way round
    and start at any of its tasks at almost the same motion time, but the waiting it causes
    differs. Try those variants one robot at a time (the robots that wait most first) and keep a
    variant while the coordinated makespan drops. Segment-pair checks are cached, so a variant
    costs only the checks of its new motions."""
    improved = True
    while improved and time.perf_counter() < deadline:
        improved = False
        waits = {r: current.starts[r][-1] + programs[r].durations[-1] - sum(programs[r].durations)
                 for r in programs}
        for r in sorted(programs, key=lambda x: -waits[x]):
            if len(routes[r]) < 2:
                continue
            for variant in _route_variants(routes[r]):
                if time.perf_counter() > deadline:
                    break
                if not _precedences_hold(ctx, variant):
                    continue
                trial_routes = dict(routes)
                trial_routes[r] = variant
                trial = dict(programs)
                trial[r] = build_program(ctx, r, variant)
                if blocked_motions(ctx, trial[r]):
                    continue
                try:
                    co = coordinate_programs(ctx, trial, complete=False, exact_sync=False,
                                             time_limit=max(1.0, min(10.0, deadline - time.perf_counter())))
                except CoordinationFailed:
                    continue
                if co.makespan < current.makespan - 1e-6:
                    routes, programs, current = trial_routes, trial, co
                    improved = True
                    break
            if improved:
                break
    return routes, programs, current


def _precedences_hold(ctx: Context, route) -> bool:
    names = [t for t, _ in route]
    pos = {t: k for k, t in enumerate(names)}
    return all(pos[p.before] < pos[p.after] for p in ctx.station.precedences
               if p.before in pos and p.after in pos)


# ----------------------------------------------------------------------------------------------
# sequencing on planned motion times (lazy sequencing, thesis 2.5)

def resequence(ctx: Context, graphs, robot: str, route, *, time_limit: float):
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
    tindex = {t: k + 1 for k, t in enumerate(tasks)}
    prec = [(tindex[p.before], tindex[p.after]) for p in ctx.station.precedences
            if p.before in tindex and p.after in tindex]
    prob = GTSPProblem(C, [[pos[n] for n in c] for c in clusters], precedences=prec,
                       start_cluster=0, closed=True)
    res = solve_gtsp(prob, time_limit=time_limit, seed=ctx.seed)
    tour = [nodes[k] for k in res.solution["tour"]]
    return [(g.node_task[n], g.configs[n]) for n in tour if n != 0], res


def _program_cost(ctx: Context, prog: RobotProgram) -> float:
    return sum(prog.durations) + BLOCKED_PENALTY * len(blocked_motions(ctx, prog))


BLOCKED_PENALTY = 1000.0   # s added to a motion that another robot standing at home blocks


def blocked_motions(ctx: Context, prog: RobotProgram) -> list:
    """Motion segments of `prog` that collide with another robot standing at its home: such a
    motion can only run while that robot is away, which robots starting and ending at home may
    make impossible. Certified checks of the motion against the static home configurations."""
    clearance = ctx.station.requirements.clearance_robot_robot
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
                hit = any(not ctx.world.check_segment_pair(prog.robot, q0, q1, o.name, o.q_home,
                                                           o.q_home, clearance).free
                          for q0, q1 in seg.pieces())
                ctx.pair_cache[key] = hit
            if hit:
                out.append(seg)
                break
    return out


def plan_programs(ctx: Context, graphs, routes, *, resequence_time: float = 1.0, max_rounds: int = 4):
    """Plan motions along each route; where planned times exceed the lower bounds, or a motion is
    blocked by another robot standing at home, re-sequence with what was learned and plan again,
    until the route is stable (lazy sequencing, thesis 2.5)."""
    programs = {}
    for r in ctx.station.robot_names:
        route = routes.get(r, [])
        prog = build_program(ctx, r, route)
        for _ in range(max_rounds):
            if len(route) < 2:
                break
            for seg in blocked_motions(ctx, prog):
                ctx.blocked.add((r, np.round(seg.q_start, 9).tobytes(), np.round(seg.q_end, 9).tobytes()))
                ctx.blocked.add((r, np.round(seg.q_end, 9).tobytes(), np.round(seg.q_start, 9).tobytes()))
            new_route, _res = resequence(ctx, graphs, r, route, time_limit=resequence_time)
            if [t for t, _ in new_route] == [t for t, _ in route] and all(
                    np.allclose(a, b) for (_, a), (_, b) in zip(new_route, route)):
                break
            new_prog = build_program(ctx, r, new_route)
            if _program_cost(ctx, new_prog) < _program_cost(ctx, prog) - 1e-9:
                route, prog = new_route, new_prog
            else:
                break
        programs[r] = prog
    return programs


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
    for task in order:
        best = None
        for r in capable[task.name]:
            dist = float(np.linalg.norm(task.position - st.robot(r).T_world_base[:3, 3]))
            key = (round(load[r] + task.time_for(r), 6), dist)
            if best is None or key < best[0]:
                best = (key, r)
        r = best[1]
        load[r] += task.time_for(r) + 0.5   # rough motion allowance of a planner by hand
        assign[r].append(task.name)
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


def _interlock_zones(cells: dict, *, per_pair: bool):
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
    from robocell.sync import simulate
    req = ctx.station.requirements
    routes = baseline_routes(ctx, graphs)
    programs = {r: build_program(ctx, r, routes[r]) for r in ctx.station.robot_names}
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
        zones = _interlock_zones(cells, per_pair=coarse)
        sim = simulate(durations, zones, "fifo", perturbation=0.0, runs=1, seed=ctx.seed,
                       stop_time=req.sync_stop_time, comm_time=req.sync_comm_time)
        if sim.num_deadlocks == 0:
            break
    deadlock = sim.num_deadlocks > 0
    ct = float(sim.nominal_cycle_time)
    return {"cycle_time": None if not np.isfinite(ct) else ct, "method": BASELINE_METHOD,
            "num_zones": len(zones), "deadlock": deadlock, "programs": programs,
            "makespan_no_interlocks": max(sum(p.durations) for p in programs.values())}


# ----------------------------------------------------------------------------------------------
# the whole pipeline

@dataclass
class Optimized:
    plan: dict
    coordinated: Coordinated
    baseline: dict
    context: Context


def optimize(station: Station, *, time_limit: float = 120.0, seed: int = 0,
             perturbation: float = 0.1, runs: int = 1000, with_baseline: bool = True) -> Optimized:
    """Run the whole pipeline on `station` and return the plan (a plan.json dict) and the pieces.

    time_limit bounds the optimization stages (routing, coordination); task planning and motion
    planning run to completion. Deterministic for a given seed."""
    from robocell.balancing import solve_routing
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
        log.add("taskplan", time.perf_counter() - t0, configurations=int(sum(
            len(v) for v in taskplan.configs.values())))

    with stage("routing (balancing + sequencing)"):
        t0 = time.perf_counter()
        graphs = build_graphs(ctx)
        problem = routing_problem(ctx, graphs)
        budget = max(2.0, 0.15 * time_limit)
        candidates = []
        first = solve_routing(problem, method="auto", time_limit=budget, seed=seed)
        if first.objective is None:
            raise RobocellError(f"routing found no solution: {first.summary()}")
        candidates.append(_Candidate("routing", first.solution))
        rc_bound, _ = routing_lower_bound(problem, time_limit=max(1.0, budget / 2), seed=seed)
        routing_bound = max(first.bound or 0.0, rc_bound or 0.0)
        # the feedback of coordination into balancing: a partitioned assignment (robots kept out
        # of each other's working areas) is coordinated too, and the better cycle time wins
        conflicts = task_conflicts(ctx, graphs)
        part, _ = balance_with_conflicts(ctx, graphs, problem, conflicts,
                                         time_limit=max(1.0, budget / 2))
        if part is not None:
            candidates.append(_Candidate("partitioned", part, tuple(conflicts)))
        log.add("routing", time.perf_counter() - t0, status=first.status.value,
                objective=first.objective, bound=first.bound, method=first.method)

    best = None
    t_mot = t_coord = 0.0
    coord_budget = max(5.0, 0.5 * time_limit)
    seen = set()
    tried = []
    max_feedback = 3
    deadline_all = t_all + time_limit
    with stage("motions and coordination", total=len(candidates) + max_feedback) as advance:
        k = -1
        while k + 1 < len(candidates):
            k += 1
            cand = candidates[k]
            routes = routes_from_solution(ctx, graphs, cand.solution)
            sig = tuple((r, tuple(t for t, _ in routes[r])) for r in sorted(routes))
            if sig in seen:
                advance()
                continue
            seen.add(sig)
            t0 = time.perf_counter()
            programs = plan_programs(ctx, graphs, routes)
            t_mot += time.perf_counter() - t0
            t0 = time.perf_counter()
            per = coord_budget / (2 + max_feedback)
            try:
                co = coordinate_programs(ctx, programs, time_limit=per, exact_sync=False,
                                         complete=False)
                routes, programs, co = improve_directions(ctx, routes, programs, co,
                                                          deadline=time.perf_counter() + per)
                co = coordinate_programs(ctx, programs, time_limit=per, exact_sync=False)
            except CoordinationFailed as exc:
                tried.append({"candidate": cand.name, "error": str(exc)})
                t_coord += time.perf_counter() - t0
                advance()
                continue
            t_coord += time.perf_counter() - t0
            co.candidate = cand.name
            tried.append({"candidate": cand.name, "schedule_makespan": round(co.makespan, 4),
                          "cycle_time": round(co.cycle_time, 4), "zones": len(co.zones)})
            if best is None or co.cycle_time < best.cycle_time - 1e-9:
                best = co
            advance()
            if time.perf_counter() > deadline_all:
                break
            # feedback: the waits of this schedule become balancing conflicts of a new candidate
            feedback = sum(1 for c in candidates if c.name.startswith("feedback"))
            if co is best and feedback < max_feedback and time.perf_counter() < deadline_all - per:
                extra = set(cand.conflicts) | set(conflicts_from_waits(ctx, co))
                if len(extra) > len(cand.conflicts):
                    sol, _ = balance_with_conflicts(ctx, graphs, problem, sorted(extra),
                                                    time_limit=max(1.0, budget / 2))
                    if sol is not None:
                        candidates.append(_Candidate(f"feedback{feedback + 1}", sol, tuple(sorted(extra))))
    if best is None:
        raise RobocellError("no routing candidate could be coordinated: " + "; ".join(
            t.get("error", "") for t in tried))
    log.add("motions", t_mot, num_motions=len(ctx.motion_cache))
    log.add("coordination", t_coord, status=best.status, iterations=best.iterations,
            rounds=best.rounds, checked_pairs=best.num_checked, segment_pairs=best.num_segment_pairs,
            candidates=tried, chosen=best.candidate)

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
        log.add("robustness", time.perf_counter() - t0)

    baseline = None
    if with_baseline:
        with stage("baseline"):
            t0 = time.perf_counter()
            baseline = run_baseline(ctx, graphs)
            log.add("baseline", time.perf_counter() - t0)

    # A proven lower bound on the cycle time over every assignment, sequence and configuration choice
    # of the task plan: the routing bound (motion times there are lower bounds of the planned ones,
    # and waiting only adds). The coordination bound holds for the chosen paths only.
    lower_bound = routing_bound
    plan = build_plan(ctx, best, baseline, rob, log, lower_bound=lower_bound,
                      routing=first, seconds=time.perf_counter() - t_all)
    return Optimized(plan, best, baseline, ctx)


# ----------------------------------------------------------------------------------------------
# plan.json

def _r(x, nd=6):
    return None if x is None else round(float(x), nd)


def _program_json(ctx, prog: RobotProgram, starts, sync_entries, dt):
    segs = []
    tasks = []
    for k, (seg, t0) in enumerate(zip(prog.segments, starts)):
        segs.append({"index": k, "kind": seg.kind, "task": seg.task, "start": _r(t0),
                     "duration": _r(seg.duration), "q_start": [_r(v, 9) for v in seg.q_start],
                     "q_end": [_r(v, 9) for v in seg.q_end],
                     "planned": bool(seg.motion is not None and len(seg.motion.waypoints) > 2)})
        if seg.motion is not None and len(seg.motion.waypoints) > 2:
            segs[-1]["waypoints"] = [[_r(v, 9) for v in w] for w in seg.motion.waypoints[1:-1]]
        if seg.kind == "process":
            tasks.append({"name": seg.task, "config": [_r(v, 9) for v in seg.q_start], "segment": k,
                          "start": _r(t0), "process_time": _r(seg.duration)})
    waits = []
    prev_end = 0.0
    for k, (seg, t0) in enumerate(zip(prog.segments, starts)):
        if t0 > prev_end + 1e-9:
            waits.append({"before_segment": k, "start": _r(prev_end), "duration": _r(t0 - prev_end)})
        prev_end = t0 + seg.duration
    traj = prog.trajectory(starts, dt=dt)
    setup = ctx.station.robot(prog.robot)
    return {"name": prog.robot, "model": setup.model, "home": [_r(v, 9) for v in prog.home],
            "tasks": tasks, "segments": segs, "waits": waits,
            "trajectory": [[_r(v, 9) for v in row] for row in traj], "sync": sync_entries}


def build_plan(ctx: Context, co: Coordinated, baseline, rob, log: StageLog, *, lower_bound,
               routing, seconds, dt: float = 0.05) -> dict:
    st = ctx.station
    sync = co.sync
    exec_starts = sync.starts        # the synchronized programs with the delay model
    robots = []
    for r, prog in co.programs.items():
        robots.append(_program_json(ctx, prog, list(exec_starts[r]), sync.robot_sync(r), dt))
    zones = []
    first = {int(z): f for z, f in co.orders}
    for zi, z in enumerate(co.zones):
        zones.append({"a": z.a, "a_segments": [z.a_first, z.a_last], "b": z.b,
                      "b_segments": [z.b_first, z.b_last], "first": first.get(zi)})
    pairs = []
    for (ra, rb), cells in co.lazy.checked.items():
        pairs.append({"a": ra, "b": rb, "cells": [[i, j, bool(v)] for (i, j), v in sorted(cells.items())]})
    plan = {
        "robocell_version": __version__,
        "station": st.source.removeprefix("builtin:") if st.source else st.name,
        "status": co.status,
        "cycle_time": _r(co.cycle_time),
        "schedule_makespan": _r(co.makespan),
        "lower_bound": _r(lower_bound),
        "bounds": {"routing": _r(routing.bound), "routing_objective": _r(routing.objective),
                   "routing_status": routing.status.value, "coordination": _r(co.bound),
                   "coordination_status": co.status},
        "baseline": None if baseline is None else {
            "cycle_time": _r(baseline["cycle_time"]), "method": baseline["method"],
            "num_zones": baseline["num_zones"], "deadlock": baseline["deadlock"]},
        "robots": robots,
        "zones": zones,
        "sync_points": [p.to_json() for p in sync.points],
        "sync": {"num_points": sync.num_points, "num_zones": len(co.zones), "method": sync.method,
                 "status": sync.status, "bound": sync.bound,
                 "exact_num_points": sync.stats.get("exact_num_points"),
                 "exact_status": sync.stats.get("exact_status"),
                 "delay_per_point": _r(sync.delay_per_point)},
        "robustness": rob,
        "coordination": {"pairs": pairs, "num_segment_pairs": co.num_segment_pairs,
                         "num_checked": co.num_checked, "num_checked_lazy": co.num_checked_lazy,
                         "iterations": co.iterations, "rounds": co.rounds},
        "stages": log.entries,
        "counts": {"tasks": len(st.tasks), "zones": len(co.zones), "sync_points": sync.num_points,
                   "robots": len(st.robots), "motions_planned": len(ctx.motion_cache),
                   "distance_queries": ctx.num_distance_queries},
        "seconds": _r(seconds, 3),
        "seed": ctx.seed,
    }
    return plan
