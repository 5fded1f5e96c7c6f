"""Readers: TSPLIB rounding checked against the published optimal tours; malformed files."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from robocell.errors import StationError
from robocell.sequencing import check_tour, solve_gtsp
from robocell.sequencing.formats import read_problem

DATA = Path(os.environ.get("ROBOCELL_DATA", Path(__file__).parents[2] / "../shared/data"))
needs_data = pytest.mark.skipif(not (DATA / "tsplib").is_dir(),
                                reason=f"public benchmark data not found at {DATA} (set ROBOCELL_DATA)")


def read_opt_tour(path):
    toks = path.read_text().split("TOUR_SECTION")[1].split()
    out = []
    for t in toks:
        if t in ("-1", "EOF"):
            break
        out.append(int(t))
    return out


@needs_data
@pytest.mark.parametrize("name,opt", [("att48", 10628), ("gr96", 55209), ("ulysses16", 6859),
                                      ("berlin52", 7542), ("gr24", 1272), ("bays29", 2020),
                                      ("brg180", 1950)])
def test_tsplib_rounding_matches_optimal_tours(name, opt):
    """ATT, GEO, EUC_2D and EXPLICIT formats: the published optimal tour costs its optimal value."""
    pf = read_problem(DATA / "tsplib/tsp" / f"{name}.tsp")
    tour = [int(np.flatnonzero(pf.labels == v)[0]) for v in read_opt_tour(
        DATA / "tsplib/tsp" / f"{name}.opt.tour")]
    # recompute by hand, not with the library's tour_cost
    c = sum(pf.problem.cost[tour[i], tour[(i + 1) % len(tour)]] for i in range(len(tour)))
    assert c == opt


@needs_data
def test_agtsp_without_colon_and_sop():
    pf = read_problem(DATA / "gtsplib/35ftv170.gtsp")
    assert pf.kind == "gtsp" and pf.problem.num_clusters == 35 and pf.problem.num_nodes == 171
    assert not pf.problem.is_symmetric()
    pf = read_problem(DATA / "soplib/tsplib_sop/ESC07.sop")
    assert pf.kind == "sop" and pf.problem.num_nodes == 9 and not pf.problem.closed
    r = solve_gtsp(pf.problem)
    assert r.objective == 2125 and r.status.value == "optimal"   # TSPLIB best-known = optimal
    pf = read_problem(DATA / "soplib/soplib2006/R.200.100.1.sop")
    assert pf.problem.num_nodes == 200 and pf.problem.precedences


@needs_data
def test_cli_json_and_tour_labels():
    f = DATA / "gtsplib/11berlin52.gtsp"
    out = subprocess.run([sys.executable, "-m", "robocell.cli", "solve", "gtsp", str(f),
                          "--time-limit", "5", "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    import json
    res = json.loads(out.stdout)
    assert set(res) >= {"problem", "status", "objective", "bound", "seconds", "solution"}
    pf = read_problem(f)
    tour = [int(np.flatnonzero(pf.labels == v)[0]) for v in res["solution"]["tour"]]
    assert check_tour(pf.problem, tour) == []
    assert pf.problem.tour_cost(tour) == res["objective"]


BAD = {
    "missing_dim": "NAME: x\nTYPE: TSP\nEDGE_WEIGHT_TYPE: EUC_2D\nNODE_COORD_SECTION\n1 0 0\nEOF\n",
    "bad_number": "TYPE: TSP\nDIMENSION: 2\nEDGE_WEIGHT_TYPE: EUC_2D\nNODE_COORD_SECTION\n1 0 0\n2 a 1\n",
    "short_matrix": "TYPE: ATSP\nDIMENSION: 3\nEDGE_WEIGHT_TYPE: EXPLICIT\nEDGE_WEIGHT_FORMAT: "
                    "FULL_MATRIX\nEDGE_WEIGHT_SECTION\n0 1 2\n3 0\n",
    "unknown_type": "TYPE: XYZ\nDIMENSION: 2\n",
    "bad_set": "TYPE: GTSP\nDIMENSION: 2\nGTSP_SETS: 1\nEDGE_WEIGHT_TYPE: EUC_2D\n"
               "NODE_COORD_SECTION\n1 0 0\n2 1 1\nGTSP_SET_SECTION\n1 1 7 -1\n",
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_malformed_files_raise_station_error(tmp_path, case):
    f = tmp_path / f"{case}.tsp"
    f.write_text(BAD[case])
    with pytest.raises(StationError) as ei:
        read_problem(f)
    assert str(f) in str(ei.value)


def test_cli_bad_file_exit_2(tmp_path):
    f = tmp_path / "bad.tsp"
    f.write_text(BAD["bad_number"])
    out = subprocess.run([sys.executable, "-m", "robocell.cli", "solve", "tsp", str(f)],
                         capture_output=True, text=True)
    assert out.returncode == 2 and "Traceback" not in out.stderr and "line 6" in out.stderr


@needs_data
def test_cli_iterations_is_reproducible():
    f = DATA / "gtsplib/20kroA100.gtsp"
    outs = []
    for tl in ("20", "40"):
        out = subprocess.run([sys.executable, "-m", "robocell.cli", "solve", "gtsp", str(f),
                              "--method", "lns", "--iterations", "300", "--time-limit", tl,
                              "--seed", "2", "--json"], capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        import json
        outs.append(json.loads(out.stdout))
    assert outs[0]["solution"]["tour"] == outs[1]["solution"]["tour"]
    out = subprocess.run([sys.executable, "-m", "robocell.cli", "solve", "gtsp", str(f),
                          "--iterations", "0"], capture_output=True, text=True)
    assert out.returncode == 2
