"""The compiled QP assembly (physdyn._qp_kernel) against the numpy reference of FrameQP.

Every preset, on a floor and on a ramp (tilted pyramids), with hovering and
planted feet (some away from their anchors) and random states: H, g, A, b, C, l,
u and the force map agree to rounding.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import physdyn
from physdyn import _qp_kernel
from physdyn.config import Config
from physdyn.errors import InputError
from physdyn.qp import ANCHOR_REACH, FrameQP, FrameReference, tangents
from physdyn.reference import reference_motion
from physdyn.scene import Scene
from physdyn.scene_query import SceneQuery
from physdyn.synthetic import walk

needs_numba = pytest.mark.skipif(not _qp_kernel.AVAILABLE, reason="numba is not installed")
PRESETS = ["default", "paper", "only_angular", "only_linear", "no_scene_no_root"]


@pytest.fixture(scope="module")
def frames() -> list[tuple]:
    """(q, v, dynamics state, reference, scene) of 12 perturbed frames of a walk."""
    body = physdyn.Humanoid.default()
    motion = walk(n_steps=4, fps=60.0)
    ref = reference_motion(motion, body)
    dyn = body.dynamics()
    rng = np.random.default_rng(3)
    out = []
    for i, t in enumerate(range(5, 55, 4)):
        q = ref["q"][t].copy()
        q[1] += rng.uniform(-0.03, 0.08)  # some feet below, some hovering
        v = ref["v"][t] + 0.3 * rng.standard_normal(body.model.nv)
        contact = rng.random(4) < 0.7
        s = dyn.compute(q, v)
        # Every third frame has points planted a few mm from where they are now.
        anchor = s.positions[24:] + rng.uniform(-0.004, 0.004, (4, 3)) if i % 3 == 0 else None
        fr = FrameReference(
            q=ref["q"][t],
            v=ref["v"][t],
            joints=ref["points"][t, :24],
            joint_vel=ref["point_vel"][t, :24],
            root_next=ref["q"][t + 1, :3],
            root_next2=ref["q"][t + 2, :3],
            contact=contact,
            anchor=anchor,
        )
        scene = Scene.flat() if i % 2 else Scene.ramp(rise=0.4, length=2.0, origin=(-1.0, 0, -1.0))
        out.append((q, v, s, fr, scene))
    return out


def _first_frame(frames: list[tuple], backend: str) -> tuple:
    """(body, rot, q, v, s, fr) of the fixture's first frame; skips numba when missing."""
    if backend == "numba":
        pytest.importorskip("numba", reason="numba is not installed")
    body = physdyn.Humanoid.default()
    rot = np.concatenate([[3, 4, 5], np.arange(6, body.model.nv)])
    q, v, s, fr, _ = frames[0]
    return body, rot, q, v, s, fr


@needs_numba
@pytest.mark.parametrize(
    "preset",
    PRESETS + ["hard_root", "absolute_lin", "gate_ramp", "touch_speed", "hover", "release"],
)
def test_compiled_assembly_matches_numpy(frames: list[tuple], preset: str) -> None:
    body = physdyn.Humanoid.default()
    if preset == "hard_root":
        cfg = replace(Config.default(), root="hard")
    elif preset == "absolute_lin":
        cfg = replace(Config.default(), lin_mode="velocity", lin_extremities=False)
    elif preset == "gate_ramp":
        cfg = replace(Config.default(), gate_ramp=0.03)  # every hovering point in the band
    elif preset == "touch_speed":
        cfg = replace(Config.default(), touch_speed=0.3)  # the frames hover up to 8 cm
    elif preset == "hover":
        cfg = replace(Config.default(), w_hover=30.0)
    elif preset == "release":
        cfg = replace(Config.default(), slide_release=0.03)
    else:
        cfg = getattr(Config, preset)()
    rot = np.concatenate([[3, 4, 5], np.arange(6, body.model.nv)])
    ref_qp = FrameQP(body.model, cfg, 1 / 60, body.joint_radius, rot, backend="numpy")
    fast_qp = FrameQP(body.model, cfg, 1 / 60, body.joint_radius, rot, backend="numba")
    tilted = hovering = anchored = 0
    for q, v, s, fr, scene in frames:
        surf = SceneQuery(scene, ref_qp.radius)(s.positions)
        tilted += int(not np.allclose(surf.normal[:4], [0, 1, 0]))
        hovering += int(np.any(fr.contact & (surf.distance[:4] > 0)))
        P, G = ref_qp.assemble(s, q, v, fr, surf)
        Q, G2 = fast_qp.assemble(s, q, v, fr, surf)
        np.testing.assert_array_equal(G, G2)
        np.testing.assert_array_equal(P.push, Q.push)
        np.testing.assert_array_equal(P.planted, Q.planted)
        np.testing.assert_array_equal(P.anchors, Q.anchors)
        anchored += int(fr.anchor is not None and P.planted.any())
        for name in ("H", "g", "A", "b", "C", "l", "u"):
            a, b = getattr(P, name), getattr(Q, name)
            assert a.shape == b.shape, name
            finite = np.abs(a[np.abs(a) < 1e19])
            scale = max(1.0, float(finite.max())) if finite.size else 1.0
            np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * scale, err_msg=name)
    assert tilted > 0 and hovering > 0, "the frames should cover tilted and hovering feet"
    assert anchored > 0, "and planted points away from their anchors"


def test_backend_choice() -> None:
    body = physdyn.Humanoid.default()
    rot = np.concatenate([[3, 4, 5], np.arange(6, body.model.nv)])
    qp = FrameQP(body.model, Config.default(), 1 / 60, body.joint_radius, rot, backend="numpy")
    assert qp.backend == "numpy"
    auto = FrameQP(body.model, Config.default(), 1 / 60, body.joint_radius, rot)
    assert auto.backend == ("numba" if _qp_kernel.AVAILABLE else "numpy")
    with pytest.raises(InputError, match="backend"):
        FrameQP(body.model, Config.default(), 1 / 60, body.joint_radius, rot, backend="gpu")


@needs_numba
def test_touchdown_lead_draws_an_approaching_point_down(frames: list[tuple]) -> None:
    """A hovering point not yet labelled gets the touchdown row when ``approach`` says so."""
    body = physdyn.Humanoid.default()
    rot = np.concatenate([[3, 4, 5], np.arange(6, body.model.nv)])
    cfg = Config.default()
    qps = [
        FrameQP(body.model, cfg, 1 / 60, body.joint_radius, rot, backend=b)
        for b in ("numpy", "numba")
    ]
    q, v, s, fr, scene = frames[1]
    surf = SceneQuery(scene, qps[0].radius)(s.positions)
    hovering = (surf.distance[:4] > 0) & (surf.distance[:4] < cfg.touch_range)
    assert hovering.any()
    k = int(np.flatnonzero(hovering)[0])
    unlabelled = fr.contact.copy()
    unlabelled[k] = False
    soon = unlabelled.copy()
    soon[k] = True
    now = replace(fr, contact=unlabelled)
    later = replace(fr, contact=unlabelled, approach=soon)
    for qp in qps:
        P_now, _ = qp.assemble(s, q, v, now, surf)
        P_later, _ = qp.assemble(s, q, v, later, surf)
        assert not np.allclose(P_now.H, P_later.H)  # the extra touchdown row
        np.testing.assert_array_equal(P_now.u, P_later.u)  # pushing stays with the label
    a = qps[0].assemble(s, q, v, later, surf)[0]
    b = qps[1].assemble(s, q, v, later, surf)[0]
    np.testing.assert_allclose(b.H, a.H, rtol=0, atol=1e-12 * np.abs(a.H).max())


def test_tangents_are_an_orthonormal_frame_for_any_normal() -> None:
    """Up, tilted, and wall normals facing +-x and +-z (a foot point beside a riser):
    t1, t2 unit, orthogonal to n and to each other, t1 x t2 = n; up normals keep t1 in
    the x-y plane (e_x projected)."""
    rng = np.random.default_rng(3)
    walls = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 0, 1.0], [0, 0, -1.0], [0.95, 0.3122, 0]])
    n = np.concatenate([[[0.0, 1.0, 0.0]], walls, rng.standard_normal((50, 3))])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    t1, t2 = tangents(n)
    assert np.all(np.isfinite(t1)) and np.all(np.isfinite(t2))
    np.testing.assert_allclose(np.linalg.norm(t1, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(t2, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.sum(t1 * n, axis=1), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.sum(t2 * n, axis=1), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.cross(t1, t2), n, atol=1e-12)
    np.testing.assert_allclose(t1[0], [1.0, 0.0, 0.0], atol=1e-15)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_anchors_follow_the_planted_points(frames: list[tuple], backend: str) -> None:
    """A held point keeps its anchor, one just planted is anchored where it is, one not
    held has none; past ANCHOR_REACH a point is anchored again where it is."""
    if backend == "numba" and not _qp_kernel.AVAILABLE:
        pytest.skip("numba is not installed")
    body = physdyn.Humanoid.default()
    rot = np.concatenate([[3, 4, 5], np.arange(6, body.model.nv)])
    qp = FrameQP(body.model, Config.default(), 1 / 60, body.joint_radius, rot, backend=backend)
    q, v, s, fr, scene = frames[1]
    surf = SceneQuery(scene, qp.radius)(s.positions)
    feet = s.positions[24:]
    contact = np.ones(4, dtype=bool)
    near = surf.distance[:4] <= Config.default().slide_gate
    assert near.sum() >= 2, "the frame should have two feet points near the floor"
    first = qp.assemble(s, q, v, replace(fr, contact=contact, anchor=None), surf)[0]
    np.testing.assert_array_equal(first.planted, near)
    np.testing.assert_array_equal(first.anchors[near], feet[near])  # planted where they are
    assert np.isnan(first.anchors[~near]).all()
    i, j = np.flatnonzero(near)[:2]
    anchor = np.full((4, 3), np.nan)
    anchor[i] = feet[i] + [0.002, 0.0, 0.0]  # within reach: kept
    anchor[j] = feet[j] + [2 * ANCHOR_REACH, 0.0, 0.0]  # out of reach: planted again
    anchor[~near] = feet[~near]  # not held now: dropped
    later = qp.assemble(s, q, v, replace(fr, contact=contact, anchor=anchor), surf)[0]
    np.testing.assert_array_equal(later.anchors[i], anchor[i])
    np.testing.assert_array_equal(later.anchors[j], feet[j])
    assert np.isnan(later.anchors[~near]).all()


def test_no_sliding_rows_pull_a_planted_point_back_to_its_anchor(frames: list[tuple]) -> None:
    """The rows bound t . J v_next to -t . (p - p_anchor) / dt +- eps: a point 3 mm from its
    anchor along t1 is sent back in one step."""
    body = physdyn.Humanoid.default()
    rot = np.concatenate([[3, 4, 5], np.arange(6, body.model.nv)])
    qp = FrameQP(body.model, Config.default(), 1 / 60, body.joint_radius, rot, backend="numpy")
    q, v, s, fr, scene = frames[1]
    surf = SceneQuery(scene, qp.radius)(s.positions)
    free = replace(fr, anchor=None)
    P0, _ = qp.assemble(s, q, v, free, surf)
    k = int(np.flatnonzero(P0.planted)[0])
    t1, _ = tangents(surf.normal[:4])
    anchor = np.full((4, 3), np.nan)
    anchor[k] = s.positions[24 + k] - 0.003 * t1[k]
    P1, _ = qp.assemble(s, q, v, replace(fr, anchor=anchor), surf)
    shift = np.zeros(8)
    shift[k] = 0.003 * 60  # [m/s]: the 3 mm closed in one 1/60 s step
    np.testing.assert_allclose(P1.l[:8], P0.l[:8] - shift, atol=1e-12)
    np.testing.assert_allclose(P1.u[:8], P0.u[:8] - shift, atol=1e-12)
    np.testing.assert_array_equal(P1.l[8:], P0.l[8:])
    # Off (the paper's velocity rows): the anchor changes nothing.
    cfg = replace(Config.default(), slide_anchors=False)
    off = FrameQP(body.model, cfg, 1 / 60, body.joint_radius, rot, backend="numpy")
    P2, _ = off.assemble(s, q, v, replace(fr, anchor=anchor), surf)
    np.testing.assert_array_equal(P2.l, P0.l)
    assert not Config.paper().slide_anchors


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_a_labelled_point_above_the_slide_gate_is_released_gradually(frames, backend) -> None:
    """Labelled points 2 cm under the 3 cm gate, 1 cm and 2 cm above it may slide at
    slide_eps, eps + 1 cm / 0.03 s and eps + 2 cm / 0.03 s; unlabelled, or with
    slide_release None, they are free; 0 is no release time."""
    from physdyn.qp import Surface

    body, rot, q, v, s, fr = _first_frame(frames, backend)
    d = np.concatenate([[0.01, 0.04, 0.05, 0.05], np.full(24, 0.5)])
    surf = Surface(d, np.tile([0.0, 1.0, 0.0], (28, 1)))
    frame = replace(fr, contact=np.array([True, True, True, False]), anchor=None)
    eps = Config.default().slide_eps
    for release, bound in ((0.03, [eps, eps + 0.01 / 0.03, eps + 0.02 / 0.03]), (None, None)):
        cfg = replace(Config.default(), slide_release=release)
        assert cfg.slide_gate == 0.03
        qp = FrameQP(body.model, cfg, 1 / 60, body.joint_radius, rot, backend=backend)
        P, _ = qp.assemble(s, q, v, frame, surf)
        # Rows t . J v_next in [l, u] around -t . J v: their half-width is the bound.
        half = 0.5 * (P.u[:8] - P.l[:8])
        for row in (0, 4):  # t1 and t2 of the four points
            assert half[row] == pytest.approx(eps)
            if bound is None:
                assert np.all(P.u[row + 1 : row + 4] > 1e19)  # the solver's infinity
            else:
                np.testing.assert_allclose(half[row + 1 : row + 3], bound[1:], rtol=1e-9)
                assert P.u[row + 3] > 1e19  # unlabelled: free
    assert Config.paper().slide_release is None
    with pytest.raises(InputError, match="slide_release"):
        replace(Config.default(), slide_release=0.0)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_the_hover_term_holds_a_labelled_point_above_the_gate_softly(frames, backend) -> None:
    """A labelled foot point above slide_gate adds w^2 (t.J)'(t.J) to H and
    w^2 (t.J)' (t.J v) / dt to g along both tangents; one under the gate (held by the
    no-sliding rows), one unlabelled or one out of touch_range adds nothing."""
    from physdyn.qp import Surface

    body, rot, q, v, s, fr = _first_frame(frames, backend)
    nv, dt = body.model.nv, 1 / 60
    d = np.concatenate([[0.01, 0.05, 0.05, 0.5], np.full(24, 0.5)])
    surf = Surface(d, np.tile([0.0, 1.0, 0.0], (28, 1)))
    frame = replace(fr, contact=np.array([True, True, False, True]), anchor=None)
    P = {}
    for w in (0.0, 30.0):
        cfg = replace(Config.default(), w_hover=w)
        qp = FrameQP(body.model, cfg, dt, body.joint_radius, rot, backend=backend)
        P[w] = qp.assemble(s, q, v, frame, surf)[0]
    t1, t2 = tangents(surf.normal[:4])
    Jt = np.stack([t1[1] @ s.jacobians[25], t2[1] @ s.jacobians[25]])  # the left toe only
    np.testing.assert_allclose(
        P[30.0].H[:nv, :nv] - P[0.0].H[:nv, :nv], 900.0 * Jt.T @ Jt, rtol=1e-9, atol=1e-6
    )
    np.testing.assert_allclose(
        P[30.0].g[:nv] - P[0.0].g[:nv], 900.0 * Jt.T @ (Jt @ v) / dt, rtol=1e-9, atol=1e-6
    )
    assert Config.paper().w_hover == 0.0


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_a_joint_inside_is_moved_out_at_the_depenetration_speed(frames, backend) -> None:
    """19 mm inside at 60 Hz: a foot point's row asks for all of it in the step
    (1.14 m/s), a joint's for ``depenetration_speed`` (0.5 m/s), or all with None."""
    from physdyn.qp import Surface

    body, rot, q, v, s, fr = _first_frame(frames, backend)
    inside = Surface(np.full(28, -0.019), np.tile([0.0, 1.0, 0.0], (28, 1)))
    pen = slice(8, 36)  # after the 8 no-sliding rows: 4 foot points, then 24 joints
    for speed, joint in ((0.5, 0.5), (None, 0.019 * 60)):
        cfg = replace(Config.default(), depenetration_speed=speed)
        qp = FrameQP(body.model, cfg, 1 / 60, body.joint_radius, rot, backend=backend)
        P, _ = qp.assemble(s, q, v, fr, inside)
        # The row is C a >= l with C = dt n.J, l = out - n.J v: out = l + n.J v.
        nJv = P.C[pen, : body.model.nv] @ v * 60
        out = P.l[pen] + nJv
        np.testing.assert_allclose(out[:4], 0.019 * 60, atol=1e-9)
        np.testing.assert_allclose(out[4:], joint, atol=1e-9)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_the_force_cap_falls_to_zero_over_the_gate_ramp(frames, backend) -> None:
    """A labelled point at the surface may push the whole cap; in the ramp's band under
    the gate a share falling linearly to 0 at the gate; beyond it, nothing."""
    if backend == "numba":
        pytest.importorskip("numba", reason="numba is not installed")
    from physdyn.qp import Surface, gate_share

    body = physdyn.Humanoid.default()
    rot = np.concatenate([[3, 4, 5], np.arange(6, body.model.nv)])
    q, v, s, fr, _ = frames[0]
    fr = replace(fr, contact=np.ones(4, dtype=bool))
    d = np.concatenate([[0.0, 0.015, 0.025, 0.035], np.full(24, 0.5)])
    surf = Surface(d, np.tile([0.0, 1.0, 0.0], (28, 1)))
    caps = slice(36 + 16, 36 + 16 + 4)  # after the 8 + 28 rows and the 16 f >= 0 rows
    weight = body.total_mass * 9.81
    for ramp, share in ((0.02, [1.0, 0.75, 0.25, 0.0]), (None, [1.0, 1.0, 1.0, 1.0])):
        cfg = replace(Config.default(), gate_ramp=ramp)
        qp = FrameQP(body.model, cfg, 1 / 60, body.joint_radius, rot, backend=backend)
        P, _ = qp.assemble(s, q, v, fr, surf)
        assert P.push.tolist() == [True, True, True, False]
        cap = cfg.max_force * weight
        np.testing.assert_allclose(P.u[caps][:3], cap * np.array(share[:3]), rtol=1e-12)
        np.testing.assert_allclose(gate_share(d[:4], 0.03, ramp), share if ramp else 1.0)
    with pytest.raises(InputError, match="gate_ramp"):
        replace(Config.default(), gate_ramp=0.05)  # wider than the 3 cm gate
    assert (
        replace(Config.default(), gate_distance=None, gate_ramp=0.02).gate_ramp == 0.02
    )  # no gate: ignored


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_touch_speed_caps_the_speed_the_touchdown_term_asks(frames, backend) -> None:
    """The touchdown row asks n . v_next = -min(d / touch_time, touch_speed): capped, the
    gradient moves by w_touch^2 (d / touch_time - touch_speed) / dt along the point's
    normal Jacobian; below the cap nothing changes."""
    from physdyn.qp import Surface

    body, rot, q, v, s, fr = _first_frame(frames, backend)
    nv, dt = body.model.nv, 1 / 60
    for d0, cap in ((0.08, 0.5), (0.01, 0.5)):  # asks 1.6 m/s (capped), 0.2 m/s (not)
        d = np.concatenate([[d0, 0.5, 0.5, 0.5], np.full(24, 0.5)])
        surf = Surface(d, np.tile([0.0, 1.0, 0.0], (28, 1)))
        approach = np.array([True, False, False, False])
        frame = replace(fr, contact=np.zeros(4, dtype=bool), approach=approach)
        g = {}
        for speed in (None, cap):
            cfg = replace(Config.default(), touch_speed=speed)
            qp = FrameQP(body.model, cfg, dt, body.joint_radius, rot, backend=backend)
            g[speed] = qp.assemble(s, q, v, frame, surf)[0].g
        jn = np.array([0.0, 1.0, 0.0]) @ s.jacobians[24]  # left heel, along the normal
        excess = max(d0 / cfg.touch_time - cap, 0.0)
        expected = -(cfg.w_touch**2) * excess / dt * jn
        np.testing.assert_allclose(g[cap][:nv] - g[None][:nv], expected, atol=1e-6)
