"""The OPW (ortho-parallel base, spherical wrist) joint chain as a product of rigid transforms.

Parameters as in Brandstötter, Angerer, Hofbaur, "An Analytical Solution of the Inverse Kinematics
Problem of Industrial Serial Manipulators with an Ortho-parallel Basis and a Spherical Wrist",
Austrian Robotics Workshop 2014 (and the opw_kinematics / py-opw-kinematics libraries):
a1, a2, b, c1, c2, c3, c4 in m, joint offsets (rad) and sign corrections (+1/-1).

Geometry in the robot base frame at the *paper zero* (all paper angles theta = 0, arm straight up):

    J1 axis z through the origin         J2 axis y through (a1, 0, c1)
    J3 axis y through (a1, b, c1+c2)     J4 axis z through (a1+a2, b, c1+c2)  ("elbow point" E)
    J5 axis y and J6 axis z through the wrist centre W = (a1+a2, b, c1+c2+c3)
    flange F = W + c4 * z6, flange frame = joint-6 frame (z out of the flange).

Joint values q are the manufacturer's (= the ROS-Industrial URDF joint values): the paper angle is
theta_j = sign_j * q_j - offset_j (the convention of opw_kinematics; checked against
py-opw-kinematics for every catalog robot). The chain is built so that

    T_base_flange(q) = prod_j  M_j @ Rot(axis_j, q_j)   @ T_6_flange

with M_j = Trans(P_j - P_{j-1}) @ Rot(paper_axis_j, -offset_j) and axis_j = sign_j * paper_axis_j.
Link i's frame is joint i's frame after its rotation: origin on joint i's axis at the point P_i
listed above, and parallel to the base frame at the paper zero (theta = 0).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PAPER_AXES = np.array([[0, 0, 1], [0, 1, 0], [0, 1, 0], [0, 0, 1], [0, 1, 0], [0, 0, 1]], float)


@dataclass(frozen=True, eq=False)
class OPWParameters:
    """OPW geometry (m), offsets (rad), sign corrections (+1/-1) of one robot."""
    a1: float
    a2: float
    b: float
    c1: float
    c2: float
    c3: float
    c4: float
    offsets: tuple[float, float, float, float, float, float] = (0.0,) * 6
    signs: tuple[int, int, int, int, int, int] = (1,) * 6

    def paper_points(self) -> np.ndarray:
        """(6, 3) joint frame origins in the base frame at the paper zero (see module doc)."""
        a1, a2, b, c1, c2, c3 = self.a1, self.a2, self.b, self.c1, self.c2, self.c3
        return np.array([[0.0, 0.0, 0.0], [a1, 0.0, c1], [a1, b, c1 + c2],
                         [a1 + a2, b, c1 + c2], [a1 + a2, b, c1 + c2 + c3],
                         [a1 + a2, b, c1 + c2 + c3]])

    def q_of_paper(self, theta) -> np.ndarray:
        """Joint values q (rad) at paper angles theta: q = sign * (theta + offset)."""
        return np.asarray(self.signs, float) * (np.asarray(theta, float) + np.asarray(self.offsets))

    @property
    def reach(self) -> float:
        """A size measure (m): a1 + c2 + |(a2, c3)| + c4 (about the horizontal reach)."""
        return self.a1 + self.c2 + float(np.hypot(self.a2, self.c3)) + self.c4


def rot(axis, angle: float) -> np.ndarray:
    """(3, 3) rotation about a unit axis (Rodrigues)."""
    x, y, z = axis
    c, s = np.cos(angle), np.sin(angle)
    C = 1.0 - c
    return np.array([[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
                     [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
                     [z * x * C - y * s, z * y * C + x * s, c + z * z * C]])


def opw_chain(p: OPWParameters) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M (6,4,4), axes (6,3), T_6_flange (4,4)) of the chain described in the module doc."""
    pts = p.paper_points()
    M = np.zeros((6, 4, 4))
    prev = np.zeros(3)
    for j in range(6):
        M[j] = np.eye(4)
        M[j, :3, :3] = rot(PAPER_AXES[j], -p.offsets[j])
        M[j, :3, 3] = pts[j] - prev
        prev = pts[j]
    axes = PAPER_AXES * np.asarray(p.signs, float)[:, None]
    T6f = np.eye(4)
    T6f[2, 3] = p.c4
    return M, axes, T6f


def chain_poses(M: np.ndarray, axes: np.ndarray, q) -> np.ndarray:
    """(6, 4, 4) joint-frame poses in the base frame (reference implementation, numpy)."""
    out = np.zeros((6, 4, 4))
    T = np.eye(4)
    for j in range(6):
        R = np.eye(4)
        R[:3, :3] = rot(axes[j], q[j])
        T = T @ M[j] @ R
        out[j] = T
    return out


def opw_fk(p: OPWParameters, q) -> np.ndarray:
    """(4, 4) T_base_flange at joint values q (rad), reference implementation."""
    M, axes, T6f = opw_chain(p)
    return chain_poses(M, axes, q)[5] @ T6f
