"""Parameters of the balancing backends: frozen, self-validating dataclasses (robocell.params).

Light on purpose (no numba, no HiGHS). Nested as the backends call each other: the Lagrangian
R||Cmax method (``solve_lagrangian``, LagrangianParams) runs the exact cover search
(``rcmax_cover.cover_search``, CoverParams), which may end in branch and price
(``rcmax_bp.bp_search``, BranchPriceParams). The defaults are the tuned values.
"""
from __future__ import annotations

from dataclasses import dataclass

from robocell.params import Params, param


@dataclass(frozen=True)
class BranchPriceParams(Params):
    """Tuning of the R||Cmax branch and price at a fixed makespan (``rcmax_bp.bp_search``)."""
    alpha: float = param(0.5, lo=0.0, hi=1.0, doc="Wentges smoothing: weight of the stability "
                         "centre in the pricing point (0: no smoothing)")
    dive_fix: float = param(0.9, lo=0.0, hi=1.0, doc="the dive fixes every task whose best pair "
                            "value is at least this")
    purge_at: int = param(6000, lo=1, doc="more LP columns than this at a node: keep the "
                          "purge_keep best (and the basis)")
    purge_keep: int = param(3000, lo=1, doc="see purge_at")


@dataclass(frozen=True)
class CoverParams(Params):
    """Tuning of the exact cover search at a fixed makespan (``rcmax_cover.cover_search``)."""
    column_targets: tuple = param((1000, 2000, 4000, 8000, 16000, 32000, 64000), lo=1,
                                  doc="pool sizes (columns) tried in turn")
    u_floor: float = param(0.01, lo=0.0, doc="multipliers below u_floor x (the task's fastest "
                           "time) are raised to it (a task worth nothing multiplies the columns)")
    pool_share: float = param(0.3, lo=0.0, hi=1.0, doc="share of the remaining time for one "
                              "pool (the last pool: all of it)")
    dfs_share: float = param(0.4, lo=0.0, hi=1.0, doc="... of which the depth-first search gets "
                             "that part, CP-SAT the rest")
    complete_shares: tuple = param((0.05, 0.8), lo=0.0, hi=1.0, doc="a complete pool of at most "
                                   "lp_max_columns: the DFS gets the first share of its time, "
                                   "the LP branching the next, CP-SAT the rest")
    lp_max_columns: int = param(30000, lo=0, doc="larger complete pools: no LP branching (its "
                                "LPs get slow)")
    complete_direct: int = param(8000, lo=0, doc="a complete pool this small is searched at "
                                 "once, without the smaller pools before it")
    bp_seed_columns: int = param(4000, lo=1, doc="complete pool > lp_max_columns: pools up to "
                                 "this size, then branch and price")
    bp_dive_share: float = param(0.5, lo=0.0, hi=1.0, doc="... of its time, the share of the "
                                 "price-and-dive heuristic")
    bp_pool_share: float = param(0.15, lo=0.0, hi=1.0, doc="... each pool before it with this "
                                 "share of the remaining time")
    bp: BranchPriceParams = param(BranchPriceParams(), doc="the branch and price's own params")

    def __post_init__(self):
        super().__post_init__()
        if len(self.complete_shares) != 2 or sum(self.complete_shares) > 1.0:
            from robocell.errors import StationError
            raise StationError("must be two shares (DFS, LP branching) summing to at most 1",
                               key="CoverParams.complete_shares", value=self.complete_shares,
                               fix="give e.g. (0.05, 0.8)")


@dataclass(frozen=True)
class LagrangianParams(Params):
    """Tuning of the dedicated exact R||Cmax method (``rcmax.solve_lagrangian``)."""
    probe_share: float = param(0.08, lo=0.0, hi=1.0, doc="time of each call of the first "
                               "(top-down) probe, as a share of the time limit")
    cover_share: float = param(0.35, lo=0.0, hi=1.0, doc="share of the time limit for the exact "
                               "cover phase")
    cover_share_tight: float = param(0.5, lo=0.0, hi=1.0, doc="... when the lower bound is one "
                                     "below the incumbent")
    cover_share_lp: float = param(0.85, lo=0.0, hi=1.0, doc="... and when the pool at the bound "
                                  "goes to the LP branching or branch and price")
    cover: CoverParams = param(CoverParams(), doc="the cover search's own params")


@dataclass(frozen=True)
class RoutingLPParams(Params):
    """Tuning of the routing LP bound (``routing_lp.routing_lp``)."""
    init_arcs: int = param(8, lo=1, doc="cheapest out- and in-arcs per vertex in the first LP")
    price_per_vertex: int = param(6, lo=1, doc="arcs taken in per vertex and pricing round "
                                  "(most negative first)")
