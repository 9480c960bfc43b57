"""Active-set hot start: solve a frame's QP by guessing which rows are tight.

Consecutive frames of a motion are nearly the same QP, and so are their
optimal active sets (the rows held at a bound: the no-sliding rows of a planted
foot, the non-penetration rows of points on the floor, the zero bounds of
unloaded pyramid edges). With the set W of rows guessed tight, each at its
bound b_W, the QP

    min 1/2 x'Hx + g'x   s.t.  A x = b,  l <= C x <= u

reduces to one linear KKT system. With H = L L' (Cholesky) and the equality
rows and guessed rows stacked as E = [A; C_W], e = [b; b_W]:

    x0 = -H^-1 g,   S = E H^-1 E' = Y'Y with Y = L^-1 E',
    S nu = E x0 - e,   x = x0 - H^-1 E' nu.

The guess is *accepted only if* (x, nu) satisfies the QP's KKT conditions: every
row outside W inside [l - eps, u + eps], and every multiplier of W with the sign
of its bound (nu >= 0 at an upper bound, <= 0 at a lower one, ProxSuite's
convention), up to a dual residual of eps; the rows of W at their bounds and the
stationarity residual ||Hx + g + A'y + C'z||_inf within eps are checked too
(not trusted: S may be ill-conditioned). Then x is the QP's minimiser to the
same tolerance as ProxSuite's own stopping test (eps = ``Config.eps_abs``).
Otherwise the guess is corrected the
primal-dual active-set way (violated rows join W at the bound they cross,
multipliers of the wrong sign leave it) and tried again, at most ``max_trials``
times; the caller then solves with ProxSuite. :class:`physdyn.qp.FrameQP` guesses
the previous frame's tight rows, and no tight row on the first frame.

On the optimizer benchmark's 1500 recorded QPs (60 fps dance), with up to 10
KKT solves, the previous frame's active set was accepted on 99.7 % of the frames
at 1.7 solves each, in 0.31x the time of ProxSuite alone (benchmarks/RESULTS.md,
"QP solver"). The accelerations differ from ProxSuite's by 8e-10 (median over
frames of the largest coordinate difference): ProxSuite stops at its 1e-5
tolerance, inside which this stiff problem leaves some directions loose (up to
1.4 m/s^2 on one frame; changing ProxSuite's own mu_in moves them by up to 6).

The kernel is compiled with numba when it is installed (one LAPACK Cholesky of
the 91 x 91 H, then triangular solves written as loops); without numba the same
function runs as Python, slowly but with the same result.
"""

from __future__ import annotations

import numpy as np

try:
    from numba import njit
except ImportError:  # pragma: no cover - numba is a dependency, but degrade gracefully
    njit = None  # type: ignore[assignment]

__all__ = ["COMPILED", "hot_start"]

COMPILED = njit is not None


def _forward(L: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """Forward substitution: out = L^-1 b, L lower triangular (n, n), b and out (n,)."""
    n = b.shape[0]
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= L[i, j] * out[j]
        out[i] = s / L[i, i]


def _backward(L: np.ndarray, c: np.ndarray) -> None:
    """Back substitution in place: c = L'^-1 c, L lower triangular (n, n), c (n,).

    Column-oriented on L', so it reads rows of L (contiguous).
    """
    n = c.shape[0]
    for i in range(n - 1, -1, -1):
        c[i] /= L[i, i]
        ci = c[i]
        for j in range(i):
            c[j] -= ci * L[i, j]


def _hot_start(
    H: np.ndarray,
    g: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    C: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    side: np.ndarray,
    eps: float,
    inf: float,
    max_trials: int,
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
) -> int:
    n, n_eq, n_in = H.shape[0], A.shape[0], C.shape[0]
    L = np.linalg.cholesky(H)
    c0 = np.empty(n)  # c0 = -L^-1 g, so that x0 = -H^-1 g = L'^-1 c0
    _forward(L, -g, c0)
    # Rows of Y' = (L^-1 E')', computed once per row when it first joins W.
    Yt = np.empty((n_eq + n_in, n))
    have = np.zeros(n_in, dtype=np.bool_)
    for r in range(n_eq):
        _forward(L, A[r], Yt[r])
    for i in range(n_in):  # a guess at an absent bound is no guess
        if (side[i] > 0 and hi[i] >= 0.5 * inf) or (side[i] < 0 and lo[i] <= -0.5 * inf):
            side[i] = 0
    scale = np.zeros(n_in)  # largest coefficient of each row: its dual residual per unit z
    for i in range(n_in):
        for j in range(n):
            scale[i] = max(scale[i], abs(C[i, j]))
    idx = np.empty(n_eq + n_in, dtype=np.int64)  # rows of Yt in W: equalities, then C_W
    for r in range(n_eq):
        idx[r] = r
    for trial in range(1, max_trials + 1):
        m = n_eq
        for i in range(n_in):
            if side[i] != 0:
                if not have[i]:
                    _forward(L, C[i], Yt[n_eq + i])
                    have[i] = True
                idx[m] = n_eq + i
                m += 1
        Yw = Yt[idx[:m]]  # (m, n)
        e = np.empty(m)
        for r in range(n_eq):
            e[r] = b[r]
        for r in range(n_eq, m):
            i = idx[r] - n_eq
            e[r] = hi[i] if side[i] > 0 else lo[i]
        # S nu = E x0 - e with S = Y'Y and E x0 = Y' c0; then x = L'^-1 (c0 - Y nu).
        nu = np.linalg.solve(Yw @ Yw.T, Yw @ c0 - e) if m > 0 else np.zeros(0)
        x[:] = c0 - Yw.T @ nu if m > 0 else c0
        _backward(L, x)
        ok = True
        for r in range(n_eq, m):  # multipliers: the sign of their bound
            i = idx[r] - n_eq
            if side[i] * nu[r] * scale[i] < -eps and lo[i] != hi[i]:
                side[i] = 0
                ok = False
        Cx = C @ x
        for r in range(n_eq):  # the equalities and W's rows at their bounds, checked
            if abs(A[r] @ x - b[r]) > eps:  # (S may be ill-conditioned)
                return 0
        for r in range(n_eq, m):
            if abs(Cx[idx[r] - n_eq] - e[r]) > eps:
                return 0
        for i in range(n_in):  # every row inside its bounds
            if Cx[i] > hi[i] + eps:
                side[i] = 1
                ok = False
            elif Cx[i] < lo[i] - eps:
                side[i] = -1
                ok = False
        if ok:  # stationarity, checked rather than trusted
            y[:] = nu[:n_eq]
            z[:] = 0.0
            for r in range(n_eq, m):
                z[idx[r] - n_eq] = nu[r]
            res = H @ x + g + C.T @ z
            if n_eq > 0:
                res += A.T @ y
            if np.max(np.abs(res)) > eps:
                return 0
            return trial
    return 0


if COMPILED:
    # Reassociation lets the triangular solves' dot products vectorise; no
    # finite-math flags, so NaN and inf checks stay meaningful.
    _forward = njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})(_forward)
    _backward = njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})(_backward)
    _hot_start = njit(cache=True, nogil=True)(_hot_start)


def hot_start(
    H: np.ndarray,
    g: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    C: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    side: np.ndarray,
    eps: float,
    inf: float,
    max_trials: int = 10,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int] | None:
    """Solve the QP from a guessed active set, verified by its KKT conditions.

    Args:
        H: (n, n) cost Hessian, positive definite.
        g: (n,) cost gradient.
        A: (n_eq, n) equality rows.
        b: (n_eq,) their right-hand side.
        C: (n_in, n) inequality rows.
        lo: (n_in,) lower bounds of C x (below ``-inf / 2``: absent).
        hi: (n_in,) upper bounds of C x (above ``inf / 2``: absent).
        side: (n_in,) int8 guess, +1 row at its upper bound, -1 at its lower bound,
            0 free. Updated in place: on success, the accepted active set.
        eps: Primal and dual tolerance (ProxSuite's ``eps_abs``).
        inf: The magnitude standing for an absent bound.
        max_trials: KKT solves before giving up.

    Returns:
        ``(x, y, z, trials)``: the minimiser (n,), the multipliers of the equality
        rows (n_eq,) and of the inequality rows (n_in,) in ProxSuite's sign
        convention (z > 0 at an upper bound, z < 0 at a lower one), and the
        number of KKT solves; or ``None`` when no guess was verified (also when H
        or a guessed set's Schur complement is singular).
    """
    n = H.shape[0]
    x, y, z = np.empty(n), np.empty(A.shape[0]), np.empty(C.shape[0])
    try:
        trials = _hot_start(H, g, A, b, C, lo, hi, side, eps, inf, max_trials, x, y, z)
    except np.linalg.LinAlgError:
        return None
    if trials == 0 or not np.all(np.isfinite(x)):
        return None
    return x, y, z, trials
