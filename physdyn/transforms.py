"""Rigid and similarity transforms: Umeyama alignment and rotation conversions.

All functions are numpy-only and vectorised over leading axes where noted.
"""

from __future__ import annotations

import numpy as np

from physdyn.errors import InputError, check_shape

__all__ = ["Similarity", "apply_similarity", "umeyama"]


class Similarity:
    """x -> s R x + t.

    Attributes:
        s: Scale (1.0 for a rigid fit).
        R: (3, 3) rotation.
        t: (3,) translation [m].
    """

    __slots__ = ("R", "s", "t")

    def __init__(self, s: float, R: np.ndarray, t: np.ndarray) -> None:
        self.s = float(s)
        self.R = np.asarray(R, dtype=np.float64)
        self.t = np.asarray(t, dtype=np.float64)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Apply to points (..., 3)."""
        return apply_similarity(self, x)

    def __repr__(self) -> str:
        return f"Similarity(s={self.s:.6g}, R={self.R.tolist()}, t={self.t.tolist()})"


def umeyama(src: np.ndarray, dst: np.ndarray, with_scale: bool = True) -> Similarity:
    """Least-squares similarity (Umeyama 1991) with ``dst ≈ s R src + t``.

    Minimises sum_i ||dst_i - (s R src_i + t)||^2 over s > 0, R in SO(3)
    (reflections are excluded), t.

    Args:
        src: (N, 3) points (any unit; ``t`` comes out in ``dst``'s).
        dst: (N, 3) corresponding points.
        with_scale: Fit the scale s; otherwise s = 1 (rigid fit).

    Returns:
        The fitted :class:`Similarity`. With fewer than 3 non-collinear points
        the rotation about the degenerate axis is the minimum-norm choice SVD gives.
        Points without spread (all equal) give s = 1.

    Raises:
        InputError: ``src`` or ``dst`` not a numeric (N, 3) array or not finite
            (NaN/inf), or the two of different lengths or empty.
    """
    src = check_shape(src, (None, 3), "src", "umeyama")
    dst = check_shape(dst, (None, 3), "dst", "umeyama")
    if src.shape != dst.shape or src.shape[0] < 1:
        raise InputError(
            "umeyama", "points", "two (N, 3) arrays of equal N >= 1", f"{src.shape} and {dst.shape}"
        )
    mu_s, mu_d = src.mean(0), dst.mean(0)
    xs, xd = src - mu_s, dst - mu_d
    cov = xd.T @ xs / src.shape[0]
    U, D, Vt = np.linalg.svd(cov)
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        S[2, 2] = -1.0
    R = U @ S @ Vt
    var_s = (xs**2).sum() / src.shape[0]
    s = float(np.trace(np.diag(D) @ S) / var_s) if (with_scale and var_s > 0) else 1.0
    t = mu_d - s * R @ mu_s
    return Similarity(s, R, t)


def apply_similarity(sim: Similarity, x: np.ndarray) -> np.ndarray:
    """Map points x (..., 3) to ``s R x + t``.

    Args:
        sim: The similarity (scale ``s``, rotation ``R`` (3, 3), translation ``t`` (3,)).
        x: (..., 3) points, in the units ``sim`` was fitted on (e.g. [m]).

    Returns:
        (..., 3) float64 transformed points, the shape of ``x``.
    """
    x = np.asarray(x, dtype=np.float64)
    return sim.s * x @ sim.R.T + sim.t
