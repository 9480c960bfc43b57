"""Compiled point pass of :class:`physdyn.Dynamics` (numba), for spherical / free-flyer models.

Given the world-frame joint Jacobian J_w and its time derivative (6, nv), this
computes for each point k, fixed at offset o_k in the frame of a joint j whose
three angular Jacobian columns are its rotation R_j (spherical and free-flyer
joints), in one loop instead of ~40 small numpy calls:

* p_j = vee(J_lin[:, c] R_j^T) (the linear columns are p_j x R_j e_c),
  p_k = p_j + R_j o_k;
* jac_k[:, c] = J_lin[:, c] + J_ang[:, c] x p_k on the support of j, else 0;
* (v_o, w) = J_w (S_j v), (a_o, alpha) = J_dot_w (S_j v);
* vel_k = v_o + w x p_k, drift_k = a_o + alpha x p_k + w x vel_k.

The numpy implementation in :mod:`physdyn.dynamics` computes the same and is the
reference in the tests; it is used when numba is not installed.
"""

from __future__ import annotations

import numpy as np

from physdyn._numba import AVAILABLE, compiled

__all__ = ["AVAILABLE", "point_pass"]


def _point_pass(
    Jw: np.ndarray,
    dJw: np.ndarray,
    v: np.ndarray,
    mask: np.ndarray,
    ang_cols: np.ndarray,
    offsets: np.ndarray,
    pos: np.ndarray,
    jac: np.ndarray,
    vel: np.ndarray,
    drift: np.ndarray,
) -> None:
    K, nv = mask.shape
    for k in range(K):
        c0, c1, c2 = ang_cols[k, 0], ang_cols[k, 1], ang_cols[k, 2]
        # p_j = vee(L R^T): p_x = sum_c L[2,c] R[1,c], p_y = L[0,c] R[2,c], p_z = L[1,c] R[0,c].
        px = Jw[2, c0] * Jw[4, c0] + Jw[2, c1] * Jw[4, c1] + Jw[2, c2] * Jw[4, c2]
        py = Jw[0, c0] * Jw[5, c0] + Jw[0, c1] * Jw[5, c1] + Jw[0, c2] * Jw[5, c2]
        pz = Jw[1, c0] * Jw[3, c0] + Jw[1, c1] * Jw[3, c1] + Jw[1, c2] * Jw[3, c2]
        ox, oy, oz = offsets[k, 0], offsets[k, 1], offsets[k, 2]
        # R_j o_k with R_j[:, c] = J_ang[:, col_c].
        px += Jw[3, c0] * ox + Jw[3, c1] * oy + Jw[3, c2] * oz
        py += Jw[4, c0] * ox + Jw[4, c1] * oy + Jw[4, c2] * oz
        pz += Jw[5, c0] * ox + Jw[5, c1] * oy + Jw[5, c2] * oz
        pos[k, 0], pos[k, 1], pos[k, 2] = px, py, pz
        V = np.zeros(6)
        dV = np.zeros(6)
        for c in range(nv):
            if mask[k, c]:
                wx, wy, wz = Jw[3, c], Jw[4, c], Jw[5, c]
                jac[k, 0, c] = Jw[0, c] + wy * pz - wz * py
                jac[k, 1, c] = Jw[1, c] + wz * px - wx * pz
                jac[k, 2, c] = Jw[2, c] + wx * py - wy * px
                vc = v[c]
                for i in range(6):
                    V[i] += Jw[i, c] * vc
                    dV[i] += dJw[i, c] * vc
            else:
                jac[k, 0, c] = 0.0
                jac[k, 1, c] = 0.0
                jac[k, 2, c] = 0.0
        wx, wy, wz = V[3], V[4], V[5]
        vx = V[0] + wy * pz - wz * py
        vy = V[1] + wz * px - wx * pz
        vz = V[2] + wx * py - wy * px
        vel[k, 0], vel[k, 1], vel[k, 2] = vx, vy, vz
        ax, ay, az = dV[3], dV[4], dV[5]
        drift[k, 0] = dV[0] + ay * pz - az * py + wy * vz - wz * vy
        drift[k, 1] = dV[1] + az * px - ax * pz + wz * vx - wx * vz
        drift[k, 2] = dV[2] + ax * py - ay * px + wx * vy - wy * vx


point_pass = compiled(_point_pass)
