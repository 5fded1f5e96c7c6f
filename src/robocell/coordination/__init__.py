"""robocell.coordination: the path coordination problem (thesis 2.3, 2.5, Paper B).

Robots on fixed paths may only wait at via-points; zones are pairs of segment ranges that two
robots must not hold at the same time; minimize the makespan. Exact branch and bound ("bnb"),
CP-SAT ("cpsat"), big-M MILP on HiGHS ("milp"), exact two-robot DP ("pair"), and the lazy loop
(`coordinate_lazy`) that asks a collision oracle only about segment pairs a schedule runs together.
"""
from .problem import (CoordinationProblem, Zone, check_schedule, earliest_starts,
                      fixed_order_cycle, makespan, orders_of, problem_from_json, read_problem,
                      write_problem)
from .solve import METHODS, solve_coordination


def __getattr__(name):  # heavy parts on demand
    if name in ("coordinate_lazy", "LazyResult", "zones_from_oracle"):
        from . import lazy
        return getattr(lazy, name)
    if name == "zones_from_cells":
        from .cells import zones_from_cells
        return zones_from_cells
    if name == "plot_coordination_diagram":
        from .plot import plot_coordination_diagram
        return plot_coordination_diagram
    if name == "random_instance":
        from .generate import random_instance
        return random_instance
    raise AttributeError(name)


__all__ = ["CoordinationProblem", "Zone", "check_schedule", "earliest_starts", "makespan",
           "orders_of", "problem_from_json", "read_problem", "write_problem", "METHODS",
           "solve_coordination", "coordinate_lazy", "LazyResult", "zones_from_cells", "zones_from_oracle",
           "plot_coordination_diagram", "random_instance"]
