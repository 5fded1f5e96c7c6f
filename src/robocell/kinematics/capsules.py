"""Capsule approximation of robot links and tools, and the radii behind `motion_bound`.

A capsule is the set of points within `radius` of the segment p0-p1 (given in its link's frame).

Link capsules of an OPW robot are fitted to the kinematic chain (see docs/robots.md): segments
between the joint points of `robocell.kinematics.opw` (paper zero: J2 at (a1,0,c1), J3 at
(a1,b,c1+c2), elbow point E on the J4 axis, wrist centre W, flange F = W + c4 z6) with radii
proportional to the robot's size R = a1 + c2 + |(a2,c3)| + c4 (RADIUS_FACTORS). This is an
approximation of the real housings (not a bound of the CAD meshes): good for planning clearances
of a few cm, not for tight fits.

Tool shapes (given in the flange frame) become capsules that contain them: sphere -> capsule of
zero length; capsule -> itself; cylinder -> capsule on the same axis segment with the same radius
(overhangs the flat ends by the radius); box -> capsule along its longest axis with radius the
half-diagonal of the cross section; mesh -> capsule along the principal axis of its vertices.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robocell.errors import StationError

# radius / R for links 0 (base) .. 6 (flange)
RADIUS_FACTORS = (0.11, 0.09, 0.065, 0.06, 0.05, 0.045, 0.03)


@dataclass(frozen=True, eq=False)
class Capsule:
    """A capsule on link `link`: ends p0, p1 (3,) in the link frame (m), radius (m)."""
    link: int
    p0: np.ndarray
    p1: np.ndarray
    radius: float
    name: str = ""


def opw_link_capsules(p) -> list[Capsule]:
    """Capsules of links 0..6 of an OPW robot `p` (OPWParameters), in the link frames.

    Built at the paper zero, where every link frame is parallel to the base frame with its origin
    at the joint point P_j, so a base-frame point x is x - P_j in link j's frame.
    """
    R = p.reach
    r = [f * R for f in RADIUS_FACTORS]
    pts = p.paper_points()
    J2, J3, E, W = pts[1], pts[2], pts[3], pts[4]
    origin = {0: np.zeros(3), 1: pts[0], 2: pts[1], 3: pts[2], 4: pts[3], 5: pts[4], 6: pts[5]}
    u = (W - E) / max(np.linalg.norm(W - E), 1e-12)           # forearm direction (= z)
    z = np.array([0.0, 0.0, 1.0])
    c1, c3, c4 = p.c1, np.linalg.norm(W - E), p.c4
    caps = []

    def add(link, a, b, radius, name):
        caps.append(Capsule(link, np.asarray(a, float) - origin[link],
                            np.asarray(b, float) - origin[link], float(radius), name))

    add(0, [0, 0, r[0]], [0, 0, max(0.45 * c1, r[0])], r[0], "base")
    add(1, [0, 0, 0.5 * c1], [0, 0, c1], r[1], "column")
    if abs(p.a1) > 1e-9 or abs(p.b) > 1e-9:
        add(1, [0, 0, c1], J2, r[1], "shoulder")
    add(2, J2, J3, r[2], "upper_arm")
    add(3, J3, E, r[3], "elbow")
    add(3, E - 0.15 * c3 * u, E + 0.25 * c3 * u, r[3], "forearm_housing")
    a4 = E + 0.25 * c3 * u
    b4 = W - r[5] * u
    if np.dot(b4 - a4, u) < 0:
        b4 = a4
    add(4, a4, b4, r[4], "forearm")
    add(5, W, W + max(c4 - r[5], 0.0) * z, r[5], "wrist")
    add(6, W + 0.5 * c4 * z, W + max(c4 - r[6], 0.5 * c4) * z, r[6], "flange")
    return caps


def _shape_capsule(shape, link: int) -> Capsule:
    T = np.asarray(shape.T, float)
    if T.shape != (4, 4):
        raise StationError("tool shape pose must be a 4x4 matrix",
                           key=f"tool.shapes.{shape.name}.T", value=T.shape,
                           fix="give a 4x4 homogeneous transform")
    Rm, t = T[:3, :3], T[:3, 3]

    def seg(a, b, radius):
        return Capsule(link, Rm @ np.asarray(a, float) + t, Rm @ np.asarray(b, float) + t,
                       float(radius), f"tool:{shape.name}")

    kind = shape.kind
    if kind == "sphere":
        return seg([0, 0, 0], [0, 0, 0], shape.radius)
    if kind in ("capsule", "cylinder"):
        h = 0.5 * float(shape.length)
        return seg([0, 0, -h], [0, 0, h], shape.radius)
    if kind == "box":
        half = 0.5 * np.asarray(shape.size, float)
        k = int(np.argmax(half))
        others = [half[i] for i in range(3) if i != k]
        a = np.zeros(3)
        a[k] = half[k]
        return seg(-a, a, float(np.hypot(*others)))
    if kind == "mesh":
        V = np.asarray(shape.vertices, float)
        if V.ndim != 2 or V.shape[0] == 0:
            raise StationError("tool mesh has no vertices", key=f"tool.shapes.{shape.name}",
                               value=shape.mesh_path, fix="load the mesh file before building")
        c = V.mean(axis=0)
        X = V - c
        d = np.linalg.svd(X, full_matrices=False)[2][0] if len(V) > 1 else np.array([0, 0, 1.0])
        s = X @ d
        lo, hi = s.min(), s.max()
        perp = np.linalg.norm(X - np.outer(s, d), axis=1)
        radius = float(perp.max())
        # every vertex projects into [lo, hi], so its distance to the segment is its perp
        return seg(c + lo * d, c + hi * d, radius)
    raise StationError("unknown tool shape kind", key=f"tool.shapes.{shape.name}.kind",
                       value=kind, fix="use box, cylinder, sphere, capsule or mesh")


def tool_capsules(tool, link: int = 7) -> list[Capsule]:
    """Capsules bounding the tool's shapes, on the tool link (frame = flange frame)."""
    if tool is None:
        return []
    return [_shape_capsule(s, link) for s in tool.shapes]


def link_extent(caps: list[Capsule], T_joint_link: np.ndarray):
    """Points of a link in its last joint's frame: (ends (2k, 3), radii (2k,)).

    With no capsules the link is its frame origin (radius 0)."""
    if not caps:
        return T_joint_link[:3, 3][None, :], np.zeros(1)
    P = np.array([c.p0 for c in caps] + [c.p1 for c in caps])
    rr = np.array([c.radius for c in caps] * 2)
    P = P @ T_joint_link[:3, :3].T + T_joint_link[:3, 3]
    return P, rr


def motion_radii(M: np.ndarray, axes: np.ndarray, T_6f: np.ndarray, caps: list[Capsule],
                 num_links: int = 8) -> np.ndarray:
    """(num_links, 6) r[L, j]: an upper bound on the distance of any point of link L (capsule
    surfaces included) from joint j's axis, valid for EVERY configuration.

    Link L hangs on joint jl = min(L, 6) - 1 (0-based). For j = jl the distance is constant in the
    link frame: max over capsule ends of the distance to the axis (distance to a line is convex
    along a segment) plus the radius. For j < jl, by the triangle inequality along the chain
    (joint origins o_k; t_k = |o_k - o_{k-1}| is fixed in link k-1):
        r = dist(o_{j+1}, axis_j) + sum_{k=j+2..jl} t_k + max_p |p - o_jl|.
    Then |dp/dt| <= sum_j |dq_j/dt| r[L, j], so a linear move q_a -> q_b displaces every point of
    link L by at most sum_j r[L, j] |q_b,j - q_a,j| (certified).
    """
    t = M[:, :3, 3]                     # t[k]: origin of joint k in joint k-1's frame
    tn = np.linalg.norm(t, axis=1)
    radii = np.zeros((num_links, 6))
    for L in range(1, num_links):
        jl = min(L, 6) - 1
        T_jl_link = T_6f if L == 7 else np.eye(4)
        P, rr = link_extent([c for c in caps if c.link == L], T_jl_link)
        a = axes[jl] / np.linalg.norm(axes[jl])
        perp = P - np.outer(P @ a, a)
        radii[L, jl] = float(np.max(np.linalg.norm(perp, axis=1) + rr))
        far = float(np.max(np.linalg.norm(P, axis=1) + rr))
        for j in range(jl):
            aj = axes[j] / np.linalg.norm(axes[j])
            nxt = t[j + 1]
            d_next = float(np.linalg.norm(nxt - np.dot(nxt, aj) * aj))
            radii[L, j] = d_next + float(tn[j + 2: jl + 1].sum()) + far
    return radii
