"""Problem object, file reader, independent checker, hand-made semantics cases."""
import json

import pytest

from robocell.coordination import (CoordinationProblem, Zone, check_schedule, earliest_starts,
                                   makespan, read_problem, solve_coordination)
from robocell.errors import StationError

METHODS = ["bnb", "cpsat", "milp"]


def two(da, db, zones):
    return CoordinationProblem([("A", da), ("B", db)], zones)


def test_checker_detects_overlap_and_order():
    p = two([1, 1, 1], [1, 1], [Zone("A", 1, 1, "B", 0, 0)])
    assert check_schedule(p, {"A": [0, 1, 2], "B": [2, 3]}) == []
    assert check_schedule(p, {"A": [0, 1, 2], "B": [0, 1]}) == []       # B first: B ends 1, A starts 1
    v = check_schedule(p, {"A": [0, 1, 2], "B": [1.5, 2.5]})
    assert len(v) == 1 and "zone 0" in v[0]
    v = check_schedule(p, {"A": [0, 0.5, 2], "B": [5, 6]})
    assert "before segment 0 ends" in v[0]
    assert check_schedule(p, {"A": [0, 1], "B": [0, 1]})[0].startswith("robot A: 2 start times")


def test_waiting_inside_a_zone_is_holding():
    # zone A:[0,1] vs B:[0,0]; A waiting between its segments 0 and 1 still holds the zone
    p = two([1, 1], [1], [Zone("A", 0, 1, "B", 0, 0)])
    assert check_schedule(p, {"A": [0, 2], "B": [1]}) != []            # B inside A's wait: collision
    for m in METHODS:
        r = solve_coordination(p, method=m, time_limit=5)
        assert r.status.value == "optimal" and r.objective == pytest.approx(3.0)
        assert check_schedule(p, r.solution["starts"]) == []


def test_several_zones_per_pair_and_deadlocking_orders():
    # Two zones whose "crossed" orders (A first in z0, B first in z1) deadlock:
    # z0 = A seg 1 vs B seg 0..2 ; z1 = A seg 0..2 vs B seg 1
    p = two([1, 1, 1], [1, 1, 1], [Zone("A", 1, 1, "B", 0, 2), Zone("A", 0, 2, "B", 1, 1)])
    assert earliest_starts(p, [True, False]) is None
    assert earliest_starts(p, [False, True]) is None
    s = earliest_starts(p, [True, True])
    assert check_schedule(p, s) == [] and makespan(p, s) == pytest.approx(5.0)
    for m in METHODS:
        r = solve_coordination(p, method=m, time_limit=5)
        assert r.objective == pytest.approx(5.0) and r.status.value == "optimal"
        assert check_schedule(p, r.solution["starts"]) == []


def test_waiting_before_first_segment():
    # B must wait at its start for A's whole program
    p = two([2, 1], [1], [Zone("A", 0, 1, "B", 0, 0)])
    for m in METHODS:
        r = solve_coordination(p, method=m, time_limit=5)
        assert r.objective == pytest.approx(4.0)  # A 3 s then B 1 s, or B first: 1 + 3
        assert check_schedule(p, r.solution["starts"]) == []


def test_read_problem_errors(tmp_path):
    f = tmp_path / "p.json"
    f.write_text(json.dumps({"robots": [{"name": "R1", "durations": [1, 0]}], "zones": []}))
    with pytest.raises(StationError, match=r"p.json: robots\[0\].durations\[1\].*positive"):
        read_problem(f)
    f.write_text(json.dumps({"robots": [{"name": "R1", "durations": [1]}, {"name": "R2", "durations": [1]}],
                             "zones": [{"a": "R1", "a_segments": [0, 3], "b": "R2", "b_segments": [0, 0]}]}))
    with pytest.raises(StationError, match=r"zones\[0\].a_segments.*0 <= first <= last < 1"):
        read_problem(f)
    f.write_text("{bad")
    with pytest.raises(StationError, match="invalid JSON"):
        read_problem(f)
    f.write_text(json.dumps({"robots": [{"name": "R1", "durations": [1]}],
                             "zones": [{"a": "R1", "a_segments": [0, 0], "b": "X", "b_segments": [0, 0]}]}))
    with pytest.raises(StationError, match=r"zones\[0\].b: unknown robot"):
        read_problem(f)


def test_schema_validates_the_issue_example():
    import jsonschema
    from robocell.coordination.problem import schema_path
    schema = json.loads(schema_path().read_text())
    ok = {"robots": [{"name": "R1", "durations": [0.84, 1.2, 0.5]}, {"name": "R2", "durations": [1, 1, 1, 1]}],
          "zones": [{"a": "R1", "a_segments": [0, 1], "b": "R2", "b_segments": [3, 3]}]}
    jsonschema.validate(ok, schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"robots": [{"name": "R1", "durations": [-1]}]}, schema)


def test_unknown_method_lists_choices():
    p = two([1], [1], [])
    with pytest.raises(ValueError, match="bnb, cpsat, milp"):
        solve_coordination(p, method="nope")


def test_fixed_order_zones():
    # both orders give 4 s here; the fixed one must be respected
    zs = [Zone("A", 0, 1, "B", 0, 0)]
    free = two([2, 1], [1], zs)
    forced = two([2, 1], [1], [Zone("A", 0, 1, "B", 0, 0, first="A")])
    assert check_schedule(forced, {"A": [1, 3], "B": [0]})[0].startswith("zone 0: A must hold it first")
    for m in METHODS + ["pair"]:
        assert solve_coordination(free, method=m).objective == pytest.approx(4.0)
        r = solve_coordination(forced, method=m)
        assert r.objective == pytest.approx(4.0) and check_schedule(forced, r.solution["starts"]) == []
        assert r.solution["orders"] == [[0, "A"]]
    # fixed orders that deadlock: infeasible for every method
    dead = two([1, 1, 1], [1, 1, 1], [Zone("A", 1, 1, "B", 0, 2, first="A"), Zone("A", 0, 2, "B", 1, 1, first="B")])
    for m in METHODS + ["pair"]:
        assert solve_coordination(dead, method=m).status.value == "infeasible", m


@pytest.mark.parametrize("seed", range(8))
def test_fixed_orders_agree_with_brute_force(seed):
    import itertools
    import numpy as np
    from robocell.coordination.generate import random_instance
    rng = np.random.default_rng(seed)
    p = random_instance(2 + seed % 3, (3, 6), 50 + seed, near_width=0.3, num_random_zones=3)
    zones = [Zone(z.a, z.a_first, z.a_last, z.b, z.b_first, z.b_last,
                  (z.a if rng.random() < 0.5 else z.b) if rng.random() < 0.3 else None) for z in p.zones[:10]]
    p = p.with_zones(zones)
    best = min((makespan(p, s) for o in itertools.product([True, False], repeat=p.num_zones)
                if (s := earliest_starts(p, o)) is not None), default=None)
    for m in METHODS + (["pair"] if p.num_robots == 2 else []):
        r = solve_coordination(p, method=m, time_limit=10)
        if best is None:
            assert r.status.value == "infeasible", m
        else:
            assert r.objective == pytest.approx(best, abs=1e-6), m
            assert check_schedule(p, r.solution["starts"]) == [], m
