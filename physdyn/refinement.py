"""The sequence loop: reference -> per-frame QP -> semi-implicit Euler on the Lie group.

``refine(motion, body, scene, config)`` returns a :class:`RefinedMotion`.

Per frame t (state (q, v), reference at t and the root at t + 1):

1. one dynamics pass (:class:`physdyn.Dynamics`) and one scene lookup for the 28 points
   (:class:`physdyn.scene_query.SceneQuery`);
2. the QP (:class:`physdyn.qp.FrameQP`) gives the acceleration a and the contact forces;
3. ``v <- v + dt a``, ``q <- integrate(q, dt v)`` (semi-implicit Euler on the Lie group).

Failure policy: a QP that is infeasible or hits its iteration limit is solved
again without the no-sliding rows, then without any inequality rows (then, for
the paper's hard root supervision, without the root equality); if it still
fails, the next state is the reference's, placed out of the scene (raised off
what it stands in, moved out of a wall a foot is inside), and the frame's status
says so. Frames whose reference is NaN (estimator dropouts) are
filled by interpolation between their valid neighbours (``REFERENCE_FILLED``
flag). The loop never raises on a frame and never emits NaN.
"""

from __future__ import annotations

import json
import os
import time
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pinocchio as pin
from threadpoolctl import threadpool_limits

from physdyn.body import Humanoid
from physdyn.config import Config
from physdyn.errors import InputError, check_unit_range
from physdyn.io import atomic_savez
from physdyn.motion import Motion
from physdyn.progress import progress_bar
from physdyn.qp import N_CONTACT, FrameProblem, FrameQP, FrameReference, QPStatus, Surface
from physdyn.scene import WALKABLE_NORMAL, Scene
from physdyn.scene_query import SceneQuery

__all__ = [
    "BODY_KEYS",
    "MAX_RESET_SHARE",
    "REFERENCE_FILLED",
    "WALKABLE_NORMAL",
    "RefineWarning",
    "RefinedMotion",
    "checked_labels",
    "reference_motion",
    "refine",
    "result_body",
    "subject_body",
    "walkable",
]


#: Flag OR-ed into a frame's status when its reference was missing and interpolated.
REFERENCE_FILLED = 16

#: Depth below the height map's top [m] past which grounding asks the mesh how deep a
#: foot point really is (:func:`ground_reference`).
_DEEP_INSIDE = 0.03
#: Solves of a frame after its first for the sides its answers step into
#: (:meth:`SceneQuery.sides_entered`): a re-solve that stops one toe at a side can
#: send the other into a box (the zero-lag PHALP climb: 25 cm across, 107 mm in).
_SIDE_ROUNDS = 3

#: Rounds of tilt correction and contact estimation when the labels are estimated
#: (``Config.tilt_correction``): the second round's labels see the corrected feet.
TILT_ROUNDS = 2

#: Keys of a result file that describe the body it was refined on.
BODY_KEYS = ("body_rest_joints", "body_scale", "mass", "gender")
#: The trailing shape of each per-frame array of a result file (None: any one axis).
_FRAME_SHAPES: dict[str, tuple[int, ...] | None] = {
    "q": None,
    "v": None,
    "poses": (24, 3),
    "pelvis": (3,),
    "joints": (24, 3),
    "contact_forces": (4, 3),
    "contact_labels": (4,),
    "tau": None,
    "status": (),
    "solve_time": (),
}
#: The per-frame arrays every result file holds (``iterations`` and ``kkt_solves``,
#: added later, are optional on reading).
FRAME_ARRAYS = tuple(_FRAME_SHAPES)


def result_body(data: Any, mass: float | None = None) -> Humanoid | None:
    """The body a result file was refined on, or None if ``data`` lacks :data:`BODY_KEYS`.

    Args:
        data: A mapping or an open ``.npz`` with the result-file keys.
        mass: Replace the stored mass [kg].
    """
    keys = data.files if hasattr(data, "files") else data
    if not all(k in keys for k in BODY_KEYS):
        return None
    return Humanoid.from_rest_joints(
        data["body_rest_joints"],
        float(data["body_scale"]),
        float(data["mass"]) if mass is None else mass,
        str(data["gender"]),
    )


def subject_body(
    motion: Motion, mass: float | None = None, height: float | None = None
) -> Humanoid:
    """The body of the subject of a motion: what :func:`refine` uses when given none.

    In order: ``height`` [m] if given; else bone lengths from ``motion.joints``
    when they are all finite; else ``motion.height``; else the SMPL neutral
    skeleton. The mass is ``mass``, else ``motion.mass``, else 70 kg.
    """
    mass = mass if mass is not None else (motion.mass or 70.0)
    if height is not None:
        return Humanoid.from_height(height, mass=mass)
    if motion.joints is not None and np.isfinite(motion.joints).all():
        return Humanoid.from_joints(motion.joints, mass=mass, source=motion.source)
    if motion.height:
        return Humanoid.from_height(motion.height, mass=mass)
    return Humanoid.default(mass=mass)


@dataclass(frozen=True, eq=False)
class RefinedMotion:
    """The physically refined motion (DESIGN.md §6).

    Attributes:
        q: (T, 99) configurations (Pinocchio layout, see :class:`physdyn.Humanoid`).
        v: (T, 75) generalised velocities (free-flyer part in the base frame).
        poses: (T, 24, 3) SMPL axis-angle [rad], joint 0 global.
        pelvis: (T, 3) world pelvis position [m].
        joints: (T, 24, 3) world SMPL joint positions [m].
        contact_forces: (T, 4, 3) ground reaction forces at left_heel, left_toe,
            right_heel, right_toe, world frame [N].
        contact_labels: (T, 4) the labels used, in [0, 1].
        tau: (T, 75) generalised forces; tau[:, :6] is the root residual
            ("virtual force", base frame) [N, N m], the rest joint torques [N m].
        status: (T,) int: :class:`physdyn.qp.QPStatus` code, plus
            :data:`REFERENCE_FILLED` where the reference was interpolated.
        iterations: (T,) ProxSuite iterations (0 where the hot start solved the frame).
        solve_time: (T,) QP wall time per frame [s].
        kkt_solves: (T,) KKT solves of the accepted active-set hot start
            (:mod:`physdyn.active_set`); 0 where ProxSuite solved the frame.
        fps: Frame rate [1/s].
        config: The configuration used.
        timings: Total wall time per stage [s]: reference (:func:`tracked_reference`:
            smoothing, labels, tilt correction, foot locking, grounding), then per
            frame dynamics,
            assembly, solve, integration.
        body: The humanoid the motion was refined on.
        scene: The scene given to :func:`refine` (the floor y = 0 when none
            was), also with ``Config.use_scene`` off, where the optimizer
            ignores it: the world the motion is in. Saved with the result;
            ``physdyn view`` and ``physdyn eval`` use it when given no
            ``--scene``. None for a result file written before 2026-12-18.
        input_frame: (4, 4) rigid transform ``[[R, t], [0, 1]]`` from this result's
            world to the frame of the file it was refined from, ``p_in = R p + t``,
            when ``physdyn refine`` moved the motion first (``--scene auto`` levels
            it on its fitted floor, ``--scene floor`` shifts it); None: the same frame.
            :meth:`to_motion` with ``frame="input"`` applies it (to overlay the
            result on the video of a camera-frame track, or score it against ground
            truth in the file's frame).
    """

    q: np.ndarray
    v: np.ndarray
    poses: np.ndarray
    pelvis: np.ndarray
    joints: np.ndarray
    contact_forces: np.ndarray
    contact_labels: np.ndarray
    tau: np.ndarray
    status: np.ndarray
    iterations: np.ndarray
    solve_time: np.ndarray
    kkt_solves: np.ndarray
    fps: float
    config: Config
    body: Humanoid
    timings: dict[str, float] = field(default_factory=dict)
    scene: Scene | None = None
    input_frame: np.ndarray | None = None

    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return int(self.q.shape[0])

    @property
    def reset_share(self) -> float:
        """Share of the frames whose state diverged and was reset to the reference."""
        return float(np.mean((self.status & 15) == QPStatus.RESET_DIVERGED))

    def physics(self, scene: Scene | None = None) -> dict[str, float]:
        """:func:`physdyn.metrics.physics_diagnostics` of this motion on ``scene``.

        The foot points are the body's own sole points; their clearances come from
        ``scene`` (None: the scene it was refined on, else the floor y = 0), the
        mass from the body and the friction coefficient from the configuration.
        The friction cone of a pushing point is around the normal of the surface
        it touches as the QP models it (:class:`SceneQuery`, without its look
        ahead): the height map's, but the mesh's over a height map's steep cell
        (a riser's edge, where the bilinear cell's tilted normal is no surface:
        it flagged vertical forces there) or beside a wall.

        Returns:
            The diagnostics dict, ``force_above_1cm`` included.
        """
        from physdyn.metrics import physics_diagnostics

        if scene is None:
            scene = Scene.flat() if self.scene is None else self.scene
        points = self.body.point_positions(self.q)
        feet = points[:, 24:]
        normals = scene.normal(feet[..., 0], feet[..., 2])
        if not scene.is_flat:
            query = SceneQuery(scene, np.zeros(len(self.body.point_names)))
            for t in np.flatnonzero(np.any(self.contact_forces != 0.0, axis=(1, 2))):
                measured = query._measure(points[t], feet_only=True)[2][:N_CONTACT]
                known = np.linalg.norm(measured, axis=1) > 0.5  # none deep inside a solid
                normals[t, known] = measured[known]
        return physics_diagnostics(
            self.contact_forces,
            self.tau,
            normals=normals,
            mass=self.body.total_mass,
            mu=self.config.mu,
            clearance=scene.clearance(feet),
        )

    def to_motion(self, frame: Literal["result", "input"] = "result") -> Motion:
        """The refined motion as a :class:`physdyn.Motion` (labels, joints, height, mass).

        Args:
            frame: ``"result"``: in the world it was refined in (the scene's);
                ``"input"``: moved back by :attr:`input_frame` into the frame of the
                file it came from (the same when :attr:`input_frame` is None).
        """
        if frame not in ("result", "input"):
            raise InputError("to_motion", "frame", "'result' or 'input'", repr(frame))
        motion = Motion(
            poses=self.poses,
            pelvis=self.pelvis,
            fps=self.fps,
            contacts=self.contact_labels,
            joints=self.joints,
            height=self.body.height,
            mass=self.body.mass,  # refined again, it is the same subject
            source="refined",
        )
        if frame == "input" and self.input_frame is not None:
            from physdyn.frontend import transform_motion

            motion = replace(
                transform_motion(motion, self.input_frame), source="refined, input frame"
            )
        return motion

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the result file of DESIGN.md §9 (``.npz``), atomically."""
        return atomic_savez(
            path,
            fps=np.asarray(self.fps),
            poses=self.poses,
            pelvis=self.pelvis,
            joints=self.joints,
            q=self.q,
            v=self.v,
            contact_forces=self.contact_forces,
            contact_labels=self.contact_labels,
            contacts=self.contact_labels,
            tau=self.tau,
            status=self.status,
            iterations=self.iterations,
            solve_time=self.solve_time,
            kkt_solves=self.kkt_solves,
            config=np.asarray(self.config.to_json()),
            timings=np.asarray(json.dumps(self.timings)),
            body_rest_joints=self.body.skeleton.rest_joints,
            body_scale=np.asarray(self.body.skeleton.scale),
            mass=np.asarray(self.body.mass),
            gender=np.asarray(self.body.gender),
            height=np.asarray(self.body.height),
            **({} if self.scene is None else self.scene.to_arrays()),
            **({} if self.input_frame is None else {"input_frame": self.input_frame}),
        )

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> RefinedMotion:
        """Read a result file written by :meth:`save`.

        Raises:
            InputError: For a missing file or a missing key.
        """
        from physdyn.io import load_npz

        path = Path(path)
        data = load_npz(path, "a physdyn result .npz (physdyn refine --out)")
        keys = (*FRAME_ARRAYS, "fps", "config", *BODY_KEYS)
        for k in keys:
            if k not in data:
                raise InputError(
                    str(path),
                    k,
                    "a physdyn result file (physdyn refine --out)",
                    f"keys {sorted(data)}",
                )
        arrays = {k: data[k] for k in keys}
        T = len(np.atleast_1d(arrays["q"]))
        for k, tail in _FRAME_SHAPES.items():
            shape = np.shape(arrays[k])
            if shape[:1] != (T,) or (shape[1:] != tail if tail is not None else len(shape) != 2):
                want = f"({T}, {', '.join(map(str, tail))})" if tail else f"({T}, N)"
                raise InputError(
                    str(path), k, f"an array of shape {want} (one row per frame of q)", f"{shape}"
                )
        iters = data.get("iterations", np.zeros(len(arrays["q"]), int))
        kkt = data.get("kkt_solves", np.zeros_like(iters))
        timings = json.loads(str(data["timings"])) if "timings" in data else {}
        scene = Scene.from_arrays(data, str(path))
        return cls(
            q=arrays["q"],
            v=arrays["v"],
            poses=arrays["poses"],
            pelvis=arrays["pelvis"],
            joints=arrays["joints"],
            contact_forces=arrays["contact_forces"],
            contact_labels=arrays["contact_labels"],
            tau=arrays["tau"],
            status=arrays["status"],
            iterations=iters,
            solve_time=arrays["solve_time"],
            kkt_solves=kkt,
            fps=float(arrays["fps"]),
            config=Config.from_json(str(arrays["config"]), str(path)),
            timings=timings,
            body=result_body(arrays),
            scene=scene,
            input_frame=_input_frame(data.get("input_frame"), str(path)),
        )


def _input_frame(value: np.ndarray | None, source: str) -> np.ndarray | None:
    """A result file's ``input_frame``: None, or a (4, 4) rigid transform."""
    if value is None:
        return None
    T = np.asarray(value, dtype=np.float64)
    expected = "a (4, 4) rigid transform"
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise InputError(source, "input_frame", expected, f"shape {T.shape}, or NaN/inf")
    err = float(np.abs(T[:3, :3].T @ T[:3, :3] - np.eye(3)).max())
    if err > 1e-6:
        raise InputError(source, "input_frame", expected, f"a rotation block off by {err:.3g}")
    return T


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
    the ends held: what :func:`refine` tracks through a gap. For the steps that need
    every frame (a floor fit, a plant's speed); :func:`refine` itself takes the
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
        joints = np.stack([np.interp(t, good, flat[good, c]) for c in range(flat.shape[1])], 1)
        joints = joints.reshape(motion.joints.shape)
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
    """Everything :func:`refine` tracks, per frame, and the scene it refines on.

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


def walkable(ref: FrameReference, surf: Surface) -> FrameReference:
    """The frame's reference with its contact labels cleared where no foot can stand.

    A foot point stands on surface that is at most 45 deg from level
    (:data:`WALKABLE_NORMAL`); beside a riser or a box it touches a wall, where a
    labelled point would push sideways and hold still on the wall. Only its push,
    no-sliding and touchdown go; its non-penetration row stays.
    """
    steep = surf.normal[:N_CONTACT, 1] < WALKABLE_NORMAL
    if not steep.any():
        return ref
    approach = None if ref.approach is None else ref.approach & ~steep
    return replace(ref, contact=ref.contact & ~steep, approach=approach)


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


def carried_anchors(problem: FrameProblem, status: int) -> np.ndarray | None:
    """The anchors frame t passes to frame t + 1 (its ``FrameReference.anchor``).

    A frame solved with every row (``status & 15 == QPStatus.SOLVED``; a frame whose
    reference was filled counts) passes its :attr:`physdyn.qp.FrameProblem.anchors`.
    After a relaxed, failed or reset frame the feet moved as no no-sliding row held
    them, so the next frame plants them again where they are (None). A result's saved
    ``status`` is all it takes: replays of a run rebuild its QPs with this rule.
    """
    return problem.anchors if status & 15 == QPStatus.SOLVED else None


#: Above this share of frames reset to the reference (``QPStatus.RESET_DIVERGED``),
#: :func:`refine` warns (:class:`RefineWarning`) that the result is mostly the reference.
MAX_RESET_SHARE = 0.1


#: Below this mean share of the body weight carried by the feet, :func:`refine` warns
#: that the root residual holds the body up (the scene misses the support under it).
MIN_WEIGHT_SHARE = 0.5


class RefineWarning(UserWarning):
    """A result that is probably not what was wanted (most frames reset, an unsupported body)."""


def refine(
    motion: Motion,
    body: Humanoid | None = None,
    scene: Scene | str | None = None,
    config: Config | str | None = None,
    contacts: np.ndarray | None = None,
    progress: bool | None = None,
    dump_failures: str | os.PathLike[str] | None = None,
) -> RefinedMotion:
    """Refine a world-frame kinematic motion into a physically plausible one.

    Args:
        motion: The reference (world frame, y up). NaN frames are filled.
        body: The subject; default fitted from ``motion.joints`` when given, else
            from ``motion.height`` / ``motion.mass``, else :meth:`Humanoid.default`.
        scene: The scene, or a word of :meth:`Scene.from_spec` (``"flat"``,
            ``"stairs"``, a mesh path); default a flat floor at y = 0.
        config: Weights and switches, or a preset's name (``"paper"``); default
            :meth:`Config.default`.
        contacts: (T, 4) labels in [0, 1] (left_heel, left_toe, right_heel,
            right_toe); default ``motion.contacts``, else estimated from the
            reference with :func:`physdyn.contacts.estimate_contacts`.
        progress: Show a progress bar (default: when stderr is a terminal).
        dump_failures: Folder where the QP of every frame that needed the fallback
            is saved as ``frame_XXXXX.npz``.

    Returns:
        The :class:`RefinedMotion`, at the input's frame rate. Inputs slower than
        ``config.min_fps`` are refined at an integer multiple of their rate (the
        reference interpolated between frames) and returned at their own frames;
        a frame's status is the worst of the sub-steps that lead to it.

    Raises:
        InputError: Arguments of the wrong kind, labels of the wrong shape or range;
            nothing else (frames never raise).
    """
    for name, value, kind, expected in (
        ("motion", motion, Motion, "a physdyn.Motion (physdyn.formats.read(path) reads a file)"),
        ("body", body, Humanoid, "a physdyn.Humanoid or None"),
        ("scene", scene, Scene | str, "a physdyn.Scene, a word such as 'stairs' or None"),
        ("config", config, Config | str, "a physdyn.Config, a preset's name or None"),
    ):
        if not (isinstance(value, kind) or (value is None and name != "motion")):
            raise InputError("refine", name, expected, f"a {type(value).__name__}")
    cfg = Config.preset(config) if isinstance(config, str) else config or Config.default()
    if isinstance(scene, str):
        scene = Scene.from_spec(scene)
    k = substeps(motion.fps, cfg)
    if k > 1 and motion.n_frames > 1:
        result = _refine_upsampled(motion, k, body, scene, cfg, contacts, progress, dump_failures)
    else:
        result = _refine(motion, body, scene, cfg, contacts, progress, dump_failures)
    if result.reset_share > MAX_RESET_SHARE:
        warnings.warn(
            RefineWarning(
                f"{result.reset_share:.0%} of the frames of {motion.source or 'the motion'} "
                "diverged from the reference and were reset to it: the result is mostly the "
                "reference. The "
                f"scene ({result.scene.name if result.scene else 'flat'}) is probably not "
                "where the motion is (frontend.auto_scene fits a floor to the feet)"
            ),
            stacklevel=2,
        )
    # The feet's share, as physics() reports it, over the frames the QP solved (a frame
    # that fell back to the reference has no forces: its status says why).
    solved = (result.status & 15) < QPStatus.FALLBACK_REFERENCE
    weight = result.body.total_mass * 9.81
    up = result.contact_forces[solved, :, 1].sum(axis=-1)
    share = float(np.mean(up)) / weight if solved.any() else 1.0
    if share < MIN_WEIGHT_SHARE:
        warnings.warn(
            RefineWarning(
                f"the feet of {motion.source or 'the motion'} carry {share:.0%} of the body "
                "weight on average, the root residual the rest: the scene probably misses "
                f"the support under the feet ({result.scene.name if result.scene else 'flat'}; "
                "frontend.auto_scene fits a floor to the feet)"
            ),
            stacklevel=2,
        )
    return result


def substeps(fps: float, config: Config | None = None) -> int:
    """Steps :func:`refine`'s loop takes per frame of a motion at ``fps`` [1/s].

    1 at ``config.min_fps`` or faster; below it the smallest k with ``k fps >=
    min_fps`` (a 30 fps track is refined at 60 Hz).
    """
    low = (config or Config.default()).min_fps
    return int(np.ceil(low / fps - 1e-9)) if 0 < fps < low else 1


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


def _refine_upsampled(
    motion: Motion,
    k: int,
    body: Humanoid | None,
    scene: Scene | None,
    cfg: Config,
    contacts: np.ndarray | None,
    progress: bool | None,
    dump_failures: str | os.PathLike[str] | None,
) -> RefinedMotion:
    """Refine at k times the input rate and keep every k-th frame (the input's frames)."""
    T = motion.n_frames
    if contacts is not None:
        contacts = np.repeat(
            checked_labels(contacts, motion.n_frames, of=motion.source or "the motion"), k, axis=0
        )[: (T - 1) * k + 1]
    missing = motion.missing
    filled = motion
    if missing.any():
        poses, pelvis = _fill_missing(motion.poses, motion.pelvis, missing)
        filled = replace(motion, poses=poses, pelvis=pelvis, joints=None)
    fine = filled.resample(motion.fps * k)
    r = _refine(fine, body, scene, cfg, contacts, progress, dump_failures)
    keep = np.arange(T) * k
    status = r.status[keep].copy()
    status[missing] |= REFERENCE_FILLED
    # A frame is as good as the worst of the substeps that lead to it.
    sub = np.maximum.reduceat(r.status & 15, np.minimum(keep, len(r.status) - 1))
    status = (status & ~15) | np.maximum(status & 15, sub)
    iters = np.add.reduceat(r.iterations, keep)
    solve_time = np.add.reduceat(r.solve_time, keep)
    kkt = np.add.reduceat(r.kkt_solves, keep)
    return RefinedMotion(
        q=r.q[keep],
        v=r.v[keep],
        poses=r.poses[keep],
        pelvis=r.pelvis[keep],
        joints=r.joints[keep],
        contact_forces=r.contact_forces[keep],
        contact_labels=r.contact_labels[keep],
        tau=r.tau[keep],
        status=status,
        iterations=iters,
        solve_time=solve_time,
        kkt_solves=kkt,
        fps=motion.fps,
        config=cfg,
        body=r.body,
        timings=r.timings,
        scene=r.scene,
    )


def _stepped(
    model: pin.Model, q: np.ndarray, v: np.ndarray, dt: float, sol: Any
) -> tuple[np.ndarray, np.ndarray] | None:
    """The semi-implicit step ``v' = v + dt a``, ``q' = q (+) dt v'`` of a QP answer.

    None when there is no answer or any of the step, the forces or the torques is not
    finite (NaN and inf propagate into a sum: one test for the whole answer).
    """
    if sol is None:
        return None
    v_new = v + dt * sol.a
    q_new = pin.integrate(model, q, dt * v_new)
    if np.isfinite(q_new.sum() + v_new.sum() + sol.forces.sum() + sol.tau.sum()):
        return q_new, v_new
    return None


def _refine(
    motion: Motion,
    body: Humanoid | None,
    scene: Scene | None,
    cfg: Config,
    contacts: np.ndarray | None,
    progress: bool | None,
    dump_failures: str | os.PathLike[str] | None,
) -> RefinedMotion:
    """The loop at the motion's own rate."""
    T, fps, dt = motion.n_frames, motion.fps, motion.dt
    if body is None:
        body = subject_body(motion)
    world = Scene.flat() if scene is None else scene  # what the result is scored on
    c0 = time.perf_counter()
    ref, scene = tracked_reference(motion, body, world, cfg, contacts)
    reference_time = time.perf_counter() - c0
    labels = ref["labels"]

    model = body.model
    dyn = body.dynamics()
    rot = np.concatenate([[3, 4, 5], np.arange(6, model.nv)])
    qp = FrameQP(model, cfg, dt, body.joint_radius, rot)
    query = SceneQuery(scene, qp.radius)
    look_ahead = not scene.is_flat  # a flat floor has no walls to look ahead for
    dump = Path(dump_failures) if dump_failures is not None else None

    q_out = np.empty((T, model.nq))
    v_out = np.empty((T, model.nv))
    forces = np.zeros((T, N_CONTACT, 3))
    tau = np.zeros((T, model.nv))
    status = np.zeros(T, dtype=np.int64)
    iters = np.zeros(T, dtype=np.int64)
    solve_time = np.zeros(T)
    kkt = np.zeros(T, dtype=np.int64)
    timings = {
        "reference": reference_time,
        "dynamics": 0.0,
        "assembly": 0.0,
        "solve": 0.0,
        "integration": 0.0,
    }

    q = query.place(body, ref["q"][0], cfg.lift_margin)
    v = ref["v"][0].copy()
    anchor: np.ndarray | None = None  # where the planted foot points were planted
    bar = progress_bar(T, "refine", "frame", progress)
    # The per-frame matrices are tiny: a threaded BLAS only waits for the other
    # core (20x slower on a loaded 2-core machine), so run the loop on one thread.
    with threadpool_limits(1, user_api="blas"):
        for t in range(T):
            t_next = min(t + 1, T - 1)
            c0 = time.perf_counter()
            s = dyn.compute(q, v)
            reset = cfg.reset_distance is not None and bool(
                np.max(np.linalg.norm(s.positions[:24] - ref["points"][t, :24], axis=1))
                > cfg.reset_distance
            )
            if reset:
                anchor = None
                # A diverged state (a joint metres away) is restarted from the reference.
                q, v = query.place(body, ref["q"][t], cfg.lift_margin), ref["v"][t].copy()
                s = dyn.compute(q, v)
            q_out[t], v_out[t] = q, v
            c1 = time.perf_counter()
            surf = query(s.positions, dt * s.velocities[24:] if look_ahead else None)
            frame = frame_reference(ref, t, anchor)
            problem, G = qp.assemble(s, q, v, walkable(frame, surf), surf)
            c2 = time.perf_counter()
            Jc = s.jacobians[24:].reshape(3 * N_CONTACT, model.nv)
            sol = qp.solve(problem, G, s.h, s.M, Jc)
            c3 = time.perf_counter()
            stepped = _stepped(model, q, v, dt, sol)
            rows = surf
            for _ in range(_SIDE_ROUNDS if look_ahead else 0):
                if stepped is None:
                    break
                # Where the answer takes the foot points, to first order: a step into a
                # solid's side makes that side the point's row, and the frame is solved
                # again; the new answer, which can move another point, is checked too.
                ends = s.positions[24:] + dt * (Jc @ stepped[1]).reshape(N_CONTACT, 3)
                walls = query.sides_entered(s.positions[24:], ends, rows)
                if walls is None:
                    break
                again, G2 = qp.assemble(s, q, v, walkable(frame, walls), walls)
                sol2 = qp.solve(again, G2, s.h, s.M, Jc)
                stepped2 = _stepped(model, q, v, dt, sol2)
                if stepped2 is None:
                    break
                problem, sol, stepped, rows = again, sol2, stepped2, walls
            if stepped is not None and sol is not None:
                q_new, v_new = stepped
                forces[t], tau[t] = sol.forces, sol.tau
                status[t], iters[t], solve_time[t] = sol.status, sol.iterations, sol.solve_time
                kkt[t] = sol.kkt_solves
            else:
                # Fallback: the reference step, placed out of the scene.
                if dump is not None:
                    problem.save(dump / f"frame_{t:05d}.npz", q=q, v=v)
                q_new = query.place(body, ref["q"][t_next], cfg.lift_margin)
                v_new = ref["v"][t_next].copy()
                a_fd = (v_new - v) / dt
                tau[t] = s.M @ a_fd + s.h
                status[t] = QPStatus.FALLBACK_REFERENCE
                solve_time[t] = c3 - c2
            if reset:
                status[t] = QPStatus.RESET_DIVERGED
            if ref["missing"][t]:
                status[t] |= REFERENCE_FILLED
            anchor = carried_anchors(problem, int(status[t]))
            q, v = q_new, v_new
            timings["dynamics"] += c1 - c0
            timings["assembly"] += c2 - c1
            timings["solve"] += c3 - c2
            timings["integration"] += time.perf_counter() - c3
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()

    poses, pelvis = body.smpl_from_q(q_out)
    joints = body.joint_positions(q_out)
    return RefinedMotion(
        q=q_out,
        v=v_out,
        poses=poses,
        pelvis=pelvis,
        joints=joints,
        contact_forces=forces,
        contact_labels=labels,
        tau=tau,
        status=status,
        iterations=iters,
        solve_time=solve_time,
        kkt_solves=kkt,
        fps=fps,
        config=cfg,
        body=body,
        timings=timings,
        scene=world,
    )
