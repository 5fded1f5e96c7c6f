"""The registry of global strategies of `optimize` (DESIGN.md, networkx's `method=`).

A strategy is a function `strategy(station, *, time_limit, seed, perturbation, runs,
with_baseline) -> Optimized` that turns a station into a verified-plan dict by the stages of
`robocell.pipeline`. Today's method is `coordinate` (thesis 2.5: balance and sequence, then
coordinate by waiting, with feedback); the partitioning, synchronous and genetic strategies of
later work register here with `register_strategy`, touching only their own module.

    optimize(station, strategy="coordinate")        # a registered name
    optimize(station, strategy=my_function)         # or a callable of the same signature
"""
from __future__ import annotations

from typing import Callable

from robocell.errors import StationError

STRATEGIES: dict[str, Callable] = {}
DESCRIPTIONS: dict[str, str] = {}


def register_strategy(name: str, description: str):
    """Decorator: register `fn` as strategy `name` (a new name; one line of description)."""
    def deco(fn: Callable) -> Callable:
        if name in STRATEGIES and STRATEGIES[name] is not fn:
            raise ValueError(f"strategy {name!r} is registered already")
        STRATEGIES[name] = fn
        DESCRIPTIONS[name] = description
        return fn
    return deco


def strategy_names() -> tuple[str, ...]:
    _load_builtin()
    return tuple(STRATEGIES)


def get_strategy(strategy) -> tuple[str, Callable]:
    """(name, function) of a registered name or a callable; an unknown name lists the choices."""
    if callable(strategy):
        return getattr(strategy, "__name__", "custom"), strategy
    _load_builtin()
    if strategy not in STRATEGIES:
        raise StationError("unknown strategy", key="--strategy", value=strategy,
                           fix="choose one of: " + ", ".join(
                               f"{n} ({d})" for n, d in DESCRIPTIONS.items()))
    return strategy, STRATEGIES[strategy]


def _load_builtin() -> None:
    import robocell.pipeline.optimize  # noqa: F401  (registers "coordinate")
