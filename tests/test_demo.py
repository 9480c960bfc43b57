"""physdyn.synthetic (procedural walk, estimate corruption) and the demo (run_demo, CLI)."""

from __future__ import annotations

import numpy as np
import pytest

import physdyn
from physdyn import synthetic
from physdyn.cli import main
from physdyn.demo import run_demo


@pytest.fixture(scope="module")
def body() -> physdyn.Humanoid:
    return physdyn.Humanoid.default()


def _feet(body: physdyn.Humanoid, m: physdyn.Motion) -> np.ndarray:
    """(T, 4, 3) body foot points: left_heel, left_toe, right_heel, right_toe."""
    names = body.point_names[-4:]
    assert names == ("left_heel", "left_toe", "right_heel", "right_toe")
    return body.point_positions(body.q_from_smpl(m.poses, m.pelvis))[:, -4:]


def test_walk_flat_planted_feet_do_not_slide(body):
    m = synthetic.walk(body, n_steps=4)
    T = m.n_frames
    assert m.poses.shape == (T, 24, 3) and m.pelvis.shape == (T, 3) and m.contacts.shape == (T, 4)
    assert m.joints.shape == (T, 24, 3) and m.fps == 60.0
    assert np.isfinite(m.poses).all() and np.isfinite(m.pelvis).all()
    P = _feet(body, m)
    on = m.contacts >= 0.5
    both = on[1:] & on[:-1]
    step = np.linalg.norm(np.diff(P, axis=0), axis=-1)
    assert both.sum() > T  # both feet spend time planted
    assert step[both].max() < 1e-3  # < 1 mm per frame
    assert np.abs(P[..., 1][on]).max() < 0.01  # soles on the floor while planted
    assert P[..., 1].min() > -0.01  # nothing under the floor
    assert (~on).any(axis=0).all()  # every point also swings
    # The walk moves forward at about the requested speed.
    speed = (m.pelvis[-1, 2] - m.pelvis[0, 2]) / (T / m.fps)
    assert 1.0 < speed < 1.4


def test_walk_climbs_stairs(body):
    rise = 0.15
    scene = physdyn.Scene.stairs(
        step_height=rise, step_depth=0.35, n_steps=3, origin=(0, 0, 1.0), landing=5.0
    )
    m = synthetic.walk(body, n_steps=9, scene=scene)
    P = _feet(body, m)
    clear = P[..., 1] - scene.height(P[..., 0], P[..., 2])
    on = m.contacts >= 0.5
    assert np.abs(clear[on]).max() < 0.01
    assert clear.min() > -0.01  # swing feet clear the risers
    step = np.linalg.norm(np.diff(P, axis=0), axis=-1)
    assert step[on[1:] & on[:-1]].max() < 1e-3
    # Ends on the landing: soles 3 risers up, pelvis raised by as much.
    assert np.allclose(P[-1, on[-1], 1], 3 * rise, atol=0.01)
    assert m.pelvis[-1, 1] - m.pelvis[0, 1] == pytest.approx(3 * rise, abs=0.05)


def test_corrupt_seeded_and_sunk(body):
    m = synthetic.walk(body, n_steps=3)
    a = synthetic.corrupt(m, seed=3, body=body)
    b = synthetic.corrupt(m, seed=3, body=body)
    c = synthetic.corrupt(m, seed=4, body=body)
    assert np.array_equal(a.poses, b.poses) and np.array_equal(a.pelvis, b.pelvis)
    assert not np.allclose(a.poses, c.poses)
    assert a.joints.shape == m.joints.shape and np.array_equal(a.contacts, m.contacts)
    d = synthetic.corrupt(m, seed=0, sink=0.05, jitter_m=0.0, drift=0.0, pose_noise_deg=0.0)
    assert np.allclose(d.pelvis - m.pelvis, [0.0, -0.05, 0.0])
    assert np.allclose(d.poses, m.poses) and d.joints is None
    # Default: sunk 3 cm on average (jitter is zero-mean).
    assert np.mean(a.pelvis[:, 1] - m.pelvis[:, 1]) == pytest.approx(-0.03, abs=0.006)


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    return out, run_demo(out, n_steps=4, progress=False, quiet=True)


def test_demo_files_and_report(demo):
    out, res = demo
    for name in (
        "result.npz",
        "viewer.html",
        "report.md",
        "input.npz",
        "gt.npz",
        "plots/clearance.png",
        "plots/contact_forces.png",
    ):
        assert (out / name).is_file(), name
    report = (out / "report.md").read_text()
    assert "| Method | MPJPE |" in report
    for row in ("| input |", "| paper |", "| default |"):
        assert row in report
    assert "frames/s achieved" in report and "status:" in report
    r = physdyn.RefinedMotion.load(out / "result.npz")
    assert r.n_frames == res["frames"] and np.isfinite(r.joints).all()
    assert not list(out.glob(".*"))  # no temporary files left behind (atomic writes)


def test_demo_default_removes_sliding_and_penetration(demo):
    _, res = demo
    inp, dft = res["metrics"]["input"], res["metrics"]["default"]
    assert dft["foot_sliding"] < 0.5 * inp["foot_sliding"]
    assert dft["penetration_mm"] < 0.5 * inp["penetration_mm"]
    assert res["seconds"] < 60


def test_cli_demo(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--steps", "2", "--no-viewer"]) == 0
    assert (tmp_path / "report.md").is_file() and not (tmp_path / "viewer.html").exists()
    assert "report.md" in capsys.readouterr().out
    assert main(["demo", "--out", str(tmp_path), "--preset", "nope"]) == 2


def test_bench_motion_is_the_demo_walk_forward_and_back():
    from physdyn.bench import bench_motion

    motion, body, scene = bench_motion(1000)
    assert motion.n_frames == 1000 and motion.fps == 60.0
    assert scene.name.startswith("demo")
    T = synthetic.walk(body, n_steps=physdyn.demo.DEMO_N_STEPS, scene=scene).n_frames
    # Played back from the last frame: frame T - 1 + k is frame T - 1 - k.
    np.testing.assert_array_equal(motion.pelvis[T - 1 + 5], motion.pelvis[T - 1 - 5])
    assert np.abs(np.diff(motion.pelvis, axis=0)).max() < 0.05  # continuous at the turns


def test_cli_bench(capsys):
    import json

    assert main(["bench", "--frames", "150", "--repeat", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["frames"] == 150 and len(out["seconds"]) == 2 and out["preset"] == "default"
    assert sum(out["statuses"].values()) == 150
    assert out["best_fps"] >= out["median_fps"] > 0
    assert set(out["per_frame_us"]) == {"reference", "dynamics", "assembly", "solve", "integration"}
    # The stages are the run's wall time, bar the Python loop around them.
    wall_us = min(out["seconds"]) / 150 * 1e6
    assert 0.5 * wall_us < sum(out["per_frame_us"].values()) <= wall_us
    assert main(["bench", "--frames", "100", "--repeat", "1"]) == 0
    text = capsys.readouterr().out
    assert "frames/s, fastest run" in text and "machine:" in text
    assert main(["bench", "--frames", "1"]) == 2
    assert "frames" in capsys.readouterr().err
