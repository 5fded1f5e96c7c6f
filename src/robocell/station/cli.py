"""CLI: `robocell stations`, `robocell robots`, `robocell check STATION`.

Heavy modules (pydantic, pinocchio, coal) are imported inside the handlers.
"""
from __future__ import annotations

import sys

REASON_CODES = {"out_of_reach": "x", "joint_limits": "L", "collision": "C", "not_allowed": "."}


def register(commands) -> None:
    p = commands.add_parser("stations", help="list the built-in stations")
    p.add_argument("--yaml", metavar="NAME", default=None,
                   help="print built-in station NAME as a station file (a starting point)")
    p.set_defaults(func=cmd_stations)

    p = commands.add_parser("robots", help="list the robot catalog")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_robots)

    p = commands.add_parser("check", help="validate a station and show which robots reach each task")
    p.add_argument("station", help="station file (YAML/JSON) or built-in name (see `robocell stations`)")
    p.add_argument("--max-configs", type=int, default=None, metavar="K",
                   help="configurations kept per (task, robot) (default 8)")
    p.add_argument("--no-reach", action="store_true", help="validate only, skip task planning")
    p.add_argument("--verbose", action="store_true",
                   help="list every unreachable task with the reason of every robot")
    p.set_defaults(func=cmd_check)


def cmd_stations(args) -> int:
    from robocell.station.builtin import BUILTINS, DEFAULT_STATION
    if args.yaml is not None:
        if args.yaml not in BUILTINS:
            from robocell.errors import StationError
            raise StationError("no such built-in station", key="--yaml", value=args.yaml,
                               fix="use one of: " + ", ".join(BUILTINS))
        import yaml
        from robocell.station.builtin import builtin_document
        print(f"# built-in station {args.yaml} (robocell stations --yaml {args.yaml}); "
              "see docs/station.md")
        print(yaml.safe_dump(builtin_document(args.yaml), sort_keys=False,
                             default_flow_style=None, width=100), end="")
        return 0
    width = max(len(n) for n in BUILTINS)
    for name, (_, line) in BUILTINS.items():
        mark = " *" if name == DEFAULT_STATION else "  "
        print(f"{name:<{width}}{mark} {line}")
    print("(* = default)")
    return 0


def cmd_robots(args) -> int:
    from robocell.robots import catalog
    specs = catalog.load_catalog()
    if args.json:
        import json
        print(json.dumps([{"name": s.name, "vendor": s.vendor, "label": s.label,
                           "reach": round(float(s.reach), 4), "status": s.status,
                           "source": s.source} for s in specs.values()]))
        return 0
    wn = max(len(n) for n in specs)
    wl = max(len(s.label) for s in specs.values())
    print(f"{'name':<{wn}}  {'robot':<{wl}}  reach_m  status of the OPW source")
    for s in specs.values():
        print(f"{s.name:<{wn}}  {s.label:<{wl}}  {s.reach:7.3f}  {s.status}")
    return 0


def describe(station) -> str:
    """One paragraph: what the station holds."""
    n_env = len(station.environment)
    models = ", ".join(f"{r.name}={r.model}" for r in station.robots)
    times = [t.time_for(r) for t in station.tasks for r in station.allowed(t)]
    return (f"station {station.name}: {len(station.robots)} robots ({models}), {n_env} environment "
            f"shapes, {len(station.tasks)} tasks (process time {min(times):.2f}-{max(times):.2f} s), "
            f"{len(station.precedences)} precedences; clearance robot-env "
            f"{station.requirements.clearance_robot_env} m, robot-robot "
            f"{station.requirements.clearance_robot_robot} m")


def reach_table(station, plan) -> str:
    """Rows: tasks; columns: configurations per robot (codes for misses); last: robots."""
    robots = plan.robots
    wt = max(4, max(len(t) for t in plan.tasks))
    wr = max(3, max(len(r) for r in robots))
    lines = [f"{'task':<{wt}} " + " ".join(f"{r:>{wr}}" for r in robots) + "  robots"]
    for i, t in enumerate(plan.tasks):
        cells = []
        for r in robots:
            if (t, r) in plan.configs:
                cells.append(f"{len(plan.configs[(t, r)]):>{wr}}")
            else:
                cells.append(f"{REASON_CODES[plan.misses[(t, r)].reason]:>{wr}}")
        lines.append(f"{t:<{wt}} " + " ".join(cells) + f"  {int(plan.reachable[i].sum()):>6}")
    tot = []
    for j, r in enumerate(robots):
        n = sum(len(plan.configs[(t, r)]) for t in plan.tasks if (t, r) in plan.configs)
        tot.append(f"{r} {n} configurations for {int(plan.reachable[:, j].sum())} tasks")
    lines.append("per robot: " + "; ".join(tot))
    lines.append("codes: number = configurations kept; x out of reach, L joint limits, "
                 "C collision, . not allowed")
    return "\n".join(lines)


def home_problems(station, world) -> list[str]:
    """Clearance violations of the home configurations (environment, self, robot-robot). The
    environment clearance is the one task planning uses (`required_env_clearance`)."""
    from robocell.taskplan.plan import DEFAULT_SELF_CLEARANCE, required_env_clearance
    req = station.requirements
    env_req = required_env_clearance(req)
    out = []
    data = world.create_data()
    for r in station.robots:
        d = world.env_distance(r.name, r.q_home, data)
        if d < env_req:
            _, link, shape = world.env_closest(r.name, r.q_home, data)
            out.append(f"home of {r.name}: {link} is {d:.4f} m from shape '{shape}' "
                       f"(required {env_req:.4f} m)")
        if world.self_distance(r.name, r.q_home, data) < DEFAULT_SELF_CLEARANCE:
            out.append(f"home of {r.name} self-collides")
    robots = station.robots
    for i, a in enumerate(robots):
        for b in robots[i + 1:]:
            d = world.pair_distance(a.name, a.q_home, b.name, b.q_home, data)
            if d < req.clearance_robot_robot:
                out.append(f"homes of {a.name} and {b.name} are {d:.3f} m apart "
                           f"(required {req.clearance_robot_robot} m)")
    return out


def base_problems(station, world) -> None:
    """Raise a StationError when the base links of two robots overlap (they do not move)."""
    from robocell.errors import StationError
    data = world.create_data()
    robots = station.robots
    for i, a in enumerate(robots):
        A = world.capsules(a.name, a.q_home, data)
        for j, b in enumerate(robots[i + 1:], start=i + 1):
            B = world.capsules(b.name, b.q_home, data)
            ia, ib = A[3] == 0, B[3] == 0
            if not ia.any() or not ib.any():
                continue
            from robocell.geometry.capsules import capsule_distance_matrix
            d = float(capsule_distance_matrix(A[0][ia], A[1][ia], A[2][ia], B[0][ib], B[1][ib],
                                              B[2][ib]).min())
            if d < 0:
                raise StationError(f"the bases of robots {a.name} and {b.name} overlap by "
                                   f"{-d:.3f} m", file=station.source, key=f"robots[{j}].base",
                                   fix=f"move {b.name} (or {a.name}) apart")


def robot_problems(station, plan, world) -> list[str]:
    """Robots that lost every configuration of every task they are allowed to do, with the
    closest miss (for a collision: the link and the shape that are too close)."""
    out = []
    for j, r in enumerate(plan.robots):
        allowed = [t for t in plan.tasks if (t, r) not in plan.misses
                   or plan.misses[(t, r)].reason != "not_allowed"]
        if not allowed or plan.reachable[:, j].any():
            continue
        misses = [(t, plan.misses[(t, r)]) for t in allowed]
        coll = [(t, m) for t, m in misses if m.reason == "collision"]
        t, m = min(coll or misses, key=lambda tm: tm[1].value)
        out.append(f"robot {r} has no configuration for any of its {len(allowed)} tasks "
                   f"({len(coll)} by collision); e.g. {t}: {m.detail}")
    return out


def cmd_check(args) -> int:
    from robocell.station.io import load_station
    station = load_station(args.station)
    print(f"{args.station}: valid")
    print(describe(station))
    if args.no_reach:
        return 0
    from robocell.errors import UnreachableError
    from robocell.taskplan import DEFAULT_MAX_CONFIGS, plan_tasks
    from robocell.geometry import CollisionWorld
    from robocell.kinematics import build_robot_model
    models = {r.name: build_robot_model(r) for r in station.robots}
    world = CollisionWorld(station, models)
    base_problems(station, world)
    for line in home_problems(station, world):
        print(f"warning: {line}", file=sys.stderr)
    plan = plan_tasks(station, models, world=world,
                      max_configs=args.max_configs or DEFAULT_MAX_CONFIGS, raise_unreachable=False)
    print(reach_table(station, plan))
    print(plan.summary())
    from robocell.pipeline.diagnose import NoPlanError, home_blocking, precedence_problems
    for block in home_blocking(station, world, plan):
        print(f"warning: {block.message()}", file=sys.stderr)
    problems = precedence_problems(station, plan)
    lost = robot_problems(station, plan, world)
    for line in lost:
        print(f"error: {line}", file=sys.stderr)
    none = [i for i in range(len(plan.tasks)) if not plan.reachable[i].any()]
    if none:
        from robocell.taskplan.plan import unreachable_message
        if args.verbose:
            print(unreachable_message(plan, none, full=True), file=sys.stderr)
        raise UnreachableError(unreachable_message(plan, none))
    if lost:
        raise UnreachableError(f"{len(lost)} robot(s) without any configuration: "
                               + ", ".join(line.split()[1] for line in lost)
                               + "; move the robot or the shape named above")
    if problems:
        raise NoPlanError("no plan exists: " + "; ".join(problems))
    single = [plan.tasks[i] for i in range(len(plan.tasks)) if plan.reachable[i].sum() == 1]
    if single:
        print(f"note: {len(single)} task(s) reachable by one robot only: {', '.join(single)}",
              file=sys.stderr)
    return 0
