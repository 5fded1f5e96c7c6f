"""robocell.sequencing: TSP, ATSP, GTSP and SOP readers and solvers (exact and heuristic).

    from robocell.sequencing import GTSPProblem, solve_gtsp
    res = solve_gtsp(GTSPProblem(cost, clusters, start_cluster=0, closed=False), time_limit=1.0)
    res.solution["tour"]   # node indices, one per cluster

See docs/sequencing.md.
"""
from robocell.sequencing.params import (GTSPMilpParams, ILSParams, LargeParams, LNSParams,
                                       SOPParams)
from robocell.sequencing.problem import GTSPProblem, check_tour
from robocell.sequencing.solve import METHODS, solve_gtsp, solve_sop, solve_tsp

__all__ = ["GTSPProblem", "check_tour", "solve_gtsp", "solve_tsp", "solve_sop", "METHODS",
           "GTSPMilpParams", "ILSParams", "LargeParams", "LNSParams", "SOPParams"]
