"""The corpus of generated stations: fixed (name, robots, tasks, seed) entries.

30 small entries (`small-01` .. `small-30`: 2-4 robots, 10-60 tasks) and 10 large ones
(`large-01` .. `large-10`: 6-10 robots, 80-200 tasks). The entries are literal (not drawn at
import time) so that a corpus station never changes unless this file or the generator does.
`corpus_station(name)` returns the station document (`generate_station(robots, tasks, seed)`).
"""
from __future__ import annotations

from robocell.errors import StationError

CORPUS: list[tuple[str, int, int, int]] = [
    ("small-01", 2, 10, 101), ("small-02", 2, 16, 102), ("small-03", 2, 24, 103),
    ("small-04", 2, 30, 104), ("small-05", 2, 40, 105), ("small-06", 2, 12, 106),
    ("small-07", 2, 20, 107), ("small-08", 2, 36, 108), ("small-09", 2, 48, 109),
    ("small-10", 2, 60, 110),
    ("small-11", 3, 10, 111), ("small-12", 3, 18, 112), ("small-13", 3, 25, 113),
    ("small-14", 3, 32, 114), ("small-15", 3, 40, 115), ("small-16", 3, 14, 116),
    ("small-17", 3, 28, 117), ("small-18", 3, 45, 118), ("small-19", 3, 52, 119),
    ("small-20", 3, 60, 120),
    ("small-21", 4, 10, 121), ("small-22", 4, 20, 122), ("small-23", 4, 26, 123),
    ("small-24", 4, 34, 124), ("small-25", 4, 40, 125), ("small-26", 4, 15, 126),
    ("small-27", 4, 30, 127), ("small-28", 4, 44, 128), ("small-29", 4, 50, 129),
    ("small-30", 4, 60, 130),
    ("large-01", 6, 80, 201), ("large-02", 6, 120, 202), ("large-03", 7, 100, 203),
    ("large-04", 7, 150, 204), ("large-05", 8, 90, 205), ("large-06", 8, 160, 206),
    ("large-07", 9, 110, 207), ("large-08", 9, 180, 208), ("large-09", 10, 140, 209),
    ("large-10", 10, 200, 210),
]


def corpus_names() -> tuple[str, ...]:
    return tuple(e[0] for e in CORPUS)


def corpus_station(name: str) -> dict:
    """The station document of corpus entry `name` (named after the entry)."""
    from robocell.testing.stations import generate_station
    for entry, n, m, seed in CORPUS:
        if entry == name:
            return generate_station(n, m, seed, name=f"corpus-{entry}")
    raise StationError("no such corpus station", key="--corpus", value=name,
                       fix="use one of: small-01..small-30, large-01..large-10 "
                           "(robocell generate-station --list)")
