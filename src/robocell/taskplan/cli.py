"""CLI: `robocell taskplan STATION [--json]` — configurations per task and robot (rad)."""
from __future__ import annotations


def register(commands) -> None:
    p = commands.add_parser("taskplan", help="configurations with which each robot performs each task")
    p.add_argument("station", help="station file (YAML/JSON) or built-in name (see `robocell stations`)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: joint vectors (rad) per task and robot")
    p.add_argument("--max-configs", type=int, default=None, metavar="K",
                   help="configurations kept per (task, robot) (default 8)")
    from robocell.cli import seed_arg
    p.add_argument("--seed", type=seed_arg, default=0, help="random seed (default 0)")
    p.set_defaults(func=cmd_taskplan)


def cmd_taskplan(args) -> int:
    import json

    from robocell.errors import StationError
    from robocell.station.io import load_station
    from robocell.taskplan import DEFAULT_MAX_CONFIGS, plan_tasks

    if args.max_configs is not None and args.max_configs < 1:
        raise StationError("must be at least 1", key="--max-configs", value=args.max_configs,
                           fix="give a positive number of configurations")
    station = load_station(args.station)
    plan = plan_tasks(station, seed=args.seed, max_configs=args.max_configs or DEFAULT_MAX_CONFIGS)
    if args.json:
        print(json.dumps(plan.to_json()))
    else:
        from robocell.station.cli import reach_table
        print(reach_table(station, plan))
        print(plan.summary())
    return 0
