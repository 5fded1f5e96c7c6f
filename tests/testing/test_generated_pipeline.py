"""A few small generated stations through `robocell optimize` and `robocell verify`, as a user
runs them: exit 0 with a plan that verify passes, or exit 1 with a diagnosis naming a task or a
robot (the station corpus benchmark, benchmarks/stations/run.py, does this on all 40)."""
import json
import re

import pytest

from robocell.cli import main
from robocell.testing import generate_station
from robocell.testing.stations import write_station

CASES = [(2, 8, 11), (3, 10, 12)]


@pytest.mark.slow
@pytest.mark.parametrize("robots,tasks,seed", CASES)
def test_generated_station_optimizes_and_verifies(tmp_path, capsys, robots, tasks, seed):
    path = write_station(generate_station(robots, tasks, seed), tmp_path / "station.yaml")
    out = tmp_path / "out"
    code = main(["optimize", str(path), "--out", str(out), "--time-limit", "20", "--runs", "100",
                 "--quiet"])
    err = capsys.readouterr().err
    assert code in (0, 1), err
    if code == 1:     # no plan: the message must name the cause in the station's own names
        assert re.search(r"\b(task T\d{3}|robot R\d+)\b", err), err
        return
    plan = json.loads((out / "plan.json").read_text())
    assert plan["counts"]["tasks"] == tasks
    assert plan["above_lower_bound"] is not None and plan["above_lower_bound"] >= 0
    assert main(["verify", str(path), str(out / "plan.json")]) == 0
