"""Why a station has no plan, in the station's own names (tasks, robots, shapes), with a fix.

`robocell check` prints these findings as warnings before any optimization; `optimize` uses them
when no candidate could be planned and coordinated, so that "no plan" names the tasks, the robots
and the cause instead of a solver's status:

- home_blocking: tasks whose every configuration, for every robot that reaches the task, comes
  closer than the robot-robot clearance to another robot standing at its home. Robots start and
  end their cycle at home, so such a task can only be done while that other robot is away.
- no_plan_message: the explanation of an `optimize` run that found no plan (exit 1).
"""
from __future__ import annotations

from dataclasses import dataclass

from robocell.errors import RobocellError


class NoPlanError(RobocellError):
    """The station has no collision-free plan that robocell could find: a finding (exit 1), not a
    crash; the message names the tasks, robots and cause, and what would fix it."""

    exit_code = 1

    def __init__(self, message: str, *, tried: list | None = None, blocks: list | None = None,
                 cores: list | None = None):
        super().__init__(message)
        self.tried, self.blocks, self.cores = tried or [], blocks or [], cores or []

    def to_json(self) -> dict:
        """diagnosis.json: the message, every candidate's failure, the infeasible cores as
        coordination problems (`robocell solve coordination` reads them) and the tasks that
        block a home."""
        return {"message": str(self), "candidates": self.tried,
                "infeasible_cores": self.cores,
                "home_blocking": [{"task": b.task, "by": {r: sorted(o) for r, o in b.by.items()}}
                                  for b in self.blocks]}


@dataclass(frozen=True)
class HomeBlock:
    """Task `task`: every configuration of every robot in `by` (robot -> the robots whose homes
    it hits) collides with another robot at its home."""
    task: str
    by: dict

    def message(self) -> str:
        parts = [f"{r} collides with {', '.join(sorted(o))} standing at home"
                 for r, o in sorted(self.by.items())]
        homes = sorted({o for os in self.by.values() for o in os})
        return (f"task {self.task}: every configuration of every robot that reaches it blocks "
                f"another robot's home ({'; '.join(parts)}); it can only be done while "
                f"{', '.join(homes)} {'is' if len(homes) == 1 else 'are'} away: move "
                f"{'that home' if len(homes) == 1 else 'those homes'} or allow another robot")


def home_blocking(station, world, taskplan) -> list[HomeBlock]:
    """Tasks no robot can do without blocking another robot's home (certified distances of the
    task configurations against every other robot at its home)."""
    clearance = station.requirements.clearance_robot_robot
    data = world.create_data()
    out = []
    for task in station.tasks:
        by = {}
        free = False
        for r in station.robot_names:
            Q = taskplan.configs_for(task.name, r)
            if len(Q) == 0:
                continue
            hit_all: set = set()
            for q in Q:
                hits = {o.name for o in station.robots if o.name != r and
                        world.pair_distance(r, q, o.name, o.q_home, data) < clearance}
                if not hits:
                    free = True
                    break
                hit_all |= hits
            if free:
                break
            by[r] = hit_all
        if not free and by:
            out.append(HomeBlock(task.name, by))
    return out


def precedence_problems(station, taskplan) -> list[str]:
    """same_robot flags that no assignment can keep, given which robots reach which tasks: a
    same-robot pair that no one robot reaches both of, a different-robot pair that only one and
    the same robot reaches."""
    out = []
    for p in station.precedences:
        if p.same_robot is None:
            continue
        ra, rb = set(taskplan.robots_for(p.before)), set(taskplan.robots_for(p.after))
        if not ra or not rb:
            continue                    # reported as unreachable tasks
        if p.same_robot and not ra & rb:
            out.append(f"precedence {p.before} -> {p.after} asks for the same robot, but no robot "
                       f"reaches both ({p.before}: {', '.join(sorted(ra))}; {p.after}: "
                       f"{', '.join(sorted(rb))}): set same_robot to null or allow a common robot")
        if p.same_robot is False and len(ra | rb) == 1:
            out.append(f"precedence {p.before} -> {p.after} asks for different robots, but only "
                       f"{next(iter(ra))} reaches them: set same_robot to null or allow "
                       f"another robot")
    return out


def no_plan_message(tried: list[dict], blocks: list[HomeBlock], *, max_items: int = 5) -> str:
    """One explanation of a run without a plan, from the candidates' failures (the `tried`
    entries of optimize: {"candidate", "error", and for a missing motion "arc": {"robot",
    "from_task", "to_task", "detail"}}) and the home-blocking findings."""
    causes = []
    if not tried:
        causes.append("no candidate assignment was found: the routing's assignment breaks a "
                      "same_robot precedence and could not be repaired, and balancing with the "
                      "precedences and the partitioning conflicts found none within its limits "
                      "(check the same_robot flags against which robots reach the tasks)")
    arcs = {}
    for t in tried:
        arc = t.get("arc")
        if arc is not None:
            arcs[(arc["robot"], arc["from_task"], arc["to_task"])] = arc
    for arc in list(arcs.values())[:max_items]:
        r = arc["robot"]
        a = f"task {arc['from_task']}" if arc["from_task"] else f"the home of {r}"
        b = f"task {arc['to_task']}" if arc["to_task"] else f"the home of {r}"
        task = arc["from_task"] or arc["to_task"]
        causes.append(f"robot {r} has no collision-free motion between {a} and {b} "
                      f"({arc['detail']}): allow another robot for task {task}, "
                      f"or give it other configurations (rot_range_deg, approach)")
    if len(arcs) > max_items:
        causes.append(f"{len(arcs) - max_items} more such motions")
    cycles = []
    for t in tried:
        e = t.get("error", "")
        if "no schedule keeps these together" in e and e not in cycles:
            cycles.append(e)
    for e in cycles[:2]:
        causes.append(e.replace("coordination found no schedule: ", "in one assignment, "))
    for b in blocks[:max_items]:
        causes.append(b.message())
    if len(blocks) > max_items:
        causes.append(f"{len(blocks) - max_items} more tasks that block a home "
                      "(robocell check lists them)")
    if not causes:
        causes = [f"{t['candidate']}: {t['error']}" for t in tried if t.get("error")][:max_items]
        causes = causes or ["no candidate was tried"]
    more = f"; and {len(causes) - max_items} more causes" if len(causes) > max_items else ""
    return (f"no collision-free plan found ({len(tried)} candidate assignments tried): "
            + "; ".join(causes[:max_items]) + more)
