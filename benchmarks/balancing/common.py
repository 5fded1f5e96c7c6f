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


def read_table(name):
    """An rcmax_bench.py table from out/NAME.md: (rows {instance: cells}, column names, the 'Run'
    header lines)."""
    rows, cols, head = {}, None, []
    for ln in (OUT / f"{name}.md").read_text().splitlines():
        if not ln.startswith("| "):
            if cols is None and ln.startswith("Run "):
                head.append(ln)
            continue
        cells = [c.strip() for c in ln.strip("|").split("|")]
        if cells[0] == "instance":
            cols = cells
            continue
        if cols and cells[0].endswith(".txt"):
            rows[cells[0]] = cells
    return rows, cols, head


def parse_cell(v):
    """A method's cell ("505" or "504 P"): (makespan, proven); (None, False) when not run."""
    return (float(v.split()[0]), v.endswith("P")) if v not in ("-", "") else (None, False)
