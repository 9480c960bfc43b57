"""The humanoid: skeleton scaling, masses, inertias, URDF, pose conversion."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

import physdyn
from physdyn.body import Humanoid, box_inertia, capsule_inertia
from physdyn.errors import InputError
from physdyn.skeleton import JOINT_NAMES, PARENTS, Skeleton
from physdyn.urdf import EULER_SEQ


def test_model_dimensions_and_frames() -> None:
    body = Humanoid.default()
    assert (body.model.nq, body.model.nv) == (99, 75)
    for name in body.point_names:
        assert body.model.existFrame(name)
    assert len(body.point_names) == 28
    np.testing.assert_allclose(body.model.gravity.linear, [0.0, -9.81, 0.0])


@pytest.mark.parametrize("gender", ["neutral", "male", "female"])
def test_total_mass_is_subject_mass(gender: str) -> None:
    body = Humanoid.from_height(1.82, mass=81.3, gender=gender)
    assert body.total_mass == pytest.approx(81.3, abs=1e-9)
    data = body.model.createData()
    assert pin.computeTotalMass(body.model, data) == pytest.approx(81.3, abs=1e-9)


def test_de_leva_fractions() -> None:
    male = Humanoid.default(mass=100.0, gender="male")
    seg = {s.name: s.mass for s in male.segments}
    assert seg["left_hip"] == pytest.approx(14.16, rel=1e-3)  # thigh
    assert seg["left_knee"] == pytest.approx(4.33, rel=1e-3)  # shank
    assert seg["left_shoulder"] == pytest.approx(2.71, rel=1e-3)  # upper arm
    assert seg["neck"] + seg["head"] == pytest.approx(6.94, rel=1e-3)
    trunk = sum(
        seg[n] for n in ("pelvis", "spine1", "spine2", "spine3", "left_collar", "right_collar")
    )
    assert trunk == pytest.approx(43.46, rel=1e-3)
    female = {s.name: s.mass for s in Humanoid.default(mass=100.0, gender="female").segments}
    assert female["left_hip"] == pytest.approx(14.78, rel=1e-3)


def test_rest_centre_of_mass_height() -> None:
    for height in (1.55, 1.70, 1.95):
        body = Humanoid.from_height(height)
        data = body.model.createData()
        com = pin.centerOfMass(body.model, data, body.rest_q(floor=0.0))
        assert 0.53 <= com[1] / body.height <= 0.58
        # The soles touch the floor in the rest pose.
        feet = body.point_positions(body.rest_q(floor=0.0))[-4:]
        np.testing.assert_allclose(feet[:, 1], 0.0, atol=1e-3)


def test_scaling_lengths_and_masses() -> None:
    small, tall = Humanoid.from_height(1.60, 60.0), Humanoid.from_height(1.92, 60.0)
    assert tall.height == pytest.approx(1.92)
    ratio = tall.skeleton.bone_lengths()[1:] / small.skeleton.bone_lengths()[1:]
    np.testing.assert_allclose(ratio, 1.92 / 1.60)
    heavy = Humanoid.from_height(1.60, 90.0)
    for a, b in zip(small.segments, heavy.segments, strict=True):
        assert b.mass / a.mass == pytest.approx(1.5)
        np.testing.assert_allclose(b.inertia, 1.5 * a.inertia, rtol=1e-12, atol=1e-15)
    # Inertia of a uniformly scaled solid grows as mass * length^2.
    big = Humanoid.from_height(1.92, 60.0)
    for a, b in zip(small.segments, big.segments, strict=True):
        np.testing.assert_allclose(b.inertia, (1.92 / 1.60) ** 2 * a.inertia, rtol=1e-9, atol=1e-15)


def test_inertias_are_physical() -> None:
    for seg in Humanoid.default().segments:
        ev = np.linalg.eigvalsh(seg.inertia)
        assert np.all(ev > 0)
        # Triangle inequality of principal moments holds for every real solid.
        assert ev[0] + ev[1] >= ev[2] - 1e-12
        assert not np.allclose(seg.inertia, 0.1 * np.eye(3))


def test_capsule_and_box_inertia_hand_cases() -> None:
    # A capsule of zero length is a solid sphere: 2/5 m r^2.
    np.testing.assert_allclose(
        capsule_inertia(2.0, np.zeros(3), np.zeros(3), 0.1),
        0.4 * 2.0 * 0.01 * np.eye(3),
        rtol=1e-12,
    )
    # A very thin capsule approaches a rod: m L^2 / 12 about the perpendicular axes.
    rod = capsule_inertia(3.0, np.zeros(3), np.array([0.0, 0.0, 1.0]), 1e-6)
    assert rod[0, 0] == pytest.approx(3.0 / 12.0, rel=1e-4)
    np.testing.assert_allclose(
        box_inertia(12.0, np.array([1.0, 2.0, 3.0])), np.diag([13.0, 10.0, 5.0])
    )


def test_from_joints_recovers_bone_lengths() -> None:
    sk = Skeleton.from_height(1.80)
    rng = np.random.default_rng(0)
    joints = sk.rest_joints[None] + rng.normal(0, 0.002, (50, 24, 3))
    fitted = Skeleton.from_joints(joints)
    lengths, true = fitted.bone_lengths(), sk.bone_lengths()
    # Median over frames; left/right averaged (the neutral skeleton is nearly symmetric).
    np.testing.assert_allclose(lengths[1:], true[1:], atol=0.006)
    assert fitted.height == pytest.approx(1.80, abs=0.01)
    body = Humanoid.from_joints(joints, mass=75.0)
    assert body.total_mass == pytest.approx(75.0)
    left = [i for i, n in enumerate(JOINT_NAMES) if n.startswith("left_")]
    for i in left:
        j = JOINT_NAMES.index("right_" + JOINT_NAMES[i][5:])
        assert lengths[i] == pytest.approx(lengths[j])


def test_skeleton_tree_matches_shared_data() -> None:
    assert PARENTS[0] == -1 and all(PARENTS[i] < i for i in range(1, 24))
    assert JOINT_NAMES[7] == "left_ankle" and JOINT_NAMES[23] == "right_hand"


def test_smpl_round_trip_on_aistpp(aistpp: dict[str, np.ndarray]) -> None:
    body = Humanoid.default()
    poses, transl = aistpp["poses"], aistpp["transl"]
    q = body.q_from_smpl(poses, transl=transl)
    assert q.shape == (720, 99)
    back, pelvis = body.smpl_from_q(q)
    np.testing.assert_allclose(pelvis, transl + body.pelvis_rest, atol=1e-12)
    # Compare as rotations: exact up to floating point (1e-9 rad).
    r0 = Rotation.from_rotvec(poses.reshape(-1, 3))
    r1 = Rotation.from_rotvec(back.reshape(-1, 3))
    assert np.max((r0.inv() * r1).magnitude()) < 1e-9
    small = np.linalg.norm(poses, axis=-1) < np.pi - 1e-6
    np.testing.assert_allclose(back[small], poses[small], atol=1e-9)
    # Rotation matrices are accepted too.
    mats = r0.as_matrix().reshape(720, 24, 3, 3)
    np.testing.assert_allclose(body.q_from_smpl(mats, transl=transl), q, atol=1e-12)


def test_single_frame_conversion() -> None:
    body = Humanoid.default()
    poses = np.random.default_rng(1).normal(0, 0.3, (24, 3))
    q = body.q_from_smpl(poses, pelvis=np.array([0.1, 0.9, -0.2]))
    assert q.shape == (99,)
    p, r = body.smpl_from_q(q)
    np.testing.assert_allclose(p, poses, atol=1e-12)
    np.testing.assert_allclose(r, [0.1, 0.9, -0.2])
    assert body.joint_positions(q).shape == (24, 3)


def test_forward_kinematics_matches_smpl_chain() -> None:
    """Joint positions from q equal the SMPL kinematic chain computed by hand."""
    body = Humanoid.from_height(1.75)
    rng = np.random.default_rng(2)
    poses = rng.normal(0, 0.4, (24, 3))
    pelvis = np.array([0.3, 1.0, 0.2])
    R = Rotation.from_rotvec(poses).as_matrix()
    off = body.skeleton.offsets
    glob, pos = [R[0]], [pelvis]
    for i in range(1, 24):
        glob.append(glob[PARENTS[i]] @ R[i])
        pos.append(pos[PARENTS[i]] + glob[PARENTS[i]] @ off[i])
    np.testing.assert_allclose(
        body.joint_positions(body.q_from_smpl(poses, pelvis)), pos, atol=1e-12
    )


def test_velocities_are_lie_differences() -> None:
    body = Humanoid.default()
    rng = np.random.default_rng(3)
    q0 = body.q_from_smpl(rng.normal(0, 0.3, (24, 3)), np.zeros(3))
    v_true = rng.normal(0, 1.0, 75)
    q1 = pin.integrate(body.model, q0, v_true / 60.0)
    v = body.velocities(np.stack([q0, q1]), fps=60.0)
    np.testing.assert_allclose(v[1], v_true, atol=1e-9)
    np.testing.assert_allclose(v[0], v[1])


def test_urdf_and_spherical_models_agree(tmp_path) -> None:
    """Same joint positions, kinetic and potential energy at matched configurations."""
    body = Humanoid.from_height(1.78, 74.0)
    path = body.write_urdf(tmp_path / "h.urdf")
    urdf = physdyn.dynamics.load_urdf(path)
    assert urdf.nv == 75 and urdf.nq == 7 + 69
    ds, du = body.model.createData(), urdf.createData()
    rng = np.random.default_rng(4)
    for _ in range(5):
        euler = rng.uniform(-1.2, 1.2, (23, 3))
        rates = rng.normal(0, 2.0, (23, 3))
        root = np.concatenate([rng.normal(0, 1, 3), Rotation.random(random_state=rng).as_quat()])
        root_v = rng.normal(0, 1, 6)
        qs, vs = np.concatenate([root, np.zeros(92)]), np.concatenate([root_v, np.zeros(69)])
        qu, vu = np.concatenate([root, np.zeros(69)]), np.concatenate([root_v, np.zeros(69)])
        for i in range(1, 24):
            a, b, c = euler[i - 1]
            qs[body.q_slices[i]] = Rotation.from_euler(EULER_SEQ, euler[i - 1]).as_quat()
            # Child-frame angular velocity of the chain Rx(a) Ry(b) Rz(c).
            Ry, Rz = (
                Rotation.from_euler("y", b).as_matrix(),
                Rotation.from_euler("z", c).as_matrix(),
            )
            ad, bd, cd = rates[i - 1]
            w = Rz.T @ Ry.T @ [ad, 0, 0] + Rz.T @ [0, bd, 0] + [0, 0, cd]
            vs[body.v_slices[i]] = w
            for axis, val, rate in zip("xyz", (a, b, c), (ad, bd, cd), strict=True):
                jm = urdf.joints[urdf.getJointId(f"{JOINT_NAMES[i]}_{axis}")]
                qu[jm.idx_q], vu[jm.idx_v] = val, rate
        pin.framesForwardKinematics(body.model, ds, qs)
        pin.framesForwardKinematics(urdf, du, qu)
        for name in body.point_names:
            np.testing.assert_allclose(
                ds.oMf[body.model.getFrameId(name)].translation,
                du.oMf[urdf.getFrameId(name)].translation,
                atol=1e-12,
            )
        ke_s = pin.computeKineticEnergy(body.model, ds, qs, vs)
        ke_u = pin.computeKineticEnergy(urdf, du, qu, vu)
        assert ke_s == pytest.approx(ke_u, rel=1e-10)
        pe_s = pin.computePotentialEnergy(body.model, ds, qs)
        pe_u = pin.computePotentialEnergy(urdf, du, qu)
        assert pe_s == pytest.approx(pe_u, rel=1e-10, abs=1e-9)


def test_urdf_matches_pybullet(tmp_path) -> None:
    """PyBullet and Pinocchio read the URDF the same: M and gravity to 1e-6, total mass."""
    pb = pytest.importorskip("pybullet", reason="pybullet is in the [test] extra")
    body = Humanoid.from_height(1.66, 63.0, gender="female")
    path = str(body.write_urdf(tmp_path / "h.urdf"))
    model = physdyn.dynamics.load_urdf(path, free_flyer=False)
    data = model.createData()
    cid = pb.connect(pb.DIRECT)
    try:
        flags = pb.URDF_USE_INERTIA_FROM_FILE
        floating = pb.loadURDF(path, useFixedBase=False, flags=flags, physicsClientId=cid)
        n = pb.getNumJoints(floating, physicsClientId=cid)
        mass = sum(pb.getDynamicsInfo(floating, i, physicsClientId=cid)[0] for i in range(-1, n))
        assert mass == pytest.approx(63.0, abs=1e-6)
        assert pin.computeTotalMass(physdyn.dynamics.load_urdf(path)) == pytest.approx(
            63.0, abs=1e-9
        )
        rid = pb.loadURDF(path, useFixedBase=True, flags=flags, physicsClientId=cid)
        pb.setGravity(0, -9.81, 0, physicsClientId=cid)
        info = [pb.getJointInfo(rid, i, physicsClientId=cid) for i in range(n)]
        rev = [i for i in range(n) if info[i][2] == pb.JOINT_REVOLUTE]
        assert len(rev) == 69
        idx = [model.joints[model.getJointId(info[i][1].decode())].idx_v for i in rev]
        rng = np.random.default_rng(5)
        for _ in range(5):
            qa = rng.uniform(-1.5, 1.5, 69)
            q = np.zeros(model.nq)
            q[idx] = qa
            M_pb = np.array(pb.calculateMassMatrix(rid, qa.tolist(), physicsClientId=cid))
            M = pin.crba(model, data, q)
            M = np.triu(M) + np.triu(M, 1).T
            np.testing.assert_allclose(M_pb, M[np.ix_(idx, idx)], atol=1e-6)
            zeros = [0.0] * 69
            g_pb = pb.calculateInverseDynamics(rid, qa.tolist(), zeros, zeros, physicsClientId=cid)
            g = pin.computeGeneralizedGravity(model, data, q)
            np.testing.assert_allclose(g_pb, g[idx], atol=1e-6)
    finally:
        pb.disconnect(cid)


def test_shipped_urdf_is_current(tmp_path) -> None:
    """urdf/physdyn_humanoid.urdf is the default body (regenerate with `physdyn urdf`)."""
    from pathlib import Path

    shipped = Path(__file__).resolve().parents[1] / "urdf" / "physdyn_humanoid.urdf"
    fresh = Humanoid.default().write_urdf(tmp_path / "h.urdf")
    assert shipped.read_text() == fresh.read_text()


def test_cli_urdf(tmp_path) -> None:
    from physdyn.cli import main

    out = tmp_path / "tall.urdf"
    assert main(["urdf", "--height", "1.9", "--mass", "80", "--out", str(out)]) == 0
    model = physdyn.dynamics.load_urdf(out)
    assert pin.computeTotalMass(model) == pytest.approx(80.0)
    assert main(["urdf", "--height", "-1", "--out", str(tmp_path / "bad.urdf")]) == 2
    assert not (tmp_path / "bad.urdf").exists()


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: Humanoid.from_height(0.0), "height"),
        (lambda: Humanoid.from_height(float("nan")), "height"),
        (lambda: Humanoid.from_height(1.7, mass=-3), "mass"),
        (lambda: Humanoid.default(gender="other"), "gender"),  # type: ignore[arg-type]
        (lambda: Humanoid.from_joints(np.zeros((5, 23, 3))), "joints"),
        (lambda: Humanoid.default().q_from_smpl(np.zeros((4, 24, 3)), np.zeros((3, 3))), "pelvis"),
        (
            lambda: Humanoid.default().q_from_smpl(np.full((2, 24, 3), np.nan), np.zeros((2, 3))),
            "poses",
        ),
        (lambda: Humanoid.default().smpl_from_q(np.zeros((2, 98))), "q"),
        (lambda: Humanoid.default().skeleton.index("left_pinky"), "joint name"),
    ],
)
def test_bad_input_is_one_clear_error(call, field: str) -> None:
    with pytest.raises(InputError) as err:
        call()
    assert err.value.field == field
    assert "expected" in str(err.value) and "found" in str(err.value)


def test_point_positions_match_pinocchio() -> None:
    """The vectorised forward kinematics against Pinocchio's, on random poses."""
    body = Humanoid.from_height(1.62, gender="female")
    model, data = body.model, body.model.createData()
    pin.seed(3)
    lo, hi = -np.ones(model.nq), np.ones(model.nq)
    q = np.stack([pin.randomConfiguration(model, lo, hi) for _ in range(20)])
    frames = [model.getFrameId(n) for n in body.point_names]
    expected = np.empty((len(q), len(frames), 3))
    for t, qt in enumerate(q):
        pin.forwardKinematics(model, data, qt)
        for k, f in enumerate(frames):
            expected[t, k] = pin.updateFramePlacement(model, data, f).translation
    np.testing.assert_allclose(body.point_positions(q), expected, atol=1e-12)
    np.testing.assert_allclose(body.point_positions(q[7]), expected[7], atol=1e-12)
    # The legs-only kinematics of the sole points.
    np.testing.assert_allclose(body.foot_positions(q), expected[:, 24:], atol=1e-12)
    np.testing.assert_allclose(body.foot_positions(q[7]), expected[7, 24:], atol=1e-12)
    assert len(body._foot_chain) == 9  # the root and 4 joints per leg
