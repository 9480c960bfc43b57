"""The one-pass dynamics: checked against Pinocchio's own per-frame calls and finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from physdyn.body import Humanoid
from physdyn.dynamics import Dynamics, human_urdf_path, load_urdf
from physdyn.errors import InputError


def _random_state(model: pin.Model, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    lo, hi = -np.ones(model.nq), np.ones(model.nq)
    lo[np.isinf(model.lowerPositionLimit)], hi[np.isinf(model.upperPositionLimit)] = -1, 1
    q = pin.randomConfiguration(
        model, np.maximum(model.lowerPositionLimit, lo), np.minimum(model.upperPositionLimit, hi)
    )
    return q, rng.normal(0, 1.5, model.nv)


def _check_against_pinocchio(dyn: Dynamics, q: np.ndarray, v: np.ndarray) -> None:
    model, data = dyn.model, dyn.model.createData()
    s = dyn.compute(q, v)
    M = pin.crba(model, data, q)
    np.testing.assert_allclose(s.M, np.triu(M) + np.triu(M, 1).T, atol=1e-12)
    np.testing.assert_allclose(s.M, s.M.T, atol=0)
    np.testing.assert_allclose(s.h, pin.rnea(model, data, q, v, np.zeros(model.nv)), atol=1e-9)
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for k, name in enumerate(dyn.names):
        f = model.getFrameId(name)
        J = pin.getFrameJacobian(model, data, f, lwa)[:3]
        a = pin.getFrameClassicalAcceleration(model, data, f, lwa).linear
        vel = pin.getFrameVelocity(model, data, f, lwa).linear
        np.testing.assert_allclose(s.jacobians[k], J, atol=1e-10, err_msg=name)
        np.testing.assert_allclose(s.drifts[k], a, atol=1e-9, err_msg=name)
        np.testing.assert_allclose(s.positions[k], data.oMf[f].translation, atol=1e-12)
        np.testing.assert_allclose(s.velocities[k], vel, atol=1e-10)
        np.testing.assert_allclose(s.jacobian(name), s.jacobians[k])
        np.testing.assert_allclose(s.drift(name), s.drifts[k])


@pytest.mark.parametrize("backend", ["numba", "numpy"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_humanoid_pass_matches_pinocchio(seed: int, backend: str) -> None:
    if backend == "numba":
        pytest.importorskip("numba", reason="numba is not installed")
    body = Humanoid.from_height(1.8, 77.0)
    dyn = Dynamics(body.model, body.point_names, backend=backend)
    assert dyn.backend == backend
    _check_against_pinocchio(dyn, *_random_state(body.model, seed))


def test_jacobian_and_drift_by_finite_differences() -> None:
    """p(q (+) eps dq) gives J; p along q(t) = integrate(q, t v) gives J_dot v at a = 0."""
    body = Humanoid.default()
    dyn = body.dynamics()
    q, v = _random_state(body.model, 7)
    s = dyn.compute(q, v)
    eps = 1e-6
    dq = np.random.default_rng(8).normal(0, 1, 75)
    p_plus = dyn.compute(pin.integrate(body.model, q, eps * dq), v).positions
    p_minus = dyn.compute(pin.integrate(body.model, q, -eps * dq), v).positions
    np.testing.assert_allclose((p_plus - p_minus) / (2 * eps), s.jacobians @ dq, atol=1e-6)
    # With a = 0 the motion is q(t) = integrate(q, t v) and v stays constant in the
    # tangent space, so d2p/dt2 at t = 0 is exactly J_dot v.
    h = 1e-4
    pos = [dyn.compute(pin.integrate(body.model, q, t * v), v).positions for t in (-h, 0.0, h)]
    acc = (pos[2] - 2 * pos[1] + pos[0]) / h**2
    np.testing.assert_allclose(acc, s.drifts, atol=2e-4 * max(1.0, np.abs(s.drifts).max()))
    vel = (pos[2] - pos[0]) / (2 * h)
    np.testing.assert_allclose(vel, s.velocities, atol=1e-6)


def test_equation_of_motion_consistency() -> None:
    """M a + h from the pass equals RNEA's inverse dynamics."""
    body = Humanoid.default()
    q, v = _random_state(body.model, 9)
    a = np.random.default_rng(10).normal(0, 1, 75)
    s = body.dynamics().compute(q, v)
    tau = pin.rnea(body.model, body.model.createData(), q, v, a)
    np.testing.assert_allclose(s.M @ a + s.h, tau, atol=1e-9)


def test_gravity_holds_weight() -> None:
    """At rest, the root's vertical force is the body's weight."""
    body = Humanoid.from_height(1.7, mass=70.0)
    s = body.dynamics().compute(body.rest_q(), np.zeros(75))
    # Free-flyer force is in the base frame (= world at rest orientation).
    np.testing.assert_allclose(s.h[:3], [0.0, 70.0 * 9.81, 0.0], atol=1e-9)


def test_any_urdf_example_robot_data_human() -> None:
    path = human_urdf_path()
    assert path.is_file()
    model = load_urdf(path, gravity=(0.0, 0.0, -9.81))
    assert model.joints[1].shortname() == "JointModelFreeFlyer"
    names = [f.name for f in model.frames if f.type == pin.FrameType.BODY][1:8]
    dyn = Dynamics(model, names)
    for seed in (0, 1):
        _check_against_pinocchio(dyn, *_random_state(model, seed))


def test_backends() -> None:
    body = Humanoid.default()
    assert Dynamics(body.model, body.point_names, backend="numpy").backend == "numpy"
    with pytest.raises(InputError, match="backend"):
        Dynamics(body.model, body.point_names, backend="cuda")
    # example-robot-data's human has revolute joints: the numba kernel cannot serve it.
    model = load_urdf(human_urdf_path(), gravity=(0.0, 0.0, -9.81))
    names = [f.name for f in model.frames if f.type == pin.FrameType.BODY][1:4]
    assert Dynamics(model, names).backend == "numpy"
    with pytest.raises(InputError, match="backend"):
        Dynamics(model, names, backend="numba")


def test_bad_inputs() -> None:
    body = Humanoid.default()
    with pytest.raises(InputError, match="point name"):
        Dynamics(body.model, ["pelvis", "left_big_toe"])
    dyn = body.dynamics()
    with pytest.raises(InputError, match="shapes"):
        dyn.compute(np.zeros(98), np.zeros(75))
    with pytest.raises(InputError, match="point name"):
        dyn.compute(body.rest_q(), np.zeros(75)).jacobian("nose")
    with pytest.raises(InputError, match="no such file"):
        load_urdf("/nonexistent/robot.urdf")


def _thrown(dt: float, seconds: float = 0.5) -> tuple[float, float, float]:
    """Free flight as ``refine`` steps it: a = -M^-1 h from the one-pass dynamics, then the
    loop's semi-implicit Lie-group step. Returns the drifts of the linear momentum from
    p0 + m g t [N s] and of the angular momentum about the centre of mass [N m s], and
    |L0|."""
    from types import SimpleNamespace

    from physdyn.refinement import _stepped

    body = Humanoid.default()
    model, data, dyn = body.model, body.model.createData(), body.dynamics()
    q = body.rest_q().copy()
    v = np.random.default_rng(3).normal(0.0, 1.0, model.nv)  # limbs swinging at ~1 rad/s
    v[:6] = [0.5, 3.0, 0.2, 2.0, -1.0, 0.5]  # thrown up, spinning
    h0 = pin.computeCentroidalMomentum(model, data, q, v)
    p0, L0 = h0.linear.copy(), h0.angular.copy()
    steps = round(seconds / dt)
    none = np.zeros(model.nv)
    for _ in range(steps):
        s = dyn.compute(q, v)
        a = np.linalg.solve(s.M, -s.h)
        stepped = _stepped(model, q, v, dt, SimpleNamespace(a=a, forces=none, tau=none))
        assert stepped is not None
        q, v = stepped
    h = pin.computeCentroidalMomentum(model, data, q, v)
    p = p0 + body.total_mass * model.gravity.linear * steps * dt
    return (
        float(np.linalg.norm(h.linear - p)),
        float(np.linalg.norm(h.angular - L0)),
        float(np.linalg.norm(L0)),
    )


def test_free_flight_by_the_loop_s_integrator_conserves_momentum() -> None:
    """A body thrown spinning, its limbs swinging, for 0.5 s: its linear momentum follows
    m g t and its angular momentum about the centre of mass stays put, to first order in
    the step: the drifts halve with it (at 1 ms, 0.8 N s of the 343 N s gravity adds and
    0.2 % of |L0|)."""
    coarse, fine = _thrown(2e-3), _thrown(1e-3)
    m_g_t = Humanoid.default().total_mass * 9.81 * 0.5
    assert fine[0] < 5e-3 * m_g_t and fine[1] < 5e-3 * fine[2]
    for k in (0, 1):
        assert 1.9 < coarse[k] / fine[k] < 2.1
