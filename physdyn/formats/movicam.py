"""MoviCam sequence folders.

A folder holds ``cam_ext.npy`` (N, 4, 4) world-to-camera extrinsics of the
moving camera, ``pred_con_gt.npy`` (N, 4) contact labels (physdyn order
left_heel, left_toe, right_heel, right_toe assumed; pass ``label_order`` to
permute) and ``3d_joints.npy`` (N, 24, 3) world SMPL joints [m].

The motion comes from, in this order: a physdyn motion ``*.npz`` in the
folder (kept as is), a PHALP / 4D-Humans ``*.pkl`` (lifted to the world with
``cam_ext``; the extrinsics' world is taken as y up, ``world="y_up"``), or the
joints alone (poses from bone directions via
:func:`physdyn.formats._smpl.rotations_from_positions`, twist = parent's). A
``3d_joints`` frame with NaN/inf is a missing frame (all NaN, with a warning).
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from physdyn.errors import InputError, check_unit_range
from physdyn.formats._smpl import local_from_global, rotations_from_positions
from physdyn.formats.trajectory import read_extrinsics
from physdyn.io import load_npy
from physdyn.motion import Motion

__all__ = [
    "MoviCamSequence",
    "is_movicam",
    "motion_source",
    "read_movicam",
    "read_movicam_sequence",
]


@dataclass(frozen=True, eq=False)
class MoviCamSequence:
    """The raw arrays of a MoviCam folder.

    Attributes:
        cam_ext: (N, 4, 4) world-to-camera extrinsics.
        labels: (N, 4) contact labels or None.
        joints: (N, 24, 3) world joints [m] or None.
    """

    cam_ext: np.ndarray
    labels: np.ndarray | None
    joints: np.ndarray | None


def is_movicam(path: str | os.PathLike[str]) -> bool:
    """True for a folder with ``cam_ext.npy``."""
    return Path(path).is_dir() and (Path(path) / "cam_ext.npy").is_file()


def read_movicam_sequence(
    folder: str | os.PathLike[str], label_order: tuple[int, int, int, int] = (0, 1, 2, 3)
) -> MoviCamSequence:
    """Read the arrays of a MoviCam folder, checking that their lengths agree."""
    folder = Path(folder)
    if not is_movicam(folder):
        raise InputError(
            str(folder), "cam_ext.npy", "a MoviCam folder with cam_ext.npy", "no such file"
        )
    E = read_extrinsics(folder / "cam_ext.npy")
    N = len(E)
    labels = joints = None
    for name in ("pred_con_gt.npy", "3d_joints.npy"):  # a folder there is not "no file"
        if (folder / name).is_dir():
            raise InputError(str(folder / name), "(file)", "a .npy array", "a folder")
    if (folder / "pred_con_gt.npy").is_file():
        labels = _load_npy(folder / "pred_con_gt.npy", "labels")
        if labels.shape != (N, 4):
            raise InputError(
                str(folder / "pred_con_gt.npy"),
                "labels",
                f"({N}, 4) (one row per camera pose in cam_ext.npy)",
                f"{labels.shape}",
            )
        labels = labels[:, list(label_order)]
        noise = (labels >= -1e-6) & (labels <= 1.0 + 1e-6)  # float noise at the ends
        labels = np.where(noise, np.clip(labels, 0.0, 1.0), labels)
        check_unit_range(labels, "labels", str(folder / "pred_con_gt.npy"))
    if (folder / "3d_joints.npy").is_file():
        joints = _load_npy(folder / "3d_joints.npy", "joints")
        if joints.ndim != 3 or joints.shape[0] != N or joints.shape[2] != 3 or joints.shape[1] < 24:
            raise InputError(
                str(folder / "3d_joints.npy"),
                "joints",
                f"({N}, 24, 3) (one frame per camera pose)",
                f"{joints.shape}",
            )
        joints = joints[:, :24].copy()
        bad = ~np.isfinite(joints).all(axis=(1, 2))
        if bad.any():
            # A frame the estimator lost: all NaN, so it reads as one missing frame.
            warnings.warn(
                f"{folder / '3d_joints.npy'}: NaN/inf in {int(bad.sum())} of {N} frames "
                f"(first: frame {int(np.flatnonzero(bad)[0])}); they are read as missing frames",
                stacklevel=2,
            )
            joints[bad] = np.nan
    return MoviCamSequence(cam_ext=E, labels=labels, joints=joints)


def _load_npy(path: Path, field: str) -> np.ndarray:
    """A numeric ``.npy`` array as float64, or InputError saying what the file is."""
    return load_npy(path, "a numeric .npy array", field).astype(np.float64)


def motion_source(folder: str | os.PathLike[str]) -> tuple[str, Path | None]:
    """Where :func:`read_movicam` takes a folder's motion from, in its order.

    Returns:
        ``("npz", path)`` (a physdyn motion), ``("pkl", path)`` (a PHALP /
        4D-Humans pickle: a per-frame estimate) or ``("joints", None)``.
    """
    folder = Path(folder)
    for kind in ("npz", "pkl"):
        found = sorted(folder.glob(f"*.{kind}"))
        if found:
            return kind, found[0]
    return "joints", None


def read_movicam(folder: str | os.PathLike[str], fps: float = 30.0, **options: Any) -> Motion:
    """Read a MoviCam folder as a Motion (source of the motion: see the module docstring).

    Args:
        folder: The sequence folder.
        fps: Frame rate [1/s] when the source does not store it.
        **options: ``label_order``, or options of :func:`physdyn.formats.phalp.read_phalp`.
    """
    folder = Path(folder)
    seq = read_movicam_sequence(folder, options.pop("label_order", (0, 1, 2, 3)))
    kind, path = motion_source(folder)
    if kind == "npz" and path is not None:
        m = Motion.load(path)
    elif kind == "pkl" and path is not None:
        from physdyn.formats.phalp import read_phalp

        options.setdefault("world", "y_up")
        m = read_phalp(path, camera=folder / "cam_ext.npy", fps=fps, **options)
    elif seq.joints is not None:
        # Rotations of the frames with joints only: NaN would stop the Kabsch SVD.
        ok = ~np.isnan(seq.joints).any(axis=(1, 2))
        if not ok.any():
            raise InputError(
                str(folder / "3d_joints.npy"), "joints", "at least one finite frame", "none"
            )
        poses = np.full((len(ok), 24, 3), np.nan)
        poses[ok] = local_from_global(rotations_from_positions(seq.joints[ok]))
        m = Motion(
            poses=poses,
            pelvis=seq.joints[:, 0],
            fps=fps,
            joints=seq.joints,
            source=str(folder),
        )
    else:
        raise InputError(
            str(folder), "(motion)", "a motion .npz, a PHALP .pkl or 3d_joints.npy", "none of them"
        )
    if seq.labels is not None:
        if len(seq.labels) != m.n_frames:
            raise InputError(
                str(folder / "pred_con_gt.npy"),
                "labels",
                f"{m.n_frames} rows (one per motion frame)",
                f"{len(seq.labels)}",
            )
        m = replace(m, contacts=seq.labels)
    if seq.joints is not None and m.joints is None and len(seq.joints) == m.n_frames:
        m = replace(m, joints=seq.joints)
    return m
