"""`robocell solve coordination FILE.json [--method bnb|cpsat|milp|pair] [--time-limit S] [--json]`."""
from __future__ import annotations

import json
import math
import time

from robocell.errors import StationError

CHOICES = ("bnb", "cpsat", "milp", "pair")


def register_solve(problems) -> None:
    from robocell.cli import add_solver_options

    p = problems.add_parser("coordination", help="path coordination: waits that avoid zones, min makespan",
                            description="Minimize the makespan of robots on fixed paths that may only "
                                        "wait at via-points to keep out of each other's zones. File "
                                        "format: docs/coordination.md.")
    add_solver_options(p, default_method="bnb")
    p.set_defaults(func=_run)


def _clean(x):
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else x


def _warm_up(method: str) -> None:
    """Load the compiled (numba, cached) kernels before timing: `seconds` is the solve time only."""
    if method in ("bnb", "pair"):
        from .generate import random_instance
        from .problem import Zone
        from .solve import solve_coordination
        small = random_instance(3 if method == "bnb" else 2, 6, 8, near_width=0.4, num_random_zones=6)
        solve_coordination(small, method=method, time_limit=1.0)        # branches (bnb)
        z = small.zones[0]
        fixed = small.with_zones([Zone(z.a, z.a_first, z.a_last, z.b, z.b_first, z.b_last, z.a)])
        solve_coordination(fixed, method=method, time_limit=1.0)        # fixed orders


def _run(args) -> int:
    from .problem import read_problem
    from .solve import solve_coordination

    method = args.method or "bnb"
    if method not in CHOICES:
        raise StationError("unknown method", key="--method", value=method,
                           fix=f"choose one of {', '.join(CHOICES)}")
    if not (args.time_limit > 0):
        raise StationError("time limit must be positive", key="--time-limit", value=args.time_limit)
    problem = read_problem(args.file)
    if method == "pair" and problem.num_robots != 2:
        raise StationError("method 'pair' needs exactly two robots", file=args.file, key="robots",
                           value=problem.num_robots, fix="use --method bnb")
    _warm_up(method)
    t0 = time.perf_counter()
    result = solve_coordination(problem, method=method, time_limit=args.time_limit, seed=args.seed)
    seconds = time.perf_counter() - t0
    if args.json:
        out = {"problem": "coordination", "status": result.status.value,
               "objective": _clean(result.objective), "bound": _clean(result.bound),
               "seconds": seconds,
               "solution": {"starts": result.solution.get("starts", {})}}
        print(json.dumps(out))
    else:
        print(result.summary())
        for r, s in result.solution.get("starts", {}).items():
            print(f"  {r}: " + " ".join(f"{x:.3f}" for x in s))
    return 0 if result.solution else 1  # infeasible (fixed orders) or no solution in time
