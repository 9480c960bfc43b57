"""Compiled height-map query of :meth:`physdyn.scene.HeightMap.surface` (numba).

The optimizer asks for the height and the normal under its 28 points every
frame. In numpy that is some twenty array operations on 28-element arrays,
about 100 µs of call overhead per frame; this loop does the same arithmetic in
about a microsecond. :meth:`HeightMap.surface` falls back to its numpy version,
the reference in the tests, when numba is missing.
"""

from __future__ import annotations

import math

import numpy as np

from physdyn._numba import AVAILABLE, compiled

__all__ = ["AVAILABLE", "surface"]


def _surface(
    cells: np.ndarray,
    bounds: np.ndarray,
    shape: np.ndarray,
    x: np.ndarray,
    z: np.ndarray,
    h: np.ndarray,
    n: np.ndarray,
) -> None:
    """Heights h (N,) and unit normals n (N, 3) of the bilinear map at (x, z), in place.

    ``cells`` are :attr:`HeightMap._cells`, ``bounds`` (x0, z0, x1, z1) [m] and
    ``shape`` (nx, nz); the maths is :meth:`HeightMap.surface`'s, operation by operation.
    """
    x0, z0, x1, z1 = bounds[0], bounds[1], bounds[2], bounds[3]
    nx, nz = shape[0], shape[1]
    dx = (x1 - x0) / (nx - 1)
    dz = (z1 - z0) / (nz - 1)
    ix, iz = 1.0 / dx, 1.0 / dz
    for k in range(x.shape[0]):
        u = min(max((x[k] - x0) * ix, 0.0), (nx - 1) - 1e-9)
        w = min(max((z[k] - z0) * iz, 0.0), (nz - 1) - 1e-9)
        i, j = int(u), int(w)
        u -= i
        w -= j
        row = i * nz + j
        c0, c1, c2, c3 = cells[row, 0], cells[row, 1], cells[row, 2], cells[row, 3]
        h[k] = c0 + u * c1 + w * (c2 + u * c3)
        hx = 0.0 if (x[k] < x0 or x[k] > x1) else (c1 + w * c3) / dx
        hz = 0.0 if (z[k] < z0 or z[k] > z1) else (c2 + u * c3) / dz
        norm = math.sqrt(hx * hx + 1.0 + hz * hz)
        n[k, 0], n[k, 1], n[k, 2] = -hx / norm, 1.0 / norm, -hz / norm


surface = compiled(_surface)
