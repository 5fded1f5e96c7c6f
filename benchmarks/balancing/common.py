"""Shared helpers of the balancing benchmarks."""
import argparse
import datetime
import os
import platform
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
OUT = HERE / "out"


def parser(desc, time_limit):
    p = argparse.ArgumentParser(description=desc)
    default = os.environ.get("ROBOCELL_DATA", str(REPO.parent / "shared" / "data"))
    p.add_argument("--data-dir", default=default, help=f"benchmark data (default {default})")
    p.add_argument("--time-limit", type=float, default=time_limit, help="seconds per run")
    p.add_argument("--seed", type=int, default=0)
    return p


def header(title, args):
    return (f"## {title}\n\nRun {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC on "
            f"{platform.node() or 'host'}: {os.cpu_count()} cores, 1-minute load average "
            f"{os.getloadavg()[0]:.1f} at the start (other jobs share the machine: times are noisy); "
            f"time limit {args.time_limit:g} s per run and method; seed {args.seed}; "
            f"all solvers single-threaded.\n\n")


def write(name, text):
    OUT.mkdir(exist_ok=True)
    (OUT / f"{name}.md").write_text(text)
    print(text)
