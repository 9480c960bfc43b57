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
flag), and so is every frame a reader filled with confidence 0 (a PHALP gap read
with ``gaps="interpolate"``). The loop never raises on a frame and never emits NaN.
"""

from __future__ import annotations

import os
import time
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from threadpoolctl import threadpool_limits

from physdyn.body import Humanoid
from physdyn.config import Config
from physdyn.errors import InputError
from physdyn.motion import Motion
from physdyn.progress import progress_bar
from physdyn.qp import N_CONTACT, FrameProblem, FrameQP, FrameReference, QPStatus, Surface
from physdyn.reference import (
    TILT_ROUNDS,
    checked_labels,
    fill_missing,
    frame_reference,
    ground_reference,
    reference_motion,
    root_lookahead,
    tracked_reference,
)
from physdyn.result import BODY_KEYS, FRAME_ARRAYS, RefinedMotion, result_body
from physdyn.scene import WALKABLE_NORMAL, Scene
from physdyn.scene_query import SceneQuery

__all__ = [
    "BODY_KEYS",
    "FRAME_ARRAYS",
    "MAX_RESET_SHARE",
    "REFERENCE_FILLED",
    "TILT_ROUNDS",
    "WALKABLE_NORMAL",
    "RefineWarning",
    "RefinedMotion",
    "carried_anchors",
    "checked_labels",
    "fill_missing",
    "frame_reference",
    "ground_reference",
    "reference_motion",
    "refine",
    "result_body",
    "root_lookahead",
    "subject_body",
    "substeps",
    "tracked_reference",
    "walkable",
]


#: Flag OR-ed into a frame's status when its reference was missing and interpolated.
REFERENCE_FILLED = 16

#: Solves of a frame after its first for the sides its answers step into
#: (:meth:`SceneQuery.sides_entered`): a re-solve that stops one toe at a side can
#: send the other into a box (the zero-lag PHALP climb: 25 cm across, 107 mm in).
_SIDE_ROUNDS = 3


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
        a frame's status is the worst of its steps (from it to the next frame,
        whose forces it holds as their means).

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
    if motion.confidence is not None and np.any(motion.confidence == 0.0):
        result = replace(
            result, status=np.where(motion.confidence == 0.0, REFERENCE_FILLED, 0) | result.status
        )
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
    """Refine at k times the input rate and return the input's frames.

    The state (q, v, poses, joints) and labels are every k-th step's; the contact
    forces and torques of frame t are their means over the k steps from frame t to
    t + 1 (the last frame: its one step), so that their impulse over the frame is
    the one that moved the body: a sample every k-th step would alias the 60 Hz
    forces (a contact that pushes in one step of two shows at either 0 or twice).
    """
    T = motion.n_frames
    if contacts is not None:
        contacts = np.repeat(
            checked_labels(contacts, motion.n_frames, of=motion.source or "the motion"), k, axis=0
        )[: (T - 1) * k + 1]
    missing = motion.missing
    filled = replace(fill_missing(motion), joints=None) if missing.any() else motion
    fine = filled.resample(motion.fps * k)
    r = _refine(fine, body, scene, cfg, contacts, progress, dump_failures)
    keep = np.arange(T) * k
    status = r.status[keep].copy()
    status[missing] |= REFERENCE_FILLED
    # A frame is as good as the worst of its steps (from it to the next frame: its forces').
    sub = np.maximum.reduceat(r.status & 15, np.minimum(keep, len(r.status) - 1))
    status = (status & ~15) | np.maximum(status & 15, sub)
    per_frame = np.diff(np.append(keep, len(r.status)))  # steps from each frame on

    def frame_mean(x: np.ndarray) -> np.ndarray:
        return np.add.reduceat(x, keep, axis=0) / per_frame.reshape(-1, *([1] * (x.ndim - 1)))

    iters = np.add.reduceat(r.iterations, keep)
    solve_time = np.add.reduceat(r.solve_time, keep)
    kkt = np.add.reduceat(r.kkt_solves, keep)
    return RefinedMotion(
        q=r.q[keep],
        v=r.v[keep],
        poses=r.poses[keep],
        pelvis=r.pelvis[keep],
        joints=r.joints[keep],
        contact_forces=frame_mean(r.contact_forces),
        contact_labels=r.contact_labels[keep],
        tau=frame_mean(r.tau),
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
