"""robocell.testing: generated stations for tests and benchmarks.

    from robocell.testing import generate_station, corpus_station, CORPUS
    doc = generate_station(4, 40, seed=1)          # a station document (dict), as a YAML file holds
    doc = corpus_station("small-01")               # a fixed entry of the corpus

See docs/station.md, "Generated stations and the corpus".
"""
from __future__ import annotations

_LAZY = {
    "generate_station": "robocell.testing.stations",
    "write_station": "robocell.testing.stations",
    "validate_document": "robocell.testing.stations",
    "CORPUS": "robocell.testing.corpus",
    "corpus_station": "robocell.testing.corpus",
    "corpus_names": "robocell.testing.corpus",
}

__all__ = sorted(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        import importlib
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'robocell.testing' has no attribute {name!r}")
