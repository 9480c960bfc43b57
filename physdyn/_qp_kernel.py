"""Compiled assembly of the per-frame QP (numba), the same maths as ``FrameQP._assemble_numpy``.

:func:`fill_rows` writes the stacked least-squares rows (X, y), the inequality
rows (C, l, u) and the force map's torque T_f = -Jc^T G from the dynamics pass;
the caller forms H = X^T X and g = -X^T y with numpy (a BLAS syrk: numpy's
product measured 40 µs where numba's ``np.dot`` inside the kernel took 60-85 µs);
:func:`add_diagonal_terms` adds the identity-like cost terms. Together they
replace about a hundred small numpy calls: the numpy assembly measured 235 µs per
frame, this one 74-88 µs (standalone, on the benchmark's states).

``par`` packs the configuration's scalars (built once by :class:`FrameQP`, see
:data:`PAR` for the layout): weights, gains, switches as 0/1 and thresholds,
``inf`` standing for "no gate". The numpy path in :mod:`physdyn.qp` is the
reference in the tests and the fallback when numba is missing.
"""

from __future__ import annotations

import numpy as np

from physdyn._numba import AVAILABLE, compiled

__all__ = ["AVAILABLE", "PAR", "add_diagonal_terms", "fill_rows"]

#: Layout of the ``par`` vector.
PAR = (
    "dt",
    "w_lin",
    "kp_lin",
    "kd_lin",
    "lin_relative",
    "w_drift_soft",
    "w_touch",
    "touch_range",
    "touch_time",
    "w_ang",
    "w_lambda",
    "lambda_min_height",
    "w_f",
    "w_acc",
    "no_sliding",
    "slide_gate",
    "slide_eps",
    "anchor_reach",
    "non_penetration",
    "gate_distance",
    "force_cap",
    "root_cap",
    "inf",
    "depenetration",
    "gate_ramp",
    "touch_speed",
    "slide_release",
    "w_hover",
)


def _fill_rows(
    M: np.ndarray,
    h: np.ndarray,
    J: np.ndarray,
    drifts: np.ndarray,
    pos: np.ndarray,
    vel: np.ndarray,
    v: np.ndarray,
    R: np.ndarray,
    ref_joints: np.ndarray,
    ref_joint_vel: np.ndarray,
    root_target: np.ndarray,
    contact: np.ndarray,
    approach: np.ndarray,
    dist: np.ndarray,
    normal: np.ndarray,
    G: np.ndarray,
    t1: np.ndarray,
    t2: np.ndarray,
    anchor: np.ndarray,
    w_tau: np.ndarray,
    lin_joints: np.ndarray,
    par: np.ndarray,
    X: np.ndarray,
    y: np.ndarray,
    C: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    T_f: np.ndarray,
    push: np.ndarray,
    planted: np.ndarray,
    anchor_next: np.ndarray,
) -> int:
    """Fill the rows and bounds of one frame; return the number of rows of X, y filled.

    Fills X, y (rows, n), C (n_in, n), lo, hi (n_in,), T_f (nv, 16), push, planted
    (4,) and anchor_next (4, 3) (:attr:`physdyn.qp.FrameProblem.anchors`);
    ``anchor`` (4, 3) is where each foot point was planted, NaN where it was not.
    The force columns of points that may not push are left zero in C (their
    f_k = 0 is imposed by :func:`add_diagonal_terms`' decoupling).

    Points: J, drifts, pos, vel are in the dynamics' order (24 joints, then the
    4 foot points); dist, normal in the QP's (4 foot points, then 24 joints).
    """
    nv = M.shape[0]
    n = X.shape[1]
    nf = n - nv
    K = 4
    dt = par[0]
    w_lin, kp_lin, kd_lin, relative = par[1], par[2], par[3], par[4] > 0.5
    w_drift = par[5]
    w_touch, touch_range, touch_time = par[6], par[7], par[8]
    no_sliding, slide_gate, slide_eps, reach = par[14] > 0.5, par[15], par[16], par[17]
    non_penetration, gate_distance = par[18] > 0.5, par[19]
    force_cap, root_cap, inf = par[20], par[21], par[22]
    depenetration, gate_ramp, touch_speed = par[23], par[24], par[25]
    release = par[26]  # 0: a labelled point above slide_gate is free
    w_hover = par[27]

    # T_f = -Jc^T G; G is block diagonal (point k's 3 rows x its 4 edge columns).
    for c in range(nv):
        for k in range(K):
            for e in range(4):
                col = 4 * k + e
                T_f[c, col] = -(
                    J[24 + k, 0, c] * G[3 * k, col]
                    + J[24 + k, 1, c] * G[3 * k + 1, col]
                    + J[24 + k, 2, c] * G[3 * k + 2, col]
                )

    # Torque rows through the equation of motion, then (R tau_root,lin)_y.
    for r in range(nv):
        w = w_tau[r]
        for c in range(nv):
            X[r, c] = w * M[r, c]
        for c in range(nf):
            X[r, nv + c] = w * T_f[r, c]
        y[r] = -w * h[r]
    w = w_tau[nv]
    for c in range(nv):
        X[nv, c] = w * (R[1, 0] * M[0, c] + R[1, 1] * M[1, c] + R[1, 2] * M[2, c])
    for c in range(nf):
        X[nv, nv + c] = w * (R[1, 0] * T_f[0, c] + R[1, 1] * T_f[1, c] + R[1, 2] * T_f[2, c])
    y[nv] = -w * (R[1, 0] * h[0] + R[1, 1] * h[1] + R[1, 2] * h[2])
    r = nv + 1

    # Linear PD (a only; the force columns of these rows stay zero).
    if w_lin > 0.0:
        for idx in lin_joints:
            for i in range(3):
                if relative:
                    for c in range(nv):
                        X[r, c] = w_lin * (J[idx, i, c] - J[0, i, c])
                    dp = (ref_joints[idx, i] - ref_joints[0, i]) - (pos[idx, i] - pos[0, i])
                    dv = (ref_joint_vel[idx, i] - ref_joint_vel[0, i]) - (vel[idx, i] - vel[0, i])
                    target = kp_lin * dp + kd_lin * dv - (drifts[idx, i] - drifts[0, i])
                else:
                    for c in range(nv):
                        X[r, c] = w_lin * J[idx, i, c]
                    target = kp_lin * dt * ref_joint_vel[idx, i] - kd_lin * vel[idx, i]
                    target -= drifts[idx, i]
                for c in range(nv, n):
                    X[r, c] = 0.0
                y[r] = w_lin * target
                r += 1

    # Soft root supervision: w (R a_lin - target).
    if w_drift > 0.0:
        for i in range(3):
            for c in range(n):
                X[r, c] = 0.0
            for c in range(3):
                X[r, c] = w_drift * R[i, c]
            y[r] = w_drift * root_target[i]
            r += 1

    # Touchdown for labelled foot points hovering above the surface.
    if w_touch > 0.0:
        for k in range(K):
            d = dist[k]
            if approach[k] and d > 0.0 and d < touch_range:
                nvel = 0.0
                for c in range(nv):
                    jn = normal[k, 0] * J[24 + k, 0, c]
                    jn += normal[k, 1] * J[24 + k, 1, c]
                    jn += normal[k, 2] * J[24 + k, 2, c]
                    X[r, c] = w_touch * jn
                    nvel += jn * v[c]
                for c in range(nv, n):
                    X[r, c] = 0.0
                y[r] = w_touch * (-min(d / touch_time, touch_speed) - nvel) / dt
                r += 1

    # Hover: a labelled point above slide_gate keeps its tangential velocity, softly:
    # w (t . J a + t . J v / dt) along t1 and t2 (rows r and r + 1).
    if w_hover > 0.0:
        for k in range(K):
            d = dist[k]
            if contact[k] and d > slide_gate and d < touch_range:
                p = 24 + k
                v1 = 0.0
                v2 = 0.0
                for c in range(nv):
                    a1 = t1[k, 0] * J[p, 0, c] + t1[k, 1] * J[p, 1, c] + t1[k, 2] * J[p, 2, c]
                    a2 = t2[k, 0] * J[p, 0, c] + t2[k, 1] * J[p, 1, c] + t2[k, 2] * J[p, 2, c]
                    X[r, c] = w_hover * a1
                    X[r + 1, c] = w_hover * a2
                    v1 += a1 * v[c]
                    v2 += a2 * v[c]
                for c in range(nv, n):
                    X[r, c] = 0.0
                    X[r + 1, c] = 0.0
                y[r] = -w_hover * v1 / dt
                y[r + 1] = -w_hover * v2 / dt
                r += 2

    # Inequalities. Row blocks: slide (8), penetration (28), f >= 0 (16), caps (4), root (3).
    C[:, :] = 0.0
    lo[:] = -inf
    hi[:] = inf
    for k in range(K):
        planted[k] = no_sliding and contact[k] and dist[k] <= slide_gate
        if not planted[k]:
            anchor_next[k, :] = np.nan
        f1 = 0.0
        f2 = 0.0
        p = 24 + k
        for c in range(nv):
            a1 = t1[k, 0] * J[p, 0, c] + t1[k, 1] * J[p, 1, c] + t1[k, 2] * J[p, 2, c]
            a2 = t2[k, 0] * J[p, 0, c] + t2[k, 1] * J[p, 1, c] + t2[k, 2] * J[p, 2, c]
            C[k, c] = dt * a1
            C[K + k, c] = dt * a2
            f1 += a1 * v[c]
            f2 += a2 * v[c]
        if planted[k]:
            e1 = 0.0  # how far the point slid from its anchor, along t1 and t2
            e2 = 0.0
            for i in range(3):
                e1 += t1[k, i] * (pos[p, i] - anchor[k, i])
                e2 += t2[k, i] * (pos[p, i] - anchor[k, i])
            keep = e1 * e1 + e2 * e2 <= reach * reach  # False where NaN: no anchor
            for i in range(3):
                anchor_next[k, i] = anchor[k, i] if keep else pos[p, i]
            if keep:  # t . (p - p_anchor) / dt
                f1 += e1 / dt
                f2 += e2 / dt
            lo[k], hi[k] = -slide_eps - f1, slide_eps - f1
            lo[K + k], hi[K + k] = -slide_eps - f2, slide_eps - f2
        elif no_sliding and contact[k] and release > 0.0:
            bound = slide_eps + (dist[k] - slide_gate) / release
            lo[k], hi[k] = -bound - f1, bound - f1
            lo[K + k], hi[K + k] = -bound - f2, bound - f2
    for i in range(28):
        p = 24 + i if i < K else i - K  # dynamics index of the QP's point i
        fn = 0.0
        for c in range(nv):
            jn = normal[i, 0] * J[p, 0, c] + normal[i, 1] * J[p, 1, c] + normal[i, 2] * J[p, 2, c]
            C[2 * K + i, c] = dt * jn
            fn += jn * v[c]
        if non_penetration:
            out = -dist[i] / dt
            if i >= K:  # a joint is moved out at most depenetration fast
                out = min(out, depenetration)
            lo[2 * K + i] = out - fn
    f_row0 = 2 * K + 28
    cap_row0 = f_row0 + nf
    root_row0 = cap_row0 + K
    for k in range(K):
        push[k] = contact[k] and dist[k] <= gate_distance
        for e in range(4):
            row = f_row0 + 4 * k + e
            if push[k]:
                C[row, nv + 4 * k + e] = 1.0
                C[cap_row0 + k, nv + 4 * k + e] = 1.0  # n . lambda_k = sum of its coefficients
                lo[row] = 0.0
        hi[cap_row0 + k] = force_cap
        if gate_ramp > 0.0 and gate_distance < inf and dist[k] > gate_distance - gate_ramp:
            hi[cap_row0 + k] = force_cap * max(0.0, (gate_distance - dist[k]) / gate_ramp)
    for i in range(3):
        for c in range(nv):
            C[root_row0 + i, c] = M[i, c]
        for c in range(nf):
            C[root_row0 + i, nv + c] = T_f[i, c] if push[c // 4] else 0.0
        lo[root_row0 + i] = -root_cap - h[i]
        hi[root_row0 + i] = root_cap - h[i]
    return r


def _add_diagonal_terms(
    H: np.ndarray,
    g: np.ndarray,
    ang_target: np.ndarray,
    rot: np.ndarray,
    dist: np.ndarray,
    GtG: np.ndarray,
    push: np.ndarray,
    par: np.ndarray,
) -> None:
    """Add the angular PD, force and acceleration regularisers to H (n, n) and g (n,).

    Then decouple the force coefficients of the points that may not push
    (identity block, zero gradient): f_k = 0 by elimination, not by active rows.
    """
    n = H.shape[0]
    nv = n - 16
    w_ang = par[9]
    w_lambda, lambda_min_height, w_f, w_acc = par[10], par[11], par[12], par[13]
    if w_ang > 0.0:  # identity rows of the rotational coordinates
        w2 = w_ang * w_ang
        for i in range(rot.shape[0]):
            j = rot[i]
            H[j, j] += w2
            g[j] -= w2 * ang_target[i]
    for k in range(4):  # height-weighted on lambda_k = G_k f_k
        wl = w_lambda * max(dist[k], lambda_min_height)
        wl2 = wl * wl
        for e in range(4):
            for f in range(4):
                H[nv + 4 * k + e, nv + 4 * k + f] += GtG[k, e, f] * wl2
    for c in range(nv, n):
        H[c, c] += w_f * w_f
    for c in range(nv):
        H[c, c] += w_acc * w_acc
    for k in range(4):
        if not push[k]:
            for e in range(4):
                c = nv + 4 * k + e
                for j in range(n):
                    H[c, j] = 0.0
                    H[j, c] = 0.0
                H[c, c] = 1.0
                g[c] = 0.0


fill_rows = compiled(_fill_rows)
add_diagonal_terms = compiled(_add_diagonal_terms)
