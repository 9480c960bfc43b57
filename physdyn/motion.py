"""The world-frame reference motion that every reader returns and ``refine`` consumes."""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from physdyn.errors import (
    InputError,
    check_finite,
    check_positive,
    check_shape,
    check_unit_range,
    describe_value,
)
from physdyn.io import atomic_savez, load_npz

__all__ = [
    "FPS_RANGE",
    "MASS_RANGE",
    "MAX_DISTANCE",
    "MAX_ROTATION",
    "STATURE_RANGE",
    "Motion",
    "check_subject",
]

#: A person's stature [m] and mass [kg]: outside them the number is almost surely in
#: other units (170 for cm, 1700 for mm, 154 for lb).
STATURE_RANGE, MASS_RANGE = (0.5, 2.5), (5.0, 400.0)
#: Frame rates [1/s] a human motion is sampled at (a slower one is a unit error, and
#: refining it at ``Config.min_fps`` would make millions of frames).
FPS_RANGE = (1.0, 10000.0)
#: Largest pelvis or joint coordinate accepted [m]; beyond it a value is corrupt.
MAX_DISTANCE = 1e4
#: Largest axis-angle component accepted [rad] (unwrapped angles of a few turns pass).
MAX_ROTATION = 1e3


@dataclass(frozen=True, eq=False)
class Motion:
    """A human motion in the physdyn world frame (y up, metres, seconds).

    A frame whose pose or pelvis holds NaN is a *missing* frame (an estimator
    dropout); :attr:`missing` flags them and :func:`physdyn.refine` fills them by
    interpolation. Infinite values are an error.

    Attributes:
        poses: (T, 24, 3) axis-angle [rad], SMPL joint order; joint 0 is the
            global (world) orientation of the pelvis, the others are local to
            their parent.
        pelvis: (T, 3) world position of the pelvis joint [m] (not SMPL ``transl``).
        fps: Frame rate [1/s]; the time step is ``1 / fps``.
        contacts: Optional (T, 4) contact probabilities in [0, 1], order
            left_heel, left_toe, right_heel, right_toe.
        joints: Optional (T, 24, 3) world joint positions [m] as the source gave them.
        betas: Optional SMPL shape coefficients (B,).
        height: Optional subject height [m].
        mass: Optional subject mass [kg].
        confidence: Optional (T,) per-frame confidence of the estimator in [0, 1].
        source: Where the motion came from (file path or description), for messages.
    """

    poses: np.ndarray
    pelvis: np.ndarray
    fps: float
    contacts: np.ndarray | None = None
    joints: np.ndarray | None = None
    betas: np.ndarray | None = None
    height: float | None = None
    mass: float | None = None
    confidence: np.ndarray | None = None
    source: str = field(default="motion")

    def __post_init__(self) -> None:
        src = self.source
        poses = _numeric(self.poses, "poses", src)
        if poses.ndim == 4 and poses.shape[-2:] == (3, 3):
            poses = _rotvec_from_matrices(poses, src)
        if poses.ndim == 2 and poses.shape[1] == 72:
            poses = poses.reshape(-1, 24, 3)
        poses = check_shape(poses, (None, 24, 3), "poses", src, allow_nan=True)
        T = poses.shape[0]
        if T < 1:
            raise InputError(src, "poses", "at least 1 frame", "0 frames")
        pelvis = check_shape(
            _numeric(self.pelvis, "pelvis", src), (T, 3), "pelvis", src, allow_nan=True
        )
        if (np.isnan(poses).any(axis=(1, 2)) | np.isnan(pelvis).any(axis=1)).all():
            name = "pelvis" if np.isnan(pelvis).any(axis=1).all() else "poses"
            raise InputError(src, name, "at least one frame without NaN", "every frame NaN")
        _check_magnitude(poses, MAX_ROTATION, "poses", src, "rad (axis-angle)")
        _check_magnitude(pelvis, MAX_DISTANCE, "pelvis", src, "m")
        fps = check_positive(self.fps, "fps", src, "a positive frame rate")
        _check_range(fps, FPS_RANGE, "fps", src, "fps")
        object.__setattr__(self, "poses", poses)
        object.__setattr__(self, "pelvis", pelvis)
        object.__setattr__(self, "fps", fps)
        if self.contacts is not None:
            c = _numeric(self.contacts, "contacts", src)
            if c.shape != (T, 4):
                raise InputError(
                    src,
                    "contacts",
                    f"an array of shape ({T}, 4) (one row per pose frame; order left_heel, "
                    "left_toe, right_heel, right_toe)",
                    f"{c.shape}",
                )
            check_unit_range(c, "contacts", src)
            object.__setattr__(self, "contacts", c)
        if self.joints is not None:
            joints = check_shape(
                _numeric(self.joints, "joints", src), (T, 24, 3), "joints", src, allow_nan=True
            )
            _check_magnitude(joints, MAX_DISTANCE, "joints", src, "m")
            object.__setattr__(self, "joints", joints)
        if self.confidence is not None:
            conf = _numeric(self.confidence, "confidence", src)
            conf = check_shape(conf, (T,), "confidence", src)
            check_unit_range(conf, "confidence", src)
            object.__setattr__(self, "confidence", conf)
        if self.betas is not None:
            betas = _numeric(self.betas, "betas", src)
            if betas.ndim > 1 and max(betas.shape[:-1]) > 1:
                raise InputError(src, "betas", "one shape vector (B,)", f"shape {betas.shape}")
            betas = betas.ravel()
            check_finite(betas, "betas", src)
            object.__setattr__(self, "betas", betas)
        for name in ("height", "mass"):
            val = getattr(self, name)
            if val is not None:
                object.__setattr__(self, name, check_subject(name, val, src))

    def __repr__(self) -> str:
        # The arrays are thousands of numbers: a summary, not the dataclass dump.
        has = [n for n in ("joints", "contacts", "confidence") if getattr(self, n) is not None]
        subject = "".join(
            f", {n} {v:g} {u}"
            for n, v, u in (("height", self.height, "m"), ("mass", self.mass, "kg"))
            if v is not None
        )
        lost = int(self.missing.sum())
        return (
            f"Motion({self.source!r}: {self.n_frames} frames at {self.fps:g} fps"
            f"{', with ' + ', '.join(has) if has else ''}{subject}"
            f"{f', {lost} missing' if lost else ''})"
        )

    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return int(self.poses.shape[0])

    @property
    def missing(self) -> np.ndarray:
        """(T,) bool: frames whose pose or pelvis holds NaN."""
        return np.isnan(self.poses).any(axis=(1, 2)) | np.isnan(self.pelvis).any(axis=1)

    @property
    def dt(self) -> float:
        """Time step [s]."""
        return 1.0 / self.fps

    def slice(self, start: int, stop: int | None = None) -> Motion:
        """Frames ``start:stop`` as a new motion."""
        s = np.s_[start:stop]
        cut: dict[str, Any] = {
            k: (None if getattr(self, k) is None else getattr(self, k)[s])
            for k in ("contacts", "joints", "confidence")
        }
        return replace(self, poses=self.poses[s], pelvis=self.pelvis[s], **cut)

    def resample(self, fps: float) -> Motion:
        """The motion at another frame rate over the same time span.

        Rotations are interpolated by slerp per joint, the pelvis and joints
        linearly, labels and confidences by the nearest frame. Frames of the new
        rate that coincide with old ones (an integer up-sampling) are the old
        frames exactly. Missing (NaN) frames must be filled first.

        Args:
            fps: New frame rate [1/s].

        Raises:
            InputError: For a non-positive rate or a motion with missing frames.
        """
        from scipy.spatial.transform import Rotation, Slerp

        fps = check_positive(fps, "fps", self.source, "a positive frame rate")
        if self.missing.any():
            raise InputError(
                self.source,
                "poses",
                "no missing (NaN) frames to resample",
                f"{int(self.missing.sum())} missing frames",
            )
        T = self.n_frames
        k = np.arange(int(np.floor((T - 1) * fps / self.fps + 1e-9)) + 1)
        tn = k * (self.fps / fps)  # new sample times in old frame units
        if T == 1:
            return replace(self, fps=float(fps))
        told = np.arange(T)
        poses = np.stack(
            [
                Slerp(told, Rotation.from_rotvec(self.poses[:, j]))(tn).as_rotvec()
                for j in range(self.poses.shape[1])
            ],
            axis=1,
        )

        def lerp(a: np.ndarray) -> np.ndarray:
            flat = a.reshape(T, -1)
            return np.stack([np.interp(tn, told, c) for c in flat.T], axis=1).reshape(
                (len(tn), *a.shape[1:])
            )

        nearest = np.clip(np.round(tn).astype(int), 0, T - 1)
        exact = np.abs(tn - np.round(tn)) < 1e-9
        poses[exact] = self.poses[nearest[exact]]
        return replace(
            self,
            poses=poses,
            pelvis=lerp(self.pelvis),
            fps=float(fps),
            contacts=None if self.contacts is None else self.contacts[nearest],
            joints=None if self.joints is None else lerp(self.joints),
            confidence=None if self.confidence is None else self.confidence[nearest],
        )

    def with_contacts(self, contacts: np.ndarray | None) -> Motion:
        """The same motion with other contact labels (validated)."""
        return replace(self, contacts=contacts)

    def to_dict(self) -> dict[str, np.ndarray]:
        """The motion-file keys of DESIGN.md §9 (optional keys only when set)."""
        out: dict[str, np.ndarray] = {
            "fps": np.asarray(self.fps),
            "poses": self.poses,
            "pelvis": self.pelvis,
        }
        for k in ("contacts", "joints", "betas", "height", "mass", "confidence"):
            v = getattr(self, k)
            if v is not None:
                out[k] = np.asarray(v)
        return out

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the motion file (``.npz``) atomically."""
        return atomic_savez(path, **self.to_dict())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Motion:
        """Read a physdyn motion (or result) file.

        Raises:
            InputError: If the file is missing, is not a readable ``.npz`` (the
                error says what it is), holds an object array, lacks ``poses``,
                ``pelvis`` or ``fps``, or has a field the constructor rejects.
        """
        path = Path(path)
        if not path.is_file():
            raise InputError(str(path), "(file)", "an existing .npz motion file", "no such file")
        data = load_npz(path, "a physdyn motion .npz (poses, pelvis, fps)")
        for key in ("poses", "pelvis", "fps"):
            if key not in data:
                raise InputError(
                    str(path),
                    key,
                    "a physdyn motion file with poses, pelvis, fps",
                    f"keys {sorted(data)}",
                )
        opt = {
            k: data[k]
            for k in ("contacts", "joints", "betas", "confidence", "height", "mass")
            if k in data
        }
        return cls(
            poses=data["poses"], pelvis=data["pelvis"], fps=data["fps"], source=str(path), **opt
        )


def _check_magnitude(a: np.ndarray, limit: float, field: str, source: str, unit: str) -> None:
    """Every entry of ``a`` within +-``limit`` (NaN passes: a missing frame)."""
    size = np.abs(np.nan_to_num(a, nan=0.0))
    bad = size > limit
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        where = f"frame {idx[0]}" + (f", joint {idx[1]}" if len(idx) > 2 else "")
        raise InputError(
            source,
            field,
            f"values within +-{limit:g} {unit}",
            f"{a[idx]:.3g} at {where} ({int(bad.any(axis=-1).sum())} such)",
        )


def check_subject(name: str, value: Any, source: str) -> float:
    """A subject's ``"height"`` [m] or ``"mass"`` [kg]: one number in its plausible range.

    Args:
        name: ``"height"`` (:data:`STATURE_RANGE`) or ``"mass"`` (:data:`MASS_RANGE`).
        value: A number or a one-element array (as stored in an ``.npz``).
        source: The file or argument, for the error.

    Returns:
        The value as a float.

    Raises:
        InputError: Text, several values, NaN, or a value outside the range.
    """
    bounds, unit = (STATURE_RANGE, "m") if name == "height" else (MASS_RANGE, "kg")
    val = check_positive(value, name, source)
    _check_range(val, bounds, name, source, unit)
    return val


def _check_range(
    value: float, bounds: tuple[float, float], field: str, source: str, unit: str
) -> None:
    lo, hi = bounds
    if not lo <= value <= hi:
        raise InputError(source, field, f"a value in [{lo:g}, {hi:g}] {unit}", f"{value:g}")


def _numeric(value: object, field: str, source: str) -> np.ndarray:
    """``value`` as a float64 array, or InputError for ragged or non-numeric input."""
    try:
        arr = np.asarray(value)
    except ValueError as exc:  # numpy refuses ragged nested lists
        raise InputError(
            source, field, "a numeric array", "ragged nested sequences (rows of different lengths)"
        ) from exc
    if arr.dtype.kind not in "biuf":
        raise InputError(source, field, "a numeric array", describe_value(arr))
    return arr.astype(np.float64)


def _rotvec_from_matrices(R: np.ndarray, source: str) -> np.ndarray:
    """(T, J, 3) axis-angle from (T, J, 3, 3) rotation matrices.

    A frame with a NaN matrix becomes a missing (NaN) frame rather than feeding
    NaN to an SVD; a finite matrix that is not a rotation (det <= 0) is an error.
    """
    from scipy.spatial.transform import Rotation

    T, J = R.shape[:2]
    check_finite(np.where(np.isnan(R), 0.0, R), "poses", source)  # inf is never missing data
    out = np.full((T, J, 3), np.nan)
    ok = ~np.isnan(R).any(axis=(1, 2, 3))
    det = np.linalg.det(R[ok])
    if (det <= 1e-6).any():
        t, j = (int(i) for i in np.argwhere(det <= 1e-6)[0])
        frame = int(np.flatnonzero(ok)[t])
        raise InputError(
            source,
            "poses",
            "rotation matrices (det +1)",
            f"a matrix with det {det[t, j]:.3g} at frame {frame}, joint {j}",
        )
    out[ok] = Rotation.from_matrix(R[ok].reshape(-1, 3, 3)).as_rotvec().reshape(-1, J, 3)
    return out
