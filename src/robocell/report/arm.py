"""Robot geometry for drawing: capsules of each robot at a joint configuration, in the world frame.

The real models come from `robocell.kinematics.build_robot_model(setup).capsules_world(q)`. When
that package is not available (or cannot build a model for a setup), a *schematic* arm is drawn
instead: a generic ortho-parallel (OPW) six-axis arm of the size of an ABB IRB 2400, placed at the
robot's base pose. The schematic is only for pictures; it is never used to check collisions of a
real plan.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

# OPW parameters (m) of the schematic arm: a1, a2, b, c1, c2, c3, c4 (Brandstoetter et al. 2014).
SCHEMATIC_OPW = dict(a1=0.10, a2=-0.135, b=0.0, c1=0.615, c2=0.705, c3=0.755, c4=0.085)
SCHEMATIC_TOOL = 0.25          # m, tool length along the flange z axis
SCHEMATIC_RADII = (0.16, 0.12, 0.10, 0.09, 0.06, 0.05)   # base column, shoulder, upper arm, ...

CapsuleFn = Callable[[str, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def schematic_points(q, T_world_base: np.ndarray | None = None, tool_length: float = SCHEMATIC_TOOL):
    """Joint points of the schematic arm: base, shoulder foot, shoulder, elbow, wrist centre, flange,
    TCP, as a (7, 3) array in the world frame (base frame if `T_world_base` is None)."""
    p = SCHEMATIC_OPW
    q = np.asarray(q, dtype=float)
    R1 = _rz(q[0])
    foot = np.array([0.0, 0.0, 0.35])
    shoulder = R1 @ np.array([p["a1"], 0.0, p["c1"]])
    R2 = R1 @ _ry(q[1])
    elbow = shoulder + R2 @ np.array([0.0, 0.0, p["c2"]])
    R3 = R2 @ _ry(q[2])
    wrist = elbow + R3 @ np.array([p["c3"], 0.0, -p["a2"]])
    # wrist axes: a4 along the forearm (x of R3), then a5, a6
    R_wrist = R3 @ _ry(np.pi / 2) @ _rz(q[3]) @ _ry(q[4]) @ _rz(q[5])
    flange = wrist + R_wrist @ np.array([0.0, 0.0, p["c4"]])
    tcp = flange + R_wrist @ np.array([0.0, 0.0, tool_length])
    pts = np.array([[0.0, 0.0, 0.0], foot, shoulder, elbow, wrist, flange, tcp])
    if T_world_base is not None:
        T = np.asarray(T_world_base, dtype=float)
        pts = pts @ T[:3, :3].T + T[:3, 3]
    return pts


def schematic_capsules(q, T_world_base=None):
    """(a, b, r): capsule segment ends (k, 3) and radii (k,) of the schematic arm."""
    pts = schematic_points(q, T_world_base)
    return pts[:-1], pts[1:], np.array(SCHEMATIC_RADII)


def capsule_function(station=None) -> tuple[CapsuleFn, str]:
    """A function (robot name, q) -> (a, b, r) in the world frame, and which geometry it draws
    ("kinematics" for the real models, "schematic" for the fallback arm)."""
    bases = {}
    models = {}
    if station is not None:
        for setup in station.robots:
            bases[setup.name] = np.asarray(setup.T_world_base, dtype=float)
        try:
            from robocell.kinematics import build_robot_model
            for setup in station.robots:
                models[setup.name] = build_robot_model(setup)
        except Exception:   # not built yet, or a model it cannot build: draw schematic arms
            models = {}
    if models and len(models) == len(bases):
        datas = {name: m.create_data() for name, m in models.items()}

        def real(name, q):
            a, b, r = models[name].capsules_world(np.asarray(q, dtype=float), datas[name])
            return np.array(a), np.array(b), np.array(r)       # copies: callers keep them
        return real, "kinematics"

    def schematic(name, q):
        return schematic_capsules(q, bases.get(name))
    return schematic, "schematic"


def tcp_function(station=None) -> Callable[[str, np.ndarray], np.ndarray]:
    """(robot name, q) -> TCP position in the world frame (real FK when available)."""
    bases = {}
    if station is not None:
        bases = {s.name: np.asarray(s.T_world_base, dtype=float) for s in station.robots}
        try:
            from robocell.kinematics import build_robot_model
            models = {s.name: build_robot_model(s) for s in station.robots}
            return lambda name, q: np.asarray(models[name].fk(np.asarray(q, dtype=float)))[:3, 3]
        except Exception:
            pass
    return lambda name, q: schematic_points(q, bases.get(name))[-1]


def segment_distance(a0, a1, b0, b1) -> np.ndarray:
    """Distances between segments a0-a1 (n,3) and b0-b1 (m,3): an (n, m) array (vectorized
    closest points of two segments, clamped)."""
    a0 = np.asarray(a0)[:, None, :]
    a1 = np.asarray(a1)[:, None, :]
    b0 = np.asarray(b0)[None, :, :]
    b1 = np.asarray(b1)[None, :, :]
    d1, d2, r = a1 - a0, b1 - b0, a0 - b0
    a = np.sum(d1 * d1, -1)
    e = np.sum(d2 * d2, -1)
    f = np.sum(d2 * r, -1)
    c = np.sum(d1 * r, -1)
    b = np.sum(d1 * d2, -1)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-12, np.clip((b * f - c * e) / denom, 0, 1), 0.0)
        t = np.where(e > 1e-12, (b * s + f) / e, 0.0)
        t_c = np.clip(t, 0, 1)
        s = np.where(t != t_c, np.where(a > 1e-12, np.clip((b * t_c - c) / a, 0, 1), 0.0), s)
    p = a0 + d1 * s[..., None]
    qpt = b0 + d2 * t_c[..., None]
    return np.linalg.norm(p - qpt, axis=-1)
