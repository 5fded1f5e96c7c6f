"""Built-in stations, generated deterministically in Python (no random state beyond fixed seeds).

Each generator returns a station *document* (the same dict a YAML station file parses to), which
goes through the same validation as a file (`station_from_dict`); `builtin_document(name)` gives
that document, e.g. to write it out as a starting point for an own station file.

Frames: world = cell floor (z = 0, z up), x along the car body (front = +x), y to the left.
Units: m, s, rad (angles written with `_deg` keys are degrees).

- `cell-2r`: two ABB IRB 2400 at a welding table, 10 studs on a plate and a bracket; small and fast
  (used by the tests of every package).
- `stud-welding-4r` (the default): four KUKA KR 150 R3100-2, two on each side of a
  body-in-white-like underbody (floor panel, sills, tunnel, cross members, A/B/C pillars, dash and
  rear panel, on four fixture posts with eight clamps); 57 studs on seven kinds of faces, every
  stud reachable by at least two robots (the two robots of a side overlap along the whole body,
  floor and tunnel studs are reachable from both sides); process times 1.2-2.6 s.
- `inspection-3r`: three robots with a camera (ABB IRB 2600-12/1.65, FANUC M-20iA,
  Staubli TX2-90L) measuring 16 features on the top, sides and front of a part on a table:
  stand-off 0.30 m, view cone half-angle 15 deg; every feature reachable by at least one robot.
"""
from __future__ import annotations

import copy

import numpy as np

from robocell.station.model import Station

DEFAULT_STATION = "stud-welding-4r"


def _box(name, center, size, role="obstacle"):
    return {"name": name, "kind": "box", "size": [float(s) for s in size],
            "pose": {"xyz": [round(float(c), 6) for c in center]}, "role": role}


def _floor(size_x, size_y):
    # top face at z = -0.005: robot bases stand on the floor; the base link is not collision-checked
    return _box("floor", [0, 0, -0.015], [size_x, size_y, 0.02], role="floor")


STUD_GUN = {
    # TCP 0.38 m out of the flange. The kinematics wraps each shape in a capsule (a cylinder's
    # reaches `radius` beyond its ends): the capsules start at the flange (not behind it, where
    # they would touch the wrist) and end 0.06 m short of the TCP (the stud and chuck, which
    # touch the part by design, are not modelled)
    "tcp": {"xyz": [0.0, 0.0, 0.38]},
    "shapes": [
        {"name": "gun_body", "kind": "cylinder", "radius": 0.05, "length": 0.22,
         "pose": {"xyz": [0.0, 0.0, 0.16]}},
        {"name": "feeder", "kind": "box", "size": [0.08, 0.06, 0.10],
         "pose": {"xyz": [0.08, 0.0, 0.12]}},
    ],
}

SMALL_STUD_GUN = {
    "tcp": {"xyz": [0.0, 0.0, 0.30]},
    "shapes": [
        {"name": "gun_body", "kind": "cylinder", "radius": 0.04, "length": 0.18,
         "pose": {"xyz": [0.0, 0.0, 0.13]}},
    ],
}

CAMERA = {
    # TCP = optical centre of the camera, 0.12 m out of the flange; z = view direction
    "tcp": {"xyz": [0.0, 0.0, 0.12]},
    "shapes": [
        {"name": "camera", "kind": "cylinder", "radius": 0.045, "length": 0.07,
         "pose": {"xyz": [0.0, 0.0, 0.09]}},
    ],
}


# ----------------------------------------------------------------------------------------------
# cell-2r

def cell_2r() -> dict:
    env = [
        _floor(4.0, 4.0),
        _box("table", [0.0, 0.0, 0.40], [0.9, 0.7, 0.80], role="fixture"),
        _box("plate", [0.0, 0.0, 0.81], [0.8, 0.6, 0.02], role="part"),
        _box("bracket", [0.0, 0.0, 0.92], [0.04, 0.40, 0.20], role="part"),
        _box("clamp_a", [0.36, 0.26, 0.86], [0.06, 0.06, 0.08], role="clamp"),
        _box("clamp_b", [-0.36, -0.26, 0.86], [0.06, 0.06, 0.08], role="clamp"),
    ]
    tasks = []
    plate_pts = [(-0.25, -0.18), (-0.25, 0.18), (-0.12, 0.0), (0.12, 0.0), (0.25, -0.18),
                 (0.25, 0.18), (-0.30, 0.0), (0.30, 0.0)]
    times = [1.2, 1.5, 1.8, 1.2, 1.5, 1.8, 2.1, 1.2]
    for k, ((x, y), t) in enumerate(zip(plate_pts, times), start=1):
        tasks.append({"name": f"P{k:02d}", "position": [x, y, 0.82], "approach": [0, 0, -1],
                      "process_time": t, "group": "plate"})
    for k, (side, y) in enumerate(((1, 0.10), (-1, -0.10)), start=1):
        tasks.append({"name": f"B{k:02d}", "position": [0.02 * side, y, 0.95],
                      "approach": [-side, 0, 0], "process_time": 1.6, "group": "bracket"})
    return {
        "name": "cell-2r",
        "description": "Two ABB IRB 2400 at a welding table; 10 studs on a plate and a bracket.",
        "tools": {"stud_gun": SMALL_STUD_GUN},
        "robots": [
            {"name": "R1", "model": "abb_irb2400", "tool": "stud_gun",
             "base": {"xyz": [-1.05, 0.0, 0.0], "rpy_deg": [0, 0, 0]},
             "home_deg": [0, -50, 40, 0, 30, 0]},
            {"name": "R2", "model": "abb_irb2400", "tool": "stud_gun",
             "base": {"xyz": [1.05, 0.0, 0.0], "rpy_deg": [0, 0, 180]},
             "home_deg": [0, -50, 40, 0, 30, 0]},
        ],
        "environment": env,
        "task_defaults": {"rot_range_deg": [-180, 180], "rot_step_deg": 45},
        "tasks": tasks,
    }


# ----------------------------------------------------------------------------------------------
# stud-welding-4r

def _biw_environment() -> list[dict]:
    env = [_floor(7.0, 6.0)]
    for i, (x, y) in enumerate(((-1.4, -0.45), (-1.4, 0.45), (1.4, -0.45), (1.4, 0.45)), 1):
        env.append(_box(f"post{i}", [x, y, 0.395], [0.15, 0.15, 0.79], role="fixture"))
    env += [
        _box("floor_panel", [0.0, 0.0, 0.80], [3.6, 1.30, 0.02], role="part"),
        _box("sill_left", [0.0, 0.72, 0.85], [3.8, 0.14, 0.20], role="part"),
        _box("sill_right", [0.0, -0.72, 0.85], [3.8, 0.14, 0.20], role="part"),
        _box("tunnel", [0.05, 0.0, 0.885], [2.7, 0.25, 0.15], role="part"),
        _box("dash", [1.75, 0.0, 1.01], [0.10, 1.30, 0.40], role="part"),
        _box("rear_panel", [-1.75, 0.0, 0.96], [0.10, 1.30, 0.30], role="part"),
    ]
    for i, x in enumerate((-0.8, 0.45, 1.2), 1):
        env.append(_box(f"cross_member{i}", [x, 0.0, 0.85], [0.12, 1.30, 0.08], role="part"))
    for side, y in (("left", 0.72), ("right", -0.72)):
        for p, x in (("A", 1.3), ("B", 0.15), ("C", -1.55)):
            env.append(_box(f"pillar_{p}_{side}", [x, y, 1.325], [0.12, 0.10, 0.75], role="part"))
        for i, x in enumerate((-1.0, -0.3, 0.95, 1.62), 1):
            env.append(_box(f"clamp_{side}{i}", [x, y, 1.01], [0.08, 0.10, 0.12], role="clamp"))
    return env


def _biw_studs() -> list[dict]:
    studs: list[tuple[str, list[float], list[float]]] = []  # (group, position, approach)
    for x in (-1.4, -1.1, -0.45, -0.15, 0.6, 0.9):
        for y in (-0.45, -0.27, 0.27, 0.45):
            studs.append(("floor", [x, y, 0.81], [0, 0, -1]))
    for side in (1, -1):
        for x in (-1.2, -0.7, -0.2, 0.5, 0.9, 1.3):
            studs.append(("sill_outer", [x, 0.79 * side, 0.85], [0, -side, 0]))
        for x in (-0.65, 0.6):
            studs.append(("sill_top", [x, 0.72 * side, 0.95], [0, 0, -1]))
        for z in (1.2, 1.45):
            studs.append(("b_pillar", [0.15, 0.77 * side, z], [0, -side, 0]))
        studs.append(("a_pillar", [1.3, 0.77 * side, 1.3], [0, -side, 0]))
    for x in (-1.1, -0.45, 0.0, 0.65, 0.95):
        studs.append(("tunnel", [x, 0.0, 0.96], [0, 0, -1]))
    for x in (-0.8, 0.45, 1.2):
        for y in (-0.4, 0.4):
            studs.append(("cross_member", [x, y, 0.89], [0, 0, -1]))
    rng = np.random.default_rng(20240601)  # fixed: process times by stud size class
    classes = np.array([1.2, 1.5, 1.8, 2.2, 2.6])
    times = classes[rng.integers(0, len(classes), size=len(studs))]
    return [{"name": f"S{k:02d}", "position": [round(v, 6) for v in p], "approach": a,
             "process_time": float(t), "group": g}
            for k, ((g, p, a), t) in enumerate(zip(studs, times), start=1)]


def stud_welding_4r() -> dict:
    robots = []
    for name, x, y, yaw in (("R1", -0.65, 2.3, -90), ("R2", 0.65, 2.3, -90),
                            ("R3", -0.65, -2.3, 90), ("R4", 0.65, -2.3, 90)):
        robots.append({"name": name, "model": "kuka_kr150_r3100_2", "tool": "stud_gun",
                       "base": {"xyz": [x, y, 0.0], "rpy_deg": [0, 0, yaw]},
                       # home: arm raised and back, TCP 1.8 m high, 0.7 m outside the body; no
                       # home blocks a task configuration of another robot
                       "home_deg": [0, -140, 110, 0, 90, 0]})
    return {
        "name": "stud-welding-4r",
        "description": "Four KUKA KR 150 R3100-2 stud welding 57 studs on a body-in-white "
                       "underbody (floor, sills, tunnel, cross members, pillars).",
        "tools": {"stud_gun": STUD_GUN},
        "robots": robots,
        "environment": _biw_environment(),
        "task_defaults": {"rot_range_deg": [-180, 180], "rot_step_deg": 45},
        "tasks": _biw_studs(),
        "requirements": {"clearance_robot_robot": 0.02, "clearance_robot_env": 0.01,
                         "sync_stop_time": 0.15, "sync_comm_time": 0.05},
    }


# ----------------------------------------------------------------------------------------------
# inspection-3r

def inspection_3r() -> dict:
    env = [
        _floor(5.0, 5.0),
        _box("pedestal", [0.0, 0.0, 0.30], [0.7, 0.4, 0.60], role="fixture"),
        _box("part", [0.0, 0.0, 0.725], [1.0, 0.6, 0.25], role="part"),
        _box("boss", [0.2, 0.0, 0.89], [0.16, 0.16, 0.08], role="part"),
    ]
    features = []
    for x in (-0.35, 0.0, 0.35):
        for y in (-0.18, 0.18):
            if abs(x - 0.2) > 0.2 or abs(y) > 0.15:
                features.append(("top", [x, y, 0.85], [0, 0, -1]))
    features.append(("boss", [0.2, 0.0, 0.93], [0, 0, -1]))
    for side in (1, -1):
        for x in (-0.3, 0.0, 0.3):
            features.append(("side", [x, 0.30 * side, 0.72], [0, -side, 0]))
    for y in (-0.15, 0.0, 0.15):
        features.append(("front", [0.5, y, 0.72], [-1, 0, 0]))
    tasks = [{"name": f"F{k:02d}", "kind": "inspect", "feature": p, "approach": a,
              "process_time": 0.8, "group": g}
             for k, (g, p, a) in enumerate(features, start=1)]
    return {
        "name": "inspection-3r",
        "description": f"Three robots with a camera measuring {len(tasks)} features of a part: "
                       "stand-off 0.30 m, view cone half-angle 15 deg.",
        "tools": {"camera": CAMERA},
        "robots": [
            {"name": "R1", "model": "abb_irb2600_12_165", "tool": "camera",
             "base": {"xyz": [-0.3, 1.3, 0.0], "rpy_deg": [0, 0, -90]},
             "home_deg": [0, -40, 20, 0, 30, 0]},
            {"name": "R2", "model": "fanuc_m20ia", "tool": "camera",
             "base": {"xyz": [0.3, -1.3, 0.0], "rpy_deg": [0, 0, 90]},
             "home_deg": [0, -40, -30, 0, -60, 0]},
            {"name": "R3", "model": "staubli_tx2_90l", "tool": "camera",
             "base": {"xyz": [1.05, 0.0, 0.0], "rpy_deg": [0, 0, 180]},
             "home_deg": [0, -10, 60, 0, 60, 0]},
        ],
        "environment": env,
        "task_defaults": {"kind": "inspect", "standoff": 0.30, "cone_angle_deg": 15,
                          "cone_step_deg": 7.5, "rot_range_deg": [-90, 90], "rot_step_deg": 45},
        "tasks": tasks,
        "precedences": [{"before": "F01", "after": "F02", "same_robot": None}],
    }


BUILTINS = {
    "cell-2r": (cell_2r, "2 ABB IRB 2400, 10 studs on a plate and bracket (small, for tests)"),
    "stud-welding-4r": (stud_welding_4r, "4 KUKA KR 150, 57 studs on a body-in-white underbody "
                                         "(the default)"),
    "inspection-3r": (inspection_3r, "3 robots (ABB, FANUC, Staubli) with a camera, 16 features, "
                                     "stand-off and view cone"),
}


def builtin_names() -> tuple[str, ...]:
    return tuple(BUILTINS)


def builtin_document(name: str) -> dict:
    """The station document (as a YAML/JSON file would hold it) of a built-in station."""
    return copy.deepcopy(BUILTINS[name][0]())


_CACHE: dict[str, Station] = {}


def build(name: str) -> Station:
    """The built-in station `name` (validated like a file; cached, stations are immutable)."""
    from robocell.station.io import station_from_dict

    if name not in _CACHE:
        _CACHE[name] = station_from_dict(builtin_document(name), file=f"builtin:{name}",
                                         source=name)
    return _CACHE[name]
