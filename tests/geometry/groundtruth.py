"""Independent, vectorized ground truth for the certification tests (numpy only, no numba/coal).

Batched forward kinematics of ToyArm and closed-form segment distances computed a different way
from robocell.geometry.capsules: the minimum of the convex squared distance over [0,1]^2 is either
the interior stationary point or on one of the four edges (point-segment distances).
"""
import numpy as np

from robocell.geometry.testing import _AXES


def rot_batch(axis, a):
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    i = "xyz".index(axis)
    j, k = [x for x in range(3) if x != i]
    R[..., i, i] = 1
    R[..., j, j] = c
    R[..., k, k] = c
    if axis == "y":
        R[..., k, j] = -s
        R[..., j, k] = s
    else:
        R[..., j, k] = -s
        R[..., k, j] = s
    return R


def capsules_batch(arm, Q):
    """World capsule ends of a ToyArm for configurations Q (n, 6) -> a, b (n, k, 3), r (k,)."""
    n = len(Q)
    T = np.broadcast_to(arm.T_world_base, (n, 4, 4)).copy()
    frames = [T.copy()]
    for i in range(6):
        step = np.zeros((n, 4, 4))
        step[:, :3, :3] = rot_batch(_AXES[i], Q[:, i])
        step[:, :3, 3] = arm._offsets[i]
        step[:, 3, 3] = 1
        T = T @ step
        frames.append(T)
    frames.append(T)  # tool = flange frame
    F = np.stack(frames, axis=1)  # (n, 8, 4, 4)
    links = np.array([c.link for c in arm.capsules])
    p0 = np.array([c.p0 for c in arm.capsules])
    p1 = np.array([c.p1 for c in arm.capsules])
    Fl = F[:, links]
    a = np.einsum("nkij,kj->nki", Fl[..., :3, :3], p0) + Fl[..., :3, 3]
    b = np.einsum("nkij,kj->nki", Fl[..., :3, :3], p1) + Fl[..., :3, 3]
    return a, b, np.array([c.radius for c in arm.capsules])


def _components(*xs):
    """(..., 3) arrays -> contiguous component-first (3, ...) arrays, same number of dims."""
    nd = max(np.ndim(x) for x in xs)
    out = []
    for x in xs:
        x = np.asarray(x, float)
        x = x.reshape((1,) * (nd - x.ndim) + x.shape)
        out.append(np.ascontiguousarray(np.moveaxis(x, -1, 0)))
    return out


def _dot(u, v):
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _point_segment(p, a, b):
    """Component-first arrays (3, ...)."""
    ab = b - a
    den = np.maximum(_dot(ab, ab), 1e-300)
    t = np.clip(_dot(p - a, ab) / den, 0, 1)
    e = a + t * ab - p
    return np.sqrt(_dot(e, e))


def point_segment(p, a, b):
    """Distance from points p to segments [a, b], broadcasting over leading axes (..., 3)."""
    return _point_segment(*_components(p, a, b))


def segment_segment(p0, p1, q0, q1):
    """Distance between segments (..., 3), broadcasting over leading axes."""
    p0, p1, q0, q1 = _components(p0, p1, q0, q1)
    d = np.minimum(np.minimum(_point_segment(p0, q0, q1), _point_segment(p1, q0, q1)),
                   np.minimum(_point_segment(q0, p0, p1), _point_segment(q1, p0, p1)))
    u, v, w = p1 - p0, q1 - q0, p0 - q0
    a, b, c = _dot(u, u), _dot(u, v), _dot(v, v)
    e, f = _dot(u, w), _dot(v, w)
    den = a * c - b * b
    ok = den > 1e-12 * np.maximum(a * c, 1e-300)
    den = np.where(ok, den, 1.0)
    s = (b * f - c * e) / den
    t = (a * f - b * e) / den
    inside = ok & (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)
    g = w + s * u - t * v
    return np.where(inside, np.minimum(d, np.sqrt(_dot(g, g))), d)
