"""The optimizer against the physical claims it makes (DESIGN.md §5-6, issue 4)."""

from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import corrupt
from scipy.spatial.transform import Rotation

import physdyn
from physdyn.config import Config
from physdyn.errors import InputError
from physdyn.qp import QPStatus
from physdyn.refinement import FRAME_ARRAYS, REFERENCE_FILLED, RefinedMotion, carried_anchors
from physdyn.scene import Scene

G = 9.81


def _standing(
    body: physdyn.Humanoid, scene: physdyn.Scene, slope_deg: float = 0.0, T: int = 90
) -> physdyn.Motion:
    """The rest pose standing still on the scene, ankles flexed so the soles lie on a
    slope that climbs along +z, the lowest sole point on the surface."""
    q = body.rest_q(floor=0.0)
    for ankle in (7, 8):  # toes up by the slope angle: rotation about +x by -slope
        q[body.q_slices[ankle]] = [
            np.sin(np.radians(-slope_deg) / 2),
            0,
            0,
            np.cos(np.radians(-slope_deg) / 2),
        ]
    feet = body.point_positions(q)[24:]
    h = scene.height(feet[:, 0], feet[:, 2])
    q[1] += float(np.max(h - feet[:, 1]))
    poses, pelvis = body.smpl_from_q(q)
    return physdyn.Motion(
        poses=np.repeat(poses[None], T, 0),
        pelvis=np.repeat(pelvis[None], T, 0),
        fps=60.0,
        contacts=np.ones((T, 4)),
    )


def _in_cone(forces: np.ndarray, normals: np.ndarray, mu: float) -> np.ndarray:
    fn = np.einsum("...i,...i->...", forces, normals)
    ft = np.linalg.norm(forces - fn[..., None] * normals, axis=-1)
    return (fn >= -1e-9) & (ft <= mu * fn + 1e-6)


@pytest.mark.parametrize("slope_deg", [0.0, 10.0])
def test_standing_still_is_static_equilibrium(slope_deg: float) -> None:
    """Standing still: the ground carries the weight, in the cone around the local normal."""
    body = physdyn.Humanoid.default(mass=70.0)
    if slope_deg == 0:
        scene = physdyn.Scene.flat()
    else:  # the body stands mid-slope, 3 m up a ramp that climbs along +z
        scene = physdyn.Scene.ramp(rise=1.0, angle=slope_deg, width=4.0, origin=(0.0, 0.0, -3.0))
    motion = _standing(body, scene, slope_deg)
    r = physdyn.refine(motion, body=body, scene=scene, progress=False)
    assert np.all(r.status == QPStatus.SOLVED)
    late = slice(30, None)  # after the initial settling
    total = r.contact_forces[late].sum(axis=1)
    np.testing.assert_allclose(total[:, 1], 70.0 * G, rtol=0.03)
    assert np.abs(total[:, [0, 2]]).max() < 0.03 * 70 * G
    feet = body.point_positions(r.q)[:, 24:]
    normals = scene.normal(feet[..., 0], feet[..., 2])
    assert np.all(_in_cone(r.contact_forces, normals, r.config.mu))
    if slope_deg > 0:  # the normal really is tilted: friction holds the body on the slope
        assert np.all(normals[late, :, 1] < np.cos(np.radians(slope_deg)) + 1e-3)
    assert np.linalg.norm(r.tau[late, :3], axis=1).max() < 0.03 * 70 * G
    np.testing.assert_allclose(r.pelvis[late], motion.pelvis[late], atol=0.02)


@pytest.fixture(scope="module")
def noisy_walk(cmu_walk):
    """The CMU walk with 1 deg joint noise, 5 mm pelvis jitter, sunk 3 cm into the floor."""
    clean, body = cmu_walk
    bad = corrupt(clean, seed=1, rot_deg=1.0, jitter=0.005, sink=0.03)
    result = physdyn.refine(bad, body=body, progress=False)
    return clean, bad, body, result


def test_walk_forces_inside_friction_cone_and_never_pull(noisy_walk) -> None:
    _, _, body, r = noisy_walk
    n = np.zeros_like(r.contact_forces)
    n[..., 1] = 1.0
    assert np.all(_in_cone(r.contact_forces, n, r.config.mu))
    assert r.contact_forces[..., 1].min() >= 0.0
    # A point labelled "no contact" never pushes, nor one farther than the gate from the
    # floor (DESIGN.md §12: the published code gated by the label alone).
    off = r.contact_labels < r.config.contact_threshold
    assert np.all(r.contact_forces[off] == 0.0)
    far = body.point_positions(r.q)[:, 24:, 1] > r.config.gate_distance
    assert far.sum() > 500 and np.all(r.contact_forces[far] == 0.0)  # 749 (t, k) above it
    # Over the walk the ground carries the body's weight on average.
    share = r.contact_forces[..., 1].sum(axis=1).mean() / (body.total_mass * G)
    assert 0.85 < share < 1.15


def test_walk_obeys_the_equation_of_motion_frame_by_frame(noisy_walk) -> None:
    """What the result file says is one consistent trajectory, checked with Pinocchio
    itself (RNEA and frame Jacobians, not physdyn's compiled pass): the semi-implicit
    step q[t+1] = q[t] + dt v[t+1] on the group, and with a = (v[t+1] - v[t]) / dt,
    M(q) a + h(q, v) = tau[t] + sum_k J_k(q)^T f_k[t] (tau[t, :6] the root residual).
    Measured: 0 and 7e-12."""
    import pinocchio as pin

    _, _, body, r = noisy_walk
    assert np.all(r.status == QPStatus.SOLVED)  # a fallback frame takes the reference step
    model, dt = body.model, 1.0 / r.fps
    data = model.createData()
    frames = [model.getFrameId(n) for n in body.point_names[24:]]
    for t in range(r.n_frames - 1):
        step = pin.integrate(model, r.q[t], dt * r.v[t + 1])
        assert np.abs(pin.difference(model, step, r.q[t + 1])).max() < 1e-9
        tau = pin.rnea(model, data, r.q[t], r.v[t], (r.v[t + 1] - r.v[t]) / dt).copy()
        pin.computeJointJacobians(model, data, r.q[t])
        pin.updateFramePlacements(model, data)
        for k, frame in enumerate(frames):
            jac = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
            tau -= jac.T @ r.contact_forces[t, k]
        np.testing.assert_allclose(tau, r.tau[t], atol=1e-8, err_msg=f"frame {t}")


def test_walk_planted_feet_do_not_slide(noisy_walk) -> None:
    _, _, body, r = noisy_walk
    feet = body.point_positions(r.q)[:, 24:]
    touching = (r.contact_labels >= 0.5) & (feet[..., 1] < 0.01)
    both = touching[1:] & touching[:-1]
    slide = np.linalg.norm((feet[1:] - feet[:-1])[..., [0, 2]], axis=-1)[both]
    assert both.sum() > 300
    assert slide.mean() < 0.5e-3
    assert np.percentile(slide, 95) < 2e-3


def _stance_creep(body: physdyn.Humanoid, r: RefinedMotion) -> np.ndarray:
    """How far each planted foot point of a stance of 0.5 s or longer moved [m], from
    where it was planted (labelled and within ``slide_gate``) to 0.1 s before the
    stance ends (where the foot rolls off fast, the step's second-order term is
    1-2 mm a frame)."""
    feet = body.point_positions(r.q)[:, 24:]
    planted = (r.contact_labels >= 0.5) & (feet[..., 1] <= r.config.slide_gate)
    creep = []
    for k in range(4):
        edges = np.diff(np.r_[0, planted[:, k].astype(int), 0])
        for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
            if b - a >= 30:
                creep.append(np.linalg.norm(feet[b - 7, k, [0, 2]] - feet[a, k, [0, 2]]))
    return np.array(creep)


def test_walk_planted_feet_stay_where_they_were_planted(noisy_walk) -> None:
    """Held still frame by frame is not enough: over a stance a planted point must not
    creep. The velocity rows alone (``slide_anchors`` off) let the heels creep by
    centimetres; the anchors hold them where they were planted."""
    _, bad, body, r = noisy_walk
    creep = _stance_creep(body, r)
    assert len(creep) >= 6
    assert creep.max() < 1.5e-3, np.round(np.sort(creep) * 1000, 1)
    cfg = replace(Config.default(), slide_anchors=False)
    loose = _stance_creep(body, physdyn.refine(bad, body=body, config=cfg, progress=False))
    assert loose.max() > 5e-3, np.round(np.sort(loose) * 1000, 1)


def test_walk_no_penetration_after_first_frame(noisy_walk) -> None:
    _, bad, body, r = noisy_walk
    sunk = body.point_positions(body.q_from_smpl(bad.poses, bad.pelvis))[:, 24:, 1]
    assert np.mean(sunk.min(axis=1) < 0) > 0.5  # the input does sink
    feet = body.point_positions(r.q)[1:, 24:, 1]
    assert feet.min() > -0.005
    joints = r.joints[1:, :, 1] - body.joint_radius
    assert joints.min() > -0.005


def test_walk_root_residual_small_while_both_feet_loaded(noisy_walk) -> None:
    _, _, body, r = noisy_walk
    W = body.total_mass * G
    fy = r.contact_forces[..., 1]
    loaded = (fy[:, :2].sum(1) > 0.1 * W) & (fy[:, 2:].sum(1) > 0.1 * W)
    assert loaded.sum() > 50
    root = np.linalg.norm(r.tau[loaded, :3], axis=1)
    assert np.median(root) < 0.35 * W


def test_walk_tracks_clean_motion(noisy_walk) -> None:
    clean, _, body, r = noisy_walk
    gt = body.joint_positions(body.q_from_smpl(clean.poses, clean.pelvis))
    assert physdyn.metrics.mpjpe(r.joints, gt) < 50.0
    # The sunk input is lifted back: the pelvis ends near the clean one, not 3 cm low.
    assert abs(np.median(r.pelvis[:, 1] - clean.pelvis[:, 1])) < 0.02
    assert np.all(np.isfinite(r.q)) and np.all(np.isfinite(r.tau))


def test_identical_input_gives_identical_output(cmu_walk) -> None:
    """Same input, same output: every assembled QP is bitwise identical; ProxSuite's
    vectorised kernels may round differently with the alignment of their own
    buffers; ProxSuite then stops at a different point inside its 1e-5 tolerance.
    Measured: q within 1e-12 and forces within 0.4 N (how the load is shared
    between heel and toe is nearly free: only the 1e-6 ||f||^2 term fixes it)."""
    clean, body = cmu_walk
    motion = corrupt(clean.slice(0, 120), seed=3)
    runs = [physdyn.refine(motion, body=body, progress=False) for _ in range(3)]
    for b in runs[1:]:
        np.testing.assert_array_equal(runs[0].status, b.status)
        np.testing.assert_allclose(runs[0].q, b.q, rtol=0, atol=1e-6)
        np.testing.assert_allclose(
            runs[0].contact_forces, b.contact_forces, rtol=0, atol=0.01 * body.total_mass * G
        )


def test_result_physics_is_the_diagnostics_of_its_soles_on_the_scene(short_walk) -> None:
    from physdyn.metrics import physics_diagnostics

    motion, body = short_walk
    # A gentle slope the feet stand on and in by millimetres: no wall near them, so the
    # surface each pushing point touches is the height map's (see the riser-edge test).
    scene = Scene.ramp(rise=0.05, origin=(0.0, -0.005, float(motion.pelvis[0, 2])))
    r = physdyn.refine(motion.slice(0, 40), body=body, progress=False)
    feet = body.point_positions(r.q)[:, 24:]
    x, z = feet[..., 0], feet[..., 2]
    expected = physics_diagnostics(
        r.contact_forces,
        r.tau,
        normals=scene.normal(x, z),
        mass=body.total_mass,
        mu=r.config.mu,
        clearance=feet[..., 1] - scene.height(x, z),
    )
    exact = {"rel": 0.0, "abs": 0.0, "nan_ok": True}  # nan: no airborne frame
    assert r.physics(scene) == pytest.approx(expected, **exact)
    assert r.physics() == pytest.approx(r.physics(Scene.flat()), **exact)


def test_physics_judges_a_push_at_a_riser_edge_on_the_surface_it_touches(short_walk) -> None:
    """A heel 0.2 mm inside a turned box's top edge stands on its top, but the height map's
    cell there is the riser's (its normal horizontal): a vertical push is in the top's
    friction cone, which physics() checks, not in the cell's (it flagged 7e-05 of the
    10-seed stairs' pushes of `paper`)."""
    from physdyn.metrics import physics_diagnostics

    motion, body = short_walk
    r = physdyn.refine(motion.slice(0, 40), body=body, progress=False)
    t = int(np.flatnonzero(r.contact_forces[:, 0, 1] > 50.0)[0])  # the left heel pushes
    one = replace(
        r,
        **{
            k: getattr(r, k)[t : t + 1]
            for k in ("q", "v", "poses", "pelvis", "joints", "tau", "status", "solve_time")
        },
    )
    forces = np.zeros((1, 4, 3))
    forces[0, 0] = r.contact_forces[t, 0]
    q = one.q.copy()
    q[0, :3] += np.array([0.44627, -0.0002, -0.24514]) - body.point_positions(q)[0, 24]
    one = replace(one, q=q, contact_forces=forces)
    scene = Scene.compose(
        Scene.flat(-0.17), Scene.box((-0.5, -0.17, -0.5), (0.5, 0.0, 0.5), yaw=0.7)
    )
    heel = body.point_positions(q)[:, 24:]
    cell = scene.normal(heel[..., 0], heel[..., 2])
    assert cell[0, 0, 1] < 0.1 and scene.signed_distance(heel[0, :1])[0] == pytest.approx(-2e-4)
    kw = {"mass": body.total_mass, "mu": r.config.mu}
    assert physics_diagnostics(forces, one.tau, normals=cell, **kw)["friction_violation"] == 0.25
    assert one.physics(scene)["friction_violation"] == 0.0


def test_result_round_trip(cmu_walk, tmp_path) -> None:
    clean, body = cmu_walk
    r = physdyn.refine(clean.slice(0, 60), body=body, progress=False)
    path = r.save(tmp_path / "out.npz")
    back = RefinedMotion.load(path)
    for key in (*FRAME_ARRAYS, "iterations", "kkt_solves"):
        np.testing.assert_array_equal(getattr(back, key), getattr(r, key))
    assert r.kkt_solves.any()  # the hot start solved frames, and that is kept
    assert back.input_frame is None
    again = back.to_motion()  # the same subject when refined again
    assert (again.mass, again.height) == (body.mass, pytest.approx(body.height))
    np.testing.assert_array_equal(back.to_motion("input").pelvis, back.pelvis)
    turn = np.eye(4)
    turn[:3, :3] = Rotation.from_rotvec([0.0, 0.0, 0.1]).as_matrix()
    turn[:3, 3] = [0.0, 0.5, 0.0]
    moved = RefinedMotion.load(replace(r, input_frame=turn).save(tmp_path / "moved.npz"))
    np.testing.assert_array_equal(moved.input_frame, turn)
    inp = moved.to_motion("input")
    np.testing.assert_allclose(inp.joints, r.joints @ turn[:3, :3].T + turn[:3, 3], atol=1e-12)
    np.testing.assert_allclose(inp.pelvis, r.pelvis @ turn[:3, :3].T + turn[:3, 3], atol=1e-12)
    with pytest.raises(InputError, match="'result' or 'input'"):
        r.to_motion("camera")
    skewed = dict(np.load(tmp_path / "moved.npz"))
    skewed["input_frame"] = np.diag([2.0, 1.0, 1.0, 1.0])
    np.savez(tmp_path / "skewed.npz", **skewed)
    with pytest.raises(InputError, match=r"input_frame': expected a \(4, 4\) rigid transform"):
        RefinedMotion.load(tmp_path / "skewed.npz")
    stages = ("reference", "dynamics", "assembly", "solve", "integration")
    assert tuple(r.timings) == stages and all(r.timings[k] > 0 for k in stages)
    assert back.timings == r.timings
    assert back.config == r.config and back.fps == r.fps
    np.testing.assert_array_equal(back.body.skeleton.rest_joints, body.skeleton.rest_joints)
    assert back.body.total_mass == pytest.approx(body.total_mass)
    # The result file is also a motion file.
    motion = physdyn.Motion.load(path)
    np.testing.assert_array_equal(motion.poses, r.poses)


# ------------------------------------------------------------------ robustness
@pytest.fixture(scope="module")
def short_walk(cmu_walk):
    clean, body = cmu_walk
    return clean.slice(100, 280), body


def _sane(r: RefinedMotion) -> None:
    for key in ("q", "v", "poses", "pelvis", "joints", "contact_forces", "tau"):
        assert np.all(np.isfinite(getattr(r, key))), key


def test_nan_frames_are_filled_and_flagged(short_walk) -> None:
    motion, body = short_walk
    poses, pelvis = motion.poses.copy(), motion.pelvis.copy()
    poses[40:46] = np.nan
    pelvis[90, 1] = np.nan
    bad = replace(motion, poses=poses, pelvis=pelvis, joints=None)
    r = physdyn.refine(bad, body=body, progress=False)
    _sane(r)
    flagged = np.flatnonzero(r.status & REFERENCE_FILLED)
    np.testing.assert_array_equal(flagged, [40, 41, 42, 43, 44, 45, 90])
    assert np.all((r.status & 15) == QPStatus.SOLVED)


def test_teleporting_reference(short_walk) -> None:
    motion, body = short_walk
    pelvis = motion.pelvis.copy()
    pelvis[90:] += [2.0, 0.0, 0.0]
    r = physdyn.refine(replace(motion, pelvis=pelvis, joints=None), body=body, progress=False)
    _sane(r)
    assert np.any(r.status == QPStatus.RESET_DIVERGED)
    # After the jump the body is with the reference again.
    assert np.linalg.norm(r.pelvis[-1] - pelvis[-1]) < 0.2


def test_contact_labels_of_wrong_length(short_walk) -> None:
    motion, body = short_walk
    with pytest.raises(InputError, match="contacts"):
        physdyn.refine(motion, body=body, contacts=np.ones((motion.n_frames - 5, 4)))
    with pytest.raises(InputError, match="contacts"):
        replace(motion, contacts=np.ones((motion.n_frames + 1, 4)))


def test_a_second_in_the_air(short_walk) -> None:
    motion, body = short_walk
    pelvis = motion.pelvis.copy()
    lift = 0.5 * np.sin(np.linspace(0, np.pi, 60))
    pelvis[60:120, 1] += lift
    labels = motion.contacts.copy()
    labels[60:120] = 0.0
    r = physdyn.refine(
        replace(motion, pelvis=pelvis, contacts=labels, joints=None), body=body, progress=False
    )
    _sane(r)
    assert np.all(r.contact_forces[60:120] == 0.0)
    assert np.all(r.status != QPStatus.FALLBACK_REFERENCE)


def test_scene_starts_above_the_feet(short_walk) -> None:
    motion, body = short_walk
    scene = physdyn.Scene.flat(height=0.25)
    r = physdyn.refine(motion, body=body, scene=scene, progress=False)
    _sane(r)
    feet = body.point_positions(r.q)[:, 24:, 1]
    assert feet[0].min() >= 0.25 - 1e-9  # lifted out at the start
    assert feet.min() > 0.25 - 0.005


def test_failing_frames_fall_back_and_are_dumped(short_walk, tmp_path) -> None:
    motion, body = short_walk
    # No ProxSuite solve converges in one iteration (and no hot start may solve it).
    cfg = replace(Config.default(), max_iter=1, active_set_trials=0)
    r = physdyn.refine(
        motion.slice(0, 20), body=body, config=cfg, progress=False, dump_failures=tmp_path
    )
    _sane(r)
    failed = np.flatnonzero(r.status == QPStatus.FALLBACK_REFERENCE)
    assert failed.size > 0
    dumped = sorted(p.name for p in tmp_path.glob("frame_*.npz"))
    assert dumped == [f"frame_{t:05d}.npz" for t in failed]
    data = np.load(tmp_path / dumped[0])
    assert data["H"].shape == (91, 91) and data["C"].shape[1] == 91


def test_a_solution_with_nan_forces_falls_back(short_walk, monkeypatch) -> None:
    """A QP answer that is not finite anywhere (here its forces) is a failed frame: the
    reference step is taken and the sequence goes on with finite forces everywhere."""
    from physdyn.qp import FrameQP

    motion, body = short_walk
    solve = FrameQP.solve
    calls = {"n": 0}

    def broken(self, *args, **kw):
        sol = solve(self, *args, **kw)
        calls["n"] += 1
        if sol is not None and calls["n"] == 5:
            return replace(sol, forces=np.full_like(sol.forces, np.nan))
        return sol

    monkeypatch.setattr(FrameQP, "solve", broken)
    r = physdyn.refine(motion.slice(0, 12), body=body, progress=False)
    _sane(r)
    assert np.isfinite(r.contact_forces).all()
    assert r.status[4] == QPStatus.FALLBACK_REFERENCE
    assert np.sum(r.status == QPStatus.FALLBACK_REFERENCE) == 1


def test_anchors_carry_over_only_from_a_frame_solved_with_every_row(cmu_walk, monkeypatch) -> None:
    """Each frame's reference holds the previous frame's anchors; after a frame solved
    without its no-sliding rows (relaxed) the feet moved freely and there are none."""
    from physdyn.qp import FrameQP

    motion, body = cmu_walk  # its first frames: standing, the feet planted
    assemble, solve = FrameQP.assemble, FrameQP.solve
    seen: list[tuple[np.ndarray | None, np.ndarray]] = []  # (anchor given, anchors made)

    def spy(self, s, q, v, ref, surf):
        problem, G = assemble(self, s, q, v, ref, surf)
        seen.append((ref.anchor, problem.anchors))
        return problem, G

    def relaxed_at_6(self, *args, **kw):
        sol = solve(self, *args, **kw)
        if sol is not None and len(seen) == 7:
            return replace(sol, status=QPStatus.RELAXED_NO_SLIDING)
        return sol

    monkeypatch.setattr(FrameQP, "assemble", spy)
    monkeypatch.setattr(FrameQP, "solve", relaxed_at_6)
    r = physdyn.refine(motion.slice(0, 12), body=body, contacts=np.ones((12, 4)), progress=False)
    assert r.status[6] == QPStatus.RELAXED_NO_SLIDING
    assert seen[0][0] is None and seen[7][0] is None  # the first frame, after the relaxed one
    for t in (1, 2, 3, 8, 9):
        assert seen[t][0] is not None and np.isfinite(seen[t - 1][1]).any()
        np.testing.assert_array_equal(seen[t][0], seen[t - 1][1])
    # The saved statuses are all a replay needs to pass the same anchors on.
    for t in range(11):
        passed = carried_anchors(SimpleNamespace(anchors=seen[t][1]), int(r.status[t]))
        if seen[t + 1][0] is None:
            assert passed is None, t
        else:
            np.testing.assert_array_equal(passed, seen[t + 1][0])


def test_carried_anchors_read_the_qp_bits_of_a_status() -> None:
    """A filled frame solved with every row passes its anchors on; a relaxed, failed
    or reset one does not."""
    made = SimpleNamespace(anchors=np.arange(12.0).reshape(4, 3))
    assert carried_anchors(made, QPStatus.SOLVED) is made.anchors
    assert carried_anchors(made, QPStatus.SOLVED | REFERENCE_FILLED) is made.anchors
    for code in (1, 2, 3, 4, 5):
        assert carried_anchors(made, code) is None
        assert carried_anchors(made, code | REFERENCE_FILLED) is None


def test_a_foot_planted_inside_a_box_side_stands_beside_the_box(cmu_walk) -> None:
    """The CMU walk's first 40 frames (standing) with a 30 cm box whose side runs 3 cm
    past the right foot: the foot is inside it, 27-30 cm below its top, as a drifting
    estimate's foot inside a stair. ``Config.beside_depth`` takes it for a foot beside
    the box: it stays on the floor and out of the box from the first frame on (placed
    out of the box's side, not raised), the pelvis at its height. Measuring below the
    top (None, the paper's way) labels it on the top and raises the body onto the
    box."""
    motion, body = cmu_walk
    m = replace(motion.slice(0, 40), contacts=None)
    feet = body.point_positions(body.q_from_smpl(m.poses, m.pelvis))[:, 24:]
    edge = float(feet[:, 2:, 0].max()) + 0.03
    scene = Scene.compose(Scene.flat(), Scene.box((-0.6, 0.0, -2.4), (edge, 0.3, -1.3)))
    assert (scene.signed_distance(feet[:, 2:].reshape(-1, 3)) < 0).all()  # inside the box
    pelvis = float(m.pelvis[:, 1].mean())
    r = physdyn.refine(m, body=body, scene=scene, progress=False)
    right = body.point_positions(r.q)[:, 26:]
    assert np.median(right[..., 1]) < 0.04 and right[..., 1].max() < 0.05
    assert scene.signed_distance(right.reshape(-1, 3)).min() > -1e-3
    assert abs(r.pelvis[:, 1].mean() - pelvis) < 0.02
    below_top = replace(Config.default(), beside_depth=None)
    raised = physdyn.refine(m, body=body, scene=scene, config=below_top, progress=False)
    assert raised.pelvis[:, 1].mean() > pelvis + 0.1
    assert np.median(body.point_positions(raised.q)[:, 26:, 1]) > 0.25


def test_a_foot_point_beside_a_wall_well_below_its_top_sees_the_wall() -> None:
    """Beside a 40 cm box, 20 cm below its top, a foot point's row is the box's side,
    outside (3 cm away) and inside (1 cm in: pushed out sideways, not 20 cm up); 3 cm
    below the top (less than _WALL_RISE, 5 cm) it is left to the height map (it may
    step onto the top)."""
    from physdyn.scene import Scene
    from physdyn.scene_query import SceneQuery

    scene = Scene.compose(Scene.flat(), Scene.box((0.0, 0.0, 0.0), (0.5, 0.4, 0.5)))
    joints = np.column_stack([np.full(24, 3.0), np.full(24, 2.0), np.zeros(24)])  # far away
    feet = np.array(
        [
            [0.53, 0.20, 0.25],  # 3 cm beside the side, 20 cm below the top
            [0.49, 0.20, 0.25],  # 1 cm inside the side, 20 cm below the top
            [0.53, 0.37, 0.25],  # 3 cm beside the side, 3 cm below the top
            [2.0, 0.01, 0.0],  # on the floor, far away
        ]
    )
    surf = SceneQuery(scene, np.zeros(28))(np.concatenate([joints, feet]))
    np.testing.assert_allclose(surf.distance[:4], [0.03, -0.01, 0.37, 0.01], atol=1e-9)
    np.testing.assert_allclose(surf.normal[:4], [[1, 0, 0], [1, 0, 0], [0, 1, 0], [0, 1, 0]])


def test_a_foot_joint_sphere_resting_in_front_of_a_wall_takes_the_wall() -> None:
    """A foot joint is its toe's radius (2 cm) above the floor, so its floor row is its
    toe's: its sphere 5 mm from a 40 cm box's side takes the side as its row (the toe's
    wall row had left the sphere 2 cm inside a riser); 3 cm from it, the floor; the
    ankle's 5 cm sphere beside the same side keeps its own row (the height map's)."""
    from physdyn.scene import Scene
    from physdyn.scene_query import SceneQuery

    scene = Scene.compose(Scene.flat(), Scene.box((0.0, 0.0, 0.0), (0.5, 0.4, 0.5)))
    joints = np.column_stack([np.full(24, 3.0), np.full(24, 2.0), np.zeros(24)])  # far away
    joints[10] = [0.525, 0.02, 0.25]  # left_foot: sphere 5 mm from the side
    joints[11] = [0.55, 0.02, 0.10]  # right_foot: 3 cm from it
    joints[7] = [0.56, 0.06, 0.25]  # left_ankle: its 5 cm sphere 1 cm from it
    feet = np.array([[0.525, 0.0, 0.25], [2.0, 0.0, 0.0], [0.55, 0.0, 0.10], [2.2, 0.0, 0.0]])
    radius = np.zeros(28)
    radius[4 + 10] = radius[4 + 11] = 0.02
    radius[4 + 7] = 0.05
    surf = SceneQuery(scene, radius)(np.concatenate([joints, feet]))
    assert surf.distance[4 + 10] == pytest.approx(0.005, abs=1e-9)
    np.testing.assert_allclose(surf.normal[4 + 10], [1.0, 0.0, 0.0], atol=1e-9)
    assert surf.distance[4 + 11] == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(surf.normal[4 + 11], [0.0, 1.0, 0.0], atol=1e-9)
    assert surf.distance[4 + 7] == pytest.approx(0.01, abs=1e-9)
    np.testing.assert_allclose(surf.normal[4 + 7], [0.0, 1.0, 0.0], atol=1e-9)


def test_a_planted_foot_keeps_its_joint_sphere_out_of_the_riser_ahead() -> None:
    """The stair example's walk: the corrupted estimate puts the standing feet a few
    centimetres past the footholds the ground truth places against the risers. While a
    foot's sole points are labelled in contact its foot joint's sphere stays out of the
    riser (35 mm inside over 98 frames when only the sole points took walls); lifted
    over a riser's edge it ends at most 5 mm inside (17 mm on the height map's rows,
    3.0 and 4.3 mm measured); the soles stay out too."""
    from physdyn import synthetic
    from physdyn.scene import Scene

    scene = Scene.stairs(
        step_height=0.15, step_depth=0.35, n_steps=3, origin=(0.0, 0.0, 1.0), landing=6.0
    )
    body = physdyn.Humanoid.default()
    gt = synthetic.walk(body, n_steps=10, scene=scene)
    est = synthetic.corrupt(gt, seed=0, body=body)
    res = physdyn.refine(est, body=body, scene=scene, progress=False)
    points = body.point_positions(res.q)
    planted = res.contact_labels >= 0.5
    for joint, soles in ((10, [0, 1]), (11, [2, 3])):
        depth = body.joint_radius[joint] - scene.signed_distance(points[:, joint])
        on = planted[:, soles].any(axis=1)
        assert on.sum() > 100
        assert depth[on].max() < 1e-3
        assert depth[~on].max() < 5e-3
    assert scene.signed_distance(points[:, 24:].reshape(-1, 3)).min() > -1e-3


def test_a_foot_point_inside_a_box_at_the_floor_sees_the_side_not_the_bottom() -> None:
    """On the floor 2 cm inside a box's side, the mesh's nearest face is the box's
    bottom, whose row would push the point down through the floor: the row is the
    side the height map finds the way out by (3 cm: the first 1 cm ring past the
    side's steep cell)."""
    from physdyn.scene import Scene
    from physdyn.scene_query import SceneQuery

    scene = Scene.compose(Scene.flat(), Scene.box((0.0, 0.0, 0.0), (0.5, 0.4, 0.5)))
    found, r, u, c = scene.way_out(np.array([[0.48, 0.0, 0.25]]), np.array([-0.4]), 0.01)
    assert found[0] and r[0] == pytest.approx(0.03)
    np.testing.assert_allclose(u[0], [1.0, 0.0, 0.0], atol=1e-12)
    assert c[0] == pytest.approx(0.0, abs=1e-9)
    _, normal = scene.nearest_surface(np.array([[0.48, 0.005, 0.25]]))
    np.testing.assert_allclose(normal[0], [0.0, -1.0, 0.0])  # the bottom is nearest
    joints = np.column_stack([np.full(24, 3.0), np.full(24, 2.0), np.zeros(24)])  # far away
    feet = np.array([[0.48, 0.005, 0.25], [2.0, 0.01, 0.0], [2.1, 0.01, 0.0], [2.2, 0.01, 0.0]])
    query = SceneQuery(scene, np.zeros(28))
    surf = query(np.concatenate([joints, feet]))
    assert surf.distance[0] == pytest.approx(-0.03)
    np.testing.assert_allclose(surf.normal[0], [1.0, 0.0, 0.0], atol=1e-12)


def test_a_step_the_answer_takes_into_a_side_makes_that_side_the_row() -> None:
    """``SceneQuery.sides_entered``: a toe the answer moves 4 cm into a 40 cm box's
    side (20 cm below its top) gets the side as its row, 2 cm off; one that ends over
    the floor keeps its row (None: no second solve); one the answer takes through the
    top, from 2 cm above it, gets the top (a toe crossing a box's top edge had ended a
    step 8.9 mm inside, the entry through a top being left to the old row)."""
    from physdyn.qp import Surface
    from physdyn.scene import Scene
    from physdyn.scene_query import SceneQuery

    scene = Scene.compose(Scene.flat(), Scene.box((0.0, 0.0, 0.0), (0.5, 0.4, 0.5)))
    query = SceneQuery(scene, np.zeros(28))
    surf = Surface(np.full(28, 0.2), np.tile([0.0, 1.0, 0.0], (28, 1)))
    far = [[2.0, 0.01, 0.0], [2.1, 0.01, 0.0], [2.2, 0.01, 0.0]]
    feet = np.array([[0.52, 0.2, 0.25], *far])
    into = feet + [[-0.04, 0.0, 0.0], [0, 0, 0], [0, 0, 0], [0, 0, 0]]
    rows = query.sides_entered(feet, into, surf)
    assert rows is not None
    assert rows.distance[0] == pytest.approx(0.02, abs=0.002)  # 1/64 of the step
    np.testing.assert_allclose(rows.normal[0], [1.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_array_equal(rows.distance[1:], surf.distance[1:])
    away = feet + [[0.04, 0.0, 0.0], [0, 0, 0], [0, 0, 0], [0, 0, 0]]
    assert query.sides_entered(feet, away, surf) is None
    above = np.array([[0.25, 0.42, 0.25], *far])
    down = above + [[0.0, -0.03, 0.0], [0, 0, 0], [0, 0, 0], [0, 0, 0]]
    top = query.sides_entered(above, down, surf)
    assert top is not None and top.distance[0] == pytest.approx(0.02, abs=1e-6)
    np.testing.assert_allclose(top.normal[0], [0.0, 1.0, 0.0], atol=1e-9)


def test_a_fast_foot_point_sees_the_wall_it_would_run_into_this_step() -> None:
    """2 cm above the floor and 5 cm beside a 40 cm box's side, a toe's row is the floor;
    moving 8 cm towards the box in this step (4.8 m/s at 60 Hz) it would end 3 cm inside,
    so its row is the side, 5 cm away; moving along the side, or 3 cm, it is the floor."""
    from physdyn.scene import Scene
    from physdyn.scene_query import SceneQuery

    scene = Scene.compose(Scene.flat(), Scene.box((0.0, 0.0, 0.0), (0.5, 0.4, 0.5)))
    joints = np.column_stack([np.full(24, 3.0), np.full(24, 2.0), np.zeros(24)])  # far away
    feet = np.array([[0.55, 0.02, 0.25], [2.0, 0.01, 0.0], [2.5, 0.01, 0.0], [3.0, 0.01, 0.0]])
    points = np.concatenate([joints, feet])
    query = SceneQuery(scene, np.zeros(28))
    still = query(points)
    np.testing.assert_allclose(still.distance[0], 0.02, atol=1e-9)
    towards = np.zeros((4, 3))
    towards[0] = [-0.08, 0.0, 0.0]
    surf = query(points, towards)
    np.testing.assert_allclose(surf.distance[0], 0.05, atol=1e-9)
    np.testing.assert_allclose(surf.normal[0], [1.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(surf.distance[1:4], still.distance[1:4])
    for step in ([0.0, 0.0, 0.08], [-0.03, 0.0, 0.0]):  # along the side; not reaching it
        moved = np.zeros((4, 3))
        moved[0] = step
        np.testing.assert_allclose(query(points, moved).distance[0], 0.02, atol=1e-9)


def test_a_fast_foot_point_steps_over_a_low_top_it_would_cut_this_step() -> None:
    """3 cm below a 10 cm box's top and 5 cm beside it, a toe's row is the floor, 7 cm
    below; moving 8 cm towards the box in this step it would end 3 cm inside, so its row
    is the top, 3 cm above it (the step lifts it over the edge), while its clearance,
    which gates its force, stays its gap to the floor; moving along the side, or 3 cm,
    or towards a box whose top is 20 cm above it (a wall), it is not the top."""
    from physdyn.scene import Scene
    from physdyn.scene_query import SceneQuery

    joints = np.column_stack([np.full(24, 3.0), np.full(24, 2.0), np.zeros(24)])  # far away
    feet = np.array([[0.55, 0.07, 0.25], [2.0, 0.01, 0.0], [2.5, 0.01, 0.0], [3.0, 0.01, 0.0]])
    points = np.concatenate([joints, feet])
    low = SceneQuery(
        Scene.compose(Scene.flat(), Scene.box((0, 0, 0), (0.5, 0.1, 0.5))), np.zeros(28)
    )
    towards = np.zeros((4, 3))
    towards[0] = [-0.08, 0.0, 0.0]
    _, clear, normal, distance = low._measure(points, towards)
    np.testing.assert_allclose(distance[0], -0.03, atol=1e-9)
    np.testing.assert_allclose(normal[0], [0.0, 1.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(clear[0], 0.07, atol=1e-9)
    np.testing.assert_allclose(distance[1:4], [0.01, 0.01, 0.01], atol=1e-9)
    for step in ([0.0, 0.0, 0.08], [-0.03, 0.0, 0.0]):  # along the side; not reaching it
        moved = np.zeros((4, 3))
        moved[0] = step
        np.testing.assert_allclose(low(points, moved).distance[0], 0.07, atol=1e-9)
    high = Scene.compose(Scene.flat(), Scene.box((0, 0, 0), (0.5, 0.27, 0.5)))
    surf = SceneQuery(high, np.zeros(28))(points, towards)
    np.testing.assert_allclose(surf.normal[0], [1.0, 0.0, 0.0], atol=1e-9)  # its side
    # Over the height map's steep cell at a riser's edge (0.7 mm from the side, 7.8 cm
    # below a 17 cm top), moving 2.2 cm into it along a slant, the mesh decides, as for
    # a point standing still: the side, not the top 7.8 cm up (which, on the accuracy
    # benchmark's stairs, let a heel push 1,800 N vertically there).
    riser = SceneQuery(
        Scene.compose(Scene.flat(), Scene.box((0, 0, 0), (0.5, 0.17, 0.5))), np.zeros(28)
    )
    edge = points.copy()
    edge[24] = [0.50073, 0.092, 0.25]
    assert riser.scene.normal(edge[24:25, 0], edge[24:25, 2])[0, 1] < 0.7
    slant = np.zeros((4, 3))
    slant[0] = [-0.009, 0.0, 0.02]
    surf = riser(edge, slant)
    np.testing.assert_allclose(surf.normal[0], [1.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(surf.distance[0], 0.00073, atol=1e-6)


def test_a_swing_foot_driven_into_a_post_is_not_lifted_onto_it_in_one_step(
    cmu_walk, monkeypatch
) -> None:
    """A 30 cm post 12 cm ahead of the right toe in its fastest swing: on the height map
    alone the QP lifts the foot 15 cm in one step (measured) as the toe enters the post
    from the side; with the wall rows no foot point rises more than the height left to
    the height map (``_WALL_RISE``) in a step."""
    from physdyn import scene_query
    from physdyn.scene import Scene

    clean, body = cmu_walk
    m = clean.slice(100, 280)
    feet = body.point_positions(body.q_from_smpl(m.poses, m.pelvis))[:, 24:]
    t = int(np.argmax(np.linalg.norm(np.diff(feet[:, 3, [0, 2]], axis=0), axis=1)))
    ahead = feet[t + 3, 3] - feet[t, 3]
    ahead[1] = 0.0
    c = feet[t, 3] + 0.12 * ahead / np.linalg.norm(ahead)
    post = Scene.box((c[0] - 0.06, 0.0, c[2] - 0.06), (c[0] + 0.06, 0.30, c[2] + 0.06))
    scene = Scene.compose(Scene.flat(), post)

    def largest_rise() -> float:
        r = physdyn.refine(m, body=body, scene=scene, progress=False)
        _sane(r)
        assert np.all(r.status == QPStatus.SOLVED)
        return float(np.abs(np.diff(body.point_positions(r.q)[:, 24:, 1], axis=0)).max())

    rise = largest_rise()
    assert rise < scene_query._WALL_RISE + 0.01  # measured 0.059 m (0.089 with a 10 cm rise)
    monkeypatch.setattr(scene_query, "_WALL_RISE", np.inf)
    assert largest_rise() > rise + 0.03  # measured 0.210 m


# --------------------------------------------------------------- command line
def test_cli_refine(short_walk, tmp_path) -> None:
    from physdyn.cli import main

    motion, _ = short_walk
    src = motion.slice(0, 60).save(tmp_path / "in.npz")
    out = tmp_path / "out.npz"
    assert (
        main(["refine", str(src), "--scene", "stairs", "--preset", "paper", "--out", str(out)]) == 0
    )
    r = RefinedMotion.load(out)
    assert r.n_frames == 60 and r.config.name == "paper"
    labels = tmp_path / "labels.npy"
    np.save(labels, np.ones((59, 4)))
    bad_out = tmp_path / "bad.npz"
    assert main(["refine", str(src), "--contacts", str(labels), "--out", str(bad_out)]) == 2
    assert not bad_out.exists()
    assert main(["refine", str(tmp_path / "missing.npz"), "--out", str(bad_out)]) == 2


def test_result_file_keeps_the_scene_it_was_refined_on(short_walk, tmp_path) -> None:
    """Saved and loaded with the result: the scene given to refine, also by a preset that
    ignores it (its penetration is scored on the world, not on the optimizer's floor)."""
    motion, body = short_walk
    stairs = Scene.stairs(origin=(0.0, 0.0, 5.0))
    m = motion.slice(0, 30)
    for preset, scene, name in (
        ("default", stairs, stairs.name),
        ("no_scene_no_root", stairs, stairs.name),
        ("default", None, "flat(height=0)"),
    ):
        r = physdyn.refine(m, body=body, scene=scene, config=Config.preset(preset), progress=False)
        back = RefinedMotion.load(r.save(tmp_path / f"{preset}.npz"))
        assert back.scene is not None and back.scene.name == name, preset
        np.testing.assert_equal(back.physics(), r.physics())
    floor = physdyn.Scene.flat(height=-0.5)
    assert back.physics(floor)["force_above_1cm"] > r.physics()["force_above_1cm"]


def test_cli_eval_wants_one_scene_for_results_refined_on_two(short_walk, tmp_path, capsys):
    from physdyn.cli import main

    motion, body = short_walk
    m = motion.slice(0, 30)
    gt = m.save(tmp_path / "gt.npz")
    preds = []
    for name, scene in (("flat", None), ("stairs", Scene.stairs(origin=(0.0, 0.0, 5.0)))):
        r = physdyn.refine(corrupt(m, seed=1), body=body, scene=scene, progress=False)
        preds.append(str(r.save(tmp_path / f"{name}.npz")))
    capsys.readouterr()
    assert main(["eval", *preds, str(gt)]) == 2
    err = capsys.readouterr().err
    assert "stairs.npz" in err and "--scene" in err and "flat.npz" in err
    assert main(["eval", *preds, str(gt), "--scene", "flat"]) == 0


def test_low_frame_rate_is_upsampled_and_returned_at_its_own_rate(short_walk) -> None:
    motion, body = short_walk
    slow = motion.resample(motion.fps / 2)  # a 30 fps video
    r = physdyn.refine(slow, body=body, progress=False)
    assert r.n_frames == slow.n_frames and r.fps == slow.fps
    _sane(r)
    assert np.all(r.status == QPStatus.SOLVED)
    own = physdyn.refine(
        slow, body=body, config=replace(Config.default(), min_fps=0.0), progress=False
    )
    assert own.fps == slow.fps and own.n_frames == slow.n_frames
    # Its every-step trajectory is the refinement of the resampled motion (README).
    from physdyn.refinement import substeps

    k = substeps(slow.fps)
    assert k == 2 and substeps(motion.fps) == 1
    fine = physdyn.refine(slow.resample(k * slow.fps), body=body, progress=False)
    np.testing.assert_array_equal(fine.q[::k], r.q)
    # Forces and torques are the means over each frame's steps: the same impulse.
    for key in ("contact_forces", "tau"):
        every = getattr(fine, key)
        mean = np.concatenate([0.5 * (every[:-1:2] + every[1::2]), every[-1:]])
        np.testing.assert_allclose(getattr(r, key), mean, rtol=1e-12, atol=1e-9)
        assert not np.allclose(getattr(r, key), every[::k])  # not one step's sample
    dt = 1.0 / fine.fps
    np.testing.assert_allclose(
        r.contact_forces[:-1, :, 1].sum() * k * dt,
        fine.contact_forces[:-1, :, 1].sum() * dt,
        rtol=1e-12,
    )


def test_motion_resample_keeps_coinciding_frames(short_walk) -> None:
    motion, _ = short_walk
    fine = motion.resample(2 * motion.fps)
    assert fine.n_frames == 2 * motion.n_frames - 1
    np.testing.assert_array_equal(fine.poses[::2], motion.poses)
    np.testing.assert_allclose(fine.pelvis[::2], motion.pelvis, atol=1e-12)
    np.testing.assert_allclose(
        fine.pelvis[1::2], 0.5 * (motion.pelvis[1:] + motion.pelvis[:-1]), atol=1e-12
    )


def test_cli_smooths_a_real_track_and_the_root_residual_falls(tmp_path, capsys) -> None:
    """frontend.ESTIMATE_SMOOTHING on a raw PHALP walk: the virtual force more than halves."""
    from conftest import shared_file

    from physdyn.cli import main

    pkl = shared_file("estimator/phalp_walk.pkl")
    root = {}
    for smooth in ("auto", "off"):
        out = tmp_path / f"{smooth}.npz"
        argv = ["refine", str(pkl), "--focal", "1500", "--scene", "auto", "--smooth", smooth]
        assert main([*argv, "--out", str(out)]) == 0
        printed = capsys.readouterr().out
        assert ("smoothed:" in printed) == (smooth == "auto")
        r = RefinedMotion.load(out)
        root[smooth] = r.physics()["root_force_mean"]
        assert r.physics()["weight_share_mean"] > 0.8
    assert root["auto"] < 0.5 * root["off"]  # measured 158 against 485 N


def test_cli_refine_on_a_real_4dhumans_output(tmp_path, capsys) -> None:
    """A PHALP pickle straight into `physdyn refine`, the floor fitted to the feet."""
    from conftest import shared_file

    from physdyn.cli import main

    pkl = shared_file("estimator/phalp_walk.pkl")
    out = tmp_path / "walk.npz"
    code = main(["refine", str(pkl), "--focal", "1500", "--scene", "auto", "--out", str(out)])
    assert code == 0
    printed = capsys.readouterr()
    assert "physics: the feet carry" in printed.out and "warning" not in printed.err
    assert "smoothed: One-Euro filter" in printed.out  # a per-frame estimate
    r = RefinedMotion.load(out)
    _sane(r)
    assert r.fps == 30.0 and r.n_frames == 67
    feet = r.body.point_positions(r.q)[:, 24:, 1]
    assert feet.min() > -0.005  # on the fitted floor, not in it
    assert np.mean(r.status == QPStatus.SOLVED) > 0.9


def test_cli_refine_fits_the_floor_of_a_camera_frame_track_by_default(tmp_path, capsys) -> None:
    """Without --scene, a PHALP pickle (no --camera) is refined on the floor fitted to its
    feet: its camera frame puts the feet 0.9-1.1 m below y = 0. On that y = 0 floor
    (--scene flat) every frame diverged and was reset to the reference, which `refine`
    now says."""
    from conftest import shared_file

    from physdyn.cli import main

    pkl = shared_file("estimator/phalp_walk.pkl")
    out = tmp_path / "walk.npz"
    assert main(["refine", str(pkl), "--focal", "1500", "--out", str(out)]) == 0
    printed = capsys.readouterr()
    assert "scene: auto" in printed.out and "floor fitted to the feet" in printed.out
    assert "warning" not in printed.err and "tilt correction: off" not in printed.out
    assert np.all(RefinedMotion.load(out).status == QPStatus.SOLVED)
    assert RefinedMotion.load(out).config.tilt_correction  # an estimate: the preset's
    flat = tmp_path / "flat.npz"
    assert main(["refine", str(pkl), "--focal", "1500", "--scene", "flat", "-o", str(flat)]) == 0
    printed = capsys.readouterr()
    assert "scene: auto" not in printed.out
    assert "100% of the frames diverged from the reference" in printed.err
    assert "--scene auto" in printed.err
    assert np.all(RefinedMotion.load(flat).status == QPStatus.RESET_DIVERGED)


def test_cli_refine_leaves_the_tilt_of_motion_capture_alone(tmp_path, capsys) -> None:
    """`--tilt auto` turns the tilt correction off for motion capture: on the CMU BVH
    (120 fps, its own frame) it only tilts the upright walker (measured: MPJPE 26.6 mm
    against the file, 33.6 with `--tilt on`)."""
    from conftest import shared_file

    from physdyn.cli import main
    from physdyn.metrics import mpjpe

    bvh = shared_file("motion/cmu_131_01_walk.bvh")
    gt = physdyn.formats.read(bvh)
    errors = {}
    for tilt in ("auto", "on"):
        out = tmp_path / f"{tilt}.npz"
        assert main(["refine", str(bvh), "--tilt", tilt, "-o", str(out)]) == 0
        said = "tilt correction: off for motion capture" in capsys.readouterr().out
        assert said == (tilt == "auto")
        r = RefinedMotion.load(out)
        assert r.config.tilt_correction == (tilt == "on")
        errors[tilt] = mpjpe(r.joints, gt.joints)
    assert errors["auto"] < 0.85 * errors["on"], errors


def test_cli_tilt_option_against_presets_and_config_files() -> None:
    """`--tilt on/off` force the correction; `auto` changes only a preset given with
    motion capture, never a --config file's value or a preset without the correction."""
    from physdyn.cli import _tilted

    default, paper = physdyn.Config.default(), physdyn.Config.paper()
    assert default.tilt_correction and not paper.tilt_correction
    mocap = {"from_file": False, "estimate": False}
    assert not _tilted(default, "auto", **mocap).tilt_correction
    assert _tilted(default, "auto", from_file=False, estimate=True) is default
    assert _tilted(default, "auto", from_file=True, estimate=False) is default
    assert _tilted(paper, "auto", **mocap) is paper
    assert _tilted(paper, "on", **mocap).tilt_correction
    assert not _tilted(default, "off", from_file=True, estimate=True).tilt_correction


def test_cli_refine_warns_when_the_feet_stand_above_the_floor(tmp_path, capsys) -> None:
    """AIST++'s dance stands 0.71 m above y = 0 in its file: on `--scene flat` (motion
    capture's default) its feet cannot push, and `refine` says so before refining, with
    the fixes. `--scene floor` moves it down onto y = 0 (the benchmark's grounding, its
    frame kept), `--scene auto` levels it onto the floor fitted to its feet, 2.4 deg
    off its file's horizontal (measured: the feet carry 0 %, 67 % and 92 % of the body
    weight)."""
    from conftest import shared_file

    from physdyn.cli import main

    pkl = shared_file("motion/aistpp_gWA_dance_smpl.pkl")
    shares = {}
    for scene in ("flat", "floor", "auto"):
        out = tmp_path / f"{scene}.npz"
        assert main(["refine", str(pkl), "--scene", scene, "-o", str(out)]) == 0
        printed = capsys.readouterr()
        floating = "stand 715 mm above the scene" in printed.err
        assert floating == (scene == "flat"), printed.err
        if floating:
            assert (
                "--scene floor moves" in printed.err and "--scene auto fits a floor" in printed.err
            )
        assert ("floor: the motion moved by -0.69" in printed.out) == (scene == "floor")
        result = RefinedMotion.load(out)
        shares[scene] = result.physics()["weight_share_mean"]
        # What moved it is kept: back in the file's frame, the floor's shift is undone.
        assert (result.input_frame is None) == (scene == "flat")
        back = result.to_motion(frame="input")
        if scene == "floor":
            shift = np.broadcast_to([0.0, 0.69, 0.0], back.pelvis.shape)
            np.testing.assert_allclose(back.pelvis - result.pelvis, shift, atol=0.01)
    assert shares["flat"] < 0.1 < 0.5 < shares["floor"] < shares["auto"]


def test_cli_refine_stands_a_real_stair_climb_on_footholds(tmp_path, capsys) -> None:
    """A real climb up stairs: levelled on its one fitted floor, the root residual lifts
    the body (and `refine` warns); `--scene auto` also puts a box under each raised
    plant, and the feet carry the body (measured: 0.13 of its weight on the raw track's
    floor, 0.82 on the smoothed track's footholds)."""
    from conftest import shared_file

    from physdyn.cli import main
    from physdyn.frontend import level_on_fitted_floor
    from physdyn.refinement import MIN_WEIGHT_SHARE

    pkl = shared_file("estimator/phalp_stair_up.pkl")
    levelled, _ = level_on_fitted_floor(physdyn.formats.read(pkl, focal=1500))
    one_floor = levelled.save(tmp_path / "levelled.npz")
    runs = {
        "one floor": [str(one_floor), "--scene", "flat"],
        "auto": [str(pkl), "--focal", "1500", "--scene", "auto"],
    }
    shares = {}
    for name, args in runs.items():
        out = tmp_path / f"{name}.npz"
        assert main(["refine", *args, "--out", str(out)]) == 0
        shares[name] = RefinedMotion.load(out).physics()["weight_share_mean"]
        printed = capsys.readouterr()
        warned = "warning: the root residual, not the feet, carries" in printed.err
        assert warned == (name == "one floor"), name
        if name == "one floor":
            assert "--scene MESH" in printed.err
        else:
            assert "plants above the floor: floor + 9 footholds" in printed.out
    assert shares["one floor"] < MIN_WEIGHT_SHARE < 0.7 < shares["auto"]
    # The result carries its footholds: the viewer shows them and eval scores on them.
    import json

    from test_viz import manifest

    auto = tmp_path / "auto.npz"
    refined = RefinedMotion.load(auto)
    stored = refined.scene
    assert stored is not None and stored.name.startswith("floor + 9 footholds")
    # No sole point ends a step inside a box (a swing toe cut a top's edge by up to 22 mm
    # before the look ahead of SceneQuery._top_ahead).
    soles = refined.body.point_positions(refined.q)[:, 24:].reshape(-1, 3)
    assert stored.signed_distance(soles).min() > -0.001
    html = tmp_path / "stairs.html"
    assert main(["view", str(auto), "-o", str(html)]) == 0
    assert manifest(html.read_text())["scene"] == stored.name
    # ... and found again on the refined plants for a file that carries none.
    assert main(["view", str(auto), "--scene", "auto", "--out", str(html)]) == 0
    assert html.stat().st_size > 100_000
    capsys.readouterr()
    above = {}
    for scene in ([], ["--scene", "flat"]):
        assert main(["eval", str(auto), str(auto), "--json", *scene]) == 0
        printed = capsys.readouterr()
        above[bool(scene)] = json.loads(printed.out)["auto"]["above_mm"]
        assert ("the one" in printed.err and stored.name in printed.err) == (not scene)
    # The lowest sole point stands 19 mm above the scene on average, and the feet on the
    # boxes 0.63 m above the floor alone (measured).
    assert above[False] < 30.0 and above[True] > 300.0


@pytest.mark.parametrize(
    ("fmt", "suffix"), [("physdyn", ".npz"), ("amass", ".npz"), ("bvh", ".bvh")]
)
def test_cli_refine_reads_every_written_format(short_walk, tmp_path, fmt: str, suffix: str) -> None:
    """What physdyn writes, `physdyn refine` reads back (format detected from content)."""
    from physdyn.cli import main

    motion, _ = short_walk
    src = physdyn.formats.write(tmp_path / f"in{suffix}", motion.slice(0, 40), format=fmt)
    assert physdyn.formats.detect_format(src) == fmt
    out = tmp_path / "out.npz"
    if fmt == "amass":  # AMASS files are SMPL-H: the reader says which hand joints it drops
        with pytest.warns(UserWarning, match="hand"):
            assert main(["refine", str(src), "--out", str(out)]) == 0
    else:
        assert main(["refine", str(src), "--out", str(out)]) == 0
    r = RefinedMotion.load(out)
    assert r.n_frames == 40
    _sane(r)


def test_cli_smooth_on_filters_any_input(short_walk, tmp_path, capsys) -> None:
    """`--smooth on` and `zero-lag` filter a motion file too (auto leaves motion capture
    as it is)."""
    from physdyn.cli import main

    motion, _ = short_walk
    src = physdyn.formats.write(tmp_path / "in.npz", motion.slice(0, 40), format="physdyn")
    poses = {}
    for smooth in ("auto", "on", "zero-lag"):
        out = tmp_path / f"{smooth}.npz"
        assert main(["refine", str(src), "--smooth", smooth, "--out", str(out)]) == 0
        printed = capsys.readouterr().out
        assert ("smoothed:" in printed) == (smooth != "auto")
        assert ("zero-lag (forward and backward)" in printed) == (smooth == "zero-lag")
        poses[smooth] = RefinedMotion.load(out).poses
    assert not np.allclose(poses["auto"], poses["on"])
    assert not np.allclose(poses["on"], poses["zero-lag"])


def test_cli_eval_scores_a_result_on_its_own_soles(short_walk, tmp_path, capsys) -> None:
    """`physdyn eval` on a result uses the body's soles: a refined walk on the floor does
    not penetrate it, whatever the joint approximation would say."""
    import json

    from physdyn.cli import main

    motion, body = short_walk
    r = physdyn.refine(corrupt(motion, seed=2), body=body, progress=False)
    pred = r.save(tmp_path / "pred.npz")
    gt = motion.save(tmp_path / "gt.npz")
    assert main(["eval", str(pred), str(gt), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)["pred"]
    soles = body.point_positions(r.q)[:, 24:, 1].min(axis=1)
    expected = 100.0 * np.mean(soles < 0)
    assert res["penetration_pct"] == pytest.approx(expected)
    assert res["penetration_mm"] == pytest.approx(1000 * np.mean(np.maximum(0, -soles)))
    # --physics: the result's diagnostics on the same scene; a motion file has none.
    assert main(["eval", str(pred), str(gt), str(gt), "--physics", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    expected = r.physics()
    for key, value in expected.items():
        assert rows["pred"][key] == (None if np.isnan(value) else pytest.approx(value)), key
    assert "root_force_mean" not in rows["gt"]
    assert main(["eval", str(pred), str(gt), "--physics"]) == 0
    table = capsys.readouterr().out.splitlines()
    head = next(i for i, line in enumerate(table) if line.startswith("Method  Root force N"))
    assert table[head + 2].split()[:2] == ["pred", f"{expected['root_force_mean']:.0f}"]


def test_cli_eval_frame_input_scores_a_moved_result_in_its_files_frame(
    short_walk, tmp_path, capsys
) -> None:
    """A result that `refine` moved before refining (its ``input_frame``) is scored as
    stored by default, with a note; ``--frame input`` moves its joints back, so against a
    ground truth in the input file's frame it scores what the unmoved result scores
    against the unmoved truth; penetration stays on the scene's soles."""
    import json

    from scipy.spatial.transform import Rotation

    from physdyn.cli import main
    from physdyn.frontend import transform_motion

    motion, body = short_walk
    r = physdyn.refine(corrupt(motion, seed=2), body=body, progress=False)
    turn = np.eye(4)
    turn[:3, :3] = Rotation.from_rotvec(np.radians([6.0, 0.0, 4.0])).as_matrix()
    turn[:3, 3] = [0.3, -0.7, 0.2]
    plain = r.save(tmp_path / "plain.npz")
    moved = replace(r, input_frame=turn).save(tmp_path / "moved.npz")
    gt = motion.save(tmp_path / "gt.npz")
    gt_input = transform_motion(motion, turn).save(tmp_path / "gt_input.npz")

    def scores(*args: str) -> tuple[dict[str, float], str]:
        assert main(["eval", *args, "--json"]) == 0
        printed = capsys.readouterr()
        return next(iter(json.loads(printed.out).values())), printed.err

    truth, err = scores(str(plain), str(gt))
    assert "scored in" not in err  # no input_frame, nothing to say
    back, err = scores(str(moved), str(gt_input), "--frame", "input")
    assert "scored in its input file's frame (turned 7.2 deg and moved 0.787 m" in err
    as_stored, err = scores(str(moved), str(gt_input))
    assert "--frame input scores it against a ground truth in that file's frame" in err
    for key in truth:
        assert back[key] == pytest.approx(truth[key], rel=1e-6, abs=1e-6), key
    # As stored, the tilt is pose error to the hip-centred MPJPE, not to the aligned ones.
    assert as_stored["MPJPE"] > truth["MPJPE"] + 20.0
    assert as_stored["PA-MPJPE"] == pytest.approx(truth["PA-MPJPE"], rel=1e-6)
    assert as_stored["penetration_pct"] == truth["penetration_pct"]


@pytest.mark.filterwarnings("ignore:.*SMPL-H")  # the AMASS file's hand joints are dropped
def test_cli_eval_reads_motion_files_as_ground_truth(short_walk, tmp_path, capsys) -> None:
    """`physdyn eval` takes the ground truth as a BVH or an AMASS file, as `refine` reads
    them: the same scores as on the physdyn .npz of the same motion and body."""
    import json

    from physdyn.cli import main
    from physdyn.skeleton import PARENTS

    motion, body = short_walk
    pred = physdyn.refine(corrupt(motion, seed=2), body=body, progress=False).save(
        tmp_path / "pred.npz"
    )
    rest = body.skeleton.rest_joints
    offsets = rest.copy()
    offsets[1:] -= rest[list(PARENTS[1:])]
    # The BVH carries the body's skeleton: the .npz gets the body's joints to match.
    q = body.q_from_smpl(motion.poses, motion.pelvis)
    own = replace(motion, joints=body.joint_positions(q))
    # AMASS files carry no skeleton but betas: poses alone are scored on the neutral body.
    neutral = replace(motion, joints=None)
    files = {
        "npz": own.save(tmp_path / "gt.npz"),
        "bvh": physdyn.formats.write(tmp_path / "gt.bvh", motion, offsets=offsets),
        "npz, poses only": neutral.save(tmp_path / "gt_poses.npz"),
        "amass": physdyn.formats.write(tmp_path / "gt_amass.npz", neutral, format="amass"),
    }
    scores = {}
    for kind, path in files.items():
        assert main(["eval", str(pred), str(path), "--json"]) == 0, kind
        scores[kind] = json.loads(capsys.readouterr().out)["pred"]
    for kind, same in (("bvh", "npz"), ("amass", "npz, poses only")):
        for key in ("MPJPE", "PA-MPJPE", "W-MPJPE", "RTE", "jitter", "penetration_pct"):
            assert scores[kind][key] == pytest.approx(scores[same][key], rel=1e-3, abs=1e-3), (
                kind,
                key,
            )
    # The files read swap places too: a BVH scored against itself.
    assert main(["eval", str(files["bvh"]), str(files["bvh"]), "--json"]) == 0
    itself = json.loads(capsys.readouterr().out)["gt"]
    assert itself["MPJPE"] == pytest.approx(0.0, abs=1e-9)
    assert itself["W-MPJPE"] == pytest.approx(0.0, abs=1e-6)


def test_ground_reference_raises_only_a_sunk_reference(cmu_walk) -> None:
    from physdyn.reference import ground_reference, reference_motion
    from physdyn.scene import Scene

    clean, body = cmu_walk
    scene = Scene.flat()
    ref = reference_motion(clean, body)
    sunk = reference_motion(corrupt(clean, seed=0, rot_deg=0.0, jitter=0.0, sink=0.03), body)
    lifted = ground_reference(sunk, scene, clean.fps)
    lift = lifted["root"][:, 1] - sunk["root"][:, 1]
    assert np.all(lift >= 0) and np.allclose(lifted["root"][:, [0, 2]], sunk["root"][:, [0, 2]])
    # Raised by (a smoothed) depth of the lowest sole point below the floor, never more.
    depth = np.maximum(-sunk["points"][:, 24:, 1].min(axis=1), 0.0)
    assert lift.max() <= depth.max() + 1e-9 and lift.max() > 0.02
    deep = depth > 0.015
    assert deep.sum() > 50 and np.all(lift[deep] > 0.5 * depth[deep])
    high = ground_reference(ref, Scene.flat(height=-0.5), clean.fps)  # floor far below
    np.testing.assert_array_equal(high["root"], ref["root"])
    # sigma 0 lifts by the depth itself; a longer sigma smooths the lift, same mean.
    exact = ground_reference(sunk, scene, clean.fps, sigma=0.0)["root"][:, 1] - sunk["root"][:, 1]
    np.testing.assert_allclose(exact, depth, atol=1e-12)
    fast = ground_reference(sunk, scene, clean.fps, sigma=0.1)["root"][:, 1] - sunk["root"][:, 1]
    assert np.abs(np.diff(lift)).max() < np.abs(np.diff(fast)).max()
    assert abs(lift.mean() - depth.mean()) < 0.1 * depth.mean()


def test_ground_reference_lifts_a_foot_inside_a_wall_by_its_true_depth() -> None:
    """A foot point 2 cm inside the side of a 50 cm box is 40 cm below its top: the
    reference is raised by the 2 cm it is inside (sigma 0), not by the 40 cm; a point
    sunk 4 cm into the floor beside it still raises it by 4 cm."""
    from physdyn.reference import ground_reference
    from physdyn.scene import Scene

    scene = Scene.compose(Scene.flat(), Scene.box((0.0, 0.0, 0.0), (1.0, 0.5, 1.0)))
    points = np.zeros((3, 28, 3))
    points[:, :24] = [3.0, 1.0, 3.0]  # the joints, far away
    points[:, 24:] = [2.0, 0.02, 2.0]  # feet on the floor
    points[0, 24] = [0.98, 0.10, 0.5]  # a heel 2 cm inside the box's side
    points[1, 24] = [2.0, -0.04, 2.0]  # a heel 4 cm into the floor
    ref = {"points": points, "root": np.zeros((3, 3))}
    assert scene.clearance(points[0, 24]) == pytest.approx(-0.40)
    lift = ground_reference(ref, scene, 30.0, sigma=0.0)["root"][:, 1]
    np.testing.assert_allclose(lift, [0.02, 0.04, 0.0], atol=1e-6)


def test_root_lookahead_keeps_the_last_velocity() -> None:
    from physdyn.reference import root_lookahead

    t = np.arange(5.0)[:, None]
    line = np.hstack([0.02 * t, np.full_like(t, 0.9), -0.01 * t])
    ahead = root_lookahead(line)
    assert ahead.shape == (7, 3)
    np.testing.assert_allclose(ahead[:5], line)
    np.testing.assert_allclose(ahead[5:], [[0.1, 0.9, -0.05], [0.12, 0.9, -0.06]])
    np.testing.assert_allclose(root_lookahead(line[:1]), np.repeat(line[:1], 3, axis=0))


def test_the_smoothed_root_path_keeps_its_speed_at_the_ends() -> None:
    """Smoothing padded by the end value slowed the root target to a stop over the last
    frames: the walk below paid 322 N of root residual on its second-to-last frame
    (against 61 N at the median), and 98 N on its first."""
    from physdyn import synthetic
    from physdyn.reference import _smooth_path

    t = np.arange(12.0)[:, None]
    line = np.hstack([0.02 * t, np.full_like(t, 0.9), -0.01 * t])
    np.testing.assert_allclose(_smooth_path(line, 1.5), line, atol=1e-12)
    body = physdyn.Humanoid.default()
    r = physdyn.refine(synthetic.walk(body, n_steps=4, fps=30.0), body=body, progress=False)
    root = np.linalg.norm(r.tau[:, :3], axis=1)
    ends = np.r_[root[:3], root[-4:]]
    assert ends.max() < 2.0 * np.median(root), (ends.round(), np.median(root))


def _shelf_walk(scene_under):
    """A corrupted walk on ``scene_under`` and the same scene with a shelf at 1.9 m over
    the path (above the head: nothing reaches it), for the overhang tests."""
    from physdyn import synthetic
    from physdyn.scene import Scene

    body = physdyn.Humanoid.default()
    est = synthetic.corrupt(synthetic.walk(body, n_steps=7, scene=scene_under), seed=1, body=body)
    shelf = Scene.box((-0.6, 1.9, 0.5), (0.6, 1.95, 2.0))
    return body, est, Scene.compose(scene_under, shelf)


def test_mesh_check_of_joints_skips_level_cells_with_the_same_result(monkeypatch) -> None:
    """Joints near the surface are checked against the mesh only below the height map's
    top (an overhang) or above a steep cell (a riser): on the demo's stairs the
    refinement is the same as with every joint near the surface checked, for a
    fraction of the mesh queries, and both drop the same rows (above the risers)."""
    from physdyn import scene_query
    from physdyn.demo import demo_scene
    from physdyn.scene import Scene
    from physdyn.scene_query import SceneQuery

    body, est, _ = _shelf_walk(demo_scene())
    scene = demo_scene()
    queried, dropped = [], []
    sd, measure = Scene.signed_distance, SceneQuery._measure

    inside = [False]  # count the per-frame query's mesh checks only (not the grounding's)

    def counted(self, points):
        if inside[0]:
            queried.append(len(points))
        return sd(self, points)

    def measured(self, points, step=None):
        inside[0] = True
        try:
            out = measure(self, points, step)
        finally:
            inside[0] = False
        dropped.append(int(np.sum(out[3] > 1e5)))
        return out

    monkeypatch.setattr(Scene, "signed_distance", counted)
    monkeypatch.setattr(SceneQuery, "_measure", measured)
    runs = []
    for level in (scene_query._LEVEL_NORMAL, np.inf):  # inf: every joint near the surface
        monkeypatch.setattr(scene_query, "_LEVEL_NORMAL", level)
        queried.clear()
        dropped.clear()
        r = physdyn.refine(est, body=body, scene=scene, progress=False)
        runs.append((r, sum(queried), sum(dropped)))
    (fast, n_fast, drop_fast), (full, n_full, drop_full) = runs
    # Run to run, refine repeats itself to ~1e-9 m (numpy's reductions depend on memory
    # alignment, and a last-bit difference can flip one frame's hot start).
    np.testing.assert_allclose(fast.joints, full.joints, rtol=0, atol=1e-7)
    assert drop_fast == drop_full > 0
    assert n_fast < 0.2 * n_full


def test_an_overhang_out_of_reach_changes_nothing() -> None:
    """Feet under a shelf stand on the floor: the height map's top (the shelf) is not what
    they push on. Before the feet's mesh check, 147 of 199 frames diverged and reset."""
    body, est, scene = _shelf_walk(Scene.flat())
    assert scene.has_overhangs
    under = physdyn.refine(est, body=body, scene=scene, progress=False)
    open_air = physdyn.refine(est, body=body, scene=Scene.flat(), progress=False)
    assert np.all(under.status == QPStatus.SOLVED)
    pelvis_z = open_air.joints[:, 0, 2]
    assert np.sum((pelvis_z > 0.5) & (pelvis_z < 2.0)) > 60  # frames under the shelf
    # The shelf's edge cells in the height map are steep: a few mm, not metres.
    assert np.abs(under.joints - open_air.joints).max() < 0.02
    share = under.physics(scene)["weight_share_mean"]
    assert share == pytest.approx(open_air.physics(Scene.flat())["weight_share_mean"], abs=0.05)


def test_a_foot_point_over_a_steep_cell_sees_the_box_and_may_not_stand_there() -> None:
    """Where the height map steps up a box's side it has one cell of slope: over it a
    foot point sees the box (its top edge, its side) as the mesh has it, and a foot
    point next to a wall may not push or hold still there; on the box's top it may."""
    from physdyn.qp import FrameReference, Surface
    from physdyn.refinement import WALKABLE_NORMAL, walkable
    from physdyn.scene import Scene
    from physdyn.scene_query import SceneQuery

    scene = Scene.compose(Scene.flat(), Scene.box((0.0, 0.0, 0.0), (0.5, 0.3, 0.5)))
    xs = np.linspace(0.49, 0.51, 2001)
    steep = xs[scene.normal(xs, np.full_like(xs, 0.25))[:, 1] < 0.5]
    assert 0.5 <= steep.min() < steep.max() < 0.502  # one cell, outside the side
    x = float(steep.mean())
    joints = np.column_stack([np.full(24, 3.0), np.full(24, 2.0), np.zeros(24)])  # far away
    feet = np.array(
        [
            [x, 0.31, 0.25],  # 1 cm above the top edge
            [x, 0.15, 0.25],  # beside the side, half-way up
            [0.25, 0.31, 0.25],  # on the top
            [2.0, 0.01, 0.0],  # on the floor
        ]
    )
    surf = SceneQuery(scene, np.zeros(28))(np.concatenate([joints, feet]))
    gap = x - 0.5
    np.testing.assert_allclose(surf.distance[:4], [np.hypot(gap, 0.01), gap, 0.01, 0.01])
    np.testing.assert_allclose(surf.normal[0], [gap, 0.01, 0.0] / np.hypot(gap, 0.01))
    np.testing.assert_allclose(surf.normal[1:4], [[1, 0, 0], [0, 1, 0], [0, 1, 0]], atol=1e-9)
    ref = FrameReference(
        q=np.zeros(99),
        v=np.zeros(75),
        joints=joints,
        joint_vel=np.zeros((24, 3)),
        root_next=np.zeros(3),
        root_next2=np.zeros(3),
        contact=np.ones(4, dtype=bool),
        approach=np.ones(4, dtype=bool),
    )
    assert surf.normal[0, 1] > WALKABLE_NORMAL > surf.normal[1, 1]
    on = walkable(ref, surf)
    np.testing.assert_array_equal(on.contact, [True, False, True, True])
    np.testing.assert_array_equal(on.approach, [True, False, True, True])
    level = Surface(surf.distance, np.tile([0.0, 1.0, 0.0], (28, 1)))
    assert walkable(ref, level) is ref


def test_cli_checks_its_outputs_before_any_work(tmp_path, capsys, monkeypatch) -> None:
    """An output that cannot be written fails at once, with the option and the reason,
    not after the refinement (the input is not even read); Ctrl-C is one line, 130."""
    import physdyn.cli as cli

    not_read = str(tmp_path / "missing.bvh")
    a_file = tmp_path / "a.txt"
    a_file.write_text("x")
    cases = {
        (
            "refine",
            not_read,
            "-o",
            str(tmp_path),
        ): "field '--out': expected a file to write, found a folder",
        ("refine", not_read, "-o", str(a_file / "r.npz")): f"found {a_file} is a file",
        (
            "demo",
            "--out",
            str(a_file),
        ): "field '--out': expected a folder to write into, found a file",
        ("urdf", "--out", str(tmp_path)): "expected a file to write, found a folder",
        # a result under another suffix would be an .npz no reader takes for one
        ("refine", not_read, "-o", str(tmp_path / "r.txt")): "a name ending in .npz",
        ("view", not_read, "-o", str(tmp_path / "v")): "ending in .html for the viewer page, "
        "found no suffix",
        (
            "scene",
            "stairs",
            "--heightmap",
            str(tmp_path / "h.npz"),
            "--png",
            str(tmp_path / "h.jpg"),
        ): "found '.jpg'",
        ("urdf", "--height", "175", "--out", str(tmp_path / "h.urdf")): "in metres: 1.75, not 175",
        ("urdf", "--mass", "nan", "--out", str(tmp_path / "h.urdf")): "mass in [5, 400] kg",
    }
    for argv, said in cases.items():
        assert cli.main(list(argv)) == 2, argv
        err = capsys.readouterr().err
        assert said in err and "Traceback" not in err, err
    assert a_file.read_text() == "x"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]  # nothing written

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_check_outputs", interrupted)
    assert cli.main(["urdf", "--out", str(tmp_path / "h.urdf")]) == 130
    assert capsys.readouterr().err.strip() == "physdyn urdf: interrupted"


def test_cli_refines_a_motion_file_with_missing_frames_on_every_scene(tmp_path, capsys) -> None:
    """NaN frames in a motion file are interpolated and flagged on every `--scene`
    that needs the whole motion (the floating check, `floor`'s shift, `auto`'s fit)."""
    from physdyn import synthetic
    from physdyn.cli import main

    body = physdyn.Humanoid.default()
    m = synthetic.walk(body, n_steps=4, fps=30.0)
    poses, pelvis = m.poses.copy(), m.pelvis.copy()
    poses[10:13] = np.nan
    pelvis[20] = np.nan
    path = replace(m, poses=poses, pelvis=pelvis).save(tmp_path / "gaps.npz")
    gaps = np.zeros(m.n_frames, bool)
    gaps[[10, 11, 12, 20]] = True
    for scene in ("flat", "floor", "auto"):
        out = tmp_path / f"{scene}.npz"
        assert main(["refine", str(path), "--scene", scene, "-o", str(out)]) == 0, scene
        assert "status 16" in capsys.readouterr().out
        r = RefinedMotion.load(out)
        assert np.isfinite(r.q).all()
        np.testing.assert_array_equal((r.status & REFERENCE_FILLED) > 0, gaps)


def test_fill_missing_interpolates_and_keeps_what_is_there() -> None:
    from physdyn.reference import fill_missing

    T = 5
    poses = np.zeros((T, 24, 3))
    poses[:, 0, 1] = np.linspace(0.0, 0.4, T)  # a turn about y
    pelvis = np.c_[np.arange(T, dtype=float), np.ones(T), np.zeros(T)]
    joints = np.repeat(pelvis[:, None], 24, axis=1)
    poses[2], pelvis[2], joints[2] = np.nan, np.nan, np.nan
    m = physdyn.Motion(poses=poses, pelvis=pelvis, fps=10.0, joints=joints)
    f = fill_missing(m)
    np.testing.assert_allclose(f.pelvis[2], [2.0, 1.0, 0.0])
    np.testing.assert_allclose(f.joints[2], np.tile([2.0, 1.0, 0.0], (24, 1)))
    np.testing.assert_allclose(f.poses[2, 0], [0.0, 0.2, 0.0], atol=1e-12)
    np.testing.assert_array_equal(np.delete(f.pelvis, 2, 0), np.delete(pelvis, 2, 0))
    assert fill_missing(f) is f


def test_contact_labels_outside_zero_one_are_refused(tmp_path) -> None:
    """Labels are checked wherever they come from (the API, a .npy, eval's --contacts):
    NaN or 3.0 would have been stored in the result, which then could not be read."""
    from physdyn import synthetic
    from physdyn.cli import main

    m = synthetic.walk(physdyn.Humanoid.default(), n_steps=2, fps=30.0)
    for value in (np.nan, 3.0, -0.5):
        labels = np.full((m.n_frames, 4), 0.5)
        labels[4, 2] = value
        with pytest.raises(InputError, match=r"values in \[0, 1\].*at frame 4, column 2"):
            physdyn.refine(m, contacts=labels, progress=False)
    path = m.save(tmp_path / "m.npz")
    bad = tmp_path / "bad.npy"
    np.save(bad, np.full((m.n_frames, 4), 3.0))
    assert main(["refine", str(path), "--contacts", str(bad), "-o", str(tmp_path / "r.npz")]) == 2
    assert not (tmp_path / "r.npz").exists()
    assert main(["eval", str(path), str(path), "--contacts", str(bad)]) == 2
    good = tmp_path / "good.csv"
    rows = ["left_heel_label,left_toe_label,right_heel_label,right_toe_label"]
    rows += ["1,1,0,0"] * m.n_frames
    good.write_text("\n".join(rows) + "\n")
    assert main(["eval", str(path), str(path), "--contacts", str(good)]) == 0


def test_refine_takes_preset_and_scene_names_and_refuses_other_kinds() -> None:
    from physdyn import synthetic

    m = synthetic.walk(physdyn.Humanoid.default(), n_steps=2, fps=30.0)
    with pytest.warns(physdyn.RefineWarning):  # a flat walk on stairs it walks into
        r = physdyn.refine(m, scene="stairs", config="paper", progress=False)
    assert r.config == Config.paper() and r.scene.name.startswith("stairs")
    cases = (
        ({"motion": "walk.npz"}, "field 'motion': expected a physdyn.Motion (physdyn.formats"),
        ({"motion": m, "scene": 3}, "field 'scene': expected a physdyn.Scene"),
        ({"motion": m, "config": {}}, "field 'config': expected a physdyn.Config, a preset's"),
        (
            {"motion": m, "body": "x"},
            "field 'body': expected a physdyn.Humanoid or None, found a str",
        ),
        ({"motion": m, "config": "fast"}, "preset"),
    )
    for kw, said in cases:
        with pytest.raises(InputError) as err:
            physdyn.refine(progress=False, **kw)
        assert said in str(err.value), str(err.value)


def test_cli_refine_reads_a_track_with_a_gap_when_told_how(tmp_path, capsys) -> None:
    """A PHALP track missing from 5 records inside its span: the reader's default is an
    error that names the fix; `--gaps interpolate` refines through it."""
    import joblib
    from conftest import shared_file

    from physdyn.cli import main
    from physdyn.formats.phalp import load_records

    records = load_records(shared_file("estimator/phalp_walk.pkl"))
    for _, rec in records[20:25]:
        rec["tid"] = []  # nobody in these frames
    gappy = tmp_path / "gappy.pkl"
    joblib.dump(dict(records), gappy)
    out = tmp_path / "r.npz"
    base = ["refine", str(gappy), "--focal", "1500", "-o", str(out)]
    assert main(base) == 2
    err = capsys.readouterr().err
    assert "missing in 5 frames" in err and "--gaps interpolate" in err, err
    assert main([*base, "--gaps", "interpolate"]) == 0
    assert RefinedMotion.load(out).n_frames == 67
    assert main([*base, "--track", "7"]) == 2
    assert "expected track 7, found tracks [1]" in capsys.readouterr().err


def test_cli_warns_of_a_pelvis_faster_than_a_person(tmp_path, capsys) -> None:
    from physdyn import synthetic
    from physdyn.cli import main

    m = synthetic.walk(physdyn.Humanoid.default(), n_steps=2, fps=30.0)
    for name, scale in (("metres", 1.0), ("millimetres", 1000.0)):
        path = replace(m, pelvis=m.pelvis * scale).save(tmp_path / f"{name}.npz")
        assert main(["refine", str(path), "-o", str(tmp_path / "r.npz")]) == 0
        warned = "faster than a person (20 m/s): wrong units" in capsys.readouterr().err
        assert warned == (scale > 1.0), name


def test_cli_eval_row_names_and_one_line_warnings(monkeypatch) -> None:
    import warnings

    import physdyn.cli as cli

    names = cli._row_names(["a/r.npz", "b/r.npz", "x.npz", "x.npz", "y.npz"])
    assert names == ["a/r.npz", "b/r.npz", "x.npz", "x.npz #2", "y"]
    before, shown = warnings.formatwarning, []

    def runner(args):
        shown.append(warnings.formatwarning("a reader's note", UserWarning, "bvh.py", 12))
        return 0

    commands = [(a, n, runner if n == "urdf" else r) for a, n, r in cli._COMMANDS]
    monkeypatch.setattr(cli, "_COMMANDS", commands)
    assert cli.main(["urdf", "--out", "h.urdf"]) == 0
    assert shown == ["warning: a reader's note\n"]  # no file, line or source
    assert warnings.formatwarning is before


def test_refine_warns_when_most_frames_are_reset(tmp_path, capsys) -> None:
    """The API says it too (a RefineWarning), not only the command line, which says it
    once, with its own fixes: a camera-frame track on the y = 0 floor is reset."""
    from conftest import shared_file

    from physdyn.cli import main

    pkl = shared_file("estimator/phalp_walk.pkl")
    track = physdyn.formats.read(pkl, focal=1500)
    with pytest.warns(physdyn.RefineWarning, match=r"100% of the frames of .* were reset"):
        physdyn.refine(track, progress=False)
    assert (
        main(
            [
                "refine",
                str(pkl),
                "--focal",
                "1500",
                "--scene",
                "flat",
                "-o",
                str(tmp_path / "r.npz"),
            ]
        )
        == 0
    )
    err = capsys.readouterr().err
    assert err.count("diverged from the reference") == 1 and "--scene auto" in err


def test_cli_says_what_an_input_does_not_store_and_a_body_upside_down(tmp_path, capsys) -> None:
    """A PHALP track has no frame rate: the default is said. A y-down world (an OpenCV
    frame read as y up) stands the body on its head: said before refining."""
    from conftest import shared_file

    from physdyn import synthetic
    from physdyn.cli import main

    pkl = shared_file("estimator/phalp_walk.pkl")
    assert main(["refine", str(pkl), "--focal", "1500", "-o", str(tmp_path / "r.npz")]) == 0
    assert "frame rate: 30 fps, the default: the input does not store it" in capsys.readouterr().out
    m = synthetic.walk(physdyn.Humanoid.default(), n_steps=2, fps=30.0)
    flip = np.diag([1.0, -1.0, -1.0, 1.0])  # turned by 180 deg about x
    from physdyn.frontend import transform_motion

    down = transform_motion(m, flip).save(tmp_path / "down.npz")
    assert main(["refine", str(down), "-o", str(tmp_path / "d.npz")]) == 0
    err = capsys.readouterr().err
    assert "stands upside down (the head" in err, err
    assert main(["refine", str(m.save(tmp_path / "up.npz")), "-o", str(tmp_path / "u.npz")]) == 0
    assert "upside down" not in capsys.readouterr().err
    assert main(["eval", str(tmp_path / "u.npz"), str(tmp_path / "up.npz"), "--scene", "auto"]) == 2
    assert "scored on the scene it was refined on" in capsys.readouterr().err
    both = ["eval", str(tmp_path / "u.npz"), str(tmp_path / "up.npz"), "--json", "--markdown"]
    assert main(both) == 2  # argparse: one output format
    assert "not allowed with argument --json" in capsys.readouterr().err


def test_cli_movicam_extrinsics_in_the_other_world(tmp_path, capsys) -> None:
    """A MoviCam folder's extrinsics read in the wrong world: identity extrinsics on a
    y-down track stand the body on its head (the warning names ``--world opencv``, which
    stands it up); extrinsics that do turn it up but keep the camera at the floor sink the
    feet a metre under y = 0, said before all frames are reset."""
    import shutil

    from conftest import shared_file

    from physdyn.cli import main

    pkl = shared_file("estimator/phalp_walk.pkl")
    n = physdyn.formats.read(pkl, focal=1500).n_frames
    for name, extrinsic in (("eye", np.eye(4)), ("turned", np.diag([1.0, -1.0, -1.0, 1.0]))):
        (tmp_path / name).mkdir()
        np.save(tmp_path / name / "cam_ext.npy", np.tile(extrinsic, (n, 1, 1)))
        shutil.copy(pkl, tmp_path / name / "track.pkl")

    def refine(*argv: str) -> str:
        out = str(tmp_path / "r.npz")
        assert main(["refine", *argv, "--focal", "1500", "--scene", "flat", "-o", out]) == 0
        return capsys.readouterr().err

    err = refine(str(tmp_path / "eye"))
    assert "stands upside down" in err and "try --world opencv" in err, err
    err = refine(str(tmp_path / "eye"), "--world", "opencv")
    assert "upside down" not in err
    assert "below the scene's surface" in err  # upright now, and a camera at y = 0
    err = refine(str(tmp_path / "turned"))
    assert "upside down" not in err
    depth = int(err.split("stand ")[1].split(" mm below the scene's surface")[0])
    assert 900 < depth < 1300, err  # the camera's height above the walker's feet
    assert "--scene floor" in err
    # --world is for camera-frame input only
    bvh = shared_file("motion/cmu_131_01_walk.bvh")
    assert main(["refine", str(bvh), "--world", "y_up", "-o", str(tmp_path / "b.npz")]) == 2
    assert "expected an option of the bvh reader" in capsys.readouterr().err


def test_cli_help_states_every_default(capsys) -> None:
    """Each option with a default says it in --help, once."""
    from physdyn.cli import main

    def help_of(command: str) -> str:
        assert main([command, "--help"]) == 0
        return " ".join(capsys.readouterr().out.split())

    for command in ("refine", "eval", "view", "scene", "bench", "demo", "urdf"):
        text = help_of(command)
        assert "default" in text and "(3000) (default" not in text, text
    assert "--frames FRAMES frames per run (default: 3000)" in help_of("bench")
    assert "--max-fps MAX_FPS highest displayed frame rate (default: 30.0)" in help_of("view")


def test_cli_refines_a_real_track_at_the_videos_diagonal_without_a_focal(tmp_path, capsys):
    """Given no ``--focal``, a PHALP track is read at the video's diagonal in pixels, and
    says so: the real walk then refines on every frame, where the stored convention's
    37500 px lens reset 40 % of them (its depth noise magnified 25 times)."""
    from conftest import shared_file

    from physdyn.cli import main
    from physdyn.qp import QPStatus

    pkl = str(shared_file("estimator/phalp_walk.pkl"))
    statuses = {}
    for focal in ([], ["--focal", "phalp"]):
        out = tmp_path / f"w{len(focal)}.npz"
        assert main(["refine", pkl, *focal, "-o", str(out)]) == 0
        said = capsys.readouterr()
        assert ("focal: 2203 px, the diagonal of the 1920 x 1080 video" in said.out) == (not focal)
        if focal:  # the warnings name the focal length, not only the scene
            assert "or depths read at a wrong focal length: --focal PX" in said.err
            assert "the stored phalp convention, a telephoto" in said.err
        statuses[bool(focal)] = RefinedMotion.load(out).status & 15
    assert np.all(statuses[False] == QPStatus.SOLVED)
    assert np.mean(statuses[True] != QPStatus.SOLVED) > 0.3  # measured 40 %


def test_cli_focal_by_name_and_labels_checked_before_work(tmp_path, capsys) -> None:
    """``--focal 4dhumans`` is a convention, not a number that fails to parse; a label file
    of another length is refused before anything is done with the track."""
    from conftest import shared_file

    from physdyn.cli import main

    pkl = shared_file("estimator/phalp_walk.pkl")
    out = str(tmp_path / "r.npz")
    assert main(["refine", str(pkl), "--focal", "4dhumans", "--scene", "floor", "-o", out]) == 0
    capsys.readouterr()
    assert main(["refine", str(pkl), "--focal", "pixels", "-o", out]) == 2
    said = capsys.readouterr().err
    assert "expected 'diagonal', 'phalp', '4dhumans' or a focal length [px]" in said
    labels = shared_file("estimator/phalp_stair_up_labels.csv")
    assert main(["refine", str(pkl), "--focal", "1500", "--contacts", str(labels), "-o", out]) == 2
    said = capsys.readouterr()
    assert "expected an array of shape (67, 4)" in said.err and "found (116, 4)" in said.err
    assert "smoothed" not in said.out and "floor fitted" not in said.out


def test_cli_eval_reads_a_phalp_track_at_the_focal_length_given(tmp_path, capsys) -> None:
    """A PHALP track as ``eval``'s ground truth is read with ``--focal``, as refine read
    it: scored against its own refinement, its world error is then the refinement's."""
    import json

    from conftest import shared_file

    from physdyn.cli import main

    pkl = str(shared_file("estimator/phalp_walk.pkl"))
    out = str(tmp_path / "w.npz")
    assert main(["refine", pkl, "--focal", "1500", "--scene", "flat", "-o", out]) == 0
    capsys.readouterr()
    scores = {}
    for focal in ("phalp", "diagonal", "1500"):
        assert main(["eval", out, pkl, "--json", "--focal", focal]) == 0
        scores[focal] = json.loads(capsys.readouterr().out)["w"]["W-MPJPE"]
    # The stored convention's 37500 px lens magnifies the depth noise 25 times; the
    # diagonal's 2203 px is near the camera's 1500 (W-MPJPE fits a scale).
    assert scores["1500"] < 0.5 * scores["phalp"], scores  # measured 160 against 589 mm
    assert scores["diagonal"] < 1.1 * scores["1500"], scores  # measured 161


def test_cli_refine_times_a_key_frame_camera_trajectory(tmp_path, capsys) -> None:
    """A TUM trajectory with fewer poses than the track's frames (key frames, absolute
    timestamps) is resampled at the frames given ``--camera-start``, and a DROID-SLAM
    reconstruction folder by its frame indices: each refinement equals the one on the
    same camera given pose by pose (it moves at constant speed)."""
    from conftest import shared_file

    from physdyn.cli import main
    from physdyn.formats.trajectory import write_tum

    pkl = shared_file("estimator/phalp_walk.pkl")
    n, fps, t0 = 67, 30.0, 1305031102.175304
    c2w = np.tile(np.eye(4), (n, 1, 1))
    c2w[:, 0, 3] = 0.5 * np.arange(n) / fps  # a camera panning sideways at 0.5 m/s
    every = write_tum(tmp_path / "all.txt", t0 + np.arange(n) / fps, c2w)
    keys = np.arange(0, n, 6)  # 0 ... 66: the last frame is a key frame
    kf = write_tum(tmp_path / "kf.txt", t0 + keys / fps, c2w[keys])

    def refine(camera: Path, *argv: str) -> int:
        base = ["refine", str(pkl), "--focal", "1500", "--scene", "auto", "--camera", str(camera)]
        return main([*base, *argv, "-o", str(tmp_path / f"{Path(camera).stem}.npz")])

    assert refine(every) == 0
    assert refine(kf) == 2
    err = capsys.readouterr().err
    assert "kf.txt: field 'timestamps'" in err and "--camera-start" in err, err
    with pytest.warns(UserWarning, match="12 poses for 67 frames"):
        assert refine(kf, "--camera-start", str(t0)) == 0
    a, b = (RefinedMotion.load(tmp_path / f"{s}.npz") for s in ("all", "kf"))
    np.testing.assert_allclose(b.q, a.q, atol=1e-6)
    # The same key frames as a DROID-SLAM reconstruction folder (world-to-camera poses,
    # frame indices): no --camera-start to give.
    droid = tmp_path / "droid"
    droid.mkdir()
    w2c = np.linalg.inv(c2w[keys])
    quat = Rotation.from_matrix(w2c[:, :3, :3]).as_quat()
    np.save(droid / "poses.npy", np.concatenate([w2c[:, :3, 3], quat], axis=1))
    np.save(droid / "tstamps.npy", keys.astype(float))
    with pytest.warns(UserWarning, match="12 poses for 67 frames"):
        assert refine(droid) == 0
    np.testing.assert_allclose(RefinedMotion.load(tmp_path / "droid.npz").q, a.q, atol=1e-6)
    # DROID-SLAM run with --stride 3 numbers its frames 0, 2, ... 22: --camera-stride 3.
    strided = tmp_path / "strided"
    strided.mkdir()
    np.save(strided / "poses.npy", np.load(droid / "poses.npy"))
    np.save(strided / "tstamps.npy", keys / 3.0)
    with pytest.warns(UserWarning, match="12 poses for 67 frames"):
        assert refine(strided, "--camera-stride", "3") == 0
    np.testing.assert_allclose(RefinedMotion.load(tmp_path / "strided.npz").q, a.q, atol=1e-6)
    out = str(tmp_path / "x.npz")
    assert main(["refine", str(pkl), "--camera-stride", "3", "-o", out]) == 2
    assert "--camera-stride: field 'camera_stride'" in capsys.readouterr().err
    # --camera-start times a --camera only
    assert main(["refine", str(pkl), "--camera-start", "0", "-o", out]) == 2
    assert "no --camera" in capsys.readouterr().err


def test_cli_refuses_corrupt_values_and_stray_options_before_any_output(tmp_path, capsys):
    """Exit 2 with one line naming the file and field, and no output file, for: a pelvis
    or a joint angle of 1e300 in one frame, a scene option without a mesh scene, an empty
    output path; a motion that is mostly gaps is refined with a warning."""
    from physdyn import synthetic
    from physdyn.cli import main

    short_walk = synthetic.walk(physdyn.Humanoid.default(), n_steps=2, fps=30.0)
    out = tmp_path / "r.npz"
    cases = []
    data = dict(np.load(short_walk.save(tmp_path / "walk.npz")))
    for field in ("pelvis", "poses"):
        arr = data[field].copy()
        arr[5].flat[0] = 1e300  # a corrupt value the Motion constructor would refuse
        np.savez(tmp_path / f"{field}.npz", **{**data, field: arr})
        cases.append((tmp_path / f"{field}.npz", field))
    for path, field in cases:
        assert main(["refine", str(path), "-o", str(out)]) == 2
        err = capsys.readouterr().err
        assert f"{path}: field '{field}'" in err and "1e+300 at frame 5" in err, err
        assert len(err.strip().splitlines()) == 1 and not out.exists()
    walk = short_walk.save(tmp_path / "walk.npz")
    assert main(["refine", str(walk), "--up", "z", "-o", str(out)]) == 2
    assert "expected a mesh --scene file" in capsys.readouterr().err and not out.exists()
    assert main(["refine", str(walk), "-o", ""]) == 2
    assert "expected a file path, found ''" in capsys.readouterr().err
    pelvis = short_walk.pelvis.copy()
    pelvis[1:-1] = np.nan  # every frame but the first and last lost
    gappy = replace(short_walk, pelvis=pelvis).save(tmp_path / "gappy.npz")
    assert main(["refine", str(gappy), "-o", str(out)]) == 0
    assert f"frames of {gappy} are missing" in capsys.readouterr().err and out.exists()


def test_cli_eval_names_the_result_file_whose_arrays_are_broken(tmp_path, capsys):
    from physdyn import synthetic
    from physdyn.cli import main

    short_walk = synthetic.walk(physdyn.Humanoid.default(), n_steps=2, fps=30.0)
    r = physdyn.refine(short_walk, progress=False)
    gt = short_walk.save(tmp_path / "gt.npz")
    good = r.save(tmp_path / "r.npz")
    data = dict(np.load(good))
    T = r.n_frames
    for name, edit, said in (
        ("q", {"q": np.full_like(data["q"], np.nan)}, "field 'q': expected finite values"),
        ("forces", {"contact_forces": data["contact_forces"][:5]}, f"shape ({T}, 4, 3)"),
        ("rest", {"body_rest_joints": np.zeros((24, 3))}, "bones longer than 1 mm"),
    ):
        bad = tmp_path / f"{name}.npz"
        np.savez(bad, **{**data, **edit})
        assert main(["eval", str(bad), str(gt), "--physics"]) == 2
        err = capsys.readouterr().err
        assert f"error: {bad}: " in err and said in err, err


def test_cli_warns_when_the_body_ends_inside_the_scene(tmp_path, capsys) -> None:
    """A walk straight through a wall: the QP cannot stop a reference that walks on, and
    the command says so (before, every frame was 'solved' without a word)."""
    import trimesh

    from physdyn import synthetic
    from physdyn.cli import main

    walk = synthetic.walk(physdyn.Humanoid.default(), n_steps=4, fps=30.0)
    x, _, z = walk.pelvis[len(walk.pelvis) // 2]
    floor = trimesh.creation.box(bounds=[[-3.0, -0.1, -3.0], [3.0, 0.0, 6.0]])
    wall = trimesh.creation.box(bounds=[[x - 2, 0.0, z - 0.1], [x + 2, 2.5, z + 0.1]])
    mesh = tmp_path / "wall.obj"
    trimesh.util.concatenate([floor, wall]).export(mesh)
    path = walk.save(tmp_path / "walk.npz")
    assert main(["refine", str(path), "--scene", str(mesh), "-o", str(tmp_path / "r.npz")]) == 0
    err = capsys.readouterr().err
    assert "the body ends inside the scene, deepest" in err, err
    assert main(["refine", str(path), "-o", str(tmp_path / "flat.npz")]) == 0
    assert "ends inside" not in capsys.readouterr().err  # the same walk on the floor alone


def test_cli_says_what_a_mesh_scene_s_size_and_place_suggest(tmp_path, capsys) -> None:
    """The feet stand off a mesh scene: a z-up file given as y up stands taller than
    it is wide; a mesh placed elsewhere lies beside the path."""
    import trimesh

    from physdyn import synthetic
    from physdyn.cli import main

    walk = synthetic.walk(physdyn.Humanoid.default(), n_steps=2, fps=30.0)
    path = walk.save(tmp_path / "walk.npz")
    floor = trimesh.creation.box(bounds=[[-3.0, -3.0, -0.1], [3.0, 6.0, 0.0]])  # z up
    far = trimesh.creation.box(bounds=[[100.0, -0.1, 100.0], [106.0, 0.0, 109.0]])
    for name, mesh, said in (
        ("zup", floor, "a z-up file? (--up z)"),
        ("far", far, "are outside the mesh (x 100.0 to 106.0, z 100.0 to 109.0 m)"),
    ):
        mesh.export(tmp_path / f"{name}.obj")
        out = str(tmp_path / f"{name}.npz")
        assert main(["refine", str(path), "--scene", str(tmp_path / f"{name}.obj"), "-o", out]) == 0
        err = capsys.readouterr().err
        assert said in err, err


def test_refine_warns_when_the_feet_do_not_carry_the_body() -> None:
    """A walk 1 m above the floor: the root residual holds it up, and refine says so (as
    the command line does), naming the motion."""
    from physdyn import synthetic

    body = physdyn.Humanoid.default()
    walk = synthetic.walk(body, n_steps=2, fps=30.0)
    lifted = replace(walk, pelvis=walk.pelvis + [0.0, 1.0, 0.0], source="lifted walk")
    with pytest.warns(physdyn.refinement.RefineWarning, match=r"lifted walk carry \d+%"):
        physdyn.refine(lifted, body=body, progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error", physdyn.refinement.RefineWarning)
        physdyn.refine(walk, body=body, progress=False)  # on the floor: no warning


def test_a_staircase_on_a_slab_refines_as_the_same_stairs_on_a_floor() -> None:
    """A mesh-only scene (stairs standing on a slab, no analytic floor) is refined as the
    same geometry with a floor: its ground is the slab's top, not the slab's underside
    10 cm lower (which had made the stairs' bottoms read as overhangs and the whole slab
    as a top for the swing feet to clear: root residual 424 N, feet 0.80 of the body
    weight, against 260 N and 1.01)."""
    import trimesh

    from physdyn import synthetic
    from physdyn.scene import Scene

    body = physdyn.Humanoid.from_height(1.75, mass=72.0)
    stairs = Scene.stairs(origin=(0.0, 0.0, 1.0))
    est = synthetic.corrupt(synthetic.walk(body, n_steps=6, scene=stairs), seed=0, body=body)
    est = est.slice(0, 150)
    slab = trimesh.creation.box(bounds=[[-3.0, -0.1, -3.0], [3.0, 0.0, 8.0]])
    mesh = trimesh.util.concatenate([slab, stairs.meshes[0].mesh])
    on_slab = Scene.from_triangles(mesh.vertices, mesh.faces)
    assert on_slab.ground_height == pytest.approx(0.0, abs=1e-9) and not on_slab.has_overhangs
    rows = {}
    for name, scene in (("floor", stairs), ("slab", on_slab)):
        phys = physdyn.refine(est, body=body, scene=scene, progress=False).physics(scene)
        rows[name] = (phys["root_force_mean"], phys["weight_share_mean"])
    (root_floor, share_floor), (root_slab, share_slab) = rows["floor"], rows["slab"]
    assert share_slab > 0.9 and abs(share_slab - share_floor) < 0.05, rows
    assert root_slab < 1.2 * root_floor, rows
