"""benchmarks/accuracy.py takes motion files of the user's own (``--motion``).

DESIGN.md §11: the accuracy benchmark runs on the real motion in ../shared/data
or "any AMASS or CMU sequence a user has". A given file is brought to the
benchmark's 30 fps, gets its subject's body and is grounded like the others; a
missing file is one clear error with exit code 2.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from conftest import load_benchmark, shared_file

import physdyn
from physdyn.synthetic import walk


def test_a_given_motion_joins_the_benchmark_at_30_fps_on_the_floor(tmp_path: Path) -> None:
    bench = load_benchmark("accuracy")
    shared_file("motion/cmu_131_01_walk.bvh")  # the benchmark's own motions need the data
    mine = walk(n_steps=6, fps=100.0)  # 100 fps: not a multiple of 30, so resampled
    path = tmp_path / "my_walk.npz"
    mine.save(path)
    motions = bench.load_motions(quick=False, extra=(path,))
    assert [name for name, _, _ in motions] == ["cmu_walk", "aistpp_dance", "my_walk"]
    # The 120.00005 fps BVH (its Frame Time rounded) keeps every 4th frame, not a resampling.
    bvh = physdyn.formats.read(shared_file("motion/cmu_131_01_walk.bvh"))
    np.testing.assert_array_equal(motions[0][1].poses, bvh.poses[::4])
    _, m, body = motions[-1]
    assert m.fps == pytest.approx(30.0)
    span = (m.n_frames - 1) / m.fps, (mine.n_frames - 1) / mine.fps
    assert span[0] == pytest.approx(span[1], abs=1.0 / 30.0)
    feet = body.point_positions(body.q_from_smpl(m.poses, m.pelvis))[:, 24:]
    assert np.percentile(feet[..., 1].min(axis=1), 5) == pytest.approx(0.0, abs=1e-6)
    assert body.mass == pytest.approx(physdyn.refinement.subject_body(m).mass)


def test_a_missing_motion_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    bench = load_benchmark("accuracy")
    missing = tmp_path / "nope.bvh"
    assert bench.main(["--quick", "--motion", str(missing)]) == 2
    assert f"--motion {missing}: no such file" in capsys.readouterr().err
    assert bench.main(["--quick", "--seeds", "0"]) == 2
    assert "--seeds 0: at least 1 seed" in capsys.readouterr().err


def test_the_chained_walk_is_the_recordings_cycle_walking_straight_on() -> None:
    """The calibration check's long walk: the real gait cycle repeated, straight on, its
    feet standing where the recording's do in every copy."""
    bench = load_benchmark("accuracy")
    shared_file("motion/cmu_131_01_walk.bvh")
    _, walk, body = bench.load_motions(quick=False)[0]
    a, b = bench.steady_cycle(walk)
    assert 0.9 <= (b - a) / walk.fps <= 1.4
    m, seams = bench.chained_walk(walk, 12.0)
    n = b - a
    assert m.n_frames == 360 and m.fps == walk.fps
    np.testing.assert_array_equal(seams, np.arange(n, 360, n))
    np.testing.assert_array_equal(m.poses[n : 2 * n], walk.poses[a:b])  # the recording's poses
    # Heights are the recording's: every copy's soles at the same heights (no drift,
    # no foot lifted off the floor), whatever the pelvis does at a seam.
    feet = body.point_positions(body.q_from_smpl(m.poses, m.pelvis))[:, 24:]
    rec = body.point_positions(body.q_from_smpl(walk.poses, walk.pelvis))[a:b, 24:]
    for k in range(360 // n):
        np.testing.assert_allclose(feet[k * n : (k + 1) * n, :, 1], rec[:, :, 1], atol=1e-9)
    # Horizontally continuous at the seams: no pelvis step larger than the cycle's own.
    step = np.linalg.norm(np.diff(m.pelvis[:, [0, 2]], axis=0), axis=1)
    own = np.linalg.norm(np.diff(walk.pelvis[a:b, [0, 2]], axis=0), axis=1)
    assert step.max() <= 1.5 * own.max()
    chord = np.linalg.norm((m.pelvis[-1] - m.pelvis[0])[[0, 2]])
    assert chord > 0.95 * step.sum() and 0.8 < step.sum() / 12.0 < 2.0


def test_seams_are_not_scored_for_foot_sliding() -> None:
    bench = load_benchmark("accuracy")
    feet = np.zeros((6, 4, 3))
    labels = bench.gt_labels_of(feet, physdyn.Scene.flat(), np.array([3]))
    np.testing.assert_array_equal(labels[:, 0], [1, 1, 1, 0, 1, 1])


def test_the_chained_walk_is_refined_and_scored_against_the_targets(monkeypatch) -> None:
    bench = load_benchmark("accuracy")
    shared_file("motion/cmu_131_01_walk.bvh")
    monkeypatch.setattr(bench, "CHAIN_SECONDS", 3.0)
    chain = bench.chained_cmu_walk(bench.load_motions(quick=False))
    assert chain[0] == "cmu_walk_chained" and chain[1].n_frames == 90
    assert len(chain[3]) == 2  # two seams in 3 s of 1.03 s cycles
    text = bench.long_walk_refined(chain, (0,))
    rows = [line.split("|")[1].strip() for line in text.splitlines() if line.startswith("| ")]
    assert rows[1:] == ["ground truth", "input", "paper", "default"]
    assert text.count("**met**") + text.count("**NOT met**") == len(bench.TARGETS)


def test_real_tracks_table_measures_sliding_on_the_hand_labels() -> None:
    """On the real PHALP walk, scored against its hand-annotated contacts: `default`
    slides less than the track it refines (raw and smoothed) and than `paper`, and its
    feet carry the body with little root residual."""
    bench = load_benchmark("accuracy")
    for name in bench.REAL_TRACKS:
        shared_file(f"estimator/{name}.pkl")
    table = bench.real_tracks_table()
    rows = {}
    for line in table.splitlines()[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 9:
            rows[(cells[0], cells[1])] = cells[2:]
    walk_in, walk_smooth, walk_paper, walk_default = (
        rows[("phalp_walk", r)] for r in ("input", "input, smoothed", "paper", "default")
    )
    assert float(walk_default[0]) < 0.5 * float(walk_in[0])  # measured 13.2 against 48.9
    assert float(walk_default[0]) < 0.5 * float(walk_smooth[0])  # and 31.9
    assert float(walk_default[0]) < float(walk_paper[0])
    assert float(walk_default[1]) < 0.5 * float(walk_in[1])  # jitter: 28 against 204
    assert float(walk_default[2]) > 0.8  # the feet's share of the body weight (0.92)
    assert float(walk_default[3]) < 300.0  # root residual [N]: 158 (raw track: 485)
    zero_in, zero_default = (
        rows[("phalp_walk", f"{r}, zero-lag smoothed")] for r in ("input", "default")
    )
    assert float(zero_default[0]) < 0.5 * float(zero_in[0])  # measured 12.0 against 28.4
    assert float(zero_default[2]) > 0.8  # 0.90
    # The stair climb stands on its footholds (--scene auto): 0.13 on its one floor.
    stair_in, stair_default = (rows[("phalp_stair_up", r)] for r in ("input", "default"))
    assert float(stair_default[2]) > 0.7  # measured 0.82
    assert float(stair_default[0]) < 0.6 * float(stair_in[0])
    assert "9 footholds" in table
    # Where the boxes are matters: moved by up to 1.5 cm, the causal climb's feet carry
    # 0.82 of the body at the median of 10 draws (0.54 at worst).
    moved = re.search(
        r"phalp_stair_up, `default`, its \d+ boxes .*?the feet's share ([\d.]+) at the median, "
        r"([\d.]+) at worst",
        table,
    )
    assert moved is not None and float(moved.group(1)) > 0.7
    # Where the tracks face does not matter: turned about the vertical, both refine to the
    # share they have as recorded (measured 0.92 and 0.82 at every heading; with the sole
    # points and per-coordinate medians used before 2026-12-24, the climb's 0.94 as
    # recorded was 0.56 / 0.61 / 0.81 turned).
    turned = re.findall(
        r"turned about the vertical by [\d /]+ deg before `--scene auto`: "
        r"the feet's share ([\d. /]+) \(([\d.]+) as recorded\)",
        table,
    )
    assert len(turned) == 2
    for shares, recorded in turned:
        assert max(abs(float(v) - float(recorded)) for v in shares.split(" / ")) < 0.02
    # ... and no sole point ends a step of the 60 Hz loop inside a box by more than a few
    # millimetres, causal or zero-lag (measured: 0.9 mm at worst of the 20 draws; 26 mm
    # before SceneQuery.sides_entered, on the zero-lag track).
    deepest = r"step of the 60 Hz loop inside a box [\d.]+ mm at the median, ([\d.]+)"
    depths = re.findall(deepest, table)
    assert len(depths) == 2 and max(float(d) for d in depths) < 3.0
    assert "precision" in table and "recall" in table


def test_flight_impulse_share_by_hand() -> None:
    bench = load_benchmark("accuracy")
    forces = np.zeros((4, 4, 3))
    forces[:, 1, 1] = [300.0, 100.0, 0.0, 600.0]  # left toe, vertical [N]
    forces[1, 0, 1] = -50.0  # a pull does not count as support
    labels = np.ones((4, 4))
    labels[1:3] = 0.0  # frames 1 and 2 in the air
    assert bench.flight_impulse_share(forces, labels) == pytest.approx(100.0 / 1000.0)
    assert np.isnan(bench.flight_impulse_share(forces, np.ones((4, 4))))


def test_deepmimic_clips_are_looped_grounded_and_the_run_flies() -> None:
    bench = load_benchmark("accuracy")
    pytest.importorskip("pybullet_data", reason="pybullet (test extra) ships the clips")
    motions = {name: (m, body) for name, m, body in bench.deepmimic_motions()}
    assert list(motions) == [f"deepmimic_{clip}" for clip, _ in bench.DEEPMIMIC_CLIPS]
    airborne = {}
    for name, (m, body) in motions.items():
        assert m.fps == pytest.approx(30.0, rel=1e-3)
        assert 7.0 < (m.n_frames - 1) / m.fps < 8.5
        feet = body.point_positions(body.q_from_smpl(m.poses, m.pelvis))[:, 24:]
        labels = physdyn.contacts.labels_from_ground_truth(feet, physdyn.Scene.flat())
        airborne[name] = float(np.mean(bench.flight_frames(labels)))
    assert airborne["deepmimic_walk"] == 0.0 and airborne["deepmimic_dance_a"] < 0.02
    assert airborne["deepmimic_run"] > 0.3 and airborne["deepmimic_jump"] > 0.15
    assert airborne["deepmimic_spinkick"] > 0.15


def test_smoothing_table_scores_the_lag_of_the_causal_filter(monkeypatch) -> None:
    """On simulated raw tracks (the first 4 s of the real motions, one seed) the causal
    One-Euro filter trails the motion and the zero-lag one does not: the smoothed
    pose is closer to the ground truth without the lag, before and after refining."""
    bench = load_benchmark("accuracy")
    shared_file("motion/cmu_131_01_walk.bvh")
    monkeypatch.setattr(bench, "SMOOTHINGS", bench.SMOOTHINGS[1:4:2])  # causal, zero-lag 1.5
    text = bench.smoothing_table(bench.load_motions(quick=True), (0,))
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in text.splitlines()[2:]]
    assert [r[0].split()[0] for r in rows] == ["causal", "zero-lag"]
    (causal, zero) = ([float(c) for c in r[1:]] for r in rows)
    assert zero[1] < causal[1]  # input PA-MPJPE
    assert zero[7] < causal[7]  # refined PA-MPJPE
    assert zero[3] < causal[3]  # input RTE


def test_penetration_table_counts_depth_by_tolerance_and_by_signed_distance() -> None:
    """By hand: 4 frames beside a 17 cm box on a floor. Frame 0 stands on the floor,
    frame 1 has a heel 2 mm into the floor, frame 2 a toe 0.5 mm into the box's side
    (17 cm below its top: the vertical clearance says -170 mm), frame 3 a toe 6 mm
    into the floor."""
    acc = load_benchmark("accuracy")
    scene = physdyn.Scene.compose(
        physdyn.Scene.flat(), physdyn.Scene.box((0.0, 0.0, 0.0), (1.0, 0.17, 1.0))
    )
    feet = np.tile(
        [[-0.3, 0.0, 0.5], [-0.1, 0.0, 0.5], [-0.3, 0.0, 0.3], [-0.1, 0.0, 0.3]], (4, 1, 1)
    )
    feet[1, 0, 1] = -0.002
    feet[2, 1] = [0.0005, 0.0, 0.5]  # inside the box's side by 0.5 mm, on the floor
    feet[3, 3, 1] = -0.006
    # A second sequence on a flat floor (each motion has its own placement): its toe at
    # x = 3 cm, 5 cm up, is in the air there, though 3 cm inside the first scene's box.
    on_floor = feet.copy()
    on_floor[2, 1] = [0.03, 0.05, 0.5]
    seqs = [
        {"pred_feet": feet, "scene": scene},
        {"pred_feet": on_floor, "scene": physdyn.Scene.flat()},
    ]
    runs = {
        ("m", i): {"seqs": {"ground truth": q, "input": q, "default": q}}
        for i, q in enumerate(seqs)
    }
    rows = [
        line for line in acc.penetration_table({"box": runs}).splitlines() if "| input |" in line
    ]
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    # Of the 8 frames: c < 0 and c < -1 mm: 1, 2, 3, then the flat floor's 1, 3; c < -5 mm:
    # 2, 3 and 3; inside by > 1 mm: 1, 3 and 1, 3; deepest c -170 mm (frame 2 beside the
    # box), deepest inside 6 mm (frame 3).
    assert cells[2:] == ["62.5", "62.5", "37.5", "50.0", "170.0", "6.0"]


def test_sliding_breakdown_by_hand() -> None:
    """Each ground-truth contact step of a toe falls in one case, with its displacement
    split into horizontal and vertical parts."""
    bench = load_benchmark("accuracy")
    feet = np.zeros((4, 4, 3))
    feet[:, 3] = [1.0, 0.0, 0.0]  # the right toe stands still on the floor
    # The left toe: 5 mm sideways (3-4-5) 1 cm above the floor, then 4 cm up, then still.
    feet[0, 1] = [0.0, 0.01, 0.0]
    feet[1, 1] = [0.003, 0.01, 0.004]
    feet[2:, 1] = [0.003, 0.05, 0.004]
    gt_labels = np.ones((4, 4))
    labels = np.ones((4, 4))
    labels[3, 1] = 0.0  # the row lets the left toe go for the last step
    out = bench.sliding_breakdown(feet, labels, feet, gt_labels, physdyn.Scene.flat(), 0.03)
    low, high, free = (out[c] for c in bench.SLIDE_CASES)
    np.testing.assert_allclose(low, [5.0, 0.045, 0.045, 0.005, 0.040], atol=1e-12)
    np.testing.assert_allclose(high, [0.0, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(free, [1.0, 0.0, 0.0, 0.0, 0.0], atol=1e-12)
