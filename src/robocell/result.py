"""Shared result object and method registry for every solver (OR-Tools MathOpt / networkx style).

solve(problem, *, method=..., time_limit=..., seed=...) -> SolveResult
Infeasibility is a status, not an exception.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Callable


class Status(str, Enum):
    OPTIMAL = "optimal"          # objective proven optimal (bound == objective within tolerance)
    FEASIBLE = "feasible"        # a valid solution, optimality not proven
    INFEASIBLE = "infeasible"    # proven that no solution exists
    NO_SOLUTION = "no_solution"  # stopped (limit) before finding any solution


def above_bound(value: float | None, bound: float | None) -> float | None:
    """The one definition of the gap in robocell: how far `value` (a cycle time, an objective) is
    above its proven lower `bound`, as a fraction of the bound: (value - bound) / bound, shown as
    "x % above the lower bound". None when either is missing or the bound is not positive."""
    if value is None or bound is None or not bound > 0:
        return None
    return max(0.0, (float(value) - float(bound)) / float(bound))


@dataclass(frozen=True)
class SolveResult:
    problem: str                 # "tsp", "gtsp", "rcmax", "coordination", ...
    status: Status
    objective: float | None      # None when there is no solution
    bound: float | None          # proven lower bound (minimization); None when none is known
    seconds: float               # solve time, excluding reading files
    solution: dict[str, Any] = field(default_factory=dict)
    method: str = ""
    limit: str | None = None     # "time" when a time limit stopped the search, else None
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def gap(self) -> float | None:
        """How far the objective is above the proven bound, as a fraction of the bound
        (above_bound); None without both."""
        if self.objective is None or self.bound is None:
            return None
        return above_bound(self.objective, self.bound)

    def summary(self) -> str:
        obj = "-" if self.objective is None else f"{self.objective:.6g}"
        bnd = "-" if self.bound is None else f"{self.bound:.6g}"
        return (f"{self.problem} [{self.method}] {self.status.value}: objective {obj}, "
                f"bound {bnd}, {self.seconds:.3f} s")

    def to_json(self) -> dict[str, Any]:
        def clean(x):
            if isinstance(x, float) and (math.isinf(x) or math.isnan(x)):
                return None
            return x
        return {
            "problem": self.problem,
            "status": self.status.value,
            "objective": clean(self.objective),
            "bound": clean(self.bound),
            "seconds": self.seconds,
            "method": self.method,
            "solution": self.solution,
        }


def resolve_method(method: str | Callable, registry: dict[str, Callable], what: str) -> tuple[str, Callable]:
    """Return (name, function) for a registered name or a callable; unknown names list the choices."""
    if callable(method):
        return getattr(method, "__name__", "custom"), method
    try:
        return method, registry[method]
    except KeyError:
        choices = ", ".join(sorted(registry))
        raise ValueError(f"unknown {what} method {method!r}; choose one of: {choices}") from None
