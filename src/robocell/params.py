"""Frozen, self-validating parameter dataclasses of the solver backends (PyVRP's ``<Thing>Params``).

A backend's tuning options are the fields of one frozen dataclass, ``<Backend>Params``, with the
tuned values as defaults; the backend takes ``params=<Backend>Params()``. Declare a field with
``param(default, lo=, hi=, doc=)``: ``Params.__post_init__`` checks every field against the type of
its default (bool, int, float, a tuple of numbers, or a nested Params) and its range, and raises a
``StationError`` naming the field, the value and the fix::

    @dataclass(frozen=True)
    class LNSParams(Params):
        kmax: int = param(60, lo=1, doc="most clusters removed in one iteration")

    LNSParams(kmax=0)   # StationError: LNSParams.kmax: must be >= 1 (got 0); give an int >= 1
"""
from __future__ import annotations

import math
import numbers
from dataclasses import MISSING, dataclass, field, fields, replace
from typing import Any, TypeVar

from robocell.errors import StationError

P = TypeVar("P", bound="Params")


def param(default: Any, *, lo: float | None = None, hi: float | None = None,
          lo_open: bool = False, doc: str = ""):
    """A Params field: `default` fixes its type; `lo` <= value <= `hi` (`lo_open`: value > lo).
    For a tuple the range holds for each element."""
    meta = {"lo": lo, "hi": hi, "lo_open": lo_open, "doc": doc}
    if isinstance(default, Params):
        return field(default_factory=lambda: default, metadata=meta)
    return field(default=default, metadata=meta)


def _range_text(lo, hi, lo_open) -> str:
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_open else '>='} {lo:g}")
    if hi is not None:
        parts.append(f"<= {hi:g}")
    return " and ".join(parts)


@dataclass(frozen=True)
class Params:
    """Base of every backend's parameters: frozen, validated on construction."""

    def __post_init__(self):
        name = type(self).__name__
        for f in fields(self):
            default = f.default if f.default is not MISSING else f.default_factory()
            value = getattr(self, f.name)
            meta = f.metadata
            key = f"{name}.{f.name}"
            if isinstance(default, Params):
                if not isinstance(value, type(default)):
                    raise StationError(f"must be a {type(default).__name__}", key=key,
                                       value=value, fix=f"give {type(default).__name__}(...)")
                continue
            if isinstance(default, bool):
                if type(value).__name__ not in ("bool", "bool_"):
                    raise StationError("must be True or False", key=key, value=value,
                                       fix="give a bool")
                object.__setattr__(self, f.name, bool(value))
                continue
            if isinstance(default, tuple):
                if not isinstance(value, (tuple, list)) or not value:
                    raise StationError("must be a non-empty tuple of numbers", key=key,
                                       value=value, fix=f"give a tuple like {default!r}")
                kind = int if all(isinstance(d, int) for d in default) else float
                items = tuple(self._number(key, v, kind, meta, element=True) for v in value)
                object.__setattr__(self, f.name, items)
                continue
            kind = int if isinstance(default, int) else float
            object.__setattr__(self, f.name, self._number(key, value, kind, meta))

    @staticmethod
    def _number(key, value, kind, meta, element=False):
        what = "each element" if element else "value"
        noun = "an integer" if kind is int else "a number"
        ok = isinstance(value, numbers.Integral if kind is int else numbers.Real)
        if not ok or isinstance(value, bool):
            raise StationError(f"{what} must be {noun}", key=key, value=value,
                               fix=f"give {noun}")
        value = kind(value)
        if kind is float and not math.isfinite(value):
            raise StationError(f"{what} must be finite", key=key, value=value,
                               fix="give a finite number")
        lo, hi, lo_open = meta.get("lo"), meta.get("hi"), meta.get("lo_open", False)
        bad = ((lo is not None and (value <= lo if lo_open else value < lo))
               or (hi is not None and value > hi))
        if bad:
            rng = _range_text(lo, hi, lo_open)
            raise StationError(f"{what} must be {rng}", key=key, value=value,
                               fix=f"give {noun} {rng}")
        return value

    def replace(self: P, **changes) -> P:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def describe(self) -> list[tuple[str, Any, str]]:
        """(field, default, doc) of every field: the table in docs/."""
        out = []
        for f in fields(self):
            default = f.default if f.default is not MISSING else f.default_factory()
            out.append((f.name, default, f.metadata.get("doc", "")))
        return out


def pick(params, cls: type[P]) -> P:
    """The `cls` instance among `params` (None, one Params or a sequence of them), else `cls()`.
    Lets an entry point that dispatches to several backends (solve_gtsp) take the params of
    each: ``params=(GTSPMilpParams(...), LNSParams(...))``."""
    if params is None:
        return cls()
    items = params if isinstance(params, (tuple, list)) else (params,)
    for p in items:
        if not isinstance(p, Params):
            raise StationError("params must be Params objects", key="params", value=p,
                               fix="give e.g. LNSParams(...) or a tuple of them")
        if isinstance(p, cls):
            return p
    return cls()
