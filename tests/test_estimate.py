"""The estimator-error model (physdyn.estimate): determinism, statistics, camera geometry."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import shared_file

import physdyn
from physdyn.contacts import labels_from_ground_truth
from physdyn.errors import InputError
from physdyn.estimate import (
    DEFAULT_CAMERA_DIR,
    EstimatorErrors,
    ground_motion,
    simulate,
    simulate_estimate,
)
from physdyn.metrics import evaluate


@pytest.fixture(scope="module")
def walk_clip():
    """3 s of the CMU walk at 60 fps on a floor at y = 0, with its body."""
    shared_file("camera/tum_fr1_xyz_groundtruth.txt")
    shared_file("camera/tum_fr1_xyz_orb_mono.txt")
    raw = physdyn.formats.read(shared_file("motion/cmu_131_01_walk.bvh"))
    half = replace(
        raw, poses=raw.poses[::2], pelvis=raw.pelvis[::2], joints=raw.joints[::2], fps=raw.fps / 2
    )
    body = physdyn.Humanoid.from_joints(half.joints)
    clip = ground_motion(half.slice(150, 330), body)
    return clip, body


def _joints(body, motion):
    return body.joint_positions(body.q_from_smpl(motion.poses, motion.pelvis))


def test_shapes_and_finite(walk_clip):
    clip, body = walk_clip
    est = simulate_estimate(clip, body, seed=0)
    assert isinstance(est, physdyn.Motion)
    assert est.poses.shape == clip.poses.shape and est.pelvis.shape == clip.pelvis.shape
    assert est.fps == clip.fps
    assert np.isfinite(est.poses).all() and np.isfinite(est.pelvis).all()


def test_deterministic(walk_clip):
    clip, body = walk_clip
    a = simulate_estimate(clip, body, seed=3)
    b = simulate_estimate(clip, body, seed=3)
    c = simulate_estimate(clip, body, seed=4)
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.pelvis, b.pelvis)
    assert np.abs(a.pelvis - c.pelvis).max() > 1e-3
    assert np.abs(a.poses - c.poses).max() > 1e-3


def test_error_statistics_near_targets(walk_clip):
    """Loose bounds around the paper's 4D-Humans row (MPJPE 128, PA 52, sliding 14, pen 85 %)."""
    clip, body = walk_clip
    scene = physdyn.Scene.flat()
    q = body.q_from_smpl(clip.poses, clip.pelvis)
    P = body.point_positions(q)
    labels = labels_from_ground_truth(P[:, 24:], scene)
    est = simulate_estimate(clip, body, seed=0)
    m = evaluate(_joints(body, est), P[:, :24], clip.fps, scene=scene, contacts=labels)
    assert 60.0 < m["MPJPE"] < 250.0
    assert 20.0 < m["PA-MPJPE"] < 100.0
    assert m["PA-MPJPE"] < m["MPJPE"]
    assert 5.0 < m["foot_sliding"] < 40.0
    assert m["penetration_pct"] > 50.0
    assert 0.2 < m["RTE"] < 5.0


def test_depth_error_along_the_viewing_ray(walk_clip):
    """With the true camera (no SLAM), the pelvis error is mostly along the camera->pelvis ray."""
    clip, body = walk_clip
    params = EstimatorErrors(slam=False, sink=0.0)
    sim = simulate(clip, body, seed=0, params=params)
    centre = sim.cam_true[:, :3, 3]
    ray = clip.pelvis - centre
    ray /= np.linalg.norm(ray, axis=1, keepdims=True)
    err = sim.motion.pelvis - clip.pelvis
    along = np.einsum("ta,ta->t", err, ray)
    across = np.linalg.norm(err - along[:, None] * ray, axis=1)
    assert np.sqrt(np.mean(along**2)) > 3.0 * np.sqrt(np.mean(across**2))
    # The camera is a few metres away and moves (hand-held).
    dist = np.linalg.norm(clip.pelvis - centre, axis=1)
    assert 2.0 < dist.min() and dist.max() < 6.0
    assert np.ptp(centre, axis=0).max() > 0.05


def test_error_grows_with_distance_from_camera(walk_clip):
    """The same depth bias displaces the body more when the camera is farther."""
    clip, body = walk_clip
    base = dict(
        slam=False, sink=0.0, depth_drift=0.0, depth_jitter=0.0, lateral_jitter=0.0, depth_bias=0.05
    )
    near = simulate(clip, body, params=EstimatorErrors(camera_distance=2.5, **base)).motion
    far = simulate(clip, body, params=EstimatorErrors(camera_distance=5.0, **base)).motion
    e_near = np.linalg.norm(near.pelvis - clip.pelvis, axis=1).mean()
    e_far = np.linalg.norm(far.pelvis - clip.pelvis, axis=1).mean()
    assert e_far > 1.6 * e_near


def test_slam_path_changes_the_world_not_the_camera_frame(walk_clip):
    clip, body = walk_clip
    with_slam = simulate(clip, body, seed=0)
    without = simulate(clip, body, seed=0, params=EstimatorErrors(slam=False))
    np.testing.assert_allclose(with_slam.pelvis_cam_est, without.pelvis_cam_est)
    d = np.linalg.norm(with_slam.motion.pelvis - without.motion.pelvis, axis=1)
    assert 1e-3 < d.mean() < 0.3  # centimetre-level SLAM error, not metres
    assert 0.5 < with_slam.slam_scale < 2.0
    # Aligned on the first two frames: the estimated camera starts where the true one is.
    np.testing.assert_allclose(
        with_slam.cam_est[:2, :3, 3], with_slam.cam_true[:2, :3, 3], atol=0.02
    )


def test_no_noise_reproduces_the_motion(walk_clip):
    clip, body = walk_clip
    zero = EstimatorErrors(
        slam=False,
        root_rot_corr_deg=0,
        root_rot_white_deg=0,
        joint_rot_corr_deg=0,
        joint_rot_white_deg=0,
        depth_bias=0,
        depth_drift=0,
        depth_jitter=0,
        lateral_jitter=0,
        sink=0,
        output_smoothing=0,
    )
    est = simulate_estimate(clip, body, params=zero)
    np.testing.assert_allclose(est.pelvis, clip.pelvis, atol=1e-9)
    np.testing.assert_allclose(_joints(body, est), _joints(body, clip), atol=1e-9)


def test_bad_parameters_and_too_long_motion(walk_clip):
    clip, body = walk_clip
    with pytest.raises(InputError):
        EstimatorErrors(camera_distance=0.0)
    with pytest.raises(InputError):
        EstimatorErrors(depth_jitter=-1.0)
    long = replace(clip, fps=5.0)  # 180 frames at 5 fps = 36 s > the ORB trajectory's 18.6 s
    with pytest.raises(InputError):
        simulate_estimate(long, body)
    assert DEFAULT_CAMERA_DIR.name == "camera"


def test_output_smoothing_lowers_jitter_not_pose_accuracy(walk_clip):
    clip, body = walk_clip
    rough = simulate_estimate(clip, body, seed=0, params=EstimatorErrors(output_smoothing=0.0))
    smooth = simulate_estimate(clip, body, seed=0)
    gt = _joints(body, clip)
    m_rough = evaluate(_joints(body, rough), gt, clip.fps)
    m_smooth = evaluate(_joints(body, smooth), gt, clip.fps)
    assert EstimatorErrors().output_smoothing > 0
    assert m_smooth["jitter"] < 0.2 * m_rough["jitter"]
    assert m_smooth["MPJPE"] < 1.1 * m_rough["MPJPE"]
    # Poses stay rotations: the smoothed rotation vectors map to proper rotations.
    assert np.isfinite(smooth.poses).all()


def test_smoothed_rotations_are_rotations():
    from scipy.spatial.transform import Rotation

    from physdyn.estimate import _smooth_rotations

    R = Rotation.from_rotvec(np.random.default_rng(0).normal(size=(50, 3))).as_matrix()
    S = _smooth_rotations(R, 2.0)
    np.testing.assert_allclose(
        S @ np.swapaxes(S, -1, -2), np.broadcast_to(np.eye(3), S.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(S), 1.0, atol=1e-12)
    const = np.broadcast_to(R[0], (20, 3, 3))
    np.testing.assert_allclose(_smooth_rotations(const, 3.0), const, atol=1e-12)
