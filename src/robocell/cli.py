"""The `robocell` command: thin subcommands over the public functions.

Each package contributes its subcommands from its own `cli.py` module:
    register(commands)      adds top-level commands (check, taskplan, optimize, ...)
    register_solve(problems) adds problem types to `robocell solve` (tsp, gtsp, rcmax, ...)
A handler is stored with `parser.set_defaults(func=handler)`; it receives the parsed args
and returns the exit code. User mistakes raise StationError (exit 2, one line, no traceback).
"""
from __future__ import annotations

import argparse
import importlib
import json
import sys

from robocell.errors import RobocellError

# Modules that contribute subcommands, in the order they appear in --help.
COMMAND_MODULES = [
    "robocell.station.cli",       # stations, robots, check
    "robocell.taskplan.cli",      # taskplan
    "robocell.pipeline.cli",      # optimize, demo, verify
    "robocell.export.cli",        # programs, simulate
    "robocell.report.cli",        # report
    "robocell.viewer.cli",        # view
    "robocell.testing.cli",       # generate-station
]
SOLVE_MODULES = [
    "robocell.sequencing.cli",    # tsp, atsp, gtsp, sop
    "robocell.balancing.cli",     # rcmax, mtsp, routing
    "robocell.coordination.cli",  # coordination
]


def _load(name: str):
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name == name:  # this part of robocell is not built yet
            return None
        raise


MAX_SEED = 2**32 - 1
MAX_TIME_LIMIT = 1e6     # s (11.6 days): a finite cap, so that no run is unbounded


def seconds_arg(text: str) -> float:
    """argparse type of --time-limit: finite seconds > 0 (inf, nan, 0 and negatives refused)."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not (0 < x <= MAX_TIME_LIMIT):     # also false for nan
        raise argparse.ArgumentTypeError(f"{text!r}: give finite seconds > 0 (at most "
                                         f"{MAX_TIME_LIMIT:.0e})")
    return x


def seed_arg(text: str) -> int:
    """argparse type of --seed: an integer 0 .. 2**32 - 1."""
    try:
        x = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 0 <= x <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"{text!r}: give a seed from 0 to {MAX_SEED}")
    return x


def int_range_arg(lo: int, hi: int, what: str = "value"):
    """argparse type: an integer lo .. hi."""
    def parse(text: str) -> int:
        try:
            x = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if not lo <= x <= hi:
            raise argparse.ArgumentTypeError(f"{text!r}: give {what} from {lo} to {hi}")
        return x
    parse.__name__ = what.replace(" ", "_")
    return parse


def add_solver_options(p: argparse.ArgumentParser, *, default_method: str | None = None) -> None:
    """The options every `robocell solve PROBLEM` shares."""
    p.add_argument("file", help="problem file")
    p.add_argument("--time-limit", type=seconds_arg, default=30.0, metavar="S",
                   help="seconds > 0 (default 30)")
    p.add_argument("--seed", type=seed_arg, default=0, help="random seed (default 0)")
    p.add_argument("--method", default=default_method, help="solver method name")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def print_result(result, as_json: bool) -> int:
    """Print a SolveResult as JSON or as a summary line; exit 0 when a solution exists."""
    if as_json:
        print(json.dumps(result.to_json()))
    else:
        print(result.summary())
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="robocell",
        description="Plan and optimize multi-robot industrial cells.",
    )
    from robocell import __version__
    parser.add_argument("--version", action="version", version=f"robocell {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        mod = _load(name)
        if mod is not None:
            mod.register(commands)
    solve = commands.add_parser("solve", help="solve a plain optimization problem from a file")
    problems = solve.add_subparsers(dest="problem", metavar="PROBLEM")
    for name in SOLVE_MODULES:
        mod = _load(name)
        if mod is not None:
            mod.register_solve(problems)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    try:
        return int(func(args) or 0)
    except RobocellError as exc:
        print(f"robocell: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("robocell: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
