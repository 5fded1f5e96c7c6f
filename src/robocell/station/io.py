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


def read_document(path: Path) -> dict:
    file = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise StationError("station file not found", file=file, fix="check the path") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise StationError(f"cannot read the file ({exc.__class__.__name__})", file=file,
                           fix="give a UTF-8 YAML or JSON text file") from None
    try:
        if path.suffix.lower() == ".json":
            data = json.loads(text)
        else:
            data = yaml.safe_load(text)
    except json.JSONDecodeError as exc:
        raise StationError(f"invalid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}",
                           file=file, fix="fix the JSON syntax") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise StationError(f"invalid YAML{where}: {problem}", file=file,
                           fix="fix the YAML syntax (indentation, ':' after keys, quoting)") from None
    if not isinstance(data, dict):
        raise StationError("a station file must be a mapping at the top level", file=file,
                           value=type(data).__name__, fix="start with 'name:', 'robots:', ...")
    return data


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
        want = err.get("ctx", {}).get("min_length") or err.get("ctx", {}).get("max_length")
        return StationError(f"wrong length: {err['msg']}", file=file, key=key, value=value,
                            fix=f"give a list of {want} numbers" if want else "fix the length")
    if etype == "literal_error":
        return StationError("value not allowed", file=file, key=key, value=value,
                            fix=err["msg"].replace("Input should be", "use"))
    if etype == "value_error":
        msg = err["msg"].removeprefix("Value error, ")
        return StationError(msg, file=file, key=key, fix="see docs/station.md")
    if etype in ("greater_than", "greater_than_equal"):
        return StationError(err["msg"].lower(), file=file, key=key, value=value,
                            fix="give a positive value in SI units (m, s, rad)")
    if etype == "string_pattern_mismatch":
        return StationError("invalid name", file=file, key=key, value=value,
                            fix="use letters, digits, '_', '-', '.' only")
    for t, hint in _TYPE_HINTS.items():
        if etype.startswith(t):
            return StationError(f"wrong type: expected {hint}", file=file, key=key, value=value,
                                fix=f"write {hint} here")
    return StationError(err["msg"], file=file, key=key, value=value, fix="see docs/station.md")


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
        tasks = [self.task(t, f"tasks[{i}]", doc.task_defaults) for i, t in enumerate(doc.tasks)]
        for i, tf in enumerate(doc.task_files):
            tasks.extend(self.csv_tasks(tf, f"task_files[{i}]"))
        self.unique([t.name for t in tasks], "tasks", "task")
        if not tasks:
            raise self.err("the station has no tasks", key="tasks",
                           fix="add tasks under 'tasks:' or a CSV file under 'task_files:'")
        self.check_task_robots(tasks, set(names))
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

    # robots ---------------------------------------------------------------------------------
    def robot(self, r: S.RobotFile, i: int) -> RobotSetup:
        key = f"robots[{i}]"
        urdf_path = None
        if r.model.lower().endswith(".urdf"):
            path = (self.base_dir / r.model)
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
            raise self.err(f"cannot parse the URDF: {str(exc).splitlines()[0]}", key=key,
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
        path = self.base_dir / s.file
        vertices, faces = load_mesh(path, file=self.file, key=f"{key}.file", value=s.file)
        return Shape(name, "mesh", T, mesh_path=str(path), vertices=vertices * s.scale,
                     faces=faces, role=role)

    # tasks ----------------------------------------------------------------------------------
    def task(self, t: S.TaskFile, key: str, defaults: S.TaskDefaults, file=None) -> Task:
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
        return Task(name=t.name, T_world_task=T, process_time=ptime,
                    allowed_robots=tuple(allowed) if allowed is not None else None,
                    rot_range=(float(rot_range[0]), float(rot_range[1])),
                    rot_step=float(pick("rot_step", math.pi / 6)), group=pick("group"),
                    kind=kind, standoff=standoff, cone_angle=float(pick("cone_angle", 0.0)),
                    cone_step=float(pick("cone_step", 0.0)))

    def csv_tasks(self, tf: S.TaskCsvFile, key: str) -> list[Task]:
        path = self.base_dir / tf.file
        cfile = str(path)
        if not path.is_file():
            raise self.err("CSV task file not found", key=f"{key}.file", value=tf.file,
                           fix="give a path relative to the station file")
        tasks = []
        with path.open(newline="", encoding="utf-8") as fh:
            for lineno, row in enumerate(csv.reader(fh), start=1):
                cells = [c.strip() for c in row]
                if not cells or not any(cells) or cells[0].startswith("#"):
                    continue
                if cells[0].lower() == "name":
                    continue
                where = f"line {lineno}"
                if len(cells) not in (7, 8):
                    raise StationError(f"expected 7 or 8 columns, found {len(cells)}", file=cfile,
                                       key=where, value=",".join(row),
                                       fix="write name,x,y,z,nx,ny,nz[,process_time]")
                try:
                    nums = [float(c) for c in cells[1:]]
                except ValueError:
                    bad = next(c for c in cells[1:] if not _is_float(c))
                    raise StationError("not a number", file=cfile, key=where, value=bad,
                                       fix="write name,x,y,z,nx,ny,nz[,process_time] with numbers "
                                           "(use '.' as the decimal point)") from None
                if not all(math.isfinite(v) for v in nums):
                    raise StationError("not a finite number", file=cfile, key=where,
                                       value=",".join(row), fix="give finite numbers")
                entry = {"name": cells[0],
                         ("feature" if (tf.defaults.kind == "inspect") else "position"):
                             [v * tf.scale for v in nums[0:3]],
                         tf.vector: nums[3:6]}
                if len(nums) == 7:
                    entry["process_time"] = nums[6]
                try:
                    tfile = S.TaskFile.model_validate(entry)
                except ValidationError as exc:
                    e = _pydantic_error(exc, entry, cfile)
                    raise StationError(f"{e}".split(": ", 1)[-1], file=cfile, key=where,
                                       value=",".join(row),
                                       fix="names use letters, digits, '_', '-', '.'; process "
                                           "time > 0") from None
                tasks.append(self.task(tfile, where, tf.defaults, file=cfile))
        if not tasks:
            raise StationError("the CSV file has no task lines", file=cfile,
                               fix="add lines name,x,y,z,nx,ny,nz[,process_time]")
        return tasks

    def check_task_robots(self, tasks, robot_names: set[str]):
        for i, t in enumerate(tasks):
            for r in t.allowed_robots or ():
                if r not in robot_names:
                    raise self.err(f"task {t.name} refers to an unknown robot",
                                   key=f"task {t.name}: allowed_robots", value=r,
                                   fix="use one of the robot names: " + ", ".join(sorted(robot_names)))
            for r in t.process_time:
                if r != "*" and r not in robot_names:
                    raise self.err(f"task {t.name} gives a process time for an unknown robot",
                                   key=f"task {t.name}: process_time", value=r,
                                   fix="use robot names (" + ", ".join(sorted(robot_names))
                                       + ") or '*' for any robot")
            if "*" not in t.process_time:
                allowed = t.allowed_robots if t.allowed_robots is not None else sorted(robot_names)
                missing = [r for r in allowed if r not in t.process_time]
                if missing:
                    raise self.err(f"task {t.name} has no process time for robot {missing[0]}",
                                   key=f"task {t.name}: process_time", value=t.process_time,
                                   fix="add that robot or '*' (any robot) to process_time")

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
    import trimesh
    try:
        mesh = trimesh.load(str(path), force="mesh")
    except Exception as exc:  # trimesh raises many exception types on bad files
        raise StationError(f"cannot read the mesh ({exc.__class__.__name__})", file=file, key=key,
                           value=value, fix="export the mesh again as STL, OBJ or GLB") from None
    vertices = np.asarray(getattr(mesh, "vertices", np.empty((0, 3))), dtype=float)
    faces = np.asarray(getattr(mesh, "faces", np.empty((0, 3))), dtype=np.int64)
    if len(vertices) < 3 or len(faces) < 1:
        raise StationError("the mesh has no triangles", file=file, key=key, value=value,
                           fix="export a triangle mesh")
    return vertices, faces
