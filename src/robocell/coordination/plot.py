"""Pairwise coordination diagram for reports (thesis Fig. 2.4c / 3.3b)."""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np


def _progress(s, d, times):
    """Position along the path (s of motion at full speed) of a robot at the given times."""
    s, d = np.asarray(s, float), np.asarray(d, float)
    X = np.concatenate(([0.0], np.cumsum(d)))
    out = np.empty(len(times))
    for n, t in enumerate(times):
        k = np.searchsorted(s, t, side="right") - 1
        if k < 0:
            out[n] = 0.0
        else:
            out[n] = X[k] + min(t - s[k], d[k])
    return out


def plot_coordination_diagram(problem, a: str, b: str, *, starts: Mapping[str, Sequence[float]] | None = None,
                              cells: Mapping[tuple[int, int], bool] | None = None, ax=None, title=None):
    """Coordination diagram of robots a (x axis) and b (y axis); returns the matplotlib Figure.

    Axes are the time along each path at full speed (s), grid lines at via-points. Drawn: checked
    cells (`cells[(i, j)]` True = colliding, red; False = certified free, green), the zones of
    the pair (hatched rectangles), and the path of the schedule `starts` (black; vertical or
    horizontal pieces are waits).
    """
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    da, db = problem.durations_of(a), problem.durations_of(b)
    X = np.concatenate(([0.0], np.cumsum(da)))
    Y = np.concatenate(([0.0], np.cumsum(db)))
    if ax is None:
        fig, ax = plt.subplots(figsize=(5.5, 5.5))
    else:
        fig = ax.figure
    for x in X:
        ax.axvline(x, color="0.88", lw=0.5, zorder=0)
    for y in Y:
        ax.axhline(y, color="0.88", lw=0.5, zorder=0)
    for (i, j), coll in (cells or {}).items():
        ax.add_patch(Rectangle((X[i], Y[j]), X[i + 1] - X[i], Y[j + 1] - Y[j],
                               color="tab:red" if coll else "tab:green", alpha=0.45 if coll else 0.18,
                               lw=0, zorder=1))
    for k, z in enumerate(problem.zones):
        if {z.a, z.b} != {a, b}:
            continue
        (af, al, bf, bl) = (z.a_first, z.a_last, z.b_first, z.b_last) if z.a == a else \
            (z.b_first, z.b_last, z.a_first, z.a_last)
        ax.add_patch(Rectangle((X[af], Y[bf]), X[al + 1] - X[af], Y[bl + 1] - Y[bf], fill=False,
                               hatch="//", ec="tab:red", lw=1.2, zorder=2))
        ax.text((X[af] + X[al + 1]) / 2, (Y[bf] + Y[bl + 1]) / 2, f"z{k}", ha="center",
                va="center", fontsize=7, color="darkred", zorder=3)
    if starts is not None:
        sa, sb = starts[a], starts[b]
        t = np.unique(np.concatenate(([0.0], sa, np.add(sa, da), sb, np.add(sb, db))))
        ax.plot(_progress(sa, da, t), _progress(sb, db, t), "k-", lw=1.6, zorder=4, label="schedule")
        ax.legend(loc="lower right", fontsize=8)
    ax.set_xlim(0, X[-1])
    ax.set_ylim(0, Y[-1])
    ax.set_aspect("equal")
    ax.set_xlabel(f"{a}: time along path (s)")
    ax.set_ylabel(f"{b}: time along path (s)")
    ax.set_title(title or f"Coordination diagram {a} / {b}")
    return fig
