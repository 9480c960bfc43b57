from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from physdyn import frontend as fe
from physdyn.errors import InputError
from physdyn.motion import Motion
from physdyn.transforms import Similarity

RNG = np.random.default_rng(0)


def _rigid(R, t):
    T = np.tile(np.eye(4), (len(R), 1, 1))
    T[:, :3, :3] = R
    T[:, :3, 3] = t
    return T


def test_camera_to_world_pose_known_rig():
    n = 5
    R_w = Rotation.random(n, random_state=1).as_matrix()
    p_w = RNG.normal(size=(n, 3))
    R = Rotation.random(n, random_state=2).as_matrix()
    T = RNG.normal(size=(n, 3))
    R_c = R @ R_w
    p_c = np.einsum("tab,tb->ta", R, p_w) + T
    R2, p2 = fe.camera_to_world_pose(R_c, p_c, R, T, world="y_up")
    np.testing.assert_allclose(R2, R_w, atol=1e-12)
    np.testing.assert_allclose(p2, p_w, atol=1e-12)
    # No trajectory: the OpenCV camera is turned y up (180° about x).
    R3, p3 = fe.camera_to_world_pose(R_c, p_c)
    np.testing.assert_allclose(p3, p_c * [1, -1, -1])
    np.testing.assert_allclose(R3, fe.CV_TO_WORLD @ R_c)
    pts = fe.camera_to_world_points(p_c[:, None], R, T, world="y_up")
    np.testing.assert_allclose(pts[:, 0], p_w, atol=1e-12)
    with pytest.raises(InputError):
        fe.camera_to_world_pose(R_c, p_c, R[:3], T[:3])


def test_invert_poses():
    P = _rigid(Rotation.random(4, random_state=3).as_matrix(), RNG.normal(size=(4, 3)))
    np.testing.assert_allclose(fe.invert_poses(P) @ P, np.tile(np.eye(4), (4, 1, 1)), atol=1e-12)


def _ref_traj(n=40):
    t = np.linspace(0, 1, n)
    c = np.stack([np.sin(3 * t), 0.3 * t, np.cos(2 * t)], 1)
    R = Rotation.from_rotvec(np.stack([0.2 * t, t, 0.1 * np.ones(n)], 1)).as_matrix()
    return _rigid(R, c)


@pytest.mark.parametrize("n_frames", [None, 2, 1, 10])
def test_align_trajectory_recovers_similarity(n_frames):
    ref = _ref_traj()
    S = Similarity(0.37, Rotation.from_rotvec([0.3, -1.0, 0.5]).as_matrix(), [1.0, 2.0, -0.5])
    # est = S^-1 ref
    est = ref.copy()
    est[:, :3, :3] = S.R.T @ ref[:, :3, :3]
    est[:, :3, 3] = (ref[:, :3, 3] - S.t) @ S.R / S.s
    sim, aligned = fe.align_trajectory(est, ref, n_frames=n_frames, with_scale=n_frames != 1)
    if n_frames != 1:
        assert sim.s == pytest.approx(S.s, rel=1e-9)
    np.testing.assert_allclose(sim.R, S.R, atol=1e-9)
    if n_frames != 1:
        assert fe.ate_rmse(aligned, ref) < 1e-9
        np.testing.assert_allclose(aligned, ref, atol=1e-9)


def test_align_trajectory_two_frames_with_noise_is_bounded():
    ref = _ref_traj()
    est = ref.copy()
    est[:, :3, 3] = est[:, :3, 3] * 2.0 + RNG.normal(scale=0.002, size=(len(est), 3))
    sim, aligned = fe.align_trajectory(est, ref, n_frames=2)
    assert abs(sim.s - 0.5) < 0.05
    assert fe.ate_rmse(aligned, ref) < 0.05


def test_associate():
    a = np.array([0.0, 0.1, 0.2, 0.5])
    b = np.array([0.205, 0.095, 0.31, 0.0])
    ia, ib = fe.associate(a, b, max_dt=0.02)
    assert ia.tolist() == [0, 1, 2]
    assert ib.tolist() == [3, 1, 0]


def test_fit_floor_and_level_known_plane():
    T = 120
    Q = Rotation.from_rotvec([0.15, 0.0, -0.1]).as_matrix()  # world tilted by ~10°
    # Two feet: planted phases on the floor y = -0.4 (in the level frame), swings above it.
    t = np.arange(T) / 30.0
    pts = np.zeros((T, 2, 3))
    for k, phase in enumerate((0.0, np.pi)):
        swing = np.maximum(np.sin(2 * np.pi * t + phase), 0)
        pts[:, k, 0] = 0.6 * t + 0.2 * k
        pts[:, k, 1] = -0.4 + 0.12 * swing
        pts[:, k, 2] = 0.1 * k + 0.05 * np.cos(t)
    pts += RNG.normal(scale=0.002, size=pts.shape)
    tilted = pts @ Q.T
    fit = fe.fit_floor(tilted, fps=30.0)
    n_true = Q @ [0, 1, 0]
    assert np.degrees(np.arccos(fit.normal @ n_true)) < 1.0
    assert fit.residual_rms < 0.005
    assert fit.inliers.shape == (T, 2)
    # Level a motion living in the tilted world.
    poses = np.zeros((T, 24, 3))
    poses[:, 0] = Rotation.from_matrix(np.tile(Q, (T, 1, 1))).as_rotvec()
    m = Motion(
        poses=poses,
        pelvis=tilted[:, 0] + Q @ [0, 0.9, 0],
        fps=30.0,
        joints=np.repeat(tilted[:, :1], 24, axis=1),
    )
    lv = fe.level_to_floor(m, fit)
    R0 = Rotation.from_rotvec(lv.poses[:, 0]).as_matrix()
    assert np.all(R0[:, 1, 1] > np.cos(np.radians(1.0)))  # the body is upright again
    low = lv.joints[:, 0, 1]
    assert abs(np.median(low[fit.inliers[:, 0]])) < 0.005
    assert np.allclose(lv.pelvis[:, 1] - lv.joints[:, 0, 1], 0.9, atol=0.02)


def test_one_euro_filter():
    f = fe.OneEuroFilter(min_cutoff=1.0, beta=0.0)
    const = np.full((50, 3), 2.5)
    np.testing.assert_allclose(f.filter(const, 30.0), const)
    x = np.sin(np.linspace(0, 4, 200))[:, None] + RNG.normal(scale=0.05, size=(200, 1))
    y = f.filter(x, 60.0)
    assert np.std(np.diff(y[:, 0])) < 0.3 * np.std(np.diff(x[:, 0]))
    # Causal: the first 100 outputs do not depend on later samples.
    y2 = f.filter(np.concatenate([x[:100], 100 + x[100:]]), 60.0)
    np.testing.assert_allclose(y[:100], y2[:100])
    # Paper values follow a fast step with beta > 0.
    g = fe.OneEuroFilter()
    step = np.concatenate([np.zeros(30), np.ones(60)])
    assert g.filter(step, 30.0)[-1] > 0.9


def test_zero_lag_one_euro_filter_follows_a_ramp_without_lag():
    """A first-order low-pass (beta 0) trails a ramp x = v t by v tau, tau = 1 / (2 pi f_c)
    (the discrete filter exactly: (1 - alpha) / alpha = tau / dt); run backward it
    leads by as much, so the mean of the two passes is the ramp itself, and on a
    sinusoid at the cutoff it has no phase and half the amplitude (Re H = 1 / 2)."""
    fps, v = 100.0, 1.3
    t = np.arange(1000) / fps
    f = fe.OneEuroFilter(min_cutoff=1.0, beta=0.0)
    tau = 1.0 / (2.0 * np.pi)
    ramp = (v * t)[:, None]
    mid = slice(300, 700)  # the start-up transients have decayed (0.94^300 ~ 1e-8)
    np.testing.assert_allclose(f.filter(ramp, fps)[mid], ramp[mid] - v * tau, atol=1e-6)
    np.testing.assert_allclose(f.filter(ramp, fps, zero_lag=True)[mid], ramp[mid], atol=1e-6)
    wave = np.sin(2.0 * np.pi * t)[:, None]  # at the cutoff
    y = f.filter(wave, fps, zero_lag=True)[mid, 0]
    gain, quad = np.linalg.lstsq(
        np.column_stack([wave[mid, 0], np.cos(2.0 * np.pi * t[mid])]), y, rcond=None
    )[0]
    assert gain == pytest.approx(0.5, abs=0.02) and abs(quad) < 1e-3  # no phase
    dropout = wave.copy()
    dropout[400:403] = np.nan
    assert np.array_equal(np.isnan(f.filter(dropout, fps, zero_lag=True)), np.isnan(dropout))


def test_one_euro_filter_keeps_dropouts_out_of_its_state():
    x = np.sin(np.linspace(0, 3, 40))[:, None].repeat(2, axis=1)
    x[10:13, 0] = np.nan  # a dropout
    x[:5, 1] = np.nan  # a channel that starts late
    y = fe.OneEuroFilter(1.0, 0.7).filter(x, 30.0)
    np.testing.assert_array_equal(np.isnan(y), np.isnan(x))
    # Over the dropout the state is held: the first sample after it is filtered
    # from the last one before, as if the gap had not been sampled.
    clean = fe.OneEuroFilter(1.0, 0.7).filter(np.delete(x[:, :1], [10, 11, 12], axis=0), 30.0)
    assert y[13, 0] != x[13, 0] and np.isfinite(y[13:, 0]).all()
    np.testing.assert_allclose(y[:10, 0], clean[:10, 0])
    assert y[5, 1] == x[5, 1]  # the late channel starts from its first sample
    m = Motion(poses=np.full((20, 24, 3), 0.1), pelvis=np.zeros((20, 3)), fps=30.0)
    poses = m.poses.copy()
    poses[5:7] = np.nan
    s = fe.smooth_motion(Motion(poses=poses, pelvis=np.zeros((20, 3)), fps=30.0))
    np.testing.assert_array_equal(np.isnan(s.poses).any(axis=(1, 2)), np.isnan(poses[:, 0, 0]))
    np.testing.assert_allclose(s.poses[7:], 0.1, atol=1e-12)  # constant: filtered unchanged


def test_smooth_motion_no_wrap_jump():
    T = 60
    # Root spinning about y through angle pi: axis-angle jumps from +pi to -pi.
    ang = np.linspace(np.pi - 0.3, np.pi + 0.3, T)
    poses = np.zeros((T, 24, 3))
    poses[:, 0] = Rotation.from_rotvec(np.outer(ang, [0, 1, 0])).as_rotvec()
    assert np.abs(np.diff(poses[:, 0], axis=0)).max() > 3.0  # the wrap is there
    m = Motion(poses=poses, pelvis=np.zeros((T, 3)), fps=30.0)
    s = fe.smooth_motion(m)
    err = (
        Rotation.from_rotvec(s.poses[:, 0]).inv() * Rotation.from_rotvec(poses[:, 0])
    ).magnitude()
    assert err.max() < 0.1  # only filter lag; a wrap jump would give ~pi
    assert s.poses.shape == m.poses.shape


def test_handeye_known_answer():
    def T_(rv, t):
        return _rigid(Rotation.from_rotvec([rv]).as_matrix(), [t])[0]

    X = T_([0.1, 0.2, 0.3], [0.05, 0.0, 0.1])  # true hand-eye
    T_EH = T_([0.0, 1.0, 0.0], [1.0, 2.0, 3.0])
    T_MF = T_([0.3, 0.0, 0.2], [0.0, 0.1, 1.2])
    T_EF = T_EH @ X @ T_MF
    np.testing.assert_allclose(fe.handeye(T_EH, T_EF, T_MF), X, atol=1e-12)


def test_reject_outliers():
    P = _rigid(np.tile(np.eye(3), (20, 1, 1)), RNG.normal(scale=0.001, size=(20, 3)) + [1, 2, 3])
    P[[3, 11], :3, 3] += [0.2, 0.0, 0.0]
    mask = fe.reject_outliers(P)
    assert not mask[3] and not mask[11] and mask.sum() >= 16


def test_torso_prior_for_the_floor_on_real_clips():
    """The torso-up prior changes nothing on a walk and halves the tilt on stairs."""
    import physdyn
    from physdyn import frontend

    fits = {}
    for clip in ("phalp_walk", "phalp_stair_up"):
        from conftest import shared_file

        path = shared_file(f"estimator/{clip}.pkl")
        m = physdyn.formats.read(path, focal=1500.0)
        up = frontend.torso_up(m)
        plain = frontend.fit_floor(frontend.foot_points(m), m.fps)
        hinted = frontend.fit_floor(frontend.foot_points(m), m.fps, up_hint=up, max_tilt_deg=20.0)
        fits[clip] = [np.degrees(np.arccos(np.clip(f.normal @ up, -1, 1))) for f in (plain, hinted)]
        if clip == "phalp_walk":
            assert np.degrees(np.arccos(plain.normal @ hinted.normal)) < 5.0
    assert fits["phalp_stair_up"][1] < 0.6 * fits["phalp_stair_up"][0]
    assert fits["phalp_stair_up"][1] <= 20.0 + 1e-6


# ------------------------------------------------------------------ footholds
def _stairs_walk(seed: int | None = None):
    import physdyn
    from physdyn import synthetic
    from physdyn.demo import demo_scene

    body = physdyn.Humanoid.default()
    scene = demo_scene()  # 3 x 15 cm stairs 2.5 m ahead, then a landing
    walk = synthetic.walk(body, n_steps=13, scene=scene)
    if seed is not None:
        walk = synthetic.corrupt(walk, seed=seed, body=body)
    return body, scene, walk


def test_footholds_of_a_walk_up_stairs_are_its_treads():
    """The clean walk's raised plants stand on its treads: one box each, at their heights."""
    from physdyn.frontend import auto_scene

    _, scene, walk = _stairs_walk()
    _, found, _, holds = auto_scene(walk)
    assert len(holds) == 9 and found.name.startswith("floor + 9 footholds")
    for f in holds:
        tread = float(scene.height(f.centre[0], f.centre[2]))
        assert tread > 0.1 and abs(f.centre[1] - tread) < 0.002
        assert abs(np.degrees(f.heading) + 90.0) < 20.0  # the walk goes along +z
        # The box is under the foot: its top is the tread's, the floor around it y = 0.
        assert float(found.height(f.centre[0], f.centre[2])) == pytest.approx(f.centre[1])
    assert not found.has_overhangs  # boxes stand on the floor: the fast path
    x, z = holds[0].centre[[0, 2]]
    assert float(found.height(x + 0.5, z)) == 0.0  # half a metre to the side: floor


def test_a_foothold_box_covers_the_heel_and_toe_of_a_turned_foot():
    """A foot turned 63 deg off the direction of travel (+x): its box, turned to the
    travel, covers the heel and toe with the 8 cm margin across (a centred 0.28 x 0.20 m
    box leaves the toe over its edge) and is the least length, 0.28 m, along."""
    from dataclasses import replace

    from physdyn.frontend import Foothold, foothold_scene

    heel, toe = np.array([0.0, 0.3, 0.0]), np.array([0.08, 0.3, -0.16])
    hold = Foothold(
        side=0, frames=(0, 10), centre=0.5 * (heel + toe), heading=0.0, feet=np.stack([heel, toe])
    )
    covering, centred = foothold_scene([hold]), foothold_scene([replace(hold, feet=None)])
    ring = [(dx, dz) for dx in (-0.07, 0.0, 0.07) for dz in (-0.07, 0.0, 0.07)]
    for x, _, z in (heel, toe):
        h = covering.height([x + dx for dx, _ in ring], [z + dz for _, dz in ring])
        np.testing.assert_allclose(h, 0.3, atol=1e-6)
    assert float(centred.height(toe[0], toe[2] - 0.07)) == pytest.approx(0.0, abs=1e-6)
    # Along: 0.28 m around the span's middle (x = 0.04); across: the span and the margin.
    for x, z, top in (
        (0.04 + 0.135, -0.08, 0.3),
        (0.04 + 0.145, -0.08, 0.0),
        (0.04, -0.24 + 0.005, 0.3),
        (0.04, -0.24 - 0.005, 0.0),
        (0.04, 0.08 - 0.005, 0.3),
        (0.04, 0.08 + 0.005, 0.0),
    ):
        assert float(covering.height(x, z)) == pytest.approx(top, abs=1e-6), (x, z)


def test_footholds_of_an_estimate_and_of_a_flat_walk():
    """Corrupted estimates of the walk up stairs find the same plants a few cm off; a
    walk on the flat floor finds none, and its scene is the floor itself.

    The error is mostly the floor's tilt, fitted to an estimate that drifts (1-2.3 deg
    over these seeds); measured over seeds 0-3: at most 6.9 cm, median 2.2 cm (a
    foothold on the wrong tread would be 15 cm off)."""
    import physdyn
    from physdyn import synthetic
    from physdyn.frontend import auto_scene

    errors = []
    for seed in range(4):
        _, scene, est = _stairs_walk(seed=seed)
        _, _, _, holds = auto_scene(est)
        assert len(holds) == 9, seed
        tops = np.array([f.centre[1] for f in holds])
        treads = np.array([float(scene.height(f.centre[0], f.centre[2])) for f in holds])
        errors.append(np.abs(tops - treads))
    assert np.max(errors) < 0.10 and np.median(errors) < 0.03
    body = physdyn.Humanoid.default()
    flat = synthetic.corrupt(synthetic.walk(body, n_steps=8), seed=0, body=body)
    _, floor, _, none = auto_scene(flat)
    assert none == [] and floor.is_flat


def test_a_walk_down_stairs_stands_on_its_lowest_plant():
    """The walk played backwards from the landing, cut before it reaches the bottom
    floor, fits its floor to the landing: the motion is raised so that its lowest
    plant (the first tread) is on the floor and the others stand on boxes."""
    from dataclasses import replace

    from physdyn.frontend import auto_scene, find_footholds, level_on_fitted_floor

    _, _, walk = _stairs_walk()
    n = round(0.6 * walk.n_frames)
    down = replace(
        walk,
        poses=walk.poses[::-1][:n].copy(),
        pelvis=walk.pelvis[::-1][:n].copy(),
        joints=walk.joints[::-1][:n].copy(),
        contacts=None,
    )
    on_landing, fit = level_on_fitted_floor(down)
    assert fit.offset == pytest.approx(0.45, abs=0.01)  # the floor fitted to the landing
    assert min(f.centre[1] for f in find_footholds(on_landing, rise=None)) < -0.25
    levelled, _, raised, holds = auto_scene(down)
    assert min(f.centre[1] for f in find_footholds(levelled, rise=None)) == pytest.approx(
        0, abs=0.01
    )
    # The returned fit is the whole move, the raise included: undone, it gives the input.
    back = fe.transform_motion(levelled, np.linalg.inv(fe.levelling(raised)))
    np.testing.assert_allclose(back.pelvis, down.pelvis, atol=1e-9)
    np.testing.assert_allclose(back.joints, down.joints, atol=1e-9)
    assert _rot_err(back.poses[:, 0], down.poses[:, 0]) < 1e-9
    assert raised.offset == pytest.approx(0.15, abs=0.01)  # the first tread's height
    np.testing.assert_allclose(
        sorted({round(f.centre[1], 2) for f in holds}), [0.15, 0.3], atol=0.01
    )


def test_a_raised_foot_that_bears_no_weight_is_not_a_foothold():
    """A dancer's slowly raised foot is slow but not under the body (the pelvis never
    gets near standing height above it): the real AIST++ dance and CMU walk, on flat
    floors, get no footholds; the plants of the real stair climb all bear it."""
    from conftest import shared_file

    import physdyn
    from physdyn.frontend import auto_scene, find_footholds, level_on_fitted_floor

    dance = physdyn.formats.read(shared_file("motion/aistpp_gWA_dance_smpl.pkl"))
    levelled, _ = level_on_fitted_floor(dance)
    raised = find_footholds(levelled, support=0.0)  # every slow foot 8 cm up
    assert len(raised) >= 3  # the dance holds a foot up slowly (measured 4)
    assert find_footholds(levelled) == []
    walk = physdyn.formats.read(shared_file("motion/cmu_131_01_walk.bvh"))
    assert auto_scene(walk)[3] == []
    stairs = physdyn.formats.read(shared_file("estimator/phalp_stair_up.pkl"), focal=1500)
    climb, _ = level_on_fitted_floor(stairs)
    assert len(find_footholds(climb)) == len(find_footholds(climb, support=0.0)) == 10


def _rot_err(a: np.ndarray, b: np.ndarray) -> float:
    """Largest angle between two (T, 3) rotation-vector arrays [rad]."""
    return float((Rotation.from_rotvec(a).inv() * Rotation.from_rotvec(b)).magnitude().max())


def test_fit_floor_fits_only_the_height_of_a_clip_too_short_for_a_tilt() -> None:
    """Two frames of two feet, one 2 cm higher than the other: no floor tilts under them."""
    from physdyn.frontend import fit_floor

    feet = np.array([[[0.0, 0.00, 0.0], [0.0, 0.00, 0.2], [0.3, 0.02, 0.0], [0.3, 0.02, 0.2]]])
    feet = np.repeat(feet, 2, axis=0)
    up = np.array([0.0, 1.0, 0.0])
    fit = fit_floor(feet, fps=30.0, up_hint=up)
    np.testing.assert_array_equal(fit.normal, up)
    assert fit.offset == pytest.approx(0.01)
    long = np.repeat(feet[:1], 5, axis=0)  # 5 frames of the same stance: the tilt is fitted
    assert fit_floor(long, fps=30.0, up_hint=up).normal[0] < -0.05


def test_the_front_end_does_not_depend_on_the_heading() -> None:
    """The real PHALP walk turned about the vertical: its sole points turn with it, its
    floor is the same and no foothold appears. The sole points used to take the foot's
    rotation as the smallest one onto its bone, which put a heel 12 cm off for a body
    facing -z, and the footholds took per-coordinate medians, which do not turn with the
    points; turned by 90 or 180 deg this walk then got a box, and the stair climb's
    feet carried 0.56-0.81 of its weight instead of 0.94 at its recorded heading."""
    from conftest import shared_file
    from scipy.spatial.transform import Rotation

    import physdyn
    from physdyn.frontend import (
        auto_scene,
        foot_points,
        smooth_estimate,
        torso_up,
        transform_motion,
    )

    track = physdyn.formats.read(shared_file("estimator/phalp_walk.pkl"), focal=1500)
    walk = smooth_estimate(track)
    feet = foot_points(walk)
    levelled, _, _, holds = auto_scene(walk)
    assert holds == []
    heights = foot_points(levelled)[..., 1]
    for deg in (90, 180, 270):
        T = np.eye(4)
        T[:3, :3] = Rotation.from_rotvec(np.radians(deg) * torso_up(walk)).as_matrix()
        turned = transform_motion(walk, T)
        np.testing.assert_allclose(foot_points(turned), feet @ T[:3, :3].T, atol=1e-9)
        levelled, _, _, holds = auto_scene(turned)
        assert holds == [], deg
        np.testing.assert_allclose(foot_points(levelled)[..., 1], heights, atol=1e-6)
    # The stair climb's boxes turn with it: the same tops, the same distances between
    # them and the same turns from one to the next (per-coordinate medians moved them by
    # up to 5 mm, which moved the feet's share by a tenth of the body weight).
    climb = smooth_estimate(
        physdyn.formats.read(shared_file("estimator/phalp_stair_up.pkl"), focal=1500)
    )
    boxes = []
    for deg in (0, 180):
        T = np.eye(4)
        T[:3, :3] = Rotation.from_rotvec(np.radians(deg) * torso_up(climb)).as_matrix()
        boxes.append(auto_scene(transform_motion(climb, T))[3])
    assert len(boxes[0]) == len(boxes[1]) == 9
    for key in (
        lambda hs: [h.centre[1] for h in hs],
        lambda hs: np.linalg.norm(np.diff([h.centre for h in hs], axis=0), axis=1),
        lambda hs: np.angle(np.exp(1j * np.diff([h.heading for h in hs]))),
    ):
        np.testing.assert_allclose(key(boxes[0]), key(boxes[1]), atol=1e-9)


def test_geometric_median_turns_with_its_points() -> None:
    from scipy.spatial.transform import Rotation

    from physdyn.frontend import geometric_median

    # Three points on a line: the middle one (the mean is elsewhere); an outlier barely moves it.
    np.testing.assert_allclose(geometric_median(np.array([[0.0], [1.0], [10.0]])), [1.0], atol=1e-6)
    pts = np.random.default_rng(0).normal(size=(40, 3))
    pts[0] = [50.0, 0.0, 0.0]
    R = Rotation.from_rotvec([0.3, -1.2, 0.7]).as_matrix()
    np.testing.assert_allclose(geometric_median(pts @ R.T), R @ geometric_median(pts), atol=1e-9)
    assert np.linalg.norm(geometric_median(pts)) < 0.5  # the mean is 1.25 away
    with pytest.raises(InputError, match="points"):
        geometric_median(np.zeros((0, 3)))


def test_torso_up_leaves_missing_frames_out() -> None:
    from dataclasses import replace

    import physdyn
    from physdyn import synthetic
    from physdyn.frontend import torso_up

    walk = synthetic.walk(physdyn.Humanoid.default(), n_steps=2)
    poses, pelvis = walk.poses.copy(), walk.pelvis.copy()
    poses[3], pelvis[3] = np.nan, np.nan
    gappy = replace(walk, poses=poses, pelvis=pelvis, joints=None)
    up = torso_up(gappy)
    assert np.isfinite(up).all() and up[1] > 0.99 and np.linalg.norm(up) == pytest.approx(1.0)
