"""robocell.station: the station model, its file format (YAML/JSON/CSV, JSON Schema) and the
built-in stations.

    from robocell.station import load_station
    station = load_station("stud-welding-4r")      # a built-in name or a file path

Names are imported lazily so that `robocell --help` stays fast.
"""
from __future__ import annotations

_LAZY = {
    "load_station": "robocell.station.io",
    "load_station_file": "robocell.station.io",
    "station_from_dict": "robocell.station.io",
    "builtin_names": "robocell.station.builtin",
    "builtin_document": "robocell.station.builtin",
    "DEFAULT_STATION": "robocell.station.builtin",
    "json_schema": "robocell.station.schema",
    "SCHEMA_PATH": "robocell.station.schema",
    "Station": "robocell.station.model",
    "RobotSetup": "robocell.station.model",
    "Tool": "robocell.station.model",
    "Shape": "robocell.station.model",
    "Task": "robocell.station.model",
    "Precedence": "robocell.station.model",
    "Requirements": "robocell.station.model",
}

__all__ = sorted(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        import importlib
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'robocell.station' has no attribute {name!r}")
