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


MAX_RUNS = 100_000


def _fraction(text: str) -> float:
    import argparse
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0 <= x < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: give a fraction from 0 to below 1")
    return x


def _common(p):
    from robocell.cli import int_range_arg, seconds_arg, seed_arg
    p.add_argument("--time-limit", type=seconds_arg, default=120.0, metavar="S",
                   help="seconds for the optimization stages, > 0 (default 120)")
    p.add_argument("--seed", type=seed_arg, default=0, help="random seed, 0 .. 2**32-1 (default 0)")
    p.add_argument("--runs", type=int_range_arg(1, MAX_RUNS, "a number of runs"), default=1000,
                   help=f"perturbed runs of the robustness study, 1 .. {MAX_RUNS} (default 1000)")
    p.add_argument("--perturbation", type=_fraction, default=0.1,
                   help="relative motion-time variation of the robustness study (default 0.1)")
    p.add_argument("--force", action="store_true",
                   help="replace an --out folder even if it holds files robocell did not write")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--strategy", default="coordinate", metavar="NAME",
                   help="global strategy (default coordinate; an unknown name lists the choices)")


def _optimize(args) -> int:
    from robocell.pipeline.run import run_optimize, terminate_as_interrupt
    from robocell.progress import quiet
    from robocell.station import load_station
    with terminate_as_interrupt(), quiet(args.quiet):
        from robocell.pipeline.strategies import get_strategy
        get_strategy(args.strategy)          # an unknown name: exit 2 before any work
        station = load_station(args.station)
        out = run_optimize(station, Path(args.out), time_limit=args.time_limit, seed=args.seed,
                           runs=args.runs, perturbation=args.perturbation, force=args.force,
                           strategy=args.strategy)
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
