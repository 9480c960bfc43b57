"""Camera trajectories: TUM / DROID-SLAM text files and (N, 4, 4) extrinsics ``.npy``.

* TUM / DROID: one line per pose, ``timestamp tx ty tz qx qy qz qw``, the
  **camera-to-world** pose of an OpenCV camera (x right, y down, z forward);
  lines starting with ``#`` are comments.
* Extrinsics ``.npy`` (MoviCam ``cam_ext.npy``): (N, 4, 4) **world-to-camera**.
* A DROID-SLAM reconstruction folder (``demo.py --reconstruction_path``:
  ``reconstructions/NAME/``, or a poses file in it): ``poses.npy`` (N, 7)
  ``tx ty tz qx qy qz qw`` of the key frames, **world-to-camera** (lietorch's
  ``SE3`` order; DROID-SLAM inverts them to draw its cameras), and
  ``tstamps.npy`` (N,), their frame indices among the images DROID-SLAM was
  given: with its ``--stride`` K (3 by default in its ``demo.py``) index k is
  video frame K k (``load_camera(stride=K)``, ``physdyn refine --camera-stride K``).
  Read by :func:`read_droid`, and always resampled at the video's frames.

A trajectory with one pose per video frame is read pose by pose (its timestamps
are not used). A TUM file with another number of poses (a key-frame trajectory:
ORB-SLAM's ``KeyFrameTrajectory.txt``, DROID-SLAM's key frames, a strided run) is
resampled at the video's frames by its timestamps (:func:`resample_trajectory`):

* all timestamps whole numbers: they are frame indices (DROID-SLAM's ``tstamps``);
* otherwise seconds: frame i is at ``start + i / fps``, with ``start`` the
  timestamp of the video's first frame, by default 0 (timestamps counted from
  the video's start); a trajectory with absolute timestamps (TUM's datasets:
  Unix time) needs ``start`` (``physdyn refine --camera-start``).

Frames before the first or after the last pose hold that pose, with a warning.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from physdyn.errors import InputError, check_positive
from physdyn.frontend import interpolate_poses, invert_poses
from physdyn.io import atomic_write_text, describe_file, load_npy

__all__ = [
    "QUAT_TOL",
    "ROTATION_TOL",
    "load_camera",
    "read_droid",
    "read_extrinsics",
    "read_tum",
    "resample_trajectory",
    "write_tum",
]

#: Largest |R^T R - I| entry accepted for an extrinsics rotation block (float32 and
#: rounded files pass, a scaled or sheared matrix does not).
ROTATION_TOL = 1e-3

#: Largest deviation from 1 accepted for a TUM quaternion's norm (4-decimal files are
#: off by ~1e-4; scipy normalises what passes).
QUAT_TOL = 1e-2


def read_tum(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Read a TUM / DROID trajectory.

    Returns:
        ``(timestamps (N,) [s], cam_to_world (N, 4, 4) [m])``.

    Raises:
        InputError: Missing or binary file, a line that is not 8 finite numbers
            or whose quaternion is not unit (within :data:`QUAT_TOL`), or timestamps
            that do not increase, naming the line.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(
            str(path),
            "(file)",
            "an existing camera trajectory (a TUM text file, a DROID-SLAM reconstruction "
            "folder or an (N, 4, 4) .npy)",
            "no such file",
        )
    try:
        text = path.read_text()
    except UnicodeDecodeError as exc:
        raise InputError(str(path), "(file)", "a TUM text trajectory", describe_file(path)) from exc
    rows, lines = [], []
    for i, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        parts = s.replace(",", " ").split()
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            vals = []
        if len(vals) != 8 or not np.all(np.isfinite(vals)):
            raise InputError(
                str(path),
                f"line {i}",
                "8 finite numbers: timestamp tx ty tz qx qy qz qw",
                repr(s[:80]),
            )
        norm = np.linalg.norm(vals[4:8])
        if abs(norm - 1.0) > QUAT_TOL:  # TUM stores unit quaternions; far off is corruption
            raise InputError(
                str(path), f"line {i}: qx qy qz qw", "a unit quaternion", f"norm {norm:.4g}"
            )
        rows.append(vals)
        lines.append(i)
    if not rows:
        raise InputError(str(path), "(poses)", "at least one pose line", "none")
    a = np.asarray(rows)
    back = np.flatnonzero(np.diff(a[:, 0]) <= 0)
    if back.size:  # a trajectory read pose by pose would take them in the wrong order
        k = int(back[0]) + 1
        raise InputError(
            str(path),
            f"line {lines[k]}: timestamp",
            f"timestamps that increase (line {lines[k - 1]} is at {a[k - 1, 0]:.6f})",
            f"{a[k, 0]:.6f}",
        )
    return a[:, 0], _transforms(a[:, 1:8])


def _transforms(tq: np.ndarray) -> np.ndarray:
    """(N, 4, 4) rigid transforms of (N, 7) rows ``tx ty tz qx qy qz qw``.

    scipy's quaternion order (x, y, z, w) is TUM's and lietorch's (DROID-SLAM).
    """
    T = np.tile(np.eye(4), (len(tq), 1, 1))
    T[:, :3, :3] = Rotation.from_quat(tq[:, 3:7]).as_matrix()
    T[:, :3, 3] = tq[:, :3]
    return T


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


#: The files of a DROID-SLAM reconstruction folder that hold its camera.
DROID_POSES, DROID_TSTAMPS = "poses.npy", "tstamps.npy"


def read_droid(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Read the key-frame camera of a DROID-SLAM reconstruction folder.

    Args:
        path: The folder (``reconstructions/NAME``: its ``poses.npy``), or a poses
            file itself (N, 7); the frame indices are the ``tstamps.npy`` beside it.

    Returns:
        ``(frame indices (N,), cam_to_world (N, 4, 4))``: ``tstamps.npy`` and the
        inverses of the world-to-camera ``tx ty tz qx qy qz qw`` poses. The indices
        count the frames DROID-SLAM was given (see ``stride`` of :func:`load_camera`).

    Raises:
        InputError: A missing file, poses that are not (N, 7) finite numbers with
            unit quaternions (within :data:`QUAT_TOL`), or tstamps that are not
            (N,) increasing whole frame indices, naming the first bad entry.
    """
    path = Path(path)
    poses_path = path / DROID_POSES if path.is_dir() else path
    tstamps_path = poses_path.parent / DROID_TSTAMPS
    for f in (poses_path, tstamps_path):
        if not f.is_file():
            raise InputError(
                str(f),
                "(file)",
                f"a DROID-SLAM reconstruction ({DROID_POSES} and {DROID_TSTAMPS} in one folder)",
                "no such file",
            )
    poses = load_npy(poses_path, "DROID-SLAM key-frame poses (N, 7)", "poses").astype(np.float64)
    if poses.ndim != 2 or poses.shape[1] != 7 or len(poses) == 0:
        raise InputError(
            str(poses_path), "poses", "(N, 7) tx ty tz qx qy qz qw, N >= 1", f"{poses.shape}"
        )
    bad = ~np.isfinite(poses).all(axis=1)
    bad |= np.abs(np.linalg.norm(poses[:, 3:], axis=1) - 1.0) > QUAT_TOL
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        row = " ".join(f"{v:.6g}" for v in poses[i])
        raise InputError(
            str(poses_path),
            f"poses[{i}]",
            "7 finite numbers tx ty tz qx qy qz qw with a unit quaternion",
            f"{row} ({int(bad.sum())} such poses)",
        )
    ts = load_npy(tstamps_path, "DROID-SLAM frame indices (N,)", "tstamps").astype(np.float64)
    if ts.shape != (len(poses),):
        raise InputError(
            str(tstamps_path),
            "tstamps",
            f"({len(poses)},) frame indices, one per pose of {poses_path.name}",
            f"shape {ts.shape}",
        )
    wrong = ~np.isfinite(ts) | (ts < 0) | (ts != np.round(ts))
    if len(ts) > 1:
        wrong[1:] |= ts[1:] <= ts[:-1]
    if wrong.any():
        i = int(np.flatnonzero(wrong)[0])
        raise InputError(
            str(tstamps_path),
            f"tstamps[{i}]",
            "increasing whole frame indices >= 0"
            + (f" (tstamps[{i - 1}] is {ts[i - 1]:g})" if i > 0 else ""),
            f"{ts[i]:g}",
        )
    return ts, invert_poses(_transforms(poses))


def _is_droid(path: Path) -> bool:
    """A folder (read as a DROID-SLAM reconstruction), or an (N, 7) ``.npy`` with tstamps beside."""
    if path.is_dir():
        return True
    if path.suffix != ".npy" or not (path.parent / DROID_TSTAMPS).is_file():
        return False
    try:
        arr = np.load(path, mmap_mode="r", allow_pickle=False)
    except Exception:  # not an array (a zip, text): read_extrinsics names what it is
        return False
    return isinstance(arr, np.ndarray) and arr.ndim == 2 and arr.shape[1] == 7


def read_extrinsics(path: str | os.PathLike[str]) -> np.ndarray:
    """Read world-to-camera extrinsics (N, 4, 4) from a ``.npy`` file (3x4 rows accepted)."""
    E = load_npy(path, "a .npy array of extrinsics (N, 4, 4)")
    return _as_extrinsics(E, str(path))


def _as_extrinsics(E: np.ndarray, source: str) -> np.ndarray:
    """Checked (N, 4, 4) world-to-camera transforms: finite, rotation blocks rotations.

    Raises:
        InputError: Naming the first bad pose: wrong shape, NaN/inf, or a 3x3
            block that is not orthonormal with det +1 (within :data:`ROTATION_TOL`).
    """
    E = np.asarray(E)
    if E.dtype.kind not in "iuf":
        raise InputError(source, "extrinsics", "numeric transforms (N, 4, 4)", f"{E.dtype} values")
    E = E.astype(np.float64)
    if E.ndim == 3 and E.shape[1:] == (3, 4):
        E = np.concatenate([E, np.tile([[[0.0, 0.0, 0.0, 1.0]]], (len(E), 1, 1))], axis=1)
    if E.ndim == 2 and E.shape[1] in (7, 8):
        raise InputError(
            source,
            "extrinsics",
            "world-to-camera transforms (N, 4, 4)",
            f"{E.shape}: rows of poses",
            hint="a DROID-SLAM reconstruction's poses.npy is read with the tstamps.npy "
            "beside it (pass its folder); a camera-to-world trajectory of "
            "tx ty tz qx qy qz qw rows (DROID-SLAM's terminate()) goes in a TUM text file, "
            "one 'timestamp tx ty tz qx qy qz qw' line per pose",
        )
    if E.ndim != 3 or E.shape[1:] != (4, 4):
        raise InputError(source, "extrinsics", "world-to-camera transforms (N, 4, 4)", f"{E.shape}")
    bad = ~np.isfinite(E).all(axis=(1, 2))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(
            source, f"extrinsics[{i}]", "finite values", f"NaN/inf in {int(bad.sum())} poses"
        )
    bottom = np.abs(E[:, 3] - [0.0, 0.0, 0.0, 1.0]).max(axis=1) > ROTATION_TOL
    if bottom.any():
        i = int(np.flatnonzero(bottom)[0])
        raise InputError(
            source, f"extrinsics[{i}]", "a last row [0, 0, 0, 1] (a rigid transform)", f"{E[i, 3]}"
        )
    R = E[:, :3, :3]
    err = np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(R)
    bad = (err > ROTATION_TOL) | (det <= 0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(
            source,
            f"extrinsics[{i}]",
            "a rotation block (orthonormal, det +1)",
            f"det {det[i]:.3g}, max |R^T R - I| {err[i]:.3g} ({int(bad.sum())} such poses)",
        )
    return E


def resample_trajectory(
    timestamps: np.ndarray,
    cam_to_world: np.ndarray,
    frames: int,
    fps: float,
    start: float | None = None,
    source: str = "camera",
) -> np.ndarray:
    """Camera poses at a video's frames from a trajectory's timestamped poses.

    See the module docstring for how the timestamps are read. Between two poses
    the camera is interpolated (:func:`physdyn.frontend.interpolate_poses`);
    frames outside the trajectory's span hold its end pose, with a warning.

    Args:
        timestamps: (N,) strictly increasing [s], or frame indices (all whole numbers).
        cam_to_world: (N, 4, 4) camera-to-world poses [m].
        frames: Number of video frames T.
        fps: Video frame rate [1/s].
        start: Timestamp of the video's first frame [s]; default 0, or frame
            indices when every timestamp is a whole number. Given, the
            timestamps are seconds.
        source: Name of the trajectory for messages.

    Returns:
        (T, 4, 4) camera-to-world poses, one per frame.

    Raises:
        InputError: Timestamps that do not increase, or a span that misses every
            frame (absolute timestamps without ``start``).
    """
    fps = check_positive(fps, "fps", source, "the video's frame rate (a positive number)")
    if start is not None and not np.isfinite(start):
        raise InputError(source, "camera_start", "a finite timestamp [s]", f"{start}")
    ts = np.asarray(timestamps, dtype=np.float64)
    steps = np.diff(ts)
    if (steps <= 0).any():
        k = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise InputError(
            source,
            f"timestamp of pose {k}",
            f"timestamps that increase (pose {k - 1} is at {ts[k - 1]:.6f})",
            f"{ts[k]:.6f}",
        )
    if start is None and np.all(ts == np.round(ts)):
        at, unit, digits = np.arange(frames, dtype=np.float64), "frames", 0
    else:
        first = 0.0 if start is None else float(start)
        at, unit, digits = first + np.arange(frames) / fps, "s", 3
    span = f"{ts[0]:.{digits}f}-{ts[-1]:.{digits}f} {unit}"
    outside = (at < ts[0] - 1e-6) | (at > ts[-1] + 1e-6)
    if outside.all():
        counted = "" if start is not None or unit == "frames" else " (counted from its first frame)"
        raise InputError(
            source,
            "timestamps",
            f"poses within the video's {at[0]:.{digits}f}-{at[-1]:.{digits}f} {unit}{counted}",
            f"timestamps {span}",
            hint="give the timestamp of the video's first frame: camera_start= "
            "(physdyn refine --camera-start S)",
        )
    if outside.any():
        warnings.warn(
            f"{source}: {int(outside.sum())} of {frames} frames lie outside the trajectory's "
            f"timestamps ({span}) and hold its first or last pose",
            stacklevel=3,
        )
    if len(ts) < frames:
        gap = float(steps.max()) if len(steps) else 0.0
        warnings.warn(
            f"{source}: {len(ts)} poses for {frames} frames: the camera is interpolated between "
            f"poses up to {gap:.{digits}f} {unit} apart, and its motion between them is lost; a "
            "per-frame trajectory (DROID-SLAM's full one, not its key frames) keeps it",
            stacklevel=3,
        )
    return interpolate_poses(ts, cam_to_world, at)


def load_camera(
    camera: str | os.PathLike[str] | np.ndarray | None,
    frames: int | None = None,
    fps: float | None = None,
    start: float | None = None,
    stride: int = 1,
) -> np.ndarray | None:
    """World-to-camera extrinsics (N, 4, 4) from any camera argument.

    Args:
        camera: None (static camera = world), an (N, 4, 4) world-to-camera
            array, a ``.npy`` extrinsics file (world-to-camera), a TUM/DROID
            text file (camera-to-world, inverted here), or a DROID-SLAM
            reconstruction folder (:func:`read_droid`).
        frames: The video's number of frames T; with ``fps``, a TUM file of
            another length, and a DROID-SLAM folder, are resampled at the frames
            (:func:`resample_trajectory`).
        fps: The video's frame rate [1/s].
        start: Timestamp of the video's first frame [s], see :func:`resample_trajectory`.
        stride: Video frames per frame index of the trajectory: DROID-SLAM's
            ``--stride`` (its ``demo.py`` takes every 3rd image by default), for a
            folder or a TUM file timed in frame indices.

    Returns:
        None for None, else (N, 4, 4) world-to-camera (N = T when resampled).

    Raises:
        InputError: A bad file (see the readers), ``start`` for a trajectory timed
            in frame indices or for extrinsics, or ``stride`` for one timed in
            seconds.
    """
    if isinstance(stride, bool) or not isinstance(stride, (int, np.integer)) or stride < 1:
        raise InputError("camera", "camera_stride", "a whole number of frames >= 1", f"{stride!r}")
    if camera is None:
        return None
    source = "camera" if isinstance(camera, np.ndarray) else str(camera)
    droid = not isinstance(camera, np.ndarray) and _is_droid(Path(camera))
    if isinstance(camera, np.ndarray) or (Path(camera).suffix == ".npy" and not droid):
        for name, value, default in (("camera_start", start, None), ("camera_stride", stride, 1)):
            if value != default:
                raise InputError(
                    source,
                    name,
                    f"no {name.split('_')[1]}: extrinsics have one pose per frame",
                    f"{value}",
                )
        if isinstance(camera, np.ndarray):
            return _as_extrinsics(camera, source)
        return read_extrinsics(camera)
    path = Path(camera)
    if droid:
        if start is not None:
            raise InputError(
                source,
                "camera_start",
                "no start time: a DROID-SLAM reconstruction's tstamps are frame indices",
                f"{start}",
            )
        ts, c2w = read_droid(path)
    else:
        ts, c2w = read_tum(path)
    if stride != 1:
        if start is not None or not np.all(ts == np.round(ts)):
            raise InputError(
                source,
                "camera_stride",
                "a trajectory timed in frame indices (whole-number timestamps)",
                "timestamps in seconds",
            )
        ts = ts * stride
    if droid and frames is not None and len(ts) > 1:
        ratio = (frames - 1) / ts[-1] if ts[-1] > 0 else 0.0
        if ts[-1] > 1.5 * frames:
            warnings.warn(
                f"{source}: its key frames run to frame {ts[-1]:g} of a {frames}-frame video"
                + (f" at --camera-stride {stride}" if stride != 1 else "")
                + ": a stride too large, or another video's reconstruction; the frames past "
                "the video are not used",
                stacklevel=2,
            )
        elif stride == 1 and ratio >= 1.8:
            warnings.warn(
                f"{source}: its last key frame is frame {ts[-1]:g} of a {frames}-frame "
                f"video: if DROID-SLAM ran with --stride {round(ratio)} (its demo.py's default "
                f"is 3), each of its frame indices is {round(ratio)} video frames: pass "
                f"camera_stride={round(ratio)} (physdyn refine --camera-stride {round(ratio)})",
                stacklevel=2,
            )
    resample = droid or len(c2w) != frames or start is not None
    if frames is not None and fps is not None and resample:
        c2w = resample_trajectory(ts, c2w, frames, fps, start, source)
    return invert_poses(c2w)
