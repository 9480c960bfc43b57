"""4D-Humans / PHALP tracking output (``out_list.pkl`` / PHALP ``.pkl`` joblib dicts).

File layout: a dict ``frame path -> record``; each record holds per-person
lists: ``smpl`` (dicts with ``global_orient`` (1, 3, 3), ``body_pose`` (23, 3, 3)
rotation matrices in the **camera frame**, ``betas`` (10,)), ``camera`` (3,) the
SMPL translation in the camera frame, ``3d_joints`` (45, 3) body keypoints
relative to that translation, ``2d_joints`` (90,), ``conf``, ``tid`` (track
ids), ``size`` ([H, W] of the video) and ``time`` (a frame counter).

Focal-length convention (checked on the bundled clip by re-projecting
``3d_joints + camera`` onto ``2d_joints``): the stored translation was computed
with ``f_stored = 5000 / 256 * max(H, W)`` pixels on the full image, principal
point at the image centre — the same number for PHALP (focal 5000 on its
256-pixel render) and for the 4D-Humans demo (``scaled_focal_length``). That
lens is a strong telephoto (37500 px for 1080p), so people sit ~100 m away, and
the estimator's per-frame depth noise is magnified as much: read so, the real
walk in ``../shared/data`` has its pelvis jump at up to 82 m/s between frames
(5.1 m/s at the diagonal's focal length, 3.7 at 1500 px), and ``physdyn refine``
resets 40 % of its frames. A float ``f`` (the real camera's focal length in
pixels of the full image) rescales the depth ``tz -> tz * f / f_stored``;
``tx, ty`` are kept, which preserves the image projection of the root
(``x / z * f`` is unchanged) and the body's metric size. When the camera's is
not known, ``focal="diagonal"`` (the default) takes the video's diagonal in
pixels, ``hypot(H, W)`` (2203 px for 1080p: a 47 degree horizontal field of
view), the usual guess of video human-motion pipelines for an unknown camera; a
phone's main camera is wider (the tests use 1500 px for the 1080p clips). Read
at 2203 px, both real tracks refine on every frame (measured: root residual 173
and 234 N, against 147 and 172 N at 1500 px). ``focal="phalp"`` or
``"4dhumans"`` keeps the stored depths.

3D keypoints: the 45 keypoints are **not** SMPL's 24 joints: the first 25 are
OpenPose BODY_25 (nose, neck, right shoulder ... right heel), the other 20 the
HMR2 extra joints. They are returned in world coordinates on
:class:`PhalpTrack`; ``Motion.joints`` stays None.

World frame: the OpenCV camera frame (or the given camera trajectory) turned y
up by :func:`physdyn.frontend.camera_to_world_pose`; gravity is not known from
a single camera, so level with :func:`physdyn.frontend.fit_floor` (``--scene auto``).

Frame rate: ``time`` is a frame counter, not seconds, so the rate cannot be
read from the file: ``fps`` defaults to 30 and should be given.

Gaps: records before the track's first and after its last appearance are
skipped (the track starts/ends there). A frame inside that range without the
track is a gap: ``gaps="error"`` (default) raises, ``gaps="interpolate"`` fills
it (positions linearly, rotations by normalised matrix blending) with
confidence 0, ``gaps="skip"`` drops it (the time base is then uneven; a warning
says so). A record whose rotations or translation hold NaN/inf is a frame the
estimator lost: it is read as a missing frame (NaN pose and pelvis, confidence 0,
with a warning), as is a gap next to one (nothing to blend from).
"""

from __future__ import annotations

import os
import pickle
import struct
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from physdyn import frontend
from physdyn.errors import InputError, check_positive, describe_value
from physdyn.formats._smpl import fk, rest_pelvis
from physdyn.formats.trajectory import load_camera
from physdyn.frontend import (
    SCALE_CONTRAST,
    WorldFrame,
    camera_to_world_points,
    camera_to_world_pose,
    invert_poses,
)
from physdyn.io import describe_file
from physdyn.motion import MAX_DISTANCE, Motion

__all__ = [
    "FOCAL_CONVENTIONS",
    "OPENPOSE25",
    "PhalpTrack",
    "focal_length",
    "is_phalp",
    "load_records",
    "read_phalp",
    "read_phalp_track",
    "stored_focal",
]

#: Names of the first 25 of the 45 keypoints (OpenPose BODY_25 order).
OPENPOSE25: tuple[str, ...] = (
    "nose", "neck", "right_shoulder", "right_elbow", "right_wrist", "left_shoulder",
    "left_elbow", "left_wrist", "mid_hip", "right_hip", "right_knee", "right_ankle",
    "left_hip", "left_knee", "left_ankle", "right_eye", "left_eye", "right_ear", "left_ear",
    "left_big_toe", "left_small_toe", "left_heel", "right_big_toe", "right_small_toe",
    "right_heel",
)  # fmt: skip

#: Keypoint indices of the sole points: left heel, left big toe, right heel, right big toe.
SOLE_KEYPOINTS = (21, 19, 24, 22)

Focal = Literal["diagonal", "phalp", "4dhumans"] | float
#: The names ``focal`` takes besides a number [px] (the module docstring says what each is).
FOCAL_CONVENTIONS = ("diagonal", "phalp", "4dhumans")


def stored_focal(size: tuple[int, int] | np.ndarray) -> float:
    """Focal length [px] the stored ``camera`` translation assumes: 5000 / 256 * max(H, W)."""
    return 5000.0 / 256.0 * float(max(size))


def focal_length(focal: Focal, size: tuple[int, int] | np.ndarray) -> float:
    """The focal length [px] a ``focal`` option means for a video of ``size`` (H, W) [px].

    Args:
        focal: A focal length [px], ``"diagonal"`` (``hypot(H, W)``) or a stored
            convention, ``"phalp"`` / ``"4dhumans"`` (:func:`stored_focal`).
        size: (H, W) of the video [px].

    Warns:
        UserWarning: A focal length whose horizontal field of view is below 1 or
            above 150 degrees.

    Raises:
        InputError: An unknown name, or a focal length that is not positive.
    """
    if isinstance(focal, str):
        if focal not in FOCAL_CONVENTIONS:
            expected = ", ".join(repr(c) for c in FOCAL_CONVENTIONS) + " or a focal length [px]"
            raise InputError("focal", "focal", expected, repr(focal))
        return float(np.hypot(*size)) if focal == "diagonal" else stored_focal(size)
    f = float(focal)
    if not np.isfinite(f) or f <= 0:
        raise InputError("focal", "focal", "a positive focal length [px]", repr(focal))
    fov = float(np.degrees(2.0 * np.arctan(0.5 * size[1] / f)))
    if not 1.0 <= fov <= 150.0:  # no lens: another unit, or a crop's focal length
        warnings.warn(
            f"a focal length of {f:g} px gives the {size[1]} x {size[0]} video a horizontal "
            f"field of view of {fov:.3g} deg: it should be in pixels of the full image",
            stacklevel=3,
        )
    return f


#: A scale the planted feet find this many times the one given, or less than its
#: inverse, gets a warning.
SCALE_MISMATCH = 1.5


@dataclass(frozen=True, eq=False)
class PhalpTrack:
    """One tracked person read from a PHALP / 4D-Humans file.

    Attributes:
        motion: World-frame :class:`~physdyn.motion.Motion` (joints None).
        frames: (T,) index of each motion frame among the file's records (sorted by time).
        frame_paths: The records' keys (frame image paths), one per motion frame.
        keypoints: (T, 45, 3) world keypoints [m] (OpenPose BODY_25 + 20 extras).
        image_size: (H, W) of the video [px].
        focal: Focal length used for the depth [px].
        track: The track id read.
        filled: (T,) bool, True where a gap was interpolated.
        camera_scale: Metres per unit of the camera trajectory's translation used.
        scale_found: With a moving camera, :func:`physdyn.frontend.camera_scale`'s
            ``(scale, contrast)`` of the trajectory from the track's planted feet.
    """

    motion: Motion
    frames: np.ndarray
    frame_paths: tuple[str, ...]
    keypoints: np.ndarray
    image_size: tuple[int, int]
    focal: float
    track: int
    filled: np.ndarray
    camera_scale: float = 1.0
    scale_found: tuple[float, float] | None = None

    @property
    def sole_points(self) -> np.ndarray:
        """(T, 4, 3) world heel and big-toe keypoints [m]: l-heel, l-toe, r-heel, r-toe."""
        return self.keypoints[:, list(SOLE_KEYPOINTS)]


def _load(path: Path) -> Any:
    if not path.is_file():
        raise InputError(
            str(path), "(file)", "an existing PHALP / 4D-Humans .pkl file", "no such file"
        )
    try:
        import joblib

        return joblib.load(path)
    except (
        EOFError,
        pickle.UnpicklingError,
        ValueError,
        KeyError,
        IndexError,
        struct.error,  # a file of a few bytes: joblib reads its header
        AttributeError,
        ImportError,
    ) as exc:
        what = describe_file(path)
        if what.startswith(("a pickle", "a zlib")):  # the right kind of file, cut or damaged
            what = f"a truncated or corrupt file ({type(exc).__name__}: {exc})"
        raise InputError(str(path), "(file)", "a complete joblib/pickle file", what) from exc


def is_phalp(obj: Any) -> bool:
    """True for a loaded object shaped like PHALP output (records with ``smpl``)."""
    recs = list(obj.values()) if isinstance(obj, dict) else obj if isinstance(obj, list) else []
    return bool(recs) and all(isinstance(r, dict) for r in recs[:3]) and "smpl" in recs[0]


def load_records(path: str | os.PathLike[str]) -> list[tuple[str, dict]]:
    """The records of a PHALP file as ``(frame key, record)`` sorted by ``time``."""
    path = Path(path)
    obj = _load(path)
    if not is_phalp(obj):
        raise InputError(
            str(path),
            "(records)",
            "a dict frame -> record with 'smpl', 'camera'",
            f"{type(obj).__name__}",
        )
    items = list(obj.items()) if isinstance(obj, dict) else [(str(i), r) for i, r in enumerate(obj)]
    times = [_checked_record(path, str(key), rec, i) for i, (key, rec) in enumerate(items)]
    order = sorted(range(len(items)), key=lambda i: (times[i], i))
    return [items[i] for i in order]


def _checked_record(path: Path, key: str, rec: Any, i: int) -> float:
    """A record's ``time`` (default its index), after checking its ``tid`` list.

    Raises:
        InputError: A record that is not a dict, a ``time`` that is not a number or
            a ``tid`` that is not a list of track ids, naming the record.
    """
    if not isinstance(rec, dict):
        raise InputError(str(path), key, "a record dict with 'smpl', 'camera'", describe_value(rec))
    try:
        time = float(np.asarray(rec.get("time", i), dtype=np.float64).reshape(()))
    except (TypeError, ValueError):
        raise InputError(
            str(path), f"{key}: time", "a frame counter (a number)", describe_value(rec["time"])
        ) from None
    tid = rec.get("tid", [])
    try:
        ok = all(float(np.asarray(t).ravel()[0]).is_integer() for t in tid)
    except (TypeError, ValueError, IndexError):
        ok = False
    if not ok or isinstance(tid, (str, bytes)):
        raise InputError(
            str(path), f"{key}: tid", "a list of track ids (integers), one per person", repr(tid)
        )
    return time


def _tids(rec: dict) -> list[int]:
    tid = rec.get("tid", [])
    return [int(np.asarray(t).ravel()[0]) for t in tid] if len(tid) else []


def _numbers(path: Path, key: str, value: Any, name: str, n: int | None, what: str) -> np.ndarray:
    """``value`` as n (None: >= 1) float64 numbers in any shape, or InputError naming the field."""
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(str(path), f"{key}: {name}", what, describe_value(value)) from None
    if a.size != n if n is not None else a.size < 1:
        raise InputError(str(path), f"{key}: {name}", what, f"shape {a.shape}")
    return a.reshape(-1)


def _entry(path: Path, key: str, rec: dict, name: str, i: int, n: int, what: str) -> np.ndarray:
    """Person i's ``name`` in a record as n float64 numbers (:func:`_numbers`)."""
    return _numbers(path, key, _field(path, key, rec, name, i), name, n, what)


def _smpl(path: Path, key: str, smpl: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A record's SMPL entry: global_orient (3, 3), body_pose (23, 3, 3), betas (B,)."""
    if not isinstance(smpl, dict) or not {"global_orient", "body_pose"} <= set(smpl):
        found = f"keys {sorted(smpl)}" if isinstance(smpl, dict) else describe_value(smpl)
        raise InputError(
            str(path), f"{key}: smpl", "a dict with global_orient, body_pose (and betas)", found
        )
    go = _numbers(path, key, smpl["global_orient"], "smpl.global_orient", 9, "a (3, 3) rotation")
    bp = _numbers(path, key, smpl["body_pose"], "smpl.body_pose", 207, "(23, 3, 3) rotations")
    betas = _numbers(path, key, smpl.get("betas", np.zeros(10)), "smpl.betas", None, "numbers")
    return go.reshape(3, 3), bp.reshape(23, 3, 3), betas


def _field(path: Path, key: str, rec: dict, name: str, i: int) -> Any:
    try:
        return rec[name][i]
    except (KeyError, IndexError, TypeError) as exc:
        raise InputError(
            str(path), f"{key}: {name}", f"an entry for person {i}", "missing"
        ) from exc


def _blend(a: np.ndarray, b: np.ndarray, w: float) -> np.ndarray:
    M = (1 - w) * a + w * b
    U, _, Vt = np.linalg.svd(M)
    d = np.sign(np.linalg.det(U @ Vt))
    U[..., :, 2] *= d[..., None]
    return U @ Vt


def read_phalp_track(
    path: str | os.PathLike[str],
    track: int | None = None,
    camera: str | os.PathLike[str] | np.ndarray | None = None,
    focal: Focal = "diagonal",
    fps: float = 30.0,
    gaps: Literal["error", "interpolate", "skip"] = "error",
    world: WorldFrame | np.ndarray = "opencv",
    camera_start: float | None = None,
    camera_stride: int = 1,
    camera_scale: float | Literal["auto"] = 1.0,
) -> PhalpTrack:
    """Read one person's track from a PHALP / 4D-Humans pickle.

    Args:
        path: The ``.pkl`` (joblib or plain pickle).
        track: Track id (``tid``); default the first person of the first record
            that has one.
        camera: None (static camera = world), world-to-camera extrinsics
            (N, 4, 4) array or ``.npy``, a TUM/DROID camera-to-world text
            file, or a DROID-SLAM reconstruction folder. Extrinsics need one pose
            per record of the file; a TUM file or DROID-SLAM folder with another
            number of poses (key frames) is resampled at the records by its
            timestamps, see :mod:`physdyn.formats.trajectory`.
        focal: The real focal length [px], ``"diagonal"`` (the video's diagonal
            in pixels, a guess for an unknown camera) or ``"phalp"`` /
            ``"4dhumans"`` (keep the stored depths); see the module docstring.
        fps: Frame rate of the video [1/s] (not stored in the file).
        gaps: Policy for frames inside the track where the person is missing.
        world: Frame of the camera trajectory's world, see
            :func:`physdyn.frontend.world_rotation`.
        camera_start: Timestamp [s] of the video's first frame in a TUM
            ``camera`` file (default: its timestamps count from the video's start).
        camera_stride: Video frames per frame index of a ``camera`` timed in frame
            indices (DROID-SLAM's ``--stride``), see
            :func:`physdyn.formats.trajectory.load_camera`.
        camera_scale: Metres per unit of the ``camera``'s translation: 1 for a
            metric trajectory (motion capture, a SLAM with depth or IMU); a
            monocular SLAM run has none of its own, and ``"auto"`` takes the one
            under which the track's planted feet stay put
            (:func:`physdyn.frontend.camera_scale`, on the SMPL feet in the camera
            frame, metric with the real ``focal``).

    Returns:
        The :class:`PhalpTrack`.

    Raises:
        InputError: Truncated file, no person in any record, unknown track, a
            gap with ``gaps="error"``, camera length mismatch.
    """
    path = Path(path)
    fps = check_positive(fps, "fps", str(path), "the video's frame rate (a positive number)")
    if gaps not in ("error", "interpolate", "skip"):
        raise InputError("gaps", "gaps", "'error', 'interpolate' or 'skip'", repr(gaps))
    if track is not None and (isinstance(track, bool) or not isinstance(track, int | np.integer)):
        raise InputError("track", "track", "a track id (an integer)", repr(track))
    recs = load_records(path)
    if track is None:
        first = next((t for _, r in recs for t in _tids(r)[:1]), None)
        if first is None:
            raise InputError(
                str(path),
                "smpl",
                "at least one record with a person",
                f"{len(recs)} records, none with a person",
            )
        track = first
    where = [(_tids(r).index(track) if track in _tids(r) else -1) for _, r in recs]
    present = [i for i, w in enumerate(where) if w >= 0]
    if not present:
        found = sorted({t for _, r in recs for t in _tids(r)})
        raise InputError(str(path), "tid", f"track {track}", f"tracks {found}")
    span = list(range(present[0], present[-1] + 1))
    missing = [i for i in span if where[i] < 0]
    if missing and gaps == "error":
        raise InputError(
            str(path),
            "smpl",
            f"track {track} in every frame of its span",
            f"missing in {len(missing)} frames, first {recs[missing[0]][0]!r}",
            hint="pass gaps='interpolate' or gaps='skip'; physdyn refine --gaps interpolate",
        )
    E = load_camera(camera, frames=len(recs), fps=fps, start=camera_start, stride=camera_stride)
    if E is not None and len(E) != len(recs):
        raise InputError(
            str(camera) if not isinstance(camera, np.ndarray) else "camera",
            "extrinsics",
            f"{len(recs)} camera poses (one per record of {path.name})",
            f"{len(E)}",
            hint="extrinsics are read pose by pose: give one per video frame, or a TUM "
            "text trajectory, which is resampled at the frames by its timestamps",
        )
    use = present if gaps == "skip" else span
    if missing and gaps == "skip":
        warnings.warn(
            f"{path}: skipped {len(missing)} frames where track {track} is missing; "
            "the time base of the motion is uneven",
            stacklevel=2,
        )

    # Gather the present frames.
    n = len(recs)
    Rg = np.zeros((n, 24, 3, 3))
    tr = np.zeros((n, 3))
    kp = np.zeros((n, 45, 3))
    conf = np.zeros(n)
    betas = []
    size = None
    for i in present:
        key, rec = recs[i]
        w = where[i]
        go, bp, b = _smpl(path, key, _field(path, key, rec, "smpl", w))
        Rg[i, 0], Rg[i, 1:] = go, bp
        betas.append(b)
        cam = _entry(path, key, rec, "camera", w, 3, "a (3,) translation")
        if cam[2] <= 0:  # NaN passes: a lost frame
            raise InputError(
                str(path),
                f"{key}: camera",
                "a depth z > 0 (the person in front of the camera)",
                f"{cam}",
            )
        tr[i] = cam
        if "3d_joints" in rec:
            kp[i] = _entry(path, key, rec, "3d_joints", w, 135, "(45, 3) joints").reshape(45, 3)
        conf[i] = _entry(path, key, rec, "conf", w, 1, "one score")[0] if "conf" in rec else 1.0
        if size is None and "size" in rec:
            hw = _entry(path, key, rec, "size", w, 2, "[H, W] [px]")
            if not (np.isfinite(hw).all() and (hw >= 1).all()):
                raise InputError(str(path), f"{key}: size", "[H, W] of the video, >= 1 px", f"{hw}")
            size = (int(hw[0]), int(hw[1]))
    sizes = [b.size for b in betas]
    if len(set(sizes)) > 1:
        j = next(j for j, n in enumerate(sizes) if n != sizes[0])
        raise InputError(
            str(path),
            f"{recs[present[j]][0]}: smpl.betas",
            f"{sizes[0]} shape numbers, as in the track's first record",
            f"{sizes[j]}",
        )
    if size is None:
        raise InputError(str(path), "size", "the video size [H, W] in some record", "missing")
    # A record with NaN/inf rotations or translation is a frame the estimator lost:
    # all NaN, so the motion has a missing frame there (not NaN fed to an SVD).
    bad = np.zeros(n, dtype=bool)
    bad[present] = ~(np.isfinite(Rg[present]).all(axis=(1, 2, 3)) & np.isfinite(tr[present]).all(1))
    if bad.any():
        warnings.warn(
            f"{path}: NaN/inf in the smpl or camera of {int(bad.sum())} records (first "
            f"{recs[int(np.flatnonzero(bad)[0])][0]!r}); they are read as missing frames",
            stacklevel=2,
        )
        Rg[bad], tr[bad], kp[bad], conf[bad] = np.nan, np.nan, np.nan, 0.0
    f = focal_length(focal, size)
    tr[:, 2] *= f / stored_focal(size)
    deepest = float(np.nanmax(tr[:, 2], initial=0.0))
    if deepest > MAX_DISTANCE:  # said of the focal length, not of the motion it made
        raise InputError(
            "focal",
            "focal",
            f"a focal length [px] that puts the person within {MAX_DISTANCE:g} m",
            f"{f:g} px, {deepest:.3g} m away",
        )

    filled = np.zeros(n, dtype=bool)
    for i in missing if gaps == "interpolate" else []:
        lo = max(p for p in present if p < i)
        hi = min(p for p in present if p > i)
        if bad[lo] or bad[hi]:
            bad[i] = True  # nothing to blend from: stays missing (NaN)
            Rg[i], tr[i], kp[i] = np.nan, np.nan, np.nan
            continue
        s = (i - lo) / (hi - lo)
        Rg[i] = _blend(Rg[lo], Rg[hi], s)
        tr[i] = (1 - s) * tr[lo] + s * tr[hi]
        kp[i] = (1 - s) * kp[lo] + s * kp[hi]
        filled[i] = True
    idx = np.asarray(use)
    Rg, tr, kp, conf, filled = Rg[idx], tr[idx], kp[idx], conf[idx], filled[idx]

    # Pelvis in the camera: SMPL rotates the root about J0, so pelvis = transl + J0.
    p_c = tr + rest_pelvis()
    scale, fitted = 1.0, None
    if E is not None:
        camera_name = str(camera) if isinstance(camera, str | os.PathLike) else "camera"
        c2w = invert_poses(E[idx])  # its centres scale with its translation
        feet_c = fk(Rg, p_c)[:, [10, 11]]  # SMPL's feet in the camera frame [m]
        fitted = frontend.camera_scale(feet_c, c2w, fps)
        if not np.isfinite(fitted[0]):
            fitted = None
        if camera_scale == "auto":
            if fitted is None or fitted[1] < SCALE_CONTRAST:
                raise InputError(
                    camera_name,
                    "camera_scale",
                    "a camera that moves enough for its scale to show in the planted feet "
                    f"(halving or doubling it moving them {SCALE_CONTRAST:g}x as much)",
                    "no motion" if fitted is None else f"{fitted[1]:.2f}x at {fitted[0]:.3g}",
                    hint="give the scale: camera_scale= (physdyn refine --camera-scale S)",
                )
            scale = fitted[0]
        else:
            scale = check_positive(
                camera_scale, "camera_scale", str(path), "metres per unit (a positive number)"
            )
            if fitted is not None and fitted[1] >= SCALE_CONTRAST:
                ratio = fitted[0] / scale
                if not 1 / SCALE_MISMATCH < ratio < SCALE_MISMATCH:
                    warnings.warn(
                        f"{path}: the planted feet stay put with the camera trajectory's "
                        f"translation scaled by {fitted[0]:.3g}, not the {scale:g} given: a "
                        "monocular SLAM trajectory has no scale of its own; "
                        "camera_scale='auto' (physdyn refine --camera-scale auto) uses "
                        f"{fitted[0]:.3g}",
                        stacklevel=2,
                    )
        E = E.copy()
        E[:, :3, 3] *= scale
        far = scale * float(np.abs(c2w[:, :3, 3]).max())  # camera centres [m]
        if far > MAX_DISTANCE:
            scaled = "" if scale == 1.0 else f" at camera_scale {scale:g}"
            raise InputError(
                camera_name,
                "translation",
                f"camera positions within {MAX_DISTANCE:g} m of the origin",
                f"{far:.3g} m{scaled}",
            )
    R_wc = None if E is None else E[idx, :3, :3]
    T_wc = None if E is None else E[idx, :3, 3]
    R_w, p_w = camera_to_world_pose(Rg[:, 0], p_c, R_wc, T_wc, world=world)
    Rall = Rg.copy()
    Rall[:, 0] = R_w
    kp_w = camera_to_world_points(kp + tr[:, None, :], R_wc, T_wc, world=world)
    motion = Motion(
        poses=Rall,
        pelvis=p_w,
        fps=fps,
        confidence=np.clip(conf, 0.0, 1.0),
        betas=np.mean(betas, axis=0) if betas else None,
        source=_span(path, track, idx, recs),
    )
    return PhalpTrack(
        motion=motion,
        frames=idx,
        frame_paths=tuple(recs[i][0] for i in idx),
        keypoints=kp_w,
        image_size=size,
        focal=f,
        track=int(track),
        filled=filled,
        camera_scale=scale,
        scale_found=fitted,
    )


def _span(path: Path, track: int, idx: np.ndarray, recs: list[tuple[str, dict]]) -> str:
    """The motion's source: the file, with its track and records where it is not all.

    Labels and camera trajectories count the file's records, so a track that starts
    late or shares the file says which records it holds.
    """
    people = sorted({t for _, r in recs for t in _tids(r)})
    if people == [track] and len(idx) == len(recs):
        return str(path)
    return f"{path} (track {track} of {people}, records {idx[0]}-{idx[-1]} of {len(recs)})"


def read_phalp(path: str | os.PathLike[str], **options: Any) -> Motion:
    """Read a PHALP / 4D-Humans track as a world-frame Motion (see :func:`read_phalp_track`)."""
    return read_phalp_track(path, **options).motion
