"""The result of :func:`physdyn.refine`: :class:`RefinedMotion`, and its file.

A result file is an ``.npz`` (DESIGN.md §9): the motion keys, the per-frame arrays
of :data:`FRAME_ARRAYS` (q, v, joints, contact forces and labels, torques, status,
solve time), the body it was refined on (:data:`BODY_KEYS`), the scene (``scene``,
``scene_vertices``, ``scene_faces``), the config and the move into the scene's
world (``input_frame``). :meth:`RefinedMotion.load` checks every array's shape
against the number of frames before anything uses it.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np

from physdyn.body import Humanoid
from physdyn.config import Config
from physdyn.errors import InputError, check_positive, describe_value
from physdyn.io import atomic_savez
from physdyn.motion import Motion, check_subject
from physdyn.qp import N_CONTACT, QPStatus
from physdyn.scene import Scene
from physdyn.scene_query import SceneQuery

__all__ = ["BODY_KEYS", "FRAME_ARRAYS", "RefinedMotion", "checked_input_frame", "result_body"]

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
    return _stored_body(data, mass)


def _stored_body(data: Any, mass: float | None = None, source: str = "result") -> Humanoid:
    """The body of :data:`BODY_KEYS` (all present); ``Humanoid`` checks the gender."""
    return Humanoid.from_rest_joints(
        data["body_rest_joints"],
        check_positive(data["body_scale"], "body_scale", source),
        check_subject("mass", data["mass"], source) if mass is None else mass,
        str(data["gender"]),  # type: ignore[arg-type]
    )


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
            right_heel, right_toe, world frame [N], acting from frame t to t + 1
            (of an input refined at k steps per frame, ``Config.min_fps``: their
            mean over those k steps).
        contact_labels: (T, 4) the labels used, in [0, 1].
        tau: (T, 75) generalised forces; tau[:, :6] is the root residual
            ("virtual force", base frame) [N, N m], the rest joint torques [N m];
            from frame t to t + 1 as ``contact_forces``.
        status: (T,) int: :class:`physdyn.qp.QPStatus` code, plus
            :data:`physdyn.refinement.REFERENCE_FILLED` where the reference was interpolated.
        iterations: (T,) ProxSuite iterations (0 where the hot start solved the frame).
        solve_time: (T,) QP wall time per frame [s].
        kkt_solves: (T,) KKT solves of the accepted active-set hot start
            (:mod:`physdyn.active_set`); 0 where ProxSuite solved the frame.
        fps: Frame rate [1/s].
        config: The configuration used.
        timings: Total wall time per stage [s]: reference
            (:func:`physdyn.reference.tracked_reference`: smoothing, labels, tilt
            correction, foot locking, grounding), then per frame dynamics, assembly,
            solve, integration.
        body: The humanoid the motion was refined on.
        scene: The scene given to :func:`physdyn.refine` (the floor y = 0 when none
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

    def __repr__(self) -> str:
        # The arrays are thousands of numbers: a summary, not the dataclass dump.
        solved = int(np.sum((self.status & 15) == QPStatus.SOLVED))
        scene = "" if self.scene is None else f", scene {self.scene.name!r}"
        return (
            f"RefinedMotion({self.n_frames} frames at {self.fps:g} fps, preset "
            f"{self.config.name!r}, body {self.body.height:.2f} m {self.body.mass:g} kg{scene}, "
            f"{solved} frames solved by the QP)"
        )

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
        it flagged vertical forces there) or beside a wall. The clearances are the
        frames' own; of an input refined at k steps per frame the forces are the
        means over the frame's steps, so a point that comes down into the gate
        within the frame shows force above it (on the real PHALP walk at 30 fps,
        a sole point 39 mm up; at the loop's own steps none beyond the 3 cm gate).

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
        timings = _timings(data.get("timings"), str(path))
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
            fps=check_positive(arrays["fps"], "fps", str(path), "a positive frame rate [Hz]"),
            config=Config.from_json(str(arrays["config"]), str(path)),
            timings=timings,
            body=_stored_body(arrays, source=str(path)),
            scene=scene,
            input_frame=checked_input_frame(data.get("input_frame"), str(path)),
        )


def _timings(value: Any, source: str) -> dict[str, float]:
    """A result file's ``timings``: JSON text of {stage: seconds}, or {} when absent."""
    if value is None:
        return {}
    expected = "JSON text of {stage: seconds} (physdyn refine --out)"
    try:
        timings = json.loads(str(value))
    except json.JSONDecodeError:
        timings = None
    if not isinstance(timings, dict) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in timings.values()
    ):
        raise InputError(source, "timings", expected, describe_value(value))
    return {str(k): float(v) for k, v in timings.items()}


def checked_input_frame(value: np.ndarray | None, source: str) -> np.ndarray | None:
    """A result file's ``input_frame``, checked.

    Args:
        value: The stored array, or None when the file has none.
        source: The file, for the error.

    Returns:
        None, or the (4, 4) rigid transform ``[[R, t], [0, 1]]``.

    Raises:
        InputError: Not (4, 4), NaN/inf, or a block that is not a rotation.
    """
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
