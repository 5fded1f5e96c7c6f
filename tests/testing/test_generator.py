"""The station generator and the corpus (robocell.testing): validity, determinism, errors, CLI."""
import copy
import json

import pytest
import yaml

from robocell.errors import StationError
from robocell.station.io import load_station, station_from_dict
from robocell.station.schema import SCHEMA_PATH
from robocell.testing import CORPUS, corpus_station, generate_station, validate_document
from robocell.testing.stations import write_station

jsonschema = pytest.importorskip("jsonschema")

_DOCS = {}


def _corpus_doc(name):  # generate each corpus station once per test session (~10 s for all 40)
    if name not in _DOCS:
        _DOCS[name] = corpus_station(name)
    return copy.deepcopy(_DOCS[name])


@pytest.fixture(scope="module")
def validator():
    return jsonschema.Draft202012Validator(json.loads(SCHEMA_PATH.read_text()))


def test_corpus_shape():
    names = [e[0] for e in CORPUS]
    assert len(set(names)) == len(names) >= 40
    small = [e for e in CORPUS if 2 <= e[1] <= 4 and 10 <= e[2] <= 60]
    large = [e for e in CORPUS if 6 <= e[1] <= 10 and 80 <= e[2] <= 200]
    assert len(small) >= 30 and len(large) >= 10


@pytest.mark.parametrize("name", [e[0] for e in CORPUS])
def test_corpus_station_valid(name, validator):
    entry = next(e for e in CORPUS if e[0] == name)
    doc = _corpus_doc(name)
    errors = list(validator.iter_errors(doc))
    assert not errors, errors[0].message
    st = station_from_dict(doc, file=name)
    assert len(st.robots) == entry[1] and len(st.tasks) == entry[2]
    assert [r.name for r in st.robots] == [f"R{i}" for i in range(1, entry[1] + 1)]
    assert [t.name for t in st.tasks] == [f"T{i:03d}" for i in range(1, entry[2] + 1)]


def test_hard_cases_present():
    """Over the corpus: several makers, tools with tilted TCPs, allowed_robots, per-robot times,
    precedences with same_robot true/false/omitted, pedestals, blocking homes requested."""
    makers, tools, allowed, per_robot, modes, pedestals = set(), set(), 0, 0, set(), 0
    for name, *_ in CORPUS:
        doc = _corpus_doc(name)
        makers |= {r["model"].split("_")[0] for r in doc["robots"]}
        tools |= set(doc["tools"])
        allowed += sum("allowed_robots" in t for t in doc["tasks"])
        per_robot += sum(isinstance(t["process_time"], dict) for t in doc["tasks"])
        modes |= {p.get("same_robot") for p in doc.get("precedences", [])}
        pedestals += sum(e["name"].startswith("pedestal") for e in doc["environment"])
    assert makers == {"abb", "kuka", "fanuc"}
    assert tools == {"stud_gun", "stud_gun_angled", "spot_gun"}
    assert allowed > 50 and per_robot > 50 and pedestals > 10
    assert modes == {True, False, None}


def test_deterministic():
    a = generate_station(4, 30, 7)
    assert a == generate_station(4, 30, 7)
    assert a != generate_station(4, 30, 8)
    assert yaml.safe_dump(a) == yaml.safe_dump(generate_station(4, 30, 7))


@pytest.mark.parametrize("args", [(1, 10, 0), (11, 10, 0), (4, 0, 0), (4, 401, 0), (4, 10, -1),
                                  (4.5, 10, 0)])
def test_bad_arguments(args):
    with pytest.raises(StationError):
        generate_station(*args)


def test_bad_option():
    with pytest.raises(StationError, match="unknown generator option"):
        generate_station(3, 10, 0, rooof=True)
    with pytest.raises(StationError):
        corpus_station("no-such-entry")


def test_write_missing_dir(tmp_path):
    with pytest.raises(StationError) as exc:
        write_station(generate_station(2, 5, 0), tmp_path / "missing" / "x.yaml")
    assert exc.value.key == "--out" and exc.value.fix


def test_cli_writes_station(tmp_path, capsys):
    from robocell.cli import main
    out = tmp_path / "gen.yaml"
    assert main(["generate-station", "--robots", "3", "--tasks", "12", "--seed", "5",
                 "--out", str(out)]) == 0
    st = load_station(out)
    assert len(st.robots) == 3 and len(st.tasks) == 12
    assert not list(tmp_path.glob(".*tmp"))  # the temporary file was renamed
    out2 = tmp_path / "c.yaml"
    assert main(["generate-station", "--corpus", "small-01", "--out", str(out2)]) == 0
    assert load_station(out2).name == "corpus-small-01"


def test_cli_errors(tmp_path, capsys):
    from robocell.cli import main
    assert main(["generate-station", "--robots", "12", "--tasks", "10",
                 "--out", str(tmp_path / "x.yaml")]) == 2
    assert main(["generate-station", "--robots", "3", "--tasks", "10",
                 "--out", str(tmp_path / "no" / "x.yaml")]) == 2
    assert main(["generate-station", "--corpus", "nope", "--out", str(tmp_path / "x.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.count("robocell: error:") == 3
    assert not (tmp_path / "x.yaml").exists()


@pytest.mark.parametrize("name", ["small-04", "small-25"])
def test_mostly_reachable(name):
    from robocell.taskplan import plan_tasks
    st = validate_document(_corpus_doc(name))
    plan = plan_tasks(st, raise_unreachable=False)
    per_task = plan.reachable.sum(axis=1)
    assert (per_task >= 1).mean() >= 0.9
