"""An estimator-error model: clean world motion -> a 4D-Humans + SLAM-like estimate.

DESIGN.md §11. The paper's input is a monocular kinematic estimate (4D-Humans)
of a person filmed by a hand-held, moving camera whose trajectory comes from
monocular SLAM. :func:`simulate_estimate` reproduces that chain on a clean,
ground-truth world motion so that benchmarks can score physdyn against the
ground truth:

1. **A real hand-held camera.** The TUM ``fr1_xyz`` motion-capture trajectory
   (camera-to-world, ``../shared/data/camera/tum_fr1_xyz_groundtruth.txt``) is
   cut to the motion's duration, starting at the first key frame of the ORB
   trajectory (plus :attr:`EstimatorErrors.camera_start`), and resampled to the
   motion's frames (linear positions, slerp rotations). Its motion relative to
   that first frame, translations scaled by
   :attr:`EstimatorErrors.camera_motion_scale`, is attached to a *base* pose
   placed in the motion's world: :attr:`EstimatorErrors.camera_distance` metres
   from the centroid of the pelvis path, on the horizontal axis perpendicular
   to the path's principal direction (so a walk crosses the view),
   :attr:`EstimatorErrors.camera_height` metres above the floor, looking at the
   centroid at mean pelvis height (OpenCV camera: x right, y down, z forward).
2. **The body in the camera frame.** The clean motion is moved into that
   camera's frame and corrupted there, the way a per-frame monocular regressor
   errs:

   * per-joint rotation noise on every joint (joint 0 = the camera-frame
     global orientation, which has its own, larger amplitude): temporally
     correlated low-passed noise (correlation time
     :attr:`~EstimatorErrors.rotation_corr_time`) plus white jitter;
   * depth error along the viewing ray (monocular depth is the weakest
     coordinate): the pelvis' camera-frame position is scaled about the
     camera centre by ``1 + depth_bias + drift(t)``, a constant bias plus a
     slow low-passed drift, plus white depth noise along the ray and a small
     white image-plane (lateral) jitter;
   * a systematic sink along gravity (monocular estimates sit inside the
     floor: the regressor's feet are not constrained by the ground), expressed
     in the camera frame through the true camera rotation.
3. **Lifted back through an estimated camera.** The real ORB-SLAM monocular
   key-frame trajectory of the same camera (``tum_fr1_xyz_orb_mono.txt``,
   arbitrary scale, sparse key frames) is interpolated to the same frames,
   mapped into the placed world with the same base pose, and aligned to the true
   camera poses on its first two frames with
   :func:`physdyn.frontend.align_trajectory` ``(n_frames=2)``, as the paper
   does; the corrupted camera-frame body is lifted to the world with
   :func:`physdyn.frontend.camera_to_world_pose`. The SLAM's scale, drift and
   key-frame interpolation errors thus become world-trajectory errors, growing
   with the distance from the camera.

4. **Smoothed in the world.** The lifted estimate (rotations and pelvis) is
   low-passed with a Gaussian of :attr:`EstimatorErrors.output_smoothing`
   seconds, the temporal smoothing of the tracker and of the lift: the paper's
   jitter (7.3 in units of 10 m/s^3) is below what the clean motion capture
   itself scores at 30 fps (about 19), so the estimate must be smoother than the
   ground truth. Smoothing in the camera frame instead would leave the hand-held
   camera's shake in the world (measured: jitter rose from 78 to 102).

Everything is seeded (:func:`numpy.random.default_rng`) and deterministic.

The default parameters are calibrated (``benchmarks/accuracy.py``, 30 fps,
seeds 0-2) against the paper's 4D-Humans row on MoviCam (MPJPE ≈ 128 mm,
PA-MPJPE ≈ 52 mm, W-MPJPE ≈ 830 mm, RTE ≈ 1.2 %, jitter ≈ 7.3, foot sliding
≈ 14 mm, feet in the scene in ≈ 85 % of frames). Pooled over the CMU walk and
the AIST++ dance of ``../shared/data`` they give 123 / 50.3 / 176 mm / 1.20 % /
7.28 / 15.3 mm / 77 %: all within ±30 % but W-MPJPE. On clips this short
(8 s and 12 s) W-MPJPE cannot reach the band without pushing RTE or MPJPE out
of theirs: the benchmark's sweep table shows every knob that raises it (depth
drift, orientation error, camera motion, SLAM without tracking) raising one of
them faster. See the "Accuracy" section of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation

from physdyn.errors import InputError
from physdyn.frontend import (
    align_trajectory,
    camera_to_world_pose,
    interpolate_poses,
    invert_poses,
)
from physdyn.motion import Motion

if TYPE_CHECKING:
    from physdyn.body import Humanoid
    from physdyn.scene import Scene

__all__ = [
    "DEFAULT_CAMERA_DIR",
    "EstimatorErrors",
    "SimulatedEstimate",
    "ground_motion",
    "place_camera",
    "simulate",
    "simulate_estimate",
]

#: Folder of the TUM trajectories (``../shared/data/camera`` beside the repository).
DEFAULT_CAMERA_DIR = Path(__file__).resolve().parents[2] / "shared" / "data" / "camera"
_GT_FILE = "tum_fr1_xyz_groundtruth.txt"
_SLAM_FILE = "tum_fr1_xyz_orb_mono.txt"
_UP = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True)
class EstimatorErrors:
    """Parameters of the estimator-error model (units in brackets).

    Angles are RMS rotation angles of the noise rotation (the rotation vector's
    norm), not per-axis values. "Low-passed" noise is white Gaussian noise
    convolved with a Gaussian kernel of standard deviation ``tau`` (the
    correlation time) and rescaled to the stated standard deviation, so it is
    smooth: its per-frame increments are small and frame-to-frame jitter comes
    from the white terms only (an AR(1) process would add increments growing as
    sqrt(dt / tau), i.e. foot sliding).

    Attributes:
        camera_dir: Folder holding the TUM ground-truth and ORB-SLAM files;
            None = :data:`DEFAULT_CAMERA_DIR`.
        camera_start: Offset [s] of the cut from the first ORB key frame.
        camera_distance: Horizontal distance [m] from the camera's base position
            to the centroid of the pelvis path.
        camera_height: Height [m] of the camera's base position above the floor
            (the 5th percentile of the lowest foot joint minus the sole offset).
        camera_motion_scale: Factor on the hand-held camera's translation
            relative to its first frame (1 = the recorded amplitude, ~0.5 m).
        root_rot_corr_deg: RMS [deg] of the correlated error of the global
            (camera-frame) orientation.
        root_rot_white_deg: RMS [deg] of its white per-frame jitter.
        joint_rot_corr_deg: RMS [deg] of the correlated error of each local joint rotation.
        joint_rot_white_deg: RMS [deg] of its white per-frame jitter.
        rotation_corr_time: Correlation time tau [s] of the correlated rotation errors.
        depth_bias: Constant relative depth error (0.05 = the person is
            estimated 5 % farther from the camera than they are) [1].
        depth_drift: Standard deviation of the slow (low-passed) relative depth drift [1].
        depth_drift_time: Correlation time tau [s] of the depth drift.
        depth_jitter: Standard deviation [m] of the white depth noise along the ray.
        lateral_jitter: Standard deviation [m] of the white pelvis noise per
            image-plane axis (camera x and y).
        sink: Systematic displacement [m] of the whole body along gravity, down
            (monocular estimates sit inside the floor).
        output_smoothing: Standard deviation [s] of the Gaussian temporal filter
            applied to the world estimate (rotations and pelvis), the temporal
            smoothing of the tracker and of the lift to the world; 0 = none.
        slam: Lift through the ORB-SLAM trajectory aligned on two frames; False
            lifts through the true camera (camera errors off, for tests).
        slam_tracking: Model a per-frame tracker between the ORB key frames
            (add back the true camera motion that interpolating the sparse key
            frames misses, so the camera error is the key frames' drift and
            scale error); False = plain key-frame interpolation (errors of
            several degrees from the hand-held wobble between key frames).
    """

    camera_dir: str | None = None
    camera_start: float = 0.0
    camera_distance: float = 3.5
    camera_height: float = 1.5
    camera_motion_scale: float = 1.0
    root_rot_corr_deg: float = 16.0
    root_rot_white_deg: float = 0.5
    joint_rot_corr_deg: float = 10.5
    joint_rot_white_deg: float = 0.4
    rotation_corr_time: float = 0.5
    depth_bias: float = 0.03
    depth_drift: float = 0.02
    depth_drift_time: float = 2.0
    depth_jitter: float = 0.004
    lateral_jitter: float = 0.002
    sink: float = 0.03
    output_smoothing: float = 0.06
    slam: bool = True
    slam_tracking: bool = True

    def __post_init__(self) -> None:
        for name in (
            "camera_distance",
            "rotation_corr_time",
            "depth_drift_time",
            "camera_height",
        ):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise InputError("EstimatorErrors", name, "a positive number", repr(v))
        for name in (
            "camera_start",
            "camera_motion_scale",
            "root_rot_corr_deg",
            "root_rot_white_deg",
            "joint_rot_corr_deg",
            "joint_rot_white_deg",
            "depth_drift",
            "depth_jitter",
            "lateral_jitter",
            "output_smoothing",
        ):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise InputError("EstimatorErrors", name, "a non-negative number", repr(v))
        for name in ("depth_bias", "sink"):
            if not np.isfinite(getattr(self, name)):
                raise InputError(
                    "EstimatorErrors", name, "a finite number", repr(getattr(self, name))
                )
        if self.depth_bias <= -1.0:
            raise InputError("EstimatorErrors", "depth_bias", "> -1", repr(self.depth_bias))


@dataclass(frozen=True, eq=False)
class SimulatedEstimate:
    """The estimate and the intermediate quantities of :func:`simulate`.

    Attributes:
        motion: The estimate in the world (what :func:`simulate_estimate` returns).
        cam_true: (T, 4, 4) true camera-to-world poses in the motion's world [m].
        cam_est: (T, 4, 4) estimated (ORB-SLAM, aligned) camera-to-world poses [m];
            equal to ``cam_true`` when ``params.slam`` is False.
        pelvis_cam_true: (T, 3) clean pelvis in the true camera frame [m].
        pelvis_cam_est: (T, 3) corrupted pelvis in the camera frame [m].
        slam_scale: Scale of the two-frame similarity applied to the ORB trajectory.
        params: The parameters used.
    """

    motion: Motion
    cam_true: np.ndarray
    cam_est: np.ndarray
    pelvis_cam_true: np.ndarray
    pelvis_cam_est: np.ndarray
    slam_scale: float
    params: EstimatorErrors = field(default_factory=EstimatorErrors)


# --------------------------------------------------------------------- helpers
def _lowpass(
    rng: np.random.Generator, shape: tuple[int, ...], sigma: float, tau: float, dt: float
) -> np.ndarray:
    """Smooth Gaussian noise (T, ...): white noise low-passed by a Gaussian kernel.

    The kernel's standard deviation is ``tau`` [s] (the correlation time); the
    output is normalised to standard deviation ``sigma`` at every frame. Unlike
    an AR(1) process (whose per-frame increments grow as sqrt(dt / tau)) the
    result is smooth, so frame-to-frame jitter comes only from the white terms.
    """
    s = tau / dt  # kernel std [frames]
    pad = int(np.ceil(4.0 * s)) + 1
    T = shape[0]
    e = rng.standard_normal((T + 2 * pad, *shape[1:]))
    impulse = np.zeros(2 * pad + 1)
    impulse[pad] = 1.0
    gain = float(np.sqrt(np.sum(gaussian_filter1d(impulse, s, mode="constant") ** 2)))
    return sigma / gain * gaussian_filter1d(e, s, axis=0, mode="constant")[pad : pad + T]


def _rot_noise(
    rng: np.random.Generator,
    shape: tuple[int, ...],
    corr_deg: float,
    white_deg: float,
    tau: float,
    dt: float,
) -> np.ndarray:
    """Rotation vectors (*shape, 3) [rad]: low-passed + white noise.

    RMS angles ``corr_deg`` and ``white_deg`` [deg]; correlation time ``tau`` [s].
    """
    full = (*shape, 3)
    corr = _lowpass(rng, full, np.radians(corr_deg) / np.sqrt(3.0), tau, dt)
    white = rng.standard_normal(full) * (np.radians(white_deg) / np.sqrt(3.0))
    return corr + white


def _smooth_rotations(R: np.ndarray, sigma: float) -> np.ndarray:
    """Rotation matrices (T, ..., 3, 3) low-passed over time.

    A Gaussian (std ``sigma`` frames) on the matrix entries, projected back onto
    SO(3) by SVD: the chordal mean of the neighbouring rotations.
    """
    M = gaussian_filter1d(R, sigma, axis=0, mode="nearest")
    U, _, Vt = np.linalg.svd(M)
    D = np.ones(M.shape[:-1])
    D[..., -1] = np.sign(np.linalg.det(U @ Vt))
    return (U * D[..., None, :]) @ Vt


def _look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(4, 4) camera-to-world pose of an OpenCV camera at ``eye`` looking at ``target`` (y up)."""
    z = target - eye
    z = z / np.linalg.norm(z)
    x = np.cross(z, _UP)
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)
    P = np.eye(4)
    P[:3, :3] = np.stack([x, y, z], axis=1)
    P[:3, 3] = eye
    return P


def _floor_height(motion: Motion, body: Humanoid) -> float:
    q = body.q_from_smpl(motion.poses, motion.pelvis)
    return float(np.percentile(body.point_positions(q)[:, 24:, 1].min(axis=1), 5))


def ground_motion(
    motion: Motion, body: Humanoid, scene: Scene | None = None, percentile: float = 5.0
) -> Motion:
    """Shift a motion vertically so its feet stand on the scene.

    The per-frame clearance of the lowest of the body's 4 sole points
    (``body.point_positions(q)[:, 24:]``) above the scene (:meth:`Scene.clearance`) is
    computed, and the motion is moved by its ``percentile``-th percentile
    (as ``tests/conftest.py`` ``_grounded`` does for a flat floor).

    Args:
        motion: The motion (any floor height).
        body: Its body.
        scene: The scene; None = a flat floor at y = 0.
        percentile: Percentile of the lowest-sole clearance put at 0.

    Returns:
        The shifted motion (``joints`` shifted too when present).
    """
    ok = ~motion.missing
    q = body.q_from_smpl(motion.poses[ok], motion.pelvis[ok])
    pts = body.point_positions(q)[:, 24:]
    clearance = pts[..., 1] if scene is None else scene.clearance(pts)
    low = float(np.percentile(clearance.min(axis=1), percentile))
    shift = np.array([0.0, low, 0.0])
    joints = None if motion.joints is None else motion.joints - shift
    return replace(motion, pelvis=motion.pelvis - shift, joints=joints)


def _camera_files(params: EstimatorErrors) -> tuple[Path, Path]:
    d = Path(params.camera_dir) if params.camera_dir is not None else DEFAULT_CAMERA_DIR
    gt, slam = d / _GT_FILE, d / _SLAM_FILE
    for p in (gt, slam):
        if not p.is_file():
            raise InputError(
                str(p),
                "(file)",
                "the TUM fr1_xyz trajectory (../shared/data/camera)",
                "no such file",
            )
    return gt, slam


def place_camera(
    motion: Motion, body: Humanoid, params: EstimatorErrors | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The true and the ORB-SLAM camera trajectories placed in the motion's world.

    See the module docstring (step 1). The ORB trajectory is only resampled and
    put through the same base pose (its scale stays arbitrary); aligning it is
    :func:`simulate`'s job.

    Args:
        motion: The clean motion (T frames at ``motion.fps``).
        body: Its body (for the floor height).
        params: The parameters; default :class:`EstimatorErrors`.

    Returns:
        ``(cam_true (T, 4, 4), cam_slam (T, 4, 4))`` camera-to-world poses [m].

    Raises:
        InputError: Missing trajectory files, or a motion longer than the ORB
            trajectory (18.6 s) minus ``camera_start``.
    """
    from physdyn.formats.trajectory import read_tum

    p = params or EstimatorErrors()
    gt_path, slam_path = _camera_files(p)
    t_gt, P_gt = read_tum(gt_path)
    t_sl, P_sl = read_tum(slam_path)
    T = motion.n_frames
    t0 = t_sl[0] + p.camera_start
    times = t0 + np.arange(T) / motion.fps
    if times[-1] > min(t_sl[-1], t_gt[-1]) + 1e-9:
        raise InputError(
            motion.source,
            "n_frames",
            f"a motion of at most {min(t_sl[-1], t_gt[-1]) - t0:.2f} s (the ORB trajectory's span "
            "after camera_start)",
            f"{T / motion.fps:.2f} s",
        )
    gt = interpolate_poses(t_gt, P_gt, times)
    sl = interpolate_poses(t_sl, P_sl, times)
    if p.slam_tracking:
        # Between key frames a per-frame tracker follows the camera: add back the
        # true motion that interpolating the sparse key frames misses, i.e. the
        # residual of the true trajectory against its own key-frame interpolation
        # (translations converted to ORB units by the key frames' Umeyama scale).
        from physdyn.transforms import umeyama

        gt_kf = interpolate_poses(t_gt, P_gt, t_sl)
        s_orb = umeyama(P_sl[:, :3, 3], gt_kf[:, :3, 3], with_scale=True).s
        resid = invert_poses(interpolate_poses(t_sl, gt_kf, times)) @ gt
        resid[:, :3, 3] /= s_orb
        sl = sl @ resid
    rel_gt = invert_poses(gt[0]) @ gt
    rel_sl = invert_poses(sl[0]) @ sl
    rel_gt[:, :3, 3] *= p.camera_motion_scale
    rel_sl[:, :3, 3] *= p.camera_motion_scale

    # Base pose: beside the pelvis path, looking at its centroid.
    pel = motion.pelvis[~motion.missing]
    c = pel.mean(0)
    xz = pel[:, [0, 2]] - c[[0, 2]]
    if len(xz) > 1 and np.linalg.norm(xz) > 1e-6:
        _, _, Vt = np.linalg.svd(xz, full_matrices=False)
        u = Vt[0]
    else:
        u = np.array([1.0, 0.0])
    side = np.array([-u[1], 0.0, u[0]])  # horizontal, perpendicular to the path
    floor = _floor_height(motion, body)
    eye = np.array([c[0], floor + p.camera_height, c[2]]) + p.camera_distance * side
    base = _look_at(eye, c)
    return base @ rel_gt, base @ rel_sl


# ------------------------------------------------------------------ the model
def simulate(
    motion: Motion, body: Humanoid, seed: int = 0, params: EstimatorErrors | None = None
) -> SimulatedEstimate:
    """Run the error model and return the estimate with its intermediates.

    Args:
        motion: Clean world motion (y up, grounded on its scene); poses (T, 24, 3)
            axis-angle [rad], pelvis (T, 3) [m], any fps.
        body: The subject's body (floor height for the camera placement).
        seed: Seed of the noise.
        params: :class:`EstimatorErrors`; default calibrated values.

    Returns:
        The :class:`SimulatedEstimate`.
    """
    p = params or EstimatorErrors()
    rng = np.random.default_rng(seed)
    T, dt = motion.n_frames, motion.dt
    cam_true, cam_slam = place_camera(motion, body, p)
    E_true = invert_poses(cam_true)  # world-to-camera
    R_wc, T_wc = E_true[:, :3, :3], E_true[:, :3, 3]

    # --- into the true camera frame
    R_w = Rotation.from_rotvec(motion.poses[:, 0]).as_matrix()
    R_c = R_wc @ R_w
    p_c = np.einsum("tab,tb->ta", R_wc, motion.pelvis) + T_wc

    # --- rotation errors (camera-frame global orientation, local joints)
    root_noise = _rot_noise(
        rng, (T,), p.root_rot_corr_deg, p.root_rot_white_deg, p.rotation_corr_time, dt
    )
    joint_noise = _rot_noise(
        rng, (T, 23), p.joint_rot_corr_deg, p.joint_rot_white_deg, p.rotation_corr_time, dt
    )
    R_c_est = Rotation.from_rotvec(root_noise).as_matrix() @ R_c
    local = Rotation.from_rotvec(motion.poses[:, 1:].reshape(-1, 3))
    local = (local * Rotation.from_rotvec(joint_noise.reshape(-1, 3))).as_rotvec().reshape(T, 23, 3)

    # --- depth along the viewing ray, lateral jitter, sink along gravity
    drift = _lowpass(rng, (T,), p.depth_drift, p.depth_drift_time, dt)
    depth = np.linalg.norm(p_c, axis=1)
    ray = p_c / depth[:, None]
    d_est = depth * (1.0 + p.depth_bias + drift) + rng.standard_normal(T) * p.depth_jitter
    p_c_est = ray * d_est[:, None]
    lateral = rng.standard_normal((T, 2)) * p.lateral_jitter
    p_c_est[:, :2] += lateral
    down_c = np.einsum("tab,b->ta", R_wc, -_UP)  # gravity direction in the camera frame
    p_c_est += p.sink * down_c

    # --- the estimated camera: ORB-SLAM aligned on its first two frames
    if p.slam:
        sim, cam_est = align_trajectory(cam_slam, cam_true, n_frames=2, with_scale=True)
        slam_scale = sim.s
    else:
        cam_est, slam_scale = cam_true.copy(), 1.0
    E_est = invert_poses(cam_est)
    R_w_est, p_w_est = camera_to_world_pose(
        R_c_est, p_c_est, E_est[:, :3, :3], E_est[:, :3, 3], world="y_up"
    )
    if p.output_smoothing > 0:
        # In the world, after the lift: smoothing in the camera frame would leave the
        # hand-held camera's shake in the world estimate (the lift is per frame).
        sigma = p.output_smoothing / dt
        p_w_est = gaussian_filter1d(p_w_est, sigma, axis=0, mode="nearest")
        R_w_est = _smooth_rotations(R_w_est, sigma)
        R_local = Rotation.from_rotvec(local.reshape(-1, 3)).as_matrix().reshape(T, 23, 3, 3)
        R_local = _smooth_rotations(R_local, sigma)
        local = Rotation.from_matrix(R_local.reshape(-1, 3, 3)).as_rotvec().reshape(T, 23, 3)
    poses = np.concatenate([Rotation.from_matrix(R_w_est).as_rotvec()[:, None], local], axis=1)
    est = Motion(
        poses=poses,
        pelvis=p_w_est,
        fps=motion.fps,
        height=motion.height,
        mass=motion.mass,
        betas=motion.betas,
        source=f"simulated estimate of {motion.source} (seed {seed})",
    )
    return SimulatedEstimate(
        motion=est,
        cam_true=cam_true,
        cam_est=cam_est,
        pelvis_cam_true=p_c,
        pelvis_cam_est=p_c_est,
        slam_scale=float(slam_scale),
        params=p,
    )


def simulate_estimate(
    motion: Motion, body: Humanoid, seed: int = 0, params: EstimatorErrors | None = None
) -> Motion:
    """A 4D-Humans + SLAM-like estimate of a clean world motion.

    Args:
        motion: Clean world motion (y up); poses (T, 24, 3) axis-angle [rad],
            pelvis (T, 3) [m], ``fps``. Ground it on its scene first
            (:func:`ground_motion`); the camera height is measured from its feet.
        body: The subject's body.
        seed: Seed of the noise (same seed, same estimate).
        params: :class:`EstimatorErrors`; default the calibrated values.

    Returns:
        The estimate: a :class:`physdyn.Motion` with the same T and fps, no
        contact labels, no ``joints``.
    """
    return simulate(motion, body, seed=seed, params=params).motion
