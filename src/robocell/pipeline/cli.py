"""CLI: `robocell optimize`, `robocell demo`, `robocell verify`."""
from __future__ import annotations

import sys
from pathlib import Path

DEMO_DIR = "robocell-demo"


def register(commands) -> None:
    p = commands.add_parser("optimize", help="optimize a station: plan, programs, report in --out DIR")
    p.add_argument("station", help="station file or built-in name (see `robocell stations`)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    _common(p)
    p.set_defaults(func=_optimize)

    d = commands.add_parser("demo", help=f"optimize the default built-in station into ./{DEMO_DIR}/")
    d.add_argument("--out", default=DEMO_DIR, metavar="DIR", help=f"output directory (default {DEMO_DIR})")
    _common(d)
    d.set_defaults(func=_demo)

    v = commands.add_parser("verify", help="check a plan independently: clearance, tasks, limits, interlocks")
    v.add_argument("station", help="station file or built-in name")
    v.add_argument("plan", help="plan.json written by `robocell optimize`")
    v.set_defaults(func=_verify)


def _common(p):
    p.add_argument("--time-limit", type=float, default=120.0, metavar="S",
                   help="seconds for the optimization stages (default 120)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--runs", type=int, default=1000, help="perturbed runs of the robustness study")
    p.add_argument("--perturbation", type=float, default=0.1,
                   help="relative motion-time variation of the robustness study (default 0.1)")


def _optimize(args) -> int:
    from robocell.pipeline.run import run_optimize
    from robocell.station import load_station
    station = load_station(args.station)
    out = run_optimize(station, Path(args.out), time_limit=args.time_limit, seed=args.seed,
                       runs=args.runs, perturbation=args.perturbation)
    print(out.summary)
    return 0


def _demo(args) -> int:
    from robocell.station import DEFAULT_STATION
    args.station = DEFAULT_STATION
    code = _optimize(args)
    report = Path(args.out) / "report.html"
    if report.exists():
        print(f"report: {report.resolve()}")
    return code


def _verify(args) -> int:
    from robocell.pipeline.verify import verify
    from robocell.report.html import read_plan
    from robocell.station import load_station
    station = load_station(args.station)
    plan = read_plan(args.plan)
    rep = verify(station, plan)
    if rep.ok:
        print(f"verified: {args.plan} on {station.name} — clearance certified with "
              f"{rep.num_distance_queries} distance queries, tasks, precedences, limits and "
              f"interlocks hold")
        return 0
    print(f"{len(rep.violations)} violation(s) in {args.plan}:", file=sys.stderr)
    for v in rep.violations:
        print(f"  - {v}", file=sys.stderr)
    return 1
