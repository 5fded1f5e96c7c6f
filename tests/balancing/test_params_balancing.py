"""The solver contract in balancing: Params validation, nested params reaching the backends,
one CoverResult class, and the default params giving the same results as before."""
import dataclasses
import itertools

import numpy as np
import pytest

from robocell.balancing import (BranchPriceParams, CoverParams, LagrangianParams, RcmaxProblem,
                                RoutingLPParams, random_station_routing, solve_rcmax,
                                solve_routing)
from robocell.errors import StationError
from robocell.result import Status

ALL = [BranchPriceParams, CoverParams, LagrangianParams, RoutingLPParams]


@pytest.mark.parametrize("cls", ALL)
def test_params_frozen_and_annotated(cls):
    p = cls()
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(p, dataclasses.fields(p)[0].name, 1)
    for f in dataclasses.fields(p):
        assert type(getattr(p, f.name)).__name__ == f.type, (cls.__name__, f.name)
        assert f.metadata.get("doc"), (cls.__name__, f.name)


@pytest.mark.parametrize("cls, field, bad, words", [
    (BranchPriceParams, "alpha", -0.1, ">= 0"),
    (BranchPriceParams, "purge_keep", 0, ">= 1"),
    (CoverParams, "column_targets", (1000, 0), ">= 1"),
    (CoverParams, "column_targets", 1000, "tuple"),
    (CoverParams, "pool_share", float("inf"), "finite"),
    (CoverParams, "complete_shares", (0.5, 0.8), "summing"),
    (CoverParams, "bp", {"alpha": 0.2}, "BranchPriceParams"),
    (LagrangianParams, "cover_share", 2, "<= 1"),
    (LagrangianParams, "cover", BranchPriceParams(), "CoverParams"),
    (RoutingLPParams, "init_arcs", 0, ">= 1"),
    (RoutingLPParams, "price_per_vertex", 1.5, "integer"),
])
def test_params_bad_values_name_field_value_and_fix(cls, field, bad, words):
    with pytest.raises(StationError) as exc:
        cls(**{field: bad})
    msg = str(exc.value)
    assert f"{cls.__name__}.{field}" in msg and words in msg, msg


def test_one_cover_result_class():
    from robocell.balancing import rcmax_bp, rcmax_cover
    assert rcmax_bp.CoverResult is rcmax_cover.CoverResult
    assert not hasattr(rcmax_bp, "BPResult")
    T = np.array([[3, 5], [4, 2], [2, 2]], dtype=np.int64)
    r = rcmax_bp.bp_search(T, 5, 10.0, params=BranchPriceParams(alpha=0.0))
    assert isinstance(r, rcmax_cover.CoverResult) and r.assignment is not None


def test_solve_rcmax_params_and_default_optimum():
    t = np.array([[4, 6, np.inf], [3, 3, 5], [7, 2, 4], [5, 5, 5], [2, 8, 3], [6, 4, 4]])
    p = RcmaxProblem(t)
    a = solve_rcmax(p, method="lagrangian", time_limit=20)
    b = solve_rcmax(p, method="lagrangian", time_limit=20,
                    params=LagrangianParams(cover=CoverParams(lp_max_columns=0)))
    assert a.status is Status.OPTIMAL and b.status is Status.OPTIMAL
    opt = min(max(np.bincount(c, weights=t[np.arange(6), c], minlength=3))
              for c in map(np.array, itertools.product(range(3), repeat=6))
              if np.isfinite(t[np.arange(6), c]).all())
    assert a.objective == b.objective == opt
    with pytest.raises(StationError, match="params"):
        solve_rcmax(p, params=0.5)


def test_routing_lp_default_params_same_bound_as_before():
    """Pinned from before the params (module constants INIT_ARCS = 8, PRICE_PER_VERTEX = 6)."""
    from robocell.balancing.routing_lp import routing_lp
    p = random_station_routing(3, 8, seed=5)
    assert routing_lp(p, time_limit=30).bound == pytest.approx(7.88921461480257, rel=1e-12)
    other = routing_lp(p, time_limit=30, params=RoutingLPParams(init_arcs=2, price_per_vertex=1))
    assert other.bound == pytest.approx(7.88921461480257, rel=1e-6)   # the same LP optimum


def test_routing_heuristic_limit_is_work_on_its_round_budget():
    p = random_station_routing(2, 5, seed=1)
    res = solve_routing(p, method="heuristic", time_limit=60, max_rounds=2,
                        params=RoutingLPParams())
    assert res.limit == "work" and res.limit is not None
