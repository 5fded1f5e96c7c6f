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
            B = np.empty((3, 4))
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
