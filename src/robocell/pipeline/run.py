"""`run_optimize`: optimize a station and write its outputs (plan.json, programs/, report.html).

Everything is written into a temporary folder beside DIR and moved into place at the end, so a
failed or interrupted run (Ctrl-C, SIGTERM) leaves no half-written output and no temporary folder.
Before any work, DIR's parent is checked to be writable (the temporary folder is made there
first). An existing DIR is replaced only when the run succeeds, and only when it is empty or an
earlier output folder holding nothing but what robocell wrote (listed in its `.robocell-outputs`
manifest; for older folders: plan.json, report.html, programs/); any other file in it makes the
run refuse with exit 2 unless `force=True` (`--force`). Folders are made with the usual
permissions (0777 minus the umask, like mkdir), not tempfile's 0700. A station without a plan
(NoPlanError, exit 1) is a result too: DIR then holds only `diagnosis.json` (the message, each
candidate's failure, the infeasible cores as coordination problems, the home-blocking tasks).
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from robocell.pipeline.diagnose import NoPlanError
from robocell.progress import stage
from robocell.result import above_bound


@dataclass
class RunOutput:
    out_dir: Path
    plan: dict
    summary: str


def summarize(plan: dict, out_dir: Path) -> str:
    ct = plan["cycle_time"]
    lb = plan.get("lower_bound")
    base = (plan.get("baseline") or {}).get("cycle_time")
    from robocell.export.plan import station_label
    lines = [f"station {station_label(plan)}: cycle time {ct:.2f} s ({plan['status']} coordination)"]
    if lb:
        lines.append(f"  lower bound {lb:.2f} s: the cycle is {100 * above_bound(ct, lb):.1f} % "
                     "above it")
    if base:
        lines.append(f"  baseline {base:.2f} s -> {100 * (base - ct) / base:.1f} % shorter")
    c = plan["counts"]
    lines.append(f"  {c['tasks']} tasks, {c['zones']} zones, {c['sync_points']} synchronization points")
    rob = plan.get("robustness", {}).get("policies", {})
    runs = plan.get("robustness", {}).get("runs")
    for name, r in rob.items():
        mean = r.get("stats", {}).get("mean")
        if mean is None or mean != mean:   # no run finished (all deadlocked)
            lines.append(f"  {name}: deadlocked in {r.get('deadlocks')} of {runs} runs, "
                         f"collisions {r.get('collisions')}")
            continue
        lines.append(f"  {name}: mean cycle {mean:.2f} s over {runs} runs, collisions "
                     f"{r.get('collisions')}, deadlocks {r.get('deadlocks')}")
    if plan.get("limits_hit"):
        lines.append("  not reproducible: time caps cut " + "; ".join(plan["limits_hit"]))
    lines.append(f"  written to {out_dir}/ (plan.json, programs/, report.html) in {plan['seconds']:.1f} s")
    return "\n".join(lines)


MANIFEST = ".robocell-outputs"
_OLD_OUTPUTS = {"plan.json", "report.html"}       # written before the manifest existed
_PROGRAM_SUFFIXES = {".mod", ".modx", ".prg", ".src", ".dat", ".ls", ".jbi", ".script", ".txt", ".csv"}


def write_outputs(plan: dict, out_dir: Path, station=None) -> None:
    from robocell.export.plan import write_plan
    write_plan(plan, out_dir / "plan.json")
    with stage("programs"):
        from robocell.export import export_programs
        export_programs(plan, out_dir)
    with stage("report"):
        from robocell.report import write_report
        write_report(plan, out_dir, station=station)


def _written_files(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if not p.is_dir())


def foreign_files(out_dir: Path) -> list[str]:
    """Files in an existing output folder that robocell did not write (by its manifest, or for a
    folder without one, anything but plan.json, report.html and programs/)."""
    files = _written_files(out_dir)
    manifest = out_dir / MANIFEST
    if manifest.is_file():
        try:
            ours = set(manifest.read_text().splitlines()) | {MANIFEST}
        except (OSError, UnicodeDecodeError):
            ours = {MANIFEST}
        return [f for f in files if f not in ours]
    return [f for f in files if f not in _OLD_OUTPUTS and not (
        f.startswith("programs" + os.sep) and Path(f).suffix.lower() in _PROGRAM_SUFFIXES)]


def _check_out_dir(out_dir: Path, force: bool) -> None:
    from robocell.errors import StationError
    if out_dir.exists() and not out_dir.is_dir():
        raise StationError("exists and is not a folder", file=str(out_dir),
                           fix="choose a new or empty folder for --out")
    if out_dir.is_dir() and any(out_dir.iterdir()) and not force:
        if not (out_dir / "plan.json").exists() and not (out_dir / MANIFEST).exists():
            raise StationError("exists and is not an earlier robocell output folder (no plan.json)",
                               file=str(out_dir), fix="choose a new or empty folder for --out, "
                               "or pass --force to replace it with everything in it")
        other = foreign_files(out_dir)
        if other:
            more = f" and {len(other) - 1} more" if len(other) > 1 else ""
            raise StationError(f"holds files robocell did not write ({other[0]}{more}); replacing "
                               "the folder would delete them", file=str(out_dir),
                               fix="move them away, choose another --out, or pass --force")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _make_tmp(parent: Path, name: str) -> tuple[Path, list[Path]]:
    """The temporary output folder in `parent` (made first: this checks that `parent` is
    writable before any work), with normal folder permissions."""
    from robocell.errors import StationError
    created = []
    try:
        p = parent
        missing = []
        while not p.exists():
            missing.append(p)
            p = p.parent
        for d in reversed(missing):
            d.mkdir()
            created.append(d)
        tmp = Path(tempfile.mkdtemp(prefix=f".{name}-", dir=parent))
    except OSError as exc:
        for d in reversed(created):
            shutil.rmtree(d, ignore_errors=True)
        raise StationError(f"cannot write the output folder here ({exc.strerror or exc})",
                           file=str(parent), fix="choose a writable place for --out") from None
    os.chmod(tmp, 0o777 & ~_umask())
    return tmp, created          # (the parents made for it are removed again on failure)


@contextmanager
def terminate_as_interrupt():
    """SIGTERM raises KeyboardInterrupt while the block runs, so that the cleanup of a run (the
    temporary folder) happens as on Ctrl-C. A no-op outside the main thread."""
    def handler(signum, frame):
        raise KeyboardInterrupt
    try:
        old = signal.signal(signal.SIGTERM, handler)
    except (ValueError, OSError):      # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _move_into_place(tmp: Path, out_dir: Path, force: bool) -> None:
    """The finished temporary folder `tmp` becomes `out_dir`: its manifest written, `out_dir`
    checked again (a file may have been put there during the run) and replaced."""
    from robocell.export.plan import atomic_write_text
    atomic_write_text(tmp / MANIFEST, "\n".join(_written_files(tmp) + [MANIFEST]) + "\n")
    _check_out_dir(out_dir, force)
    if out_dir.exists():
        old = out_dir.with_name(f".{out_dir.name}-old")
        shutil.rmtree(old, ignore_errors=True)
        out_dir.rename(old)
        tmp.rename(out_dir)
        shutil.rmtree(old, ignore_errors=True)
    else:
        tmp.rename(out_dir)


def _write_diagnosis(exc, tmp: Path, out_dir: Path, force: bool) -> None:
    """DIR/diagnosis.json (and nothing else) for a station without a plan, moved into place like
    a plan would be."""
    from robocell.export.plan import atomic_write_text
    atomic_write_text(tmp / "diagnosis.json", json.dumps(exc.to_json(), indent=1) + "\n")
    _move_into_place(tmp, out_dir, force)


def run_optimize(station, out_dir: Path, *, time_limit: float = 120.0, seed: int = 0,
                 runs: int = 1000, perturbation: float = 0.1, force: bool = False,
                 strategy="coordinate") -> RunOutput:
    from robocell.pipeline.optimize import optimize
    out_dir = Path(out_dir)
    _check_out_dir(out_dir, force)
    t0 = time.perf_counter()
    tmp, created = _make_tmp(out_dir.parent, out_dir.name)
    try:
        try:
            result = optimize(station, strategy=strategy, time_limit=time_limit, seed=seed,
                              runs=runs, perturbation=perturbation)
        except NoPlanError as exc:      # a finding: its diagnosis is the run's output
            _write_diagnosis(exc, tmp, out_dir, force)
            created = []
            raise
        plan = result.plan
        plan.setdefault("station_name", station.name)
        write_outputs(plan, tmp, station=station)
        plan["stages"].append({"name": "export", "seconds": round(time.perf_counter() - t0 - plan["seconds"], 3),
                               "status": "ok"})
        from robocell.export.plan import write_plan
        write_plan(plan, tmp / "plan.json")
        _move_into_place(tmp, out_dir, force)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        for d in reversed(created):
            shutil.rmtree(d, ignore_errors=True)
        raise
    return RunOutput(out_dir, plan, summarize(plan, out_dir))
