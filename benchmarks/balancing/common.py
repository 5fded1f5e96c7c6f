"""Shared helpers of the balancing benchmarks."""
import argparse
import datetime
import os
import platform
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
OUT = HERE / "out"
# when the benchmark process started (it imports this module first) and the load then
START = (datetime.datetime.now(datetime.UTC), os.getloadavg()[0])


def parser(desc, time_limit):
    p = argparse.ArgumentParser(description=desc)
    default = os.environ.get("ROBOCELL_DATA", str(REPO.parent / "shared" / "data"))
    p.add_argument("--data-dir", default=default, help=f"benchmark data (default {default})")
    p.add_argument("--time-limit", type=float, default=time_limit, help="seconds per run")
    p.add_argument("--seed", type=int, default=0)
    return p


def header(title, args):
    now = datetime.datetime.now(datetime.UTC)
    return (f"## {title}\n\nRun {START[0]:%Y-%m-%d %H:%M}-{now:%H:%M} UTC on "
            f"{platform.node() or 'host'}: {os.cpu_count()} cores, 1-minute load average "
            f"{START[1]:.1f} at the start and {os.getloadavg()[0]:.1f} at the end (other jobs share "
            f"the machine: times are noisy); time limit {args.time_limit:g} s per run and method; "
            f"seed {args.seed}; all solvers single-threaded.\n\n")


def write(name, text):
    OUT.mkdir(exist_ok=True)
    (OUT / f"{name}.md").write_text(text)
    print(text)
