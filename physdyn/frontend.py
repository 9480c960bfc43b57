"""Kinematic front-end: camera frame -> world, SLAM alignment, floor, smoothing.

Conventions (DESIGN.md §2, §7):

* physdyn world: y up, metres. Cameras are OpenCV cameras: x right, y down,
  z forward. Extrinsics ``[R | T]`` map world to camera: ``x_c = R x_w + T``.
* The OpenCV -> y-up conversion happens in exactly one place,
  :func:`world_rotation`: a monocular SLAM world (DROID-SLAM, ORB-SLAM) is the
  first camera's frame, so its "up" is -y; :data:`CV_TO_WORLD` (a 180° turn
  about x: (x, y, z) -> (x, -y, -z)) makes it y up. With no camera trajectory at
  all the camera frame itself is the SLAM world. Gravity is still unknown then
  (the camera may be tilted): :func:`fit_floor` + :func:`level_to_floor` fix it.
* A camera-to-world trajectory (TUM / DROID ``tx ty tz qx qy qz qw``) is
  inverted first with :func:`invert_poses`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Literal

import numpy as np
from scipy.spatial.transform import Rotation

from physdyn.errors import InputError, check_shape
from physdyn.transforms import Similarity, umeyama

if TYPE_CHECKING:
    from physdyn.motion import Motion
    from physdyn.scene import Scene

__all__ = [
    "CV_TO_WORLD",
    "ESTIMATE_SMOOTHING",
    "FOOTHOLD_RISE",
    "ZERO_LAG_SMOOTHING",
    "FloorFit",
    "Foothold",
    "OneEuroFilter",
    "align_trajectory",
    "associate",
    "ate_rmse",
    "auto_scene",
    "camera_scale",
    "camera_to_world_points",
    "camera_to_world_pose",
    "estimate_smoothing",
    "find_footholds",
    "fit_floor",
    "foot_points",
    "foothold_scene",
    "geometric_median",
    "handeye",
    "interpolate_poses",
    "invert_poses",
    "level_on_fitted_floor",
    "level_to_floor",
    "levelling",
    "reject_outliers",
    "smooth_estimate",
    "smooth_motion",
    "torso_up",
    "transform_motion",
    "world_rotation",
]

#: (3, 3) rotation from an OpenCV frame (y down, z forward) to a y-up frame:
#: 180° about x. Its own inverse.
CV_TO_WORLD = np.diag([1.0, -1.0, -1.0])

WorldFrame = Literal["opencv", "y_up"]


# ----------------------------------------------------------------- camera -> world
def world_rotation(world: WorldFrame | np.ndarray) -> np.ndarray:
    """(3, 3) rotation from the extrinsics' world frame to the physdyn world.

    Args:
        world: ``"opencv"`` when the extrinsics' world is a camera-like frame
            with y down (monocular SLAM, or no trajectory at all): returns
            :data:`CV_TO_WORLD`. ``"y_up"`` when that world is already y up
            (identity). Or an explicit (3, 3) rotation.

    Returns:
        The (3, 3) float64 rotation ``W``: physdyn world = ``W`` extrinsics' world.

    Raises:
        InputError: An unknown name, or a matrix that is not (3, 3), not finite or
            not a proper rotation (orthonormal within 1e-6, determinant +1).
    """
    if isinstance(world, str):
        if world == "opencv":
            return CV_TO_WORLD.copy()
        if world == "y_up":
            return np.eye(3)
        raise InputError("world", "world", "'opencv', 'y_up' or a (3, 3) rotation", repr(world))
    W = check_shape(world, (3, 3), "world", "world")
    off = float(np.abs(W.T @ W - np.eye(3)).max())
    det = float(np.linalg.det(W))
    if off > 1e-6 or det < 0.0:
        raise InputError(
            "world",
            "world",
            "a proper rotation (R^T R = I within 1e-6, determinant +1)",
            f"max |R^T R - I| = {off:.3g}, determinant {det:.6g}",
        )
    return W


def invert_poses(poses: np.ndarray) -> np.ndarray:
    """Invert rigid transforms: (N, 4, 4) or (4, 4) -> the same shape.

    Camera-to-world <-> world-to-camera: ``[R | t]^-1 = [R^T | -R^T t]``.

    Args:
        poses: (N, 4, 4) or (4, 4) rigid transforms (any leading axes; the rotation
            block is assumed orthonormal, only transposed).

    Returns:
        The inverses, float64, of the same shape; the last row is (0, 0, 0, 1).

    Raises:
        InputError: Trailing axes other than (4, 4).
    """
    P = np.asarray(poses, dtype=np.float64)
    if P.shape[-2:] != (4, 4):
        raise InputError("poses", "poses", "rigid transforms (N, 4, 4)", f"shape {P.shape}")
    R = P[..., :3, :3]
    t = P[..., :3, 3]
    out = np.zeros_like(P)
    Rt = np.swapaxes(R, -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ab,...b->...a", Rt, t)
    out[..., 3, 3] = 1.0
    return out


def interpolate_poses(times: np.ndarray, poses: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Rigid poses resampled in time: translation linear, rotation by slerp.

    Each output pose is the interpolation between the two samples around its time:
    ``t(s) = (1 - w) t_k + w t_k+1`` and ``R(s) = R_k exp(w log(R_k^T R_k+1))``
    with ``w = (s - s_k) / (s_k+1 - s_k)``; times outside ``[times[0], times[-1]]``
    take the nearest end pose.

    Args:
        times: (N,) strictly increasing sample times (any unit).
        poses: (N, 4, 4) rigid transforms at ``times``.
        at: (M,) times to resample at (the same unit).

    Returns:
        (M, 4, 4) poses.
    """
    from scipy.spatial.transform import Slerp

    times = np.asarray(times, dtype=np.float64)
    poses = np.asarray(poses, dtype=np.float64)
    at = np.clip(np.asarray(at, dtype=np.float64), times[0], times[-1])
    out = np.tile(np.eye(4), (len(at), 1, 1))
    for k in range(3):
        out[:, k, 3] = np.interp(at, times, poses[:, k, 3])
    if len(times) == 1:  # Slerp needs two key rotations
        out[:, :3, :3] = poses[0, :3, :3]
    else:
        out[:, :3, :3] = Slerp(times, Rotation.from_matrix(poses[:, :3, :3]))(at).as_matrix()
    return out


def camera_to_world_pose(
    R_c: np.ndarray,
    p_c: np.ndarray,
    R_wc: np.ndarray | None = None,
    T_wc: np.ndarray | None = None,
    world: WorldFrame | np.ndarray = "opencv",
) -> tuple[np.ndarray, np.ndarray]:
    """Root orientation and position from the camera frame to the physdyn world.

    ``R_w = W R^T R_c`` and ``p_w = W R^T (p_c - T)``, with ``[R | T]`` the
    world-to-camera extrinsics of each frame and ``W = world_rotation(world)``
    (DESIGN.md §7 is the case ``W = I``).

    Args:
        R_c: (T, 3, 3) root orientation in the camera frame.
        p_c: (T, 3) root (pelvis) position in the camera frame [m].
        R_wc: (T, 3, 3) world-to-camera rotations; None = identity (camera = world).
        T_wc: (T, 3) world-to-camera translations [m]; None = zero.
        world: Frame of the extrinsics' world (see :func:`world_rotation`).

    Returns:
        ``(R_w (T, 3, 3), p_w (T, 3) [m])`` in the physdyn world.
    """
    R_c = np.asarray(R_c, dtype=np.float64)
    p_c = np.asarray(p_c, dtype=np.float64)
    n = R_c.shape[0]
    R = np.broadcast_to(np.eye(3), (n, 3, 3)) if R_wc is None else np.asarray(R_wc, float)
    T = np.zeros((n, 3)) if T_wc is None else np.asarray(T_wc, dtype=np.float64)
    if R.shape != (n, 3, 3) or T.shape != (n, 3) or p_c.shape != (n, 3):
        raise InputError(
            "camera",
            "extrinsics",
            f"{n} rotations (3, 3) and translations (3,) (one per frame)",
            f"R {R.shape}, T {T.shape}, p_c {p_c.shape}",
        )
    W = world_rotation(world)
    Rt = np.swapaxes(R, -1, -2)
    R_w = W @ Rt @ R_c
    p_w = np.einsum("ab,tbc,tc->ta", W, Rt, p_c - T)
    return R_w, p_w


def camera_to_world_points(
    x_c: np.ndarray,
    R_wc: np.ndarray | None = None,
    T_wc: np.ndarray | None = None,
    world: WorldFrame | np.ndarray = "opencv",
) -> np.ndarray:
    """Points (T, k, 3) [m] from the camera frame to the physdyn world: ``W R^T (x_c - T)``.

    Same conventions as :func:`camera_to_world_pose`; ``R_wc`` (T, 3, 3), ``T_wc`` (T, 3).

    Args:
        x_c: (T, k, 3) points in the camera frame [m].
        R_wc: (T, 3, 3) world-to-camera rotations; None = identity (camera = world).
        T_wc: (T, 3) world-to-camera translations [m]; None = zero (used only with
            ``R_wc``).
        world: Frame of the extrinsics' world (see :func:`world_rotation`).

    Returns:
        (T, k, 3) world points [m].

    Raises:
        InputError: A bad ``world`` (:func:`world_rotation`).
    """
    x_c = np.asarray(x_c, dtype=np.float64)
    W = world_rotation(world)
    if R_wc is not None:
        T = np.zeros((len(x_c), 3)) if T_wc is None else np.asarray(T_wc, dtype=np.float64)
        x_c = np.einsum("tba,tkb->tka", np.asarray(R_wc, dtype=np.float64), x_c - T[:, None, :])
    return x_c @ W.T


# ------------------------------------------------------------------ SLAM alignment
def associate(
    t_a: np.ndarray, t_b: np.ndarray, max_dt: float = 0.02
) -> tuple[np.ndarray, np.ndarray]:
    """Match timestamps: for each ``t_a`` the nearest ``t_b`` within ``max_dt`` seconds.

    Args:
        t_a: (N,) timestamps [s].
        t_b: (M,) timestamps [s] (M >= 1), any order.
        max_dt: Largest accepted time difference [s].

    Returns:
        ``(ia, ib)`` integer index arrays of the matched pairs (each b used once at most:
        the first ``t_a`` matched to it keeps it), in increasing ``ia``.
    """
    t_a = np.asarray(t_a, dtype=np.float64)
    t_b = np.asarray(t_b, dtype=np.float64)
    order = np.argsort(t_b)
    tb = t_b[order]
    pos = (
        np.clip(np.searchsorted(tb, t_a), 1, len(tb) - 1)
        if len(tb) > 1
        else np.zeros(len(t_a), int)
    )
    left, right = tb[pos - 1] if len(tb) > 1 else tb[pos], tb[pos]
    pick = np.where(np.abs(t_a - left) <= np.abs(t_a - right), pos - 1, pos) if len(tb) > 1 else pos
    dt = np.abs(tb[pick] - t_a)
    ok = dt <= max_dt
    ia, ib = np.nonzero(ok)[0], order[pick[ok]]
    _, first = np.unique(ib, return_index=True)
    return ia[np.sort(first)], ib[np.sort(first)]


def ate_rmse(aligned: np.ndarray, ref: np.ndarray) -> float:
    """Absolute trajectory error: RMS distance [m] between camera centres (N, 4, 4).

    Args:
        aligned: (N, 4, 4) camera-to-world poses, e.g. from :func:`align_trajectory`.
        ref: (N, 4, 4) reference camera-to-world poses [m], same frames.

    Returns:
        ``sqrt(mean_i |c_aligned_i - c_ref_i|^2)`` [m] over the translations.
    """
    d = np.asarray(aligned)[:, :3, 3] - np.asarray(ref)[:, :3, 3]
    return float(np.sqrt(np.mean(np.sum(d**2, axis=1))))


def _chordal_mean(Rs: np.ndarray) -> np.ndarray:
    U, _, Vt = np.linalg.svd(Rs.sum(0))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return U @ D @ Vt


def align_trajectory(
    est: np.ndarray,
    ref: np.ndarray,
    n_frames: int | None = 2,
    with_scale: bool = True,
) -> tuple[Similarity, np.ndarray]:
    """Similarity that maps an estimated camera trajectory onto a reference one.

    Method:

    * ``n_frames=None`` (all frames) or ``n_frames >= 3`` with non-collinear
      centres: Umeyama on the first ``n_frames`` camera centres.
    * Otherwise (the paper's first-two-frames alignment, where Umeyama on 2
      points leaves the rotation about their line free): the rotation is the
      chordal mean of ``R_ref_i R_est_i^T`` over the first ``n_frames`` frames
      (orientations fix all three axes), the scale is the ratio of the distances
      between the first two camera centres, and the translation makes the mean
      of the fitted centres coincide.

    The residual over all frames is :func:`ate_rmse` ``(aligned, ref)``.

    Args:
        est: (N, 4, 4) estimated camera-to-world poses (any scale).
        ref: (N, 4, 4) reference camera-to-world poses [m], same frames.
        n_frames: Number of leading frames used for the fit, or None for all.
        with_scale: Fit a scale (monocular SLAM); else a rigid fit.

    Returns:
        ``(sim, aligned)``: ``ref_centre ≈ sim(est_centre)``; aligned (N, 4, 4)
        camera-to-world poses with rotation ``sim.R @ R_est`` and centre ``sim(c_est)``.
    """
    est = np.asarray(est, dtype=np.float64)
    ref = np.asarray(ref, dtype=np.float64)
    if est.shape != ref.shape or est.ndim != 3 or est.shape[1:] != (4, 4):
        raise InputError(
            "trajectory", "poses", "two (N, 4, 4) arrays of equal N", f"{est.shape} and {ref.shape}"
        )
    n = est.shape[0] if n_frames is None else int(n_frames)
    if n < 1 or n > est.shape[0]:
        raise InputError("trajectory", "n_frames", f"1..{est.shape[0]} or None", str(n_frames))
    ce, cr = est[:n, :3, 3], ref[:n, :3, 3]
    spread = np.linalg.svd(ce - ce.mean(0), compute_uv=False) if n >= 3 else np.zeros(3)
    if n >= 3 and spread[1] > 1e-6 * max(spread[0], 1e-12):
        sim = umeyama(ce, cr, with_scale=with_scale)
    else:
        R = _chordal_mean(ref[:n, :3, :3] @ np.swapaxes(est[:n, :3, :3], -1, -2))
        s = 1.0
        if with_scale and n >= 2:
            de = np.linalg.norm(ce[1] - ce[0])
            if de > 1e-12:
                s = float(np.linalg.norm(cr[1] - cr[0]) / de)
        t = (cr - s * ce @ R.T).mean(0)
        sim = Similarity(s, R, t)
    aligned = est.copy()
    aligned[:, :3, :3] = sim.R @ est[:, :3, :3]
    aligned[:, :3, 3] = sim(est[:, :3, 3])
    return sim, aligned


#: Time over which :func:`camera_scale` measures a foot's displacement [s]: over one
#: frame a body estimate's centimetres of noise drown the camera's motion (3 cm of
#: white noise, one draw, three scales: 0.44-1.37 of the true scale; over 0.2 s at
#: 30 fps, 0.99-1.04).
SCALE_LAG = 0.2
#: :func:`camera_scale` calls the scale found when halving or doubling it makes the
#: planted feet move this much more (the ratio of the costs).
SCALE_CONTRAST = 1.2


def camera_scale(
    feet_c: np.ndarray, cam_to_world: np.ndarray, fps: float, trim: float = 0.2
) -> tuple[float, float]:
    """The scale of a monocular camera trajectory, from a body that stands on its feet.

    Monocular SLAM (DROID-SLAM, ORB-SLAM) has no scale; a body estimate in the
    camera frame (4D-Humans / PHALP with the real focal length) is metric. With
    the world point of a foot ``x(t) = R_t p(t) + s c_t`` (``p`` in the camera
    frame [m], ``(R_t, c_t)`` the camera's pose, ``c_t`` in the trajectory's
    units), the planted foot is still: over each lag of :data:`SCALE_LAG`, the
    slower of the two feet moves ``d_t(s) = min_k |Δ(R p_k) + s Δc|``. The scale
    minimises the mean of ``d_t(s)^2`` over the ``1 - trim`` share of the lags
    where it is smallest (so that lags in flight and estimator outliers do not
    count): a search on a log grid over four decades around
    ``median |Δ(R p)| / median |Δc|``, then least squares on each lag's slower foot.
    On a 5 s synthetic walk seen through the TUM fr1_xyz camera (1.5 m of camera
    path), with the trajectory's units 0.4, 1 or 7 m, the scale is found within 1 %
    without noise; over 10 draws of white noise on the feet, within 7 % with 1 cm
    and within 11 % with 3 cm. On the accuracy benchmark's simulated estimates
    (:mod:`physdyn.estimate`: the CMU walk and the AIST++ dance, seeds 0-2, seen
    through the real ORB-SLAM key frames), whose depth error drifts, it is 0-29 %
    off the scale of the ORB trajectory fitted to the camera's motion capture
    (contrast 1.16-1.51), where the paper's two-frame alignment on ground truth is
    within 0.2 %: the body's depth is the ruler, so its error is the scale's.

    Args:
        feet_c: (T, 2, 3) the left and right foot in the camera frame [m].
        cam_to_world: (T, 4, 4) camera-to-world poses, translations in the
            trajectory's units.
        fps: Frame rate [1/s].
        trim: Share of the lags left out (the largest residuals).

    Returns:
        ``(scale, contrast)``: metres per trajectory unit, and how much more the
        feet move at half or twice that scale (the smaller ratio of the costs;
        near 1: the camera moves too little to tell, below :data:`SCALE_CONTRAST`
        the scale is not determined). ``(nan, 1.0)`` when the camera does not move.
    """
    p = np.asarray(feet_c, dtype=np.float64)
    P = np.asarray(cam_to_world, dtype=np.float64)
    lag = max(1, round(SCALE_LAG * fps))
    if len(p) <= lag:
        return float("nan"), 1.0
    w = np.einsum("tij,tkj->tki", P[:, :3, :3], p)  # the feet turned into the world
    a = w[lag:] - w[:-lag]  # (L, 2, 3) [m]
    b = (P[lag:, :3, 3] - P[:-lag, :3, 3])[:, None, :]  # (L, 1, 3) [units]
    ok = np.isfinite(a).all(axis=(1, 2)) & np.isfinite(b).all(axis=(1, 2))
    a, b = a[ok], b[ok]
    nb = np.linalg.norm(b[:, 0], axis=-1)
    if len(a) < 3 or np.median(nb) <= 1e-12:
        return float("nan"), 1.0
    kept = max(1, int(len(a) * (1.0 - trim)))

    def cost(s: float) -> float:
        d = np.linalg.norm(a + s * b, axis=-1).min(axis=1)
        return float(np.mean(np.sort(d)[:kept] ** 2))

    s0 = float(np.median(np.linalg.norm(a, axis=-1)) / np.median(nb))
    grid = s0 * np.logspace(-2.0, 2.0, 801)
    s = float(grid[int(np.argmin([cost(g) for g in grid]))])
    rows = np.arange(len(a))
    for _ in range(3):
        d = np.linalg.norm(a + s * b, axis=-1)
        slow = np.argmin(d, axis=1)
        keep = np.argsort(d[rows, slow])[:kept]
        aa, bb = a[rows, slow][keep], b[keep, 0]
        s = float(-np.sum(aa * bb) / np.sum(bb * bb))
    if not s > 0:
        return float("nan"), 1.0
    contrast = min(cost(0.5 * s), cost(2.0 * s)) / max(cost(s), 1e-18)
    return s, float(contrast)


# ----------------------------------------------------------------------- the floor
@dataclass(frozen=True)
class FloorFit:
    """A floor plane ``normal · x = offset`` fitted to foot points.

    Attributes:
        normal: (3,) unit normal pointing up (towards the body).
        offset: Signed distance of the plane from the origin along ``normal`` [m].
        residual_rms: RMS point-to-plane distance of the inliers [m].
        inliers: (T, k) bool, the foot points used in the final fit.
    """

    normal: np.ndarray
    offset: float
    residual_rms: float
    inliers: np.ndarray


def foot_points(motion: Motion) -> np.ndarray:
    """(T, 4, 3) world sole points [m]: left heel, left toe, right heel, right toe.

    From ``motion.joints`` when present, else forward kinematics of the neutral
    SMPL skeleton, with :func:`physdyn.contacts.foot_points_from_joints` (scaled by
    ``motion.height`` / 1.70 m when the height is known): a floor fitted to these
    is the plane the soles stand on, not the one through the ankle joints.

    Args:
        motion: The motion (world frame), without missing frames.

    Returns:
        (T, 4, 3) sole points [m].

    Raises:
        InputError: Missing (NaN) frames: fill them first
            (:func:`physdyn.reference.fill_missing`).
    """
    from physdyn.contacts import foot_points_from_joints
    from physdyn.formats._smpl import fk
    from physdyn.skeleton import NEUTRAL_HEIGHT

    J = motion.joints if motion.joints is not None else fk(motion.poses, motion.pelvis)
    scale = motion.height / NEUTRAL_HEIGHT if motion.height else 1.0
    return foot_points_from_joints(J, scale=scale)


def _plane(pts: np.ndarray, up: np.ndarray) -> tuple[np.ndarray, float]:
    c = pts.mean(0)
    _, _, Vt = np.linalg.svd(pts - c, full_matrices=False)
    n = Vt[-1]
    if n @ up < 0:
        n = -n
    return n, float(n @ c)


def geometric_median(points: np.ndarray, iterations: int = 50) -> np.ndarray:
    """The point minimising the sum of distances to ``points`` (Weiszfeld's iteration).

    A robust centre that, unlike the per-coordinate median, turns with the points: the
    geometric median of ``points @ R.T`` is ``R`` times theirs, so a box or an up
    direction found from it does not depend on which way the motion faces.

    Args:
        points: (N, D) points (N >= 1), e.g. [m].
        iterations: Weiszfeld steps from the mean (each shrinks the sum of distances).

    Returns:
        (D,) the geometric median, in the points' units.

    Raises:
        InputError: Not a non-empty (N, D) array of finite numbers.
    """
    p = check_shape(points, (None, None), "points", "geometric_median")
    if len(p) < 1:
        raise InputError("geometric_median", "points", "at least one point", "none")
    x = p.mean(axis=0)
    for _ in range(iterations):
        w = 1.0 / np.maximum(np.linalg.norm(p - x, axis=1), 1e-12)
        x = (w[:, None] * p).sum(axis=0) / w.sum()
    return x


def torso_up(motion: Motion) -> np.ndarray:
    """(3,) unit median direction from the pelvis to the neck over the motion.

    People stand and walk upright, so this is a good prior for the floor normal
    when the feet alone do not define one plane (stairs: RANSAC then finds a single
    tread, whose few points give a noisy normal).

    Args:
        motion: The motion; its missing (NaN) frames are left out.

    Returns:
        (3,) unit vector: the geometric median of the frames' unit pelvis-to-neck
        (SMPL joint 0 to 12) directions, renormalised (it turns with the motion; a
        per-coordinate median would not).

    Raises:
        InputError: No frame with a pelvis and a neck.
    """
    from physdyn.formats._smpl import fk

    J = motion.joints if motion.joints is not None else fk(motion.poses, motion.pelvis)
    d = J[:, 12] - J[:, 0]
    d = d[np.isfinite(d).all(axis=1)]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    up = geometric_median(d)
    return up / np.linalg.norm(up)


def fit_floor(
    foot_points: np.ndarray,
    fps: float,
    up_hint: np.ndarray | tuple[float, float, float] = (0.0, 1.0, 0.0),
    max_speed: float = 0.5,
    low_quantile: float = 0.1,
    low_margin: float = 0.10,
    min_tol: float = 0.01,
    n_iter: int = 5,
    ransac_tol: float = 0.02,
    ransac_trials: int = 300,
    max_tilt_deg: float = 45.0,
    seed: int = 0,
    min_frames: int = 5,
) -> FloorFit:
    """Fit the floor to foot points where the feet are slow and low.

    Method ("RANSAC-lite"): candidates are points whose speed is below
    ``max_speed`` and whose height along ``up_hint`` is within ``low_margin`` of
    the ``low_quantile`` height of all points. A seeded RANSAC over triplets of
    candidates (normal within ``max_tilt_deg`` of ``up_hint``) picks the plane
    with most candidates within ``ransac_tol``: on stairs this is one tread,
    not the incline through all of them. A least-squares plane (SVD) is then
    refit ``n_iter`` times to the inliers, i.e. candidates closer than
    ``max(3 * 1.4826 * MAD, min_tol)`` to the current plane. Slow-but-high
    points (a foot resting on a chair) and jitter outliers drop out.

    A tilt needs more than a glimpse of the feet: when the low, slow points come
    from fewer than ``min_frames`` frames, the normal is ``up_hint`` and only the
    height is fitted (the two feet of a 2-frame clip, one a little higher, had tilted
    the floor by 10 deg; the real stair climb's floor is fitted to 14 frames).

    Args:
        foot_points: (T, k, 3) world foot points [m], roughly y up.
        fps: Frame rate [1/s] (for speeds).
        up_hint: (3,) approximate up; the normal is oriented along it.
        max_speed: Speed threshold [m/s] for "planted".
        low_quantile: Quantile of heights taken as the floor guess.
        low_margin: Height above that guess still counted as low [m].
        min_tol: Smallest inlier band [m].
        n_iter: Refit iterations.
        ransac_tol: RANSAC inlier band [m].
        ransac_trials: Number of RANSAC triplets.
        max_tilt_deg: Largest accepted angle between the normal and ``up_hint``.
        seed: Seed of the RANSAC sampler (the fit is deterministic).
        min_frames: Fewest frames with candidates for a fitted tilt.

    Returns:
        The :class:`FloorFit`.

    Raises:
        InputError: With fewer than 3 usable points.
    """
    P = check_shape(foot_points, (None, None, 3), "foot_points")
    T, k, _ = P.shape
    up = np.asarray(up_hint, dtype=np.float64)
    up = up / np.linalg.norm(up)
    v = np.zeros((T, k))
    if T > 1:
        d = np.linalg.norm(np.diff(P, axis=0), axis=-1) * fps
        v[1:] = d
        v[0] = d[0]
        v[1:-1] = np.minimum(d[:-1], d[1:])  # a planted foot is slow on at least one side
    h = P @ up
    low = h <= np.quantile(h, low_quantile) + low_margin
    cand = low & (v <= max_speed)
    if cand.sum() < 3:
        cand = h <= np.quantile(h, 0.2)
    if cand.sum() < 3:
        raise InputError(
            "fit_floor", "foot_points", "at least 3 low, slow foot points", f"{int(cand.sum())}"
        )
    if np.count_nonzero(cand.any(axis=1)) < min_frames:
        off = float(np.median(h[cand]))
        res = h[cand] - off
        rms = float(np.sqrt(np.mean(res**2)))
        return FloorFit(normal=up, offset=off, residual_rms=rms, inliers=cand)
    inl = cand
    n, off = _plane(P[inl], up)
    pts = P[cand]
    rng = np.random.default_rng(seed)
    best = -1
    cos_max = np.cos(np.radians(max_tilt_deg))
    for _ in range(ransac_trials if len(pts) > 3 else 0):
        a, b, c = pts[rng.choice(len(pts), 3, replace=False)]
        nn = np.cross(b - a, c - a)
        if np.linalg.norm(nn) < 1e-9:
            continue
        nn = nn / np.linalg.norm(nn) * np.sign(nn @ up or 1.0)
        if nn @ up < cos_max:
            continue
        count = int(np.sum(np.abs(pts @ nn - nn @ a) <= ransac_tol))
        if count > best:
            best, n, off = count, nn, float(nn @ a)
    if best >= 3:
        inl = cand & (np.abs(P @ n - off) <= ransac_tol)
        n, off = _plane(P[inl], up)
    for _ in range(n_iter):
        r = P @ n - off
        rc = r[inl]
        mad = np.median(np.abs(rc - np.median(rc)))
        new = cand & (np.abs(r) <= max(3.0 * 1.4826 * mad, min_tol))
        if new.sum() < 3 or np.array_equal(new, inl):
            break
        inl = new
        n, off = _plane(P[inl], up)
    res = P[inl] @ n - off
    return FloorFit(normal=n, offset=off, residual_rms=float(np.sqrt(np.mean(res**2))), inliers=inl)


def _rot_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(a @ b)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    return Rotation.from_rotvec(axis / s * np.arctan2(s, c)).as_matrix()


def levelling(fit: FloorFit) -> np.ndarray:
    """(4, 4) rigid transform from the motion's frame to the one levelled on ``fit``.

    ``p' = Q p - (0, offset, 0)``, ``Q`` the minimal rotation taking ``fit.normal``
    to +y (the heading is kept): the floor becomes y = 0.

    Args:
        fit: The floor (:func:`fit_floor`).

    Returns:
        (4, 4) transform ``[[Q, (0, -offset, 0)], [0, 1]]``.
    """
    T = np.eye(4)
    T[:3, :3] = _rot_between(fit.normal, np.array([0.0, 1.0, 0.0]))
    T[1, 3] = -fit.offset  # Q maps the plane to y = offset
    return T


def transform_motion(motion: Motion, transform: np.ndarray) -> Motion:
    """The motion moved rigidly: ``p' = R p + t`` for ``transform = [[R, t], [0, 1]]``.

    Joint 0's orientation, the pelvis and ``joints`` are transformed; missing frames
    (NaN) stay missing.

    Args:
        motion: The motion.
        transform: (4, 4) rigid transform (rotation block a proper rotation, ``t`` [m]).

    Returns:
        A copy of ``motion`` with ``poses[:, 0]``, ``pelvis`` (T, 3) [m] and
        ``joints`` (T, 24, 3) [m] moved; every other field kept.
    """
    T = np.asarray(transform, dtype=np.float64)
    R, t = T[:3, :3], T[:3, 3]
    poses = motion.poses.copy()
    ok = np.isfinite(poses[:, 0]).all(axis=1)
    poses[ok, 0] = Rotation.from_matrix(
        R @ Rotation.from_rotvec(poses[ok, 0]).as_matrix()
    ).as_rotvec()
    joints = None if motion.joints is None else motion.joints @ R.T + t
    return replace(motion, poses=poses, pelvis=motion.pelvis @ R.T + t, joints=joints)


def level_to_floor(motion: Motion, fit: FloorFit) -> Motion:
    """Rotate the world so the floor normal is +y and shift the floor to y = 0.

    :func:`transform_motion` by :func:`levelling`; missing frames stay missing.

    Args:
        motion: The motion.
        fit: Its floor (:func:`fit_floor`).

    Returns:
        The levelled motion: the floor is y = 0, its normal +y.
    """
    return transform_motion(motion, levelling(fit))


def level_on_fitted_floor(motion: Motion, max_tilt_deg: float = 20.0) -> tuple[Motion, FloorFit]:
    """``--scene auto``: fit one floor plane to the feet and level the world to it.

    :func:`fit_floor` on the motion's :func:`foot_points`, its tilt bounded to
    ``max_tilt_deg`` from the torso's median up direction (:func:`torso_up`: a walk
    up stairs has no single floor plane under its feet), then :func:`level_to_floor`.
    Missing frames are interpolated for the fit
    (:func:`physdyn.reference.fill_missing`) and stay missing in the result.

    Args:
        motion: The motion (world frame, roughly y up).
        max_tilt_deg: Largest angle between the floor's normal and the torso's up [deg].

    Returns:
        The levelled motion (floor at y = 0) and the fit (in the input's frame).

    Raises:
        InputError: With fewer than 3 usable foot points (:func:`fit_floor`).
    """
    from physdyn.reference import fill_missing

    whole = fill_missing(motion)
    fit = fit_floor(
        foot_points(whole), motion.fps, up_hint=torso_up(whole), max_tilt_deg=max_tilt_deg
    )
    return level_to_floor(motion, fit), fit


#: A plant whose sole is this much above the floor stands on a foothold of its own [m].
FOOTHOLD_RISE = 0.08


@dataclass(frozen=True)
class Foothold:
    """Where a foot was planted above the floor: the top of a box under it.

    Attributes:
        side: 0 left foot, 1 right foot.
        frames: ``(a, b)``, the plant's frames [a, b).
        centre: (3,) the foot's median centre (x, z) over the plant and the box
            top (y) [m].
        heading: Yaw of the heel-to-toe direction [rad] (:meth:`Scene.box`'s ``yaw``).
        feet: (2, 3) the heel's and the toe's median positions over the plant [m],
            which the box covers; None: a box of the default size on ``centre``.
    """

    side: int
    frames: tuple[int, int]
    centre: np.ndarray
    heading: float
    feet: np.ndarray | None = None


class _SpeedOnly:
    """A "scene" whose surface is at every point's height: contact by speed alone."""

    def clearance(self, points: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(points)[:-1])


def find_footholds(
    motion: Motion,
    rise: float | None = FOOTHOLD_RISE,
    min_time: float = 0.15,
    support: float = 0.85,
) -> list[Foothold]:
    """The plants of a levelled motion (floor at y = 0) that stand above the floor.

    A plant is a run of at least ``min_time`` in which either sole point of a foot
    (:func:`foot_points`) is in contact by :func:`physdyn.contacts.estimate_contacts`'
    speed rules alone (its height is what is being found): slow horizontally, or
    twice as slow as the other foot (a camera-frame track moves its planted feet with
    the camera). Its top is the median over the run of the foot's lowest sole
    point, its centre the geometric median (:func:`geometric_median`, which turns
    with the motion) of the foot's centre, its heading the direction of
    travel from the plant before it to the plant after it (either foot): a monocular
    estimate's foot yaw was 25-60 degrees off the stairs' direction on the PHALP
    stair climb, and boxes turned to it caught the other foot. Plants whose top is
    more than ``rise`` above the floor are returned: on a flat floor a monocular
    estimate's planted soles scatter by a few centimetres, a stair's riser is 15-20.
    A raised plant must also bear the body: at some frame of it the pelvis is at
    least ``support`` times the standing height above its top (the median over all
    plants of the highest the pelvis gets above each). A dancer's slowly raised
    foot is slow but not under the body: 0.67-0.76 of it on the AIST++ gWA dance,
    against 0.91-1.11 on the stairs of the PHALP climb and of the demo's walk.

    Args:
        motion: A motion levelled on its floor (:func:`level_on_fitted_floor`).
        rise: Least height of a foothold above the floor [m]; None returns every plant.
        min_time: Shortest plant [s].
        support: Least share of the standing height the pelvis reaches above a
            raised plant.

    Returns:
        The footholds, in time order.
    """
    from physdyn.contacts import estimate_contacts

    feet = foot_points(motion)
    on = estimate_contacts(feet, motion.fps, _SpeedOnly()) >= 0.5
    shortest = max(2, round(min_time * motion.fps))
    plants = []
    for side in (0, 1):
        heel, toe = feet[:, 2 * side], feet[:, 2 * side + 1]
        planted = on[:, 2 * side] | on[:, 2 * side + 1]
        edges = np.diff(np.concatenate([[0], planted.astype(np.int8), [0]]))
        starts, ends = np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist()
        for a, b in zip(starts, ends, strict=True):
            if b - a >= shortest:
                top = float(np.median(np.minimum(heel[a:b, 1], toe[a:b, 1])))
                # Geometric, not per-coordinate, medians: a box must turn with the motion.
                mid = geometric_median(0.5 * (heel[a:b] + toe[a:b]))
                along = geometric_median(toe[a:b] - heel[a:b])  # the foot's own heading
                reach = float(np.max(motion.pelvis[a:b, 1])) - top  # pelvis above the plant
                sole = np.stack([geometric_median(heel[a:b]), geometric_median(toe[a:b])])
                centre = np.array([mid[0], top, mid[2]])
                plants.append((a, b, side, centre, along, reach, sole))
    plants.sort(key=lambda p: (p[0], p[1]))
    standing = float(np.median([p[5] for p in plants])) if plants else 0.0
    holds = []
    for i, (a, b, side, centre, along, reach, sole) in enumerate(plants):
        if rise is not None and (centre[1] <= rise or reach < support * standing):
            continue
        before, after = plants[max(i - 1, 0)][3], plants[min(i + 1, len(plants) - 1)][3]
        travel = after - before
        if np.hypot(travel[0], travel[2]) < 0.05:  # a lone plant, or standing still
            travel = along
        heading = float(np.arctan2(-travel[2], travel[0]))
        holds.append(Foothold(side=side, frames=(a, b), centre=centre, heading=heading, feet=sole))
    return holds


def foothold_scene(
    footholds: list[Foothold], length: float = 0.28, width: float = 0.20, margin: float = 0.08
) -> Scene:
    """A floor at y = 0 and a box under each foothold, from the floor to its top.

    Each box is turned to its foothold's heading and covers the plant's heel and toe
    (:attr:`Foothold.feet`) with ``margin`` around them, and is at least ``length``
    long (0.28 m, a stair tread's depth) and ``width`` wide; a foothold without
    ``feet`` gets the least box, centred on it. The refined foot stands where the
    foot lock plants it, which is not exactly where the box was found (the two are
    medians over runs found differently), and a foot point off a box's edge may not
    stand (:func:`physdyn.refinement.walkable`); a monocular estimate's feet are
    turned 25-60 deg off the direction of travel, so a box centred on the foot's
    centre left its heel or toe over the edge.

    On the PHALP stair climb (the two feet's plants 0.21 m apart across at the
    median, 0.17 m along), ``default`` preset, feet's share of the body weight / foot
    sliding on the hand labels [mm] / root residual [N], measured once, on plants
    found before 2026-12-24 from sole points and per-coordinate medians that depended
    on the heading (the climb as recorded was a lucky heading: turned by 90-270 deg its
    feet carried 0.56-0.81; with boxes that turn with the motion, the default boxes give
    0.82 at every heading):

    ==================  ================  ================  ================
    smoothing           centred 0.28 x    covering, margin  covering, margin
                        0.20 m            0.06 m            0.08 m
    ==================  ================  ================  ================
    causal (default)    0.96 / 6.4 / 199  0.97 / 5.8 / 213  0.96 / 6.3 / 197
    zero-lag            0.86 / 8.5 / 247  0.96 / 7.5 / 193  0.96 / 7.1 / 208
    ==================  ================  ================  ================

    Margins 0.04-0.10 m gave the causal track 0.94-0.97 of the body weight; 0.12 m,
    0.87, and 0.56 on the zero-lag track: larger boxes catch the other foot's plant on
    the step below. Single runs move by a tenth of the body weight when a box moves by
    a centimetre; with every box shifted by up to 1.5 cm (10 random draws, measured
    once) covering boxes gave the causal track 0.94 at the median and 0.90 at worst
    (centred: 0.95 and 0.68; foot sliding at worst 7.1 against 13.4 mm), the zero-lag
    track 0.92 and 0.79 (centred: 0.86 and 0.65), the unsmoothed track 0.83 and 0.68
    (centred: 0.82 and 0.73). Centred boxes, by size (causal track, one run each):

    ==========  ==========  ==========  ==========  ===========
    width       0.20 long   0.24 long   0.28 long   0.32 long
    ==========  ==========  ==========  ==========  ===========
    0.16 m      0.85 / 9.9  0.83 / 9.4  0.84 / 8.6  0.89 / 7.5
    0.18 m      0.84 / 12.0 0.92 / 9.5  0.94 / 8.4  0.90 / 8.0
    0.20 m      0.71 / 16.0 0.87 / 6.9  0.96 / 6.4  0.96 / 5.9
    0.22 m      0.78 / 12.2 0.88 / 7.4  0.96 / 6.4  1.00 / 5.8
    0.26 m      0.80 / 10.5 0.89 / 7.1  0.92 / 6.6  0.76 / 12.6
    ==========  ==========  ==========  ==========  ===========

    On the synthetic walk up the demo's stairs (4 seeds) centred boxes 0.28 m long
    gave the feet 0.96-1.00 of the body weight, 0.24 m long 0.90-0.98, covering boxes
    (margin 0.08 m) 0.97-0.98; there widths 0.14, 0.20 and 0.9 times the stance width
    had given the same share (0.94-0.99, 0.24 m long).

    Args:
        footholds: From :func:`find_footholds`.
        length: Least box length along the heading [m].
        width: Least box width across it [m].
        margin: Room around the plant's heel and toe [m].

    Returns:
        ``Scene.flat()`` when there is no foothold, else the composed scene.
    """
    from physdyn.scene import Scene

    floor = Scene.flat()
    if not footholds:
        return floor
    boxes = []
    for f in footholds:
        x, top, z = f.centre
        size = np.array([length, width])
        if f.feet is not None:
            # The heel and toe in the box's frame: along the heading, and across it.
            c, s = np.cos(f.heading), np.sin(f.heading)
            axes = np.array([[c, -s], [s, c]])  # rows: along, across, in (x, z)
            local = f.feet[:, [0, 2]] @ axes.T  # (2, 2)
            lo, hi = local.min(axis=0) - margin, local.max(axis=0) + margin
            size = np.maximum(hi - lo, size)
            x, z = 0.5 * (lo + hi) @ axes
        lo3 = (x - 0.5 * size[0], 0.0, z - 0.5 * size[1])
        hi3 = (x + 0.5 * size[0], top, z + 0.5 * size[1])
        boxes.append(Scene.box(lo3, hi3, yaw=f.heading, name=f"foothold {f.frames}"))
    tops = [100 * f.centre[1] for f in footholds]
    name = f"floor + {len(boxes)} footholds ({min(tops):.0f}-{max(tops):.0f} cm up)"
    return Scene.compose(floor, *boxes, name=name)


def auto_scene(motion: Motion) -> tuple[Motion, Scene, FloorFit, list[Foothold]]:
    """``--scene auto``: level the motion on its floor, and give its raised plants footholds.

    :func:`level_on_fitted_floor`, then :func:`find_footholds` and
    :func:`foothold_scene`. When plants lie more than :data:`FOOTHOLD_RISE` below
    the fitted floor (a walk down stairs may fit its floor to a tread), the motion
    is raised so that the lowest plant is on the floor: every plant then stands on
    the floor or on a box, and the returned fit's offset is that of the floor under
    the lowest plant, so that :func:`levelling` of it is the whole move.

    Args:
        motion: The motion (world frame, roughly y up).

    Returns:
        ``(levelled, scene, fit, footholds)``: the levelled motion (floor at y = 0),
        the scene (:func:`foothold_scene`: ``Scene.flat()`` without footholds), the
        floor fit and the footholds (:func:`find_footholds`, in time order).

    Raises:
        InputError: With fewer than 3 usable foot points (:func:`fit_floor`).
    """
    from physdyn.reference import fill_missing

    levelled, fit = level_on_fitted_floor(motion)
    whole = fill_missing(levelled)
    plants = find_footholds(whole, rise=None)
    lowest = min((f.centre[1] for f in plants), default=0.0)
    if lowest < -FOOTHOLD_RISE:
        fit = replace(fit, offset=fit.offset + lowest)
        levelled = level_to_floor(motion, fit)
        whole = fill_missing(levelled)
    holds = find_footholds(whole)
    return levelled, foothold_scene(holds), fit, holds


# ------------------------------------------------------------------ One-Euro filter
class OneEuroFilter:
    """Causal One-Euro filter (Casiez, Roussel, Vogel, CHI 2012), per channel.

    A first-order low-pass whose cutoff rises with the (filtered) speed:
    ``fc = min_cutoff + beta * |dx/dt|``; slow motion is smoothed hard, fast
    motion follows with little lag. Works on arrays of any shape, each entry a
    channel.

    Args:
        min_cutoff: Minimum cutoff frequency [Hz] (paper value 0.004).
        beta: Speed coefficient [s / unit] (paper value 0.7).
        d_cutoff: Cutoff for the derivative [Hz] (1.0).
    """

    def __init__(self, min_cutoff: float = 0.004, beta: float = 0.7, d_cutoff: float = 1.0) -> None:
        self.min_cutoff = float(min_cutoff)
        self.beta = float(beta)
        self.d_cutoff = float(d_cutoff)
        self.reset()

    def reset(self) -> None:
        """Forget the filter state."""
        self._x: np.ndarray | None = None
        self._dx: np.ndarray | None = None

    @staticmethod
    def _alpha(dt: float, cutoff: np.ndarray | float) -> np.ndarray | float:
        tau = 1.0 / (2.0 * np.pi * cutoff)
        return 1.0 / (1.0 + tau / dt)

    def __call__(self, x: np.ndarray, dt: float) -> np.ndarray:
        """Filter one sample ``x`` (any shape) arriving ``dt`` seconds after the last.

        A NaN entry (a dropout) is NaN in the output and leaves that channel's state
        as it was; the channel restarts from its next finite sample if it has none.
        """
        x = np.asarray(x, dtype=np.float64)
        if self._x is None or self._dx is None:
            self._x, self._dx = x.copy(), np.zeros_like(x)
            return x.copy()
        ok = np.isfinite(x)
        fresh = ok & ~np.isfinite(self._x)  # no state yet: start from this sample
        dx = np.where(ok & ~fresh, (x - self._x) / dt, 0.0)
        a_d = self._alpha(dt, self.d_cutoff)
        dx = np.where(fresh, 0.0, a_d * dx + (1.0 - a_d) * self._dx)
        a = self._alpha(dt, self.min_cutoff + self.beta * np.abs(dx))
        self._dx = np.where(ok, dx, self._dx)
        self._x = np.where(fresh, x, np.where(ok, a * x + (1.0 - a) * self._x, self._x))
        return np.where(ok, self._x, np.nan)

    def filter(self, signal: np.ndarray, fps: float, zero_lag: bool = False) -> np.ndarray:
        """Filter a whole signal (T, ...) sampled at ``fps`` [1/s] (state is reset first).

        With ``zero_lag`` the output is the mean of the filter run forward and run
        backward (offline: it needs the whole signal). Their lags cancel: for a fixed
        cutoff, with time constant tau = 1 / (2 pi f_c), one pass responds with
        H = 1 / (1 + j w tau) and the mean with Re H = 1 / (1 + (w tau)^2), no phase at
        all, and at the cutoff half the amplitude where one pass keeps 0.71.

        Args:
            signal: (T, ...) samples along the first axis; NaN entries are dropouts
                (see :meth:`__call__`).
            fps: Sampling rate [1/s].
            zero_lag: Average the forward and the backward pass.

        Returns:
            (T, ...) float64 filtered signal, the shape of ``signal``; NaN where it is NaN.
        """
        sig = np.asarray(signal, dtype=np.float64)
        if not len(sig):
            return sig.copy()

        def run(samples: np.ndarray) -> np.ndarray:
            self.reset()
            return np.stack([self(s, 1.0 / fps) for s in samples])

        forward = run(sig)
        return 0.5 * (forward + run(sig[::-1])[::-1]) if zero_lag else forward


def _project_so3(M: np.ndarray) -> np.ndarray:
    U, _, Vt = np.linalg.svd(M)
    d = np.sign(np.linalg.det(U @ Vt))
    U[..., :, 2] *= d[..., None]
    return U @ Vt


#: One-Euro settings for per-frame estimates (``physdyn refine --smooth``): minimum
#: cutoff [Hz] and speed coefficient. Measured on the real PHALP tracks of
#: ``../shared/data/estimator`` (floor from ``--scene auto``, labels estimated by
#: ``refine``, scored on their hand labels; benchmarks/RESULTS.md, "Real 4D-Humans /
#: PHALP tracks"): unsmoothed, the walk's input jitter is 204 (10 m/s^3; the
#: benchmark's simulated 4D-Humans + SLAM estimates: 7.3). With 1 Hz and 0.7, against
#: the same refinement of the unsmoothed track (measured once, on the code of
#: RESULTS.md): ``default``'s root residual 485 -> 158 N on the walk and 721 -> 198 N
#: on the stair climb, the refined jitter 61 -> 28 and 80 -> 38, foot sliding on the
#: hand labels 16.0 -> 13.2 and 14.4 -> 6.3 mm, the feet's share of the body weight
#: 0.95 -> 0.96 and 0.73 -> 0.96 (the smoothed rows are RESULTS.md's; with its boxes
#: shifted by up to 1.5 cm the unsmoothed climb's share is 0.83 at the median, 0.68 at
#: worst: :func:`foothold_scene`). Measured once,
#: in a scan not kept in the benchmark, on earlier code (the root residual 506 ->
#: 162 N on the walk): 0.68 body weights of the unsmoothed walk's residual were
#: horizontal (its refined pelvis accelerating sideways at 7.9 m/s^2 at the median);
#: cutoffs 0.5-2 Hz with 0.3-0.7 scored alike (root 160-254 N); the paper's 0.004 Hz
#: lags the walk's pelvis by up to 14 cm, and ``--scene auto`` then put footholds
#: under a walk on a flat floor, whose feet carried 0.30 of the weight; the filter,
#: causal, lags the walk's pelvis by 1-2 frames at 30 fps; applied twice, forward
#: and then backward (no lag), 1 Hz with 0.3 left the stair climb's feet 0.35 of the
#: body weight. The zero-lag mean of the two passes (:data:`ZERO_LAG_SMOOTHING`) is
#: better on simulated raw tracks scored on their ground truth (refined PA-MPJPE
#: 52.4 against 57.8 mm, RTE 1.22 against 1.40 %, foot sliding 5.4 against 8.4 mm;
#: W-MPJPE 162 against 147; on seeds 3-9, measured once: PA-MPJPE 56.7 against 61.6,
#: sliding 5.4 against 8.0, W-MPJPE 157 against 155) and mixed on the real ones (the
#: walk slides 12.0 against 13.2 mm, the stair climb 7.1 against 6.3 mm with a root
#: residual of 203 against 198 N; with the climb's boxes each moved by up to 1.5 cm,
#: 10 draws, 7.2 mm at the median and 11.0 at worst against 6.4 and 8.3, the feet's
#: share 0.93 and 0.89 against 0.96 and 0.92; 18.9 mm at worst before foot points
#: saw the walls beside them, when a zero-lag toe went 20 cm into the box beside its
#: own and the QP lifted the body onto it in one frame): RESULTS.md, "Real
#: 4D-Humans / PHALP tracks" and "Front-end smoothing of raw per-frame tracks". It
#: stays an option.
ESTIMATE_SMOOTHING = (1.0, 0.7)


#: One-Euro settings of the zero-lag filter (``physdyn refine --smooth zero-lag``):
#: minimum cutoff [Hz] and speed coefficient. The two passes smooth harder than one
#: at the same cutoff (see :meth:`OneEuroFilter.filter`); 1.5 Hz scored best of 1,
#: 1.5 and 2 Hz on the accuracy benchmark's simulated raw tracks (benchmarks/RESULTS.md,
#: "Front-end smoothing of raw per-frame tracks").
ZERO_LAG_SMOOTHING = (1.5, 0.7)


def smooth_motion(
    motion: Motion,
    min_cutoff: float = 0.004,
    beta: float = 0.7,
    d_cutoff: float = 1.0,
    zero_lag: bool = False,
) -> Motion:
    """One-Euro smoothing of a world-frame motion (DESIGN.md §7; defaults: the paper's).

    Rotations (every joint's local rotation, joint 0's world rotation) are
    filtered as rotation-matrix entries — continuous, so no axis-angle wrap
    jumps — and projected back onto SO(3) by SVD. The pelvis and ``joints`` are
    filtered per coordinate. Contacts and confidence are kept. The filter is
    causal: it lags by about 1 / (2 pi f_c), 0.16 s for f_c = 1 Hz at rest, less
    in fast motion (1.5-2 frames at 30 fps on the real PHALP tracks, which puts
    their pelvis 62-75 mm from the unfiltered one on average, 25-28 mm when
    shifted back). ``zero_lag`` runs it forward and backward and takes the mean
    (:meth:`OneEuroFilter.filter`): no lag, for offline use. NaN frames
    (dropouts) stay NaN. :data:`ESTIMATE_SMOOTHING` is what ``physdyn refine``
    uses on per-frame estimates.

    Args:
        motion: The motion (world frame).
        min_cutoff: Minimum cutoff frequency [Hz].
        beta: Speed coefficient [s / unit]; the units are rotation-matrix entries
            and metres.
        d_cutoff: Cutoff of the derivative [Hz].
        zero_lag: Two-way filter (forward and backward, averaged).

    Returns:
        A copy of ``motion`` with ``poses`` (T, 24, 3), ``pelvis`` (T, 3) [m] and
        ``joints`` smoothed; other fields kept.
    """
    f = OneEuroFilter(min_cutoff, beta, d_cutoff)
    ok = np.isfinite(motion.poses).all(axis=-1)  # (T, 24)
    R = np.full((*ok.shape, 3, 3), np.nan)
    R[ok] = Rotation.from_rotvec(motion.poses[ok]).as_matrix()
    Rf = f.filter(R, motion.fps, zero_lag)
    ok = np.isfinite(Rf).all(axis=(-2, -1))
    poses = np.full(motion.poses.shape, np.nan)
    poses[ok] = Rotation.from_matrix(_project_so3(Rf[ok])).as_rotvec()
    pelvis = f.filter(motion.pelvis, motion.fps, zero_lag)
    joints = None if motion.joints is None else f.filter(motion.joints, motion.fps, zero_lag)
    return replace(motion, poses=poses, pelvis=pelvis, joints=joints)


def estimate_smoothing(zero_lag: bool = False) -> tuple[float, float]:
    """The One-Euro settings of :func:`smooth_estimate`: (minimum cutoff [Hz], beta).

    :data:`ESTIMATE_SMOOTHING`, or with ``zero_lag`` :data:`ZERO_LAG_SMOOTHING`.

    Args:
        zero_lag: The settings of the two-way filter.

    Returns:
        ``(min_cutoff [Hz], beta [s / unit])``.
    """
    return ZERO_LAG_SMOOTHING if zero_lag else ESTIMATE_SMOOTHING


def smooth_estimate(motion: Motion, zero_lag: bool = False) -> Motion:
    """How ``physdyn refine --smooth`` smooths a per-frame estimate before refining it.

    :func:`smooth_motion` at :data:`ESTIMATE_SMOOTHING` (minimum cutoff 1 Hz, beta
    0.7), or with ``zero_lag`` the two-way filter at :data:`ZERO_LAG_SMOOTHING`
    (:func:`estimate_smoothing`).

    Args:
        motion: The per-frame estimate (world frame).
        zero_lag: Two-way filter at :data:`ZERO_LAG_SMOOTHING`.

    Returns:
        The smoothed copy (:func:`smooth_motion`).
    """
    cutoff, beta = estimate_smoothing(zero_lag)
    return smooth_motion(motion, min_cutoff=cutoff, beta=beta, zero_lag=zero_lag)


# ------------------------------------------------------------------------ hand-eye
def handeye(T_EH: np.ndarray, T_EF: np.ndarray, T_MF: np.ndarray) -> np.ndarray:
    """Hand-eye transform ``T_EH^-1 T_EF T_MF^-1`` (each (4, 4) or (N, 4, 4)).

    Frame names follow the MoviCam rig: E = mocap (external) world, H = the
    rigid body the mocap tracks on the camera rig, F = the checkerboard
    (fiducial) tracked by the mocap, M = the camera seeing it; ``T_AB`` maps B
    coordinates to A. The result maps camera coordinates to the tracked body.

    Args:
        T_EH: (4, 4) or (N, 4, 4) tracked rig body -> mocap world (translations [m]).
        T_EF: (4, 4) or (N, 4, 4) checkerboard -> mocap world.
        T_MF: (4, 4) or (N, 4, 4) checkerboard -> camera.

    Returns:
        (4, 4) or (N, 4, 4) ``T_HM``: camera -> tracked body (the inputs broadcast).

    Raises:
        InputError: An input whose trailing axes are not (4, 4) (:func:`invert_poses`).
    """
    A, B, C = (np.asarray(x, dtype=np.float64) for x in (T_EH, T_EF, T_MF))
    return invert_poses(A) @ B @ invert_poses(C)


def reject_outliers(poses: np.ndarray, k: float = 3.0) -> np.ndarray:
    """Median-based outlier mask for per-frame estimates of one constant pose.

    A pose is kept when, on every axis, its translation is within ``k`` robust
    standard deviations (1.4826 * MAD) of the median translation.

    Args:
        poses: (N, 4, 4) rigid transforms.
        k: Threshold in robust standard deviations.

    Returns:
        (N,) bool, True = inlier.
    """
    t = np.asarray(poses, dtype=np.float64)[:, :3, 3]
    dev = np.abs(t - np.median(t, axis=0))
    sigma = 1.4826 * np.median(dev, axis=0)
    sigma = np.maximum(sigma, 1e-9 * max(1.0, float(np.abs(t).max())))
    return np.all(dev <= k * sigma, axis=1)
