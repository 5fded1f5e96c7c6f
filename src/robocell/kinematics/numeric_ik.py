"""Numerical IK for robots without a closed form (URDF robots): damped least squares from many
seeds at once (numpy-vectorized over the seeds), with the geometric Jacobian of the chain.

Seeds: the home configuration, the middle of the limits, and NUM_SEEDS configurations drawn
uniformly inside the limits with a fixed seed (deterministic). Every seed runs up to MAX_ITERS
Levenberg-Marquardt steps (damping proportional to the squared error, Sugihara 2011) on the
6-D error [p_target - p; log(R_target R^T)] (world frame). The converged configurations (error < 1e-12) are wrapped to (-pi, pi] and de-duplicated; the caller
(`RobotModel.ik`) expands them over turns, applies the limits and verifies them.

Not complete: unlike the analytic OPW solver, a branch that no seed converges to is missed.
"""
from __future__ import annotations

import numpy as np

NUM_SEEDS = 32
MAX_ITERS = 60
DAMPING = 1e-2


def _log3_batch(R: np.ndarray) -> np.ndarray:
    """(n, 3) rotation vectors of (n, 3, 3) rotation matrices."""
    tr = np.clip((np.trace(R, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    th = np.arccos(tr)
    v = np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], 1)
    s = np.sin(th)
    small = s < 1e-9
    k = np.where(small, 0.5, th / (2.0 * np.where(small, 1.0, s)))
    out = v * k[:, None]
    near_pi = small & (th > 3.0)
    for i in np.flatnonzero(near_pi):       # theta ~ pi: axis from the symmetric part
        A = (R[i] + np.eye(3)) / 2.0
        j = int(np.argmax(np.diag(A)))
        axis = A[:, j] / np.sqrt(max(A[j, j], 1e-300))
        out[i] = axis * th[i]
    return out


def jacobian_batch(model, Q: np.ndarray):
    """(T_tcp (n,4,4), J (n,6,6)) world-frame geometric Jacobians [v; w] at the TCP."""
    P = model.link_poses_batch(Q)                     # (n, 8, 4, 4)
    T = P[:, 7] @ model.T_flange_tcp
    p = T[:, :3, 3]
    a = np.einsum("nkij,kj->nki", P[:, 1:7, :3, :3], model._axes)     # (n, 6, 3) joint axes
    o = P[:, 1:7, :3, 3]
    J = np.empty((len(Q), 6, 6))
    J[:, :3, :] = np.cross(a, p[:, None, :] - o).transpose(0, 2, 1)
    J[:, 3:, :] = a.transpose(0, 2, 1)
    return T, J


def numeric_ik(model, T_world_tcp, wrap: bool = True, seeds=None) -> np.ndarray:
    """(k, 6) distinct configurations reaching T_world_tcp (limits not applied, unverified)."""
    T_target = np.asarray(T_world_tcp, float)
    if seeds is None:
        rng = np.random.default_rng(12345)
        lo = np.maximum(model.q_min, -np.pi)
        hi = np.minimum(model.q_max, np.pi)
        seeds = np.vstack([model.q_home, 0.5 * (lo + hi), rng.uniform(lo, hi, (NUM_SEEDS, 6))])
    Q = np.array(seeds, float)
    done = np.zeros(len(Q), bool)
    for _ in range(MAX_ITERS):
        T, J = jacobian_batch(model, Q)
        e = np.concatenate([T_target[:3, 3] - T[:, :3, 3],
                            _log3_batch(T_target[:3, :3] @ T[:, :3, :3].transpose(0, 2, 1))], 1)
        err = np.abs(e).max(axis=1)
        done = err < 1e-12
        if done.all():
            break
        JT = J.transpose(0, 2, 1)
        # damping ~ squared error (Sugihara 2011): robust far away, quadratic convergence near
        lam = DAMPING * np.minimum((e * e).sum(axis=1), 1.0) + 1e-14
        H = JT @ J + lam[:, None, None] * np.eye(6)
        dq = np.linalg.solve(H, (JT @ e[:, :, None]))[:, :, 0]
        n = np.linalg.norm(dq, axis=1)
        dq *= np.minimum(1.0, 0.5 / np.maximum(n, 1e-300))[:, None]     # at most 0.5 rad/step
        Q = np.where(done[:, None], Q, Q + dq)
    Q = Q[done]
    if wrap:
        Q = np.pi - (np.pi - Q) % (2.0 * np.pi)
    keep = []
    for q in Q:
        if not any(np.abs(q - k).max() < 1e-6 for k in keep):
            keep.append(q)
    return np.array(keep).reshape(-1, 6)
