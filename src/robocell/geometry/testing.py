"""A small 6R arm that implements the RobotModel contract (docs/contracts.md), for tests and examples.

It has no IK and no catalog data; its purpose is to exercise the geometry and motion layers with an
independent kinematic chain (and to let them be tested before/without `robocell.kinematics`).
Frames: link 0 = base (fixed), links 1..6 = after joints 1..6, link 7 = tool (fixed on link 6).
Joint axes: z, y, y, x, y, x (an ortho-parallel arm). Units: m, rad.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Capsule:
    link: int
    p0: np.ndarray
    p1: np.ndarray
    radius: float


_AXES = ("z", "y", "y", "x", "y", "x")


def _rot(axis: str, a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


class ToyArm:
    """Serial 6R arm with capsule links. `scale` scales all lengths (and radii)."""

    num_joints = 6
    num_links = 8

    def __init__(self, name: str = "toy", T_world_base: np.ndarray | None = None, scale: float = 1.0,
                 tool_length: float = 0.15):
        s = scale
        self.name = name
        self.T_world_base = np.eye(4) if T_world_base is None else np.asarray(T_world_base, float)
        # translation from frame i-1 to the origin of joint i (before its rotation), i = 1..6
        self._offsets = np.array([[0, 0, 0.40], [0.15, 0, 0.25], [0, 0, 0.70],
                                  [0.30, 0, 0.12], [0.40, 0, 0], [0.08, 0, 0]]) * s
        self.T_flange_tcp = np.eye(4)
        self.T_flange_tcp[0, 3] = tool_length * s
        self._T6_tool = np.eye(4)  # tool link frame = flange frame
        self.q_min = np.radians([-170, -90, -120, -190, -120, -360.0])
        self.q_max = np.radians([170, 150, 80, 190, 120, 360.0])
        self.qd_max = np.radians([150, 150, 150, 300, 300, 400.0])
        self.qdd_max = np.radians([600, 600, 600, 1200, 1200, 1600.0])
        self.q_home = np.array([0, 0, 0, 0, np.pi / 4, 0.0])
        z = np.zeros(3)
        caps = [
            Capsule(0, np.array([0, 0, 0.05]) * s, np.array([0, 0, 0.35]) * s, 0.18 * s),
            Capsule(1, np.array([0.0, 0, 0.05]) * s, np.array([0.15, 0, 0.25]) * s, 0.13 * s),
            Capsule(2, z.copy(), np.array([0, 0, 0.70]) * s, 0.10 * s),
            Capsule(3, z.copy(), np.array([0.30, 0, 0.12]) * s, 0.09 * s),
            Capsule(4, np.array([0.05, 0, 0]) * s, np.array([0.40, 0, 0]) * s, 0.07 * s),
            Capsule(6, np.array([-0.02, 0, 0]) * s, np.array([0.02, 0, 0]) * s, 0.05 * s),
            Capsule(7, np.array([0.03, 0, 0]) * s, np.array([tool_length - 0.01, 0, 0]) * s, 0.03 * s),
        ]
        self.capsules = tuple(caps)
        self.adjacent_pairs = {(0, 1), (1, 2), (2, 3), (3, 4), (4, 5), (5, 6), (6, 7), (4, 6), (4, 7),
                               (3, 5), (0, 2)}
        self.radii = self._compute_radii()

    def _compute_radii(self) -> np.ndarray:
        """r[l, j]: bound on the distance of any point of link l from the axis of joint j+1."""
        reach = np.zeros(self.num_links)
        for c in self.capsules:
            reach[c.link] = max(reach[c.link], max(np.linalg.norm(c.p0), np.linalg.norm(c.p1)) + c.radius)
        r = np.zeros((self.num_links, 6))
        norms = np.linalg.norm(self._offsets, axis=1)
        for link in range(1, self.num_links):
            last = min(link, 6)
            for j in range(1, last + 1):  # joint j moves link
                r[link, j - 1] = norms[j:last].sum() + reach[link]
        return r

    def create_data(self):
        return None

    def link_poses(self, q, data=None) -> np.ndarray:
        q = np.asarray(q, float)
        T = np.empty((self.num_links, 4, 4))
        T[0] = self.T_world_base
        R = self.T_world_base[:3, :3]
        p = self.T_world_base[:3, 3]
        for i in range(6):
            p = p + R @ self._offsets[i]
            R = R @ _rot(_AXES[i], q[i])
            T[i + 1, :3, :3] = R
            T[i + 1, :3, 3] = p
        T[1:, 3] = (0.0, 0.0, 0.0, 1.0)
        T[7] = T[6] @ self._T6_tool
        return T

    def fk(self, q, data=None) -> np.ndarray:
        return self.link_poses(q)[6] @ self.T_flange_tcp

    def capsules_world(self, q, data=None):
        T = self.link_poses(q)
        a = np.array([T[c.link, :3, :3] @ c.p0 + T[c.link, :3, 3] for c in self.capsules])
        b = np.array([T[c.link, :3, :3] @ c.p1 + T[c.link, :3, 3] for c in self.capsules])
        r = np.array([c.radius for c in self.capsules])
        return a, b, r

    def motion_bound(self, q_a, q_b) -> np.ndarray:
        return self.radii @ np.abs(np.asarray(q_b, float) - np.asarray(q_a, float))

    def ik(self, T_world_tcp):
        return np.empty((0, 6))
