"""Task planning (thesis section 1.3): the robot configurations that perform each task.

For every task i and every robot r allowed to do it, `plan_tasks` computes the set F^r(i) of joint
configurations q (rad) such that

- the TCP frame FK(q) equals a sampled task frame: `T_world_task` rotated about its own z axis by
  the angles of `rot_range` (step `rot_step`); inspection tasks additionally tilt the view direction
  inside the cone of half-angle `cone_angle` (step `cone_step`) about the feature point, keeping
  the camera at the stand-off distance (see `task_frames`);
- q lies within the robot's joint limits (every analytic IK branch, one per turn for joints with
  more than 360 deg of range);
- the robot (links 1.. and tool, as the capsules of `robocell.kinematics`) keeps the required
  clearance `clearance_robot_env` (+ 1 mm margin) to the environment (coal distance queries) and
  its non-adjacent links stay 5 mm apart (capsule distances), both through
  `robocell.geometry.CollisionWorld`; the margins let the certified motion checks of the later
  stages (tolerance 1 mm) start and end at the configuration.

Configurations equal on a grid of `dedup_tol` rad are duplicates. Among the remaining ones at
most `max_configs` are kept, chosen deterministically for diversity: the first is the candidate
nearest to the robot's home in PTP-time metric (max_j |dq_j| / qd_max_j, s), each next one is the
candidate farthest from those already chosen in that metric (farthest-point order). Candidates
that differ only by full turns of a joint (the same robot geometry, e.g. joint 6 at q and
q + 2 pi) are ranked after all distinct geometries, each geometry represented first by its turn
variant nearest home. Candidates are collision-checked in that order (each geometry once), so
colliding ones are skipped and the check stops when enough are kept. The configurations of a
(task, robot) pair are stored in that order (nearest home first).

The sampling is a fixed grid, so the result does not depend on `seed`; the argument exists for the
pipeline's uniform interface (and for future randomized sampling) and is recorded in the plan.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from robocell.errors import UnreachableError
from robocell.progress import stage
from robocell.station.frames import rot_z, transform
from robocell.station.model import Station, Task

DEFAULT_MAX_CONFIGS = 8
DEFAULT_SELF_CLEARANCE = 0.005   # m between non-adjacent links of one robot
DEFAULT_MARGIN = 1e-3            # m above the required clearance (the certified checks' tolerance)
REASONS = ("out_of_reach", "joint_limits", "collision", "not_allowed")


def required_env_clearance(requirements, margin: float = DEFAULT_MARGIN) -> float:
    """The one robot-environment clearance (m) a configuration must keep, for the task
    configurations and the homes alike: `clearance_robot_env` + the certified checks' margin."""
    return float(requirements.clearance_robot_env) + margin


@dataclass(frozen=True)
class Miss:
    """Why a robot cannot perform a task, with the closest miss.

    reason: "out_of_reach" (no IK solution for any sampled frame even without joint limits),
            "joint_limits" (IK solutions exist but none within the joint limits),
            "collision" (solutions within limits, none with the required clearance), or
            "not_allowed" (the task's allowed_robots excludes the robot).
    value: the closest miss: m of TCP position error (out_of_reach, position-only best effort),
           rad beyond the nearest joint limit (joint_limits), m of clearance missing (collision).
    detail: one human-readable sentence.
    """
    reason: str
    value: float
    detail: str


@dataclass(frozen=True, eq=False)
class TaskPlan:
    """Configurations per (task, robot): the GTSP clusters of the later stages (frozen).

    tasks, robots: names in station order; reachable[i, r] is True when robot r has at least one
    configuration for task i. configs[(task, robot)] -> (k, 6) joint vectors, rad (k >= 1, only for
    reachable pairs, ordered as described in the module docstring); clearance[(task, robot)] -> (k,)
    their distance to the environment (m; a lower bound >= the required clearance; inf when far).
    misses[(task, robot)] -> Miss for every pair that is not reachable.
    num_candidates[(task, robot)]: IK solutions within limits after deduplication (before the
    collision check and the max_configs limit).
    """
    station: str
    tasks: tuple[str, ...]
    robots: tuple[str, ...]
    reachable: np.ndarray
    configs: dict
    clearance: dict
    misses: dict
    num_candidates: dict
    max_configs: int
    seed: int
    seconds: float
    num_ik_calls: int = 0
    num_collision_checks: int = 0
    stats: dict = field(default_factory=dict)

    def configs_for(self, task: str, robot: str) -> np.ndarray:
        """(k, 6) configurations, empty (0, 6) if the robot cannot do the task."""
        return self.configs.get((task, robot), np.empty((0, 6)))

    def robots_for(self, task: str) -> tuple[str, ...]:
        i = self.tasks.index(task)
        return tuple(r for j, r in enumerate(self.robots) if self.reachable[i, j])

    def tasks_for(self, robot: str) -> tuple[str, ...]:
        j = self.robots.index(robot)
        return tuple(t for i, t in enumerate(self.tasks) if self.reachable[i, j])

    @property
    def num_configs(self) -> int:
        return int(sum(len(c) for c in self.configs.values()))

    def summary(self) -> str:
        per = [len(c) for c in self.configs.values()]
        robots_per_task = self.reachable.sum(axis=1)
        return (f"{self.station}: {len(self.tasks)} tasks x {len(self.robots)} robots, "
                f"{int(self.reachable.sum())} reachable pairs, {self.num_configs} configurations "
                f"({min(per, default=0)}-{max(per, default=0)} per pair), robots per task "
                f"{int(robots_per_task.min()) if len(robots_per_task) else 0}-"
                f"{int(robots_per_task.max()) if len(robots_per_task) else 0}, "
                f"{self.seconds:.2f} s")

    def to_json(self) -> dict:
        """JSON-ready dict: configurations (rad) per task and robot, misses with reasons."""
        tasks = []
        for i, t in enumerate(self.tasks):
            entry = {"name": t, "robots": {}}
            for j, r in enumerate(self.robots):
                if self.reachable[i, j]:
                    entry["robots"][r] = {
                        "configs": [[round(float(v), 9) for v in q] for q in self.configs[(t, r)]],
                        "clearance": [None if not np.isfinite(c) else round(float(c), 6)
                                      for c in self.clearance[(t, r)]],
                        "num_candidates": self.num_candidates.get((t, r), 0)}
                else:
                    m = self.misses[(t, r)]
                    entry["robots"][r] = {"configs": [], "reason": m.reason,
                                          "closest_miss": round(float(m.value), 6),
                                          "detail": m.detail}
            tasks.append(entry)
        return {"station": self.station, "robots": list(self.robots), "units": "rad",
                "max_configs": self.max_configs, "seed": self.seed,
                "seconds": round(self.seconds, 3),
                "reachable": self.reachable.astype(int).tolist(), "tasks": tasks,
                "stats": {"ik_calls": self.num_ik_calls,
                          "collision_checks": self.num_collision_checks, **self.stats}}


# ----------------------------------------------------------------------------------------------
# sampling of task frames

def rotation_samples(rot_range: tuple[float, float], rot_step: float) -> np.ndarray:
    """Angles (rad) about the tool z axis: the closed range sampled with at most `rot_step`
    spacing (a full turn without repeating its end point); a single angle for a zero range."""
    lo, hi = float(rot_range[0]), float(rot_range[1])
    span = hi - lo
    if span <= 1e-12:
        return np.array([lo])
    if span >= 2 * math.pi - 1e-9:
        n = max(1, math.ceil(2 * math.pi / rot_step - 1e-9))
        return lo + np.arange(n) * (2 * math.pi / n)
    n = math.ceil(span / rot_step - 1e-9) + 1
    return np.linspace(lo, hi, n)


def tilt_samples(cone_angle: float, cone_step: float) -> list[tuple[float, float]]:
    """(tilt, azimuth) pairs (rad) covering the view cone: the axis, then rings every `cone_step`
    up to `cone_angle` (the last ring exactly at `cone_angle`), each ring sampled with about
    `cone_step` spacing along its circumference."""
    out = [(0.0, 0.0)]
    if cone_angle <= 0 or cone_step <= 0:
        return out
    n_rings = math.ceil(cone_angle / cone_step - 1e-9)
    for k in range(1, n_rings + 1):
        theta = cone_angle * k / n_rings
        m = max(3, math.ceil(2 * math.pi * math.sin(theta) / cone_step - 1e-9))
        out.extend((theta, 2 * math.pi * a / m) for a in range(m))
    return out


def task_frames(task: Task) -> np.ndarray:
    """(m, 4, 4) TCP frames (world) that perform the task: tilts of the view direction about the
    feature point (inspection) times rotations about the tool axis."""
    T = np.asarray(task.T_world_task, float)
    angles = rotation_samples(task.rot_range, task.rot_step)
    Rz = np.array([transform(rot_z(a)) for a in angles])
    tilts = tilt_samples(task.cone_angle, task.cone_step) if task.kind == "inspect" else [(0.0, 0.0)]
    frames = []
    d = task.standoff
    for theta, phi in tilts:
        if theta == 0.0:
            base = T
        else:  # rotate the camera about the feature point, axis (cos phi, sin phi, 0) of the task
            axis = np.array([math.cos(phi), math.sin(phi), 0.0])
            R = _axis_angle(axis, theta)
            T_f = transform(p=[0, 0, d])                      # task frame -> feature point
            base = T @ T_f @ transform(R) @ np.linalg.inv(T_f)
        frames.append(base @ Rz)
    return np.concatenate(frames, axis=0)


def _axis_angle(axis, angle) -> np.ndarray:
    x, y, z = axis / np.linalg.norm(axis)
    c, s, C = math.cos(angle), math.sin(angle), 1 - math.cos(angle)
    return np.array([[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
                     [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
                     [z * x * C - y * s, z * y * C + x * s, c + z * z * C]])


# ----------------------------------------------------------------------------------------------
# selection

def dedup(Q: np.ndarray, tol: float) -> np.ndarray:
    """Rows of Q without duplicates (equal after rounding to a grid of `tol` rad), first
    occurrence kept, order kept."""
    if len(Q) == 0:
        return Q
    _, first = np.unique(np.round(Q / tol).astype(np.int64), axis=0, return_index=True)
    return Q[np.sort(first)]


def diverse_order(Q: np.ndarray, q_home: np.ndarray, qd_max: np.ndarray):
    """Yield the indices of Q in farthest-point order (PTP-time metric max_j |dq_j| / qd_max_j),
    starting with the row nearest to q_home (lazy: stop iterating when enough are taken).

    Rows that differ only by full turns of a joint (same robot geometry) come after all distinct
    geometries: each geometry is first represented by its turn variant nearest to q_home."""
    n = len(Q)
    if n == 0:
        return
    W = Q / qd_max
    d_home = np.abs(W - q_home / qd_max).max(axis=1)
    keys = np.round(np.mod(Q + math.pi, 2 * math.pi) / 1e-5).astype(np.int64)
    _, group = np.unique(keys, axis=0, return_inverse=True)
    group = group.ravel()
    rep = np.zeros(n, dtype=bool)
    for g in np.unique(group):
        members = np.flatnonzero(group == g)
        rep[members[np.argmin(d_home[members])]] = True
    for pool in (np.flatnonzero(rep), np.flatnonzero(~rep)):
        if len(pool) == 0:
            continue
        P = W[pool]
        first = int(np.argmin(d_home[pool]))
        yield int(pool[first])
        dmin = np.abs(P - P[first]).max(axis=1)
        dmin[first] = -1.0
        for _ in range(len(pool) - 1):
            i = int(np.argmax(dmin))
            yield int(pool[i])
            dmin = np.minimum(dmin, np.abs(P - P[i]).max(axis=1))
            dmin[i] = -1.0


def _limit_violation(Q: np.ndarray, q_min: np.ndarray, q_max: np.ndarray) -> np.ndarray:
    """(n,) rad beyond the nearest joint limit (max over joints), with 2*pi shifts allowed."""
    best = np.full(Q.shape, np.inf)
    for k in (-2, -1, 0, 1, 2):
        A = Q + 2 * math.pi * k
        v = np.maximum(q_min - A, 0) + np.maximum(A - q_max, 0)
        best = np.minimum(best, v)
    return best.max(axis=1)


# ----------------------------------------------------------------------------------------------
# the stage

def plan_tasks(station: Station, models: dict | None = None, *, seed: int = 0,
               max_configs: int = DEFAULT_MAX_CONFIGS, dedup_tol: float = 1e-3,
               self_clearance: float = DEFAULT_SELF_CLEARANCE, margin: float = DEFAULT_MARGIN,
               world=None, raise_unreachable: bool = True) -> TaskPlan:
    """Configurations per (task, robot) for the station (see the module docstring).

    models: robot name -> RobotModel (default: `build_robot_model` for each robot); world: a
    CollisionWorld over those models (default: built here). A configuration is kept when its
    distance to the environment is >= clearance_robot_env + margin and its non-adjacent links are
    >= self_clearance apart (m): the margin lets the certified motion checks of later stages
    (tolerance 1 mm) start and end at it. Raises UnreachableError listing the tasks that no robot
    can perform and why (unless raise_unreachable=False).
    """
    if max_configs < 1:
        raise ValueError(f"max_configs must be >= 1 (got {max_configs})")
    start = time.perf_counter()
    from robocell.kinematics import build_robot_model
    if models is None:
        models = {r.name: build_robot_model(r) for r in station.robots}
    if world is None:
        from robocell.geometry import CollisionWorld
        world = CollisionWorld(station, models)
    data = world.create_data()
    clearance = required_env_clearance(station.requirements, margin)
    tasks = station.tasks
    robots = station.robot_names
    reachable = np.zeros((len(tasks), len(robots)), dtype=bool)
    configs, clear, misses, num_cand = {}, {}, {}, {}
    frames = [task_frames(t) for t in tasks]
    n_ik = n_coll = 0
    with stage(f"task planning {station.name}", total=len(tasks) * len(robots)) as advance:
        for j, setup in enumerate(station.robots):
            model = models[setup.name]
            for i, task in enumerate(tasks):
                advance()
                key = (task.name, setup.name)
                if setup.name not in station.allowed(task):
                    misses[key] = Miss("not_allowed", 0.0,
                                       f"{setup.name} is not in allowed_robots of {task.name}")
                    continue
                miss = wrist_miss(model, frames[i])
                ok = np.ones(len(frames[i]), bool) if miss is None else miss <= 1e-6
                sols = [model.ik(T) for T in frames[i][ok]]
                n_ik += len(sols)
                sols = [s for s in sols if len(s)]
                if not sols:
                    misses[key] = _diagnose_ik(task, frames[i], model, miss)
                    continue
                Q = dedup(np.concatenate(sols, axis=0), dedup_tol)
                num_cand[key] = len(Q)
                kept, kept_d = [], []
                best_margin, best_env, best_self, best_q = -np.inf, -np.inf, -np.inf, None
                seen = {}   # geometry repeats for joint values 2*pi apart: check it once
                for idx in diverse_order(Q, setup.q_home, setup.qd_max):
                    q = Q[idx]
                    gkey = tuple(np.round(np.mod(q + math.pi, 2 * math.pi), 5))
                    if gkey in seen:
                        d_self, d_env = seen[gkey]
                    else:
                        n_coll += 1
                        d_self = world.self_distance(setup.name, q, data)
                        d_env = world.env_distance(setup.name, q, data, upto=np.inf)
                        seen[gkey] = d_self, d_env
                    if d_self >= self_clearance and d_env >= clearance:
                        kept.append(q)
                        kept_d.append(d_env)
                        if len(kept) == max_configs:
                            break
                    else:
                        worst = min(d_env - clearance, d_self - self_clearance)
                        if worst > best_margin:
                            best_margin, best_env, best_self, best_q = worst, d_env, d_self, q
                if kept:
                    reachable[i, j] = True
                    configs[key] = np.array(kept)
                    clear[key] = np.array(kept_d)
                else:
                    if best_env - clearance <= best_self - self_clearance:
                        _, link, shape = world.env_closest(setup.name, best_q, data)
                        near = f"{link} {best_env:.4f} m from shape '{shape}'" if shape else \
                            f"environment distance {best_env:.4f} m"
                        what = f"{near} (required {clearance:.4f} m)"
                    else:
                        what = f"self distance {best_self:.4f} m (required {self_clearance:.4f} m)"
                    misses[key] = Miss("collision", float(-best_margin),
                                       f"all {len(Q)} configurations within the joint limits "
                                       f"collide; the best has {what}")
    plan = TaskPlan(station=station.name, tasks=station.task_names, robots=robots,
                    reachable=reachable, configs=configs, clearance=clear, misses=misses,
                    num_candidates=num_cand, max_configs=max_configs, seed=seed,
                    seconds=time.perf_counter() - start, num_ik_calls=n_ik,
                    num_collision_checks=n_coll,
                    stats={"frames_per_task": [len(f) for f in frames]})
    if raise_unreachable:
        none = [i for i in range(len(tasks)) if not reachable[i].any()]
        if none:
            raise UnreachableError(unreachable_message(plan, none))
    return plan


_REASON_RANK = {"collision": 0, "joint_limits": 1, "out_of_reach": 2, "not_allowed": 3}
UNREACHABLE_SHOWN = 3


def closest_robot(plan: TaskPlan, task: str) -> tuple[str, "Miss"] | None:
    """The robot that came closest to a task no robot reaches: a collision beats a joint limit
    beats out of reach; then the smaller miss."""
    best = None
    for r in plan.robots:
        m = plan.misses.get((task, r))
        if m is None or m.reason == "not_allowed":
            continue
        k = (_REASON_RANK[m.reason], m.value)
        if best is None or k < best[0]:
            best = (k, r, m)
    return None if best is None else (best[1], best[2])


def _miss_text(m: "Miss") -> str:
    unit = {"collision": "m of clearance missing", "joint_limits": "rad beyond a joint limit",
            "out_of_reach": "m out of reach"}.get(m.reason, "")
    return f"{m.reason.replace('_', ' ')}, {m.value:.4f} {unit}".rstrip(", ")


def unreachable_message(plan: TaskPlan, rows: list[int], *, full: bool = False) -> str:
    """One line: how many tasks no robot reaches, the first few with the closest robot and its
    miss (`full=True`: every task with the reason of every robot, as `check --verbose`)."""
    if full:
        parts = []
        for i in rows:
            t = plan.tasks[i]
            why = "; ".join(f"{r}: {plan.misses[(t, r)].reason.replace('_', ' ')} "
                            f"({plan.misses[(t, r)].detail})" for r in plan.robots)
            parts.append(f"{t} [{why}]")
        return (f"{len(rows)} task(s) of {plan.station} reachable by no robot: " + " | ".join(parts)
                + "; move the robots or the tasks, widen rot_range, or relax the clearance")
    shown = []
    for n, i in enumerate(rows[:UNREACHABLE_SHOWN]):
        t = plan.tasks[i]
        c = closest_robot(plan, t)
        if c is None:
            shown.append(f"{t} (no robot allowed)")
        else:   # the first with the closest robot's reason in full, the others in short
            shown.append(f"{t} (closest: {c[0]}, {_miss_text(c[1])}"
                         + (f": {c[1].detail})" if n == 0 else ")"))
    more = f" and {len(rows) - UNREACHABLE_SHOWN} more" if len(rows) > UNREACHABLE_SHOWN else ""
    return (f"{len(rows)} task(s) of {plan.station} reachable by no robot: " + ", ".join(shown)
            + more + "; move the robots or the tasks, widen rot_range, or relax the clearance "
            "(`robocell check --verbose` lists every task and robot)")


def wrist_miss(model, frames: np.ndarray) -> np.ndarray | None:
    """(m,) how far (m) the wrist centre of each TCP frame lies outside the reachable shell of an
    OPW robot (0 when inside; joint limits ignored), or None if the model is not an OPW arm.

    Wrist centre C = flange position - c4 * flange z (base frame); it is reachable iff its distance
    s to the shoulder (J2 axis, in front of or behind J1) satisfies |c2 - L3| <= s <= c2 + L3 with
    L3 = |(a2, c3)| (Brandstoetter et al. 2014)."""
    p = getattr(model, "opw", None)
    if p is None:
        return None
    T_bf = np.linalg.inv(model.T_world_base) @ frames @ np.linalg.inv(model.T_flange_tcp)
    C = T_bf[:, :3, 3] - p.c4 * T_bf[:, :3, 2]
    rho2 = C[:, 0] ** 2 + C[:, 1] ** 2 - p.b ** 2
    rho = np.sqrt(np.maximum(rho2, 0.0))
    L3 = math.hypot(p.a2, p.c3)
    lo, hi = abs(p.c2 - L3), p.c2 + L3
    miss = np.full(len(frames), np.inf)
    for sign in (-1.0, 1.0):
        s_ = np.hypot(rho + sign * p.a1, C[:, 2] - p.c1)
        miss = np.minimum(miss, np.maximum(np.maximum(s_ - hi, lo - s_), 0.0))
    return np.where(rho2 < 0, np.maximum(miss, np.sqrt(-np.minimum(rho2, 0))), miss)


def _diagnose_ik(task: Task, frames: np.ndarray, model, miss: np.ndarray | None = None) -> Miss:
    """Why IK found nothing within limits: analytic branches outside the limits, or none at all."""
    if miss is None:
        miss = wrist_miss(model, frames)
    base = np.linalg.norm(task.position - model.T_world_base[:3, 3])
    if miss is not None and miss.min() > 1e-9:
        return Miss("out_of_reach", float(miss.min()),
                    f"the wrist centre is at least {miss.min():.3f} m outside the arm's reach for "
                    f"all {len(frames)} tool frames (target {base:.3f} m from the base)")
    T_base_world = np.linalg.inv(model.T_world_base)
    T_tcp_flange = np.linalg.inv(model.T_flange_tcp)
    sols = [model.ik_branches(T_base_world @ T @ T_tcp_flange) for T in frames]
    sols = [s for s in sols if len(s)]
    if sols:
        Q = np.concatenate(sols, axis=0)
        v = _limit_violation(Q, model.q_min, model.q_max)
        k = int(np.argmin(v))
        viol = np.maximum(model.q_min - Q[k], 0) + np.maximum(Q[k] - model.q_max, 0)
        joint = int(np.argmax(viol)) + 1
        return Miss("joint_limits", float(v[k]),
                    f"{len(Q)} IK solutions, all outside the joint limits; the nearest is "
                    f"{math.degrees(v[k]):.1f} deg beyond the limit of joint {joint}")
    return Miss("out_of_reach", 0.0,
                f"no IK solution for any of {len(frames)} tool frames (target {base:.3f} m from "
                f"the base; at the boundary of the workspace)")
