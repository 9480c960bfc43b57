"""Benchmark metrics (DESIGN.md §8) pinned on hand-computed cases."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from physdyn import metrics
from physdyn.cli import main
from physdyn.contacts import HEEL_DROP, TOE_DROP
from physdyn.errors import InputError
from physdyn.metrics import (
    airborne_frames,
    evaluate,
    evaluate_many,
    foot_clearance,
    foot_sliding,
    foot_sliding_steps,
    format_table,
    jitter,
    mpjpe,
    pa_mpjpe,
    physics_diagnostics,
    rte,
    rte_errors,
    scene_metrics,
    smoothness_error,
    w_mpjpe,
    wa_mpjpe,
)
from physdyn.skeleton import Skeleton


def _gt(T: int = 30, seed: int = 0) -> np.ndarray:
    """A moving, non-degenerate joint cloud (T, 24, 3) [m], feet above y = 0."""
    rng = np.random.default_rng(seed)
    base = rng.normal(scale=0.3, size=(24, 3))
    base[:, 1] += 1.0
    t = np.arange(T)[:, None, None]
    wobble = 0.02 * np.sin(0.3 * t + rng.normal(size=(1, 24, 3)))
    drift = np.zeros((T, 1, 3))
    drift[:, 0, 0] = 0.01 * np.arange(T)
    drift[:, 0, 2] = 0.005 * np.arange(T) ** 1.2
    return base[None] + wobble + drift


def _sim(x: np.ndarray, s: float, rotvec, t) -> np.ndarray:
    R = Rotation.from_rotvec(rotvec).as_matrix()
    return s * x @ R.T + np.asarray(t)


# ------------------------------------------------------------------- pose errors
def test_similarity_of_gt_zero_aligned_errors_nonzero_mpjpe():
    gt = _gt(40)
    pred = _sim(gt, 1.3, [0.2, -0.5, 0.3], [1.0, 0.2, -3.0])
    assert w_mpjpe(pred, gt) == pytest.approx(0.0, abs=1e-6)
    assert wa_mpjpe(pred, gt) == pytest.approx(0.0, abs=1e-6)
    assert pa_mpjpe(pred, gt) == pytest.approx(0.0, abs=1e-6)
    assert mpjpe(pred, gt) > 50.0


def test_translation_gives_zero_mpjpe_but_w_mpjpe_sees_rotation():
    gt = _gt(10)
    pred = gt + np.array([0.3, -0.2, 5.0])
    assert mpjpe(pred, gt) == pytest.approx(0.0, abs=1e-9)
    # per-frame translations differ: still zero after hip centring
    pred2 = gt + np.random.default_rng(1).normal(size=(10, 1, 3))
    assert mpjpe(pred2, gt) == pytest.approx(0.0, abs=1e-9)


def test_constant_offset_on_one_joint_hand_mpjpe():
    gt = _gt(5)
    pred = gt.copy()
    pred[:, 15, 1] += 0.024  # head 24 mm up; hips untouched
    assert mpjpe(pred, gt) == pytest.approx(24.0 / 24.0)
    # the same offset on a hip moves the hip midpoint by 12 mm: 22 joints
    # off by 12 mm, the offset hip by 12 mm, the other hip by 12 mm -> 12 mm
    pred = gt.copy()
    pred[:, 1, 1] += 0.024
    assert mpjpe(pred, gt) == pytest.approx(12.0)


def test_windows_with_different_similarities_zero_w_mpjpe():
    gt = _gt(150)
    pred = gt.copy()
    pred[:100] = _sim(gt[:100], 0.8, [0.1, 0.4, 0.0], [2.0, 0.0, 1.0])
    pred[100:] = _sim(gt[100:], 1.2, [0.0, -1.0, 0.3], [-1.0, 0.5, 0.0])
    assert w_mpjpe(pred, gt) == pytest.approx(0.0, abs=1e-6)
    assert wa_mpjpe(pred, gt) == pytest.approx(0.0, abs=1e-6)
    # one window of 150 frames cannot explain both parts
    assert w_mpjpe(pred, gt, window=150) > 100.0
    assert wa_mpjpe(pred, gt, window=150) > 10.0


def test_w_mpjpe_fits_only_first_frames_hand_case():
    gt = _gt(4)
    pred = gt.copy()
    pred[2:] += np.array([0.0, 0.0, 0.01])  # 10 mm shift after the fit frames
    # fit on frames 0-1 is the identity: frames 2, 3 off by 10 mm -> mean 5 mm
    assert w_mpjpe(pred, gt, window=100, n_fit=2) == pytest.approx(5.0, abs=1e-6)
    assert w_mpjpe(pred, gt, window=2, n_fit=2) == pytest.approx(0.0, abs=1e-6)
    assert wa_mpjpe(pred, gt, window=2) == pytest.approx(0.0, abs=1e-6)


def test_short_sequences():
    gt = _gt(3)
    pred = _sim(gt, 1.1, [0, 0.3, 0], [0, 0, 1])
    assert w_mpjpe(pred, gt) == pytest.approx(0.0, abs=1e-6)
    one = _gt(1)
    assert w_mpjpe(one + 0.1, one) == pytest.approx(0.0, abs=1e-6)
    assert np.isnan(jitter(gt))
    assert np.isnan(smoothness_error(one, one))
    assert np.isnan(rte(one[:, 0], one[:, 0]))
    res = evaluate(pred, gt)
    assert set(res) == set(metrics.METRIC_KEYS)
    assert all(isinstance(v, float) for v in res.values())


def test_pa_mpjpe_no_reflection():
    gt = _gt(3)
    mirrored = gt * np.array([-1.0, 1.0, 1.0])
    assert pa_mpjpe(mirrored, gt) > 1.0


# ----------------------------------------------------------------------- RTE
def test_rte_rigid_transform_zero():
    gt = _gt(50)[:, 0]
    pred = _sim(gt, 1.0, [0.3, 1.0, -0.2], [4.0, 1.0, 2.0])
    assert rte(pred, gt) == pytest.approx(0.0, abs=1e-8)
    # scale is not fitted
    assert rte(_sim(gt, 1.5, [0, 0, 0], [0, 0, 0]), gt) > 1.0


def test_rte_hand_case():
    # gt in the floor plane: (0,0,0) (1,0,1) (2,0,1) (3,0,0); path length 1 + 2 sqrt(2).
    # The vertical error e * (1, -3, 3, -1) is orthogonal to 1, x and z, so the
    # rigid fit is the identity and the per-frame errors are e, 3e, 3e, e.
    gt = np.array([[0.0, 0, 0], [1, 0, 1], [2, 0, 1], [3, 0, 0]])
    e = 0.01
    pred = gt.copy()
    pred[:, 1] += e * np.array([1.0, -3.0, 3.0, -1.0])
    L = 1.0 + 2.0 * np.sqrt(2.0)
    assert rte(pred, gt) == pytest.approx(2 * e / L * 100)
    # the same error seen through a rigid motion of the prediction
    moved = _sim(pred, 1.0, [0.1, 0.7, -0.4], [3.0, -1.0, 2.0])
    assert rte(moved, gt) == pytest.approx(2 * e / L * 100)
    # the error vectors behind it: purely vertical, e * (1, -3, 3, -1)
    err, length = rte_errors(moved, gt)
    assert length == pytest.approx(L)
    np.testing.assert_allclose(err, np.c_[np.zeros(4), e * np.array([1, -3, 3, -1]), np.zeros(4)],
                               atol=1e-12)  # fmt: skip


def test_rte_zero_path_nan_and_joint_input():
    gt = np.zeros((5, 3))
    assert np.isnan(rte(gt + 0.1, gt))
    j = _gt(20)
    assert rte(j, j) == pytest.approx(rte(j[:, 0], j[:, 0]))


# ------------------------------------------------------------------- smoothness
def test_jitter_constant_velocity_zero_and_cubic():
    fps = 30.0
    T = 20
    t = np.arange(T) / fps
    pred = np.zeros((T, 24, 3))
    pred[:, :, 0] = 2.0 * t[:, None] + 1.0
    assert jitter(pred, fps) == pytest.approx(0.0, abs=1e-6)
    pred[:, :, 0] = t[:, None] ** 3
    assert jitter(pred, fps) == pytest.approx(0.6)
    assert jitter(pred[:4], fps) == pytest.approx(0.6)
    assert np.isnan(jitter(pred[:3], fps))


def test_smoothness_hand_case():
    fps = 50.0
    T = 6
    gt = np.zeros((T, 24, 3))
    gt[:, :, 0] = 0.01 * np.arange(T)[:, None]  # 0.5 m/s
    pred = np.zeros((T, 24, 3))
    pred[:, :, 2] = 0.012 * np.arange(T)[:, None]  # 0.6 m/s, other direction
    assert smoothness_error(pred, gt, fps) == pytest.approx(100.0)  # mm/s
    assert smoothness_error(gt, gt, fps) == 0.0


# ------------------------------------------------------------------------- feet
_REST = Skeleton.neutral().rest_joints
LEFT_FOOT, RIGHT_FOOT = [4, 7, 10], [5, 8, 11]  # knee, ankle, foot joint: one rigid lower leg


def _standing(T: int) -> np.ndarray:
    """Joints with static, flat feet (rest-pose geometry) whose lowest sole point is at y = 0.

    In SMPL's rest pose the sole is level under the heels, and the toe points (2 cm
    under the foot joints) sit 0.35 mm below it on the left, above it on the right.
    """
    j = _gt(T)
    for ankle, foot, side in ((7, 10, 0), (8, 11, 1)):
        rise = _REST[foot, 1] - _REST[ankle, 1]  # foot joint above the ankle (< 0)
        low = min(-HEEL_DROP[side], rise - TOE_DROP)  # lowest sole point below the ankle
        j[:, ankle] = j[0, ankle]
        j[:, ankle, 1] = -low
        j[:, foot] = j[:, ankle] + (_REST[foot] - _REST[ankle])
        knee = 4 + side
        j[:, knee] = j[:, ankle] + (_REST[knee] - _REST[ankle])  # neutral legs: scale 1
    return j


def test_foot_points_helper():
    j = _standing(3)
    pts = metrics._foot_points(j)
    assert pts.shape == (3, 4, 3)
    np.testing.assert_allclose(pts[..., 1].min(axis=1), 0.0, atol=1e-12)
    np.testing.assert_allclose(pts[:, [0, 2], 1], j[:, [7, 8], 1] - HEEL_DROP, atol=1e-12)
    np.testing.assert_allclose(pts[:, [1, 3], 1], j[:, [10, 11], 1] - TOE_DROP, atol=1e-12)
    np.testing.assert_allclose(pts[:, 1, [0, 2]], j[:, 10][:, [0, 2]])
    np.testing.assert_allclose(pts[:, 2, [0, 2]], j[:, 8][:, [0, 2]])


def test_foot_sliding_labels_and_gt_displacement():
    T = 10
    gt = _standing(T)
    pred = gt.copy()  # gt feet static
    pred[:, LEFT_FOOT, 0] += 0.001 * np.arange(T)[:, None]  # left foot slides 1 mm/frame
    pred[:, RIGHT_FOOT, 2] -= 0.001 * np.arange(T)[:, None]  # right foot too
    contacts = np.ones((T, 4))
    assert foot_sliding(pred, contacts=contacts) == pytest.approx(1.0)
    assert foot_sliding(pred, gt=gt) == pytest.approx(1.0)
    # right foot in the air: only the left toe counts, still 1 mm
    contacts[:, 3] = 0.0
    pred[:, RIGHT_FOOT, 2] -= 0.005 * np.arange(T)[:, None]
    assert foot_sliding(pred, contacts=contacts) == pytest.approx(1.0)
    # heel labels are ignored
    contacts[:, 0] = 0.0
    assert foot_sliding(pred, contacts=contacts) == pytest.approx(1.0)
    # toe points directly
    assert foot_sliding(pred[:, [10, 11]], contacts=contacts) == pytest.approx(1.0)
    # no contact at all -> nan
    assert np.isnan(foot_sliding(pred, contacts=np.zeros((T, 4))))
    with pytest.raises(InputError):
        foot_sliding(pred)


def test_foot_sliding_gt_moving_toe_excluded():
    T = 5
    gt = _standing(T)
    gt[:, RIGHT_FOOT, 0] += 0.05 * np.arange(T)[:, None]  # right foot swings (5 cm/frame)
    pred = gt.copy()
    pred[:, LEFT_FOOT, 0] += 0.002 * np.arange(T)[:, None]
    assert foot_sliding(pred, gt=gt) == pytest.approx(2.0)


def test_foot_sliding_steps_are_the_samples():
    T = 6
    gt = _standing(T)
    pred = gt.copy()
    pred[:, LEFT_FOOT, 0] += 0.003 * np.arange(T)[:, None]  # left toe 3 mm per frame
    contacts = np.ones((T, 4))
    contacts[3:, 3] = 0.0  # right toe lifts at frame 3
    steps = foot_sliding_steps(pred, contacts=contacts)
    assert steps.shape == (T - 1, 2)
    np.testing.assert_allclose(steps[:, 0], 3.0)
    np.testing.assert_allclose(steps[:2, 1], 0.0, atol=1e-12)
    assert np.isnan(steps[2:, 1]).all()  # in contact at t but not at t + 1, or neither
    assert np.nanmean(steps) == pytest.approx(foot_sliding(pred, contacts=contacts))
    # Without labels: the ground truth's toe moving less than 1 cm per step.
    assert np.isfinite(foot_sliding_steps(pred, gt=gt)).all()
    with pytest.raises(InputError):
        foot_sliding_steps(pred)


def test_penetration_half_frames():
    T = 10
    pred = _standing(T)
    pred[::2, :, 1] -= 0.02  # even frames: whole body 2 cm below the floor
    pred[1::2, :, 1] += 0.01  # odd frames: 1 cm above
    res = scene_metrics(pred)
    assert res["penetration_pct"] == pytest.approx(50.0)
    assert res["penetration_mm"] == pytest.approx(10.0)  # (20 * 5 + 0 * 5) / 10
    assert res["above_mm"] == pytest.approx(5.0)
    np.testing.assert_allclose(foot_clearance(pred)[:2], [-0.02, 0.01])
    assert metrics.penetration_pct(pred) == pytest.approx(50.0)
    assert metrics.penetration_mm(pred) == pytest.approx(10.0)
    assert metrics.above_mm(pred) == pytest.approx(5.0)


def test_penetration_uses_scene_height_and_min_point():
    class Step:
        def height(self, x, z):
            return np.where(np.asarray(z) > 0.0, 0.2, 0.0)

    T = 4
    pred = _standing(T)
    pred[:, :, 2] -= pred[:, :, 2].max() + 1.0  # everything at z < 0: floor height 0
    pred[:, RIGHT_FOOT, 2] += 3.0  # right foot over the 20 cm step: 20 cm inside it
    res = scene_metrics(pred, Step())
    assert res["penetration_pct"] == pytest.approx(100.0)
    assert res["penetration_mm"] == pytest.approx(200.0)
    assert res["above_mm"] == 0.0
    # only the lowest point counts for floating: left foot 3 cm up, right foot 1 cm up
    pred = _standing(T)
    pred[:, LEFT_FOOT, 1] += 0.03
    pred[:, RIGHT_FOOT, 1] += 0.01
    assert scene_metrics(pred)["above_mm"] == pytest.approx(10.0)


# --------------------------------------------------------------------- evaluate
def test_evaluate_keys_and_values():
    gt = _standing(30)
    res = evaluate(gt, gt, fps=30.0)
    assert list(res) == list(metrics.METRIC_KEYS)
    for k in ("MPJPE", "PA-MPJPE", "W-MPJPE", "WA-MPJPE", "RTE", "smoothness"):
        assert res[k] == pytest.approx(0.0, abs=1e-6), k
    assert res["penetration_pct"] == 0.0
    assert res["foot_sliding"] == pytest.approx(0.0, abs=1e-9)
    pred = gt + 0.01
    res = evaluate(pred, gt, fps=30.0, window=10)
    assert res["MPJPE"] == pytest.approx(0.0, abs=1e-9)
    assert res["W-MPJPE"] == pytest.approx(0.0, abs=1e-6)
    assert res["above_mm"] == pytest.approx(10.0)


def test_evaluate_many_frame_weighted():
    a = _gt(10, seed=1)
    b = _gt(30, seed=2)
    pa = a.copy()
    pa[:, 15, 0] += 0.024  # MPJPE 1 mm
    pb = b.copy()
    pb[:, 15, 0] += 0.048  # MPJPE 2 mm
    res = evaluate_many([(pa, a), {"pred": pb, "gt": b}])
    assert res["MPJPE"] == pytest.approx((10 * 1.0 + 30 * 2.0) / 40)
    single = evaluate(pa, a)
    assert evaluate_many([(pa, a)]) == pytest.approx(single, nan_ok=True)
    with pytest.raises(InputError, match=r"sequences\[1\]"):
        evaluate_many([(pa, a), (pb, a)])
    with pytest.raises(InputError):
        evaluate_many([])


def test_input_validation():
    gt = _gt(5)
    with pytest.raises(InputError, match="gt"):
        mpjpe(gt, gt[:4])
    bad = gt.copy()
    bad[2, 3, 1] = np.nan
    with pytest.raises(InputError, match="NaN"):
        mpjpe(bad, gt)
    with pytest.raises(InputError):
        mpjpe(gt[:, :20], gt[:, :20])
    with pytest.raises(InputError):
        jitter(gt, fps=0)
    with pytest.raises(InputError):
        w_mpjpe(gt, gt, window=0)
    with pytest.raises(InputError):
        evaluate(gt, gt, contacts=np.ones((4, 4)))


# ------------------------------------------------------------------ diagnostics
def test_physics_diagnostics_hand_case():
    mass = 50.0
    T = 2
    f = np.zeros((T, 4, 3))
    f[0, 0] = [0.0, mass * 9.81 / 2, 0.0]  # half the weight on one heel, inside the cone
    f[0, 2] = [0.0, mass * 9.81 / 2, 0.0]
    f[1, 1] = [70.0, 100.0, 0.0]  # |f_t| 70 > 0.6 * 100 -> violation
    f[1, 3] = [0.0, -1.0, 0.0]  # pulling -> violation
    tau = np.zeros((T, 75))
    tau[0, :3] = [3.0, 4.0, 0.0]  # 5 N
    tau[1, :3] = [0.0, 0.0, 15.0]  # 15 N
    tau[1, 3:6] = [0.0, 2.0, 0.0]
    tau[:, 6:] = 100.0  # joint torques do not count
    d = physics_diagnostics(f, tau, mass=mass)
    assert d["root_force_mean"] == pytest.approx(10.0)
    assert d["root_force_max"] == pytest.approx(15.0)
    assert d["root_torque_mean"] == pytest.approx(1.0)
    assert d["root_torque_max"] == pytest.approx(2.0)
    assert d["friction_violation"] == pytest.approx(2 / 8)
    assert d["weight_share_mean"] == pytest.approx((1.0 + 99.0 / (mass * 9.81)) / 2)
    assert d["weight_share_max"] == pytest.approx(1.0)
    assert d["airborne_share"] == 0.0  # frame 1 pushes 99 N, above 1 % of 490.5 N
    assert np.isnan(d["root_force_airborne"])
    assert "force_above_1cm" not in d
    # Heights: the frame-0 heels on the floor, frame 1's toe (100 N) 2 cm up and
    # the pulling toe (-1 N, not a push) anywhere: 100 N of 100 + 490.5 N is above 1 cm.
    clearance = np.array([[0.0, 0.5, 0.005, 0.5], [0.5, 0.02, 0.5, 0.5]])
    d = physics_diagnostics(f, tau, mass=mass, clearance=clearance)
    assert d["force_above_1cm"] == pytest.approx(100.0 / (100.0 + mass * 9.81))
    with pytest.raises(InputError):
        physics_diagnostics(f, tau, mass=mass, clearance=clearance[:1])


def test_physics_diagnostics_airborne_frames():
    # Frame 0 stands (the weight on the heels), frames 1 and 2 fly: one with a 3 N
    # push (under 1 % of m g = 4.905 N) and a root residual of 30 N and 4 N m, one
    # with none and 10 N.
    mass = 50.0
    f = np.zeros((3, 4, 3))
    f[0, [0, 2], 1] = mass * 9.81 / 2
    f[1, 1, 1] = 3.0
    tau = np.zeros((3, 75))
    tau[0, :3] = [0.0, 500.0, 0.0]  # not airborne: does not count
    tau[1, :6] = [0.0, 30.0, 0.0, 0.0, 0.0, 4.0]
    tau[2, :3] = [6.0, 8.0, 0.0]
    d = physics_diagnostics(f, tau, mass=mass)
    assert d["airborne_share"] == pytest.approx(2 / 3)
    assert d["root_force_airborne"] == pytest.approx(20.0)
    assert d["root_torque_airborne"] == pytest.approx(2.0)
    np.testing.assert_array_equal(airborne_frames(f, mass), [False, True, True])
    # On a 60 deg slope the heels' vertical push is half normal: 0.5 m g still supports.
    slope = np.tile([np.sin(np.pi / 3), np.cos(np.pi / 3), 0.0], (3, 4, 1))
    np.testing.assert_array_equal(airborne_frames(f, mass, 2.0 * slope), [False, True, True])
    f[0] *= 0.015  # 1.5 % of the weight vertically, 0.75 % along the normal
    np.testing.assert_array_equal(airborne_frames(f, mass), [False, True, True])
    np.testing.assert_array_equal(airborne_frames(f, mass, slope), [True, True, True])


def test_physics_diagnostics_tilted_normal():
    # a force along a 45° slope normal is inside the cone for that normal but
    # outside it for +y (|f_t| = |f_n| > 0.6 |f_n|)
    n = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    f = np.zeros((1, 4, 3))
    f[0, 0] = 100.0 * n
    normals = np.tile(n, (1, 4, 1))
    tau = np.zeros((1, 75))
    assert physics_diagnostics(f, tau, normals=normals, mass=70)["friction_violation"] == 0.0
    assert physics_diagnostics(f, tau, mass=70)["friction_violation"] == pytest.approx(0.25)
    with pytest.raises(InputError):
        physics_diagnostics(f, tau[:, :5], mass=70)
    with pytest.raises(InputError):
        physics_diagnostics(f, tau, normals=np.zeros((1, 4, 3)), mass=70)


# ------------------------------------------------------------------------ table
def test_format_table():
    rows = {
        "input": evaluate(_gt(20) + 0.01, _gt(20)),
        "physdyn-default": {"MPJPE": 123.456, "RTE": 1.2},
    }
    txt = format_table(rows)
    lines = txt.splitlines()
    assert lines[0].split()[:2] == ["Method", "MPJPE"]
    assert "Foot sliding" in lines[0] and "Above mm" in lines[0]
    assert (
        lines[0].index("Jitter") < lines[0].index("Foot sliding") < lines[0].index("Penetration %")
    )
    assert "123.5" in txt and "1.20" in txt
    assert len({len(line) for line in lines[:2]}) == 1
    md = format_table(rows, markdown=True)
    mdl = md.splitlines()
    assert mdl[0].startswith("| Method | MPJPE | PA-MPJPE | W-MPJPE | WA-MPJPE | RTE | Jitter")
    assert all(line.count("|") == 12 for line in mdl)
    assert mdl[3].startswith("| physdyn-default | 123.5 | - |")


# -------------------------------------------------------------------------- CLI
def _write(path, joints, fps=30.0, **extra):
    np.savez(path, joints=joints, fps=np.asarray(fps), **extra)
    return str(path)


def test_cli_eval_json_and_table(tmp_path, capsys):
    gt = _standing(40)
    g = _write(tmp_path / "gt.npz", gt)
    p1 = _write(tmp_path / "exact.npz", gt)
    p2 = _write(tmp_path / "shifted.npz", gt + np.array([0.0, 0.01, 0.0]))
    assert main(["eval", p1, p2, g, "--json", "--window", "20"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out) == ["exact", "shifted"]
    assert out["exact"]["MPJPE"] == pytest.approx(0.0, abs=1e-9)
    assert out["shifted"]["above_mm"] == pytest.approx(10.0)
    assert set(out["exact"]) == set(metrics.METRIC_KEYS)
    assert main(["eval", p2, g]) == 0
    txt = capsys.readouterr().out
    assert txt.splitlines()[0].startswith("Method") and "shifted" in txt
    assert main(["eval", p2, g, "--markdown"]) == 0
    assert capsys.readouterr().out.startswith("| Method |")
    assert main(["eval", p2, g, "--scene", "flat", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["shifted"]["above_mm"] == pytest.approx(10.0)
    # --plots: the comparison PNGs, and stdout stays one JSON document
    assert main(["eval", p1, p2, g, "--json", "--plots", str(tmp_path / "plots")]) == 0
    out = capsys.readouterr()
    assert list(json.loads(out.out)) == ["exact", "shifted"]
    for name in ("trajectories", "foot_sliding", "foot_clearance"):
        assert (tmp_path / "plots" / f"{name}.png").stat().st_size > 5000
        assert f"{name}.png" in out.err


def test_cli_eval_contacts_and_bad_input(tmp_path, capsys):
    gt = _standing(12)
    g = _write(tmp_path / "gt.npz", gt)
    pred = gt.copy()
    pred[:, LEFT_FOOT, 0] += 0.001 * np.arange(12)[:, None]  # the left foot slides rigidly
    p = _write(tmp_path / "pred.npz", pred)
    lab = tmp_path / "labels.npy"
    np.save(lab, np.ones((12, 4)))
    assert main(["eval", p, g, "--contacts", str(lab), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["pred"]["foot_sliding"] == pytest.approx(0.5)  # left 1 mm, right 0
    short = _write(tmp_path / "short.npz", gt[:10])
    assert main(["eval", short, g, "--json"]) == 2
    err = capsys.readouterr().err
    assert "short.npz" in err and "joints" in err and "(12, 24, 3)" in err and "(10, 24, 3)" in err
    np.save(lab, np.ones((11, 4)))
    assert main(["eval", p, g, "--contacts", str(lab)]) == 2
    assert "contacts" in capsys.readouterr().err
    np.savez(tmp_path / "nojoints.npz", fps=30.0)
    assert main(["eval", str(tmp_path / "nojoints.npz"), g]) == 2
    assert "joints" in capsys.readouterr().err
    assert main(["eval", str(tmp_path / "missing.npz"), g]) == 2
    other = _write(tmp_path / "fps.npz", gt, fps=60.0)
    assert main(["eval", other, g]) == 2
    assert "fps" in capsys.readouterr().err


def test_evaluate_with_exact_sole_points():
    """Given sole points, foot sliding and the scene metrics use them, not the joints."""
    gt = _standing(12)
    feet = metrics._foot_points(gt)
    low = feet.copy()
    low[..., 1] -= 0.01  # the soles 1 cm in the floor, the joints unchanged
    res = evaluate(gt, gt, fps=30.0, pred_feet=low, gt_feet=feet)
    assert res["penetration_pct"] == pytest.approx(100.0)
    assert res["penetration_mm"] == pytest.approx(10.0)
    assert res["MPJPE"] == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(InputError, match="pred_feet"):
        evaluate(gt, gt, pred_feet=low[:5])


def test_joints_alone_are_scored_on_their_own_size_of_feet() -> None:
    """A clean walk of a 1.5 m and of a 1.9 m subject, given as joints alone: the scene
    metrics see the soles of that subject (within 1 mm of the body's own on average),
    not those of the 1.70 m neutral skeleton (then the 1.5 m walk was 7.7 mm deep in
    every frame and the 1.9 m one floated 2.3 mm)."""
    import physdyn
    from physdyn import synthetic

    for height in (1.5, 1.9):
        body = physdyn.Humanoid.from_height(height)
        walk = synthetic.walk(body, n_steps=3)
        own = body.foot_positions(body.q_from_smpl(walk.poses, walk.pelvis))
        exact = metrics.scene_metrics(own)
        scored = metrics.evaluate(walk.joints, walk.joints, fps=walk.fps, contacts=walk.contacts)
        for key in ("penetration_mm", "above_mm"):
            assert abs(scored[key] - exact[key]) < 1.0, (height, key, scored[key], exact[key])


def test_cli_eval_notes_a_camera_frame_track(capsys) -> None:
    """A PHALP track scored as it is stands 1.09 m under the floor (its camera frame):
    eval says so once, beside its 100 % penetration."""
    from conftest import shared_file

    from physdyn.cli import main

    pkl = str(shared_file("estimator/phalp_walk.pkl"))
    assert main(["eval", pkl, pkl, "--focal", "1500"]) == 0
    err = capsys.readouterr().err
    assert err.count("m under the scene (the floor y = 0) on average") == 1
    assert "a camera-frame track?" in err
