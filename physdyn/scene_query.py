"""The rows of the QP's 28 points against the scene: distance and normal of each.

Per frame the QP bounds each point's displacement along one surface normal
(:class:`physdyn.qp.Surface`). :class:`SceneQuery` chooses that surface: the
height map's tangent plane, except where the height map is wrong for the point,
where the mesh decides (Coal, through :class:`physdyn.scene.Scene`):

* a foot point under an overhang stands on what is under it, not on the top;
* a foot point over a riser's steep cell sees the step's edge or side;
* a foot point, or a foot joint's sphere, beside a wall well below its top takes
  the wall (:meth:`SceneQuery._beside_wall`), and a fast foot point the wall or
  the low top it would run into this step (:meth:`SceneQuery._wall_ahead`,
  :meth:`SceneQuery._top_ahead`);
* a foot joint's sphere that reaches over an edge takes the mesh's nearest surface
  (:meth:`SceneQuery._edge_rows`);
* a joint whose height-map row the mesh contradicts by 2 cm has no row;
* after the solve, a foot point whose step enters a solid's side takes that side
  and the frame is solved again (:meth:`SceneQuery.sides_entered`).

:func:`physdyn.refine` builds one per sequence.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from physdyn.body import Humanoid
from physdyn.qp import N_CONTACT, Surface
from physdyn.scene import WALKABLE_NORMAL, Scene

__all__ = ["SceneQuery"]

# Joints whose height-map distance is below this are checked against the mesh (overhangs).
_OVERHANG_CHECK = 0.15
#: Height-map normals with n_y >= this are level: above such a cell a point's mesh
#: distance exceeds its tangent-plane distance by at most (y - h)(1 - n_y), under 1.5 cm
#: for the checked points (joint radii < 0.1 m), below the 2 cm that drops a row.
_LEVEL_NORMAL = 0.95


#: A foot point is checked for a wall beside it (:meth:`SceneQuery._beside_wall`)
#: where the height map within _WALL_RANGE [m] rises more than _WALL_RISE [m] above it.
#: 10 cm until the reference lifted its swing feet (:mod:`physdyn.swing`); with that
#: lift, 5 cm took the real stair climb's force peak from 2.8 to 2.0 body weights (at
#: the 30 fps frames) and its moved-box zero-lag draws' deepest toe from 75.6 to
#: 26.1 mm (a toe pulled into a box after a steep cell held it; measured once; the
#: benchmark scenes within 0.03 mm; 0.9 mm at every 60 Hz step since
#: :meth:`SceneQuery.sides_entered`).
_WALL_RANGE, _WALL_RISE = 0.10, 0.05
#: A foot point that would move more than this in a step is looked ahead for
#: (:meth:`SceneQuery._wall_ahead`, :meth:`SceneQuery._top_ahead`) [m].
_LOOK_AHEAD_STEP = 0.01
#: The foot joints (left_foot, right_foot), whose spheres take walls as the foot points do.
_FOOT_JOINTS = (10, 11)
_RING = np.stack([np.cos(np.arange(8) * np.pi / 4), np.sin(np.arange(8) * np.pi / 4)], axis=1)


class SceneQuery:
    """Distances and normals of the 28 QP points (foot points first) to the scene."""

    def __init__(self, scene: Scene, radius: np.ndarray) -> None:
        self.scene = scene
        self.radius = radius  # (28,) foot points 0, then joint radii

    @cached_property
    def _cell(self) -> float:
        """The default height map's larger node spacing [m]."""
        return max(self.scene.heightmap().spacing)

    def __call__(self, points: np.ndarray, step: np.ndarray | None = None) -> Surface:
        """Rows of the 28 points (24 joints, then the 4 foot points, at ``points``).

        ``step`` (4, 3): each foot point's displacement this step if it kept its
        velocity [m] (``dt`` times its velocity); a wall it would run into is its row
        (:meth:`_wall_ahead`). None: no look ahead.
        """
        _, _, n, d = self._measure(points, step)
        return Surface(d, n)

    def _measure(
        self, points: np.ndarray, step: np.ndarray | None = None, feet_only: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Points (28, 3) reordered feet first, clearances [m], normals, distances [m].

        The clearance is the vertical gap above the surface minus the radius (inf
        for a joint whose row is dropped); distance and normal are the tangent
        plane's, the height map's unless the mesh says otherwise (below).
        ``feet_only``: the joints' entries are the height map's, unchecked.
        """
        p = np.concatenate([points[24:], points[:24]])
        h, n = self.scene.surface(p[:, 0], p[:, 2])
        clear = p[:, 1] - h - self.radius
        d = n[:, 1] * (p[:, 1] - h) - self.radius
        if self.scene.is_flat:
            return p, clear, n, d
        # A foot point deep below the height map's top that the mesh finds near a
        # surface is under an overhang (a foot under a table): what it stands on is the
        # mesh's nearest surface, not the top.
        k, distance, normal = self.scene.under_overhang(p[:N_CONTACT], d[:N_CONTACT])
        d[k], n[k], clear[k] = distance, normal, distance
        # A foot point over a riser's steep height-map cell (one cell of slope where the
        # surface steps) sees a tilted plane there, and the QP would push it sideways
        # off the step or let it stand on the slope: what is there is the step's top
        # edge or its side, so take the mesh's nearest surface. Walkable slopes (ramps)
        # are what the height map has right.
        steep = (n[:N_CONTACT, 1] < WALKABLE_NORMAL) & (d[:N_CONTACT] < _OVERHANG_CHECK)
        steep[k] = False
        walls = self._beside_wall(p[:N_CONTACT], d[:N_CONTACT])
        if step is not None:
            moving = np.einsum("ki,ki->k", step, step) > _LOOK_AHEAD_STEP**2
            walls = self._wall_ahead(
                p[:N_CONTACT], d[:N_CONTACT], n[:N_CONTACT], step, moving, walls
            )
        if walls is not None:
            wall, dw, nw = walls
            wall[k] = False
            steep &= ~wall
            i = np.flatnonzero(wall)
            d[i], n[i], clear[i] = dw[i], nw[i], dw[i]
        if step is not None:
            # Over a steep cell the mesh decides (below), as for a point standing still.
            asked = moving & ~steep
            asked[k] = False
            if walls is not None:
                asked &= ~walls[0]
            i, d_top, n_top = self._top_ahead(
                p[:N_CONTACT], d[:N_CONTACT], n[:N_CONTACT], step, asked
            )
            d[i], n[i] = d_top, n_top  # the clearance (the force gate) stays the gap below p
        if steep.any():
            i = np.flatnonzero(steep)
            distance, normal = self.scene.nearest_surface(p[i])
            d[i], n[i], clear[i] = distance, normal, distance
        if feet_only:
            return p, clear, n, d
        # A foot joint's sphere reaches its radius (2 cm) past the toe point under it, so
        # a toe stopped at a riser left the sphere that far inside it (the synthetic
        # stair walk: 35 mm): the foot joints take walls as the foot points do.
        fj = N_CONTACT + np.array(_FOOT_JOINTS, dtype=np.int64)
        walls = self._beside_wall(p[fj], d[fj], self.radius[fj])
        fixed = np.zeros(len(p), dtype=bool)
        if walls is not None:
            i = fj[walls[0]]
            d[i], n[i], clear[i] = walls[1][walls[0]], walls[2][walls[0]], walls[1][walls[0]]
            fixed[i] = True
        fixed[self._edge_rows(p, d, n, clear, fj[~fixed[fj]])] = True
        # A joint under an overhang (a hand under a table), beside a riser, or above a
        # riser's steep height-map cell sees a distance the mesh does not have: trust
        # the mesh there and drop the row. A point above a level cell of the height map
        # (the scene's top surface) is at most its vertical gap from the mesh: nothing
        # to check there.
        dj, ny = d[N_CONTACT:], n[N_CONTACT:, 1]
        check = (dj < _OVERHANG_CHECK) & ((dj < 0.0) | (ny < _LEVEL_NORMAL)) & ~fixed[N_CONTACT:]
        near = np.flatnonzero(check) + N_CONTACT
        if near.size:
            sd = self.scene.signed_distance(p[near]) - self.radius[near]
            drop = near[sd > d[near] + 0.02]
            d[drop], clear[drop] = 1e6, np.inf
        return p, clear, n, d

    def _edge_rows(
        self, p: np.ndarray, d: np.ndarray, n: np.ndarray, clear: np.ndarray, i: np.ndarray
    ) -> np.ndarray:
        """Foot-joint spheres whose reach holds a surface above their bottom: the mesh's row.

        The height map sees only the surface under a sphere's centre: lifted over a
        riser's edge, the sphere's side meets the edge while its centre is still over
        the lower tread (examples/refine_on_stairs.py: 17 mm inside for a frame, the
        real PHALP climb 11 mm). Where the height map within ``r`` plus a cell rises
        above the sphere's bottom, the mesh's nearest surface (its distance less
        ``r``; its normal, around an edge up and back, lets the sphere slide over it
        where a wall's would stop it) is the row when it is nearer. Measured: the
        stair example's deepest swing sphere 16.9 -> 4.3 mm (its jitter 72.3 ->
        70.8), the real PHALP climb's 11.0 -> 0.0 mm.

        Args:
            p: (28, 3) the points, foot points first, as in :meth:`_measure`.
            d: (28,) their rows' distances [m], changed in place.
            n: (28, 3) their rows' normals, changed in place.
            clear: (28,) their clearances [m], changed in place.
            i: Indices into ``p`` of the foot-joint spheres to check.

        Returns:
            The indices whose row is now the mesh's.
        """
        if i.size == 0:
            return i
        r = self.radius[i]
        reach = float(r.max()) + self._cell
        high = self.scene.highest_near(p[i, 0], p[i, 2], reach)
        ask = i[high > p[i, 1] - r]
        if ask.size == 0:
            return ask
        dm, nm = self.scene.nearest_surface(p[ask])
        dm = dm - self.radius[ask]
        # Nearer than the height map's row, and not under it (an overhang's row is the
        # joints' check below, which drops it).
        nearer = (dm < d[ask] - 1e-4) & (d[ask] > -_OVERHANG_CHECK)
        k = ask[nearer]
        d[k], n[k], clear[k] = dm[nearer], nm[nearer], dm[nearer]
        return k

    def _beside_wall(
        self, feet: np.ndarray, d: np.ndarray, radius: np.ndarray | float = 0.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Foot points beside a wall, well below the top behind it, and that wall.

        The height map sees only what is under a point. A swing foot driven into the
        side of a box is over the floor one step and, the next, over the box and a rise
        deep inside it, and the QP then lifts it onto the top in one step: the body
        jumped 18 cm and diverged (a reset) on the accuracy benchmark's room scene
        (the AIST++ dance, seed 3, a swing foot into the side of an object), and a toe
        of the PHALP stair climb went 20 cm into the box beside its own and lifted the
        body onto it (its boxes moved by 1.5 cm). So
        where the height map within :data:`_WALL_RANGE` rises more than
        :data:`_WALL_RISE` above a foot point, each mesh's nearest surface is asked;
        where that surface has a top more than :data:`_WALL_RISE` above the point
        behind it and is nearer than the height map says (outside: a smaller distance;
        inside: a shallower depth), it is the point's row: the wall keeps the point
        out, or pushes it back out sideways. A point less than :data:`_WALL_RISE`
        below the top is left to the height map and steps onto the top (a swing foot
        whose reference cuts a step's edge by a few centimetres; a wall there held
        the PHALP climb's feet in front of their boxes).

        Args:
            feet: (k, 3) foot points [m] (or the centres of spheres).
            d: (k,) their height-map distances [m] (a sphere's: less its radius).
            radius: (k,) or scalar, the spheres' radii [m]; 0 for points.

        Returns:
            None when no point is beside such a wall; else (k,) bool, the points that
            are, (k,) the wall's signed distance [m] (less the radius) and (k, 3) its
            outward normal there (where the bool is set).
        """
        radius = np.broadcast_to(np.asarray(radius, dtype=np.float64), d.shape)
        # A wall is a point's row when it is 1 cm nearer than the surface under it,
        # dw < d - 1 cm, and a sphere's when dw < d + r - 1 cm: the foot joint's floor
        # row is its toe's, r below it. So only a wall within d + 2r - 1 cm of the
        # centre (> 0) can be one: a point on (or 1 cm into) a surface has none to see,
        # a sphere resting on one can. The ring looks one cell farther: the height map
        # spreads a riser over a cell.
        high = self.scene.highest_near(feet[:, 0], feet[:, 2], _WALL_RANGE)
        within = d + 2.0 * radius - 0.01
        asked = np.flatnonzero(((within > 0.0) | (d < -0.01)) & (high > feet[:, 1] + _WALL_RISE))
        if asked.size == 0:
            return None
        reach = np.where(
            d[asked] > 0.0, np.minimum(_WALL_RANGE, within[asked] + self._cell), _WALL_RANGE
        )
        ring = (feet[asked][:, None, [0, 2]] + reach[:, None, None] * _RING).reshape(-1, 2)
        h = self.scene.surface(ring[:, 0], ring[:, 1])[0].reshape(-1, len(_RING))
        near = asked[h.max(axis=1) > feet[asked, 1] + _WALL_RISE]
        if near.size == 0:
            return None
        best = np.full(len(feet), np.inf)
        normal = np.zeros((len(feet), 3))
        p, dh = feet[near], d[near]
        for solid in self.scene.meshes:
            dm, nm = solid.nearest_surface(p)
            lost = np.zeros(len(p), dtype=bool)
            under = np.flatnonzero((dm < 0.0) & (nm[:, 1] < -WALKABLE_NORMAL))
            if under.size:
                # Inside near a solid's bottom (a foot on the floor inside a box): the
                # bottom is no wall; the side is the way out the height map finds.
                found, r, u, _ = self.scene.way_out(p[under], dh[under], 0.01)
                dm[under], nm[under], lost[under] = -r, u, ~found
            # 1 cm behind this solid's nearest surface point, away from the point.
            out = nm[:, [0, 2]] / np.maximum(np.linalg.norm(nm[:, [0, 2]], axis=1), 1e-9)[:, None]
            behind = (p - dm[:, None] * nm)[:, [0, 2]] - 0.01 * out
            top = self.scene.surface(behind[:, 0], behind[:, 1])[0]
            dm = dm - radius[near]
            nearer = (dm < dh + radius[near] - 0.01) | ((dm < 0.0) & (dm > dh + 0.01))
            wall = (top > p[:, 1] + _WALL_RISE) & nearer & (dm < best[near]) & ~lost
            best[near[wall]], normal[near[wall]] = dm[wall], nm[wall]
        return best < np.inf, best, normal

    def _wall_ahead(
        self,
        feet: np.ndarray,
        d: np.ndarray,
        n: np.ndarray,
        step: np.ndarray,
        moving: np.ndarray,
        walls: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """``walls`` with the walls the foot points would run into this step added.

        A swing foot crosses 4-14 cm in a step at 60 Hz. A wall farther away than the
        surface under it is not its row (:meth:`_beside_wall`), and the row on that
        surface leaves it free to move sideways: on the accuracy benchmark's stairs
        (the CMU walk, seed 2) a toe moving at 3.8 m/s went 2.7 cm into a riser, 14 cm
        below its top, in one step. So a point that would move more than 1 cm is
        checked where it would be, ``p' = p + step``: where ``p'`` is inside a wall
        (:meth:`_beside_wall` there), the side the step enters by (:meth:`_entry`: its
        point ``q`` and normal ``n_w``) is the point's row, at ``n_w . (p - q)`` from
        ``p``, if the step crosses it deeper than it would the point's own row
        (``n_w . (p' - q) < d + n . step``). Only a point whose ``p'`` is under the
        height map's top, with ground more than :data:`_WALL_RISE` above it near, is
        asked (one compiled height-map query each): on the demo's stair walk the look
        ahead cost 1-5 % of the refinement's time (runs alternating in one process, on
        a shared machine; 4 % without these two pre-checks).

        Args:
            feet: (4, 3) foot points [m].
            d: (4,) the distances of their rows so far [m].
            n: (4, 3) the normals of those rows.
            step: (4, 3) their displacements this step at their velocities [m].
            moving: (4,) bool, the points that move more than :data:`_LOOK_AHEAD_STEP`.
            walls: :meth:`_beside_wall`'s answer at ``feet``.

        Returns:
            As :meth:`_beside_wall`, with the walls ahead added.
        """
        moving = np.flatnonzero(moving if walls is None else moving & ~walls[0])
        if moving.size == 0:
            return walls
        ahead = feet[moving] + step[moving]
        high = self.scene.highest_near(ahead[:, 0], ahead[:, 2], _WALL_RANGE)
        rising = high > ahead[:, 1] + _WALL_RISE  # no wall near otherwise (_beside_wall)
        if not rising.any():
            return walls
        moving, ahead = moving[rising], ahead[rising]
        h, up = self.scene.surface(ahead[:, 0], ahead[:, 2])
        d_map = up[:, 1] * (ahead[:, 1] - h)
        under = d_map < -0.01  # p' inside a solid is under the height map's top
        if not under.any():
            return walls
        moving, ahead, d_map = moving[under], ahead[under], d_map[under]
        found = self._beside_wall(ahead, d_map)
        if found is None:
            return walls
        hit, d_ahead, _ = found
        wall, dw, nw = (
            (np.zeros(len(feet), bool), np.full(len(feet), np.inf), np.zeros((len(feet), 3)))
            if walls is None
            else walls
        )
        for j in np.flatnonzero(hit & (d_ahead < 0.0)):
            i = moving[j]
            entry = self._entry(feet[i], step[i])
            if entry is None:
                continue
            q, nq = entry
            row = nq @ (feet[i] - q)  # the side's plane, from p
            if row + nq @ step[i] < d[i] + n[i] @ step[i]:  # it, not the row, would be crossed
                wall[i], dw[i], nw[i] = True, row, nq
        return (wall, dw, nw) if wall.any() else None

    def _top_ahead(
        self, feet: np.ndarray, d: np.ndarray, n: np.ndarray, step: np.ndarray, asked: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Foot points that would cut a low top's edge this step, and that top's rows.

        A top less than :data:`_WALL_RISE` above a point is no wall
        (:meth:`_beside_wall`): the point is to step onto it. But the row of a point
        beside it is the surface under the point, so a swing toe moving over the top's
        edge enters the solid, and only the next step lifts it out: 4 frames of the
        real PHALP stair climb had a toe 0.4-2.2 cm inside its box's top edge. So a
        point that would move more than 1 cm and end more than 1 cm under the height
        map's walkable top at ``p' = p + step``, where its own row would let it, takes
        that top's tangent plane (at ``p'``, height ``h'``, normal ``n'``) as its row,
        ``n' . (p - (x', h', z'))`` from ``p``: the step lifts it over the edge.

        The lift takes that one step, and the forces spike there: on the climb the
        root residual up to 2,051 N for a frame and the feet's vertical force up to
        4.1 body weights (2.2 without the look ahead). The reference's swing
        clearance (:mod:`physdyn.swing`) lifts the foot before the edge, and this
        row is then the last guard but one (2.0 body weights at the peak of the
        30 fps frames, with the 5 cm :data:`_WALL_RISE`); the last is
        :meth:`sides_entered`, on the step the QP's answer takes. Asking each step
        for ``1/k`` of the depth at ``p + k step`` (k <= 4) instead halved the
        residual's spike but cost the feet 5 % of their share of the body weight,
        and a toe still ended 2 mm inside.

        Args:
            feet: (4, 3) foot points [m].
            d: (4,) the distances of their rows so far [m].
            n: (4, 3) the normals of those rows.
            step: (4, 3) their displacements this step at their velocities [m].
            asked: (4,) bool, the points that move more than :data:`_LOOK_AHEAD_STEP`
                and whose row is not decided otherwise (a wall, an overhang, a steep
                cell's mesh surface).

        Returns:
            The indices of the points that take a top's row, its distance from each
            [m] and its normal (k, 3).
        """
        moving = np.flatnonzero(asked)
        if moving.size == 0:
            return moving, np.zeros(0), np.zeros((0, 3))
        ahead = feet[moving] + step[moving]
        h, up = self.scene.surface(ahead[:, 0], ahead[:, 2])
        gap = h - ahead[:, 1]  # how far p' is under the top
        own = d[moving] + np.einsum("ki,ki->k", n[moving], step[moving])  # own row at p'
        cut = (gap > 0.01) & (gap < _WALL_RISE) & (up[:, 1] >= WALKABLE_NORMAL) & (own > -0.01)
        i = moving[cut]
        top = ahead[cut].copy()
        top[:, 1] = h[cut]
        return i, np.einsum("ki,ki->k", up[cut], feet[i] - top), up[cut]

    def sides_entered(self, feet: np.ndarray, ends: np.ndarray, surf: Surface) -> Surface | None:
        """``surf`` with the sides the foot points' answered steps enter as their rows.

        The rows look ahead by each point's velocity (:meth:`_wall_ahead`,
        :meth:`_top_ahead`), but the QP's answer can move a point elsewhere: a swing
        toe pulled 15 cm sideways in one step, or turned back, entered a box the
        look ahead had not seen. On the real PHALP climb a toe ended a 60 Hz step
        24.7 mm inside a box (the 30 fps output skips that step), and with the boxes
        moved by up to 1.5 cm 12.8 mm at the median of 10 draws. So after the solve,
        a foot point whose step ``p -> p'`` ends more than 1 mm under the height map
        and enters a solid by a side or its top (:meth:`_entry`: its point ``q``,
        normal ``n_w``) takes that face as its row, ``n_w . (p - q)`` from ``p``, and
        the frame is solved again. A wall stops the point at the side, where the
        reference's lift (:mod:`physdyn.swing`) and :meth:`_top_ahead` take it over
        the top in the steps after; lifting a point that entered by a side onto the
        top instead raised the feet's force peaks (a one-step lift). A top stops a
        point that crosses a box's top edge, which the row of the floor beside the
        box had let 8.9 mm in (with ``Config.depenetration_speed`` 0.5 m/s). Now no
        sole point ends a step of the climb more than 0.9 mm inside a box, its boxes
        moved or not, causal or zero-lag (RESULTS.md), at 1.01-1.03x the time of the
        demo's stair walk; the step is predicted to first order, ``p + dt J v'``.

        Args:
            feet: (4, 3) foot points at the start of the step [m].
            ends: (4, 3) where the answer takes them [m].
            surf: The rows the frame was solved with.

        Returns:
            The new rows, or None when no point enters a solid by a side.
        """
        h = self.scene.surface(ends[:, 0], ends[:, 2])[0]  # the compiled query
        inside = np.flatnonzero(ends[:, 1] - h < -0.001)
        if inside.size == 0:
            return None
        d, n = surf.distance.copy(), surf.normal.copy()
        entered = False
        for i in inside:
            entry = self._entry(feet[i], ends[i] - feet[i])
            if entry is not None:
                q, nq = entry
                d[i], n[i], entered = nq @ (feet[i] - q), nq, True
        return Surface(d, n) if entered else None

    def _entry(self, p: np.ndarray, step: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Where the segment p -> p + step enters the scene, and the side it enters by.

        Bisection on the signed distance (p outside, p + step inside) to 1/64 of the
        step; the nearest surface there is the face crossed. The nearest surface of
        p + step itself can be another face: 2 cm above the floor inside a box, the
        box's bottom. None where the face crossed is an underside
        (``n_y <= -WALKABLE_NORMAL``).
        """
        lo, hi = 0.0, 1.0
        if self.scene.signed_distance((p + step)[None])[0] >= 0.0:
            return None
        for _ in range(6):
            mid = 0.5 * (lo + hi)
            if self.scene.signed_distance((p + mid * step)[None])[0] < 0.0:
                hi = mid
            else:
                lo = mid
        c = p + hi * step
        sd, nc = self.scene.nearest_surface(c[None])
        if nc[0, 1] <= -WALKABLE_NORMAL:  # an underside: the point is below a solid
            return None
        return c - sd[0] * nc[0], nc[0]

    def place(self, body: Humanoid, q: np.ndarray, margin: float) -> np.ndarray:
        """Q moved out of the scene: up off what it stands in, out of a wall it is in.

        The body is raised by the deepest clearance of the rows a point can stand
        on (``margin`` above it), then moved horizontally out of the deepest wall a
        foot point or a foot joint's sphere is inside (its row's normal times its
        depth): a first frame with
        a foot inside a box's side would otherwise be pushed out by the QP in one
        step (13-15 cm on the tests' box beside a standing foot), and raising the
        body takes such a foot only deeper behind the wall.
        """
        _, clear, n, d = self._measure(body.point_positions(q))
        stand = n[:, 1] >= WALKABLE_NORMAL
        low = float(np.min(clear, where=stand, initial=np.inf))
        feet = np.concatenate([np.arange(N_CONTACT), N_CONTACT + np.array(_FOOT_JOINTS)])
        wall = feet[~stand[feet] & (d[feet] < 0.0)]
        if low >= 0 and wall.size == 0:
            return q
        q = q.copy()
        if low < 0:
            q[1] += margin - low
        if wall.size:
            k = wall[np.argmin(d[wall])]
            q[[0, 2]] += n[k, [0, 2]] * (margin - d[k])
        return q
