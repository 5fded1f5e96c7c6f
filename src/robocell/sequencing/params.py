"""Parameters of the sequencing backends: frozen, self-validating dataclasses (robocell.params).

Light on purpose (no numba, no HiGHS): ``from robocell.sequencing import LNSParams`` costs nothing,
and solve_gtsp / solve_tsp / solve_sop take one of these or a tuple of them as ``params=``; each
backend uses its own type and the defaults otherwise. The defaults are the tuned values.
"""
from __future__ import annotations

from dataclasses import dataclass

from robocell.params import Params, param


@dataclass(frozen=True)
class GTSPMilpParams(Params):
    """Tuning of the GTSP MILP (``gtsp_milp``); the defaults are the tuned values."""
    lp_share: float = param(0.75, lo=0.0, hi=1.0, doc="share of the time limit for the root "
                            "cutting-plane loop (the rest: MILP)")
    root_extend: float = param(0.98, lo=0.0, hi=1.0, doc="... or up to that share while the "
                               "bound's climb extrapolates to the hint (0: never)")
    sparse_min_nodes: int = param(1500, lo=0, doc="symmetric instances above this many nodes: "
                                  "candidate edges + pricing")
    sparse_k: int = param(8, lo=1, doc="candidate edges: each node's k cheapest to other "
                          "clusters, ...")
    sparse_per_pair: int = param(3, lo=1, doc="... the cheapest few of every cluster pair, and "
                                 "the hint tour")
    price_every: int = param(5, lo=1, doc="price at least every that many cut rounds (and when "
                             "no cut is found)")
    price_add: int = param(4000, lo=1, doc="most negative reduced-cost edges added per pricing")
    sparse_max_edges: int = param(400000, lo=1, doc="edges kept by reduced-cost fixing (more: "
                                  "the MILP bound is not a proof)")
    max_pair_cuts: int = param(100000, lo=1, doc="most violated cluster-pair cuts added per "
                               "root round")
    drop_zero_dual: bool = param(True, doc="also drop tight cut rows with a zero dual (from the "
                                 "root fixing round)")
    drop_min_cuts: int = param(200, lo=0, doc="cut rows are dropped only when there are more "
                               "than that")
    drop_age: int = param(1, lo=1, doc="a cut row goes after that many root rounds in a row "
                          "with slack")
    stall_rounds: int = param(8, lo=1, doc="the root loop stops when the LP bound rose < 1e-5 "
                              "in that many rounds ...")
    stall_cuts: float = param(100.0, lo=0.0, doc="... with fewer new cuts than this per round on "
                              "average")
    flow_from_start: bool = param(False, doc="a single-commodity flow in the MILP from its first "
                                  "run (off: HiGHS is slower with it)")
    vk_lazy: bool = param(False, doc="dense symmetric: the x(v : K) <= y_v rows as cuts when "
                          "violated, from the start (on: a faster root on 40d198, but 30ch150 "
                          "loses its proof)")
    root_fixing: bool = param(True, doc="reduced-cost fixing against the hint in the root "
                              "rounds (dense mode)")
    root_fix_from: int = param(40, lo=1, doc="... from that round on (roots that stall "
                               "earlier leave the work to HiGHS's branch and bound)")
    root_fix_early: int = param(10, lo=1, doc="... or from that round on when the LP has "
                                "root_fix_early_nnz nonzeros then (an expensive LP)")
    root_fix_early_nnz: int = param(1_000_000, lo=0, doc="see root_fix_early")
    root_fix_min_drop: int = param(200, lo=1, doc="root fixing deletes edges when at least that "
                                   "many go")
    vk_lazy_late: bool = param(True, doc="from round vk_lazy_from on, the x(v : K) <= y_v rows "
                               "lazily")
    vk_lazy_from: int = param(40, lo=1, doc="see vk_lazy_late")
    mip_heuristic_effort: float = param(0.01, lo=0.0, hi=1.0, doc="HiGHS primal heuristics when "
                                        "the hint is the incumbent (HiGHS's default 0.05 without "
                                        "a hint)")
    mip_submip_heuristics: bool = param(False, doc="HiGHS's sub-MIP heuristics (RINS, RENS, root "
                                        "reduced cost) with a hint incumbent (off: they mostly "
                                        "found integer points with subtours below it, each a "
                                        "restart)")



@dataclass(frozen=True)
class LNSParams(Params):
    """Tuning of the GLNS-style search (``lns``); the defaults are the tuned values."""
    temp0: float = param(0.0002, lo=0.0, doc="initial annealing temperature, relative to the "
                         "best objective")
    kmax: int = param(60, lo=2, doc="most clusters removed in one iteration")
    reset: int = param(5, lo=1, doc="back to the best tour after reset * m iterations without "
                       "improvement (at least 200)")
    trial: int = param(20, lo=1, doc="a trial ends (cold restart) after trial * m iterations "
                       "without improvement (at least 1000)")
    db_max: int = param(50, lo=1, doc="longest segment (clusters) swapped by the double bridge")
    nb_k: int = param(10, lo=1, doc="neighbour clusters per cluster of the neighbour-list moves "
                      "(instances without precedences)")



@dataclass(frozen=True)
class ILSParams(Params):
    """Tuning of the TSP iterated local search (``ils``); the defaults are the tuned values."""
    k_neighbours: int = param(10, lo=1, doc="candidate neighbours per node")
    kick_max: int = param(50, lo=1, doc="longest segment of a window double-bridge kick")
    geo: float = param(0.5, lo=0.0, hi=1.0, doc="share of the kicks that are geometric, the "
                       "rest window kicks")
    stall: int = param(2000, lo=0, doc="kicks without a better tour in a trial before a new "
                       "trial (0 = never)")
    lk_breadth: tuple = param((5, 3, 2, 1, 1, 1, 1, 1), lo=1, doc="alternatives per step of "
                              "the LK-style chain (its length is the depth)")



@dataclass(frozen=True)
class SOPParams(Params):
    """Tuning of the SOP iterated local search (``sop_ils``)."""
    kick_max: int = param(12, lo=1, doc="longest segment of a double-bridge kick")



@dataclass(frozen=True)
class LargeParams(Params):
    """Tuning of the large-instance search (``solve_large``)."""
    k_neighbours: int = param(8, lo=1, doc="neighbour clusters per cluster")
    bound_nodes_per_s: float = param(10_000.0, lo=0.0, doc="the coordinate bound is computed when "
                                     "n <= this x time limit")
    copt_rate: float = param(1e7, lo=0.0, lo_open=True, doc="distance evaluations per second "
                             "assumed for the cluster optimization")
    max_window: int = param(50, lo=1, doc="longest segment of a double-bridge kick")
