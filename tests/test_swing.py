"""Tests of physdyn.swing: swing feet raised over the tops they cut."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import physdyn
from physdyn.errors import InputError
from physdyn.foot_lock import LEG_JOINTS
from physdyn.scene import Scene
from physdyn.swing import clear_tops, top_lifts

FPS = 60.0
BOX = Scene.compose(Scene.flat(), Scene.box((0.0, 0.0, -0.5), (1.0, 0.2, 0.5)))


def _crossing(T: int = 40, toe_y: float = 0.17) -> np.ndarray:
    """Foot points high in the air but the left toe, which crosses into the box at x = 0."""
    feet = np.zeros((T, 4, 3))
    feet[..., 1] = 0.5
    feet[:, 1, 0] = np.linspace(-0.5, 0.5, T)
    feet[:, 1, 1] = toe_y
    return feet


def test_a_toe_cutting_a_top_lifts_its_foot_with_a_raised_cosine_fade() -> None:
    """3 cm under a 20 cm top the left foot needs 2 cm (the margin) + 3 cm; the lift fades
    in over the 18 frames (0.3 s) before the cut; nothing for the right foot."""
    feet = _crossing()
    lifts = top_lifts(feet, np.zeros((40, 4), bool), BOX, FPS)
    inside = np.flatnonzero(feet[:, 1, 0] > 0.0)
    np.testing.assert_allclose(lifts[inside, 0], 0.05, atol=1e-12)
    first = inside[0]
    for d in (1, 5, 17):
        w = 0.5 * (1.0 + np.cos(np.pi * d / 18))
        assert lifts[first - d, 0] == pytest.approx(0.05 * w)
    assert np.all(lifts[: first - 17, 0] == 0.0) and np.all(lifts[:, 1] == 0.0)


def test_no_lift_on_a_floor_in_contact_or_deeper_than_a_wall() -> None:
    feet = _crossing()
    none = np.zeros((40, 4), bool)
    assert not top_lifts(feet, none, Scene.flat(0.3), FPS).any()  # a floor is no top
    planted = none.copy()
    planted[:, 0] = True  # the left heel in contact: its foot is planted
    assert not top_lifts(feet, planted, BOX, FPS)[:, 0].any()
    deep = _crossing(toe_y=0.05)  # 15 cm under the top: a wall's business
    assert not top_lifts(deep, none, BOX, FPS).any()
    with pytest.raises(InputError, match="contact"):
        top_lifts(feet, none[:, :3], BOX, FPS)


def test_clear_tops_raises_the_foot_by_bending_its_leg_only() -> None:
    """A standing body whose left foot is 3 cm under a box's top: its heel and toe rise by
    the foot's 5 cm lift (within 5 mm after two Gauss-Newton steps from the straight leg:
    measured +1.5 mm at the heel, +4.0 at the toe) and stay within 3 mm of where they were
    horizontally (measured 1.7); the rest of the body does not move."""
    body = physdyn.Humanoid.default()
    T = 10
    q = np.repeat(body.rest_q()[None], T, axis=0)
    feet = body.foot_positions(q)
    left = feet[0, :2]
    lo = np.array([left[:, 0].min() - 0.1, 0.0, left[:, 2].min() - 0.1])
    hi = np.array([left[:, 0].max() + 0.1, left[:, 1].max() + 0.03, left[:, 2].max() + 0.1])
    scene = Scene.compose(Scene.flat(float(feet[..., 1].min()) - 0.3), Scene.box(lo, hi))
    out = clear_tops(q, np.zeros((T, 4), bool), body, scene, FPS)
    moved = body.foot_positions(out)
    need = 0.02 + hi[1] - left[:, 1].min()  # the margin above the top, for the lower point
    np.testing.assert_allclose(moved[:, :2, 1] - feet[:, :2, 1], need, atol=5e-3)
    np.testing.assert_allclose(moved[:, :2, [0, 2]], feet[:, :2, [0, 2]], atol=3e-3)
    np.testing.assert_array_equal(moved[:, 2:], feet[:, 2:])
    legs = body.q_slices[list(LEG_JOINTS[0])].ravel()
    others = np.setdiff1d(np.arange(body.model.nq), legs)
    np.testing.assert_array_equal(out[:, others], q[:, others])


def test_the_real_stair_climb_steps_over_its_box_edges_without_a_jerk() -> None:
    """The real PHALP climb on `--scene auto`'s boxes, refined at 60 fps so that every
    step of the loop is seen (a 30 fps track is refined at 60 Hz and returned at its
    own frames): with the swing feet raised in the reference the feet's vertical force
    peaks lower (largest step 1.71 against 2.97 body weights, 99th percentile 1.52
    against 1.64, both measured) and no sole point ends a step more than 1 mm inside a
    box (0.1 mm against 2.1). The root residual is about the same (260 against 266 N).
    Before 2026-12-24 the boxes were placed from sole points that depended on the
    heading, and this climb's were luckier: 1.75 against 2.29 at the 99th percentile,
    192 against 260 N."""
    from conftest import shared_file

    from physdyn import frontend

    track = physdyn.formats.read(shared_file("estimator/phalp_stair_up.pkl"), focal=1500)
    track, scene, _, _ = frontend.auto_scene(frontend.smooth_estimate(track))
    fine = track.resample(2 * track.fps)
    runs = {}
    for on in (False, True):
        config = replace(physdyn.Config.default(), swing_clearance=on)
        r = physdyn.refine(fine, scene=scene, config=config, progress=False)
        assert r.fps == fine.fps
        weight = r.body.total_mass * 9.81
        soles = r.body.point_positions(r.q)[:, 24:].reshape(-1, 3)
        vertical = r.contact_forces[..., 1].sum(axis=1) / weight
        runs[on] = (vertical.max(), np.percentile(vertical, 99), scene.signed_distance(soles).min())
    assert runs[True][0] < runs[False][0] - 0.5
    assert runs[True][1] < runs[False][1]
    assert runs[True][2] > -0.001 and runs[True][2] > runs[False][2]
