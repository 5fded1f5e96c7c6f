"""robocell.balancing: R||Cmax with alternatives and conflicts, min-max mTSP, and min-max
heterogeneous generalized VRP (balancing + sequencing of robots). See docs/balancing.md.

    from robocell.balancing import RcmaxProblem, solve_rcmax, RoutingProblem, solve_routing
"""
from robocell.balancing.mtsp import check_mtsp, solve_mtsp
from robocell.balancing.params import (BranchPriceParams, CoverParams, LagrangianParams,
                                       RoutingLPParams)
from robocell.balancing.rcmax import (RcmaxProblem, check_rcmax, rcmax_makespan, read_fanjul_ruiz,
                                      read_rcmax, solve_rcmax)
from robocell.balancing.routing import (RoutingProblem, check_routing, random_station_routing,
                                        read_routing, routing_from_dict, routing_makespan,
                                        solve_routing)

__all__ = ["RcmaxProblem", "solve_rcmax", "check_rcmax", "rcmax_makespan", "read_fanjul_ruiz",
           "read_rcmax", "RoutingProblem", "solve_routing", "check_routing", "routing_makespan",
           "read_routing", "routing_from_dict", "random_station_routing", "solve_mtsp", "check_mtsp",
           "BranchPriceParams", "CoverParams", "LagrangianParams", "RoutingLPParams"]
