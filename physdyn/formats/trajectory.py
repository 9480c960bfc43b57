"""Camera trajectories: TUM / DROID-SLAM text files and (N, 4, 4) extrinsics ``.npy``.

* TUM / DROID: one line per pose, ``timestamp tx ty tz qx qy qz qw``, the
  **camera-to-world** pose of an OpenCV camera (x right, y down, z forward);
  lines starting with ``#`` are comments.
* Extrinsics ``.npy`` (MoviCam ``cam_ext.npy``): (N, 4, 4) **world-to-camera**.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from physdyn.errors import InputError
from physdyn.frontend import invert_poses
from physdyn.io import atomic_write_text

__all__ = ["load_camera", "read_extrinsics", "read_tum", "write_tum"]


def read_tum(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Read a TUM / DROID trajectory.

    Returns:
        ``(timestamps (N,) [s], cam_to_world (N, 4, 4) [m])``.

    Raises:
        InputError: Missing file or a line that is not 8 numbers.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(str(path), "(file)", "an existing TUM trajectory file", "no such file")
    rows = []
    for i, line in enumerate(path.read_text().splitlines(), 1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        parts = s.replace(",", " ").split()
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            vals = []
        if len(vals) != 8:
            raise InputError(
                str(path), f"line {i}", "8 numbers: timestamp tx ty tz qx qy qz qw", repr(s[:80])
            )
        rows.append(vals)
    if not rows:
        raise InputError(str(path), "(poses)", "at least one pose line", "none")
    a = np.asarray(rows)
    q = a[:, 4:8]
    if np.any(np.linalg.norm(q, axis=1) < 1e-9):
        raise InputError(str(path), "qx qy qz qw", "non-zero quaternions", "a zero quaternion")
    T = np.tile(np.eye(4), (len(a), 1, 1))
    T[:, :3, :3] = Rotation.from_quat(q).as_matrix()  # scipy order is x, y, z, w like TUM
    T[:, :3, 3] = a[:, 1:4]
    return a[:, 0], T


def write_tum(
    path: str | os.PathLike[str], timestamps: np.ndarray, cam_to_world: np.ndarray
) -> Path:
    """Write camera-to-world poses (N, 4, 4) [m] with timestamps (N,) [s] as TUM text."""
    P = np.asarray(cam_to_world, dtype=np.float64)
    q = Rotation.from_matrix(P[:, :3, :3]).as_quat()
    lines = ["# timestamp tx ty tz qx qy qz qw"]
    for t, p, qq in zip(np.asarray(timestamps, float), P[:, :3, 3], q, strict=False):
        lines.append(" ".join(f"{v:.9f}" for v in (t, *p, *qq)))
    return atomic_write_text(path, "\n".join(lines) + "\n")


def read_extrinsics(path: str | os.PathLike[str]) -> np.ndarray:
    """Read world-to-camera extrinsics (N, 4, 4) from a ``.npy`` file (3x4 rows accepted)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(str(path), "(file)", "an existing .npy extrinsics file", "no such file")
    try:
        E = np.load(path, allow_pickle=False)
    except Exception as exc:
        raise InputError(str(path), "(file)", "a readable .npy array", repr(exc)) from exc
    return _as_extrinsics(E, str(path))


def _as_extrinsics(E: np.ndarray, source: str) -> np.ndarray:
    E = np.asarray(E, dtype=np.float64)
    if E.ndim == 3 and E.shape[1:] == (3, 4):
        E = np.concatenate([E, np.tile([[[0.0, 0.0, 0.0, 1.0]]], (len(E), 1, 1))], axis=1)
    if E.ndim != 3 or E.shape[1:] != (4, 4):
        raise InputError(source, "extrinsics", "world-to-camera transforms (N, 4, 4)", f"{E.shape}")
    if not np.all(np.isfinite(E)):
        raise InputError(source, "extrinsics", "finite values", "NaN/inf")
    return E


def load_camera(camera: str | os.PathLike[str] | np.ndarray | None) -> np.ndarray | None:
    """World-to-camera extrinsics (N, 4, 4) from any camera argument.

    Args:
        camera: None (static camera = world), an (N, 4, 4) world-to-camera
            array, a ``.npy`` extrinsics file (world-to-camera), or a TUM/DROID
            text file (camera-to-world, inverted here).
    """
    if camera is None:
        return None
    if isinstance(camera, np.ndarray):
        return _as_extrinsics(camera, "camera")
    path = Path(camera)
    if path.suffix == ".npy":
        return read_extrinsics(path)
    _, c2w = read_tum(path)
    return invert_poses(c2w)
