"""Work limits for the pipeline's solver calls, so that a seed gives the same plan on any machine.

The heuristics inside `optimize` stop on counts (iterations, rounds, candidates), not on the
clock; exact solvers are only used where they finish with a proof. The time limits stay as caps
against runaway work: a cap that cuts a search makes the run depend on the machine's speed, so
every cut is recorded (`Budget.hits`, plan.json `stages[*].limits_hit`) and the plan says so.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# GTSP per robot (a few to a few dozen tasks): Held-Karp when the DP is small, otherwise the LNS
# with an iteration budget; the seconds are only a cap
GTSP_ITERATIONS_PER_CLUSTER = 400
GTSP_MIN_ITERATIONS = 4000
GTSP_CAP = 60.0    # (the first call on a fresh install includes compiling the LNS kernels:
                   # 20 s was cut once on a fresh clone with the tests running beside it)
def routing_rounds(num_tasks: int, num_robots: int) -> int:
    """Perturbation rounds of the routing local search: many on small stations (rounds are
    cheap there: milliseconds on 16 tasks x 3 robots), fewer on large ones (a round re-sequences
    long routes: about 0.4 s on 57 x 4); about inverse to the square of the size."""
    return int(min(4000, max(40, 2_000_000 // max(1, num_tasks * num_robots) ** 2)))
def direction_trials(num_segments: int) -> int:
    """Coordinated route variants tried by the route-direction feedback per candidate: a trial
    costs about one lazy coordination, whose work grows with the number of segments."""
    return int(min(64, max(24, 6000 // max(1, num_segments))))


DIRECTIONS_WITHIN = 1.15     # route-direction feedback for candidates within 15 % of the best
PARTITION_MARGINS = (0.05, 0.15)   # m beyond the robot-robot clearance (partitioning conflicts)
# planner efforts for a motion whose straight path collides: (OMPL planner, seconds, seed
# offset), tried in turn until one finds a path; a motion none finds is an arc of infinite cost
MOTION_EFFORTS = (("rrtconnect", 5.0, 0), ("rrtconnect", 10.0, 7919), ("prm", 10.0, 104729))
# and for a motion to or from the robot's home, one more: a configuration connected to home is
# connected to every other one (via home), so this effort is spent once per configuration
HOME_EFFORT = ("rrtconnect", 45.0, 31337)
MOTION_RESTARTS = 16        # OMPL plans per detour of the chosen programs (seeds seed..seed+15), fastest kept
REPAIR_TRIALS = 14           # route variants tried on a candidate whose coordination is infeasible
REBALANCE_TRIALS = 8         # planned-and-coordinated task moves after the candidate loop
MAX_FEEDBACK = 4             # candidates from coordination waits fed back into balancing
SOFT_SLACK = 0.1             # soft-partitioned candidates: loads <= 1.1 x the R||Cmax optimum
LP_BOUND_CAP = 60.0          # s: cap of the routing LP bound (stud-welding-4r: about 10 s)
BALANCING_NODES = 2000       # HiGHS branch-and-bound nodes for R||Cmax with conflicts
TIME_UNIT = 1e-3             # s: R||Cmax data in integer milliseconds (exact and fast proofs)


@dataclass
class Budget:
    hits: list[str] = field(default_factory=list)   # which capped searches the clock cut

    def hit(self, what: str) -> None:
        if what not in self.hits:
            self.hits.append(what)

    def gtsp(self, problem, time_limit=None, seed=0):
        """A deterministic GTSP method for solve_gtsp(method=...): returns a tour."""
        from robocell.sequencing.held_karp import held_karp
        from robocell.sequencing.lns import lns
        from robocell.sequencing.solve import held_karp_small
        if held_karp_small(problem):
            tour, _ = held_karp(problem)
            if tour is not None:
                return tour
        m = problem.num_clusters
        iters = max(GTSP_MIN_ITERATIONS, GTSP_ITERATIONS_PER_CLUSTER * m)
        tour, _, stats = lns(problem, time_limit=GTSP_CAP, seed=seed, max_iterations=iters,
                             max_stall=iters // 4)
        if stats.get("time_limit_hit"):
            self.hit("sequencing (GTSP iterations cut by the time cap)")
        return tour

    def note(self, result, what: str) -> None:
        """Record a SolveResult stopped by its time limit."""
        if result is not None and getattr(result, "limit", None) == "time":
            self.hit(what)


def to_units(x, *, floor: bool = False):
    """Seconds -> integer TIME_UNITs (floor for lower bounds, else rounded), as floats."""
    a = np.asarray(x, dtype=float) / TIME_UNIT
    out = np.floor(a + 1e-9) if floor else np.round(a)
    return np.where(np.isfinite(a), out, np.inf)
