"""Scenes: meshes and primitives -> height map, surface normals, signed distance.

World frame: y up, metres (DESIGN.md §2, §4).

A :class:`Scene` is a union of solids. Each solid is either an infinite floor
(a half-space ``y <= height``) or a closed triangle mesh in world coordinates
(boxes, stairs and ramps are built as watertight meshes; a file is loaded with
trimesh). Three queries:

- ``scene.height(x, z)``: the height of the first surface hit by a ray cast
  straight down, read from a regular grid (:class:`HeightMap`) by bilinear
  interpolation. A scene made only of floors answers analytically.
- ``scene.normal(x, z)``: the unit normal of the interpolated height surface.
- ``scene.signed_distance(points)``: distance to the surface with Coal's BVH,
  positive outside / above, negative inside.

Height-map conventions (apply to every scene with a mesh):

- Grid nodes ``grid[i, j]`` sit at ``x0 + i * dx``, ``z0 + j * dz`` with
  ``dx = (x1 - x0) / (nx - 1)``; ``bounds = (x0, z0, x1, z1)`` is the mesh's
  x/z bounding box plus ``margin`` on every side.
- Each node holds the highest surface point above it (the first hit of a ray
  cast straight down). The default builder rasterises the upward-visible
  triangles onto the grid, which computes exactly that first hit for every
  node; ``method="ray"`` uses trimesh ray casting instead (fast only with
  embreex; pure numpy ray casting of 10^6 rays takes minutes).
- Nodes where the ray hits nothing (a scene without a floor) are filled with the
  height of the meshes' lowest vertex: the ground the scene stands on, so a table's
  legs, a box's or a staircase's bottom stand on an implicit floor, not on a
  plateau at their lowest top (the lowest hit, the rule until 2026-12-24, raised
  the room around a lone table to the table's top).
- Outside the grid a query is clamped to the nearest edge value and flagged.
- Vertical faces (risers, box sides) make ``h`` discontinuous; bilinear
  interpolation spreads the jump over one cell (a few millimetres at 1024
  cells over a few metres), and the normal inside that cell tilts towards the
  horizontal.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Literal, NamedTuple, overload

import numpy as np

from physdyn import _surface_kernel
from physdyn.errors import InputError, check_finite, check_shape, describe_value
from physdyn.io import atomic_savez
from physdyn.progress import progress_bar

__all__ = [
    "BESIDE_DEPTH",
    "BESIDE_REACH",
    "DEFAULT_MARGIN",
    "DEFAULT_RESOLUTION",
    "MAX_RESOLUTION",
    "SCENE_KEYS",
    "STEEP_NORMAL",
    "UNDER_DEPTH",
    "WALKABLE_NORMAL",
    "Z_UP_TO_Y_UP",
    "HeightMap",
    "Scene",
    "cache_dir",
    "plot_heightmap",
]

DEFAULT_RESOLUTION = 1024
#: Most height-map nodes per axis: 8192^2 float64 heights take 0.5 GB.
MAX_RESOLUTION = 8192
DEFAULT_MARGIN = 0.5
#: A point deeper than this below the height map's top, in a scene with overhangs, is
#: checked against the mesh: under a table top it stands on what is below it [m].
UNDER_DEPTH = 0.02
#: Below this n_y a height-map cell holds a vertical face (cos 80 deg): there
#: :meth:`Scene.clearance` reads the mesh's own top, not the blend of both sides.
STEEP_NORMAL = float(np.cos(np.radians(80.0)))

#: Least n_y of the surface a foot point can stand on, cos 45 deg: a surface steeper
#: than this is a side.
WALKABLE_NORMAL = float(np.cos(np.radians(45.0)))
#: Deepest a foot point is taken as sunk into a top [m]: deeper, and nearer a side of
#: the solid than its top, it is beside the solid (:meth:`Scene.clearance`).
BESIDE_DEPTH = 0.10
#: Farthest that rule looks sideways for the way out [m].
BESIDE_REACH = 0.30
_HASH_VERSION = b"physdyn-heightmap-v2"  # v2: no-hit nodes at the lowest vertex
#: The keys of a scene in an ``.npz`` (:meth:`Scene.to_arrays`; result files carry them).
SCENE_KEYS = ("scene", "scene_vertices", "scene_faces")

# z-up -> y-up: a proper rotation of -90 degrees about x, (x, y, z) -> (x, z, -y).
# The z-up "up" axis (0, 0, 1) becomes (0, 1, 0); the z-up "forward" y becomes -z.
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def cache_dir() -> Path:
    """The height-map cache folder: ``$PHYSDYN_CACHE`` or ``~/.cache/physdyn``."""
    env = os.environ.get("PHYSDYN_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "physdyn"


# ------------------------------------------------------------------- height map
#: Largest coordinate [m] of a height map's bounds (a city block is 1e3; beyond 1e6 the
#: cell size loses the precision of a float).
MAX_EXTENT = 1e6


@dataclass(frozen=True, eq=False)
class HeightMap:
    """A regular grid of surface heights h(x, z) with bilinear queries.

    Attributes:
        bounds: ``(x0, z0, x1, z1)`` [m], the grid covers x in [x0, x1], z in [z0, z1].
        resolution: ``(nx, nz)`` number of grid nodes along x and z (each >= 2).
        grid: (nx, nz) heights [m]; ``grid[i, j]`` at ``(x0 + i dx, z0 + j dz)``.
        key: Content hash of what the map was built from ("" when unknown).
    """

    bounds: tuple[float, float, float, float]
    resolution: tuple[int, int]
    grid: np.ndarray
    key: str = ""

    def __post_init__(self) -> None:
        b = tuple(float(v) for v in self.bounds)
        if (
            len(b) != 4
            or not all(np.isfinite(b))
            or not (b[2] > b[0] and b[3] > b[1])
            or max(map(abs, b)) > MAX_EXTENT
        ):
            raise InputError(
                "HeightMap",
                "bounds",
                f"(x0, z0, x1, z1) with x1 > x0, z1 > z0, within +-{MAX_EXTENT:g} m",
                f"{b}",
            )
        raw = np.asarray(self.resolution)
        if raw.shape != (2,) or raw.dtype.kind not in "iuf" or (raw != np.round(raw)).any():
            raise InputError("HeightMap", "resolution", "two whole numbers (nx, nz)", f"{raw}")
        res = tuple(int(v) for v in raw)
        if min(res) < 2:
            raise InputError("HeightMap", "resolution", "(nx, nz) with nx, nz >= 2", f"{res}")
        if np.iscomplexobj(self.grid):
            raise InputError("HeightMap", "grid", "real heights [m]", "complex values")
        grid = np.ascontiguousarray(self.grid, dtype=np.float64)
        if grid.shape != res:
            raise InputError("HeightMap", "grid", f"an array of shape {res}", f"{grid.shape}")
        check_finite(grid, "grid", "HeightMap")
        grid.setflags(write=False)
        object.__setattr__(self, "bounds", b)
        object.__setattr__(self, "resolution", res)
        object.__setattr__(self, "grid", grid)

    @property
    def spacing(self) -> tuple[float, float]:
        """Node spacing ``(dx, dz)`` [m]."""
        x0, z0, x1, z1 = self.bounds
        nx, nz = self.resolution
        return (x1 - x0) / (nx - 1), (z1 - z0) / (nz - 1)

    @property
    def xs(self) -> np.ndarray:
        """(nx,) x coordinates of the grid nodes [m]."""
        return np.linspace(self.bounds[0], self.bounds[2], self.resolution[0])

    @property
    def zs(self) -> np.ndarray:
        """(nz,) z coordinates of the grid nodes [m]."""
        return np.linspace(self.bounds[1], self.bounds[3], self.resolution[1])

    @cached_property
    def _cells(self) -> np.ndarray:
        """(nx * nz, 4) bilinear coefficients of the cell whose lower-left node is k.

        Row k = (g00, g10 - g00, g01 - g00, g11 - g10 - g01 + g00), so that
        h = c0 + u c1 + w (c2 + u c3) with u, w the fractions along x, z. One
        gather of a 32-byte row per query instead of four scattered ones keeps
        10^6 random queries within tens of milliseconds. Rows of the last
        row/column of nodes are never addressed (left zero).
        """
        g = self.grid
        nx, nz = self.resolution
        c = np.zeros((nx, nz, 4))
        c[..., 0] = g
        c[:-1, :, 1] = g[1:, :] - g[:-1, :]
        c[:, :-1, 2] = g[:, 1:] - g[:, :-1]
        c[:-1, :-1, 3] = g[1:, 1:] - g[1:, :-1] - g[:-1, 1:] + g[:-1, :-1]
        cells = c.reshape(-1, 4)
        cells.setflags(write=False)
        return cells

    def _locate(self, x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cell coefficients (N, 4) of each query (see ``_cells``) and fractions u, w (N,)."""
        x0, z0, _, _ = self.bounds
        nx, nz = self.resolution
        dx, dz = self.spacing
        fx = x - x0
        fx *= 1.0 / dx
        fz = z - z0
        fz *= 1.0 / dz
        # Clamping the coordinate is what makes outside queries take the edge value;
        # the upper clamp just below nx - 1 keeps the cell index <= nx - 2 (the
        # height error of the 1e-9 cell shift is ~1e-9 of one cell's rise).
        np.clip(fx, 0.0, (nx - 1) - 1e-9, out=fx)
        np.clip(fz, 0.0, (nz - 1) - 1e-9, out=fz)
        i = fx.astype(np.intp)
        j = fz.astype(np.intp)
        fx -= i
        fz -= j
        i *= nz
        i += j
        # np.take on axis 0 is ~5x faster than fancy indexing for (N, 4) rows.
        return np.take(self._cells, i, axis=0), fx, fz

    def outside(self, x: Any, z: Any) -> np.ndarray:
        """Bool mask [broadcast shape of x, z]: True where (x, z) is outside the grid."""
        x, z = _xz(x, z)
        x0, z0, x1, z1 = self.bounds
        return (x < x0) | (x > x1) | (z < z0) | (z > z1)

    @overload
    def height(self, x: Any, z: Any, return_outside: Literal[False] = False) -> np.ndarray: ...

    @overload
    def height(
        self, x: Any, z: Any, return_outside: Literal[True]
    ) -> tuple[np.ndarray, np.ndarray]: ...

    @overload
    def height(
        self, x: Any, z: Any, return_outside: bool
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]: ...

    def height(
        self, x: Any, z: Any, return_outside: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Bilinear height at (x, z).

        Args:
            x: Array [m] of any shape (broadcast with ``z``).
            z: Array [m] of any shape.
            return_outside: Also return the mask of queries outside the grid.

        Returns:
            Heights [m] of the broadcast shape; with ``return_outside`` a tuple
            ``(h, outside)`` where ``outside`` is a bool array of the same shape
            (those heights are the clamped edge values).
        """
        x, z = _xz(x, z)
        shape = x.shape
        c, u, w = self._locate(x.ravel(), z.ravel())
        b = c[:, 3] * u
        b += c[:, 2]
        b *= w
        a = c[:, 1] * u
        a += c[:, 0]
        b += a
        h = b.reshape(shape)
        if return_outside:
            return h, self.outside(x, z)
        return h

    def normal(self, x: Any, z: Any) -> np.ndarray:
        """Unit normal of the bilinear surface y = h(x, z).

        The gradient is the exact derivative of the bilinear patch (so it is
        exact on planes); outside the grid the surface is the constant edge
        extension, whose gradient along the clamped axis is zero.

        Args:
            x: Array [m] of any shape (broadcast with ``z``).
            z: Array [m] of any shape.

        Returns:
            (..., 3) unit normals (world, y component > 0).
        """
        x, z = _xz(x, z)
        shape = x.shape
        xr, zr = x.ravel(), z.ravel()
        c, u, w = self._locate(xr, zr)
        dx, dz = self.spacing
        hx = (c[:, 1] + w * c[:, 3]) / dx
        hz = (c[:, 2] + u * c[:, 3]) / dz
        x0, z0, x1, z1 = self.bounds
        hx[(xr < x0) | (xr > x1)] = 0.0
        hz[(zr < z0) | (zr > z1)] = 0.0
        return _normal_from_gradient(hx, hz).reshape(*shape, 3)

    def surface(self, x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Height (N,) [m] and unit normal (N, 3) at 1-D float arrays x, z, in one lookup.

        The optimizer's per-frame query: no validation (the caller's points come
        from the dynamics and are finite), one cell gather for both answers;
        compiled (:mod:`physdyn._surface_kernel`) when numba is installed.
        """
        if _surface_kernel.AVAILABLE:
            h = np.empty(x.shape[0])
            n = np.empty((x.shape[0], 3))
            _surface_kernel.surface(self._cells, self._bounds, self._shape, x, z, h, n)
            return h, n
        return self._surface_numpy(x, z)

    def local_max(self, radius: float) -> HeightMap:
        """The map of the highest height within ``radius`` of each node (cached per radius).

        ``grid'[i, j] = max grid[i + a, j + b]`` over |a| dx <= r, |b| dz <= r, with r
        ``radius`` rounded up to whole cells: a square around each node, so the
        bilinear height of the new map at (x, z) is at least the height of every
        node within ``radius`` less one cell of (x, z) along each axis.

        Args:
            radius: [m], >= 0.

        Returns:
            A :class:`HeightMap` on the same grid.
        """
        cache = self.__dict__.setdefault("_local_max", {})
        if radius not in cache:
            from scipy.ndimage import maximum_filter

            dx, dz = self.spacing
            size = (2 * int(np.ceil(radius / dx)) + 1, 2 * int(np.ceil(radius / dz)) + 1)
            grid = maximum_filter(self.grid, size=size, mode="nearest")
            cache[radius] = HeightMap(self.bounds, self.resolution, grid)
        return cache[radius]

    @cached_property
    def _bounds(self) -> np.ndarray:
        return np.array(self.bounds)

    @cached_property
    def _shape(self) -> np.ndarray:
        return np.array(self.resolution, dtype=np.int64)

    def _surface_numpy(self, x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`surface` in numpy (the reference of the compiled one)."""
        c, u, w = self._locate(x.copy(), z.copy())
        h = c[:, 0] + u * c[:, 1] + w * (c[:, 2] + u * c[:, 3])
        dx, dz = self.spacing
        hx = (c[:, 1] + w * c[:, 3]) / dx
        hz = (c[:, 2] + u * c[:, 3]) / dz
        x0, z0, x1, z1 = self.bounds
        hx[(x < x0) | (x > x1)] = 0.0
        hz[(z < z0) | (z > z1)] = 0.0
        return h, _normal_from_gradient(hx, hz)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the map to an ``.npz`` file atomically (keys bounds, resolution, grid, key)."""
        return atomic_savez(
            path,
            bounds=np.asarray(self.bounds, dtype=np.float64),
            resolution=np.asarray(self.resolution, dtype=np.int64),
            grid=self.grid,
            key=np.asarray(self.key),
        )

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> HeightMap:
        """Read a map written by :meth:`save`.

        Raises:
            InputError: Missing file, unreadable file or missing/invalid keys.
        """
        from physdyn.io import load_npz

        data = load_npz(path, "a .npz height map")
        missing = [k for k in ("bounds", "resolution", "grid") if k not in data]
        if missing:
            raise InputError(
                str(path), missing[0], "keys bounds, resolution, grid", f"{list(data)}"
            )
        try:
            bounds = tuple(float(v) for v in data["bounds"])
            res = data["resolution"]  # checked whole by the constructor, not truncated
            grid = data["grid"]
            key = str(data["key"]) if "key" in data else ""
            return cls(bounds, res, grid, key)  # type: ignore[arg-type]
        except InputError as exc:
            raise InputError(str(path), exc.field, exc.expected, exc.found) from exc
        except (TypeError, ValueError) as exc:  # bounds or resolution not numbers
            expected = "a .npz height map (numeric bounds and resolution)"
            raise InputError(str(path), "(file)", expected, repr(exc)) from exc


def _coordinate(value: Any, name: str) -> np.ndarray:
    """``value`` as a float64 array, or InputError naming it for text, None, ragged lists."""
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        try:
            found = describe_value(value)
        except (TypeError, ValueError):  # a ragged list
            found = repr(exc)
        raise InputError("query", name, "numbers or a numeric array [m]", found) from None


def _xz(x: Any, z: Any) -> tuple[np.ndarray, np.ndarray]:
    """Broadcast and validate query coordinates (float64, finite).

    Raises:
        InputError: Non-numeric ``x`` or ``z``, shapes that do not broadcast, NaN/inf.
    """
    x = _coordinate(x, "x")
    z = _coordinate(z, "z")
    if x.shape != z.shape:
        try:
            x, z = np.broadcast_arrays(x, z)
        except ValueError as exc:
            raise InputError(
                "query", "x, z", "arrays of broadcastable shapes", f"{x.shape} and {z.shape}"
            ) from exc
    check_finite(x, "x", "query")
    check_finite(z, "z", "query")
    return x, z


def _normal_from_gradient(hx: np.ndarray, hz: np.ndarray) -> np.ndarray:
    """(..., 3) unit normal of y = h(x, z) from its gradient (hx, hz) [m/m]."""
    n = np.stack([-hx, np.ones_like(hx), -hz], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return n


class _Facets(NamedTuple):
    """A mesh's triangles a downward ray can hit, set up for point tests in x-z.

    The vertical ones are left out: parallel to the rays, never the first hit. Each
    field is a stack of contiguous (F,) rows, so that gathering by triangle stays as
    fast as from separate arrays.
    """

    lo: np.ndarray  # (2, F) x, z of the bounding box's low corner [m]
    hi: np.ndarray  # (2, F) its high corner [m]
    c: np.ndarray  # (2, F) x, z of the third vertex, the barycentric origin [m]
    bary: np.ndarray  # (4, F): l0 = bary0 dx + bary1 dz, l1 = bary2 dx + bary3 dz
    y: np.ndarray  # (3, F) the vertices' heights [m]


def _facets(vertices: np.ndarray, faces: np.ndarray) -> _Facets:
    tri = vertices[faces]  # (F, 3, 3)
    ax, ay, az = tri[:, 0, 0], tri[:, 0, 1], tri[:, 0, 2]
    bx, by, bz = tri[:, 1, 0], tri[:, 1, 1], tri[:, 1, 2]
    cx, cy, cz = tri[:, 2, 0], tri[:, 2, 1], tri[:, 2, 2]
    det = (bz - cz) * (ax - cx) + (cx - bx) * (az - cz)
    keep = np.abs(det) > 1e-14
    if not keep.all():
        ax, ay, az, bx, by, bz, cx, cy, cz, det = (
            a[keep] for a in (ax, ay, az, bx, by, bz, cx, cy, cz, det)
        )
    return _Facets(
        np.stack([np.minimum(np.minimum(ax, bx), cx), np.minimum(np.minimum(az, bz), cz)]),
        np.stack([np.maximum(np.maximum(ax, bx), cx), np.maximum(np.maximum(az, bz), cz)]),
        np.stack([cx, cz]),
        np.stack([(bz - cz) / det, (cx - bx) / det, (cz - az) / det, (ax - cx) / det]),
        np.stack([ay, by, cy]),
    )


def _heights_on(
    f: _Facets, t: np.ndarray, px: np.ndarray, pz: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Whether points (px, pz) lie in facets ``t``, and the facets' heights there [m].

    Edges are included, so that neighbouring triangles leave no crack.
    """
    dx = px - f.c[0][t]
    dz = pz - f.c[1][t]
    b0, b1, b2, b3 = f.bary
    l0 = b0[t] * dx + b1[t] * dz
    l1 = b2[t] * dx + b3[t] * dz
    l2 = 1.0 - l0 - l1
    tol = -1e-9
    inside = (l0 >= tol) & (l1 >= tol) & (l2 >= tol)
    ya, yb, yc = f.y
    y = l0 * ya[t] + l1 * yb[t] + l2 * yc[t]
    return inside, y


#: (triangle, node) candidates beyond which a height-map build shows a progress bar:
#: two seconds of work here (~3e7 a second).
PROGRESS_CANDIDATES = 5e7


def _rasterize_top(
    vertices: np.ndarray,
    faces: np.ndarray,
    bounds: tuple[float, float, float, float],
    resolution: tuple[int, int],
    chunk: int = 1 << 21,
) -> np.ndarray:
    """Highest triangle point above every grid node (the first hit of a downward ray).

    Args:
        vertices: (V, 3) world [m].
        faces: (F, 3) vertex indices.
        bounds: ``(x0, z0, x1, z1)`` [m].
        resolution: ``(nx, nz)``.
        chunk: Maximal number of (triangle, node) candidates processed at once.

    Returns:
        (nx, nz) heights [m], ``-inf`` where no triangle covers the node.
    """
    x0, z0, x1, z1 = bounds
    nx, nz = resolution
    dx, dz = (x1 - x0) / (nx - 1), (z1 - z0) / (nz - 1)
    out = np.full(nx * nz, -np.inf)
    if len(faces) == 0:
        return out.reshape(nx, nz)
    f = _facets(vertices, faces)
    eps = 1e-9
    imin = np.ceil((f.lo[0] - x0) / dx - eps).astype(np.int64)
    imax = np.floor((f.hi[0] - x0) / dx + eps).astype(np.int64)
    jmin = np.ceil((f.lo[1] - z0) / dz - eps).astype(np.int64)
    jmax = np.floor((f.hi[1] - z0) / dz + eps).astype(np.int64)
    imin, imax = np.maximum(imin, 0), np.minimum(imax, nx - 1)
    jmin, jmax = np.maximum(jmin, 0), np.minimum(jmax, nz - 1)
    ni = imax - imin + 1
    nj = jmax - jmin + 1
    idx = np.flatnonzero((ni > 0) & (nj > 0))
    if len(idx) == 0:
        return out.reshape(nx, nz)
    count = (ni * nj)[idx]
    ends = np.cumsum(count)
    big = ends[-1] > PROGRESS_CANDIDATES
    bar = progress_bar(int(ends[-1]), "height map", "node") if big else None
    start = 0
    while start < len(idx):
        # Take triangles until the chunk is full (at least one, however big).
        base = ends[start - 1] if start else 0
        stop = max(int(np.searchsorted(ends, base + chunk, side="right")), start + 1)
        sel = idx[start:stop]
        cnt = count[start:stop]
        rep = np.repeat(np.arange(len(sel)), cnt)
        offs = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        t = sel[rep]
        njt = nj[t]
        i = imin[t] + offs // njt
        j = jmin[t] + offs % njt
        inside, y = _heights_on(f, t, x0 + i * dx, z0 + j * dz)
        np.maximum.at(out, (i * nz + j)[inside], y[inside])
        if bar is not None:
            bar.update(int(cnt.sum()))
        start = stop
    if bar is not None:
        bar.close()
    return out.reshape(nx, nz)


def _top_at(
    vertices: np.ndarray, faces: np.ndarray, x: np.ndarray, z: np.ndarray, chunk: int = 1 << 22
) -> np.ndarray:
    """Highest triangle point above each point (x, z) (N,) [m]; ``-inf`` where none is.

    The first hit of a downward ray, as :func:`_rasterize_top` computes it on a grid,
    at arbitrary points: the exact surface, where the bilinear height map blends the
    two sides of a vertical face over one cell.
    """
    out = np.full(len(x), -np.inf)
    f = _facets(vertices, faces)
    n = f.c.shape[1]
    if n == 0 or len(x) == 0:
        return out
    step = max(1, chunk // n)
    for s in range(0, len(x), step):
        px, pz = x[s : s + step, None], z[s : s + step, None]
        pt, t = np.nonzero((px >= f.lo[0]) & (px <= f.hi[0]) & (pz >= f.lo[1]) & (pz <= f.hi[1]))
        inside, y = _heights_on(f, t, px[pt, 0], pz[pt, 0])
        np.maximum.at(out, s + pt[inside], y[inside])
    return out


def _raycast_top(
    mesh: Any, bounds: tuple[float, float, float, float], resolution: tuple[int, int]
) -> np.ndarray:
    """Same as :func:`_rasterize_top` with trimesh ray casting (embreex when installed)."""
    x0, z0, x1, z1 = bounds
    nx, nz = resolution
    X, Z = np.meshgrid(np.linspace(x0, x1, nx), np.linspace(z0, z1, nz), indexing="ij")
    top = float(mesh.bounds[1, 1]) + 1.0
    origins = np.stack([X.ravel(), np.full(X.size, top), Z.ravel()], axis=1)
    dirs = np.tile([0.0, -1.0, 0.0], (X.size, 1))
    out = np.full(X.size, -np.inf)
    locs, ray_idx, _ = mesh.ray.intersects_location(origins, dirs, multiple_hits=True)
    if len(ray_idx):
        np.maximum.at(out, ray_idx, locs[:, 1])
    return out.reshape(nx, nz)


# --------------------------------------------------------------------- solids
@dataclass(frozen=True, eq=False)
class _Floor:
    """Half-space y <= height (infinite); ``size`` [m] is the side of its display quad."""

    height: float
    size: float = 100.0

    def mesh(self) -> Any:
        import trimesh

        s = 0.5 * self.size
        v = np.array(
            [[-s, self.height, -s], [s, self.height, -s], [s, self.height, s], [-s, self.height, s]]
        )
        return trimesh.Trimesh(v, np.array([[0, 2, 1], [0, 3, 2]]), process=False)

    def nearest_surface(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        up = np.zeros((len(points), 3))
        up[:, 1] = 1.0
        return points[:, 1] - self.height, up


def _outward(mesh: Any, source: str) -> Any:
    """The mesh with each closed part's faces turned outward (a warning says how many).

    The signed distance takes its sign from the faces' winding: a closed part wound
    inside out (a negative volume) would put everything outside it "inside" and
    push the body out of thin air. A part is closed when each of its edges bounds
    two of its faces; it counts as a solid when its volume is not negligible
    (|V| > 1e-4 A^1.5, A its area: a double-sided sheet has V ~ 0). Open parts have
    no inside to check and are kept as they are.
    """
    import trimesh

    parts = trimesh.graph.connected_components(
        mesh.face_adjacency, nodes=np.arange(len(mesh.faces)), min_len=1
    )
    label = np.empty(len(mesh.faces), dtype=np.int64)
    for k, idx in enumerate(parts):
        label[idx] = k
    tri = mesh.triangles
    volume = np.bincount(
        label, np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])) / 6.0, len(parts)
    )
    area = np.bincount(label, mesh.area_faces, len(parts))
    _, inverse, count = np.unique(
        mesh.edges_sorted, axis=0, return_inverse=True, return_counts=True
    )
    open_part = np.zeros(len(parts), dtype=bool)
    open_part[label[mesh.edges_face[count[inverse.ravel()] != 2]]] = True
    inside_out = ~open_part & (volume < -1e-4 * area**1.5)
    if not inside_out.any():
        return mesh
    faces = np.asarray(mesh.faces).copy()
    flip = inside_out[label]
    faces[flip] = faces[flip][:, ::-1]
    n = int(inside_out.sum())
    warnings.warn(
        f"{source}: {n} closed part{'s' * (n > 1)} of the mesh (of {len(parts)}) wound inside "
        "out (negative volume): its faces are turned outward",
        stacklevel=3,
    )
    return trimesh.Trimesh(mesh.vertices, faces, process=False)


class _MeshSolid:
    """A triangle mesh (world frame) with a lazily built Coal BVH for distances.

    Args:
        mesh: ``trimesh.Trimesh`` in world coordinates [m], merged vertices.
        kind: "box", "stairs", "ramp" or "mesh" (read from a file).
        source: Where it came from, for messages.
    """

    def __init__(self, mesh: Any, kind: str, source: str = "") -> None:
        self.mesh = mesh
        self.kind = kind
        self.source = source

    @cached_property
    def _bvh(self) -> Any:
        import coal

        bvh = coal.BVHModelOBBRSS()
        v = np.ascontiguousarray(self.mesh.vertices, dtype=np.float64)
        f = np.ascontiguousarray(self.mesh.faces, dtype=np.int32)
        bvh.beginModel(len(f), len(v))
        bvh.addVertices(v)
        bvh.addTriangles(f)
        bvh.endModel()
        return bvh

    @cached_property
    def _pseudo_normals(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Face normals, angle-weighted vertex normals, edge keys and edge normals.

        The sign of a distance is the side of the nearest feature; at an edge or
        a vertex only the pseudo-normal (Baerentzen & Aanaes 2005) gives the
        right side for every point, a single face normal does not.
        """
        m = self.mesh
        fn = np.asarray(m.face_normals, dtype=np.float64)
        faces = np.asarray(m.faces, dtype=np.int64)
        vn = np.zeros((len(m.vertices), 3))
        np.add.at(vn, faces, np.asarray(m.face_angles)[:, :, None] * fn[:, None, :])
        e = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        keys = e[:, 0] * len(m.vertices) + e[:, 1]
        ukeys, inv = np.unique(keys, return_inverse=True)
        en = np.zeros((len(ukeys), 3))
        np.add.at(en, inv, np.repeat(fn, 3, axis=0))
        return fn, vn, ukeys, en

    def nearest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unsigned distance, nearest surface point and nearest triangle per point.

        Args:
            points: (N, 3) world [m].

        Returns:
            ``(dist (N,) [m], nearest (N, 3) [m], triangle (N,) int)``.
        """
        import coal

        bvh = self._bvh
        radius = 1e-9  # a point as a tiny sphere: Coal's BVH-vs-shape distance path
        sphere = coal.Sphere(radius)
        compute = coal.ComputeDistance(bvh, sphere)
        req = coal.DistanceRequest()
        res = coal.DistanceResult()
        eye = coal.Transform3s()
        tf = coal.Transform3s()
        n = len(points)
        near = np.empty((n, 3))
        tri = np.empty(n, dtype=np.int64)
        for k in range(n):
            tf.setTranslation(points[k])
            res.clear()
            compute(eye, tf, req, res)
            near[k] = res.getNearestPoint1()
            tri[k] = res.b1
        # Recompute the distance from the nearest point: exact and radius-free.
        dist = np.linalg.norm(points - near, axis=1)
        return dist, near, tri

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """(N,) signed distance [m], positive outside, from the nearest feature's pseudo-normal."""
        return self.nearest_surface(points)[0]

    def nearest_surface(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance (N,) [m] and the outward normal (N, 3) of the nearest surface.

        Outside, the normal points from the nearest surface point to the point: the
        face normal above a face, and around an edge or a corner the direction a
        contact there pushes. Inside (or on the surface), the nearest feature's
        pseudo-normal, which also gives the sign.
        """
        dist, near, tri = self.nearest(points)
        fn, vn, ukeys, en = self._pseudo_normals
        faces = np.asarray(self.mesh.faces, dtype=np.int64)[tri]  # (N, 3)
        v = np.asarray(self.mesh.vertices)[faces]  # (N, 3, 3)
        bary = _barycentric(near, v)
        small = bary < 1e-6
        nsmall = small.sum(axis=1)
        normal = fn[tri].copy()
        on_vertex = nsmall >= 2
        if on_vertex.any():
            corner = np.argmax(bary[on_vertex], axis=1)
            normal[on_vertex] = vn[faces[on_vertex, corner]]
        on_edge = nsmall == 1
        if on_edge.any():
            fe = faces[on_edge]
            keep = ~small[on_edge]  # the two vertices of the edge
            ends = np.sort(fe[keep].reshape(-1, 2), axis=1)
            key = ends[:, 0] * len(self.mesh.vertices) + ends[:, 1]
            pos = np.clip(np.searchsorted(ukeys, key), 0, len(ukeys) - 1)
            normal[on_edge] = en[pos]
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
        gap = points - near
        side = np.einsum("ij,ij->i", gap, normal)
        out = (side > 0.0) & (dist > 1e-9)
        normal[out] = gap[out] / dist[out, None]
        return np.where(side < 0.0, -dist, dist), normal


def _barycentric(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """(N, 3) barycentric coordinates of points p (N, 3) in triangles tri (N, 3, 3)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    v0, v1, v2 = b - a, c - a, p - a
    d00 = np.einsum("ij,ij->i", v0, v0)
    d01 = np.einsum("ij,ij->i", v0, v1)
    d11 = np.einsum("ij,ij->i", v1, v1)
    d20 = np.einsum("ij,ij->i", v2, v0)
    d21 = np.einsum("ij,ij->i", v2, v1)
    den = d00 * d11 - d01 * d01
    den = np.where(np.abs(den) > 0, den, 1.0)
    wb = (d11 * d20 - d01 * d21) / den
    wc = (d00 * d21 - d01 * d20) / den
    return np.stack([1.0 - wb - wc, wb, wc], axis=1)


def _frame(direction: Sequence[float], source: str) -> tuple[np.ndarray, np.ndarray]:
    """Unit horizontal ``direction`` and the side axis completing (forward, up, side)."""
    d = np.asarray(direction, dtype=np.float64).reshape(-1)
    if d.shape != (3,) or not np.all(np.isfinite(d)):
        raise InputError(source, "direction", "a finite 3-vector", f"{direction!r}")
    d = np.array([d[0], 0.0, d[2]])
    norm = np.linalg.norm(d)
    if norm < 1e-9:
        raise InputError(
            source, "direction", "a horizontal direction (x or z nonzero)", f"{direction!r}"
        )
    d /= norm
    side = np.cross(d, [0.0, 1.0, 0.0])
    return d, side


def _extrude(
    profile: np.ndarray, width: float, origin: np.ndarray, forward: np.ndarray, side: np.ndarray
) -> Any:
    """Watertight prism of a 2-D profile (u along ``forward``, y up), ``width`` across.

    The profile (M, 2) runs counter-clockwise in (u, y) and is star-shaped from
    its last vertex, so a fan from that vertex triangulates each cap.
    """
    import trimesh

    m = len(profile)
    up = np.array([0.0, 1.0, 0.0])
    ring = origin + profile[:, :1] * forward + profile[:, 1:2] * up
    left = ring - 0.5 * width * side
    right = ring + 0.5 * width * side
    verts = np.vstack([left, right])
    fan = np.array([[m - 1, k, k + 1] for k in range(m - 2)])
    caps = np.vstack([fan, fan[:, ::-1] + m])
    k = np.arange(m)
    k1 = (k + 1) % m
    sides = np.vstack([np.stack([k, k1 + m, k1], 1), np.stack([k, k + m, k1 + m], 1)])
    mesh = trimesh.Trimesh(verts, np.vstack([caps, sides]), process=True)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def _clean_profile(profile: list[tuple[float, float]]) -> np.ndarray:
    """Drop consecutive duplicate vertices of a closed 2-D profile."""
    p = np.asarray(profile, dtype=np.float64)
    keep = np.ones(len(p), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-12
    p = p[keep]
    if np.linalg.norm(p[0] - p[-1]) < 1e-12:
        p = p[:-1]
    return p


def _number(value: Any, name: str, source: str, what: str) -> float:
    """``float(value)``, or InputError naming the argument for text, None, an array."""
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InputError(source, name, what, describe_value(value)) from None


def _positive(value: float, name: str, source: str, allow_zero: bool = False) -> float:
    what = "a non-negative number" if allow_zero else "a positive number"
    v = _number(value, name, source, what)
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        what = "a non-negative number" if allow_zero else "a positive number"
        raise InputError(source, name, what, f"{value!r}")
    return v


def _vec3(value: Sequence[float], name: str, source: str) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        found = describe_value(value)
        raise InputError(source, name, "a finite (x, y, z) triple [m]", found) from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise InputError(source, name, "a finite (x, y, z) triple [m]", f"{value!r}")
    return v


# ---------------------------------------------------------------------- scene
@dataclass(frozen=True, eq=False)
class Scene:
    """A union of solids in the world frame (y up, metres).

    Build with :meth:`flat`, :meth:`stairs`, :meth:`ramp`, :meth:`box`,
    :meth:`from_mesh` and :meth:`compose`; the height map is built lazily on
    the first query, so constructing a scene is instant.

    Attributes:
        solids: The floors and meshes whose union is the scene.
        resolution: Height-map nodes per axis (default 1024).
        margin: Height-map margin around the meshes' x/z bounding box [m].
        name: Description for messages and plots.
    """

    solids: tuple[Any, ...]
    resolution: int = DEFAULT_RESOLUTION
    margin: float = DEFAULT_MARGIN
    name: str = "scene"
    _cache: dict[Any, HeightMap] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.solids:
            raise InputError(self.name, "solids", "at least one solid", "none")
        res = self.resolution
        if isinstance(res, bool) or not isinstance(res, (int, np.integer)) or res < 2:
            raise InputError(self.name, "resolution", "an integer >= 2", f"{res!r}")
        object.__setattr__(self, "resolution", int(res))
        object.__setattr__(self, "margin", _positive(self.margin, "margin", self.name, True))

    # ------------------------------------------------------------ constructors
    @classmethod
    def flat(cls, height: float = 0.0, size: float = 100.0, **kw: Any) -> Scene:
        """An infinite horizontal floor ``y <= height``.

        Args:
            height: Floor height [m].
            size: Side [m] of the square quad used to display it (and of the
                height map of a floor-only scene); queries are analytic everywhere.
            **kw: ``resolution``, ``margin``, ``name``.

        Returns:
            The floor scene.

        Raises:
            InputError: A height that is not a finite number, a size that is not
                positive.
        """
        h = _number(height, "height", "Scene.flat", "a finite height [m]")
        if not np.isfinite(h):
            raise InputError("Scene.flat", "height", "a finite height [m]", f"{height!r}")
        size = _positive(size, "size", "Scene.flat")
        return cls((_Floor(h, size),), name=kw.pop("name", f"flat(height={h:g})"), **kw)

    @classmethod
    def from_spec(
        cls,
        spec: str,
        up: str | None = None,
        scale: float | None = None,
        others: Sequence[str] = (),
        **kw: Any,
    ) -> Scene:
        """A scene from a command-line word: ``flat``, ``stairs`` or a mesh file path.

        Args:
            spec: The word or path.
            up: Up axis of a mesh file (``y`` or ``z``; default ``y``); a mesh file's only.
            scale: Mesh units to metres (default 1); a mesh file's only.
            others: Words the caller handles itself (``refine``'s ``auto`` and
                ``floor``), named in the error as accepted.
            **kw: ``resolution``, ``margin``, ``name``.

        Returns:
            :meth:`flat`, :meth:`stairs` (their defaults) or :meth:`from_mesh` of the file.

        Raises:
            InputError: If ``spec`` is none of these (naming the missing file), or
                ``up`` / ``scale`` come with ``flat``, ``stairs`` or one of ``others``.
        """
        if not isinstance(spec, str | os.PathLike):
            raise InputError("scene", "spec", "flat, stairs or a mesh file path", repr(spec))
        spec = str(spec)
        if spec in ("flat", "stairs", *others) and (up, scale) != (None, None):
            given = " and ".join(
                f"{k} {v}" for k, v in (("up", up), ("scale", scale)) if v is not None
            )
            raise InputError(
                "scene", "up, scale", "a mesh file's up axis and units only", f"{given} for {spec}"
            )
        if spec == "flat":
            return cls.flat(**kw)
        if spec == "stairs":
            return cls.stairs(**kw)
        if not Path(spec).is_file():
            words = ", ".join(("flat", "stairs", *others))
            if not str(spec).strip():
                raise InputError(
                    "--scene", "scene", f"{words} or an existing mesh file", repr(spec)
                )
            found = "a folder" if Path(spec).is_dir() else "no such file"
            raise InputError(spec, "(file)", f"{words} or an existing mesh file", found)
        return cls.from_mesh(spec, up=up or "y", scale=1.0 if scale is None else scale, **kw)

    @classmethod
    def box(cls, lo: Sequence[float], hi: Sequence[float], yaw: float = 0.0, **kw: Any) -> Scene:
        """A solid box from corner ``lo`` to corner ``hi`` [m] (no floor).

        Compose it with :meth:`flat` for a box standing on a floor.

        Args:
            lo: (3,) lowest corner before the turn [m].
            hi: (3,) highest corner before the turn [m].
            yaw: Turn about the vertical axis through the box's centre [rad]
                (counter-clockwise seen from above: +x towards -z).
            **kw: ``resolution``, ``margin``, ``name``.

        Returns:
            A scene of one box mesh (kind "box"), without a floor.

        Raises:
            InputError: ``lo`` or ``hi`` not finite 3-vectors, ``hi`` not above
                ``lo`` on every axis, or a non-finite ``yaw``.
        """
        import trimesh

        lo_, hi_ = _vec3(lo, "lo", "Scene.box"), _vec3(hi, "hi", "Scene.box")
        corners = [tuple(float(c) for c in np.round(v, 3)) for v in (lo_, hi_)]
        if not np.all(hi_ > lo_):
            raise InputError(
                "Scene.box", "hi", f"every coordinate > lo {corners[0]}", f"{corners[1]}"
            )
        if not np.isfinite(yaw):
            raise InputError("Scene.box", "yaw", "a finite angle [rad]", repr(yaw))
        mesh = trimesh.creation.box(bounds=np.stack([lo_, hi_]))
        if yaw:
            centre = 0.5 * (lo_ + hi_)
            turn = trimesh.transformations.rotation_matrix(yaw, [0.0, 1.0, 0.0], centre)
            mesh.apply_transform(turn)
        name = kw.pop("name", f"box({corners[0]}, {corners[1]})")
        return cls((_MeshSolid(mesh, "box", name),), name=name, **kw)

    @classmethod
    def stairs(
        cls,
        step_height: float = 0.17,
        step_depth: float = 0.30,
        n_steps: int = 4,
        width: float = 2.0,
        origin: Sequence[float] = (0.0, 0.0, 0.0),
        direction: Sequence[float] = (0.0, 0.0, 1.0),
        landing: float = 1.0,
        **kw: Any,
    ) -> Scene:
        """A straight staircase on an infinite floor at the origin's height.

        Along ``direction`` (horizontal, unit after normalisation) the distance
        ``u`` from the origin: risers at ``u = 0, d, ..., (n-1) d``; tread ``k``
        (k = 1..n) at height ``origin_y + k * step_height`` for
        ``u in [(k-1) d, k d]``; the top tread continues as a landing to
        ``u = n d + landing``, then the solid drops back to the floor. The
        staircase is ``width`` wide, centred on the origin across ``direction``.

        Args:
            step_height: Riser height [m].
            step_depth: Tread depth d [m].
            n_steps: Number of risers (>= 1).
            width: Width across the direction [m].
            origin: (3,) world point at the foot of the first riser, centred [m].
            direction: (3,) horizontal climbing direction.
            landing: Extra depth of the top landing after the last tread [m].
            **kw: ``resolution``, ``margin``, ``name``.

        Returns:
            The scene: a floor at ``origin_y`` and the staircase mesh (kind "stairs").

        Raises:
            InputError: Non-positive sizes (``landing`` may be 0), ``n_steps`` not
                an integer >= 1, a bad ``origin`` or a ``direction`` without a
                horizontal part.
        """
        src = "Scene.stairs"
        h = _positive(step_height, "step_height", src)
        d = _positive(step_depth, "step_depth", src)
        w = _positive(width, "width", src)
        land = _positive(landing, "landing", src, allow_zero=True)
        steps = _number(n_steps, "n_steps", src, "an integer >= 1")
        if isinstance(n_steps, bool) or not np.isfinite(steps) or int(steps) != steps or steps < 1:
            raise InputError(src, "n_steps", "an integer >= 1", f"{n_steps!r}")
        n = int(n_steps)
        o = _vec3(origin, "origin", src)
        fwd, side = _frame(direction, src)
        prof: list[tuple[float, float]] = [(0.0, 0.0)]
        for k in range(n):
            prof += [(k * d, (k + 1) * h), ((k + 1) * d, (k + 1) * h)]
        prof[-1] = (n * d + land, n * h)
        prof.append((n * d + land, 0.0))
        mesh = _extrude(_clean_profile(prof), w, o, fwd, side)
        name = kw.pop("name", f"stairs({n} x {h:g} m rise, {d:g} m tread)")
        solids = (_Floor(float(o[1])), _MeshSolid(mesh, "stairs", name))
        return cls(solids, name=name, **kw)

    @classmethod
    def ramp(
        cls,
        rise: float = 0.5,
        length: float | None = 3.0,
        width: float = 2.0,
        origin: Sequence[float] = (0.0, 0.0, 0.0),
        direction: Sequence[float] = (0.0, 0.0, 1.0),
        landing: float = 1.0,
        angle: float | None = None,
        **kw: Any,
    ) -> Scene:
        """A straight ramp on an infinite floor at the origin's height.

        The slope starts at ``origin`` (u = 0) and climbs ``rise`` over the
        horizontal ``length`` along ``direction``, then a flat landing of depth
        ``landing`` follows before the solid drops back to the floor.

        Args:
            rise: Height gained [m].
            length: Horizontal length of the slope [m] (ignored when ``angle`` is given).
            width: Width across the direction [m].
            origin: (3,) world point at the foot of the slope, centred [m].
            direction: (3,) horizontal climbing direction.
            landing: Depth of the top landing [m].
            angle: Slope angle [degrees] in (0, 90); sets ``length = rise / tan(angle)``.
            **kw: ``resolution``, ``margin``, ``name``.

        Returns:
            The scene: a floor at ``origin_y`` and the ramp mesh (kind "ramp").

        Raises:
            InputError: Non-positive sizes (``landing`` may be 0), an angle outside
                (0, 90), neither ``length`` nor ``angle``, a bad ``origin`` or a
                ``direction`` without a horizontal part.
        """
        src = "Scene.ramp"
        r = _positive(rise, "rise", src)
        if angle is not None:
            a = float(angle)
            if not np.isfinite(a) or not 0.0 < a < 90.0:
                raise InputError(src, "angle", "degrees in (0, 90)", f"{angle!r}")
            length = r / np.tan(np.radians(a))
        if length is None:
            raise InputError(src, "length", "a length [m] or an angle", "neither")
        L = _positive(length, "length", src)
        w = _positive(width, "width", src)
        land = _positive(landing, "landing", src, allow_zero=True)
        o = _vec3(origin, "origin", src)
        fwd, side = _frame(direction, src)
        prof = [(0.0, 0.0), (L, r), (L + land, r), (L + land, 0.0)]
        mesh = _extrude(_clean_profile(prof), w, o, fwd, side)
        name = kw.pop("name", f"ramp({r:g} m over {L:g} m)")
        return cls((_Floor(float(o[1])), _MeshSolid(mesh, "ramp", name)), name=name, **kw)

    @classmethod
    def compose(cls, *scenes: Scene, **kw: Any) -> Scene:
        """The union of the solids of ``scenes`` (e.g. floor + stool + table + carpet).

        Heights are the maximum over the parts (exact for a union seen from
        above); signed distances the minimum (exact outside the union, inside
        it the depth below the nearest part's surface, never the wrong sign).

        Args:
            *scenes: The scenes to join (at least one).
            **kw: ``resolution`` (default the largest of ``scenes``), ``margin``
                (default the first scene's), ``name`` (default their names joined by " + ").

        Returns:
            One scene holding all their solids, in order.

        Raises:
            InputError: No scene, or an argument that is not a :class:`Scene`.
        """
        if not scenes:
            raise InputError("Scene.compose", "scenes", "at least one Scene", "none")
        for k, s in enumerate(scenes):
            if not isinstance(s, Scene):
                raise InputError("Scene.compose", f"scenes[{k}]", "a Scene", type(s).__name__)
        solids = tuple(sol for s in scenes for sol in s.solids)
        kw.setdefault("resolution", max(s.resolution for s in scenes))
        kw.setdefault("margin", scenes[0].margin)
        name = kw.pop("name", " + ".join(s.name for s in scenes))
        return cls(solids, name=name, **kw)

    @classmethod
    def from_mesh(
        cls, path: str | os.PathLike[str], up: str = "y", scale: float = 1.0, **kw: Any
    ) -> Scene:
        """A scene from a mesh file (obj, ply, stl, glb, ... anything trimesh reads).

        Args:
            path: Mesh file. Multi-part files (glb scenes) are concatenated.
            up: The file's up axis. "y": used as is. "z": rotated by -90 degrees
                about x, ``(x, y, z) -> (x, z, -y)`` (a proper rotation, so
                handedness and face winding are kept).
            scale: Factor to metres (0.001 for a millimetre mesh), applied after
                the rotation.
            **kw: ``resolution``, ``margin``, ``name`` (default the file name).

        Returns:
            A scene of one mesh solid (kind "mesh"; y up, metres), without a floor.

        Raises:
            InputError: Missing/empty/unreadable file, no faces, NaN vertices,
                bad ``up`` or ``scale``.
        """
        import trimesh

        if not isinstance(path, str | os.PathLike):
            raise InputError("Scene.from_mesh", "path", "a mesh file path", repr(path))
        p = Path(path)
        src = str(p)
        if up not in ("y", "z"):
            raise InputError(src, "up", "'y' or 'z'", f"{up!r}")
        s = _number(scale, "scale", src, "a positive factor to metres")
        if not np.isfinite(s) or s <= 0:
            raise InputError(src, "scale", "a positive factor to metres", f"{scale!r}")
        if not p.is_file():
            raise InputError(src, "file", "an existing mesh file", "no such file")
        if p.stat().st_size == 0:
            raise InputError(src, "file", "a mesh file", "an empty file (0 bytes)")
        try:
            loaded = trimesh.load(str(p), force="mesh", process=False)
        except Exception as exc:
            raise InputError(src, "file", "a mesh trimesh can read", repr(exc)) from exc
        if isinstance(loaded, trimesh.Scene):  # force="mesh" of an empty scene
            loaded = loaded.dump(concatenate=True) if loaded.geometry else None  # type: ignore[assignment]
        faces = np.asarray(getattr(loaded, "faces", np.zeros((0, 3))), dtype=np.int64)
        verts = np.asarray(getattr(loaded, "vertices", np.zeros((0, 3))), dtype=np.float64)
        if faces.ndim != 2 or len(faces) == 0:
            raise InputError(src, "faces", "a mesh with triangle faces", "no faces")
        check_finite(verts, "vertices", src)
        if up == "z":
            verts = verts @ Z_UP_TO_Y_UP.T
        kw.setdefault("name", p.name)
        return cls.from_triangles(verts * s, faces, source=src, **kw)

    @classmethod
    def from_triangles(
        cls, vertices: Any, faces: Any, source: str = "triangles", **kw: Any
    ) -> Scene:
        """A scene from an in-memory triangle mesh (world frame: y up, metres).

        Args:
            vertices: (V, 3) vertex positions [m].
            faces: (F, 3) vertex indices of the triangles.
            source: Name for messages.
            **kw: ``resolution``, ``margin``, ``name`` (default "mesh").

        Returns:
            A scene of one mesh solid (kind "mesh"), vertices merged by position
            and closed parts wound outward; without a floor.

        Raises:
            InputError: Wrong shapes, NaN vertices, indices out of range, or no
                non-degenerate face.
        """
        import trimesh

        verts = check_shape(vertices, (None, 3), "vertices", source)
        f = np.asarray(faces)
        if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
            raise InputError(source, "faces", "an (F, 3) array of triangles", f"shape {f.shape}")
        if not np.issubdtype(f.dtype, np.integer):
            raise InputError(source, "faces", "integer vertex indices", f"{f.dtype} values")
        if f.min() < 0 or f.max() >= len(verts):
            raise InputError(
                source, "faces", f"vertex indices in 0..{len(verts) - 1}", "out-of-range indices"
            )
        # Rebuilt from vertices and faces only: merged by position, no UV seams,
        # so edges are shared and the edge pseudo-normals are right.
        mesh = trimesh.Trimesh(verts, f.astype(np.int64), process=True)
        if len(mesh.faces) == 0 or not (mesh.area_faces > 1e-12).any():  # 1 um^2
            raise InputError(
                source, "faces", "non-degenerate triangle faces", "only degenerate faces"
            )
        mesh = _outward(mesh, source)
        name = kw.pop("name", "mesh")
        return cls((_MeshSolid(mesh, "mesh", source),), name=name, **kw)

    # --------------------------------------------------------------- file form
    def to_arrays(self) -> dict[str, np.ndarray]:
        """The scene as ``.npz`` arrays: the :data:`SCENE_KEYS` of a result file.

        ``scene`` is a JSON string with ``name``, ``resolution``, ``margin`` and,
        in order, one entry per solid: ``{"floor": height [m], "size": [m]}`` or
        ``{"mesh": kind, "source": ..., "vertices": V_k, "faces": F_k}``.
        ``scene_vertices`` (sum V_k, 3) [m] and ``scene_faces`` (sum F_k, 3)
        hold the meshes' triangles one after the other, each mesh's indices
        counted from its own first vertex. :meth:`from_arrays` rebuilds the same
        geometry bit for bit (same heights, distances and height-map hash).

        Returns:
            ``{"scene": 0-d str array (the JSON), "scene_vertices": (V, 3) float64 [m],
            "scene_faces": (F, 3) int64}``.
        """
        solids: list[dict[str, Any]] = []
        verts, faces = [np.zeros((0, 3))], [np.zeros((0, 3), dtype=np.int64)]
        for s in self.solids:
            if isinstance(s, _Floor):
                solids.append({"floor": s.height, "size": s.size})
            else:
                v = np.asarray(s.mesh.vertices, dtype=np.float64)
                f = np.asarray(s.mesh.faces, dtype=np.int64)
                solids.append(
                    {"mesh": s.kind, "source": s.source, "vertices": len(v), "faces": len(f)}
                )
                verts.append(v)
                faces.append(f)
        spec = {
            "name": self.name,
            "resolution": self.resolution,
            "margin": self.margin,
            "solids": solids,
        }
        return {
            "scene": np.asarray(json.dumps(spec)),
            "scene_vertices": np.concatenate(verts),
            "scene_faces": np.concatenate(faces),
        }

    @classmethod
    def from_arrays(cls, data: Any, source: str = "arrays") -> Scene | None:
        """The scene stored by :meth:`to_arrays`, or None when ``data`` has no ``scene``.

        Args:
            data: A mapping or an open ``.npz`` with the :data:`SCENE_KEYS`.
            source: The file, for messages.

        Returns:
            The rebuilt :class:`Scene` (its stored name, resolution and margin), or
            None when ``data`` has no ``scene`` key.

        Raises:
            InputError: A ``scene`` entry that :meth:`to_arrays` did not write
                (bad JSON, a missing array, counts that do not add up).
        """
        keys = data.files if hasattr(data, "files") else data
        if "scene" not in keys:
            return None
        try:
            spec = json.loads(str(data["scene"]))
            solids_spec = list(spec["solids"])
        except (ValueError, KeyError, TypeError) as exc:
            raise InputError(
                source, "scene", "the JSON of Scene.to_arrays", f"{exc.__class__.__name__}: {exc}"
            ) from None
        for k in SCENE_KEYS[1:]:
            if k not in keys:
                raise InputError(source, k, "the scene's triangles", "no such key")
        verts = np.asarray(data["scene_vertices"], dtype=np.float64).reshape(-1, 3)
        faces = np.asarray(data["scene_faces"]).reshape(-1, 3)
        import trimesh

        solids: list[Any] = []
        v0 = f0 = 0
        try:
            for entry in solids_spec:
                if "floor" in entry:
                    solids.append(_Floor(float(entry["floor"]), float(entry["size"])))
                    continue
                nv, nf = int(entry["vertices"]), int(entry["faces"])
                f = faces[f0 : f0 + nf].astype(np.int64)
                if len(f) != nf or v0 + nv > len(verts) or (nf and (f.min() < 0 or f.max() >= nv)):
                    raise ValueError(f"mesh {len(solids)}: counts do not match the arrays")
                # process=False: the stored arrays are already the merged mesh.
                mesh = trimesh.Trimesh(verts[v0 : v0 + nv], f, process=False)
                solids.append(_MeshSolid(mesh, str(entry["mesh"]), str(entry.get("source", ""))))
                v0, f0 = v0 + nv, f0 + nf
        except (ValueError, KeyError, TypeError) as exc:
            raise InputError(
                source, "scene", "solids matching scene_vertices / scene_faces", str(exc)
            ) from None
        return cls(
            tuple(solids),
            resolution=int(spec.get("resolution", DEFAULT_RESOLUTION)),
            margin=float(spec.get("margin", DEFAULT_MARGIN)),
            name=str(spec.get("name", "scene")),
        )

    # ------------------------------------------------------------- properties
    @property
    def floors(self) -> tuple[_Floor, ...]:
        """The infinite floors of the scene."""
        return tuple(s for s in self.solids if isinstance(s, _Floor))

    @property
    def meshes(self) -> tuple[_MeshSolid, ...]:
        """The mesh solids of the scene."""
        return tuple(s for s in self.solids if isinstance(s, _MeshSolid))

    @property
    def is_flat(self) -> bool:
        """True when the scene is only floors (queries are analytic)."""
        return not self.meshes

    @cached_property
    def mesh(self) -> Any:
        """The whole scene as one ``trimesh.Trimesh`` (world [m]); floors as finite quads."""
        import trimesh

        parts = [s.mesh() if isinstance(s, _Floor) else s.mesh for s in self.solids]
        return parts[0].copy() if len(parts) == 1 else trimesh.util.concatenate(parts)

    def default_bounds(self, margin: float | None = None) -> tuple[float, float, float, float]:
        """``(x0, z0, x1, z1)`` [m]: the meshes' x/z bounding box plus ``margin``.

        A floor-only scene uses its display quad.

        Args:
            margin: Margin on every side [m], >= 0; default ``self.margin``.
                Ignored by a floor-only scene.

        Returns:
            The bounds ``(x0, z0, x1, z1)`` [m]; a floor-only scene's are
            ``(-s, -s, s, s)`` with ``s`` half its largest floor's ``size``.

        Raises:
            InputError: A negative or non-numeric ``margin``.
        """
        m = self.margin if margin is None else _positive(margin, "margin", self.name, True)
        if self.meshes:
            lo = np.min([s.mesh.bounds[0] for s in self.meshes], axis=0)
            hi = np.max([s.mesh.bounds[1] for s in self.meshes], axis=0)
            return (lo[0] - m, lo[2] - m, hi[0] + m, hi[2] + m)
        s = 0.5 * max(f.size for f in self.floors)
        return (-s, -s, s, s)

    def content_hash(
        self,
        resolution: tuple[int, int],
        margin: float,
        bounds: tuple[float, float, float, float],
    ) -> str:
        """sha256 of the geometry (vertices, faces, floor heights) and the grid settings.

        The height-map cache's key (:meth:`heightmap`). Floor sizes and the scene's
        name do not enter it.

        Args:
            resolution: ``(nx, nz)`` height-map nodes.
            margin: Margin around the meshes [m].
            bounds: ``(x0, z0, x1, z1)`` [m] of the height map.

        Returns:
            The hash as 64 hexadecimal characters.
        """
        h = hashlib.sha256(_HASH_VERSION)
        for s in self.solids:
            if isinstance(s, _Floor):
                h.update(b"floor" + np.float64(s.height).tobytes())
            else:
                h.update(np.ascontiguousarray(s.mesh.vertices, dtype=np.float64).tobytes())
                h.update(np.ascontiguousarray(s.mesh.faces, dtype=np.int64).tobytes())
        h.update(np.asarray(resolution, dtype=np.int64).tobytes())
        h.update(np.float64(margin).tobytes())
        h.update(np.asarray(bounds, dtype=np.float64).tobytes())
        return h.hexdigest()

    # -------------------------------------------------------------- height map
    def heightmap(
        self,
        resolution: int | tuple[int, int] | None = None,
        margin: float | None = None,
        bounds: Sequence[float] | None = None,
        cache: bool | None = None,
        method: str = "auto",
    ) -> HeightMap:
        """The height map of the scene (built once per setting, then memoised).

        Args:
            resolution: Nodes per axis (int) or ``(nx, nz)``; default ``self.resolution``.
            margin: Margin around the meshes [m]; default ``self.margin``.
            bounds: ``(x0, z0, x1, z1)`` [m] to map a window instead of the whole
                scene (``margin`` is then ignored).
            cache: Use the disk cache (:func:`cache_dir`, file name = content
                hash). Default: on for scenes read from a file, off for
                primitives (they build in well under a second).
            method: "raster" (rasterise triangles, exact first hit, fast),
                "ray" (trimesh ray casting; fast with embreex only) or "auto"
                (ray when embreex is installed, else raster).

        Returns:
            The :class:`HeightMap`.

        Raises:
            InputError: resolution < 2, bad bounds or margin, unknown method.
        """
        res_in = self.resolution if resolution is None else resolution
        res: tuple[Any, ...] = (res_in, res_in) if np.isscalar(res_in) else tuple(res_in)  # type: ignore[arg-type]
        if len(res) != 2 or any(isinstance(r, bool) or int(r) != r or int(r) < 2 for r in res):
            raise InputError(
                self.name, "resolution", "an integer >= 2 (nodes per axis)", f"{res_in!r}"
            )
        if max(int(r) for r in res) > MAX_RESOLUTION:  # 8192^2 float64 nodes: 0.5 GB
            raise InputError(
                self.name,
                "resolution",
                f"at most {MAX_RESOLUTION} nodes per axis (a {MAX_RESOLUTION}^2 map takes "
                "0.5 GB; the default 1024 gives cells of a few mm over a room)",
                f"{res_in!r}",
            )
        res = (int(res[0]), int(res[1]))
        mg = self.margin if margin is None else _positive(margin, "margin", self.name, True)
        if bounds is None:
            b = self.default_bounds(mg)
        else:
            bb = np.asarray(bounds, dtype=np.float64).reshape(-1)
            if bb.shape != (4,) or not np.all(np.isfinite(bb)) or bb[2] <= bb[0] or bb[3] <= bb[1]:
                raise InputError(
                    self.name, "bounds", "(x0, z0, x1, z1) with x1 > x0 and z1 > z0", f"{bounds!r}"
                )
            b = (float(bb[0]), float(bb[1]), float(bb[2]), float(bb[3]))
        if method not in ("auto", "raster", "ray"):
            raise InputError(self.name, "method", "'auto', 'raster' or 'ray'", f"{method!r}")
        memo_key = (res, mg, b)
        if memo_key in self._cache:
            return self._cache[memo_key]
        key = self.content_hash(res, mg, b)
        use_cache = any(s.kind == "mesh" for s in self.meshes) if cache is None else cache
        path = cache_dir() / "heightmaps" / f"{key}.npz"
        hm = None
        if use_cache and path.is_file():
            try:
                hm = HeightMap.load(path)
                if hm.key != key:
                    hm = None
            except InputError:
                hm = None  # a corrupt cache entry is rebuilt, never fatal
        if hm is None:
            try:
                hm = HeightMap(b, res, self._build_grid(b, res, method), key)
            except InputError as exc:  # the scene's name (its mesh file), not the class's
                raise exc.about(self.name) if exc.source == "HeightMap" else exc from None
            if use_cache:
                try:
                    hm.save(path)
                except OSError:
                    pass  # a read-only cache folder must not stop the job
        self._cache[memo_key] = hm
        return hm

    def _build_grid(
        self, bounds: tuple[float, float, float, float], res: tuple[int, int], method: str
    ) -> np.ndarray:
        """(nx, nz) first-hit heights [m], no-hit nodes filled with the lowest vertex."""
        meshes = self.meshes
        grid = np.full(res, -np.inf)
        if meshes:
            if method == "auto":
                try:
                    import embreex  # noqa: F401

                    method = "ray"
                except ImportError:
                    method = "raster"
            if method == "ray":
                import trimesh

                whole = trimesh.util.concatenate([s.mesh for s in meshes])
                grid = _raycast_top(whole, bounds, res)
            else:
                v = np.vstack([s.mesh.vertices for s in meshes])
                offs = np.cumsum([0] + [len(s.mesh.vertices) for s in meshes[:-1]])
                f = np.vstack([s.mesh.faces + o for s, o in zip(meshes, offs, strict=True)])
                grid = _rasterize_top(v, f, bounds, res)
        for fl in self.floors:
            np.maximum(grid, fl.height, out=grid)
        hit = np.isfinite(grid)
        if not hit.all():
            grid[~hit] = self._lowest_vertex
        return grid

    # ----------------------------------------------------------------- queries
    @overload
    def height(self, x: Any, z: Any, return_outside: Literal[False] = False) -> np.ndarray: ...

    @overload
    def height(
        self, x: Any, z: Any, return_outside: Literal[True]
    ) -> tuple[np.ndarray, np.ndarray]: ...

    @overload
    def height(
        self, x: Any, z: Any, return_outside: bool
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]: ...

    def height(
        self, x: Any, z: Any, return_outside: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Surface height h(x, z) [m] (first hit of a ray cast straight down).

        Args:
            x: Array [m] of any shape (broadcast with ``z``).
            z: Array [m] of any shape.
            return_outside: Also return the bool mask of queries outside the
                height-map grid (their value is the clamped edge value). A
                floor-only scene is infinite: the mask is all False.

        Returns:
            Heights [m] of the broadcast shape, or ``(h, outside)``.

        Raises:
            InputError: NaN/inf coordinates or shapes that do not broadcast.
        """
        if self.is_flat:
            x, z = _xz(x, z)
            h = np.full(x.shape, self._top_floor)
            return (h, np.zeros(x.shape, dtype=bool)) if return_outside else h
        return self.heightmap().height(x, z, return_outside)

    def normal(self, x: Any, z: Any) -> np.ndarray:
        """(..., 3) unit surface normal from the gradient of the interpolated h(x, z).

        Args:
            x: Array [m] of any shape (broadcast with ``z``).
            z: Array [m] of any shape.

        Returns:
            (..., 3) unit normals (world, y component > 0) of the broadcast shape;
            (0, 1, 0) everywhere in a floor-only scene.

        Raises:
            InputError: Non-numeric or NaN/inf coordinates, or shapes that do not broadcast.
        """
        if self.is_flat:
            x, z = _xz(x, z)
            n = np.zeros((*x.shape, 3))
            n[..., 1] = 1.0
            return n
        return self.heightmap().normal(x, z)

    def surface(self, x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Height (N,) [m] and normal (N, 3) at 1-D arrays x, z [m] in one lookup (no validation).

        Used by the optimizer every frame for its 28 points; :meth:`height` and
        :meth:`normal` are the validated, any-shape queries.

        Args:
            x: (N,) float64 x coordinates [m], finite.
            z: (N,) float64 z coordinates [m], finite.

        Returns:
            ``(h (N,) [m], normal (N, 3))``: heights and unit normals (y component > 0).
        """
        if self.is_flat:
            n = np.zeros((x.shape[0], 3))
            n[:, 1] = 1.0
            return np.full(x.shape, self._top_floor), n
        return self._default_map.surface(x, z)

    def highest_near(self, x: np.ndarray, z: np.ndarray, radius: float) -> np.ndarray:
        """(N,) the highest surface within about ``radius`` [m] of 1-D arrays x, z (no validation).

        :meth:`HeightMap.local_max` of the default height map, queried as
        :meth:`surface` is (the optimizer's per-frame check for a wall nearby).

        Args:
            x: (N,) float64 x coordinates [m], finite.
            z: (N,) float64 z coordinates [m], finite.
            radius: Search radius [m], >= 0 (rounded up to whole grid cells).

        Returns:
            (N,) heights [m]; the top floor's height in a floor-only scene.
        """
        if self.is_flat:
            return np.full(x.shape, self._top_floor)
        return self._default_map.local_max(radius).surface(x, z)[0]

    @cached_property
    def _default_map(self) -> HeightMap:
        return self.heightmap()

    @cached_property
    def _lowest_vertex(self) -> float:
        """The meshes' lowest point [m]: the ground of a scene without a floor."""
        return min(float(m.mesh.bounds[0, 1]) for m in self.meshes)

    @cached_property
    def _top_floor(self) -> float:
        return max(f.height for f in self.floors)

    @cached_property
    def ground_height(self) -> float:
        """Height of the ground [m], what stands on it is above it.

        The highest floor; in a scene of meshes only, the height shared by the largest
        area of upward faces (n_y > 0.99, within 1 cm): the slab under a staircase,
        the floor of a scanned room. Without upward faces, the lowest vertex. (The
        lowest vertex of a slab is its underside: objects standing on the slab would
        read as overhangs, and its whole top as a step to clear.)
        """
        if self.floors:
            return self._top_floor
        heights, areas = [], []
        for m in self.meshes:
            up = np.asarray(m.mesh.face_normals)[:, 1] > 0.99
            heights.append(np.asarray(m.mesh.triangles_center)[up, 1])
            areas.append(np.asarray(m.mesh.area_faces)[up])
        h, a = np.concatenate(heights), np.concatenate(areas)
        if not len(h):
            return self._lowest_vertex
        _, level = np.unique(np.round(h / 0.01), return_inverse=True)
        top = level == int(np.argmax(np.bincount(level, a)))
        return float(np.average(h[top], weights=a[top]))

    def exact_height(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """(N,) the scene's top at 1-D arrays x, z [m]: the first hit of a downward ray.

        What the height map's nodes hold (:meth:`heightmap`: floors, mesh tops, the
        lowest vertex where nothing is hit), computed at the points themselves;
        between nodes it is the surface, not the bilinear blend. Cost grows with the
        number of triangles: meant for the few points over a steep cell.

        Args:
            x: (N,) x coordinates [m].
            z: (N,) z coordinates [m].

        Returns:
            (N,) heights [m]: the highest floor or mesh point on the vertical line
            through each (x, z); the meshes' lowest vertex where that line meets
            no solid.

        Raises:
            InputError: Non-numeric ``x`` or ``z``.
        """
        x, z = _coordinate(x, "x"), _coordinate(z, "z")
        h = np.full(x.shape, -np.inf)
        for m in self.meshes:
            np.maximum(h, _top_at(m.mesh.vertices, m.mesh.faces, x, z), out=h)
        for fl in self.floors:
            np.maximum(h, fl.height, out=h)
        if self.meshes:
            h[~np.isfinite(h)] = self._lowest_vertex
        return h

    def clearance(
        self, points: Any, beside_depth: float | None = None, exact: bool = True
    ) -> np.ndarray:
        """Clearance [m] of points (..., 3) above what is under them -> (...).

        The vertical gap ``y - h(x, z)`` to the scene's top, the height map's (over a
        cell the map makes steeper than :data:`STEEP_NORMAL`, a vertical face's cell,
        the mesh's own, :meth:`exact_height`); in a scene with overhangs
        (:attr:`has_overhangs`), for a point more than :data:`UNDER_DEPTH` below the
        top whose signed distance to the mesh is larger by 2 cm, that signed
        distance: a foot under a table stands on the floor, not 70 cm inside the
        table top (a point deep inside a solid beside one of its walls then also
        gets its distance to the wall rather than its depth below the top).

        ``beside_depth`` [m] asks where a point inside a solid stands. A point more
        than ``beside_depth`` below the top that is nearer a side of the solid than
        its top is beside the solid rather than sunk into it: its clearance is the
        one at the nearest spot, horizontally, where it would be less than
        ``beside_depth`` below the height map (:meth:`way_out`). A monocular
        estimate's foot 6 cm inside a stair's side and 19 cm below its top is a foot
        beside the stairs placed 6 cm off, not one 19 cm too low. None (the default,
        and what the metrics score): the gap below the top.

        ``exact=False`` keeps the height map's blend over steep cells too: what
        :func:`physdyn.refine`'s reference stage (contact labels, tilt, grounding)
        reads. With the exact top there, the zero-lag PHALP climb's labels changed
        beside a riser, and a foot joint then found 19 mm inside a box made the QP
        throw a toe 107 mm into the next one (``Config.depenetration_speed`` says
        what cures that and what it costs; 0.9 mm at worst with the blend).

        Args:
            points: (..., 3) world points [m].
            beside_depth: Depth below the top [m] beyond which a point nearer a side
                is taken as beside the solid; None (default): the gap below the top.
            exact: Over steep cells use the mesh's own top (:meth:`exact_height`,
                default); False keeps the height map's blend.

        Returns:
            (...) clearances [m], the shape of ``points`` without its last axis:
            positive above the surface, negative below.

        Raises:
            InputError: Non-numeric points, a last axis other than 3, or NaN/inf.
        """
        p = _points(points)
        c = p[..., 1] - self.height(p[..., 0], p[..., 2])
        flat = c.reshape(-1)
        pf = p.reshape(-1, 3)
        if exact and not self.is_flat:
            # Over a vertical face the bilinear map blends its two sides over one cell
            # (a toe 0.4 mm before a riser read 9 cm deep): there the mesh's own top.
            steep = np.flatnonzero(self.normal(pf[:, 0], pf[:, 2])[:, 1] < STEEP_NORMAL)
            if steep.size:
                flat[steep] = pf[steep, 1] - self.exact_height(pf[steep, 0], pf[steep, 2])
        under, distance, _ = self.under_overhang(pf, flat)
        flat[under] = distance
        if beside_depth is not None and not self.is_flat:
            deep = np.flatnonzero(flat < -beside_depth)
            if deep.size:
                flat[deep] = self.way_out(pf[deep], flat[deep], beside_depth)[3]
        return flat.reshape(c.shape)

    def way_out(
        self, points: Any, clearance: Any, depth: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The nearest way out sideways of points (N, 3) deep below a top.

        Rings of radius r = 1, 2, ... cm around each point, 16 directions each, up
        to its depth below the top ``-clearance`` (a side nearer than the top) and
        :data:`BESIDE_REACH`: the way out is the smallest r at which some direction
        puts the point less than ``depth`` below the height map, along the mean of
        the directions that do (within 4 deg of a turned box's side normal, where
        the single best direction was 30 deg off). The height map sees a solid's
        sides wherever they are, also at the floor, where a mesh's nearest face is
        the solid's bottom.

        Args:
            points: (N, 3) world [m].
            clearance: (N,) their clearances below the top [m] (negative).
            depth: How far below the height map a point may still be, out there [m].

        Returns:
            ``found`` (N,) bool; ``r`` (N,) the ring's radius [m]; ``u`` (N, 3) the
            horizontal unit direction out; ``c`` (N,) the clearance out there: the
            largest on that ring and the next two (the 2 cm beyond take it across
            the height map's steep cell at the side, where the heights blend the top
            and the floor). Where nothing is found: 0, 0 and ``clearance``.
        """
        p = check_shape(points, (None, 3), "points", "Scene.way_out")
        c0 = np.asarray(clearance, dtype=np.float64).reshape(len(p))
        angle = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
        radii = np.arange(1, round(BESIDE_REACH / 0.01) + 1) * 0.01
        x = p[:, 0, None, None] + radii[:, None] * np.cos(angle)  # (N, R, 16)
        z = p[:, 2, None, None] + radii[:, None] * np.sin(angle)
        out = p[:, 1, None, None] - self.height(x, z)
        best = out.max(axis=2)  # (N, R)
        ok = (best > -depth) & (radii < -c0[:, None])
        found = ok.any(axis=1)
        first = np.argmax(ok, axis=1)
        rows = np.arange(len(p))
        ring = np.minimum(first[:, None] + np.arange(3), len(radii) - 1)  # (N, 3)
        beyond = np.take_along_axis(best, ring, axis=1).max(axis=1)
        # The way out: the mean of the directions out on that ring (one direction alone
        # is up to half the ring's span, 41 deg for a side 3 cm off at r = 4 cm, off it).
        free = (out[rows, first] > -depth) & found[:, None]  # (N, 16)
        u = np.zeros((len(p), 3))
        u[:, 0], u[:, 2] = free @ np.cos(angle), free @ np.sin(angle)
        norm = np.linalg.norm(u, axis=1, keepdims=True)
        u = np.where(norm > 1e-9, u / np.maximum(norm, 1e-12), 0.0)
        return found, np.where(found, radii[first], 0.0), u, np.where(found, beyond, c0)

    def under_overhang(
        self, points: np.ndarray, clearance: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Which points stand under an overhang, and on what.

        In a scene with overhangs (:attr:`has_overhangs`), a point more than
        :data:`UNDER_DEPTH` below the height map's top (``clearance`` < -UNDER_DEPTH)
        whose signed distance to the mesh is larger by 2 cm is under an overhang: what
        it stands on is the mesh's nearest surface (:meth:`nearest_surface`).

        Args:
            points: (N, 3) world [m].
            clearance: (N,) their clearances measured on the height map [m].

        Returns:
            ``(index (M,), distance (M,) [m], normal (M, 3))`` of the points under an
            overhang; empty in a scene without one.
        """
        if self.has_overhangs:
            deep = np.flatnonzero(clearance < -UNDER_DEPTH)
            if deep.size:
                distance, normal = self.nearest_surface(points[deep])
                under = distance > clearance[deep] + 0.02
                return deep[under], distance[under], normal[under]
        return np.zeros(0, dtype=np.intp), np.zeros(0), np.zeros((0, 3))

    @cached_property
    def has_overhangs(self) -> bool:
        """True when part of the scene is above free space (a table top, a shelf, a roof).

        Found from the meshes' undersides: a face looking down (n_y < -0.5) more than
        1 cm above the ground (:attr:`ground_height`).
        Stairs, ramps and boxes standing on a floor have none, so their height map is
        the whole surface. An open mesh without undersides (a scanned table top alone)
        is taken as solid down to the ground, as its height map sees it.
        """
        if self.is_flat:
            return False
        ground = self.ground_height
        for m in self.meshes:
            down = np.asarray(m.mesh.face_normals)[:, 1] < -0.5
            if down.any():
                bottom = np.asarray(m.mesh.vertices)[np.asarray(m.mesh.faces)[down]][..., 1]
                if np.any(bottom.min(axis=1) > ground + 0.01):
                    return True
        return False

    def signed_distance(self, points: Any) -> np.ndarray:
        """Signed distance [m] of points to the scene surface.

        Coal BVH distance to each mesh (sign from the pseudo-normal of the
        nearest face, edge or vertex: exact for closed, consistently wound
        meshes; an open mesh is "inside" behind its faces), ``y - height`` for
        floors, minimum over the solids (the union).

        Args:
            points: (..., 3) world [m], typically (N, 3).

        Returns:
            (...) distances [m]: positive outside/above, negative inside.

        Raises:
            InputError: Wrong shape or NaN/inf.
        """
        p = _points(points)
        return self.nearest_surface(p.reshape(-1, 3))[0].reshape(p.shape[:-1])

    def nearest_surface(self, points: Any) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance [m] of points to the scene and the normal of what is nearest.

        What :meth:`signed_distance` gives, with the outward normal of the nearest
        solid there (:meth:`_MeshSolid.nearest_surface`; floors: +y): outside, from
        the nearest surface point to the point; inside, the nearest feature's
        pseudo-normal. Under an overhang (a foot under a table) this is
        the surface the point is near, where the height map sees the top.

        Args:
            points: (N, 3) world [m].

        Returns:
            ``(distance (N,) [m], normal (N, 3))``.

        Raises:
            InputError: Wrong shape or NaN/inf.
        """
        p = _points(points).reshape(-1, 3)
        best = np.full(len(p), np.inf)
        normal = np.zeros((len(p), 3))
        for s in self.solids:
            d, n = s.nearest_surface(p)
            closer = d < best
            best[closer], normal[closer] = d[closer], n[closer]
        return best, normal


def _points(points: Any) -> np.ndarray:
    try:
        p = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError("query", "points", "a numeric array (..., 3) [m]", repr(exc)) from exc
    if p.ndim < 1 or p.shape[-1] != 3:
        raise InputError("query", "points", "an array of shape (..., 3) [m]", f"{p.shape}")
    check_finite(p, "points", "query")
    return np.ascontiguousarray(p)


def timed_heightmap(scene: Scene, **kw: Any) -> tuple[HeightMap, float]:
    """``scene.heightmap(**kw)`` and the wall time it took [s]."""
    t0 = time.perf_counter()
    hm = scene.heightmap(**kw)
    return hm, time.perf_counter() - t0


def plot_heightmap(hm: HeightMap, path: str | os.PathLike[str], title: str = "height map") -> Path:
    """Draw a height map to a PNG (colour map, colour bar, axes in metres), atomically.

    Args:
        hm: The height map.
        path: Output ``.png``.
        title: Figure title.

    Returns:
        The written path.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from physdyn.io import atomic_write

    x0, z0, x1, z1 = hm.bounds
    fig, ax = plt.subplots(figsize=(6.4, 5.6), dpi=120)
    try:
        im = ax.imshow(
            hm.grid.T, origin="lower", extent=(x0, x1, z0, z1), cmap="terrain", aspect="equal"
        )
        fig.colorbar(im, ax=ax, label="height y [m]")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("z [m]")
        ax.set_title(f"{title}\n{hm.resolution[0]} x {hm.resolution[1]} nodes")
        fig.tight_layout()
        return atomic_write(path, lambda tmp: fig.savefig(tmp, format="png"))
    finally:
        plt.close(fig)
