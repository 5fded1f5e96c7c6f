"""Coordination of the robots' programs: the segment-pair oracle on certified geometry, the
lazy loop, the robustness completion, synchronization, and the feedback into sequencing (route
variants)."""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from robocell.errors import RobocellError
from robocell.pipeline.segments import RobotProgram, Segment
from robocell.pipeline.context import ArcNotFound, Context, build_program
from robocell.pipeline.sequence import blocked_motions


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
    in each other's way: fixed orders that cannot all hold). robots: the robots of the zones
    that cannot hold together, when known."""

    def __init__(self, message: str, robots=(), core=(), programs=None, core_problem=None):
        super().__init__(message)
        self.robots, self.core, self.programs = tuple(robots), tuple(core), programs
        self.core_problem = core_problem    # the core as a coordination problem (JSON dict)


@dataclass(frozen=True)
class _Candidate:
    name: str
    solution: dict
    conflicts: tuple = ()      # the balancing conflicts it was computed with
    soft: bool = False         # ... as soft conflicts (balance_soft_conflicts)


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


def describe_segment(prog, k: int) -> str:
    """Segment k of a robot's program in the station's words (task names, home)."""
    segs = prog.segments
    if k == 0:
        return f"{prog.robot} standing at its home (cycle start)"
    if k == len(segs) - 1:
        return f"{prog.robot} standing at its home (cycle end)"
    if segs[k].kind == "process":
        return f"{prog.robot} at task {segs[k].task}"
    prev = next((s.task for s in reversed(segs[:k]) if s.kind == "process"), None)
    nxt = next((s.task for s in segs[k + 1:] if s.kind == "process"), None)
    return (f"{prog.robot} moving from {f'task {prev}' if prev else 'its home'} to "
            f"{f'task {nxt}' if nxt else 'its home'}")


def explain_core(ctx: Context, programs: dict, core: list, precedence: list) -> str:
    """Zones no schedule can keep together, in words: each is a station precedence between two
    robots, a robot standing at its home in another's way (a fixed order), or two segments that
    collide (either robot may go first)."""
    parts = []
    prec = set(precedence)

    def held(robot, first, last):
        prog = programs[robot]
        if first == last:
            return describe_segment(prog, first)
        if first == 0 and last == len(prog.segments) - 1:
            return f"{robot} anywhere in its program"
        return (f"{describe_segment(prog, first)} through "
                f"{describe_segment(prog, last).split(' ', 1)[1]}")

    for z in core:
        if z.first is None:
            parts.append(f"{held(z.a, z.a_first, z.a_last)} and "
                         f"{held(z.b, z.b_first, z.b_last)} collide")
            continue
        x, y = (z.a, z.b) if z.first == z.a else (z.b, z.a)
        xl = z.a_last if z.first == z.a else z.b_last
        yf = z.b_first if z.first == z.a else z.a_first
        why = "a precedence" if z in prec else "they collide"
        parts.append(f"{describe_segment(programs[x], xl)} must end before "
                     f"{describe_segment(programs[y], yf)} ({why})")
    return ("no schedule keeps these together: " + "; ".join(parts)
            + "; change the route orders, the assignment or the homes")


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
        ctx.budget.note(res, "coordination (cut by the time limit)")
        if "starts" not in res.solution:
            from robocell.coordination import fixed_order_cycle
            from robocell.coordination.solve import infeasible_core
            core = fixed_order_cycle(lazy.problem) or infeasible_core(lazy.problem, time_limit=10)
            why = (": " + explain_core(ctx, programs, core, fixed)) if core else \
                f" ({res.summary()}, {len(lazy.zones)} zones, {lazy.iterations} iterations)"
            robots = sorted({r for z in core or () for r in (z.a, z.b)})
            raise CoordinationFailed(
                f"coordination found no schedule{why}", robots, core or (), programs,
                lazy.problem.with_zones(core).to_json() if core else None)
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
        if not new_hit:
            break
        # the new colliding cells become zones in the next round (through `known`). The loop ends:
        # every round learns at least one more colliding pair, and there are finitely many. It is
        # never cut by the time limit, which would hand on zones the signals do not enforce.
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


def repair_routes(ctx: Context, routes: dict, programs: dict, failed: CoordinationFailed, *,
                  deadline: float, max_trials: int) -> tuple[dict, dict, Coordinated | None]:
    """Programs whose coordination is infeasible, repaired in sequencing: the routes of the
    robots named in the infeasible core (failed.robots) run the other way round or from another
    task (_route_variants), one robot at a time, until one set of programs coordinates. The
    order of a robot's tasks decides when it passes another robot's area, which is what the
    fixed orders of the core (homes, precedences) could not all keep. Returns (routes, programs,
    Coordinated) of the first that coordinates, or (routes, programs, None) after `max_trials`
    coordinations or at `deadline` (a cap, recorded)."""
    trials = 0
    for r in failed.robots:
        if len(routes.get(r, ())) < 2:
            continue
        for variant in _route_variants(list(routes[r])):
            if trials >= max_trials:
                return routes, programs, None
            if time.perf_counter() > deadline:
                ctx.budget.hit("route repair (cut by the time cap)")
                return routes, programs, None
            if not _precedences_hold(ctx, variant):
                continue
            try:
                prog = build_program(ctx, r, variant, effort="quick")
            except ArcNotFound:
                continue
            trials += 1
            trial = {**programs, r: prog}
            try:
                co = coordinate_programs(ctx, trial, complete=False, exact_sync=False,
                                         time_limit=max(1.0, min(10.0, deadline - time.perf_counter())))
            except CoordinationFailed:
                continue
            return {**routes, r: variant}, trial, co
    return routes, programs, None


def improve_directions(ctx: Context, routes: dict, programs: dict, current: Coordinated, *,
                       deadline: float, max_trials: int = 16) -> tuple[dict, dict, Coordinated]:
    """Coordination feedback into sequencing: each robot's closed route may run either way round
    and start at any of its tasks at almost the same motion time, but the waiting it causes
    differs. Try those variants one robot at a time (the robots that wait most first) and keep a
    variant while the coordinated makespan drops. Segment-pair checks are cached, so a variant
    costs only the checks of its new motions. Stops after `max_trials` coordinated variants (the
    work budget) or at `deadline` (a cap, recorded in ctx.budget)."""
    improved = True
    trials = 0
    while improved and trials < max_trials:
        if time.perf_counter() > deadline:
            ctx.budget.hit("route directions (cut by the time cap)")
            break
        improved = False
        waits = {r: current.starts[r][-1] + programs[r].durations[-1] - sum(programs[r].durations)
                 for r in programs}
        for r in sorted(programs, key=lambda x: -waits[x]):
            if len(routes[r]) < 2:
                continue
            for variant in _route_variants(routes[r]):
                if time.perf_counter() > deadline or trials >= max_trials:
                    break
                if not _precedences_hold(ctx, variant):
                    continue
                trial_routes = dict(routes)
                trial_routes[r] = variant
                trial = dict(programs)
                try:
                    trial[r] = build_program(ctx, r, variant, effort="quick")
                except ArcNotFound:
                    continue
                if blocked_motions(ctx, trial[r]):
                    continue
                trials += 1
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
