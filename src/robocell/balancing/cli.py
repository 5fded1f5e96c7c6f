"""`robocell solve rcmax FILE`, `robocell solve mtsp FILE --robots M`, `robocell solve routing FILE.json`."""
from __future__ import annotations

RCMAX_METHODS = ["auto", "lagrangian", "milp", "cpsat", "heuristic"]
ROUTING_METHODS = ["auto", "bnb", "heuristic", "ortools"]
MTSP_METHODS = ["heuristic", "ortools"]


def register_solve(problems) -> None:
    from robocell.cli import add_solver_options
    p = problems.add_parser("rcmax", help="R||Cmax (Fanjul-Ruiz text or JSON with conflicts)",
                            description="Unrelated parallel machines, makespan. Methods: "
                            + ", ".join(RCMAX_METHODS) + ". Solution: machine of each job.")
    add_solver_options(p, default_method="auto")
    p.set_defaults(func=_rcmax)
    p = problems.add_parser("mtsp", help="min-max multiple TSP from a TSPLIB file (depot = node 1)",
                            description="Min-max mTSP. Methods: " + ", ".join(MTSP_METHODS) + ".")
    add_solver_options(p, default_method="heuristic")
    p.add_argument("--robots", type=int, required=True, metavar="M", help="number of salesmen")
    p.set_defaults(func=_mtsp)
    p = problems.add_parser("routing", help="min-max heterogeneous generalized VRP (JSON)",
                            description="Balancing + sequencing of robots. Methods: "
                            + ", ".join(ROUTING_METHODS) + ". Format: docs/balancing.md.")
    add_solver_options(p, default_method="auto")
    p.set_defaults(func=_routing)


def _check_common(args, methods):
    from robocell.errors import StationError
    if args.method not in methods:
        raise StationError("unknown method", key="--method", value=args.method,
                           fix="choose one of: " + ", ".join(methods))
    if not args.time_limit > 0:
        raise StationError("time limit must be positive", key="--time-limit",
                           value=args.time_limit, fix="give seconds > 0")


def _rcmax(args) -> int:
    from robocell.balancing.rcmax import read_rcmax, solve_rcmax
    from robocell.cli import print_result
    _check_common(args, RCMAX_METHODS)
    prob = read_rcmax(args.file)
    res = solve_rcmax(prob, method=args.method, time_limit=args.time_limit, seed=args.seed)
    return _exit(print_result(res, args.json), res)


def _exit(code: int, res) -> int:
    """0 with a solution; 1 (a real finding) when the problem is infeasible or no solution was
    found in the time limit. Input errors are exit 2 (StationError, raised before)."""
    from robocell.result import Status
    if code == 0 and (res.status in (Status.INFEASIBLE, Status.NO_SOLUTION) or not res.solution):
        return 1
    return code


def _mtsp(args) -> int:
    from robocell.balancing.mtsp import solve_mtsp
    from robocell.cli import print_result
    from robocell.errors import StationError
    from robocell.result import SolveResult
    from robocell.sequencing.formats import read_problem
    _check_common(args, MTSP_METHODS)
    if args.robots < 1:
        raise StationError("need at least one robot", key="--robots", value=args.robots, fix="use M >= 1")
    pf = read_problem(args.file)
    if pf.kind in ("gtsp", "sop") or not hasattr(pf.problem, "cost"):
        what = {"gtsp": "clusters (GTSP_SET_SECTION)", "sop": "precedences (SOP)"}.get(
            pf.kind, "no distance matrix (a coordinate file above the matrix limit)")
        raise StationError(f"mtsp would ignore the file's {what}", file=args.file, key="TYPE",
                           value=pf.header.get("TYPE"),
                           fix=f"give a TSP or ATSP file, or use `robocell solve {pf.kind}`"
                               if pf.kind in ("gtsp", "sop") else "give at most 6000 nodes")
    if args.robots > pf.problem.cost.shape[0]:
        raise StationError("more robots than nodes", key="--robots", value=args.robots,
                           fix=f"use M <= {pf.problem.cost.shape[0]}")
    res = solve_mtsp(pf.problem.cost, args.robots, time_limit=args.time_limit, seed=args.seed,
                     method=args.method)
    routes = {k: [int(pf.labels[v]) for v in r] for k, r in res.solution.get("routes", {}).items()}
    out = SolveResult(res.problem, res.status, res.objective, res.bound, res.seconds,
                      {"routes": routes, "depot": int(pf.labels[0]),
                       "lengths": res.solution.get("lengths", {})}, res.method, res.limit, res.stats)
    return _exit(print_result(out, args.json), res)


def _routing(args) -> int:
    from robocell.balancing.routing import read_routing, solve_routing
    from robocell.cli import print_result
    from robocell.errors import StationError
    _check_common(args, ROUTING_METHODS)
    prob = read_routing(args.file)
    try:
        res = solve_routing(prob, method=args.method, time_limit=args.time_limit, seed=args.seed)
    except StationError as exc:      # the input itself (e.g. precedences in a cycle)
        if exc.file is None:
            raise StationError(str(exc), file=args.file) from None
        raise
    except ValueError as exc:  # e.g. ortools with precedences
        raise StationError(str(exc), file=args.file, key="--method", value=args.method,
                           fix="choose another method") from None
    return _exit(print_result(res, args.json), res)
