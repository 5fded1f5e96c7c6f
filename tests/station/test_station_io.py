"""Station files: loading, the shipped JSON Schema, and one clear error per kind of bad input."""
from __future__ import annotations

import copy
import json
import math
import shutil
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import yaml

from robocell.cli import main
from robocell.errors import StationError
from robocell.station import builtin
from robocell.station.io import find_cycle, load_station, station_from_dict
from robocell.station.schema import SCHEMA_PATH, json_schema, schema_text

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture
def example_dir(tmp_path):
    for f in EXAMPLES.iterdir():
        shutil.copy(f, tmp_path / f.name)
    return tmp_path


@pytest.fixture
def doc(example_dir):
    return yaml.safe_load((example_dir / "station.yaml").read_text())


def load(doc, example_dir):
    return station_from_dict(doc, file="station.yaml", base_dir=example_dir)


def test_schema_shipped_is_current():
    assert SCHEMA_PATH.read_text() == schema_text(), \
        "run: python -m robocell.station.schema"


def test_example_validates_against_shipped_schema(doc):
    schema = json.loads(SCHEMA_PATH.read_text())
    jsonschema.Draft202012Validator(schema).validate(doc)
    bad = copy.deepcopy(doc)
    bad["robots"][0]["speed"] = 1
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.Draft202012Validator(schema).validate(bad)


@pytest.mark.parametrize("name", builtin.builtin_names())
def test_builtin_documents_validate_against_schema(name):
    jsonschema.Draft202012Validator(json_schema()).validate(builtin.builtin_document(name))


def test_example_loads(example_dir):
    st = load_station(example_dir / "station.yaml")
    assert st.name == "example-2r"
    assert st.robot_names == ("R1", "R2")
    assert len(st.tasks) == 5 + 5           # inline + CSV
    r1 = st.robot("R1")
    assert np.allclose(r1.q_home, np.radians([0, -50, 40, 0, 30, 0]))
    assert np.allclose(r1.q_min, np.radians([-180, -95, -60, -199, -120, -399]))
    assert np.allclose(r1.T_world_base[:3, 3], [0, -1.05, 0])
    assert np.allclose(r1.T_world_base[:3, 0], [0, 1, 0], atol=1e-12)   # yaw 90 deg
    assert np.allclose(r1.tool.T_flange_tcp[:3, 3], [0, 0, 0.30])
    assert len(r1.tool.shapes) == 2
    # R2 without explicit limits gets the catalog's
    from robocell.robots.catalog import get_spec
    assert np.allclose(st.robot("R2").q_max, get_spec("abb_irb2400").q_max)
    s02 = st.task("S02")
    assert np.allclose(s02.approach, [0, 0, -1])       # normal (0,0,1) -> approach -z
    assert s02.time_for("R1") == 1.2 and s02.time_for("R2") == 1.8
    assert st.task("S03").allowed_robots == ("R2",)
    assert st.task("S03").rot_range == pytest.approx((-math.pi / 2, math.pi / 2))
    assert st.task("S01").rot_step == pytest.approx(math.radians(45))
    s04 = st.task("S04")
    assert np.allclose(s04.approach, [0, 0, -1])       # rpy (180, 0, 0)
    assert s04.group == "left"
    c01 = st.task("C01")                               # CSV in mm with surface normals
    assert np.allclose(c01.position, [-0.3, -0.15, 0.87])
    assert np.allclose(c01.approach, [0, 0, -1])
    assert c01.time_for("R1") == 1.6 and st.task("C03").time_for("R2") == 1.8
    assert [(p.before, p.after, p.same_robot) for p in st.precedences] == \
        [("S01", "S02", None), ("S04", "C01", True)]
    for t in st.tasks:                                  # task frames are proper rotations
        R = t.T_world_task[:3, :3]
        assert np.allclose(R.T @ R, np.eye(3)) and np.isclose(np.linalg.det(R), 1)


def test_json_station_and_mesh(example_dir, doc):
    import trimesh
    trimesh.creation.box(extents=(200, 100, 50)).export(example_dir / "jig.stl")
    doc["environment"].append({"name": "jig", "kind": "mesh", "file": "jig.stl", "scale": 0.001,
                               "pose": {"xyz": [0, 0, 0.5]}})
    (example_dir / "s.json").write_text(json.dumps(doc))
    st = load_station(example_dir / "s.json")
    jig = next(s for s in st.environment if s.name == "jig")
    assert jig.kind == "mesh" and jig.faces.shape == (12, 3)
    assert np.allclose(np.ptp(jig.vertices, axis=0), [0.2, 0.1, 0.05])


@pytest.mark.parametrize("ext", ["obj", "glb"])
def test_mesh_formats(doc, example_dir, ext):
    import trimesh
    trimesh.creation.icosphere(subdivisions=1, radius=0.1).export(example_dir / f"ball.{ext}")
    doc["environment"].append({"name": "ball", "kind": "mesh", "file": f"ball.{ext}",
                               "pose": {"xyz": [2, 0, 0.5]}})
    ball = next(s for s in load(doc, example_dir).environment if s.name == "ball")
    assert len(ball.faces) == 80 and np.allclose(np.linalg.norm(ball.vertices, axis=1), 0.1)


def test_inspection_task_standoff_places_camera(doc, example_dir):
    doc["tasks"] = [{"name": "F1", "kind": "inspect", "feature": [1, 0, 1], "approach": [0, 0, -1],
                     "standoff": 0.3, "cone_angle_deg": 15, "cone_step_deg": 5,
                     "process_time": 0.5}]
    doc.pop("task_files")
    doc.pop("precedences")
    t = load(doc, example_dir).task("F1")
    assert np.allclose(t.position, [1, 0, 1.3])        # camera 0.3 m back along the view axis
    assert t.cone_angle == pytest.approx(math.radians(15))


# one clear error per kind of bad input -------------------------------------------------------

def _set(path, value):
    def mut(d):
        cur = d
        for k in path[:-1]:
            cur = cur[k]
        cur[path[-1]] = value
    return mut


BAD = [
    # (label, mutation, expected key in the message, expected words)
    ("unknown top-level key", _set(["robts"], []), "robts", "unknown key"),
    ("unknown robot key", _set(["robots", 0, "speed"], 2), "robots[0].speed", "valid keys"),
    ("unknown shape key", _set(["environment", 1, "colour"], "red"), "environment[1].colour",
     "unknown key"),
    ("wrong type", _set(["robots", 0, "base", "xyz"], [0, "a", 0]), "robots[0].base.xyz[1]",
     "expected a number"),
    ("wrong length", _set(["environment", 1, "size"], [1, 2]), "environment[1].size",
     "list of 3"),
    ("unknown shape kind", _set(["environment", 1, "kind"], "cone"), "environment[1]",
     "box, cylinder"),
    ("missing mesh file", lambda d: d["environment"].append({"kind": "mesh", "file": "nope.stl"}),
     "environment[5].file", "mesh file not found"),
    ("unknown robot model", _set(["robots", 0, "model"], "abb_irb2401"), "robots[0].model",
     "did you mean abb_irb2400"),
    ("missing URDF", _set(["robots", 0, "model"], "arm.urdf"), "robots[0].model",
     "URDF file not found"),
    ("unknown tool", _set(["robots", 0, "tool"], "gun"), "robots[0].tool", "stud_gun"),
    ("task refers to unknown robot", _set(["tasks", 2, "allowed_robots"], ["R7"]),
     "allowed_robots", "'R7'"),
    ("process time for unknown robot", _set(["tasks", 1, "process_time"], {"R1": 1, "R9": 2}),
     "process_time", "'R9'"),
    ("process time missing for a robot", _set(["tasks", 1, "process_time"], {"R1": 1}),
     "process_time", "no process time for robot R2"),
    ("cyclic precedence", lambda d: d["precedences"].extend(
        [{"before": "S02", "after": "S03"}, {"before": "S03", "after": "S01"}]),
     "precedences", "S01 -> S02 -> S03 -> S01"),
    ("precedence unknown task", lambda d: d["precedences"].append({"before": "S01", "after": "X"}),
     "precedences[2].after", "unknown task"),
    ("missing required key", lambda d: d.pop("name"), "name", "missing"),
    ("both rad and deg", lambda d: d["tasks"][0].update(rot_range=[0, 1], rot_range_deg=[0, 9]),
     "tasks[0]",
     "'rot_range' or 'rot_range_deg'"),
    ("negative process time", _set(["tasks", 0, "process_time"], -1), "tasks[0].process_time",
     "greater than 0"),
    ("duplicate task", _set(["tasks", 1, "name"], "S01"), "tasks[1].name", "duplicate"),
    ("home outside limits", _set(["robots", 0, "home_deg"], [0, 0, 0, 0, 0, 999]),
     "robots[0].home_deg", "outside the joint limits"),
    ("zero approach", _set(["tasks", 0, "approach"], [0, 0, 0]), "tasks[0]", "zero length"),
    ("missing CSV file", _set(["task_files", 0, "file"], "zz.csv"), "task_files[0].file",
     "not found"),
]


@pytest.mark.parametrize("label,mutate,key,words", BAD, ids=[b[0] for b in BAD])
def test_bad_input_one_clear_error(doc, example_dir, label, mutate, key, words):
    mutate(doc)
    with pytest.raises(StationError) as exc:
        load(doc, example_dir)
    msg = str(exc.value)
    assert msg.startswith("station.yaml: "), msg
    assert key in msg and words in msg, msg
    assert ";" in msg                       # a fix is given
    assert "\n" not in msg


@pytest.mark.parametrize("content,line,words", [
    ("name,x,y,z,nx,ny,nz\nA,1,2,3,0,0,1\nB,1,2,x,0,0,1\n", "line 3", "column z: not a number;"),
    ("A,1,2,3,0,0\n", "line 1", "expected 7 or 8 columns"),
    ("# c\nA,1,2,3,0,0,0,1\n", "line 2", "zero length"),
    ("A,1,2,3,0,0,1,-2\n", "line 1", "greater than 0"),
])
def test_bad_csv_line(doc, example_dir, content, line, words):
    (example_dir / "studs.csv").write_text(content)
    with pytest.raises(StationError) as exc:
        load(doc, example_dir)
    msg = str(exc.value)
    assert msg.startswith(str(example_dir / "studs.csv") + f": {line}: "), msg
    assert words in msg, msg


def test_yaml_syntax_error_names_line(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("name: x\nrobots:\n - name: R1\n  model: y\n")
    with pytest.raises(StationError, match=r"bad.yaml: invalid YAML at line 4"):
        load_station(f)


def test_unknown_station_lists_builtins():
    with pytest.raises(StationError, match="cell-2r, stud-welding-4r, inspection-3r"):
        load_station("no-such-station")


def test_find_cycle():
    assert find_cycle([("a", "b"), ("b", "c")]) is None
    assert find_cycle([("a", "b"), ("b", "c"), ("c", "b")]) == ["b", "c", "b"]


def test_cli_bad_station_file_exit_2_one_line(doc, example_dir, capsys):
    doc["robots"][0]["model"] = "abb_irb9999"
    f = example_dir / "broken.yaml"
    f.write_text(yaml.safe_dump(doc))
    before = sorted(p.name for p in example_dir.iterdir())
    for cmd in (["check", str(f)], ["taskplan", str(f), "--json"]):
        assert main(cmd) == 2
        out, err = capsys.readouterr()
        assert out == ""
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
        assert "robots[0].model" in err and "abb_irb9999" in err
    assert sorted(p.name for p in example_dir.iterdir()) == before   # nothing written


def test_cli_stations_and_robots(capsys):
    assert main(["stations"]) == 0
    out = capsys.readouterr().out
    for name in builtin.builtin_names():
        assert name in out
    assert main(["robots", "--json"]) == 0
    robots = json.loads(capsys.readouterr().out)
    assert len(robots) >= 10 and {"abb_irb2400", "abb_irb4600_40_255"} <= {r["name"] for r in robots}


@pytest.mark.parametrize("name", builtin.builtin_names())
def test_builtin_stations_valid(name):
    st = load_station(name)
    assert st.name == name and st.source == name
    assert load_station(name) is st                      # cached, immutable
    names = set(st.robot_names)
    for t in st.tasks:
        assert set(st.allowed(t)) <= names
        for r in st.allowed(t):
            assert 0 < t.time_for(r) <= 3.0


def test_default_station_shape():
    st = load_station(builtin.DEFAULT_STATION)
    assert len(st.robots) == 4 and 40 <= len(st.tasks) <= 80
    assert all(1.0 <= t.time_for("*") <= 3.0 for t in st.tasks)
    roles = {s.role for s in st.environment}
    assert {"floor", "part", "fixture", "clamp"} <= roles
    groups = {t.group for t in st.tasks}
    assert len(groups) >= 5                                 # studs on several faces
    assert len({tuple(np.round(t.approach, 6)) for t in st.tasks}) >= 3


def test_limits_beyond_catalog_rejected(doc, example_dir):
    doc["robots"][1]["qd_max_deg"] = [1000, 150, 150, 360, 360, 450]
    with pytest.raises(StationError, match=r"robots\[1\]\.qd_max_deg: joint 1 exceeds"):
        load(doc, example_dir)


def test_urdf_robot_in_station_file(doc, example_dir):
    """A robot given as a URDF path: limits and speeds come from the URDF."""
    import sys
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "kinematics"))
    try:
        from test_kin_urdf import DATA, write_urdf
    except ImportError:
        pytest.skip("kinematics URDF test helper not available")
    if DATA is None:
        pytest.skip("robot data tables not found")
    path = write_urdf(example_dir)
    doc["robots"][1]["model"] = path.name
    st = load(doc, example_dir)
    r2 = st.robot("R2")
    assert r2.urdf_path == str(path)
    from robocell.robots.catalog import get_spec
    np.testing.assert_allclose(r2.q_min, get_spec("abb_irb2400").q_min, atol=2e-5)
    (example_dir / "broken.urdf").write_text("<robot name='x'><link name='a'/>")
    doc["robots"][1]["model"] = "broken.urdf"
    with pytest.raises(StationError, match=r"robots\[1\]\.model"):
        load(doc, example_dir)


def test_docs_show_the_shipped_example():
    doc = (Path(__file__).resolve().parents[2] / "docs" / "station.md").read_text()
    block = doc.split("## Annotated example", 1)[1].split("```yaml\n", 1)[1].split("```", 1)[0]
    assert block == (EXAMPLES / "station.yaml").read_text()


def test_inspection_kind_from_defaults(doc, example_dir):
    doc["task_defaults"] = {"kind": "inspect", "standoff": 0.25, "process_time": 0.5}
    doc["tasks"] = [{"name": "F1", "feature": [0, 0, 1], "approach": [0, 0, -1]}]
    doc.pop("task_files")
    doc.pop("precedences")
    t = load(doc, example_dir).task("F1")
    assert t.kind == "inspect" and np.allclose(t.position, [0, 0, 1.25])
    doc["task_defaults"] = {"process_time": 0.5}
    with pytest.raises(StationError, match="'feature' is only for inspection tasks"):
        load(doc, example_dir)


def test_cli_bad_option_exit_2(capsys):
    assert main(["taskplan", "cell-2r", "--max-configs", "0"]) == 2
    err = capsys.readouterr().err
    assert "--max-configs" in err and len(err.strip().splitlines()) == 1


def test_cli_stations_yaml_round_trip(tmp_path, capsys):
    assert main(["stations", "--yaml", "cell-2r"]) == 0
    f = tmp_path / "cell.yaml"
    f.write_text(capsys.readouterr().out)
    st, ref = load_station(f), load_station("cell-2r")
    assert st.task_names == ref.task_names and st.robot_names == ref.robot_names
    for a, b in zip(st.tasks, ref.tasks):
        assert np.allclose(a.T_world_task, b.T_world_task) and a.process_time == b.process_time
    assert main(["stations", "--yaml", "nope"]) == 2
