"""Lazy loop, lossless zones from cells, path pieces."""
import itertools

import numpy as np
import pytest

from robocell.coordination import CoordinationProblem, Zone, check_schedule, solve_coordination
from robocell.coordination.cells import maximal_rectangles, zones_from_cells
from robocell.coordination.lazy import coordinate_lazy, path_pieces, zones_from_oracle




def test_maximal_rectangles_l_shape_and_block():
    m = np.array([[1, 1, 0], [1, 1, 1], [0, 1, 1]], bool)
    rects = set(maximal_rectangles(m))
    assert rects == {(0, 1, 0, 1), (1, 2, 1, 2), (1, 1, 0, 2), (0, 2, 1, 1)}
    assert maximal_rectangles(np.ones((3, 4), bool)) == [(0, 2, 0, 3)]


def test_merging_consecutive_cells_is_required():
    """Cells (0,1) and (1,1) of A vs B collide. Kept as two zones, A may wait at via-point 1
    while B runs segment 1 -- a point no free cell certifies (both cells containing it collide).
    The merged zone forbids exactly that, and nothing a free cell certifies."""
    dur = [("A", [2.0, 2.0]), ("B", [3.0, 1.0, 3.0])]
    cells = [(0, 1), (1, 1)]
    separate = CoordinationProblem(dur, [Zone("A", i, i, "B", j, j) for i, j in cells])
    merged = CoordinationProblem(dur, zones_from_cells("A", "B", cells))
    assert merged.zones == (Zone("A", 0, 1, "B", 1, 1),)
    wait_inside = {"A": [0.0, 4.0], "B": [0.0, 3.0, 4.0]}   # A waits at via-point 1 during B's seg 1
    assert check_schedule(separate, wait_inside) == []
    assert check_schedule(merged, wait_inside) != []
    pieces = path_pieces(wait_inside["A"], [2, 2], wait_inside["B"], [3, 1, 3])
    assert ((0, 1), (1,), None) in pieces                 # A at via 1: cells (0,1), (1,1)
    assert solve_coordination(separate).objective == pytest.approx(7.0)   # needs that wait
    for m in ("bnb", "cpsat", "milp", "pair"):
        assert solve_coordination(merged, method=m).objective == pytest.approx(8.0)


@pytest.mark.parametrize("seed", range(30))
def test_zones_from_cells_exact(seed):
    """A schedule satisfies the merged zones iff every non-border piece of its path lies in some
    free cell (sound and lossless), on random cell masks and random schedules."""
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(2, 6)), int(rng.integers(2, 6))
    mask = rng.random((n, m)) < 0.45
    da, db = rng.uniform(0.5, 1.5, n).round(2), rng.uniform(0.5, 1.5, m).round(2)
    p = CoordinationProblem([("A", da), ("B", db)],
                            zones_from_cells("A", "B", list(zip(*np.nonzero(mask)))))
    for _ in range(40):
        sa = np.cumsum(np.concatenate(([0], da[:-1]))) + np.cumsum(rng.uniform(0, 1.5, n) * (rng.random(n) < 0.5))
        sb = np.cumsum(np.concatenate(([0], db[:-1]))) + np.cumsum(rng.uniform(0, 1.5, m) * (rng.random(m) < 0.5))
        ok_zones = check_schedule(p, {"A": sa, "B": sb}, tol=1e-9) == []
        ok_cells = all(any(not mask[i, j] for i in ca for j in cb)
                       for ca, cb, border in path_pieces(sa, da, sb, db) if border is None)
        assert ok_zones == ok_cells


@pytest.mark.parametrize("seed", range(4))
def test_lazy_loop_certified_optimal_and_collision_free(seed, line_world):
    w = line_world(3, 8, seed)
    lazy = coordinate_lazy(w.D, w.oracle, time_limit=20)
    # the full problem: every cell checked
    all_cells = {}
    for a, b in itertools.combinations(w.names, 2):
        all_cells[(a, b)] = [(i, j) for i in range(8) for j in range(8) if w.oracle(a, i, b, j)]
    full = CoordinationProblem(list(w.D.items()),
                               [z for (a, b), c in all_cells.items() for z in zones_from_cells(a, b, c)])
    eager_zones, eager_checked = zones_from_oracle(w.D, w.oracle)
    assert set(eager_zones) == set(full.zones)
    assert sum(len(c) for c in eager_checked.values()) == lazy.num_segment_pairs
    ref = solve_coordination(full, method="cpsat")
    starts = lazy.result.solution["starts"]
    assert lazy.num_checked < lazy.num_segment_pairs
    assert check_schedule(lazy.problem, starts) == []
    if lazy.certified:
        assert w.min_distance(starts) >= w.RAD - 1e-9          # truly collision-free, exact check
        assert check_schedule(full, starts) == []
        assert lazy.result.objective == pytest.approx(ref.objective)
    else:
        assert lazy.uncertified and all(k in ("start", "end") for k, *_ in lazy.uncertified)
    block = lazy.plan_json()
    assert block["num_checked"] == sum(len(x["cells"]) for x in block["pairs"]) == lazy.num_checked
    # every cell the loop recorded agrees with the oracle
    for (a, b), cells in lazy.checked.items():
        for (i, j), coll in cells.items():
            assert coll == w.oracle(a, i, b, j)


def test_lazy_candidates_are_the_only_questions(line_world):
    w = line_world(2, 6, 3)
    cand = [("R2", 2, "R1", 3), ("R1", 4, "R2", 4)]
    asked = []

    def oracle(a, i, b, j):
        asked.append((a, i, b, j))
        return True

    lazy = coordinate_lazy(w.D, oracle, candidates=cand)
    assert set(asked) <= {("R1", 3, "R2", 2), ("R1", 4, "R2", 4)}
    assert lazy.certified


def test_lazy_border_wait_gets_a_fixed_order():
    """A standing at its start while B runs segment 1 is covered only by cell (0, 1), which
    collides: a plain zone allows it (6.5 s, B first, A waits at home); the loop adds the zone
    with A fixed first and ends certified at 7.0 s."""
    durations = {"A": [1.0, 1.0], "B": [0.5, 1.0, 5.0]}
    plain = CoordinationProblem(list(durations.items()), [Zone("A", 0, 0, "B", 1, 1)])
    assert solve_coordination(plain).objective == pytest.approx(6.5)
    lazy = coordinate_lazy(durations, lambda a, i, b, j: (i, j) == (0, 1))
    assert lazy.certified and not lazy.uncertified
    assert Zone("A", 0, 0, "B", 1, 1, first="A") in lazy.zones
    assert lazy.result.objective == pytest.approx(7.0)
    starts = lazy.result.solution["starts"]
    assert check_schedule(lazy.problem, starts) == []
    # end borders both ways: whoever finishes first stands at its end configuration while the
    # other runs its last segment, and cell (1, 2) -- the only cell covering either -- collides:
    # no certified schedule exists, and the loop says so instead of returning one
    durations = {"A": [0.2, 3.0], "B": [1.0, 1.0, 1.0]}
    lazy = coordinate_lazy(durations, lambda a, i, b, j: (i, j) == (1, 2))
    assert not lazy.certified and lazy.result.status.value == "infeasible"
    assert {z.first for z in lazy.zones if z.first} == {"A", "B"}


@pytest.mark.parametrize("seed", [41, 42, 45, 46, 49, 50, 53, 54])
def test_lazy_with_border_collisions_matches_full_problem(seed, line_world):
    """First/last segments reaching the neighbours: border waits matter (these seeds need fixed
    border orders; 42 and 54 have no certified schedule). The full problem adds, for every
    colliding cell on a border of a diagram, the zone with the order fixed so that the robot
    never stands at its start/end during the colliding segment."""
    w = line_world(3, 8, seed, home_spread=1.2)
    n = 8
    lazy = coordinate_lazy(w.D, w.oracle, time_limit=20)
    zones = []
    for a, b in itertools.combinations(w.names, 2):
        cells = [(i, j) for i in range(n) for j in range(n) if w.oracle(a, i, b, j)]
        zones += zones_from_cells(a, b, cells)
        for i, j in cells:
            if i == 0:
                zones.append(Zone(a, 0, 0, b, j, j, a))
            if i == n - 1:
                zones.append(Zone(a, i, i, b, j, j, b))
            if j == 0:
                zones.append(Zone(a, i, i, b, 0, 0, b))
            if j == n - 1:
                zones.append(Zone(a, i, i, b, j, j, a))
    full = CoordinationProblem(list(w.D.items()), zones)
    ref = solve_coordination(full, method="cpsat")
    if ref.status.value == "infeasible":
        assert not lazy.certified and lazy.result.status.value == "infeasible"
        return
    assert lazy.certified
    starts = lazy.result.solution["starts"]
    assert w.min_distance(starts) >= w.RAD - 1e-9          # truly collision-free, exact check
    assert lazy.result.objective == pytest.approx(ref.objective)


def test_lazy_known_answers_are_not_asked_again(line_world):
    w = line_world(3, 8, 2)
    first = coordinate_lazy(w.D, w.oracle)
    known = {(a, i, b, j): c for (a, b), cells in first.checked.items() for (i, j), c in cells.items()}
    asked = []
    again = coordinate_lazy(w.D, lambda *k: asked.append(k) or w.oracle(*k), known=known)
    assert asked == [] and again.iterations == 1 and again.certified
    assert again.result.objective == pytest.approx(first.result.objective)


def test_compiled_maximal_rectangles_match_reference():
    from robocell.coordination.cells import maximal_rectangles, maximal_rectangles_reference
    rng = np.random.default_rng(7)
    for _ in range(300):
        n, m = (int(x) for x in rng.integers(1, 12, 2))
        mask = rng.random((n, m)) < rng.uniform(0.1, 0.9)
        assert sorted(maximal_rectangles(mask)) == sorted(maximal_rectangles_reference(mask))
