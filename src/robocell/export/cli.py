"""`robocell programs PLAN --out DIR` and `robocell simulate PLAN`: programs and robustness of a
plan.json.  (Register with ``register(commands)``: add "robocell.export.cli" to
robocell.cli.COMMAND_MODULES.)"""
from __future__ import annotations

import json


def register(commands) -> None:
    p = commands.add_parser("programs", help="write robot programs (RAPID, KRL) and the PLC "
                                             "interlock table of a plan.json",
                            description="Write DIR/programs/<robot>.mod (ABB RAPID), <robot>.src "
                                        "(KUKA KRL) and interlocks.csv from PLAN (docs/programs.md).")
    p.add_argument("plan", metavar="PLAN", help="plan.json written by `robocell optimize`")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--io-base", type=int, default=1, help="number of the first signal (default 1)")
    p.add_argument("--tool", default="tool0", help="RAPID tool data name (default tool0)")
    p.set_defaults(func=_programs)

    s = commands.add_parser("simulate", help="interlock policies of a plan.json under random "
                                             "motion-time variation",
                            description="Simulate the plan's programs with each motion time "
                                        "perturbed uniformly by +-P; fixed order (the plan's "
                                        "synchronization) vs permissive FIFO (docs/sync.md).")
    s.add_argument("plan", metavar="PLAN", help="plan.json written by `robocell optimize`")
    from robocell.cli import int_range_arg, seed_arg
    s.add_argument("--runs", type=int_range_arg(1, 100_000, "a number of runs"), default=1000,
                   help="runs per policy (default 1000)")
    s.add_argument("--perturbation", type=float, default=0.1, help="P (default 0.1 = 10 %%)")
    s.add_argument("--seed", type=seed_arg, default=0, help="random seed (default 0)")
    s.add_argument("--policy", action="append", choices=["fixed_order", "fifo", "timed"],
                   help="policy to simulate (repeat; default fixed_order and fifo)")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(func=_simulate)


def _programs(args) -> int:
    from robocell.export.plan import read_plan
    from robocell.export.programs import export_programs

    plan = read_plan(args.plan)
    for path in export_programs(plan, args.out, io_base=args.io_base, tool=args.tool).values():
        print(path)
    return 0


def _simulate(args) -> int:
    from robocell.errors import StationError
    from robocell.export.plan import read_plan
    from robocell.sync import from_plan, simulate

    plan = read_plan(args.plan)
    data = from_plan(plan)
    sync = plan.get("sync", {})
    out = {}
    for policy in args.policy or ["fixed_order", "fifo"]:
        kw = {}
        if policy == "fixed_order":
            kw["sync"] = plan["sync_points"]
        if policy == "timed":
            kw["starts"] = data["starts"]
        try:
            res = simulate(data["durations"], data["zones"], policy, perturbation=args.perturbation,
                           runs=args.runs, seed=args.seed, stop_time=sync.get("stop_time", 0.0),
                           comm_time=sync.get("comm_time", 0.0), kinds=data["kinds"], **kw)
        except ValueError as exc:
            raise StationError(str(exc), file=args.plan) from None
        out[policy] = res
    if args.json:
        print(json.dumps({p: {k: v for k, v in r.to_json().items() if k != "cycle_times"}
                          for p, r in out.items()}))
    else:
        for r in out.values():
            print(r.summary())
    return 0
