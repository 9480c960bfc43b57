"""Tests of physdyn.foot_lock: plant offsets by hand, the locked reference, refine with it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import physdyn
from physdyn import synthetic
from physdyn.errors import InputError
from physdyn.foot_lock import lock_feet, lock_offsets
from physdyn.metrics import foot_sliding


def test_lock_offsets_by_hand() -> None:
    # One point sliding 1 cm per frame in x over the run [3, 8): plant = its median.
    T = 14
    p = np.zeros((T, 1, 2))
    p[:, 0, 0] = 0.01 * np.arange(T)
    on = np.zeros((T, 1), dtype=bool)
    on[3:8] = True
    off = lock_offsets(p, on, 2)
    np.testing.assert_allclose(off[3:8, 0, 0], 0.05 - p[3:8, 0, 0])  # median x = 0.05
    # Fades: w(d) = (1 + cos(pi d / 2)) / 2 = 0.5, 0 for d = 1, 2.
    np.testing.assert_allclose(off[2, 0, 0], 0.5 * (0.05 - 0.03))
    np.testing.assert_allclose(off[8, 0, 0], 0.5 * (0.05 - 0.07))
    np.testing.assert_allclose(off[[0, 1, 9, 10, 11, 12, 13], 0], 0.0)
    # A larger offset fades over more frames: steepest step <= max_step.
    long = lock_offsets(p * 10, on, 2, max_step=0.05)
    assert np.abs(np.diff(long[8:, 0, 0])).max() <= 0.05 + 1e-12
    assert abs(long[10, 0, 0]) > 0  # still fading 3 frames after the run
    # Two runs whose fades overlap: weights summing over 1 are normalised.
    on2 = np.zeros((T, 1), dtype=bool)
    on2[2:5] = on2[6:9] = True
    both = lock_offsets(p, on2, 3)
    w = 0.5 * (1 + np.cos(np.pi / 3))  # each run's weight one frame away: 0.75
    np.testing.assert_allclose(both[5, 0, 0], (w * -0.01 + w * 0.01) / (2 * w), atol=1e-12)
    with pytest.raises(InputError, match="contact"):
        lock_offsets(p, on[:-1], 2)
    with pytest.raises(InputError, match="blend_frames"):
        lock_offsets(p, on, -1)


@pytest.fixture(scope="module")
def walk() -> tuple[physdyn.Humanoid, physdyn.Motion, physdyn.Motion]:
    body = physdyn.Humanoid.default()
    gt = synthetic.walk(body, n_steps=4)
    return body, gt, synthetic.corrupt(gt, seed=0, body=body)


def test_lock_feet_plants_the_feet_and_keeps_the_rest(walk) -> None:
    body, gt, est = walk
    q = body.q_from_smpl(est.poses, est.pelvis)
    on = gt.contacts >= 0.5
    locked = lock_feet(q, on, body, est.fps)
    before = body.point_positions(q)
    after = body.point_positions(locked)
    np.testing.assert_allclose(locked[:, :7], q[:, :7], atol=1e-12)  # pelvis, root orientation
    upper = [3, 6, 9, 12, 15, 16, 17, 18, 19, 20, 21, 22, 23]  # spine, head, arms
    np.testing.assert_allclose(after[:, upper], before[:, upper], atol=1e-12)
    planted = on[:, 0::2] | on[:, 1::2]  # (T, 2) feet
    for side in range(2):
        edges = np.diff(np.concatenate([[0], planted[:, side].astype(int), [0]]))
        for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
            centre = after[a:b, 24 + 2 * side : 26 + 2 * side][..., [0, 2]].mean(axis=1)
            drift = before[a:b, 24 + 2 * side : 26 + 2 * side][..., [0, 2]].mean(axis=1)
            assert np.ptp(centre, axis=0).max() < 0.005  # held to 5 mm
            assert np.ptp(drift, axis=0).max() > 0.02  # where the estimate slid
    half = body.point_positions(lock_feet(q, on, body, est.fps, share=0.5))
    # Half the offset: each foot point halfway between the estimate and the plant.
    moved = np.linalg.norm((after - before)[:, 24:, [0, 2]], axis=-1)  # (T, 4)
    half_moved = np.linalg.norm((half - before)[:, 24:, [0, 2]], axis=-1)
    big = moved > 0.01
    np.testing.assert_allclose(np.median(half_moved[big] / moved[big]), 0.5, atol=0.05)
    with pytest.raises(InputError, match="share"):
        lock_feet(q, on, body, est.fps, share=1.5)
    with pytest.raises(InputError, match="foot_lock"):
        physdyn.Config(foot_lock=2.0)


def test_lock_feet_holds_the_feet_heights_by_their_weight(walk) -> None:
    """Moving a foot by bending the leg also lifts or sinks it; the least squares
    holds the heights in proportion to ``hold`` (measured on this walk, median over
    the foot points moved by more than 1 cm: 3.5 mm of height change free, 1.9 mm at
    the default 0.1, 0.02 mm at full weight), and the horizontal lock stays."""
    body, gt, est = walk
    q = body.q_from_smpl(est.poses, est.pelvis)
    on = gt.contacts >= 0.5
    before = body.point_positions(q)[:, 24:]
    moved = {}
    for hold in (0.0, 0.1, 1.0):
        after = body.point_positions(lock_feet(q, on, body, est.fps, hold=hold))[:, 24:]
        shift = np.linalg.norm((after - before)[..., [0, 2]], axis=-1)
        moved[hold] = np.abs(after[..., 1] - before[..., 1]), shift
    big = moved[0.0][1] > 0.01
    rise = {h: float(np.median(dy[big])) for h, (dy, _) in moved.items()}
    assert rise[1.0] < 1e-4 < rise[0.1] < 0.7 * rise[0.0]
    assert rise[0.0] > 0.002  # the free leg does move the feet up and down
    for _, shift in moved.values():  # the same horizontal offsets, to 1 mm
        np.testing.assert_allclose(shift, moved[0.0][1], atol=1e-3)


def test_leg_kinematics_match_pinocchio(walk) -> None:
    """The vectorised leg chain against Pinocchio: points, Jacobians, integration."""
    import pinocchio as pin

    from physdyn.contacts import CONTACT_NAMES
    from physdyn.foot_lock import LEG_JOINTS, _Leg

    body, _, est = walk
    model, data = body.model, body.model.createData()
    q = body.q_from_smpl(est.poses, est.pelvis)[::10]
    rng = np.random.default_rng(0)
    for side in range(2):
        leg = _Leg(body, side)
        pts, origins, rots = leg.kinematics(q)
        A = leg.jacobian(pts, origins, rots)
        w = 0.1 * rng.standard_normal((len(q), 12))
        moved = q.copy()
        leg.integrate(moved, w)
        dofs = body.v_slices[list(LEG_JOINTS[side])].ravel()
        for t in range(len(q)):
            step = np.zeros(model.nv)
            step[dofs] = w[t]
            np.testing.assert_allclose(moved[t], pin.integrate(model, q[t], step), atol=1e-12)
            pin.computeJointJacobians(model, data, q[t])
            for n, name in enumerate(CONTACT_NAMES[2 * side : 2 * side + 2]):
                f = model.getFrameId(name)
                pin.updateFramePlacement(model, data, f)
                np.testing.assert_allclose(pts[t, n], data.oMf[f].translation, atol=1e-12)
                J = pin.getFrameJacobian(model, data, f, pin.LOCAL_WORLD_ALIGNED)
                np.testing.assert_allclose(A[t, 3 * n : 3 * n + 3], J[:3, dofs], atol=1e-12)


def test_refine_with_the_lock_slides_less(walk) -> None:
    body, gt, est = walk
    gt_pts = body.point_positions(body.q_from_smpl(gt.poses, gt.pelvis))
    rows = {}
    for share in (0.0, 0.75):
        cfg = replace(physdyn.Config.default(), foot_lock=share)
        res = physdyn.refine(est, body=body, config=cfg, contacts=gt.contacts, progress=False)
        feet = body.point_positions(res.q)[:, 24:]
        rows[share] = foot_sliding(feet, contacts=gt.contacts), res
    (plain, r0), (locked, r1) = rows[0.0], rows[0.75]
    # The tracked feet no longer fight the no-sliding rows: less sliding, less
    # root residual, the joints at least as close to the ground truth.
    assert locked < plain
    assert r1.physics()["root_force_mean"] < r0.physics()["root_force_mean"]
    err = [np.linalg.norm(r.joints - gt_pts[:, :24], axis=-1).mean() for r in (r0, r1)]
    assert err[1] < err[0] + 0.002
