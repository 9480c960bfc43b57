"""Tests of physdyn.tilt: the per-frame fit by hand, recovery of a known tilt, refine."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import physdyn
from physdyn import synthetic
from physdyn.errors import InputError
from physdyn.reference import tracked_reference
from physdyn.tilt import correct_tilt, tilt_angles


def test_tilt_angles_by_hand() -> None:
    # Two points 0.1 m either side of the pelvis along x, 0.9 m below it: the one
    # at +x 1 cm too high, the other 1 cm too low. Rows w_z r_x + b = -c give
    # H = diag(lam, 2 * 0.1^2 + lam, 2), g = (0, 0.1 * -0.01 - 0.1 * 0.01, 0).
    pts = np.array([[[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0]]])
    pelvis = np.array([[0.0, 0.9, 0.0]])
    on = np.ones((1, 2), dtype=bool)
    c = np.array([[0.01, -0.01]])
    for lam in (0.02, 1e-3):
        w = tilt_angles(pts, pelvis, on, c, damping=lam)
        np.testing.assert_allclose(w[0], [0.0, 0.0, -0.002 / (0.02 + lam)], atol=1e-9)
    # The fit is linear in w: the height change of point k is (w x r_k)_y.
    w = tilt_angles(pts, pelvis, on, c, damping=1e-9)
    rise = np.cross(w[0], pts[0] - pelvis[0])[:, 1]
    np.testing.assert_allclose(rise - rise.mean(), -c[0], atol=1e-9)
    # Fore-aft points measure pitch: rows -w_x r_z + b = -c.
    fa = np.array([[[0.0, 0.0, 0.3], [0.0, 0.0, -0.3]]])
    w = tilt_angles(fa, pelvis, on, np.array([[0.03, -0.03]]), damping=1e-9)
    np.testing.assert_allclose(w[0], [0.1, 0.0, 0.0], atol=1e-6)
    # One labelled point: its clearance goes to the offset b, the tilt stays ~0.
    one = tilt_angles(pts, pelvis, np.array([[True, False]]), c, damping=0.02)
    assert np.abs(one).max() < 1e-6
    assert np.all(tilt_angles(pts, pelvis, np.zeros((1, 2), bool), c) == 0.0)
    with pytest.raises(InputError, match="damping"):
        tilt_angles(pts, pelvis, on, c, damping=0.0)
    with pytest.raises(InputError, match="contact"):
        tilt_angles(pts, pelvis, on[:, :1], c)


@pytest.fixture(scope="module")
def walk() -> tuple[physdyn.Humanoid, physdyn.Motion]:
    body = physdyn.Humanoid.default()
    return body, synthetic.walk(body, n_steps=4)


def _tilted(q: np.ndarray, fps: float, amplitude_deg: float) -> np.ndarray:
    """q with the root pitched about the pelvis (world x: the walk goes along z), slowly."""
    t = np.arange(len(q)) / fps
    w = np.radians(amplitude_deg) * np.sin(2 * np.pi * 0.3 * t)[:, None] * [1.0, 0.0, 0.0]
    out = q.copy()
    out[:, 3:7] = (Rotation.from_rotvec(w) * Rotation.from_quat(q[:, 3:7])).as_quat()
    return out


def _tilt_error_deg(q: np.ndarray, q_gt: np.ndarray) -> np.ndarray:
    """(T,) angle between the bodies' up axes [deg]."""
    up = Rotation.from_quat(q[:, 3:7]).apply([0.0, 1.0, 0.0])
    up_gt = Rotation.from_quat(q_gt[:, 3:7]).apply([0.0, 1.0, 0.0])
    return np.degrees(np.arccos(np.clip((up * up_gt).sum(1), -1.0, 1.0)))


def test_correct_tilt_recovers_a_known_tilt(walk) -> None:
    body, gt = walk
    q_gt = body.q_from_smpl(gt.poses, gt.pelvis)
    q = _tilted(q_gt, gt.fps, 8.0)
    on = gt.contacts >= 0.5
    fixed = correct_tilt(q, on, body, physdyn.Scene.flat(), gt.fps)
    # Only the root orientation turns; the pelvis and the joints stay.
    np.testing.assert_array_equal(fixed[:, :3], q[:, :3])
    np.testing.assert_array_equal(fixed[:, 7:], q[:, 7:])
    # Pitch shows in the heights of the heel and the toe of a planted foot (roll only
    # in double support: 25 % of this walk). The default damping takes out about
    # half per call, a light one most of it.
    before = _tilt_error_deg(q, q_gt).mean()
    assert before > 4.0
    assert _tilt_error_deg(fixed, q_gt).mean() < 0.65 * before
    light = correct_tilt(q, on, body, physdyn.Scene.flat(), gt.fps, damping=1e-3)
    assert _tilt_error_deg(light, q_gt).mean() < 0.35 * before
    # The labelled points are back near the floor (the clean walk's own clearance).
    c_gt = body.point_positions(q_gt)[:, 24:, 1]
    c_tilted = body.point_positions(q)[:, 24:, 1]
    c_fixed = body.point_positions(fixed)[:, 24:, 1]
    assert np.abs(c_fixed - c_gt)[on].mean() < 0.6 * np.abs(c_tilted - c_gt)[on].mean()
    # An untilted body with its feet on the floor is left (almost) alone.
    same = correct_tilt(q_gt, on, body, physdyn.Scene.flat(), gt.fps)
    assert _tilt_error_deg(same, q_gt).max() < 1.0
    for kw, field in (({"smoothing": -1.0}, "smoothing"), ({"iterations": 0}, "iterations")):
        with pytest.raises(InputError, match=field):
            correct_tilt(q, on, body, physdyn.Scene.flat(), gt.fps, **kw)
    with pytest.raises(InputError, match="contact"):
        correct_tilt(q, on[:, :2], body, physdyn.Scene.flat(), gt.fps)


def test_refine_with_tilt_correction_is_closer_to_the_truth(walk) -> None:
    body, gt = walk
    q_gt = body.q_from_smpl(gt.poses, gt.pelvis)
    est = synthetic.corrupt(gt, seed=0, body=body)
    q_est = _tilted(body.q_from_smpl(est.poses, est.pelvis), est.fps, 8.0)
    poses, pelvis = body.smpl_from_q(q_est)
    tilted = physdyn.Motion(poses=poses, pelvis=pelvis, fps=est.fps, contacts=gt.contacts)
    gt_joints = body.point_positions(q_gt)[:, :24]
    err, tilt = {}, {}
    for on in (False, True):
        cfg = replace(physdyn.Config.default(), tilt_correction=on)
        res = physdyn.refine(tilted, body=body, config=cfg, progress=False)
        err[on] = np.linalg.norm(res.joints - gt_joints, axis=-1).mean()
        tilt[on] = _tilt_error_deg(res.q, q_gt).mean()
    assert err[True] < 0.95 * err[False]  # measured: 47.1 against 51.9 mm
    assert tilt[True] < tilt[False]  # measured: 3.76 against 4.11 deg


def test_given_labels_are_kept_and_estimated_ones_redone(walk, monkeypatch) -> None:
    import physdyn.contacts
    from physdyn.reference import TILT_ROUNDS

    body, gt = walk
    est = synthetic.corrupt(gt, seed=1, body=body)
    cfg = physdyn.Config.default()
    given, _ = tracked_reference(est, body, None, cfg, contacts=gt.contacts)
    np.testing.assert_array_equal(given["labels"], gt.contacts)
    # Estimated labels: once on the reference, then once per round on the tilted body.
    seen: list[np.ndarray] = []
    estimate = physdyn.contacts.estimate_contacts

    def spy(points, fps, scene, *args, **kw):
        seen.append(np.array(points))
        return estimate(points, fps, scene, *args, **kw)

    monkeypatch.setattr(physdyn.contacts, "estimate_contacts", spy)
    bare = replace(est, contacts=None)
    ref, _ = tracked_reference(bare, body, None, cfg)
    assert len(seen) == 1 + TILT_ROUNDS
    assert np.abs(seen[-1] - seen[0]).max() > 1e-3  # the feet the labels saw moved
    np.testing.assert_array_equal(ref["labels"], estimate(seen[-1], bare.fps, physdyn.Scene.flat()))
    seen.clear()
    tracked_reference(bare, body, None, replace(cfg, tilt_correction=False))
    assert len(seen) == 1
    tracked_reference(est, body, None, cfg)  # the motion's own labels: never estimated
    assert len(seen) == 1
    assert not physdyn.Config.paper().tilt_correction
