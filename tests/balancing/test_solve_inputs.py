"""The `robocell solve` inputs of issue 26: one clear line naming file and line or key, exit 2
for bad input, exit 1 for a real finding (infeasible), and no wasted work."""
import json
import time

import numpy as np
import pytest

from robocell.cli import main

TSP = ("NAME : m\nTYPE : {type}\nDIMENSION : {dim}\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n"
       "1 0 0\n2 10 0\n3 0 10\n4 100 0\n{extra}EOF\n")


def _solve(capsys, tmp_path, kind, name, text, *extra):
    f = tmp_path / name
    f.write_text(text)
    code = main(["solve", kind, str(f), "--time-limit", "2", *extra])
    out = capsys.readouterr()
    return code, out.err, out.out


def _one_line(err, *words):
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err, (w, err)


def test_routing_cost_not_a_number(tmp_path, capsys):
    data = {"robots": [{"name": "R1", "cost": [[0, "x"], [1, 0]]}],
            "tasks": [{"name": "A", "alternatives": {"R1": [1]}}]}
    code, err, _ = _solve(capsys, tmp_path, "routing", "r.json", json.dumps(data))
    assert code == 2
    _one_line(err, "r.json", "robots[0].cost", "'x'")


def test_routing_precedence_cycle_is_a_cycle(tmp_path, capsys):
    data = {"robots": [{"name": "R1", "cost": np.ones((3, 3)).tolist()}],
            "tasks": [{"name": "A", "alternatives": {"R1": [1]}}, {"name": "B", "alternatives": {"R1": [2]}}],
            "precedences": [["A", "B"], ["B", "A"]]}
    for method in ("auto", "ortools"):
        code, err, _ = _solve(capsys, tmp_path, "routing", "r.json", json.dumps(data), "--method", method)
        assert code == 2
        _one_line(err, "r.json", "cycle", "A -> B -> A")
        assert "--method" not in err


def test_rcmax_negative_time_names_the_line(tmp_path, capsys):
    code, err, _ = _solve(capsys, tmp_path, "rcmax", "j.txt", "2 2 1\n2\n0 5 1 3\n\n0 4 1 -2\n")
    assert code == 2
    _one_line(err, "j.txt", "line 5", "-2")


def test_rcmax_nan_is_reported(tmp_path, capsys):
    code, err, _ = _solve(capsys, tmp_path, "rcmax", "j.json", '{"times": [[1, 2], [NaN, 3]]}')
    assert code == 2
    _one_line(err, "j.json", "times[1][0]", "NaN")


def test_rcmax_task_without_machine_is_an_input_error(tmp_path, capsys):
    code, err, _ = _solve(capsys, tmp_path, "rcmax", "j.json", '{"times": [[1, 2], [null, null]]}')
    assert code == 2
    _one_line(err, "j.json", "times[1]", "no allowed machine")


def test_rcmax_infeasible_by_conflicts_is_exit_1(tmp_path, capsys):
    data = {"times": [[1, None], [1, None]], "conflicts": [[[0, 0, 0], [1, 0, 0]]]}
    code, err, out = _solve(capsys, tmp_path, "rcmax", "j.json", json.dumps(data), "--method", "cpsat")
    assert code == 1, (out, err)
    assert "infeasible" in out


def test_sop_row_count_not_dimension(tmp_path, capsys):
    text = ("NAME : s\nTYPE : SOP\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EXPLICIT\n"
            "EDGE_WEIGHT_FORMAT : FULL_MATRIX\nEDGE_WEIGHT_SECTION\n4\n0 1 1 1\n-1 0 1 1\n"
            "-1 1 0 1\n-1 -1 -1 0\nEOF\n")
    code, err, _ = _solve(capsys, tmp_path, "sop", "s.sop", text)
    assert code == 2
    _one_line(err, "s.sop", "DIMENSION 3", "4 x 4")
    assert "cycle" not in err


def test_huge_dimension_refused_by_the_work_it_implies(tmp_path, capsys):
    t0 = time.perf_counter()
    code, err, _ = _solve(capsys, tmp_path, "tsp", "big.tsp",
                          TSP.format(type="TSP", dim="999999999999", extra=""))
    assert code == 2 and time.perf_counter() - t0 < 2
    _one_line(err, "big.tsp", "DIMENSION", "limit")
    code, err, _ = _solve(capsys, tmp_path, "tsp", "big.tsp", TSP.format(type="TSP", dim="1500000", extra=""))
    assert code == 2
    _one_line(err, "NODE_COORD_SECTION has 12 numbers")


def test_mtsp_refuses_gtsp_files(tmp_path, capsys):
    sets = "GTSP_SETS : 2\nGTSP_SET_SECTION\n1 1 2 -1\n2 3 4 -1\n"
    code, err, _ = _solve(capsys, tmp_path, "mtsp", "g.gtsp", TSP.format(type="GTSP", dim=4, extra=sets),
                          "--robots", "2")
    assert code == 2
    _one_line(err, "g.gtsp", "clusters", "robocell solve gtsp")


def test_mtsp_stops_when_its_bound_proves_optimality():
    from robocell.balancing.mtsp import solve_mtsp
    xy = np.array([[0, 0], [10, 0], [0, 10], [100, 0]], float)
    c = np.round(np.linalg.norm(xy[:, None] - xy[None], axis=2))
    solve_mtsp(c, 2, time_limit=0.5)        # (compiled kernels loaded)
    t0 = time.perf_counter()
    res = solve_mtsp(c, 2, time_limit=20)
    assert time.perf_counter() - t0 < 2
    assert res.status.value == "optimal" and res.objective == res.bound == 200
    assert res.stats["stopped"] == "bound"
