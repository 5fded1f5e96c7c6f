"""`robocell report DIR`: write DIR/report.html from DIR/plan.json."""
from __future__ import annotations


def register(commands) -> None:
    p = commands.add_parser("report", help="write the HTML report of a plan (DIR/report.html)",
                            description="Write DIR/report.html, a self-contained report of DIR/plan.json "
                                        "that opens offline.")
    p.add_argument("dir", metavar="DIR", help="directory with plan.json (written by `robocell optimize`)")
    p.add_argument("--station", default=None,
                   help="station name or file (default: the one recorded in plan.json)")
    p.add_argument("--example", action="store_true",
                   help="first write an example plan.json (3 schematic robots) into DIR")
    p.add_argument("--no-verify", action="store_true",
                   help="skip the full independent verify (the headline figures are still "
                        "recomputed); a plan that fails gets a red banner and exit code 1")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from robocell.report.html import read_plan, write_plan, write_report

    station = None
    if args.example:
        from robocell.report.fixture import example_plan, example_station
        station = example_station()
        write_plan(example_plan(station), args.dir)
    plan = read_plan(args.dir)
    if args.station is not None:
        from robocell.station import load_station
        station = load_station(args.station)
    path = write_report(plan, args.dir, station=station, verify=not (args.no_verify or args.example))
    print(path)
    if 'id="verify-failed"' in path.read_text(encoding="utf-8", errors="replace")[:200_000]:
        import sys
        print(f"robocell report: the plan fails verification; the report says so at the top "
              f"(run `robocell verify STATION {args.dir}` for the details)", file=sys.stderr)
        return 1
    return 0
