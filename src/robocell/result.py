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

    def __str__(self) -> str:       # print and format as the plain string ("optimal")
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)


class Limit(str, Enum):
    """What stopped a search before it finished (MathOpt's termination limit). A ``str`` enum, so
    ``res.limit == "time"`` and JSON output work as with the plain strings it replaces.

    ``SolveResult.limit`` is None when no limit stopped the search (``Limit.NONE`` and "none" are
    accepted and stored as None, so ``res.limit is None`` and ``not res.limit`` both test it)."""
    NONE = "none"    # the search ended by itself (proof, or its own stopping rule)
    TIME = "time"    # the time limit (wall clock) cut it: the result may depend on the machine
    WORK = "work"    # a work budget (iterations, simplex iterations, calls) ended it: reproducible
    NODES = "nodes"  # a branch-and-bound node budget ended it: reproducible

    def __bool__(self) -> bool:
        return self is not Limit.NONE

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)


def as_limit(value) -> Limit | None:
    """A Limit from a Limit, its value or None; None for no limit. "iterations" (the old name of
    an iteration budget) is Limit.WORK."""
    if value is None or isinstance(value, Limit) and value is Limit.NONE:
        return None
    if isinstance(value, Limit):
        return value
    if value == "iterations":
        return Limit.WORK
    lim = Limit(value)          # ValueError on an unknown name
    return None if lim is Limit.NONE else lim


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
    limit: Limit | None = None   # the limit that stopped the search (Limit.TIME, ...), else None
    stats: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "status", Status(self.status))
        object.__setattr__(self, "limit", as_limit(self.limit))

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
