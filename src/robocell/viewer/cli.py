"""`robocell view DIR`: replay DIR/plan.json in 3D in the browser (viser on 127.0.0.1)."""
from __future__ import annotations

import sys


def register(commands) -> None:
    p = commands.add_parser("view", help="replay a plan in 3D in the browser (needs viser)",
                            description="Serve a 3D replay of DIR/plan.json on http://127.0.0.1:PORT; "
                                        "Ctrl-C stops it.")
    p.add_argument("dir", metavar="DIR", help="directory with plan.json (written by `robocell optimize`)")
    from robocell.cli import int_range_arg
    p.add_argument("--port", type=int_range_arg(1, 65535, "a port"), default=8080, help="port on 127.0.0.1 (default 8080; the next "
                                                           "free one if taken)")
    p.add_argument("--station", default=None, help="station name or file (default: the one in plan.json)")
    p.add_argument("--example", action="store_true", help="first write an example plan.json into DIR")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from robocell.report.html import read_plan, resolve_station, write_plan
    from robocell.viewer.app import _require_viser

    _require_viser()
    station = None
    if args.example:
        from robocell.report.fixture import example_plan, example_station
        station = example_station()
        write_plan(example_plan(station), args.dir)
    plan = read_plan(args.dir)
    if args.station is not None:
        from robocell.station import load_station
        station = load_station(args.station)
    station, note = resolve_station(plan, station)
    if note:
        print(f"robocell view: {note}; showing robots and volumes only", file=sys.stderr)
    from robocell.viewer.app import Viewer
    viewer = None
    try:
        viewer = Viewer(plan, station, port=args.port)
        print(f"robocell view: {viewer.url}  (Ctrl-C to stop)", flush=True)
        viewer.run()
    except KeyboardInterrupt:
        pass
    finally:
        if viewer is not None:
            viewer.stop()
    print("robocell view: stopped", file=sys.stderr)
    return 0
