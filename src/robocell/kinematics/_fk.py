"""Compiled forward kinematics of a six-joint revolute chain (numba, cache=True).

The chain (see `robocell.kinematics.opw`): T_base_joint_j = prod_{i<=j} M_i @ Rot(axis_i, q_i).
Link poses in the world: link 0 = T_world_base, link j (1..6) = T_world_base @ T_base_joint_j,
link 7 = link 6 @ T_6_flange (the tool link; its frame is the flange frame).
The same kernels serve single configurations (N = 1) and batches.
"""
from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, fastmath=False, nogil=True)
def link_poses_kernel(Q, M, axes, T_wb, T_6f, out):
    """Q (N, 6) rad -> out (N, 8, 4, 4) world poses of links 0..7."""
    n = Q.shape[0]
    R = np.empty((3, 3))
    A = np.empty((3, 4))
    B = np.empty((3, 4))
    for s in range(n):
        # current pose as a 3x4 [R | t]
        for r in range(3):
            for c in range(4):
                A[r, c] = T_wb[r, c]
                out[s, 0, r, c] = T_wb[r, c]
        out[s, 0, 3, 0] = 0.0
        out[s, 0, 3, 1] = 0.0
        out[s, 0, 3, 2] = 0.0
        out[s, 0, 3, 3] = 1.0
        for j in range(6):
            # B = A @ M_j
            for r in range(3):
                for c in range(4):
                    v = A[r, 0] * M[j, 0, c] + A[r, 1] * M[j, 1, c] + A[r, 2] * M[j, 2, c]
                    if c == 3:
                        v += A[r, 3]
                    B[r, c] = v
            # Rodrigues rotation about axes[j] by q
            x = axes[j, 0]
            y = axes[j, 1]
            z = axes[j, 2]
            cq = np.cos(Q[s, j])
            sq = np.sin(Q[s, j])
            C = 1.0 - cq
            R[0, 0] = cq + x * x * C
            R[0, 1] = x * y * C - z * sq
            R[0, 2] = x * z * C + y * sq
            R[1, 0] = y * x * C + z * sq
            R[1, 1] = cq + y * y * C
            R[1, 2] = y * z * C - x * sq
            R[2, 0] = z * x * C - y * sq
            R[2, 1] = z * y * C + x * sq
            R[2, 2] = cq + z * z * C
            for r in range(3):
                for c in range(3):
                    A[r, c] = B[r, 0] * R[0, c] + B[r, 1] * R[1, c] + B[r, 2] * R[2, c]
                A[r, 3] = B[r, 3]
            for r in range(3):
                for c in range(4):
                    out[s, j + 1, r, c] = A[r, c]
            out[s, j + 1, 3, 0] = 0.0
            out[s, j + 1, 3, 1] = 0.0
            out[s, j + 1, 3, 2] = 0.0
            out[s, j + 1, 3, 3] = 1.0
        for r in range(3):
            for c in range(4):
                v = A[r, 0] * T_6f[0, c] + A[r, 1] * T_6f[1, c] + A[r, 2] * T_6f[2, c]
                if c == 3:
                    v += A[r, 3]
                out[s, 7, r, c] = v
        out[s, 7, 3, 0] = 0.0
        out[s, 7, 3, 1] = 0.0
        out[s, 7, 3, 2] = 0.0
        out[s, 7, 3, 3] = 1.0


@nb.njit(cache=True, nogil=True)
def tcp_kernel(Q, M, axes, T_wb, T_6f, T_ft, poses, out):
    """Q (N, 6) -> out (N, 4, 4) T_world_tcp; `poses` (N, 8, 4, 4) is scratch (link poses)."""
    link_poses_kernel(Q, M, axes, T_wb, T_6f, poses)
    n = Q.shape[0]
    for s in range(n):
        for r in range(3):
            for c in range(4):
                v = (poses[s, 7, r, 0] * T_ft[0, c] + poses[s, 7, r, 1] * T_ft[1, c]
                     + poses[s, 7, r, 2] * T_ft[2, c])
                if c == 3:
                    v += poses[s, 7, r, 3]
                out[s, r, c] = v
        out[s, 3, 0] = 0.0
        out[s, 3, 1] = 0.0
        out[s, 3, 2] = 0.0
        out[s, 3, 3] = 1.0


@nb.njit(cache=True, nogil=True)
def capsules_kernel(Q, M, axes, T_wb, T_6f, cap_link, P0, P1, poses, out_a, out_b):
    """Q (N, 6) -> capsule segment ends in the world, out_a/out_b (N, k, 3).

    cap_link (k,) link index of each capsule, P0/P1 (k, 3) its ends in the link frame.
    `poses` (N, 8, 4, 4) is filled with the link poses.
    """
    link_poses_kernel(Q, M, axes, T_wb, T_6f, poses)
    n = Q.shape[0]
    k = cap_link.shape[0]
    for s in range(n):
        for i in range(k):
            L = cap_link[i]
            for r in range(3):
                out_a[s, i, r] = (poses[s, L, r, 0] * P0[i, 0] + poses[s, L, r, 1] * P0[i, 1]
                                  + poses[s, L, r, 2] * P0[i, 2] + poses[s, L, r, 3])
                out_b[s, i, r] = (poses[s, L, r, 0] * P1[i, 0] + poses[s, L, r, 1] * P1[i, 1]
                                  + poses[s, L, r, 2] * P1[i, 2] + poses[s, L, r, 3])


@nb.njit(cache=True, nogil=True)
def ik_expand_verify(B, owner, q_min, q_max, M, axes, T_wb, T_6f, T_ft, T_targets, tol,
                     dedupe_eps, out, out_owner, near, near_owner):
    """Expand analytic branches B (k, 6) (angles in (-pi, pi]; row i solves target owner[i],
    rows grouped by owner) to every turn q + 2 pi n inside [q_min, q_max], verify each
    candidate's T_world_tcp against T_targets[owner] (position and rotation entries within tol),
    drop duplicates of the same target (max joint difference < dedupe_eps).

    Configurations 2 pi apart have the same pose: the FK check runs once per branch (and again
    for a candidate that had to be clipped into the limits by <= 1e-9 rad).
    Writes accepted configurations to out (cap, 6) / out_owner in branch order, turns ascending,
    and candidates that miss by less than 1e-4 to near / near_owner. Returns (num_out, num_near);
    the capacity must be at least the number of candidates.
    """
    two_pi = 2.0 * np.pi
    Q1 = np.empty((1, 6))
    poses = np.empty((1, 8, 4, 4))
    tcp = np.empty((1, 4, 4))
    lo = np.empty(6, np.int64)
    cnt = np.empty(6, np.int64)
    idx = np.empty(6, np.int64)
    n_out = 0
    n_near = 0
    start = 0                      # first accepted row of the current owner
    cur = -1
    for b in range(B.shape[0]):
        o = owner[b]
        if o != cur:
            cur = o
            start = n_out
        total = 1
        for j in range(6):
            lo[j] = np.int64(np.ceil((q_min[j] - 1e-9 - B[b, j]) / two_pi))
            hi = np.int64(np.floor((q_max[j] + 1e-9 - B[b, j]) / two_pi))
            cnt[j] = hi - lo[j] + 1
            if cnt[j] < 1:
                cnt[j] = 0
            total *= cnt[j]
            idx[j] = 0
        err_branch = -1.0          # FK error of the branch (turns 2 pi apart share it)
        for _ in range(total):
            clipped = False
            for j in range(6):
                v = B[b, j] + two_pi * (lo[j] + idx[j])
                w = min(max(v, q_min[j]), q_max[j])
                if w != v:
                    clipped = True
                Q1[0, j] = w
            j = 5                  # next index (mixed radix, last joint fastest)
            while j >= 0:
                idx[j] += 1
                if idx[j] < cnt[j]:
                    break
                idx[j] = 0
                j -= 1
            if clipped or err_branch < 0.0:
                tcp_kernel(Q1, M, axes, T_wb, T_6f, T_ft, poses, tcp)
                err = 0.0
                for r in range(3):
                    for c in range(4):
                        e = abs(tcp[0, r, c] - T_targets[o, r, c])
                        if e > err:
                            err = e
                if not clipped:
                    err_branch = err
            else:
                err = err_branch
            if err <= tol:
                dup = False
                for k in range(start, n_out):
                    d = 0.0
                    for j2 in range(6):
                        d = max(d, abs(out[k, j2] - Q1[0, j2]))
                    if d < dedupe_eps:
                        dup = True
                        break
                if not dup:
                    for j2 in range(6):
                        out[n_out, j2] = Q1[0, j2]
                    out_owner[n_out] = o
                    n_out += 1
            elif err < 1e-4:
                for j2 in range(6):
                    near[n_near, j2] = Q1[0, j2]
                near_owner[n_near] = o
                n_near += 1
    return n_out, n_near


@nb.njit(cache=True, nogil=True)
def rigid_error(T):
    """Max deviation of a 4x4 matrix from a rigid transform: |R^T R - I|, |det R - 1|, last row;
    inf if any entry is not finite."""
    for r in range(4):
        for c in range(4):
            if not np.isfinite(T[r, c]):
                return np.inf
    e = 0.0
    for i in range(3):
        for j in range(3):
            s = T[0, i] * T[0, j] + T[1, i] * T[1, j] + T[2, i] * T[2, j]
            e = max(e, abs(s - (1.0 if i == j else 0.0)))
    det = (T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1])
           - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
           + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0]))
    e = max(e, abs(det - 1.0))
    e = max(e, abs(T[3, 0]), abs(T[3, 1]), abs(T[3, 2]), abs(T[3, 3] - 1.0))
    return e


@nb.njit(cache=True, nogil=True)
def wrap_finite(S):
    """Rows of S (k, 6) with all entries finite, each angle wrapped to (-pi, pi]."""
    two_pi = 2.0 * np.pi
    out = np.empty_like(S)
    n = 0
    for i in range(S.shape[0]):
        ok = True
        for j in range(6):
            if not np.isfinite(S[i, j]):
                ok = False
        if ok:
            for j in range(6):
                v = S[i, j]
                w = np.pi - ((np.pi - v) % two_pi)
                out[n, j] = w
            n += 1
    return out[:n]


@nb.njit(cache=True, nogil=True)
def local_motion_bound(poses, axes, cap_link, P0, P1, cap_r, r_glob, dq, out):
    """Configuration-dependent certified motion bound (see RobotModel.motion_bound_local).

    poses (8, 4, 4): link poses at the start configuration; dq (6,) = |q_b - q_a|; r_glob (8, 6)
    the configuration-independent radii. out (8,) receives, per link L,
    sum_j dq_j * min(r[L, j], D_j + sum_{k > j} r[L, k] dq_k), where D_j is the largest distance
    of the link's capsules from joint j's axis at the start configuration.
    """
    k = cap_link.shape[0]
    for L in range(8):
        out[L] = 0.0
    for L in range(1, 8):
        jl = min(L, 6) - 1
        for j in range(jl + 1):
            ox = poses[j + 1, 0, 3]
            oy = poses[j + 1, 1, 3]
            oz = poses[j + 1, 2, 3]
            ax = (poses[j + 1, 0, 0] * axes[j, 0] + poses[j + 1, 0, 1] * axes[j, 1]
                  + poses[j + 1, 0, 2] * axes[j, 2])
            ay = (poses[j + 1, 1, 0] * axes[j, 0] + poses[j + 1, 1, 1] * axes[j, 1]
                  + poses[j + 1, 1, 2] * axes[j, 2])
            az = (poses[j + 1, 2, 0] * axes[j, 0] + poses[j + 1, 2, 1] * axes[j, 1]
                  + poses[j + 1, 2, 2] * axes[j, 2])
            D = -1.0
            for i in range(k):
                if cap_link[i] != L:
                    continue
                for e in range(2):
                    if e == 0:
                        px, py, pz = P0[i, 0], P0[i, 1], P0[i, 2]
                    else:
                        px, py, pz = P1[i, 0], P1[i, 1], P1[i, 2]
                    wx = (poses[L, 0, 0] * px + poses[L, 0, 1] * py + poses[L, 0, 2] * pz
                          + poses[L, 0, 3] - ox)
                    wy = (poses[L, 1, 0] * px + poses[L, 1, 1] * py + poses[L, 1, 2] * pz
                          + poses[L, 1, 3] - oy)
                    wz = (poses[L, 2, 0] * px + poses[L, 2, 1] * py + poses[L, 2, 2] * pz
                          + poses[L, 2, 3] - oz)
                    t = wx * ax + wy * ay + wz * az
                    d2 = wx * wx + wy * wy + wz * wz - t * t
                    d = np.sqrt(max(d2, 0.0)) + cap_r[i]
                    if d > D:
                        D = d
            if D < 0.0:            # no capsule: the link frame origin
                wx = poses[L, 0, 3] - ox
                wy = poses[L, 1, 3] - oy
                wz = poses[L, 2, 3] - oz
                t = wx * ax + wy * ay + wz * az
                D = np.sqrt(max(wx * wx + wy * wy + wz * wz - t * t, 0.0))
            tail = 0.0
            for kk in range(j + 1, jl + 1):
                tail += r_glob[L, kk] * dq[kk]
            out[L] += dq[j] * min(r_glob[L, j], D + tail)
