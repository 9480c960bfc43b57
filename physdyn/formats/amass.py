"""AMASS ``.npz`` (SMPL / SMPL-H / SMPL-X parameters, z up) and AIST++ ``.pkl`` (y up).

AMASS keys: ``poses`` (T, 72 | 156 | 165) axis-angle, ``trans`` (T, 3) [m],
``mocap_framerate`` or ``mocap_frame_rate``, ``betas``; ``gender`` is not read (a
:class:`~physdyn.motion.Motion` has none: the body's segment masses follow
``Humanoid(..., gender=)``). The world is
z up; physdyn's is y up: ``R_UP`` = -90° about x, (x, y, z) -> (x, z, -y),
applied to the root orientation (``R_w = R_UP R_root``) and to the pelvis:
SMPL rotates the root about the rest pelvis J0, so the z-up pelvis is
``trans + J0`` and the y-up pelvis ``R_UP (trans + J0)``. J0 is the neutral
model's (betas = 0): the betas-dependent shift (< 1 cm) is ignored.

SMPL-H / SMPL-X have 22 body joints followed by jaw/eyes/hands; physdyn keeps
the 22 body joints and sets SMPL's joints 22, 23 (``left_hand``, ``right_hand``,
which SMPL-H replaces by 15 finger joints each) to the identity — a flat hand
aligned with the wrist — and warns which joints were dropped.
The writer pads back to SMPL-H's 52 joints (156 values, fingers zero);
SMPL's hand joints 22, 23 have no SMPL-H slot and are lost.
"""

from __future__ import annotations

import os
import pickle
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from physdyn.errors import InputError, check_positive, check_shape
from physdyn.formats._smpl import rest_pelvis
from physdyn.io import atomic_savez
from physdyn.motion import Motion

__all__ = ["R_UP", "is_amass", "read_aistpp", "read_amass", "write_amass"]

#: (3, 3) z-up -> y-up rotation, -90° about x: (x, y, z) -> (x, z, -y).
R_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])

_HAND_NAMES = (
    "index1",
    "index2",
    "index3",
    "middle1",
    "middle2",
    "middle3",
    "pinky1",
    "pinky2",
    "pinky3",
    "ring1",
    "ring2",
    "ring3",
    "thumb1",
    "thumb2",
    "thumb3",
)


def is_amass(keys: list[str]) -> bool:
    """True for npz keys shaped like AMASS (``poses`` + ``trans``)."""
    return "poses" in keys and "trans" in keys


def _smpl24(poses: np.ndarray, source: str) -> np.ndarray:
    T, n = poses.shape
    if n == 72:
        return poses.reshape(T, 24, 3)
    if n in (156, 165) or (n % 3 == 0 and n > 72):
        dropped = ("the jaw, the eyes and " if n == 165 else "") + (
            f"the {2 * len(_HAND_NAMES)} finger joints"
        )
        warnings.warn(
            f"{source}: SMPL-H/X poses ({n} values) cut to the 22 SMPL body joints; "
            f"dropped {dropped}; SMPL left_hand/right_hand set to identity",
            stacklevel=3,
        )
        out = np.zeros((T, 24, 3))
        out[:, :22] = poses[:, :66].reshape(T, 22, 3)
        return out
    raise InputError(source, "poses", "(T, 72), (T, 156) or (T, 165) axis-angle", f"{poses.shape}")


def read_amass(path: str | os.PathLike[str], fps: float | None = None) -> Motion:
    """Read an AMASS npz into a y-up Motion.

    Args:
        path: The ``.npz``.
        fps: Override of the stored frame rate [1/s].

    Raises:
        InputError: Missing keys, wrong shapes, differing lengths, no frame rate.
    """
    path = Path(path)
    src = str(path)
    if not path.is_file():
        raise InputError(src, "(file)", "an existing AMASS .npz", "no such file")
    try:
        data = dict(np.load(path, allow_pickle=True))
    except Exception as exc:
        raise InputError(src, "(file)", "a readable .npz", repr(exc)) from exc
    for k in ("poses", "trans"):
        if k not in data:
            raise InputError(src, k, "an AMASS npz with poses and trans", f"keys {sorted(data)}")
    poses = np.asarray(data["poses"])
    if poses.ndim == 3 and poses.shape[2] == 3:  # (T, J, 3): per-joint rows
        poses = poses.reshape(len(poses), -1)
    poses = check_shape(poses, (None, None), "poses", src, allow_nan=True)
    T = poses.shape[0]
    trans = check_shape(data["trans"], (None, 3), "trans", src, allow_nan=True)
    if len(trans) != T:
        raise InputError(src, "trans", f"({T}, 3) to match poses ({T} frames)", f"{trans.shape}")
    if fps is None:
        key = next((k for k in ("mocap_framerate", "mocap_frame_rate") if k in data), None)
        if key is None:
            raise InputError(src, "mocap_framerate", "a frame rate (or pass fps=)", "missing")
        fps = data[key]  # checked by Motion, naming the file
    p = _smpl24(poses, src).copy()
    R0 = Rotation.from_rotvec(p[:, 0]).as_matrix()
    p[:, 0] = Rotation.from_matrix(R_UP @ R0).as_rotvec()
    pelvis = (trans + rest_pelvis()) @ R_UP.T
    return Motion(poses=p, pelvis=pelvis, fps=fps, betas=data.get("betas"), source=src)


def write_amass(path: str | os.PathLike[str], motion: Motion, gender: str = "neutral") -> Path:
    """Write an AMASS-style npz (z up, SMPL-H 52-joint ``poses`` (T, 156), ``trans``).

    Keys: ``poses``, ``trans`` [m], ``betas`` (16,), ``gender``, ``mocap_framerate``.
    """
    T = motion.n_frames
    p = motion.poses.copy()
    Rw = Rotation.from_rotvec(p[:, 0]).as_matrix()
    p[:, 0] = Rotation.from_matrix(R_UP.T @ Rw).as_rotvec()
    out = np.zeros((T, 52, 3))
    out[:, :22] = p[:, :22]
    trans = motion.pelvis @ R_UP - rest_pelvis()  # R_UP^T pelvis - J0
    betas = np.zeros(16)
    if motion.betas is not None:
        b = np.asarray(motion.betas, dtype=np.float64).ravel()[:16]
        betas[: len(b)] = b
    return atomic_savez(
        path,
        poses=out.reshape(T, 156),
        trans=trans,
        betas=betas,
        gender=np.asarray(gender),
        mocap_framerate=np.asarray(motion.fps),
    )


def read_aistpp(path: str | os.PathLike[str], fps: float = 60.0) -> Motion:
    """Read an AIST++ SMPL pickle (``smpl_poses`` (T, 72), ``smpl_trans``, ``smpl_scaling``).

    The translation is divided by ``smpl_scaling`` to get metres; the world is
    already y up (the floor sits near y = 0.71 m in AIST++'s frame, not at 0).
    AIST++ annotations are 60 fps.

    Args:
        path: The ``.pkl``.
        fps: Frame rate [1/s] (the pickle stores none; default 60, AIST++'s).

    Returns:
        The y-up :class:`~physdyn.motion.Motion`: poses (T, 24, 3) axis-angle,
        pelvis (T, 3) [m].

    Raises:
        InputError: A truncated pickle, missing keys, wrong shapes, a
            ``smpl_scaling`` that is not one positive number, or a bad ``fps``.
    """
    path = Path(path)
    src = str(path)
    if not path.is_file():
        raise InputError(src, "(file)", "an existing AIST++ .pkl", "no such file")
    try:
        with open(path, "rb") as fh:
            data: Any = pickle.load(fh)
    except (EOFError, pickle.UnpicklingError, ValueError) as exc:
        raise InputError(
            src, "(file)", "a complete pickle", f"{type(exc).__name__}: {exc}"
        ) from exc
    for k in ("smpl_poses", "smpl_trans"):
        if not isinstance(data, dict) or k not in data:
            raise InputError(src, k, "an AIST++ pickle with smpl_poses, smpl_trans", "missing")
    poses = check_shape(data["smpl_poses"], (None, 72), "smpl_poses", src)
    T = poses.shape[0]
    trans = np.asarray(data["smpl_trans"], dtype=np.float64)
    if trans.shape != (T, 3):
        raise InputError(src, "smpl_trans", f"({T}, 3) to match smpl_poses", f"{trans.shape}")
    scale = check_positive(
        data.get("smpl_scaling", 1.0), "smpl_scaling", src, "a positive scale (units per metre)"
    )
    return Motion(
        poses=poses.reshape(T, 24, 3), pelvis=trans / scale + rest_pelvis(), fps=fps, source=src
    )
