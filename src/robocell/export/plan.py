"""plan.json: its JSON Schema, validation, consistency checks and the atomic writer.

    write_plan(plan, path)        validate against plan.schema.json, then write atomically
    read_plan(path) -> dict       read and validate
    validate_plan(plan) -> [str]  schema violations ("<json path>: <message>")
    check_plan(plan) -> [str]     cross-references the schema cannot express
"""
from __future__ import annotations

import json
import math
import os
import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np

from robocell.errors import RobocellError


class PlanError(RobocellError, ValueError):
    """A plan that does not match plan.schema.json (or is inconsistent)."""


def station_label(plan: dict) -> str:
    """The station's name for titles and program headers: plan["station_name"] when recorded,
    else the built-in name, else the station file's name without folder and suffix (never the
    absolute path that plan["station"] holds so that report, viewer and verify find the file)."""
    name = plan.get("station_name")
    if name:
        return str(name)
    ref = str(plan.get("station") or "")
    if "/" in ref or "\\" in ref or ref.lower().endswith((".yaml", ".yml", ".json")):
        return Path(ref).stem or ref
    return ref


def schema_path() -> Path:
    """Path of the shipped JSON Schema of plan.json."""
    return Path(__file__).with_name("plan.schema.json")


@lru_cache(maxsize=1)
def _validator():
    import jsonschema

    schema = json.loads(schema_path().read_text())
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    return cls(schema)


def _plain(obj):
    """json.dumps default: numpy scalars/arrays, tuples -> JSON types."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, (set, frozenset)):
        return sorted(obj)
    if hasattr(obj, "value") and isinstance(getattr(obj, "value"), str):   # enums (Status)
        return obj.value
    raise TypeError(f"{type(obj).__name__} is not JSON serializable")


def to_json_text(plan: dict, *, indent: int | None = 1) -> str:
    """Serialize a plan (numpy values allowed) to strict JSON; PlanError on NaN/inf."""
    try:
        return json.dumps(plan, default=_plain, allow_nan=False, indent=indent)
    except ValueError as exc:
        raise PlanError(f"plan contains NaN or infinity ({exc}); write null for a missing value") from None
    except TypeError as exc:
        raise PlanError(f"plan is not JSON serializable: {exc}") from None


def _path(err) -> str:
    return "$" + "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in err.absolute_path)


def validate_plan(plan: dict) -> list[str]:
    """Schema violations of a plan dict (numpy values are converted first); [] when valid."""
    data = json.loads(to_json_text(plan, indent=None))
    errors = sorted(_validator().iter_errors(data), key=lambda e: list(map(str, e.absolute_path)))
    return [f"{_path(e)}: {e.message}" for e in errors]


def check_plan(plan: dict) -> list[str]:
    """Consistency the schema cannot express: segment indices, task and sync references,
    trajectory times, zones and sync points naming existing robots and segments."""
    out = []
    robots = {r["name"]: r for r in plan.get("robots", [])}
    for name, r in robots.items():
        segs = r.get("segments", [])
        for k, s in enumerate(segs):
            if s.get("index") != k:
                out.append(f"robot {name}: segment {k} has index {s.get('index')}")
            if k and s["start"] + 1e-6 < segs[k - 1]["start"] + segs[k - 1]["duration"]:
                out.append(f"robot {name}: segment {k} starts before segment {k - 1} ends")
            if s["kind"] == "process" and not np.allclose(s["q_start"], s["q_end"], atol=1e-9):
                out.append(f"robot {name}: process segment {k} moves")
            if k and not np.allclose(s["q_start"], segs[k - 1]["q_end"], atol=1e-6):
                out.append(f"robot {name}: segment {k} does not start where segment {k - 1} ends")
        for t in r.get("tasks", []):
            k = t.get("segment")
            if k is not None and (k >= len(segs) or segs[k]["kind"] != "process"
                                  or segs[k].get("task") != t["name"]):
                out.append(f"robot {name}: task {t['name']} refers to segment {k}, not its process")
        times = [row[0] for row in r.get("trajectory", [])]
        if any(b < a - 1e-9 for a, b in zip(times, times[1:])):
            out.append(f"robot {name}: trajectory times decrease")
        for e in r.get("sync", []):
            if e["segment"] >= len(segs):
                out.append(f"robot {name}: sync instruction at segment {e['segment']} out of range")
    points = {p["signal"]: p for p in plan.get("sync_points", [])}
    if len(points) != len(plan.get("sync_points", [])):
        out.append("sync_points: signal names are not unique")
    for sig, p in points.items():
        for who, seg, kind in ((p["set_by"], p["after_segment"], "signal"),
                               (p["waited_by"], p["before_segment"], "wait")):
            r = robots.get(who)
            if r is None:
                out.append(f"sync point {sig}: unknown robot {who}")
                continue
            if {"kind": kind, "segment": seg, "signal": sig} not in r.get("sync", []):
                out.append(f"sync point {sig}: robot {who} has no {kind} instruction at segment {seg}")
    for name, r in robots.items():
        for e in r.get("sync", []):
            p = points.get(e["signal"])
            if p is None:
                out.append(f"robot {name}: sync instruction names unknown signal {e['signal']}")
    for z, zone in enumerate(plan.get("zones", [])):
        for side in ("a", "b"):
            r = robots.get(zone[side])
            f, l = zone[side + "_segments"]
            if r is None or not (0 <= f <= l < len(r.get("segments", []))):
                out.append(f"zone {z}: bad robot or segment range {zone[side]} {f}..{l}")
    ct = plan.get("cycle_time")
    if ct is not None and robots:
        end = max((s["start"] + s["duration"] for r in robots.values() for s in r["segments"][-1:]),
                  default=0.0)
        if not math.isclose(end, ct, rel_tol=1e-6, abs_tol=1e-3):
            out.append(f"cycle_time {ct} differs from the last segment end {end:.6g}")
    return out


def atomic_write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` via a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)       # mkstemp makes 0600; give the usual file mode
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def write_plan(plan: dict, path) -> Path:
    """Validate ``plan`` against plan.schema.json and write it atomically to ``path``.

    Raises PlanError listing the violations (nothing is written then)."""
    text = to_json_text(plan)
    errors = [f"{_path(e)}: {e.message}"
              for e in _validator().iter_errors(json.loads(text))]
    if errors:
        more = f" (and {len(errors) - 10} more)" if len(errors) > 10 else ""
        raise PlanError(f"{path}: plan does not match plan.schema.json: " + "; ".join(errors[:10])
                        + more)
    return atomic_write_text(path, text + "\n")


def read_plan(path) -> dict:
    """Read a plan.json and validate it (PlanError when invalid)."""
    path = Path(path)
    try:
        plan = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise PlanError(f"{path}: not JSON: {exc}") from None
    errors = validate_plan(plan)
    if errors:
        raise PlanError(f"{path}: plan does not match plan.schema.json: " + "; ".join(errors[:10]))
    return plan
