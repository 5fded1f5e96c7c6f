"""Load a station: a YAML/JSON file (with optional CSV task lists and mesh files) or a built-in name.

`load_station(source)` validates the file against the pydantic models of `robocell.station.schema`,
checks what a schema cannot (references between robots, tools, tasks and precedences; catalog
models; mesh files; precedence cycles) and builds the frozen `robocell.station.model.Station`.
Every problem raises one `StationError` naming the file, the key (e.g. `robots[1].base.xyz`) or the
CSV line, the offending value and the fix.

Frames and units: world = cell floor, z up; m, s, rad (keys ending in `_deg` take degrees).
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import BaseModel, ValidationError

from robocell.errors import StationError
from robocell.station import schema as S
from robocell.station.frames import frame_from_z, quat_matrix, rpy_matrix, transform
from robocell.station.model import (Precedence, Requirements, RobotSetup, Shape, Station, Task,
                                    Tool)

SHAPE_KINDS = ("box", "cylinder", "capsule", "sphere", "mesh")


# ----------------------------------------------------------------------------------------------
# public API

def load_station(source: str | Path) -> Station:
    """A station from a file path (YAML or JSON) or a built-in name (see `builtin_names()`)."""
    from robocell.station import builtin

    path = Path(source)
    if path.is_file():
        return load_station_file(path)
    if path.is_dir():
        raise StationError("is a directory, not a station file", file=str(source),
                           fix="give the YAML or JSON station file inside it")
    if str(source) in builtin.BUILTINS:
        return builtin.build(str(source))
    if path.suffix.lower() in (".yaml", ".yml", ".json") or "/" in str(source):
        raise StationError("station file not found", file=str(source),
                           fix="check the path (relative paths are relative to the current "
                               "directory)")
    raise StationError("no such station file or built-in station", value=str(source),
                       fix="give a YAML/JSON file path or one of the built-in names: "
                           + ", ".join(builtin.BUILTINS))


def load_station_file(path: str | Path) -> Station:
    """Load and validate a YAML or JSON station file."""
    path = Path(path)
    data = read_document(path)
    return station_from_dict(data, file=str(path), base_dir=path.parent)


# Limits of the input (every rejected input fails fast, with these numbers in the message).
MAX_STATION_BYTES = 10_000_000       # a station file (YAML/JSON)
MAX_CSV_BYTES = 50_000_000           # a CSV task list
MAX_MESH_BYTES = 200_000_000         # a mesh file
MAX_YAML_ALIASES = 1_000             # alias uses (*name) in a YAML file
MAX_DOCUMENT_NODES = 1_000_000       # values of the document with every alias expanded
MAX_DEPTH = 50                       # nesting of mappings and lists
MAX_FRAMES_PER_TASK = 10_000         # sampled tool frames of one task (rot_range x view cone)
MAX_FRAMES_TOTAL = 500_000           # sampled tool frames of all tasks
MIN_BASE_DISTANCE = 0.25             # m between two robot base origins
BASE_INSIDE_TOLERANCE = 0.005        # m: a base origin deeper inside a shape is refused


def _check_size(path: Path, limit: int, what: str, *, file=None, key=None, value=None):
    try:
        size = path.stat().st_size
    except OSError:
        return
    if size > limit:
        raise StationError(f"the {what} is {size} bytes, more than the limit of {limit} bytes",
                           file=file or str(path), key=key, value=value,
                           fix=f"give a smaller {what}")


def read_document(path: Path) -> dict:
    file = str(path)
    if path.is_dir():
        raise StationError("is a directory, not a station file", file=file,
                           fix="give the YAML or JSON station file inside it")
    _check_size(path, MAX_STATION_BYTES, "station file")
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise StationError("station file not found", file=file, fix="check the path") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise StationError(f"cannot read the file ({exc.__class__.__name__})", file=file,
                           fix="give a UTF-8 YAML or JSON text file") from None
    return parse_document(text, file=file, json_format=path.suffix.lower() == ".json")


def parse_document(text: str, *, file: str | None = None, json_format: bool = False) -> dict:
    """The document of a station file's text: JSON, or YAML (safe tags only) with duplicate keys,
    alias expansion, nesting depth and cycles limited."""
    try:
        if json_format:
            data = json.loads(text, object_pairs_hook=_json_pairs)
            _check_tree(data, file)
        else:
            data = _load_yaml(text, file)
    except StationError:
        raise
    except json.JSONDecodeError as exc:
        raise StationError(f"invalid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}",
                           file=file, fix="fix the JSON syntax") from None
    except _DuplicateKey as exc:
        raise StationError(f"duplicate key '{exc.args[0]}'" + exc.args[1], file=file,
                           fix="give each key once (the last one would silently win)") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise StationError(f"invalid YAML{where}: {problem}", file=file,
                           fix="fix the YAML syntax (indentation, ':' after keys, quoting)") from None
    except RecursionError:
        raise StationError(f"the document is nested too deeply (limit {MAX_DEPTH} levels)",
                           file=file, fix="flatten the document") from None
    if not isinstance(data, dict):
        raise StationError("a station file must be a mapping at the top level", file=file,
                           value=type(data).__name__, fix="start with 'name:', 'robots:', ...")
    return data


class _DuplicateKey(Exception):
    pass


def _json_pairs(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise _DuplicateKey(k, " in a JSON object")
        out[k] = v
    return out


def _too_big(file, what):
    return StationError(what, file=file,
                        fix=f"limits: {MAX_YAML_ALIASES} aliases, {MAX_DOCUMENT_NODES} values with "
                            f"aliases expanded, {MAX_DEPTH} levels of nesting")


def _load_yaml(text: str, file) -> Any:
    """yaml.safe_load with limits, checked on the composed node graph before anything is built:
    alias uses, values with every alias expanded ("billion laughs"), depth, cycles; and duplicate
    mapping keys refused with their line."""
    loader = _SafeLoader(text)
    loader.file = file
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_nodes(node, loader.num_aliases, file)
        return loader.construct_document(node)
    finally:
        loader.dispose()


class _SafeLoader(yaml.SafeLoader):
    def __init__(self, stream):
        super().__init__(stream)
        self.num_aliases = 0
        self.file = None

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            self.num_aliases += 1
            if self.num_aliases > MAX_YAML_ALIASES:
                mark = self.peek_event().start_mark
                raise StationError(f"more than {MAX_YAML_ALIASES} YAML aliases (line "
                                   f"{mark.line + 1})", file=self.file, fix="write the values out instead of "
                                   "reusing them with aliases")
        return super().compose_node(parent, index)

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if isinstance(key_node, yaml.ScalarNode) and key_node.tag != "tag:yaml.org,2002:merge":
                    k = key_node.value
                    if k in seen:
                        raise _DuplicateKey(k, f" at line {key_node.start_mark.line + 1}")
                    seen.add(k)
        return super().construct_mapping(node, deep=deep)


def _check_nodes(root, num_aliases, file):
    """Expanded size, depth and cycles of a composed YAML node graph (aliases share nodes)."""
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    state: dict[int, int] = {}       # 1 on the stack, 2 done
    stack = [(root, False)]
    while stack:
        node, done = stack.pop()
        nid = id(node)
        if isinstance(node, yaml.ScalarNode):
            size[nid], depth[nid], state[nid] = 1, 0, 2
            continue
        children = ([c for kv in node.value for c in kv] if isinstance(node, yaml.MappingNode)
                    else list(node.value))
        if done:
            size[nid] = 1 + sum(size[id(c)] for c in children)
            depth[nid] = 1 + max((depth[id(c)] for c in children), default=0)
            state[nid] = 2
            if size[nid] > MAX_DOCUMENT_NODES:
                raise _too_big(file, f"the document expands to more than {MAX_DOCUMENT_NODES} "
                                     f"values (YAML aliases at line {node.start_mark.line + 1})")
            if depth[nid] > MAX_DEPTH:
                raise _too_big(file, f"the document is nested more than {MAX_DEPTH} levels deep "
                                     f"(line {node.start_mark.line + 1})")
            continue
        if state.get(nid) == 2:
            continue
        if state.get(nid) == 1:
            raise _too_big(file, f"a YAML alias refers to a value that contains it (line "
                                 f"{node.start_mark.line + 1})")
        state[nid] = 1
        stack.append((node, True))
        for c in children:
            if state.get(id(c)) == 1:
                raise _too_big(file, f"a YAML alias refers to a value that contains it (line "
                                     f"{c.start_mark.line + 1})")
            if state.get(id(c)) != 2:
                stack.append((c, False))


def _check_tree(data, file):
    """Depth limit of a parsed JSON document (JSON has no aliases)."""
    stack = [(data, 0)]
    while stack:
        v, d = stack.pop()
        if d > MAX_DEPTH:
            raise _too_big(file, f"the document is nested more than {MAX_DEPTH} levels deep")
        if isinstance(v, dict):
            stack.extend((x, d + 1) for x in v.values())
        elif isinstance(v, list):
            stack.extend((x, d + 1) for x in v)


def station_from_dict(data: dict, *, file: str | None = None, base_dir: str | Path | None = None,
                      source: str | None = None) -> Station:
    """Validate a station document (as parsed from YAML/JSON) and build the frozen Station."""
    try:
        doc = S.StationFile.model_validate(data)
    except ValidationError as exc:
        raise _pydantic_error(exc, data, file) from None
    return _Builder(doc, file=file, base_dir=Path(base_dir) if base_dir else Path.cwd(),
                    source=source or file).build()


# ----------------------------------------------------------------------------------------------
# pydantic errors -> one StationError

def _loc_text(loc) -> str:
    out = ""
    for item in loc:
        if isinstance(item, int):
            out += f"[{item}]"
        else:
            out += ("." if out else "") + str(item)
    return out


_MODEL_NAMES = {n for n, v in vars(S).items() if isinstance(v, type) and issubclass(v, BaseModel)}


def _clean_loc(loc) -> tuple:
    """Drop union branch tags pydantic puts into locations (shape kinds, 'str', 'ToolFile', ...)."""
    out = []
    for item in loc:
        if isinstance(item, str) and (item in SHAPE_KINDS or item in _MODEL_NAMES or
                                      item in ("str", "float", "int", "none", "constrained-float")
                                      or item.startswith(("function-", "list[", "dict[", "union["))):
            continue
        out.append(item)
    return tuple(out)


def _value_at(data, loc):
    cur = data
    for item in loc:
        try:
            cur = cur[item]
        except (KeyError, IndexError, TypeError):
            return None
    return cur


def _model_at(loc, data) -> type[BaseModel] | None:
    """The pydantic model class that holds the mapping at `loc` (to list its valid keys)."""
    import typing
    ann: Any = S.StationFile
    cur = data
    for item in loc:
        while typing.get_origin(ann) is typing.Annotated:
            ann = typing.get_args(ann)[0]
        if isinstance(item, int) or (isinstance(item, str) and typing.get_origin(ann) is dict):
            ann = _element_type(ann)
        else:
            model = _resolve(ann, cur)
            if model is None or item not in model.model_fields:
                return None
            ann = model.model_fields[item].annotation
        cur = _value_at(cur, [item])
    return _resolve(ann, cur)


def _element_type(annotation):
    """The element annotation of list[X] / dict[K, X] (inside Optional/Annotated)."""
    import typing
    while typing.get_origin(annotation) is typing.Annotated:
        annotation = typing.get_args(annotation)[0]
    if typing.get_origin(annotation) in (list, dict):
        return typing.get_args(annotation)[-1]
    for a in typing.get_args(annotation):
        if typing.get_origin(a) in (list, dict, typing.Annotated):
            return _element_type(a)
    return annotation


def _resolve(annotation, value):
    """The BaseModel class of an annotation for this value (shape unions by their 'kind')."""
    import typing
    while typing.get_origin(annotation) is typing.Annotated:
        annotation = typing.get_args(annotation)[0]
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    args = typing.get_args(annotation)
    models = [a for a in args if isinstance(a, type) and issubclass(a, BaseModel)]
    if len(models) > 1 and isinstance(value, dict):
        kind = value.get("kind")
        for m in models:
            f = m.model_fields.get("kind")
            if f is not None and kind in typing.get_args(f.annotation):
                return m
    return models[0] if models else None


_TYPE_HINTS = {
    "float": "a number", "int": "an integer", "string": "a string", "str": "a string",
    "bool": "true or false", "list": "a list", "dict": "a mapping", "model": "a mapping",
}


def _pydantic_error(exc: ValidationError, data: dict, file: str | None) -> StationError:
    errors = exc.errors()

    def score(e):  # prefer the error of the branch the user meant: deepest location, not 'str'
        loc = e["loc"]
        return ("str" in loc, -len(_clean_loc(loc)))

    err = sorted(errors, key=score)[0]
    loc = _clean_loc(err["loc"])
    key = _loc_text(loc) or None
    etype = err["type"]
    value = err.get("input")
    if etype == "extra_forbidden":
        parent = loc[:-1]
        model = _model_at(parent, data)
        valid = ", ".join(model.model_fields) if model else None
        where = _loc_text(parent) or "the top level"
        return StationError(f"unknown key '{loc[-1]}' in {where}", file=file, key=key,
                            fix=f"valid keys there: {valid}" if valid else "remove or rename it")
    if etype == "missing":
        return StationError("required key is missing", file=file, key=key,
                            fix=f"add '{loc[-1]}'")
    if etype in ("union_tag_invalid", "union_tag_not_found"):
        return StationError("unknown or missing shape 'kind'", file=file, key=key,
                            value=_value_at(data, loc + ("kind",)) if etype == "union_tag_invalid"
                            else None,
                            fix="use kind: box, cylinder, capsule, sphere or mesh")
    if etype in ("too_short", "too_long"):
        if value == [] or value == {}:
            what = loc[-1] if loc and isinstance(loc[-1], str) else "list"
            fix = {"robots": "give at least one robot",
                   "allowed_robots": "name at least one robot, or remove the key (default: every "
                                     "robot)"}.get(what, "give at least one entry, or remove the key")
            return StationError("the list is empty", file=file, key=key, fix=fix)
        want = err.get("ctx", {}).get("min_length") or err.get("ctx", {}).get("max_length")
        return StationError(f"wrong length: {err['msg']}", file=file, key=key, value=value,
                            fix=f"give a list of {want} numbers" if want else "fix the length")
    if etype == "literal_error":
        return StationError("value not allowed", file=file, key=key, value=value,
                            fix=err["msg"].replace("Input should be", "use"))
    if etype == "value_error":
        msg = err["msg"].removeprefix("Value error, ")
        msg, _, fix = msg.partition("; ")
        return StationError(msg, file=file, key=key, fix=fix or "see docs/station.md")
    if etype == "finite_number":
        return StationError("not a finite number", file=file, key=key, value=value,
                            fix="give a finite number (NaN and infinity are not allowed)")
    if etype in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        return StationError(err["msg"].lower(), file=file, key=key, value=value,
                            fix=_range_fix(loc, err.get("ctx", {})))
    if etype == "string_pattern_mismatch":
        return StationError("invalid name", file=file, key=key, value=value,
                            fix="use ASCII letters (A-Z, a-z), digits, '_', '-', '.' only")
    if etype == "string_too_long":
        return StationError(err["msg"].lower(), file=file, key=key, fix="use a shorter name")
    if etype in ("float_type", "int_type") and isinstance(value, (bool, str)):
        what = "true/false" if isinstance(value, bool) else "a string"
        return StationError(f"wrong type: expected a number, not {what}", file=file, key=key,
                            value=value, fix="write a number without quotes (units m, s, rad)")
    for t, hint in _TYPE_HINTS.items():
        if etype.startswith(t):
            return StationError(f"wrong type: expected {hint}", file=file, key=key, value=value,
                                fix=f"write {hint} here")
    return StationError(err["msg"], file=file, key=key, value=value, fix="see docs/station.md")


def _range_fix(loc, ctx) -> str:
    """The fix of a number outside its range: the allowed range with its unit."""
    name = next((x for x in reversed(loc) if isinstance(x, str)), "")
    lo = ctx.get("ge", ctx.get("gt"))
    hi = ctx.get("le", ctx.get("lt"))
    if name in ("xyz", "position", "feature") and hi is not None:
        return (f"positions are in m and lie within +-{S.MAX_COORD:g} m of the world origin (a "
                "CSV in mm takes scale: 0.001)")
    unit = ("deg" if name.endswith("_deg") else
            "s" if "time" in name else
            "rad" if name in ("rpy", "rot_range", "rot_step", "cone_angle", "cone_step", "home",
                              "q_min", "q_max") else
            "" if name in ("scale", "approach", "normal", "x_axis", "quat_wxyz") else
            "rad/s" if name == "qd_max" else "rad/s^2" if name == "qdd_max" else "m")
    if lo is not None and hi is not None:
        a, b = ("(" if "gt" in ctx else "["), (")" if "lt" in ctx else "]")
        return f"give a value in {a}{lo:g}, {hi:g}{b} {unit}".rstrip()
    if lo is not None:
        return f"give a value {'above' if 'gt' in ctx else 'of at least'} {lo:g} {unit}".rstrip()
    return f"give a value of at most {hi:g} {unit}".rstrip()


# ----------------------------------------------------------------------------------------------
# building the frozen station

def pose_matrix(pose: S.PoseFile) -> np.ndarray:
    if pose.rpy is not None:
        R = rpy_matrix(pose.rpy)
    elif pose.rpy_deg is not None:
        R = rpy_matrix(np.radians(pose.rpy_deg))
    elif pose.quat_wxyz is not None:
        R = quat_matrix(pose.quat_wxyz)
    else:
        R = np.eye(3)
    return transform(R, pose.xyz)


def _rad(obj, key, default=None):
    """Value of `key` in rad, taken from `key` or from `key_deg`."""
    v = getattr(obj, key, None)
    if v is not None:
        return v
    v = getattr(obj, key + "_deg", None)
    if v is not None:
        return np.radians(v).tolist() if isinstance(v, list) else math.radians(v)
    return default


class _Builder:
    def __init__(self, doc: S.StationFile, *, file, base_dir: Path, source):
        self.doc, self.file, self.base_dir, self.source = doc, file, base_dir, source
        self.frames_of: dict[int, int] = {}     # id(task) -> number of sampled tool frames

    def err(self, message, key=None, value=None, fix=None, file=None):
        return StationError(message, file=file or self.file, key=key, value=value, fix=fix)

    def build(self) -> Station:
        doc = self.doc
        robots = tuple(self.robot(r, i) for i, r in enumerate(doc.robots))
        names = [r.name for r in robots]
        self.unique(names, "robots", "robot")
        env = tuple(self.shape(s, f"environment[{i}]", f"env{i}") for i, s in
                    enumerate(doc.environment))
        self.unique([s.name for s in env], "environment", "shape")
        entries = [(self.task(t, f"tasks[{i}]", doc.task_defaults), f"tasks[{i}]", self.file)
                   for i, t in enumerate(doc.tasks)]
        for i, tf in enumerate(doc.task_files):
            entries.extend(self.csv_tasks(tf, f"task_files[{i}]"))
        tasks = [t for t, _, _ in entries]
        self.unique([t.name for t in tasks], "tasks", "task")
        if not tasks:
            raise self.err("the station has no tasks", key="tasks",
                           fix="add tasks under 'tasks:' or a CSV file under 'task_files:'")
        total = sum(self.frames_of[id(t)] for t in tasks)
        if total > MAX_FRAMES_TOTAL:
            raise self.err(f"the tasks' sampling implies {total} tool frames in all, more than "
                           f"the limit of {MAX_FRAMES_TOTAL}", key="tasks",
                           fix="use larger rot_step / cone_step or smaller rot_range / cone_angle")
        self.check_task_robots(entries, set(names))
        self.check_bases(robots, env)
        precs = self.precedences({t.name for t in tasks})
        req = Requirements(**doc.requirements.model_dump())
        return Station(name=doc.name, robots=robots, environment=env, tasks=tuple(tasks),
                       precedences=precs, requirements=req, description=doc.description,
                       source=self.source)

    def unique(self, names, key, what):
        seen = set()
        for i, n in enumerate(names):
            if n in seen:
                raise self.err(f"duplicate {what} name", key=f"{key}[{i}].name", value=n,
                               fix=f"give every {what} a unique name")
            seen.add(n)

    def inside(self, name: str, key: str, what: str) -> Path:
        """The path of a file named in the station (mesh, CSV, URDF): relative to the station
        file's folder and inside it. Absolute paths and '..' that leave the folder are refused
        (a station cannot make robocell read files elsewhere); symbolic links inside the folder
        are followed."""
        import os
        if not name or "\0" in name:
            raise self.err(f"empty or invalid {what} path", key=key, fix="give a file name")
        p = Path(name)
        norm = os.path.normpath(name)
        if p.is_absolute() or p.drive or norm == ".." or norm.startswith(".." + os.sep) \
                or norm.startswith("../"):
            raise self.err(f"the {what} path leaves the station file's folder", key=key,
                           value=name, fix="give a path relative to the station file, inside its "
                                           "folder (copy or link the file there)")
        return self.base_dir / norm

    # robots ---------------------------------------------------------------------------------
    def robot(self, r: S.RobotFile, i: int) -> RobotSetup:
        key = f"robots[{i}]"
        urdf_path = None
        if r.model.lower().endswith(".urdf"):
            path = self.inside(r.model, f"{key}.model", "URDF file")
            if not path.is_file():
                raise self.err("URDF file not found", key=f"{key}.model", value=r.model,
                               fix="give a catalog model name (see `robocell robots`) or an "
                                   "existing URDF path relative to the station file")
            urdf_path = str(path)
            lim = self.urdf_limits(path, f"{key}.model")
        else:
            lim = self.catalog_limits(r.model, f"{key}.model")
        vals = {}
        for k in ("q_min", "q_max", "qd_max", "qdd_max"):
            v = _rad(r, k)
            if v is None:
                v = lim.get(k)
                if v is None:
                    raise self.err(f"'{k}' is required for a URDF robot", key=f"{key}.{k}",
                                   fix=f"add {k} (6 values, SI units) or {k}_deg")
            vals[k] = np.asarray(v, dtype=float)
        for k, sign in (("q_min", -1), ("q_max", 1), ("qd_max", 1), ("qdd_max", 1)):
            cat = lim.get(k)
            if cat is None or _rad(r, k) is None or urdf_path is not None and k == "qdd_max":
                # a URDF's accelerations are a rule, not a mechanical limit
                continue
            over = sign * (vals[k] - cat) > 1e-4      # rad: rounding of degree values is fine
            if np.any(over):
                j = int(np.argmax(over))
                deg = getattr(r, k + "_deg") is not None
                f = np.degrees if deg else (lambda v: v)
                unit = ("deg" if deg else "rad") + {"qd_max": "/s", "qdd_max": "/s^2"}.get(k, "")
                raise self.err(f"joint {j + 1} exceeds the robot's {k} ({f(cat[j]):.5g} {unit})",
                               key=f"{key}.{k}" + ("_deg" if deg else ""),
                               value=round(float(f(vals[k][j])), 6),
                               fix="stay within the catalog values (tighter is fine)")
            vals[k] = np.minimum(vals[k], cat) if sign > 0 else np.maximum(vals[k], cat)
        if np.any(vals["q_min"] >= vals["q_max"]):
            j = int(np.argmax(vals["q_min"] >= vals["q_max"]))
            raise self.err(f"joint {j + 1}: q_min must be below q_max", key=f"{key}.q_min",
                           value=[float(vals['q_min'][j]), float(vals['q_max'][j])],
                           fix="swap or correct the joint limits")
        for k in ("qd_max", "qdd_max"):
            if np.any(vals[k] <= 0):
                raise self.err(f"{k} must be positive", key=f"{key}.{k}", value=vals[k].tolist(),
                               fix="give positive joint speeds/accelerations")
        home = _rad(r, "home")
        if home is None:
            home = np.clip(np.asarray(lim.get("q_home", np.zeros(6))), vals["q_min"], vals["q_max"])
        home = np.asarray(home, dtype=float)
        bad = (home < vals["q_min"] - 1e-12) | (home > vals["q_max"] + 1e-12)
        if np.any(bad):
            j = int(np.argmax(bad))
            deg = r.home_deg is not None
            f = np.degrees if deg else (lambda v: v)
            raise self.err(f"home joint {j + 1} is outside the joint limits "
                           f"[{f(vals['q_min'][j]):.4f}, {f(vals['q_max'][j]):.4f}] "
                           f"{'deg' if deg else 'rad'}",
                           key=f"{key}.home" + ("_deg" if deg else ""),
                           value=round(float(f(home[j])), 6),
                           fix="move the home configuration inside the limits")
        tool = self.tool(r.tool, f"{key}.tool")
        return RobotSetup(name=r.name, model=r.model, T_world_base=pose_matrix(r.base), tool=tool,
                          q_min=vals["q_min"], q_max=vals["q_max"], qd_max=vals["qd_max"],
                          qdd_max=vals["qdd_max"], q_home=home, urdf_path=urdf_path)

    def catalog_limits(self, model: str, key: str) -> dict:
        try:
            from robocell.robots import catalog
        except ImportError:  # pragma: no cover - the catalog is part of the package
            raise self.err("the robot catalog is not available", key=key, value=model) from None
        names = catalog.load_catalog()
        if model not in names:
            import difflib
            close = difflib.get_close_matches(model, list(names), n=3)
            hint = f"did you mean {', '.join(close)}? " if close else ""
            raise self.err("unknown robot model", key=key, value=model,
                           fix=f"{hint}use a catalog name (see `robocell robots`): "
                               + ", ".join(sorted(names)) + "; or a URDF path")
        spec = names[model]
        out = {k: np.asarray(getattr(spec, k), dtype=float) for k in
               ("q_min", "q_max", "qd_max", "qdd_max")}
        if getattr(spec, "q_home", None) is not None:
            out["q_home"] = np.asarray(spec.q_home, dtype=float)
        return out

    def urdf_limits(self, path: Path, key: str) -> dict:
        """Defaults of a URDF robot (limits and speeds from the URDF, accelerations by the
        catalog's rule, home = zeros clipped) via robocell.kinematics.urdf."""
        from robocell.kinematics.urdf import urdf_defaults
        try:
            return urdf_defaults(path)
        except StationError as exc:
            raise self.err(f"URDF {path.name}: {exc}", key=key, value=str(path),
                           fix="check the URDF file") from None
        except Exception as exc:  # pinocchio raises plain exceptions on bad URDF
            raise self.err(f"cannot parse the URDF ({exc.__class__.__name__})", key=key,
                           value=str(path), fix="check the URDF file") from None

    def tool(self, t, key) -> Tool:
        if t is None:
            return Tool(name="flange", T_flange_tcp=np.eye(4))
        if isinstance(t, str):
            if t not in self.doc.tools:
                raise self.err("unknown tool", key=key, value=t,
                               fix="define it under 'tools:' (defined: "
                                   + (", ".join(self.doc.tools) or "none") + ") or give it inline")
            name, tf, tkey = t, self.doc.tools[t], f"tools.{t}"
        else:
            name, tf, tkey = key.split(".")[0].replace("[", "_").rstrip("]") + "_tool", t, key
        shapes = tuple(self.shape(s, f"{tkey}.shapes[{j}]", f"{name}_{j}", role="tool")
                       for j, s in enumerate(tf.shapes))
        return Tool(name=name, T_flange_tcp=pose_matrix(tf.tcp), shapes=shapes)

    # shapes ---------------------------------------------------------------------------------
    def shape(self, s, key, default_name, role=None) -> Shape:
        T = pose_matrix(s.pose)
        name = s.name or default_name
        role = role or s.role
        if s.kind == "box":
            return Shape(name, "box", T, size=tuple(s.size), role=role)
        if s.kind in ("cylinder", "capsule"):
            return Shape(name, s.kind, T, radius=s.radius, length=s.length, role=role)
        if s.kind == "sphere":
            return Shape(name, "sphere", T, radius=s.radius, role=role)
        path = self.inside(s.file, f"{key}.file", "mesh file")
        vertices, faces = load_mesh(path, file=self.file, key=f"{key}.file", value=s.file)
        return Shape(name, "mesh", T, mesh_path=str(path), vertices=vertices * s.scale,
                     faces=faces, role=role)

    # tasks ----------------------------------------------------------------------------------
    def task(self, t: S.TaskFile, key: str, defaults: S.TaskDefaults, file=None,
             dkey: str = "task_defaults") -> Task:
        def pick(k, default=None):
            v = _rad(t, k) if k in ("rot_range", "rot_step", "cone_angle", "cone_step") else \
                getattr(t, k, None)
            if v is None or (k == "standoff" and v == 0.0 and defaults.standoff):
                dv = _rad(defaults, k) if k in ("rot_range", "rot_step", "cone_angle",
                                                "cone_step") else getattr(defaults, k, None)
                v = dv if dv is not None else v
            return default if v is None else v

        kind = t.kind if "kind" in t.model_fields_set else (defaults.kind or "weld")
        standoff = float(pick("standoff", 0.0))
        if t.frame is not None:
            T = pose_matrix(t.frame)
        else:
            vec = t.approach if t.approach is not None else t.normal
            vkey = "approach" if t.approach is not None else "normal"
            n = np.asarray(vec, dtype=float)
            if not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-9:
                raise self.err(f"direction vector '{vkey}' has zero length", key=key,
                               value=vec, fix="give a nonzero direction", file=file)
            z = n / np.linalg.norm(n) * (1.0 if t.approach is not None else -1.0)
            if t.x_axis is not None:
                xa = np.asarray(t.x_axis, float)
                if np.linalg.norm(np.cross(xa, z)) < 1e-6:
                    raise self.err("x_axis is parallel to the approach direction",
                                   key=key, value=t.x_axis,
                                   fix="give an x_axis not parallel to the approach", file=file)
            if kind == "inspect":
                feature = np.asarray(t.feature if t.feature is not None else t.position, float)
                p = feature - standoff * z
            else:
                if t.feature is not None:
                    raise self.err("'feature' is only for inspection tasks", key=f"{key}.feature",
                                   fix="use 'position', or set kind: inspect", file=file)
                p = np.asarray(t.position, float)
            T = frame_from_z(p, z, t.x_axis)
        rot_range = pick("rot_range", [0.0, 0.0])
        if rot_range[1] < rot_range[0]:
            raise self.err("rot_range must be [low, high] with low <= high",
                           key=f"{key}.rot_range", value=rot_range,
                           fix="swap the two values", file=file)
        if rot_range[1] - rot_range[0] > 2 * math.pi + 1e-9:
            raise self.err("rot_range spans more than one turn", key=f"{key}.rot_range",
                           value=rot_range, fix="use at most [-pi, pi] ([-180, 180] in degrees)",
                           file=file)
        pt = pick("process_time")
        if pt is None:
            raise self.err("process_time is missing", key=f"{key}.process_time",
                           fix="give process_time (s) on the task, in task_defaults or as the CSV "
                               "column 8", file=file)
        ptime = {"*": float(pt)} if isinstance(pt, (int, float)) else {k: float(v) for k, v in pt.items()}
        allowed = pick("allowed_robots")
        task = Task(name=t.name, T_world_task=T, process_time=ptime,
                    allowed_robots=tuple(allowed) if allowed is not None else None,
                    rot_range=(float(rot_range[0]), float(rot_range[1])),
                    rot_step=float(pick("rot_step", math.pi / 6)), group=pick("group"),
                    kind=kind, standoff=standoff, cone_angle=float(pick("cone_angle", 0.0)),
                    cone_step=float(pick("cone_step", 0.0)))
        self.frames_of[id(task)] = self.sampling_work(task, t, defaults, key, dkey, file)
        return task

    def sampling_work(self, task: Task, t, defaults, key, dkey, file) -> int:
        """Number of tool frames the task's sampling implies (as `robocell.taskplan.task_frames`
        samples them), refused above MAX_FRAMES_PER_TASK naming the key that sets the step."""
        def source(k):  # the key the user wrote for k (task, then defaults; rad or deg)
            for obj, prefix in ((t, key), (defaults, dkey)):
                for name in (k, k + "_deg"):
                    v = getattr(obj, name, None)
                    if v is not None:
                        return f"{prefix}.{name}", v
            return f"{key}.{k}", None

        n_rot = rotation_count(task.rot_range, task.rot_step)
        n_tilt = tilt_count(task.cone_angle, task.cone_step) if task.kind == "inspect" else 1
        limit = MAX_FRAMES_PER_TASK
        if n_rot * n_tilt <= limit:
            return n_rot * n_tilt
        total = n_rot * n_tilt
        both = f"{n_rot} rotations x {n_tilt} view directions = " if n_rot > 1 and n_tilt > 1 \
            else ""
        if n_rot > limit or n_tilt <= limit and n_rot >= n_tilt:
            k, v = source("rot_step")
            what, fix = "rot_range / rot_step", "use a larger rot_step (or a smaller rot_range)"
        else:
            k, v = source("cone_step")
            what, fix = "cone_angle / cone_step", "use a larger cone_step (or a smaller cone_angle)"
        raise self.err(f"task {task.name}: {what} imply {both}{total} tool frames to plan, more "
                       f"than the limit of {limit}", key=k, value=v, fix=fix, file=file)

    def csv_tasks(self, tf: S.TaskCsvFile, key: str) -> list[tuple[Task, str, str]]:
        """(task, key, file) of each line of a CSV task list. Errors name the file, the line and
        the column, never the line's content."""
        path = self.inside(tf.file, f"{key}.file", "CSV task file")
        cfile = str(path)
        if path.is_dir():
            raise self.err("the CSV task file is a directory", key=f"{key}.file", value=tf.file,
                           fix="give a CSV file path relative to the station file")
        if not path.is_file():
            raise self.err("CSV task file not found", key=f"{key}.file", value=tf.file,
                           fix="give a path relative to the station file")
        _check_size(path, MAX_CSV_BYTES, "CSV task file", file=self.file, key=f"{key}.file",
                    value=tf.file)
        columns = ("name", "x", "y", "z", "nx", "ny", "nz", "process_time")
        fix_line = "write name,x,y,z,nx,ny,nz[,process_time]"
        tasks = []
        try:
            fh = path.open(newline="", encoding="utf-8")
            lines = list(csv.reader(fh))
            fh.close()
        except (OSError, UnicodeDecodeError, csv.Error) as exc:
            raise StationError(f"cannot read the CSV file ({exc.__class__.__name__})", file=cfile,
                               fix="give a UTF-8 text file of lines " + fix_line[6:]) from None
        for lineno, row in enumerate(lines, start=1):
            cells = [c.strip() for c in row]
            if not cells or not any(cells) or cells[0].startswith("#"):
                continue
            if cells[0].lower() == "name":
                continue
            where = f"line {lineno}"
            if len(cells) not in (7, 8):
                raise StationError(f"expected 7 or 8 columns, found {len(cells)}", file=cfile,
                                   key=where, fix=fix_line)
            nums = []
            for c, col in zip(cells[1:], columns[1:]):
                try:
                    v = float(c)
                except ValueError:
                    raise StationError(f"column {col}: not a number", file=cfile, key=where,
                                       fix=fix_line + " with numbers (use '.' as the decimal "
                                                      "point)") from None
                if not math.isfinite(v):
                    raise StationError(f"column {col}: not a finite number", file=cfile,
                                       key=where, fix="give finite numbers (no nan, inf)")
                nums.append(v)
            entry = {"name": cells[0],
                     ("feature" if (tf.defaults.kind == "inspect") else "position"):
                         [v * tf.scale for v in nums[0:3]],
                     tf.vector: nums[3:6]}
            if len(nums) == 7:
                entry["process_time"] = nums[6]
            try:
                tfile = S.TaskFile.model_validate(entry)
            except ValidationError as exc:
                e = _pydantic_error(exc, entry, None)
                col = {"position": "x,y,z (times scale)", "feature": "x,y,z (times scale)",
                       "approach": "nx,ny,nz", "normal": "nx,ny,nz"}.get(
                           (e.key or "").split("[")[0], e.key or "")
                msg = e.message          # without the value: errors never echo file contents
                raise StationError(f"column {col}: {msg}" if col else msg, file=cfile, key=where,
                                   fix=e.fix or fix_line) from None
            tasks.append((self.task(tfile, where, tf.defaults, file=cfile,
                                    dkey=f"{key}.defaults"), where, cfile))
        if not tasks:
            raise StationError("the CSV file has no task lines", file=cfile,
                               fix="add lines name,x,y,z,nx,ny,nz[,process_time]")
        return tasks

    def check_task_robots(self, entries, robot_names: set[str]):
        names = ", ".join(sorted(robot_names))
        for t, key, file in entries:
            for r in t.allowed_robots or ():
                if r not in robot_names:
                    raise self.err("unknown robot", key=f"{key}: allowed_robots"
                                   if key.startswith("line") else f"{key}.allowed_robots",
                                   value=r, fix="use one of the robot names: " + names, file=file)
            pkey = f"{key}: process_time" if key.startswith("line") else f"{key}.process_time"
            for r in t.process_time:
                if r != "*" and r not in robot_names:
                    raise self.err("process time for an unknown robot", key=pkey, value=r,
                                   fix=f"use robot names ({names}) or '*' for any robot",
                                   file=file)
            if "*" not in t.process_time:
                allowed = t.allowed_robots if t.allowed_robots is not None else sorted(robot_names)
                missing = [r for r in allowed if r not in t.process_time]
                if missing:
                    raise self.err(f"no process time for robot {missing[0]}"
                                   + (f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""),
                                   key=pkey, fix=f"add {missing[0]} or '*' (any robot) to "
                                                 "process_time", file=file)

    def check_bases(self, robots, env):
        """Robot placements no station can mean: two bases (nearly) at one place, a base origin
        inside an environment shape (a box, cylinder, capsule or sphere; a base standing on a
        pedestal or table has its origin on the surface, which is fine)."""
        for i, a in enumerate(robots):
            pa = a.T_world_base[:3, 3]
            for b in robots[i + 1:]:
                d = float(np.linalg.norm(pa - b.T_world_base[:3, 3]))
                if d < MIN_BASE_DISTANCE:
                    raise self.err(f"robots {a.name} and {b.name} stand on the same base: their "
                                   f"base origins are {d:.3f} m apart (minimum "
                                   f"{MIN_BASE_DISTANCE} m)", key=f"robots[{i}].base",
                                   fix="move one robot's base (base.xyz)")
            for s in env:
                depth = inside_depth(s, pa)
                if depth > BASE_INSIDE_TOLERANCE:
                    raise self.err(f"the base of robot {a.name} is {depth:.3f} m inside "
                                   f"{s.kind} '{s.name}'", key=f"robots[{i}].base.xyz",
                                   value=[round(float(v), 4) for v in pa],
                                   fix=f"place the base on the surface of '{s.name}' or outside it")

    def precedences(self, task_names: set[str]) -> tuple[Precedence, ...]:
        out = []
        for i, p in enumerate(self.doc.precedences):
            for k in ("before", "after"):
                v = getattr(p, k)
                if v not in task_names:
                    raise self.err("precedence refers to an unknown task",
                                   key=f"precedences[{i}].{k}", value=v,
                                   fix="use the name of a task of this station")
            if p.before == p.after:
                raise self.err("a task cannot precede itself", key=f"precedences[{i}]",
                               value=p.before, fix="remove this precedence")
            out.append(Precedence(p.before, p.after, p.same_robot))
        cycle = find_cycle([(p.before, p.after) for p in out])
        if cycle:
            raise self.err("cyclic precedence", key="precedences", value=" -> ".join(cycle),
                           fix="remove one precedence of the cycle")
        return tuple(out)


def rotation_count(rot_range, rot_step: float) -> int:
    """Number of angles `robocell.taskplan.rotation_samples` gives (without building them)."""
    lo, hi = float(rot_range[0]), float(rot_range[1])
    span = hi - lo
    if span <= 1e-12:
        return 1
    if span >= 2 * math.pi - 1e-9:
        return max(1, math.ceil(2 * math.pi / rot_step - 1e-9))
    return math.ceil(span / rot_step - 1e-9) + 1


def tilt_count(cone_angle: float, cone_step: float, cap: int = 10 ** 9) -> int:
    """Number of view directions `robocell.taskplan.tilt_samples` gives (stops counting above
    `cap`)."""
    if cone_angle <= 0 or cone_step <= 0:
        return 1
    n_rings = math.ceil(cone_angle / cone_step - 1e-9)
    if n_rings > cap:
        return n_rings
    n = 1
    for k in range(1, n_rings + 1):
        theta = cone_angle * k / n_rings
        n += max(3, math.ceil(2 * math.pi * math.sin(theta) / cone_step - 1e-9))
        if n > cap:
            break
    return n


def inside_depth(shape: Shape, p) -> float:
    """How deep (m) the world point p lies inside a primitive environment shape (<= 0: outside
    or on the surface; meshes: 0, they are surfaces)."""
    T = np.asarray(shape.T, float)
    q = T[:3, :3].T @ (np.asarray(p, float) - T[:3, 3])
    if shape.kind == "box":
        return float(np.min(np.asarray(shape.size) / 2 - np.abs(q)))
    if shape.kind == "sphere":
        return float(shape.radius - np.linalg.norm(q))
    if shape.kind == "cylinder":
        return float(min(shape.radius - math.hypot(q[0], q[1]), shape.length / 2 - abs(q[2])))
    if shape.kind == "capsule":
        z = min(max(q[2], -shape.length / 2), shape.length / 2)
        return float(shape.radius - math.dist(q, (0.0, 0.0, z)))
    return 0.0


def _is_float(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def find_cycle(edges: list[tuple[str, str]]) -> list[str] | None:
    """A cycle of the directed graph as a node list (first node repeated at the end), or None."""
    succ: dict[str, list[str]] = {}
    for a, b in edges:
        succ.setdefault(a, []).append(b)
    color: dict[str, int] = {}
    for root in sorted(succ):
        if color.get(root):
            continue
        stack = [(root, iter(succ.get(root, ())))]
        path = [root]
        color[root] = 1
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                stack.pop()
                path.pop()
                color[node] = 2
            elif color.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            elif not color.get(nxt):
                color[nxt] = 1
                path.append(nxt)
                stack.append((nxt, iter(succ.get(nxt, ()))))
    return None


def load_mesh(path: Path, *, file=None, key=None, value=None) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) float and faces (m, 3) int of an STL/OBJ/GLB file (scenes concatenated)."""
    if not path.is_file():
        raise StationError("mesh file not found", file=file, key=key, value=value or str(path),
                           fix="give an STL, OBJ or GLB path relative to the station file")
    if path.suffix.lower() not in (".stl", ".obj", ".glb", ".gltf", ".ply", ".off"):
        raise StationError("unsupported mesh format", file=file, key=key, value=value,
                           fix="use an STL, OBJ or GLB file")
    _check_size(path, MAX_MESH_BYTES, "mesh file", file=file, key=key, value=value)
    corrupt = dict(file=file, key=key, value=value,
                   fix="export the mesh again as STL, OBJ or GLB")
    if path.suffix.lower() == ".stl":
        _check_stl(path, corrupt)
    import trimesh
    try:
        mesh = trimesh.load(str(path), force="mesh")
    except Exception as exc:  # trimesh raises many exception types on bad files (even ImportError
        # when a corrupt file sends it to a reader that needs an optional module): never echo them
        raise StationError("cannot read the mesh: the file is corrupt or not a triangle mesh of "
                           f"its format ({path.suffix.lower()[1:].upper()})", **corrupt) from None
    vertices = np.asarray(getattr(mesh, "vertices", np.empty((0, 3))), dtype=float)
    faces = np.asarray(getattr(mesh, "faces", np.empty((0, 3))), dtype=np.int64)
    if len(vertices) < 3 or len(faces) < 1:
        raise StationError("the mesh has no triangles", file=file, key=key, value=value,
                           fix="export a triangle mesh")
    return vertices, faces


def _check_stl(path: Path, where: dict) -> None:
    """A binary STL must have 84 + 50 x (triangle count) bytes; an ASCII STL starts with 'solid'
    and has 'facet' lines (trimesh gives its own errors for those)."""
    size = path.stat().st_size
    with path.open("rb") as fh:
        head = fh.read(84)
        ascii_ = head[:5].lower() == b"solid" and b"facet" in fh.read(4096) + head
    if ascii_:
        return
    if size < 84:
        raise StationError(f"corrupt STL: {size} bytes, shorter than the 84-byte header",
                           **where)
    count = int.from_bytes(head[80:84], "little")
    if size != 84 + 50 * count:
        raise StationError(f"corrupt STL: the header announces {count} triangles "
                           f"({84 + 50 * count} bytes), the file has {size} bytes", **where)
