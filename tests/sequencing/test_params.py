"""The solver contract: Params dataclasses validate themselves, SolveResult.limit is a Limit,
and the default params give the same results as the module constants they replaced."""
import dataclasses

import numpy as np
import pytest

from _seq_helpers import random_clusters
from robocell.errors import StationError
from robocell.result import Limit, SolveResult, Status
from robocell.sequencing import (GTSPMilpParams, GTSPProblem, ILSParams, LargeParams, LNSParams,
                                 SOPParams, solve_gtsp)

ALL = [GTSPMilpParams, LNSParams, ILSParams, SOPParams, LargeParams]


def _euclid(rng, n):
    xy = rng.uniform(0, 100, (n, 2))
    return np.round(np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1)))


@pytest.mark.parametrize("cls", ALL)
def test_params_frozen_defaults_valid_and_annotated(cls):
    p = cls()
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(p, dataclasses.fields(p)[0].name, 1)
    for f in dataclasses.fields(p):       # the default's type is the declared one (validation)
        assert type(getattr(p, f.name)).__name__ == f.type, (cls.__name__, f.name)
        assert f.metadata.get("doc"), (cls.__name__, f.name)


@pytest.mark.parametrize("cls, field, bad, words", [
    (GTSPMilpParams, "lp_share", 1.5, "<= 1"),
    (GTSPMilpParams, "lp_share", float("nan"), "finite"),
    (GTSPMilpParams, "sparse_k", 0, ">= 1"),
    (GTSPMilpParams, "sparse_k", 2.5, "integer"),
    (GTSPMilpParams, "vk_lazy", 1, "True or False"),
    (GTSPMilpParams, "root_fix_from", "40", "integer"),
    (LNSParams, "kmax", 1, ">= 2"),
    (LNSParams, "temp0", -1.0, ">= 0"),
    (ILSParams, "geo", 2.0, "<= 1"),
    (ILSParams, "lk_breadth", (5, 0), ">= 1"),
    (ILSParams, "lk_breadth", (), "non-empty"),
    (SOPParams, "kick_max", True, "integer"),
    (LargeParams, "copt_rate", 0.0, "> 0"),
])
def test_params_bad_values_name_field_value_and_fix(cls, field, bad, words):
    with pytest.raises(StationError) as exc:
        cls(**{field: bad})
    msg = str(exc.value)
    assert f"{cls.__name__}.{field}" in msg and words in msg and "give" in msg, msg
    assert exc.value.key == f"{cls.__name__}.{field}"


def test_params_replace_validates_and_ints_are_accepted_as_floats():
    p = LNSParams().replace(kmax=7)
    assert p.kmax == 7 and p == LNSParams(kmax=7)
    assert isinstance(GTSPMilpParams(lp_share=1).lp_share, float)
    with pytest.raises(StationError):
        p.replace(db_max=0)


def test_solve_gtsp_rejects_non_params():
    p = GTSPProblem(np.ones((4, 4)) - np.eye(4), [[0], [1], [2], [3]])
    with pytest.raises(StationError, match="params"):
        solve_gtsp(p, method="lns", params={"kmax": 3})


def test_limit_enum_on_time_limited_solve_and_in_results():
    rng = np.random.default_rng(8)
    n = 400
    C = _euclid(rng, n)
    res = solve_gtsp(GTSPProblem(C, [[i] for i in range(n)]), method="lns", time_limit=0.3)
    assert res.limit is Limit.TIME and res.limit == "time" and res.limit
    res = solve_gtsp(GTSPProblem(C[:30, :30], [[i] for i in range(30)]), method="lns",
                     iterations=50, time_limit=60)
    assert res.limit is None and not res.limit
    # strings and Limit.NONE are normalised; Status too
    r = SolveResult("x", "feasible", 1.0, None, 0.0, limit="work")
    assert r.limit is Limit.WORK and r.status is Status.FEASIBLE
    assert SolveResult("x", Status.OPTIMAL, 1.0, 1.0, 0.0, limit=Limit.NONE).limit is None
    assert f"{Limit.NODES}" == "nodes" and f"{Status.OPTIMAL}" == "optimal"


def test_default_params_reproduce_the_results_before_params():
    """Pinned objectives from before the params (module constants at the same defaults):
    iteration budgets make these machine-independent."""
    rng = np.random.default_rng(2024)
    C = _euclid(rng, 36)
    cl = random_clusters(rng, [3] * 12)
    assert solve_gtsp(GTSPProblem(C, cl), method="lns", iterations=300, seed=1).objective == 171.0
    res = solve_gtsp(GTSPProblem(C, cl), method="milp", time_limit=30, seed=1,
                     params=(GTSPMilpParams(), LNSParams()))
    assert res.status is Status.OPTIMAL and res.objective == 171.0
    D = _euclid(rng, 30)
    single = [[i] for i in range(30)]
    assert solve_gtsp(GTSPProblem(D, single), method="ils", iterations=150,
                      seed=2).objective == 456.0
    pr = [(i, i + 4) for i in range(1, 25, 5)]
    sop = GTSPProblem(D, single, precedences=pr, start_cluster=0, closed=False)
    assert solve_gtsp(sop, method="sop", iterations=150, seed=3).objective == 433.0


def test_params_change_the_search():
    """Params reach the backend: a different LNS removal size gives another run."""
    rng = np.random.default_rng(2024)
    C = _euclid(rng, 36)
    cl = random_clusters(rng, [3] * 12)
    p = GTSPProblem(C, cl)
    a = solve_gtsp(p, method="lns", iterations=40, seed=1)
    b = solve_gtsp(p, method="lns", iterations=40, seed=1, params=LNSParams(kmax=2, db_max=1))
    assert a.stats["iterations"] == b.stats["iterations"] == 40
    assert a.solution["tour"] != b.solution["tour"]
