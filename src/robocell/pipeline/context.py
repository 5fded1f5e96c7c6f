"""What the pipeline stages share: the context (station, robot models, collision world, task
plan, caches), the routing graph of each robot, motions and the robots' programs as segments."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robocell.errors import NoPathError
from robocell.pipeline.budget import HOME_EFFORT, MOTION_EFFORTS, Budget
from robocell.pipeline.segments import RobotProgram, Segment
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
    budget: Budget = field(default_factory=Budget)   # work limits; which time caps cut a search
    restarted: set = field(default_factory=set)   # motion cache keys planned with restarts > 1
    no_path: dict = field(default_factory=dict)   # motion cache key -> why no motion was found
    isolated: set = field(default_factory=set)    # (robot, config bytes) not connected to home
    no_path_quick: dict = field(default_factory=dict)   # ... not found by a trial's quick effort


class ArcNotFound(NoPathError):
    """No collision-free motion was found for one arc of a robot's route (between two stops:
    tasks or the robot's home), after the planner's escalating efforts (MOTION_EFFORTS). The
    arc is remembered (Context.no_path) as one of infinite cost: sequencing plans around it."""

    def __init__(self, robot: str, from_task: str | None, to_task: str | None, detail: str):
        self.robot, self.from_task, self.to_task, self.detail = robot, from_task, to_task, detail
        a = f"task {from_task}" if from_task else "its home"
        b = f"task {to_task}" if to_task else "its home"
        super().__init__(f"robot {robot} has no collision-free motion from {a} to {b} "
                         f"({detail})")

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

def motion_keys(robot: str, q0, q1) -> tuple:
    """The motion cache's keys of the motion q0 -> q1 of `robot`: (this way, the other way)."""
    a, b = np.round(q0, 9).tobytes(), np.round(q1, 9).tobytes()
    return (robot, a, b), (robot, b, a)


def cached_motion(ctx: Context, robot: str, q0, q1):
    """The cached motion between q0 and q1 either way round (its path may run q1 -> q0), or None."""
    fwd, back = motion_keys(robot, q0, q1)
    return ctx.motion_cache.get(fwd) or ctx.motion_cache.get(back)


def get_motion(ctx: Context, robot: str, q0: np.ndarray, q1: np.ndarray, restarts: int = 1,
               effort: str = "full"):
    """The certified motion q0 -> q1 (cached; the reverse of a cached q1 -> q0 when there is
    one). restarts: OMPL plans for a detour, the fastest kept (plan_motion); a motion planned
    with restarts > 1 is marked in ctx.restarted. A motion no planner found raises NoPathError
    (also when asked again: ctx.no_path)."""
    from robocell.motion import plan_motion
    from robocell.motion import reverse_motion
    key, rkey = motion_keys(robot, q0, q1)
    m = ctx.motion_cache.get(key)
    if m is None:
        back = ctx.motion_cache.get(rkey)
        if key in ctx.no_path or rkey in ctx.no_path:
            raise NoPathError(ctx.no_path.get(key) or ctx.no_path.get(rkey))
        if effort == "quick" and (key in ctx.no_path_quick or rkey in ctx.no_path_quick):
            raise NoPathError(ctx.no_path_quick.get(key) or ctx.no_path_quick.get(rkey))
        if back is not None:   # the same certified path backwards (keeps segment keys symmetric)
            m = reverse_motion(ctx.models[robot], back)
        else:
            m = _plan_with_effort(ctx, robot, q0, q1, restarts, key, effort)
            w = np.asarray(m.waypoints)
            pieces = [(w[k], w[k + 1]) for k in range(len(w) - 1)]
            if any(blocked_at_home(ctx, robot, pieces, o.name)
                   for o in ctx.station.robots if o.name != robot):
                # another robot standing at its home is in the way: robots start and end their
                # cycle at home, so plan around the other robots at home when a path exists
                homes = [(o.name, np.asarray(o.q_home, float)) for o in ctx.station.robots
                         if o.name != robot]
                try:
                    m = plan_motion(ctx.world, robot, np.asarray(q0), np.asarray(q1),
                                    seed=ctx.seed, avoid=homes, restarts=restarts)
                except NoPathError:
                    pass
        ctx.motion_cache[key] = m
        if restarts > 1:
            ctx.restarted.add(key)
    return m


def _plan_with_effort(ctx: Context, robot: str, q0, q1, restarts: int, key, effort: str = "full"):
    """plan_motion with escalating effort (MOTION_EFFORTS: planner, seconds, seed offset; and
    HOME_EFFORT for a motion to or from home) until one finds a path; then the motion via home
    (_via_home); when none does, the arc is remembered in ctx.no_path and NoPathError raised
    (the caller names the tasks)."""
    from robocell.motion import plan_motion
    why = ""
    home = np.asarray(ctx.station.robot(robot).q_home, float)
    at_home = np.allclose(q0, home) or np.allclose(q1, home)
    efforts = MOTION_EFFORTS + ((HOME_EFFORT,) if at_home else ())
    if effort == "quick":       # a trial (rebalancing, route variants): the first effort only
        efforts = MOTION_EFFORTS[:1]
    for planner, seconds, offset in efforts:
        try:
            return plan_motion(ctx.world, robot, np.asarray(q0), np.asarray(q1),
                               seed=ctx.seed + offset, restarts=restarts, planner=planner,
                               time_limit=seconds)
        except NoPathError as exc:
            why = str(exc)
            if "joint limits" in why or "violates the clearance" in why or "standing" in why:
                # an end configuration is at fault: more effort cannot help
                ctx.no_path[key] = why.split(": ", 1)[-1]
                raise NoPathError(ctx.no_path[key]) from None
    tried = ", ".join(f"{p} {s:g} s" for p, s, _ in efforts)
    if effort == "quick":       # remembered for trials only: a full effort may still find it
        ctx.no_path_quick[key] = f"no path found by OMPL {tried}"
        raise NoPathError(ctx.no_path_quick[key])
    via = _via_home(ctx, robot, q0, q1)
    if via is not None:
        return via
    ctx.no_path[key] = f"no path found by OMPL {tried}"
    raise NoPathError(ctx.no_path[key])


def _via_home(ctx: Context, robot: str, q0, q1):
    """A motion q0 -> home -> q1 made of the two certified motions, when the planner found no
    direct one: any two configurations connected to the robot's home are connected, so such an
    arc is slow, never missing. None when q0 or q1 is home, or is not connected to home (then
    that configuration is remembered in ctx.isolated: sequencing avoids every arc into it)."""
    from robocell.motion import ptp_motion
    home = np.asarray(ctx.station.robot(robot).q_home, float)
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    if np.allclose(q0, home) or np.allclose(q1, home):
        return None
    legs = []
    for a, b, end in ((q0, home, q0), (home, q1, q1)):
        try:
            legs.append(get_motion(ctx, robot, a, b))
        except NoPathError:
            ctx.isolated.add((robot, np.round(end, 9).tobytes()))
            return None
    W = np.concatenate([np.asarray(legs[0].waypoints), np.asarray(legs[1].waypoints)[1:]])
    return ptp_motion(robot, ctx.models[robot], W, method="via home",
                      num_queries=legs[0].num_queries + legs[1].num_queries)


def forget_detours(ctx: Context, routes: dict) -> dict:
    """Drop from the motion cache the planned (not straight) motions between consecutive stops of
    the routes, both ways round, so that the next get_motion plans them again. Motions planned
    with restarts already (ctx.restarted) stay. Returns the dropped entries (cache key ->
    motion), for put_back_motions when the new motions are not wanted."""
    dropped = {}
    for robot, route in routes.items():
        home = np.asarray(ctx.station.robot(robot).q_home, float)
        stops = [home] + [np.asarray(q, float) for _, q in route] + [home]
        for a, b in zip(stops[:-1], stops[1:]):
            keys = motion_keys(robot, a, b)
            m = cached_motion(ctx, robot, a, b)
            if m is None or m.method == "straight" or any(k in ctx.restarted for k in keys):
                continue
            for key in keys:
                if key in ctx.motion_cache:
                    dropped[key] = ctx.motion_cache.pop(key)
    return dropped


def put_back_motions(ctx: Context, dropped: dict) -> None:
    """Undo forget_detours: the motions planned since in place of the dropped ones (either way
    round) leave the cache, and the dropped ones return."""
    for robot, ka, kb in dropped:
        for key in ((robot, ka, kb), (robot, kb, ka)):
            ctx.motion_cache.pop(key, None)
            ctx.restarted.discard(key)
    ctx.motion_cache.update(dropped)


def blocked_at_home(ctx: Context, robot: str, pieces, other: str) -> bool:
    """Whether the straight joint-space pieces [(q0, q1), ...] of a motion of `robot` come closer
    than the robot-robot clearance to robot `other` standing at its home (certified checks)."""
    c = ctx.station.requirements.clearance_robot_robot
    home = ctx.station.robot(other).q_home
    return any(not ctx.world.check_segment_pair(robot, q0, q1, other, home, home, c).free
               for q0, q1 in pieces)


HOLD_TIME = 1e-3   # s: the settle time of the holds at home, and the shortest segment (a motion
                   # between equal configurations); coordination segments must have positive length


def motion_segments(m, split: bool = True) -> list[Segment]:
    """A motion as coordination segments: one per piece between via-points when it is timed as
    PTP pieces (the robot stops at every via-point anyway, so waiting there costs nothing and the
    coordination diagram gets finer cells), else one segment."""
    from robocell.motion.motion import Motion
    W = np.asarray(m.waypoints)
    if not split or m.timing != "ptp" or len(W) <= 2:
        return [Segment("motion", max(float(m.duration), HOLD_TIME), W[0], W[-1], motion=m)]
    out = []
    for k, prof in enumerate(m.profiles):
        d = float(m.times[k + 1] - m.times[k])
        piece = Motion(m.robot, W[k:k + 2].copy(), np.array([0.0, d]), d, "ptp", m.method,
                       m.certified, 0, (prof,))
        out.append(Segment("motion", max(d, HOLD_TIME), W[k], W[k + 1], motion=piece))
    return out


def build_program(ctx: Context, robot: str, route: list[tuple[str, np.ndarray]], *,
                  split: bool = True, restarts: int = 1, effort: str = "full") -> RobotProgram:
    """The robot's program as segments: a short hold at home (HOLD_TIME), then motion / process pairs
    for the route (a planned motion is one segment per piece between its via-points, see
    motion_segments; split=False keeps a motion one segment), the motion back home and a hold at
    home again. restarts: for the motions not cached yet (get_motion). effort: "full" (the
    planner's escalating efforts and the motion via home, for the candidates' programs) or
    "quick" (the first effort only, for trials whose motion may not be needed).

    The holds make the robot standing at home (before it starts, after it is done) a segment of
    its own, so that the coordination checks "standing at home while the other robot moves"
    exactly (a static configuration against a motion) instead of through the first or last motion."""
    from robocell.motion import static_motion
    setup = ctx.station.robot(robot)
    home = np.asarray(setup.q_home, dtype=float)
    hold = static_motion(robot, home)
    segs = [Segment("motion", HOLD_TIME, home, home, motion=hold)]

    def motion(q0, q1, a, b):
        try:
            return motion_segments(get_motion(ctx, robot, q0, q1, restarts, effort), split)
        except NoPathError as exc:
            raise ArcNotFound(robot, a, b, str(exc)) from None

    q, prev = home, None
    for task_name, qt in route:
        segs += motion(q, qt, prev, task_name)
        p = ctx.station.task(task_name).time_for(robot)
        segs.append(Segment("process", max(float(p), HOLD_TIME), qt, qt, task=task_name))
        q, prev = qt, task_name
    segs += motion(q, home, prev, None)
    segs.append(Segment("motion", HOLD_TIME, home, home, motion=hold))
    return RobotProgram(robot, home, tuple((t, np.asarray(c)) for t, c in route), tuple(segs))
