"""`robocell solve tsp|atsp|gtsp|sop FILE` (tour printed as node numbers as in the file)."""
from __future__ import annotations

KINDS = {
    "tsp": "symmetric TSP from a TSPLIB .tsp file",
    "atsp": "asymmetric TSP from a TSPLIB .atsp file",
    "gtsp": "generalized TSP from a GTSP-LIB .gtsp file (GTSP or AGTSP)",
    "sop": "sequential ordering from a TSPLIB / SOPLIB2006 .sop file",
}


def register_solve(problems) -> None:
    from robocell.cli import add_solver_options
    for kind, help_text in KINDS.items():
        p = problems.add_parser(kind, help=help_text,
                                description=help_text + ". Methods: auto, held_karp, cpsat, milp, "
                                            "lns, sop, ils, large. Coordinate files above "
                                            "6000 nodes are solved without a matrix (large).")
        add_solver_options(p, default_method="auto")
        p.add_argument("--iterations", type=int, default=None, metavar="N",
                       help="lns, sop, ils: stop after N iterations (same tour for a seed whatever "
                            "the machine load; the time limit stays a cap; not for large)")
        p.set_defaults(func=_handler, seq_kind=kind)


def _handler(args) -> int:
    from robocell.cli import print_result
    from robocell.errors import StationError
    from robocell.result import SolveResult
    from robocell.sequencing.formats import read_problem
    from robocell.sequencing.solve import METHODS, solve_coords, solve_gtsp

    if args.method not in METHODS:
        raise StationError("unknown method", key="--method", value=args.method,
                           fix="choose one of: " + ", ".join(sorted(METHODS)))
    if not args.time_limit > 0:
        raise StationError("time limit must be positive", key="--time-limit",
                           value=args.time_limit, fix="give seconds > 0")
    kind = args.seq_kind
    from robocell.sequencing.large import prefer_large

    def prefer_coords(n, m):          # `large` would run anyway: keep coordinates, no matrix
        return args.method in ("auto", "large") and (args.method == "large"
                                                     or prefer_large(n, m, args.time_limit))

    pf = read_problem(args.file, kind="gtsp" if kind == "gtsp" else None, allow_large=True,
                      prefer_coords=prefer_coords)
    if kind in ("tsp", "atsp") and pf.kind not in ("tsp", "atsp"):
        raise StationError(f"file is a {pf.kind.upper()} instance, not {kind.upper()}",
                           file=args.file, key="TYPE", value=pf.header.get("TYPE"),
                           fix=f"use `robocell solve {pf.kind}`")
    if kind == "sop" and pf.kind != "sop":
        raise StationError("file is not a SOP instance", file=args.file, key="TYPE",
                           value=pf.header.get("TYPE"), fix=f"use `robocell solve {pf.kind}`")
    if args.iterations is not None and args.iterations < 1:
        raise StationError("iterations must be positive", key="--iterations",
                           value=args.iterations, fix="give N >= 1")
    if not hasattr(pf.problem, "cost"):          # large.CoordProblem: no matrix
        res = solve_coords(pf.problem, method=args.method, time_limit=args.time_limit,
                           seed=args.seed, kind=kind)
    else:
        res = solve_gtsp(pf.problem, method=args.method, time_limit=args.time_limit,
                         seed=args.seed, kind=kind, iterations=args.iterations)
    tour = pf.tour_labels(res.solution.get("tour", []))
    out = SolveResult(res.problem, res.status, res.objective, res.bound, res.seconds,
                      {"tour": tour}, res.method, res.limit, res.stats)
    return print_result(out, args.json)
