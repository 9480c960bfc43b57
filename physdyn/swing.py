"""Swing-foot clearance: a reference whose swing feet pass over the tops they cut.

A monocular estimate's swing foot often cuts the edge of the step or box it is
climbing onto: the reference foot goes through the top's edge, a few centimetres
under it, and lands late. The QP's rows see an edge only one step ahead
(:meth:`physdyn.scene_query.SceneQuery._top_ahead`) and then lift the foot over it
in that one step, a jerk that the stance foot and the root residual pay for.
:func:`clear_tops` takes the lift into the reference before the QP sees it: where
an unlabelled foot point of the reference, as tracked (its root raised by
grounding), is under an object's top by less than ``max_depth``, or less than
``margin`` above it, its foot is raised to ``margin`` above the top by bending the
leg (the damped least squares of :mod:`physdyn.foot_lock`, on the hip, knee,
ankle and foot joints, heel and toe together, their horizontal positions held),
the lift faded in and out with a raised cosine over ``blend`` seconds, so the QP
tracks a foot that rises before the edge. Floors are not tops: a swing foot in
the floor is grounding's and the non-penetration rows' business.

On the real PHALP stair climb (``--scene auto``'s 9 boxes) the feet's vertical
force peaked at 4.1 body weights with the QP's one-step lift alone, and with
this lift at 2.8 while the QP's walls started 10 cm under a top and 2.0 with
them at 5 cm (:data:`physdyn.scene_query._WALL_RISE`: the QP now holds the foot at
the side until the lifted reference takes it within 5 cm of the top); 2.2 before
either, when the toes cut 2 cm into the boxes. Those peaks were read at the
result's 30 fps frames; over every step of the 60 Hz loop, with the lift the largest
is 1.71 body weights against 2.97 without (99th percentile 1.52 against 1.64), the
deepest a sole point ends a step in a box 0.1 against 2.1 mm, and the mean root
residual about the same, 260 against 266 N (``tests/test_swing.py``; on the boxes
found before 2026-12-24 from heading-dependent sole points: 1.75 against 2.29 at the
99th percentile, 192 against 260 N). Tuned with the 10 cm walls, on the
30 fps frames: a 0.1 s fade and a 1 cm margin gave 3.7 body weights and a toe
3.7 mm inside a box; 0.2 s, 1 cm: 3.2 and 0.6 mm; 0.2 s, 2 cm: 2.9 and none. The
lift is planned on the reference's feet, and the refined feet are centimetres
off them: a toe the QP's answer moved sideways or back entered a box at a step
the look-ahead had not seen (24.7 mm at a 60 Hz step of the climb; 26 mm with
the boxes moved by up to 1.5 cm, on the zero-lag track: when a toe's label starts
the lift stops, its reference drops 6.5 cm into the box in one step, and the
refined toe jumped 15 cm sideways onto the box). The frame is now solved again
with the side it enters as its row
(:meth:`physdyn.scene_query.SceneQuery.sides_entered`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from physdyn.errors import InputError, check_shape
from physdyn.foot_lock import DAMPING, _Leg
from physdyn.scene import BESIDE_DEPTH

if TYPE_CHECKING:
    from physdyn.body import Humanoid
    from physdyn.scene import Scene

__all__ = ["BLEND", "MARGIN", "MAX_DEPTH", "clear_tops", "top_lifts"]

#: Fade of a lift [s], the clearance a lifted foot gets above the top [m], and the
#: deepest cut lifted [m]: :data:`physdyn.scene.BESIDE_DEPTH`, deeper than which a
#: reference foot near a side is beside the solid (``Config.beside_depth``). Cuts
#: deeper than :data:`physdyn.scene_query._WALL_RISE` (5 cm) are walls to the QP: it
#: holds the foot at the side while the lifted reference takes it up, then steps it
#: over the top.
BLEND, MARGIN, MAX_DEPTH = 0.3, 0.02, BESIDE_DEPTH


def top_lifts(
    feet: Any,
    contact: Any,
    scene: Scene,
    fps: float,
    margin: float = MARGIN,
    max_depth: float = MAX_DEPTH,
    blend: float = BLEND,
) -> np.ndarray:
    """How far to raise each foot so its unlabelled points clear the tops they cut.

    A point cuts a top at frame t when it is not in contact, the height map under
    it is an object's top (more than 1 cm above the scene's lowest floor, or its
    :attr:`~physdyn.scene.Scene.ground_height` without a floor) and its
    clearance ``c = y - h(x, z)`` is in ``(-max_depth, margin)``. Its foot needs
    ``margin - c`` there (the larger of its two points); the lift of frame t is
    the largest need of the frames s around it times ``w(|t - s|)``, ``w(d) = (1 +
    cos(pi d / n)) / 2`` for ``d < n = blend fps``, and 0 where the foot is in
    contact (a landing is the touchdown's and grounding's).

    Args:
        feet: (T, 4, 3) foot points as tracked (left_heel, left_toe, right_heel,
            right_toe) [m].
        contact: (T, 4) bool, in contact.
        scene: The scene.
        fps: Frame rate [1/s].
        margin: Clearance above the top [m].
        max_depth: Deepest cut lifted [m].
        blend: Fade [s].

    Returns:
        (T, 2) lifts of the left and the right foot [m], >= 0.
    """
    p = check_shape(feet, (None, 4, 3), "feet", "top_lifts")
    on = np.asarray(contact, dtype=bool)
    if on.shape != p.shape[:2]:
        raise InputError("top_lifts", "contact", f"an array {p.shape[:2]}", f"{on.shape}")
    T = len(p)
    out = np.zeros((T, 2))
    if scene.is_flat or T == 0:
        return out
    # the lowest floor; a scene of meshes only has its ground (a slab's top, not -inf)
    floor = min(f.height for f in scene.floors) if scene.floors else scene.ground_height
    h = scene.height(p[..., 0], p[..., 2])
    c = p[..., 1] - h
    cut = ~on & (h > floor + 0.01) & (c > -max_depth) & (c < margin)
    need = np.where(cut, margin - c, 0.0)
    n = max(1, round(blend * fps))
    d = np.arange(-n + 1, n)
    w = 0.5 * (1.0 + np.cos(np.pi * d / n))
    for side in range(2):
        foot = need[:, 2 * side : 2 * side + 2].max(axis=1)
        for s in np.flatnonzero(foot > 0):
            at = s + d
            keep = (at >= 0) & (at < T)
            np.maximum.at(out[:, side], at[keep], foot[s] * w[keep])
        planted = on[:, 2 * side] | on[:, 2 * side + 1]
        out[planted, side] = 0.0
    return out


def clear_tops(
    q: Any,
    contact: Any,
    body: Humanoid,
    scene: Scene,
    fps: float,
    root_offset: Any = None,
    iterations: int = 2,
    **kw: float,
) -> np.ndarray:
    """The configurations with the swing feet raised over the tops they cut.

    Args:
        q: (T, 99) configurations.
        contact: (T, 4) bool, the foot points in contact.
        body: The humanoid of ``q``.
        scene: The scene.
        fps: Frame rate [1/s].
        root_offset: (T, 3) what tracking adds to the root of ``q`` (grounding's
            lift) [m]; None: nothing.
        iterations: Gauss-Newton steps of the leg's least squares.
        **kw: ``margin``, ``max_depth``, ``blend`` of :func:`top_lifts`.

    Returns:
        (T, 99) configurations; frames without a lift are copied unchanged.
    """
    qs = check_shape(q, (None, body.model.nq), "q", "clear_tops")
    on = check_shape(np.asarray(contact, dtype=np.float64), (qs.shape[0], 4), "contact") > 0.5
    feet = body.foot_positions(qs)
    if root_offset is not None:
        feet = feet + check_shape(root_offset, (qs.shape[0], 3), "root_offset")[:, None]
    lifts = top_lifts(feet, on, scene, fps, **kw)
    out = qs.copy()
    for side in range(2):
        moved = np.flatnonzero(lifts[:, side] > 1e-6)
        if moved.size == 0:
            continue
        leg = _Leg(body, side)
        qm = qs[moved].copy()
        pts, _, _ = leg.kinematics(qm)
        target = pts.copy()  # heel and toe raised together, held horizontally
        target[..., 1] += lifts[moved, side, None]
        leg.reach(qm, target, np.ones(6), iterations, DAMPING)
        out[moved[:, None], leg.q_cols] = qm[:, leg.q_cols]
    return out
