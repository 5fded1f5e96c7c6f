"""Issue 26, station input: every bad input ends in one StationError line naming the key, fast.

One test per class: memory and time, numbers and types, geometry, files, the 8-robot station
findings (the property-based test of the loader is test_station_loader_property.py).
"""
from __future__ import annotations

import copy
import json
import math
import time

import pytest
import yaml

from robocell.cli import main
from robocell.errors import StationError
from robocell.station import builtin
from robocell.station.io import (MAX_FRAMES_PER_TASK, load_station, parse_document,
                                 station_from_dict)


def _doc():
    d = builtin.builtin_document("cell-2r")
    d.setdefault("requirements", {})
    return d


def _refused(doc, tmp_path, *words):
    with pytest.raises(StationError) as exc:
        station_from_dict(doc, file="s.yaml", base_dir=tmp_path)
    msg = str(exc.value)
    assert msg.startswith("s.yaml: ") and "\n" not in msg and ";" in msg, msg
    for w in words:
        assert w in msg, msg
    return msg


# memory and time ---------------------------------------------------------------------------

def test_memory_and_time_limits(tmp_path):
    # billion laughs: refused before anything is expanded, with a short message
    lines = ["a: &a [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 10):
        p, c = chr(96 + i), chr(97 + i)
        lines.append(f"{c}: &{c} [" + ", ".join([f"*{p}"] * 10) + "]")
    f = tmp_path / "laughs.yaml"
    f.write_text("\n".join(lines) + "\n")
    t = time.perf_counter()
    with pytest.raises(StationError) as exc:
        load_station(f)
    assert time.perf_counter() - t < 2
    assert "expands to more than" in str(exc.value) and len(str(exc.value)) < 300
    many = "a: &a 1\nb: [" + ", ".join(["*a"] * 1500) + "]\n"
    with pytest.raises(StationError, match="more than 1000 YAML aliases"):
        parse_document(many, file="x.yaml")
    with pytest.raises(StationError, match="contains it"):
        parse_document("a: &a [*a]\n", file="x.yaml")
    with pytest.raises(StationError, match="nested"):
        parse_document("a: " + "[" * 3000 + "]" * 3000, file="x.yaml")
    with pytest.raises(StationError, match="nested"):
        parse_document("[" * 100000 + "]" * 100000, file="x.json", json_format=True)
    # sampling work: key, value, implied frames and the limit
    d = _doc()
    d["tasks"][0].update(rot_range_deg=[-180, 180], rot_step_deg=1e-6)
    msg = _refused(d, tmp_path, "tasks[0].rot_step_deg", "1e-06", "360000000 tool frames",
                   f"limit of {MAX_FRAMES_PER_TASK}")
    d = _doc()
    d["tasks"][0].update(kind="inspect", feature=d["tasks"][0].pop("position"), standoff=0.3,
                         cone_angle_deg=15, cone_step_deg=1e-4)
    _refused(d, tmp_path, "tasks[0].cone_step_deg", "view directions", "limit")
    d = _doc()
    d["task_defaults"]["rot_step_deg"] = 0.01
    _refused(d, tmp_path, "task_defaults.rot_step_deg", "36000")
    # file size
    big = tmp_path / "big.yaml"
    big.write_text("name: x\n" + "#" * 11_000_000 + "\n")
    with pytest.raises(StationError, match="more than the limit of 10000000 bytes"):
        load_station(big)
    assert msg.count("\n") == 0


# numbers and types -------------------------------------------------------------------------

NUMBERS = [
    (("tasks", 0, "position", 0), math.nan, "tasks[0].position[0]", "not a finite number"),
    (("requirements", "clearance_robot_robot"), math.inf, "clearance_robot_robot", "finite"),
    (("robots", 0, "base", "xyz", 0), 1e308, "robots[0].base.xyz[0]", "+-100 m"),
    (("requirements", "clearance_robot_env"), True, "clearance_robot_env", "not true/false"),
    (("requirements", "clearance_robot_env"), "0.02", "clearance_robot_env", "not a string"),
    (("tasks", 0, "process_time"), "1.2", "tasks[0].process_time", "expected a number"),
    (("robots", 1, "home_deg", 2), math.nan, "robots[1].home_deg", "not a finite number"),
    (("robots", 0, "base", "rpy_deg"), None, "robots[0].base", "zero quaternion"),
]


@pytest.mark.parametrize("path,value,key,words", NUMBERS, ids=[n[2] + "-" + n[3] for n in NUMBERS])
def test_numbers_and_types(tmp_path, path, value, key, words):
    d = _doc()
    cur = d
    for k in path[:-1]:
        cur = cur[k]
    if words == "zero quaternion":
        cur.pop("rpy_deg")
        cur["quat_wxyz"] = [0, 0, 0, 0]
    else:
        cur[path[-1]] = value
    msg = _refused(d, tmp_path, key, words)
    assert "array(" not in msg and "T_world" not in msg


def test_duplicate_keys_refused(tmp_path):
    f = tmp_path / "dup.yaml"
    f.write_text("name: a\nrobots: []\nname: b\n")
    with pytest.raises(StationError, match=r"dup.yaml: duplicate key 'name' at line 3"):
        load_station(f)
    g = tmp_path / "dup.json"
    g.write_text('{"name": "a", "name": "b"}')
    with pytest.raises(StationError, match="duplicate key 'name'"):
        load_station(g)
    # YAML merge keys are not duplicates
    assert parse_document("a: &b {x: 1}\nc:\n  <<: *b\n  x: 2\n")["c"] == {"x": 2}


# geometry check should catch --------------------------------------------------------------

def test_geometry_bases(tmp_path, capsys):
    d = _doc()
    d["robots"][1]["base"] = copy.deepcopy(d["robots"][0]["base"])
    _refused(d, tmp_path, "robots R1 and R2 stand on the same base", "robots[0].base")
    d = _doc()
    d["robots"][0]["base"]["xyz"] = [0.0, 0.0, 0.4]            # inside the table
    _refused(d, tmp_path, "robots[0].base.xyz", "base of robot R1", "inside box 'table'")
    d = _doc()
    d["robots"][0]["base"]["xyz"] = [-0.3, 0.0, 0.8]           # on the table top: fine
    station_from_dict(d, file="s.yaml", base_dir=tmp_path)
    d = _doc()
    d["robots"][1]["base"]["xyz"] = [-1.05, 0.3, 0.0]          # base links overlap: check says so
    f = tmp_path / "near.yaml"
    f.write_text(yaml.safe_dump(d))
    assert main(["check", str(f)]) == 2
    err = capsys.readouterr().err
    assert "robots[1].base: the bases of robots R1 and R2 overlap" in err
    assert len(err.strip().splitlines()) == 1


# files -------------------------------------------------------------------------------------

def test_files(tmp_path, capsys):
    (tmp_path / "cell").mkdir()
    with pytest.raises(StationError, match="is a directory"):
        load_station(tmp_path / "cell")
    d = _doc()
    d["tasks"][0]["name"] = "Schweißnaht"
    _refused(d, tmp_path, "tasks[0].name", "ASCII letters")
    for key, doc_path in (("robots", ["robots"]), ("allowed_robots", ["tasks", 0,
                                                                       "allowed_robots"])):
        d = _doc()
        cur = d
        for k in doc_path[:-1]:
            cur = cur[k]
        cur[doc_path[-1]] = []
        _refused(d, tmp_path, key, "the list is empty")
    # corrupt STL: a clear message, no exception class name
    (tmp_path / "jig.stl").write_bytes(b"\x00" * 80 + (12).to_bytes(4, "little") + b"\x01" * 100)
    d = _doc()
    d["environment"].append({"name": "jig", "kind": "mesh", "file": "jig.stl"})
    _refused(d, tmp_path, "environment[6].file", "corrupt STL")
    # path policy: inside the station folder only; contents never echoed
    secret = tmp_path / "secret.csv"
    secret.write_text("TOPSECRET,1,2\n")
    inner = tmp_path / "cell"
    for name in ("../secret.csv", str(secret), "a/../../secret.csv"):
        d = _doc()
        d["task_files"] = [{"file": name}]
        with pytest.raises(StationError) as exc:
            station_from_dict(d, file="s.yaml", base_dir=inner)
        assert "leaves the station file's folder" in str(exc.value)
    (inner / "bad.csv").write_text("TOPSECRET,1,2\nB,1,2,x,0,0,1\n")
    d = _doc()
    d["task_files"] = [{"file": "bad.csv", "defaults": {"process_time": 1}}]
    with pytest.raises(StationError) as exc:
        station_from_dict(d, file="s.yaml", base_dir=inner)
    assert "TOPSECRET" not in str(exc.value) and "line 1" in str(exc.value)
    (inner / "bad.csv").write_text("B,1,2,x,0,0,1\n")
    with pytest.raises(StationError) as exc:
        station_from_dict(d, file="s.yaml", base_dir=inner)
    assert "line 1: column z: not a number" in str(exc.value)


# found on the 8-robot station --------------------------------------------------------------

def test_one_clearance_and_lost_robot(tmp_path, capsys):
    """A plate 5 mm under link 1 of R1 (not under its base origin): the homes and the tasks are
    checked with the same clearance, and check names the robot, the link and the shape."""
    from robocell.station.cli import home_problems
    from robocell.taskplan.plan import DEFAULT_MARGIN, required_env_clearance
    from robocell.kinematics import build_robot_model
    from robocell.geometry import CollisionWorld
    d = _doc()
    d["environment"].append({"name": "collar", "kind": "box", "size": [0.6, 0.6, 0.004],
                             "pose": {"xyz": [-1.05, 0, 0.152]}})
    st = station_from_dict(d, file="s.yaml", base_dir=tmp_path)
    assert required_env_clearance(st.requirements) == pytest.approx(0.01 + DEFAULT_MARGIN)
    models = {r.name: build_robot_model(r) for r in st.robots}
    problems = home_problems(st, CollisionWorld(st, models))
    assert any("home of R1: link 1" in p and "'collar'" in p and "0.0110 m" in p
               for p in problems), problems
    f = tmp_path / "collar.yaml"
    f.write_text(yaml.safe_dump(d))
    assert main(["check", str(f)]) == 1
    err = capsys.readouterr().err
    assert "robot R1 has no configuration for any of its 10 tasks" in err
    assert "link 1" in err and "'collar'" in err and "(required 0.0110 m)" in err


def test_unreachable_summary_and_verbose(tmp_path, capsys):
    d = _doc()
    for i in range(5):
        d["tasks"][i]["position"] = [0.0, 3.0 + 0.1 * i, 0.9]
    f = tmp_path / "far.yaml"
    f.write_text(yaml.safe_dump(d))
    assert main(["check", str(f)]) == 1
    err = capsys.readouterr().err
    line = [x for x in err.splitlines() if x.startswith("robocell: error:")][0]
    assert "5 task(s)" in line and "P01 (closest: R" in line and "and 2 more" in line
    assert "--verbose" in line and len(line) < 600
    assert main(["check", str(f), "--verbose"]) == 1
    err = capsys.readouterr().err
    assert all(f"P0{i + 1} [R1:" in err for i in range(5))


def test_missing_process_time_key_path(tmp_path):
    d = _doc()
    d["tasks"][3]["process_time"] = {"R1": 1.0}
    msg = _refused(d, tmp_path, "tasks[3].process_time: no process time for robot R2")
    assert msg.count(d["tasks"][3]["name"]) == 0


def test_sampling_counts_match_task_frames():
    """The loader's work estimate counts exactly the frames task planning samples."""
    from robocell.station.io import rotation_count, tilt_count
    from robocell.taskplan.plan import rotation_samples, tilt_samples
    for rr, step in (((0, 0), 0.5), ((-math.pi, math.pi), math.radians(45)),
                     ((-1.0, 0.3), 0.07), ((0, 2 * math.pi), 0.001)):
        assert rotation_count(rr, step) == len(rotation_samples(rr, step))
    for ca, cs in ((0, 0), (math.radians(15), math.radians(7.5)), (0.7, 0.01), (1.5, 0.3)):
        assert tilt_count(ca, cs) == len(tilt_samples(ca, cs))


def test_cli_bad_input_exit_2_one_line(tmp_path, capsys):
    d = _doc()
    d["tasks"][0]["position"][2] = math.nan
    bad = tmp_path / "nan.json"
    bad.write_text(json.dumps(d))
    laughs = tmp_path / "laughs.yaml"
    laughs.write_text("a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + "".join(
        f"{c}: &{c} [" + ", ".join([f"*{p}"] * 10) + "]\n"
        for p, c in zip("abcdefghi", "bcdefghij")))
    before = sorted(p.name for p in tmp_path.iterdir())
    for target in (bad, laughs, tmp_path):
        assert main(["check", str(target)]) == 2
        out, err = capsys.readouterr()
        assert out == "" and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before
