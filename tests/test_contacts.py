"""Tests of physdyn.contacts: foot points, ground-truth labels, estimated contacts."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import physdyn
from physdyn.contacts import (
    CONTACT_NAMES,
    HEEL_DROP,
    TOE_DROP,
    ContactEstimator,
    estimate_contacts,
    foot_points_from_joints,
    labels_from_ground_truth,
)
from physdyn.errors import InputError
from physdyn.scene import Scene

RNG = np.random.default_rng(1)


def test_constants_match_smpl_neutral_rest_pose():
    data = json.loads((Path(physdyn.__file__).parent / "data" / "smpl24_neutral.json").read_text())
    rest = np.asarray(data["rest_joints_neutral"])
    sole = rest[[10, 11], 1].mean() - TOE_DROP  # the sole is level under both feet
    np.testing.assert_allclose(rest[[7, 8], 1] - HEEL_DROP, sole, atol=1e-12)
    # Hand-computed: ankles at -1.088 / -1.095 m, foot joints at -1.144 / -1.143 m.
    np.testing.assert_allclose(HEEL_DROP, [0.0755, 0.0685], atol=1e-3)
    assert TOE_DROP == 0.02
    assert CONTACT_NAMES == ("left_heel", "left_toe", "right_heel", "right_toe")


def test_foot_points_from_joints():
    from scipy.spatial.transform import Rotation

    from physdyn.skeleton import Skeleton

    rest = Skeleton.neutral().rest_joints * 1.1
    j = np.repeat(rest[None], 5, axis=0) + RNG.normal(size=(5, 1, 3))  # translated rest pose
    p = foot_points_from_joints(j, scale=1.1)
    assert p.shape == (5, 4, 3)
    np.testing.assert_allclose(p[:, 0], j[:, 7] - [0, HEEL_DROP[0] * 1.1, 0])
    np.testing.assert_allclose(p[:, 1], j[:, 10] - [0, TOE_DROP * 1.1, 0])
    np.testing.assert_allclose(p[:, 2], j[:, 8] - [0, HEEL_DROP[1] * 1.1, 0])
    np.testing.assert_allclose(p[:, 3], j[:, 11] - [0, TOE_DROP * 1.1, 0])
    # A foot pitched about its ankle (toes up, heel strike) about an axis across the
    # foot bone, the shank still: the points pitch with it, up to the foot's twist
    # about its bone, which joints cannot show (measured 0.034 mm).
    bone = rest[10] - rest[7]
    axis = np.cross(bone, [0.0, 1.0, 0.0])
    R = Rotation.from_rotvec(0.4 * axis / np.linalg.norm(axis)).as_matrix()
    k = j.copy()
    k[:, 10] = k[:, 7] + (j[:, 10] - j[:, 7]) @ R.T
    pitched = foot_points_from_joints(k, scale=1.1)
    np.testing.assert_allclose(pitched[:, 0], k[:, 7] + R @ [0, -HEEL_DROP[0] * 1.1, 0], atol=1e-4)
    np.testing.assert_allclose(pitched[:, 1], k[:, 10] + R @ [0, -TOE_DROP * 1.1, 0], atol=1e-4)
    # The whole lower leg rotated about its knee, by any rotation (a body facing -z
    # included, where the smallest rotation onto the foot bone put the heel above
    # its ankle): exact.
    for rotvec in ([0.0, np.pi, 0.0], [0.3, -2.0, 0.5]):
        R = Rotation.from_rotvec(rotvec).as_matrix()
        k = j.copy()
        for knee, below in ((4, (7, 10)), (5, (8, 11))):
            k[:, below] = k[:, [knee]] + (j[:, below] - j[:, [knee]]) @ R.T
        turned = foot_points_from_joints(k, scale=1.1)
        for side, (ankle, foot) in enumerate(((7, 10), (8, 11))):
            heel = k[:, ankle] + R @ [0, -HEEL_DROP[side] * 1.1, 0]
            np.testing.assert_allclose(turned[:, 2 * side], heel, atol=1e-12)
            toe = k[:, foot] + R @ [0, -TOE_DROP * 1.1, 0]
            np.testing.assert_allclose(turned[:, 2 * side + 1], toe, atol=1e-12)
    with pytest.raises(InputError, match="joints"):
        foot_points_from_joints(np.zeros((5, 22, 3)))
    with pytest.raises(InputError, match="scale"):
        foot_points_from_joints(j, scale=-1)


def test_labels_from_ground_truth_hand_cases():
    pts = np.zeros((2, 4, 3))
    pts[0, :, 1] = [0.01, 0.049, 0.051, -0.02]  # on, on, off, below the floor = on
    pts[1, :, 1] = [0.3, 0.0, 0.2, 0.04]
    lab = labels_from_ground_truth(pts, Scene.flat())
    np.testing.assert_array_equal(lab, [[1, 1, 0, 1], [0, 1, 0, 1]])
    assert lab.dtype == np.float64
    # On a stairs scene the clearance is measured from each tread.
    st = Scene.stairs(resolution=256)
    pts = np.zeros((1, 4, 3))
    pts[0, :, 2] = [0.15, 0.45, 1.05, 2.6]
    pts[0, :, 1] = [0.17 + 0.03, 0.34 + 0.08, 0.68 + 0.01, 0.04]
    np.testing.assert_array_equal(labels_from_ground_truth(pts, st), [[1, 0, 1, 1]])
    np.testing.assert_array_equal(labels_from_ground_truth(pts, st, threshold=0.02), [[0, 0, 1, 0]])


def _walk(T: int = 240, fps: float = 60.0):
    """One point alternating stance (0.5 s on the floor, still) and swing (0.5 s, up and moving)."""
    t = np.arange(T) / fps
    phase = (t % 1.0) < 0.5
    y = np.where(phase, 0.0, 0.12 * np.sin(np.pi * ((t % 1.0) - 0.5) / 0.5))
    vx = np.where(phase, 0.0, 2.0)
    x = np.cumsum(vx) / fps
    p = np.zeros((T, 4, 3))
    p[:, :, 0] = x[:, None]
    p[:, :, 1] = y[:, None]
    return p, phase


def test_estimate_contacts_stance_and_swing():
    p, stance = _walk()
    c = estimate_contacts(p, 60.0, Scene.flat())
    assert c.shape == (240, 4) and np.all((c >= 0) & (c <= 1))
    on = c[:, 0] >= 0.5
    # Agrees with the truth except within a few frames of each transition.
    assert np.mean(on == stance) > 0.9
    assert np.all(on[5:25]) and not np.any(on[40:55])
    # The same on a raised floor: clearance, not absolute height.
    p2 = p.copy()
    p2[..., 1] += 0.7
    np.testing.assert_allclose(estimate_contacts(p2, 60.0, Scene.flat(0.7)), c)


def test_hysteresis_gives_few_transitions_on_noisy_signal():
    T = 600
    p = np.zeros((T, 4, 3))
    # A still point whose clearance hovers around 5 cm (between the enter and exit
    # thresholds) with 8 mm of noise: a single threshold at 5 cm flickers.
    p[:, :, 1] = 0.05 + 0.008 * RNG.standard_normal((T, 4))
    p[:10, :, 1] = 0.0  # starts in contact
    naive = p[:, 0, 1] < 0.05
    c = estimate_contacts(p, 60.0, Scene.flat()) >= 0.5
    flips = np.abs(np.diff(c.astype(int), axis=0)).sum(axis=0)
    assert np.abs(np.diff(naive.astype(int))).sum() > 100
    assert np.all(flips <= 2)
    # Minimal run length: no contact or gap shorter than the configured minimum.
    est = ContactEstimator(min_contact=0.1, min_gap=0.1)
    c2 = est(p, 60.0, Scene.flat()) >= 0.5
    for k in range(4):
        edges = np.flatnonzero(np.diff(c2[:, k].astype(int))) + 1
        runs = np.diff(np.concatenate([[0], edges, [T]]))
        assert np.all(runs[1:-1] >= 6)


def test_landing_lead_starts_a_contact_early_only_over_low_frames():
    """A foot that lands low but still fast: the speed rule starts its contact when it
    slows; ``landing_lead`` starts it up to that time earlier, but only while the point
    is already below ``exit_height``."""
    fps, T = 30.0, 60
    p = np.zeros((T, 4, 3))
    p[:, :, 1] = 0.2  # in the air
    p[20:, :, 1] = 0.0  # down from frame 20 (0.2 m over one frame: a landing)
    p[:30, :, 0] = 2.0 * np.arange(30)[:, None] / fps  # 2 m/s, until it stops at frame 30
    p[30:, :, 0] = p[29, :, 0]
    est = ContactEstimator(height_window=0.0, speed_window=1 / 15, landing_lead=0.0)
    plain = est(p, fps, Scene.flat())[:, 0] >= 0.5
    start = int(np.argmax(plain))
    assert 28 <= start <= 31 and plain[start:].all()  # starts as the foot slows
    led = ContactEstimator(height_window=0.0, speed_window=1 / 15, landing_lead=0.1)
    early = led(p, fps, Scene.flat())[:, 0] >= 0.5
    assert int(np.argmax(early)) == start - 3 and early[start - 3 :].all()  # 3 frames earlier
    # Not over frames in the air: the lead stops at the landing frame.
    longer = ContactEstimator(height_window=0.0, speed_window=1 / 15, landing_lead=1.0)
    assert int(np.argmax(longer(p, fps, Scene.flat())[:, 0] >= 0.5)) == 20
    with pytest.raises(InputError, match="landing_lead"):
        ContactEstimator(landing_lead=-0.1)


def test_stance_rule_labels_the_slower_foot_under_a_common_swing():
    """Both feet swing at 1.4 m/s (faster than ``exit_speed``) from a shared error; the
    swing foot moves 3 m/s faster on top. The speed rule labels neither; the stance rule
    labels the slower foot's points, and only while they are low."""
    fps, T = 30.0, 60
    t = np.arange(T) / fps
    p = np.zeros((T, 4, 3))
    p[:, :, 0] = 1.4 * t[:, None]  # common swing of every point
    p[:, 2:, 0] += 3.0 * t[:, None]  # the right foot is the swinging one
    p[:, 2:, 1] = 0.02  # low, like a swing foot passing over the floor
    p[40:, 0:2, 1] = 0.3  # the left foot lifts at frame 40
    off = ContactEstimator(stance_ratio=None, landing_lead=0.0)(p, fps, Scene.flat()) >= 0.5
    assert not off.any()
    on = ContactEstimator(landing_lead=0.0)(p, fps, Scene.flat()) >= 0.5
    assert on[5:35, :2].all() and not on[45:, :2].any()  # left foot while it is low
    assert not on[:, 2:].any()  # never the faster foot
    # Similar speeds (ratio < 2): no stance foot.
    q = p.copy()
    q[:, 2:, 0] = p[:, :2, 0] * 1.5
    assert not (ContactEstimator(landing_lead=0.0)(q, fps, Scene.flat()) >= 0.5).any()
    with pytest.raises(InputError, match="stance_ratio"):
        ContactEstimator(stance_ratio=0.5)


def test_still_rule_labels_a_foot_held_still_however_high():
    """An estimate's planted foot can float 20 cm above the floor (a depth or tilt
    error) and swing at 0.3 m/s: too high for the height rule. Held that slow and level
    for ``still_time`` it is in contact; a foot that moves on, rises, hovers for less
    than ``still_time`` or stands higher than ``still_height`` is not."""
    fps, T = 30.0, 60
    t = np.arange(T) / fps
    p = np.zeros((T, 4, 3))
    p[:, :, 1] = 0.2  # every point 20 cm up
    p[:, :2, 0] = 0.3 * t[:, None]  # left foot: slow swing of a planted foot
    p[:, 2:, 0] = 1.5 * t[:, None]  # right foot: a swinging foot's speed
    base = ContactEstimator(landing_lead=0.0)
    off = replace(base, still_time=None)(p, fps, Scene.flat()) >= 0.5
    assert not off.any()  # too high for the other rules
    on = base(p, fps, Scene.flat()) >= 0.5
    assert on[:, :2].all() and not on[:, 2:].any()
    # Rising at 0.6 m/s: not held level (below still_height for 12 frames).
    rising = p.copy()
    rising[:, :2, 1] = 0.1 + 0.6 * t[:, None]
    assert not (base(rising, fps, Scene.flat()) >= 0.5).any()
    assert (replace(base, still_vertical=1.0)(rising, fps, Scene.flat()) >= 0.5)[:8, :2].all()
    # Still for 6 frames (0.2 s) between two 1.5 m/s moves: shorter than still_time.
    brief = p.copy()
    brief[:, :2, 0] = (1.5 * np.clip(t - 1.0, 0.0, None) + 1.5 * np.minimum(t, 0.8))[:, None]
    assert not (base(brief, fps, Scene.flat()) >= 0.5)[:, :2].any()
    # Higher than still_height.
    assert not (base(p + [0.0, 0.3, 0.0], fps, Scene.flat()) >= 0.5).any()
    with pytest.raises(InputError, match="still_height"):
        ContactEstimator(still_height=0.0)
    with pytest.raises(InputError, match="still_time"):
        ContactEstimator(still_time=-0.1)


def test_contacts_bad_input():
    s = Scene.flat()
    with pytest.raises(InputError, match="points"):
        labels_from_ground_truth(np.zeros((3, 5, 3)), s)
    bad = np.zeros((3, 4, 3))
    bad[1, 2, 1] = np.nan
    with pytest.raises(InputError, match="points"):
        labels_from_ground_truth(bad, s)
    with pytest.raises(InputError, match="points"):
        estimate_contacts(bad, 60.0, s)
    with pytest.raises(InputError, match="points"):
        estimate_contacts(np.zeros((0, 4, 3)), 60.0, s)
    with pytest.raises(InputError, match="fps"):
        estimate_contacts(np.zeros((3, 4, 3)), 0.0, s)
    with pytest.raises(InputError, match="threshold"):
        labels_from_ground_truth(np.zeros((3, 4, 3)), s, threshold=0)
    with pytest.raises(InputError, match="exit_height"):
        ContactEstimator(enter_height=0.05, exit_height=0.03)
    with pytest.raises(InputError, match="enter_speed"):
        ContactEstimator(enter_speed=-1)
    one = estimate_contacts(np.zeros((1, 4, 3)), 30.0, s)  # a single frame works
    assert one.shape == (1, 4) and np.all(one >= 0.5)


def test_foot_points_from_joints_match_the_body() -> None:
    """In the rest pose the approximation is exactly the Humanoid's heel and toe points."""
    from physdyn.body import Humanoid

    for height in (1.6, 1.7, 1.9):
        body = Humanoid.from_height(height)
        q = body.rest_q(floor=0.0)
        pts = body.point_positions(q)
        approx = foot_points_from_joints(pts[None, :24], scale=body.skeleton.scale)[0]
        np.testing.assert_allclose(approx, pts[24:], atol=1e-9)


def test_foot_points_from_joints_on_real_motion() -> None:
    """Real mocap (the CMU walk, turning and walking back) on the default body:
    within 2 cm of the body's own sole points in every frame (measured 16.2 mm; the
    smallest rotation onto the foot bone, used before, 84 mm), 1 mm vertically at
    the median (measured 0.9; before 2.5)."""
    from conftest import shared_file

    from physdyn.body import Humanoid

    motion = physdyn.formats.read(shared_file("motion/cmu_131_01_walk.bvh"))
    body = Humanoid.default()
    q = body.q_from_smpl(motion.poses, motion.pelvis)
    err = np.abs(foot_points_from_joints(body.joint_positions(q)) - body.foot_positions(q))
    assert err.max() < 0.02
    assert np.median(err[..., 1]) < 0.001


def test_estimated_contacts_agree_with_hand_annotation_on_a_real_walk() -> None:
    """Real 4D-Humans output (PHALP walk), floor fitted to the feet, against the
    hand-annotated contacts of the clip: what it labels is right, and it finds most."""
    from conftest import shared_file

    from physdyn.formats.csv import read_contact_labels
    from physdyn.frontend import level_on_fitted_floor
    from physdyn.refinement import subject_body

    pkl = shared_file("estimator/phalp_walk.pkl")
    motion = physdyn.formats.read(pkl, focal=1500)
    motion, _ = level_on_fitted_floor(motion)
    body = subject_body(motion)
    feet = body.point_positions(body.q_from_smpl(motion.poses, motion.pelvis))[:, 24:]
    labels = estimate_contacts(feet, motion.fps, Scene.flat()) >= 0.5
    truth = read_contact_labels(shared_file("estimator/phalp_walk_labels.csv")) >= 0.5
    assert labels.shape == truth.shape == (67, 4)
    hits = (labels & truth).sum()
    assert hits / labels.sum() > 0.95  # precision (measured 0.97; 1.00 without landing_lead)
    assert hits / truth.sum() > 0.65  # recall (measured 0.79; the annotation counts whole stances)
