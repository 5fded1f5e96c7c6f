"""Benchmark: `robocell optimize` and `robocell verify` on every station of the generated corpus.

Each corpus station (robocell.testing.corpus: fixed seeds) is written as a station file and run
through the command line exactly as a user would: `robocell optimize FILE --out DIR` with the
default time limit, then `robocell verify FILE DIR/plan.json`. Recorded per station: robots, tasks,
cycle time, lower bound, % above the bound ((cycle - bound) / bound), baseline, zones,
synchronization points, wall time, verify, exit status. A run that ends with exit 1 must name the
cause; the benchmark confirms a named missing motion independently (OMPL again with a longer
time and other seeds) and a named home-blocking task (distances of the task's configurations to
the other robots' homes, recomputed). Rows are written after every station, so an interrupted run
keeps what it measured.

    python benchmarks/stations/run.py [--names a,b] [--group small|large|all] [--time-limit 120]
        [--seed 0] [--work /tmp/robocell-bench-stations] [--out benchmarks/results/stations.md]
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent / "results"


def code_commit() -> str:
    """The commit of the robocell source that runs (its git checkout), for the table."""
    import robocell
    src = Path(robocell.__file__).resolve().parent
    try:
        out = subprocess.run(["git", "-C", str(src), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "-C", str(src), "status", "--porcelain", "--", "."],
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return out.stdout.strip() + ("+" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "?"


def robocell_cmd() -> list[str]:
    return [sys.executable, "-m", "robocell.cli"]


def run_station(name: str, doc: dict, work: Path, time_limit: float, seed: int) -> dict:
    import yaml
    work.mkdir(parents=True, exist_ok=True)
    station_file = work / f"{name}.yaml"
    station_file.write_text(yaml.safe_dump(doc, sort_keys=False))
    out = work / name
    row = {"name": name, "robots": len(doc["robots"]), "tasks": len(doc["tasks"]),
           "commit": code_commit()}
    t0 = time.perf_counter()
    cmd = robocell_cmd() + ["optimize", str(station_file), "--out", str(out),
                            "--time-limit", f"{time_limit:g}", "--seed", str(seed)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    row["wall"] = round(time.perf_counter() - t0, 1)
    row["load"] = round(os.getloadavg()[0], 1)     # other work on the machine inflates wall
    row["exit"] = proc.returncode
    if proc.returncode != 0:
        lines = [ln for ln in proc.stderr.splitlines() if "robocell: error" in ln or "Error" in ln]
        row["message"] = (lines[-1] if lines else proc.stderr.strip()[-400:])[:600]
        if proc.returncode == 1:
            row["confirmed"] = confirm_cause(station_file, row["message"], out / "diagnosis.json")
        return row
    plan = json.loads((out / "plan.json").read_text())
    ct, lb = plan["cycle_time"], plan.get("lower_bound")
    base = (plan.get("baseline") or {}).get("cycle_time")
    row.update(cycle=ct, bound=lb, above=plan.get("above_lower_bound"), baseline=base,
               zones=plan["counts"]["zones"], sync_points=plan["counts"]["sync_points"],
               limits_hit=plan.get("limits_hit", []))
    v = subprocess.run(robocell_cmd() + ["verify", str(station_file), str(out / "plan.json")],
                       capture_output=True, text=True)
    row["verify"] = "pass" if v.returncode == 0 else f"FAIL ({v.returncode})"
    if v.returncode != 0:
        row["verify_message"] = v.stderr.strip()[:600]
    return row


def confirm_cause(station_file: Path, message: str, diagnosis: Path | None = None) -> str:
    """An independent look at the cause an exit-1 message names: 'yes', 'no' or 'unchecked'.
    Infeasible coordination cores (diagnosis.json) are solved again with CP-SAT, not the branch
    and bound that found them."""
    import numpy as np
    from robocell.geometry import CollisionWorld
    from robocell.kinematics import build_robot_model
    from robocell.station import load_station
    from robocell.taskplan import plan_tasks
    st = load_station(str(station_file))
    models = {r.name: build_robot_model(r) for r in st.robots}
    world = CollisionWorld(st, models)
    plan = plan_tasks(st, models, world=world, raise_unreachable=False)
    data = world.create_data()
    checked = []
    if diagnosis is not None and diagnosis.exists():
        from robocell.coordination import problem_from_json, solve_coordination
        from robocell.result import Status
        for core in json.loads(diagnosis.read_text()).get("infeasible_cores", []):
            res = solve_coordination(problem_from_json(core["problem"]), method="cpsat",
                                     time_limit=60)
            checked.append(res.status == Status.INFEASIBLE)
    m = re.search(r"reachable by no robot: (.*)", message)
    if m:       # the named tasks: no configuration of any robot in the task plan
        for task in re.findall(r"\b(\w+) \[", m.group(1)):
            if task in st.task_names:
                checked.append(not any(len(plan.configs_for(task, r)) for r in st.robot_names))
    for task in re.findall(r"task (\w+): every configuration", message):
        c = st.requirements.clearance_robot_robot
        ok = all(min((world.pair_distance(r, q, o.name, o.q_home, data)
                      for o in st.robots if o.name != r), default=np.inf) < c
                 for r in st.robot_names for q in plan.configs_for(task, r))
        checked.append(ok)
    for robot, a, b in re.findall(r"robot (\w+) has no collision-free motion between "
                                  r"(task \w+|the home of \w+) and (task \w+|the home of \w+)",
                                  message):
        from robocell.errors import NoPathError
        from robocell.motion import plan_motion

        def qs(stop):
            if stop.startswith("the home"):
                return [np.asarray(st.robot(robot).q_home)]
            return list(plan.configs_for(stop.split()[1], robot))
        found = False
        for q0 in qs(a)[:2]:
            for q1 in qs(b)[:2]:
                try:
                    plan_motion(world, robot, q0, q1, seed=12345, time_limit=30.0)
                    found = True
                except NoPathError:
                    pass
        checked.append(not found)
    if not checked:
        return "unchecked"
    return "yes" if all(checked) else "no"


def fmt(x, nd=2):
    return "–" if x is None else f"{x:.{nd}f}"


def write_table(rows: list[dict], path: Path, args) -> None:
    head = ("| station | robots | tasks | cycle s | bound s | above bound | baseline s | zones | "
            "sync | wall s | load | verify | exit | commit |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n")
    body = ""
    for r in rows:
        above = "–" if r.get("above") is None else f"{100 * r['above']:.1f} %"
        verify = r.get("verify", "–")
        if r["exit"] != 0:
            verify = f"– ({r.get('message', '')[:160]}; cause confirmed: {r.get('confirmed', '–')})"
        body += (f"| {r['name']} | {r['robots']} | {r['tasks']} | {fmt(r.get('cycle'))} | "
                 f"{fmt(r.get('bound'))} | {above} | {fmt(r.get('baseline'))} | "
                 f"{r.get('zones', '–')} | {r.get('sync_points', '–')} | {r['wall']:.0f} | "
                 f"{r.get('load', '–')} | {verify} | {r['exit']} | {r.get('commit', '?')} |\n")

    def stats(group):
        vals = sorted(r["above"] for r in group if r.get("above") is not None)
        if not vals:
            return "no plans"
        med = vals[len(vals) // 2] if len(vals) % 2 else 0.5 * (vals[len(vals) // 2 - 1] + vals[len(vals) // 2])
        return (f"{len(vals)} plans of {len(group)}; above the bound: median {100 * med:.1f} %, "
                f"worst {100 * vals[-1]:.1f} %; wall max {max(r['wall'] for r in group):.0f} s")
    small = [r for r in rows if r["robots"] <= 4]
    large = [r for r in rows if r["robots"] > 4]
    text = (f"# Station corpus: optimize + verify\n\n"
            f"Measured {datetime.date.today()} on {platform.machine()} with {os.cpu_count()} cores, "
            f"`--time-limit {args.time_limit:g} --seed {args.seed}` "
            f"(`python benchmarks/stations/run.py`). Above bound = (cycle − bound) / bound; "
            f"load = the machine's 1-minute load average when the run ended (2 cores: above 2, "
            f"other work shared the machine and the wall time is inflated).\n\n"
            f"- 2–4 robots: {stats(small) if small else 'not run'}\n"
            f"- 6–10 robots: {stats(large) if large else 'not run'}\n\n" + head + body)
    path.write_text(text)
    path.with_suffix(".json").write_text(json.dumps(rows, indent=1))


def main(argv=None) -> int:
    from robocell.testing.corpus import CORPUS, corpus_station
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--names", default=None, help="comma-separated corpus names (default: all)")
    ap.add_argument("--group", choices=("small", "large", "all"), default="all")
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--work", default="/tmp/robocell-bench-stations")
    ap.add_argument("--out", default=str(RESULTS / "stations.md"))
    ap.add_argument("--append", action="store_true", help="keep the rows already in the .json")
    args = ap.parse_args(argv)
    entries = list(CORPUS)             # (name, robots, tasks, seed)
    if args.names:
        wanted = args.names.split(",")
        entries = [e for e in entries if e[0] in wanted]
    elif args.group != "all":
        entries = [e for e in entries if (e[1] <= 4) == (args.group == "small")]
    out = Path(args.out)
    rows = json.loads(out.with_suffix(".json").read_text()) if args.append and \
        out.with_suffix(".json").exists() else []
    done = {r["name"] for r in rows}
    for name, *_ in entries:
        if name in done:
            continue
        row = run_station(name, corpus_station(name), Path(args.work), args.time_limit, args.seed)
        rows.append(row)
        print(json.dumps(row), flush=True)
        write_table(rows, out, args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
