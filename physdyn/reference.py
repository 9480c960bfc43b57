"""What :func:`physdyn.refine` tracks: the reference, built once per sequence.

From a :class:`~physdyn.motion.Motion` on a body: configurations and velocities
(smoothed), the 28 points' positions and velocities, the root supervision targets
(smoothed, grounded on the scene, looked past the end), the contact labels (given
or estimated), and the reference corrected before the loop: tilted upright on its
contacts (:mod:`physdyn.tilt`), its planted feet locked (:mod:`physdyn.foot_lock`),
its swing feet lifted over the tops they cut (:mod:`physdyn.swing`).
:func:`tracked_reference` does all of it; :func:`frame_reference` hands frame t to
the QP.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from physdyn.body import Humanoid
from physdyn.config import Config
from physdyn.errors import InputError, check_unit_range
from physdyn.motion import Motion
from physdyn.qp import N_CONTACT, FrameReference
from physdyn.scene import Scene

__all__ = [
    "TILT_ROUNDS",
    "checked_labels",
    "fill_missing",
    "frame_reference",
    "ground_reference",
    "reference_motion",
    "root_lookahead",
    "tracked_reference",
]

#: Depth below the height map's top [m] past which grounding asks the mesh how deep a
#: foot point really is (:func:`ground_reference`).
_DEEP_INSIDE = 0.03


#: Rounds of tilt correction and contact estimation when the labels are estimated
#: (``Config.tilt_correction``): the second round's labels see the corrected feet.
TILT_ROUNDS = 2


def _fill_missing(
    poses: np.ndarray, pelvis: np.ndarray, missing: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Interpolate missing frames: pelvis linearly, rotations by normalised quaternion lerp."""
    if not missing.any():
        return poses, pelvis
    from scipy.spatial.transform import Rotation, Slerp

    t = np.arange(len(missing))
    good = np.flatnonzero(~missing)
    pel = pelvis.copy()
    for c in range(3):
        pel[:, c] = np.interp(t, good, pelvis[good, c])
    out = poses.copy()
    tq = np.clip(t, good[0], good[-1])  # hold the ends
    for j in range(poses.shape[1]):
        if len(good) == 1:
            out[:, j] = poses[good[0], j]
            continue
        slerp = Slerp(good, Rotation.from_rotvec(poses[good, j]))
        out[missing, j] = slerp(tq[missing]).as_rotvec()
    return out, pel


def fill_missing(motion: Motion) -> Motion:
    """The motion with its missing frames (NaN pose or pelvis) interpolated.

    The pelvis and ``joints`` linearly, the rotations by normalised quaternion lerp,
    the ends held: what :func:`physdyn.refine` tracks through a gap. For the steps that need
    every frame (a floor fit, a plant's speed); :func:`physdyn.refine` itself takes the
    motion with its gaps, to flag them (``REFERENCE_FILLED``). A :class:`Motion`
    has at least one frame that is not missing.
    """
    missing = motion.missing
    if not missing.any():
        return motion
    poses, pelvis = _fill_missing(motion.poses, motion.pelvis, missing)
    joints = motion.joints
    if joints is not None:
        t, good = np.arange(len(missing)), np.flatnonzero(~missing)
        flat = joints.reshape(len(missing), -1)
        filled = np.stack([np.interp(t, good, flat[good, c]) for c in range(flat.shape[1])], 1)
        joints = filled.reshape(joints.shape)
    return replace(motion, poses=poses, pelvis=pelvis, joints=joints)


def reference_motion(
    motion: Motion, body: Humanoid, smoothing: float = 0.0, root_smoothing: float | None = None
) -> dict[str, np.ndarray]:
    """The reference of a motion on a body.

    Args:
        motion: The kinematic reference.
        body: The humanoid.
        root_smoothing: Gaussian standard deviation [frames] of the root
            supervision targets (default: ``smoothing``).
        smoothing: Gaussian standard deviation [frames] applied to the velocities
            (0 = none). Each v[t] lives in the tangent space at q[t]; neighbours'
            spaces differ by one frame's motion, which is negligible at this width.

    Returns:
        ``q`` (T, 99), ``v`` (T, 75) (backward Lie differences), ``points`` (T, 28, 3)
        world positions of :attr:`Humanoid.point_names`, ``point_vel`` (T, 28, 3)
        backward differences [m/s], ``root`` (T, 3) the pelvis targets of root
        supervision (smoothed like the velocities: supervision is against drift,
        not frame-to-frame jitter), ``missing`` (T,) bool.
    """
    q, missing = _reference_q(motion, body)
    return _reference_of(q, missing, body, motion.fps, smoothing, root_smoothing)


def _reference_q(motion: Motion, body: Humanoid) -> tuple[np.ndarray, np.ndarray]:
    """(T, 99) configurations of the motion (missing frames filled) and (T,) missing."""
    poses, pelvis = _fill_missing(motion.poses, motion.pelvis, motion.missing)
    return body.q_from_smpl(poses, pelvis), motion.missing


def _reference_of(
    q: np.ndarray,
    missing: np.ndarray,
    body: Humanoid,
    fps: float,
    smoothing: float,
    root_smoothing: float | None,
) -> dict[str, np.ndarray]:
    """:func:`reference_motion` of configurations q (T, 99)."""
    v = body.velocities(q, fps)
    points = body.point_positions(q)
    pv = np.zeros_like(points)
    if len(q) > 1:
        pv[1:] = (points[1:] - points[:-1]) * fps
        pv[0] = pv[1]
    from scipy.ndimage import gaussian_filter1d

    root = q[:, :3].copy()
    root_sigma = smoothing if root_smoothing is None else root_smoothing
    if len(q) > 1:
        if smoothing > 0:
            v = gaussian_filter1d(v, smoothing, axis=0, mode="nearest")
            pv = gaussian_filter1d(pv, smoothing, axis=0, mode="nearest")
        if root_sigma > 0:
            root = _smooth_path(root, root_sigma)
    return {"q": q, "v": v, "points": points, "point_vel": pv, "root": root, "missing": missing}


def _smooth_path(x: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian-smoothed positions (T, 3) that keep their velocity at the two ends.

    Padding by point reflection about the end (``2 x_0 - x_k``) extends a straight path
    straight; repeating the end value (``mode="nearest"``) would slow the smoothed path
    to a stop over the last few frames, which the root supervision then buys with a
    root residual spike (661 N three frames from the end of a walk, against 75 N).
    """
    from scipy.ndimage import gaussian_filter1d

    n = min(len(x) - 1, int(4.0 * sigma + 0.5))
    head, tail = 2.0 * x[0] - x[n:0:-1], 2.0 * x[-1] - x[-2 : -n - 2 : -1]
    return gaussian_filter1d(np.concatenate([head, x, tail]), sigma, axis=0, mode="nearest")[
        n : n + len(x)
    ]


def root_lookahead(root: np.ndarray) -> np.ndarray:
    """Pelvis targets (T, 3) followed by two frames extrapolated at the last velocity.

    Root supervision at frame t looks at r_{t+1} and r_{t+2}. Clamping them to the
    last frame asked the body to stop dead at the end of every sequence (a 2.3
    body-weight root residual spike on the demo's last frame); the extrapolation
    keeps the last velocity instead.

    Returns:
        (T + 2, 3): ``out[t + 1]``, ``out[t + 2]`` are the targets of frame t [m].
    """
    root = np.asarray(root, dtype=np.float64)
    step = root[-1] - root[-2] if len(root) > 1 else np.zeros(3)
    return np.concatenate([root, [root[-1] + step, root[-1] + 2.0 * step]])


def ground_reference(
    ref: dict[str, np.ndarray],
    scene: Scene,
    fps: float,
    sigma: float = 1.0,
    beside_depth: float | None = None,
) -> dict[str, np.ndarray]:
    """The reference with its root targets raised where its feet are inside the scene.

    A monocular estimate sinks into the floor by centimetres. Soft root
    supervision towards a sunk pelvis pulls the body down while the floor holds
    it up. On the accuracy benchmark (30 fps, 3 seeds) grounding took MPJPE from
    115 to 111.1 mm, PA-MPJPE from 53.3 to 52.1 and W-MPJPE from 176 to 162.2
    (foot sliding from 6.48 to 7.4 mm). The lift is the
    depth of the lowest foot point below the surface, ``max(0, -min_k c_k(t))``
    with ``c_k = y_k - h(x_k, z_k)``, smoothed by a Gaussian of ``sigma`` [s]
    (``Config.ground_smoothing``: the depth is mostly the estimate's leg-pose
    error, which a slow lift keeps out of the root's height);
    it is never negative (a reference above the floor may be jumping). A point
    more than :data:`_DEEP_INSIDE` below the top is as deep as the mesh says
    (``max(c_k, sd_k)``, the signed distance): a foot 2 cm inside a stair's side is
    2 cm inside, not the 40 cm below its top that the height map sees. On the
    accuracy benchmark's stairs, where a monocular estimate's foot strays into the
    stairs beside the path, the height map's depth had lifted the walk's pelvis by
    up to 9.7 cm over two seconds, and this took RTE from 1.088 to 1.056 % on 10
    seeds (1.092 to 1.057 in the room; the input's: 1.069) and, on the 3 seeds of
    RESULTS.md, from 1.229 to 1.197 % with W-MPJPE 160.4 -> 153.0 and PA-MPJPE
    52.73 -> 52.82.

    Args:
        ref: The output of :func:`reference_motion`.
        scene: The scene.
        fps: Frame rate of the reference [1/s].
        sigma: Smoothing of the lift [s].
        beside_depth: A point this far below a top [m], nearer a side of the solid,
            is beside it, not sunk: its clearance is measured out through that side
            (:meth:`physdyn.scene.Scene.clearance`, ``Config.beside_depth``).

    Returns:
        A copy of ``ref`` with ``root`` (T, 3) raised along y [m].
    """
    from scipy.ndimage import gaussian_filter1d

    feet = ref["points"][:, 24:]
    clearance = scene.clearance(feet, beside_depth=beside_depth, exact=False)  # (T, 4)
    deep = clearance < -_DEEP_INSIDE
    if deep.any() and not scene.is_flat:
        # A point deep below the top near a solid's side is that far inside, not
        # the rise: the way out is sideways (the wall rows take it there).
        clearance[deep] = np.maximum(clearance[deep], scene.signed_distance(feet[deep]))
    lift = np.maximum(-clearance.min(axis=1), 0.0)
    if len(lift) > 1 and sigma > 0:
        lift = gaussian_filter1d(lift, sigma * fps, mode="nearest")
    root = ref["root"].copy()
    root[:, 1] += lift
    return {**ref, "root": root}


def tracked_reference(
    motion: Motion,
    body: Humanoid,
    scene: Scene | None,
    cfg: Config,
    contacts: np.ndarray | None = None,
) -> tuple[dict[str, np.ndarray], Scene]:
    """Everything :func:`physdyn.refine` tracks, per frame, and the scene it refines on.

    :func:`reference_motion` (smoothed as ``cfg`` says), tilted about its pelvis
    onto its labelled foot points (:func:`physdyn.tilt.correct_tilt`, when
    ``cfg.tilt_correction``), its planted feet locked
    (:func:`physdyn.foot_lock.lock_feet`, a share ``cfg.foot_lock`` of their drift
    taken out, on the labels below), grounded on the scene
    (:func:`ground_reference`, when ``cfg.ground_reference``), plus

    * ``ahead`` (T + 2, 3): the root targets looked past the end (:func:`root_lookahead`);
    * ``labels`` (T, 4): ``contacts``, else the motion's own, else estimated from the
      reference's foot points (:func:`physdyn.contacts.estimate_contacts`; with
      ``cfg.tilt_correction`` estimated again on the tilted body, ``TILT_ROUNDS``
      times);
    * ``contact`` (T, 4) bool: labels >= ``cfg.contact_threshold``;
    * ``approach`` (T, 4) bool: in contact now or within ``cfg.touch_lead`` seconds.

    The scene is ``scene`` (None: the floor y = 0), or with ``cfg.use_scene`` off a
    floor at the reference's lowest foot point.

    Raises:
        InputError: Labels of the wrong shape.
    """
    from physdyn.contacts import estimate_contacts
    from physdyn.foot_lock import lock_feet
    from physdyn.tilt import correct_tilt

    fps = motion.fps
    q, missing = _reference_q(motion, body)
    foot_ref = body.foot_positions(q)
    if scene is None:
        scene = Scene.flat()
    if not cfg.use_scene:
        scene = Scene.flat(height=float(np.min(foot_ref[..., 1])))
    labels = motion.contacts if contacts is None else contacts
    estimated = labels is None
    beside = cfg.beside_depth
    if estimated:
        labels = estimate_contacts(foot_ref, fps, scene, beside_depth=beside)
    labels = checked_labels(labels, motion.n_frames, of=motion.source or "the motion")
    if cfg.tilt_correction:
        q_est = q
        for _ in range(TILT_ROUNDS if estimated else 1):
            on = labels >= cfg.contact_threshold
            q = correct_tilt(q_est, on, body, scene, fps, beside_depth=beside)
            if estimated:  # the corrected body's feet, labelled again
                labels = estimate_contacts(body.foot_positions(q), fps, scene, beside_depth=beside)
    in_contact = labels >= cfg.contact_threshold
    if cfg.foot_lock > 0:
        q = lock_feet(q, in_contact, body, fps, share=cfg.foot_lock)
    ref = _reference_of(q, missing, body, fps, cfg.velocity_smoothing, cfg.root_smoothing)
    if cfg.ground_reference:
        ref = ground_reference(ref, scene, fps, cfg.ground_smoothing, beside)
    if cfg.swing_clearance and not scene.is_flat:
        from physdyn.swing import clear_tops

        offset = ref["root"] - ref["q"][:, :3]  # smoothing and grounding, as tracked
        q_clear = clear_tops(ref["q"], in_contact, body, scene, fps, offset)
        if not np.array_equal(q_clear, ref["q"]):
            root = ref["root"]
            ref = _reference_of(
                q_clear, missing, body, fps, cfg.velocity_smoothing, cfg.root_smoothing
            )
            ref["root"] = root
    approach = in_contact.copy()
    for k in range(1, round(cfg.touch_lead * fps) + 1):  # labelled within the lead time
        approach[:-k] |= in_contact[k:]
    ahead = root_lookahead(ref["root"])
    return {
        **ref,
        "ahead": ahead,
        "labels": labels,
        "contact": in_contact,
        "approach": approach,
    }, scene


def frame_reference(
    ref: dict[str, np.ndarray], t: int, anchor: np.ndarray | None = None
) -> FrameReference:
    """Frame t of a :func:`tracked_reference` as the QP reads it.

    ``anchor`` (4, 3) [m]: where the foot points were planted, the previous frame's
    :attr:`physdyn.qp.FrameProblem.anchors` (None: none).
    """
    return FrameReference(
        q=ref["q"][t],
        v=ref["v"][t],
        joints=ref["points"][t, :24],
        joint_vel=ref["point_vel"][t, :24],
        root_next=ref["ahead"][t + 1],
        root_next2=ref["ahead"][t + 2],
        contact=ref["contact"][t],
        approach=ref["approach"][t],
        anchor=anchor,
    )


def checked_labels(
    labels: Any, n_frames: int, source: str = "contacts", of: str = "the motion"
) -> np.ndarray:
    """(T, 4) float contact labels in [0, 1], one row per frame of ``of`` (T = ``n_frames``).

    Raises:
        InputError: Naming ``source`` (the label file), the shape or the first value
            that is not a number in [0, 1].
    """
    try:
        labels = np.asarray(labels, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(source, "contacts", "numbers in [0, 1]", repr(exc)) from None
    T = int(n_frames)
    if labels.shape != (T, N_CONTACT):
        raise InputError(
            source,
            "contacts",
            f"an array of shape ({T}, 4), one row per frame of {of}",
            f"{labels.shape}",
        )
    check_unit_range(
        labels, "contacts", source, "values in [0, 1] (left_heel, left_toe, right_heel, right_toe)"
    )
    return labels
