"""Accuracy benchmark: real motion + the estimator-error model -> refine -> metrics (DESIGN.md §11).

Run: ``python benchmarks/accuracy.py [--write] [--quick] [--seeds N] [--motion FILE ...]``.

For each real motion of ``../shared/data`` (CMU 131_01 walk and AIST++ gWA
dance, both decimated to 30 fps, the video rate of the paper's inputs) and each
scene (flat; stairs beside the path; a room with a step stool and a step; the
samurai monastery mesh of ``pybullet_data``, when installed), the
clean motion is grounded on the scene, turned into 4D-Humans + SLAM-like
estimates by :func:`physdyn.estimate.simulate_estimate` (seeds 0, 1, 2; ``--seeds N``:
0..N-1, reported in ``accuracy/seedsN/RESULTS.md``), and
refined with the presets ``paper``, ``default`` and the paper's ablations.
Tables pool the two motions and the three seeds, frame-weighted.

Why 30 fps: jitter (a third difference times fps^3), foot sliding (per frame)
and W-MPJPE (100-frame windows) all depend on the frame rate; the paper's
numbers are on video-rate estimates. ``refine`` up-samples a 30 fps input to
60 Hz internally (``Config.min_fps``) and returns it at 30 fps.

Contact labels are *estimated from the input* by ``refine`` itself (no labels
given: :func:`physdyn.contacts.estimate_contacts` on the reference's foot points,
again on the tilted body with ``Config.tilt_correction``), as the paper predicts
them and as ``physdyn refine`` does; the metrics' foot-sliding labels are the
ground truth's (:func:`physdyn.contacts.labels_from_ground_truth`, 5 cm rule).

``--write`` writes one JSON per (motion, scene) to ``benchmarks/accuracy/`` and
replaces the "## Accuracy" section of ``benchmarks/RESULTS.md``; ``--quick``
uses the first 4 s of each motion and seed 0 (a smoke run, nothing is written
unless ``--write`` is given too, and then to ``benchmarks/accuracy/quick/``).

``--motion FILE`` (repeatable) adds a motion capture file of your own, any
format :func:`physdyn.formats.read` reads (BVH, AMASS ``.npz``, AIST++ ``.pkl``,
physdyn ``.npz``): it is brought to 30 fps (every k-th frame when its rate is a
multiple of 30, else resampled), given its subject's body
(:func:`physdyn.refinement.subject_body`: bone lengths from its joints when it has
them) and grounded like the others. Long walks are what W-MPJPE's calibration
needs (see RESULTS.md). With ``--motion``, ``--write`` writes the JSON files to
``benchmarks/accuracy/user/`` and leaves RESULTS.md, whose numbers are those of
``../shared/data``, alone.
"""

from __future__ import annotations

import argparse
import datetime
import functools
import json
import os
import sys
import time
import warnings
from dataclasses import asdict, fields, replace
from pathlib import Path
from typing import Any

import _report  # benchmarks/_report.py, beside this script
import numpy as np

import physdyn
from physdyn.contacts import ContactEstimator, estimate_contacts, labels_from_ground_truth
from physdyn.estimate import EstimatorErrors, ground_motion, simulate
from physdyn.frontend import ESTIMATE_SMOOTHING, ZERO_LAG_SMOOTHING, smooth_motion
from physdyn.metrics import (
    evaluate,
    evaluate_many,
    foot_clearance,
    foot_sliding_steps,
    format_table,
    rte_errors,
)
from physdyn.refinement import RefineWarning, subject_body, substeps

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
OUT = Path(__file__).with_name("accuracy")
CONFIGS = ("paper", "default", "only_angular", "only_linear", "no_scene_no_root")
SEEDS = (0, 1, 2)
FPS = 30.0
PAPER_PLAIN = "paper (speed-rule labels)"
GAP = 0.15  # [m] horizontal clearance between any ground-truth foot point and an object


def refine(*args: Any, **kwargs: Any) -> physdyn.RefinedMotion:
    """``physdyn.refine`` without its weak-support warnings: the tables report each row's
    support (the feet's share of the body weight), and the baselines' is weak by design."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RefineWarning)
        return physdyn.refine(*args, **kwargs)


# ------------------------------------------------------------------ motions
def load_motions(
    quick: bool, extra: tuple[Path, ...] = ()
) -> list[tuple[str, physdyn.Motion, physdyn.Humanoid]]:
    """The real motions, each with its body, on a floor at y = 0 (``extra``: files to add)."""
    walk = _decimate(
        physdyn.formats.read(DATA / "motion" / "cmu_131_01_walk.bvh"), "cmu_131_01_walk"
    )
    dance = physdyn.formats.read(DATA / "motion" / "aistpp_gWA_dance_smpl.pkl")
    dance = _decimate(dance, "aistpp_gWA_dance")
    out = [
        ("cmu_walk", walk, physdyn.Humanoid.from_joints(walk.joints)),
        ("aistpp_dance", dance, physdyn.Humanoid.default()),
    ]
    for path in extra:
        m = _decimate(physdyn.formats.read(path), path.stem)
        out.append((path.stem, m, subject_body(m)))
    if quick:
        out = [(n, m.slice(0, 120), b) for n, m, b in out]
    return [(n, ground_motion(m, b), b) for n, m, b in out]


def _decimate(m: physdyn.Motion, name: str) -> physdyn.Motion:
    """Every k-th frame, k = fps / FPS (the recordings are at 120 and 60 fps); else resampled."""
    k = round(m.fps / FPS)
    if k < 1 or abs(m.fps / k - FPS) > 0.01 * FPS:
        return replace(m.resample(FPS), source=f"{name} ({m.fps:g} fps resampled to {FPS:g})")
    joints = None if m.joints is None else m.joints[::k]
    return replace(
        m,
        poses=m.poses[::k],
        pelvis=m.pelvis[::k],
        joints=joints,
        fps=m.fps / k,
        source=f"{name} ({round(m.fps / k, 2):g} fps)",
    )


# ------------------------------------------------------------------- scenes
def _path_frame(feet: np.ndarray) -> dict[str, Any]:
    """Centroid, principal horizontal direction u, side direction, foot extents along/across."""
    xz = feet.reshape(-1, 3)[:, [0, 2]]
    c = xz.mean(0)
    _, _, Vt = np.linalg.svd(xz - c, full_matrices=False)
    u2 = Vt[0]
    s2 = np.array([-u2[1], u2[0]])
    a, b = (xz - c) @ u2, (xz - c) @ s2
    to3 = lambda v: np.array([v[0], 0.0, v[1]])  # noqa: E731
    return {
        "c": to3(c),
        "u": to3(u2),
        "side": to3(s2),
        "along": (a.min(), a.max()),
        "across": (b.min(), b.max()),
    }


def make_scenes(feet: np.ndarray) -> dict[str, tuple[physdyn.Scene, str]]:
    """The three scenes for one motion, placed from its ground-truth foot points (T, 4, 3).

    Placement rule: every object keeps at least ``GAP`` metres (horizontally)
    from every ground-truth foot point, so the ground truth walks on the floor
    (y = 0) everywhere and is consistent with the scene; the estimate, which is
    off by centimetres to decimetres, may still come close.
    """
    f = _path_frame(feet)
    c, u, side = f["c"], f["u"], f["side"]
    a0, a1 = f["along"]
    b0, b1 = f["across"]
    width = 1.2
    st_origin = c + u * a0 + side * (b1 + GAP + width / 2)
    stairs = physdyn.Scene.stairs(
        step_height=0.17,
        step_depth=0.30,
        n_steps=4,
        width=width,
        origin=tuple(st_origin),
        direction=tuple(u),
        landing=1.0,
    )
    # Step stool on the other side, a low step (platform) beyond the end of the path.
    stool_c = c + u * 0.5 * (a0 + a1) + side * (b0 - GAP - 0.30)
    stool = physdyn.Scene.box(
        lo=tuple(stool_c + [-0.20, 0.0, -0.20]),
        hi=tuple(stool_c + [0.20, 0.45, 0.20]),
        name="step stool",
    )
    step_c = c + u * (a1 + GAP + 0.45)
    step = physdyn.Scene.box(
        lo=tuple(step_c + [-0.40, 0.0, -0.40]), hi=tuple(step_c + [0.40, 0.15, 0.40]), name="step"
    )
    room = physdyn.Scene.compose(physdyn.Scene.flat(), stool, step, name="room")

    def r(v: np.ndarray) -> list[float]:
        return [round(float(x), 3) for x in v]

    scenes = {
        "flat": (physdyn.Scene.flat(), "floor at y = 0"),
        "stairs": (
            stairs,
            f"floor + 4 x 0.17 m stairs (0.30 m treads, {width} m wide, 1 m "
            f"landing) parallel to the path, first riser centred at {r(st_origin)}, "
            f"climbing along {r(u)}, {GAP} m beside the feet",
        ),
        "room": (
            room,
            f"floor + 0.40 x 0.45 x 0.40 m stool centred at {r(stool_c)} ({GAP} m "
            f"on the other side) + 0.80 x 0.15 x 0.80 m step centred at {r(step_c)} "
            f"({GAP} m beyond the end of the path)",
        ),
    }
    mesh = mesh_scene(feet)
    if mesh is not None:
        scenes["mesh"] = mesh
    return scenes


SAMURAI = "samurai_monastry.obj"  # pybullet_data's game scene (y up, metres)


@functools.lru_cache(maxsize=1)
def _samurai() -> tuple[np.ndarray, np.ndarray, Any] | None:
    """The monastery mesh (vertices, faces) and its 0.1 m height map, or None."""
    try:
        import pybullet_data
    except ImportError:
        return None
    path = Path(pybullet_data.getDataPath()) / SAMURAI
    if not path.is_file():
        return None
    import trimesh

    mesh = trimesh.load(str(path), force="mesh", process=False)
    coarse = physdyn.Scene.from_mesh(path, resolution=1250).heightmap()
    return np.asarray(mesh.vertices, float), np.asarray(mesh.faces), coarse


def mesh_scene(feet: np.ndarray) -> tuple[physdyn.Scene, str] | None:
    """The samurai monastery, placed so the ground-truth path lies on one of its floors.

    Search on the mesh's 0.1 m height map, over 4 headings and a 0.5 m grid of
    positions: every ground-truth foot point (every other frame) must fall on
    floor that is flat (height range < 1 mm) within ``GAP`` of it, at the height
    of the spot; among those spots, the one with the most steps, curbs and
    benches (5-60 cm above that floor) within 1 m of the path is taken, so an
    estimate that strays may meet them. The mesh is then moved into the motion's
    frame (that floor at y = 0) and cropped to 3 m around the path. None when
    ``pybullet_data`` (a test dependency) is missing.
    """
    from scipy import ndimage

    data = _samurai()
    if data is None:
        return None
    verts, faces, hm = data
    grid = hm.grid
    dx, dz = hm.spacing
    n = max(1, int(np.ceil(GAP / dx)) + 1)
    flat = ndimage.maximum_filter(grid, 2 * n + 1) - ndimage.minimum_filter(grid, 2 * n + 1)
    flat = flat < 1e-3
    xz = feet[::2].reshape(-1, 3)[:, [0, 2]]
    c = xz.mean(0)
    stride = max(1, round(0.5 / dx))
    gi, gj = np.meshgrid(*(np.arange(0, m, stride) for m in grid.shape), indexing="ij")
    ci, cj = gi.ravel(), gj.ravel()  # candidate spots (grid indices)
    nx, nz = grid.shape
    best: tuple[float, int, int, int] | None = None
    for k in range(4):
        th = k * np.pi / 2
        rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        off = np.unique(np.round(((xz - c) @ rot.T) / [dx, dz]).astype(int), axis=0)
        ok = flat[ci, cj].copy()
        for di, dj in off:
            ii, jj = ci + di, cj + dj
            ok &= (ii >= 0) & (ii < nx) & (jj >= 0) & (jj < nz)
            ii, jj = np.clip(ii, 0, nx - 1), np.clip(jj, 0, nz - 1)
            ok &= flat[ii, jj] & (np.abs(grid[ii, jj] - grid[ci, cj]) < 1e-3)
        cand = np.flatnonzero(ok)
        if not len(cand):
            continue
        span = np.abs(off).max(0) + round(1.2 / dx) + 2
        img = np.zeros(2 * span + 1, dtype=bool)
        img[off[:, 0] + span[0], off[:, 1] + span[1]] = True
        dist = ndimage.distance_transform_edt(~img) * dx
        ring = np.argwhere((dist > GAP + dx) & (dist <= 1.0)) - span
        score = np.zeros(len(cand))
        for di, dj in ring:
            ii = np.clip(ci[cand] + di, 0, nx - 1)
            jj = np.clip(cj[cand] + dj, 0, nz - 1)
            dh = grid[ii, jj] - grid[ci[cand], cj[cand]]
            score += (dh > 0.05) & (dh < 0.6)
        b = int(np.argmax(score))
        if best is None or score[b] > best[0]:
            best = (float(score[b]), k, int(ci[cand[b]]), int(cj[cand[b]]))
    if best is None:
        return None
    _, k, i, j = best
    th = k * np.pi / 2
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    spot = np.array([hm.xs[i], hm.zs[j]])
    floor = float(grid[i, j])
    v = verts.copy()
    v[:, [0, 2]] = c + (verts[:, [0, 2]] - spot) @ rot  # p_path = c + R^T (p_mesh - spot)
    v[:, 1] -= floor
    lo, hi = xz.min(0) - 3.0, xz.max(0) + 3.0
    tri = v[faces][..., [0, 2]]  # (F, 3, 2): faces whose bounding box meets the window
    keep = np.all((tri.min(axis=1) <= hi) & (tri.max(axis=1) >= lo), axis=1)
    extent = float((hi - lo).max())
    scene = physdyn.Scene.from_triangles(
        v, faces[keep], source=SAMURAI, name="samurai monastery", resolution=round(extent / 0.01)
    )
    desc = (
        f"pybullet_data's {SAMURAI} ({int(keep.sum())} faces within 3 m of the path), turned "
        f"by {90 * k} deg and moved so the path lies on its floor at ({spot[0]:.2f}, "
        f"{floor:.2f}, {spot[1]:.2f}) (at y = 0 here), the spot with the most steps and curbs "
        f"(5-60 cm) within 1 m of the path ({best[0]:.0f} cells of 0.1 m)"
    )
    return scene, desc


def check_consistent(scene: physdyn.Scene, feet: np.ndarray) -> float:
    """Max |h(x, z)| under the ground-truth foot points [m] (0 = GT only ever on the floor)."""
    return float(np.abs(scene.height(feet[..., 0], feet[..., 2])).max())


# --------------------------------------------------------------------- runs
def _clean(d: dict[str, float]) -> dict[str, float | None]:
    return {k: (None if not np.isfinite(v) else round(float(v), 4)) for k, v in d.items()}


#: Toe columns of the (T, 4) foot points and labels (left_toe, right_toe).
TOES = (1, 3)
SLIDE_CASES = ("labelled, toe <= slide_gate", "labelled, toe above slide_gate", "not labelled")


def sliding_breakdown(
    feet: np.ndarray,
    labels: np.ndarray,
    gt_feet: np.ndarray,
    gt_labels: np.ndarray,
    scene: physdyn.Scene,
    gate: float,
) -> dict[str, list[float]]:
    """Where a row's foot sliding comes from: its toe steps in ground-truth contact, split.

    Every step t -> t+1 of a toe labelled in contact by the ground truth at t and t+1
    (the samples of ``metrics.foot_sliding``) falls in one case of ``SLIDE_CASES``: the
    labels the row was refined with (``labels``) hold the toe in contact at t and t+1
    and its clearance at t is at most ``gate`` (the QP's no-sliding rows apply), or
    above it, or the labels do not hold it.

    Returns:
        case -> [steps, sum of the row's toe displacement, sum of the ground truth's,
        sum of the row's horizontal displacement ``||(dx, dz)||``, sum of its vertical
        ``|dy|``] [m].
    """
    out = {case: [0.0, 0.0, 0.0, 0.0, 0.0] for case in SLIDE_CASES}
    steps = foot_sliding_steps(feet, contacts=gt_labels) / 1000.0  # (T-1, 2) [m], NaN: no contact
    gt_steps = foot_sliding_steps(gt_feet, contacts=gt_labels) / 1000.0
    for i, k in enumerate(TOES):
        on = np.isfinite(steps[:, i])
        held = (labels[:-1, k] >= 0.5) & (labels[1:, k] >= 0.5)
        p = feet[:, k]
        move = np.diff(p, axis=0)
        low = (p[:-1, 1] - scene.height(p[:-1, 0], p[:-1, 2])) <= gate
        for case, mask in zip(SLIDE_CASES, (held & low, held & ~low, ~held), strict=True):
            m = on & mask
            out[case][0] += float(m.sum())
            out[case][1] += float(steps[m, i].sum())
            out[case][2] += float(gt_steps[m, i].sum())
            out[case][3] += float(np.linalg.norm(move[m][:, [0, 2]], axis=1).sum())
            out[case][4] += float(np.abs(move[m, 1]).sum())
    return out


def rte_axes(root: np.ndarray, gt_root: np.ndarray) -> dict[str, np.ndarray]:
    """Per-frame RTE split into its vertical and horizontal parts [% of the path].

    With ``metrics.rte_errors``' aligned error e and path length L:
    |e_y| / L * 100 and ||(e_x, e_z)|| / L * 100.
    """
    e, length = rte_errors(root, gt_root)
    return {
        "vertical": np.abs(e[:, 1]) / length * 100.0,
        "horizontal": np.linalg.norm(e[:, [0, 2]], axis=-1) / length * 100.0,
    }


def run_sequence(
    name: str,
    gt: physdyn.Motion,
    body: physdyn.Humanoid,
    scene: physdyn.Scene,
    est: physdyn.Motion,
    configs: tuple[str, ...],
    gt_contacts: bool = True,
    unscored: np.ndarray | None = None,
) -> dict[str, Any]:
    """All rows of one (motion, scene): joints, metrics, diagnostics.

    ``unscored``: frames whose ground-truth labels are cleared (:func:`gt_labels_of`).

    ``gt_contacts`` adds the row "default (GT contacts)" when ``default`` is run, and
    ``PAPER_PLAIN`` (``paper`` given the labels of the speed rule alone, without
    ``ContactEstimator.landing_lead``, ``stance_ratio`` and ``still_time``) when ``paper``
    is.
    """
    fps = gt.fps
    qg = body.q_from_smpl(gt.poses, gt.pelvis)
    Pg = body.point_positions(qg)
    gt_joints, gt_labels = Pg[:, :24], gt_labels_of(Pg[:, 24:], scene, unscored)
    Pe = body.point_positions(body.q_from_smpl(est.poses, est.pelvis))
    est_labels = estimate_contacts(Pe[:, 24:], fps, scene)
    rows: dict[str, Any] = {}
    seqs: dict[str, dict[str, Any]] = {}
    diagnosis: dict[str, dict[str, Any]] = {}
    gate = physdyn.Config.default().slide_gate or np.inf

    def add(
        row: str,
        joints: np.ndarray,
        feet: np.ndarray,
        extra: dict[str, Any] | None = None,
        labels: np.ndarray = est_labels,
    ) -> None:
        # Exact sole points of the body (not approximated from the joints).
        metrics = evaluate(
            joints,
            gt_joints,
            fps,
            scene=scene,
            contacts=gt_labels,
            pred_feet=feet,
            gt_feet=Pg[:, 24:],
        )
        rows[row] = {"metrics": _clean(metrics), **(extra or {})}
        seqs[row] = {
            "pred": joints,
            "gt": gt_joints,
            "contacts": gt_labels,
            "scene": scene,
            "pred_feet": feet,
            "gt_feet": Pg[:, 24:],
        }
        diagnosis[row] = {
            "sliding": sliding_breakdown(feet, labels, Pg[:, 24:], gt_labels, scene, gate),
            "rte": rte_axes(joints[:, 0], gt_joints[:, 0]),
        }

    add("ground truth", gt_joints, Pg[:, 24:], labels=gt_labels)
    add("input", Pe[:, :24], Pe[:, 24:])
    # None: refine estimates the labels itself, as `physdyn refine` does (with
    # Config.tilt_correction again on the tilted body).
    runs: list[tuple[str, str, np.ndarray | None]] = [(c, c, None) for c in configs]
    if gt_contacts and "default" in configs:  # what better labels would buy (not the paper's)
        runs.append(("default (GT contacts)", "default", gt_labels))
    if gt_contacts and "paper" in configs:  # the baseline on the labels it was measured with
        speed_rule = ContactEstimator(landing_lead=0.0, stance_ratio=None, still_time=None)
        plain = estimate_contacts(Pe[:, 24:], fps, scene, speed_rule)
        runs.append((PAPER_PLAIN, "paper", plain))
    for row_name, cfg_name, labels in runs:
        cfg = physdyn.Config.preset(cfg_name)
        t0 = time.perf_counter()
        res = refine(est, body=body, scene=scene, config=cfg, contacts=labels, progress=False)
        wall = time.perf_counter() - t0
        pts = body.point_positions(res.q)[:, 24:]
        diag = res.physics(scene)
        diag["flight_impulse_share"] = flight_impulse_share(res.contact_forces, gt_labels)
        diag["joint_sphere_depth_mm"] = joint_sphere_depth(res, scene)
        codes, counts = np.unique(res.status, return_counts=True)
        add(
            row_name,
            res.joints,
            pts,
            {
                "physics": _clean(diag),
                "status_counts": {str(int(k)): int(v) for k, v in zip(codes, counts, strict=True)},
                "wall_s": round(wall, 2),
                "frames_per_s": round(len(res.q) / wall, 1),
            },
            labels=res.contact_labels,
        )
    return {
        "rows": rows,
        "seqs": seqs,
        "diagnosis": diagnosis,
        "labels_in_contact_pct": {
            "estimated_from_input": (est_labels >= 0.5).mean(0).round(3).tolist(),
            "ground_truth": gt_labels.mean(0).round(3).tolist(),
        },
    }


def flight_frames(gt_labels: np.ndarray) -> np.ndarray:
    """(T,) bool: frames where no point of the (T, 4) ground-truth labels is in contact."""
    return ~(gt_labels >= 0.5).any(axis=1)


def flight_impulse_share(forces: np.ndarray, gt_labels: np.ndarray) -> float:
    """Share of the vertical contact impulse applied while the ground truth is in the air.

    Args:
        forces: (T, 4, 3) refined contact forces [N].
        gt_labels: (T, 4) ground-truth labels; flight: :func:`flight_frames`.

    Returns:
        sum over flight frames of sum_k f_ky, over the same sum over all frames;
        nan when the ground truth never leaves the ground.
    """
    flight = flight_frames(gt_labels)
    if not flight.any():
        return float("nan")
    fy = np.clip(forces[..., 1], 0.0, None).sum(axis=1)
    return float(fy[flight].sum() / max(fy.sum(), 1e-12))


DIAG_ROWS = ("ground truth", "input", "paper", "default", "default (GT contacts)")


def diagnosis_tables(runs: dict[tuple[str, int], Any]) -> str:
    """Sliding by case and RTE by axis, pooled over the sequences of one scene."""
    lines = [
        "| row | case (toe steps in GT contact) | share | row's mean step (mm) | "
        "its horizontal part | its vertical part | GT's mean step (mm) | "
        "contribution to sliding (mm) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    rte_lines = ["| row | RTE | vertical part | horizontal part |", "|---|---|---|---|"]
    for row in DIAG_ROWS:
        diags = [r["diagnosis"][row] for r in runs.values() if row in r["diagnosis"]]
        if not diags:
            continue
        total = sum(d["sliding"][case][0] for d in diags for case in SLIDE_CASES)
        for case in SLIDE_CASES:
            n, step, gt_step, hor, vert = (
                sum(d["sliding"][case][i] for d in diags) for i in range(5)
            )
            if n == 0:
                continue
            lines.append(
                f"| {row} | {case} | {n / total * 100:.0f} % | {step / n * 1000:.1f} | "
                f"{hor / n * 1000:.1f} | {vert / n * 1000:.1f} | "
                f"{gt_step / n * 1000:.1f} | {step / total * 1000:.2f} |"
            )
        if row == "ground truth":  # its RTE is 0
            continue
        vert = np.concatenate([d["rte"]["vertical"] for d in diags])
        hor = np.concatenate([d["rte"]["horizontal"] for d in diags])
        rte_lines.append(
            f"| {row} | {np.hypot(vert, hor).mean():.2f} | {vert.mean():.2f} | {hor.mean():.2f} |"
        )
    return "\n".join(lines) + "\n\n" + "\n".join(rte_lines) + "\n\n" + sliding_rules_table(runs)


def sliding_rules_table(runs: dict[tuple[str, int], Any]) -> str:
    """Foot sliding under DESIGN.md §8's two contact rules, pooled over the sequences.

    With labels (the benchmark's: the 5 cm rule on the ground truth's sole points)
    and without them, where a toe step counts as contact when the ground truth's
    toe moves less than 1 cm over it.
    """
    out = [
        "| row | foot sliding, GT labels (5 cm rule; the tables above) | "
        "foot sliding, GT toe moving < 1 cm per frame (no labels) |",
        "|---|---|---|",
    ]
    vals: dict[str, tuple[float, float]] = {}
    for row in DIAG_ROWS:
        seqs = [r["seqs"][row] for r in runs.values() if row in r["seqs"]]
        if not seqs:
            continue
        labelled = evaluate_many(seqs, fps=FPS)["foot_sliding"]
        still = evaluate_many([{**q, "contacts": None} for q in seqs], fps=FPS)["foot_sliding"]
        vals[row] = (labelled, still)
        out.append(f"| {row} | {labelled:.1f} | {still:.1f} |")
    if "input" in vals and "default" in vals:
        pairs = zip(vals["input"], vals["default"], strict=True)
        change = [100.0 * (d / i - 1.0) for i, d in pairs]
        out.append(f"| `default` vs input | {change[0]:+.0f} % | {change[1]:+.0f} % |")
    if {"input", "default", "ground truth"} <= set(vals):
        triples = zip(vals["input"], vals["default"], vals["ground truth"], strict=True)
        removed = [100.0 * (i - d) / (i - g) for i, d, g in triples]
        out.append(
            f"| `default`: share of the input's excess over the ground truth removed | "
            f"{removed[0]:.0f} % | {removed[1]:.0f} % |"
        )
    return "\n".join(out)


# ------------------------------------------------------------------ report
TARGETS = (
    ("foot sliding -75 %", lambda i, d: d["foot_sliding"] <= 0.25 * i["foot_sliding"]),
    ("frames with penetration <= 10 %", lambda i, d: d["penetration_pct"] <= 10.0),
    ("W-MPJPE lower", lambda i, d: d["W-MPJPE"] < i["W-MPJPE"]),
    ("RTE lower", lambda i, d: d["RTE"] < i["RTE"]),
    ("MPJPE at most +5 %", lambda i, d: d["MPJPE"] <= 1.05 * i["MPJPE"]),
    ("PA-MPJPE at most +5 %", lambda i, d: d["PA-MPJPE"] <= 1.05 * i["PA-MPJPE"]),
)
#: The metric each target reads, shown with 4 significant digits beside its verdict.
TARGET_KEYS = ("foot_sliding", "penetration_pct", "W-MPJPE", "RTE", "MPJPE", "PA-MPJPE")
PAPER_4DH = {
    "MPJPE": 128.0,
    "PA-MPJPE": 52.0,
    "W-MPJPE": 830.0,
    "RTE": 1.2,
    "jitter": 7.3,
    "foot_sliding": 14.0,
    "penetration_pct": 85.0,
}


def target_lines(agg: dict[str, dict[str, float]]) -> list[str]:
    i, d = agg["input"], agg["default"]
    out = []
    for (label, ok), key in zip(TARGETS, TARGET_KEYS, strict=True):
        verdict = "met" if ok(i, d) else "NOT met"
        out.append(f"{label}: **{verdict}** ({i[key]:.4g} -> {d[key]:.4g})")
    return out


def _mean_or_none(vals: list[float | None]) -> float | None:
    v = [x for x in vals if x is not None]
    return float(np.mean(v)) if v else None


def _max_or_none(vals: list[float | None]) -> float | None:
    v = [x for x in vals if x is not None]
    return float(np.max(v)) if v else None


#: A foot is planted over a step when both its sole points move less than this [m].
PLANTED_STEP = 0.005


CLEAN_ROWS = (
    ("`default`", physdyn.Config.default()),
    ("`default`, `tilt_correction` off", replace(physdyn.Config.default(), tilt_correction=False)),
    ("`paper`", physdyn.Config.paper()),
)


def clean_input_table(motions: list[tuple[str, physdyn.Motion, physdyn.Humanoid]]) -> str:
    """The ground truth itself refined (flat floor, labels estimated by ``refine``).

    What a user refining motion capture gets: how far each row moves a clean motion
    from itself, and how physical the result is.
    """
    keys = ("MPJPE", "PA-MPJPE", "W-MPJPE", "jitter", "foot_sliding", "above_mm")
    phys = ("weight_share_mean", "root_force_mean", "airborne_share")
    lines = [
        "| motion | row | " + " | ".join(keys + phys) + " |",
        "|" + "---|" * (len(keys) + len(phys) + 2),
    ]
    for name, gt, body in motions:
        truth = flat_truth(gt, body)
        itself = {**truth, "pred": truth["gt"], "pred_feet": truth["gt_feet"]}
        rows = [("the ground truth", itself, None)]
        for label, config in CLEAN_ROWS:
            item, res = _refined_item(gt, body, truth, config)
            rows.append((label, item, res.physics(truth["scene"])))
        for label, item, d in rows:
            m = evaluate_many([item], fps=FPS)
            cells = [f"{0.0 if abs(m[k]) < 1e-6 else m[k]:.3g}" for k in keys]  # GT: 1e-13
            cells += ["", "", ""] if d is None else [f"{d[k]:.3g}" for k in phys]
            lines.append(f"| {name} | {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def planted_feet_table(motions: list[tuple[str, physdyn.Motion, physdyn.Humanoid]]) -> str:
    """How high the ground truth's planted feet stand above the floor (flat scene).

    A (frame, foot) sample counts when both of the foot's sole points move less
    than :data:`PLANTED_STEP` to the next frame; its height is the lower of the two.
    """
    lines = [
        "| motion | planted samples | lowest sole point: median (mm) | 90th percentile (mm) "
        "| above 1 cm | heel: median (mm) | toe: median (mm) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, gt, body in motions:
        feet = body.point_positions(body.q_from_smpl(gt.poses, gt.pelvis))[:, 24:]
        step = np.linalg.norm(np.diff(feet, axis=0), axis=2)  # (T-1, 4)
        low, heel, toe = [], [], []
        for h, t in ((0, 1), (2, 3)):
            still = (step[:, h] < PLANTED_STEP) & (step[:, t] < PLANTED_STEP)
            y = feet[:-1][still][:, [h, t], 1]
            low.append(y.min(axis=1))
            heel.append(y[:, 0])
            toe.append(y[:, 1])
        lo, he, to = (1000.0 * np.concatenate(x) for x in (low, heel, toe))
        if lo.size == 0:
            continue
        lines.append(
            f"| {name} | {lo.size} | {np.median(lo):.1f} | {np.percentile(lo, 90):.1f} | "
            f"{100.0 * np.mean(lo > 10.0):.0f} % | {np.median(he):.1f} | {np.median(to):.1f} |"
        )
    return "\n".join(lines)


def joint_sphere_depth(res: physdyn.RefinedMotion, scene: physdyn.Scene) -> float:
    """The deepest any joint's sphere ends inside the scene over the motion [mm] (0: none).

    A joint's depth is its radius less the scene's signed distance of its centre
    (:meth:`physdyn.Scene.signed_distance`: the mesh's, which sees a riser's side).
    """
    body = res.body
    joints = body.point_positions(res.q)[:, :24]
    sd = scene.signed_distance(joints.reshape(-1, 3)).reshape(joints.shape[:2])
    return 1000.0 * max(0.0, float(np.max(body.joint_radius[None, :] - sd)))


def diag_table(per_scene: dict[str, dict[tuple[str, int], Any]], motions: list[str]) -> str:
    """Physics diagnostics of ``paper`` and ``default``: means over the seeds (the joint
    spheres' depth: the seeds' deepest)."""
    keys = (
        "root_force_mean",
        "root_force_max",
        "root_torque_mean",
        "friction_violation",
        "weight_share_mean",
        "weight_share_max",
        "force_above_1cm",
        "airborne_share",
        "root_force_airborne",
        "joint_sphere_depth_mm",
    )
    lines = [
        "| scene | motion | preset | " + " | ".join(keys) + " | solver statuses (all seeds) |",
        "|" + "---|" * (len(keys) + 4),
    ]
    for sc, runs in per_scene.items():
        for m in motions:
            for cfg in ("paper", "default"):
                rs = [r["rows"][cfg] for (mm, _), r in runs.items() if mm == m]
                cells = []
                for k in keys:
                    values = [r["physics"].get(k) for r in rs]
                    deepest = k == "joint_sphere_depth_mm"
                    v = _max_or_none(values) if deepest else _mean_or_none(values)
                    cells.append("n/a" if v is None else f"{v:.3g}")
                counts: dict[str, int] = {}
                for r in rs:
                    for code, n in r["status_counts"].items():
                        counts[code] = counts.get(code, 0) + n
                lines.append(f"| {sc} | {m} | {cfg} | " + " | ".join(cells) + f" | {counts} |")
    return "\n".join(lines)


#: Depths [m] beyond which a sole point counts as penetrating in :func:`penetration_table`.
PENETRATION_TOLERANCES = (0.0, 0.001, 0.005)


def penetration_table(per_scene: dict[str, dict[tuple[str, int], Any]]) -> str:
    """Frames with a sole point in the scene, by how deep it must be and how depth is read.

    DESIGN.md §8 counts a frame when its lowest sole point is below the surface at all,
    by the vertical clearance ``c = y - h(x, z)`` (``penetration_pct``). Beside a riser
    that clearance is the height of the step above the point, so a toe 1 mm into a
    stair's side counts as deep as the step is high; the true depth is the scene's
    signed distance (:meth:`physdyn.Scene.signed_distance`). Pooled over the motions and
    seeds, frame-weighted.
    """
    heads = [f"c < -{1000 * d:g} mm" if d else "c < 0 (DESIGN.md)" for d in PENETRATION_TOLERANCES]
    lines = [
        "| scene | row | "
        + " | ".join(f"% frames, {h}" for h in heads)
        + " | % frames, inside by > 1 mm (signed distance) | deepest c (mm) "
        "| deepest inside (mm) |",
        "|" + "---|" * (len(heads) + 5),
    ]
    for sc, runs in per_scene.items():
        for row in ("ground truth", "input", "default"):
            seqs = [r["seqs"][row] for r in runs.values()]  # each with its own placement
            c = np.concatenate([foot_clearance(q["pred_feet"], q["scene"]) for q in seqs])
            sd = np.concatenate(
                [q["scene"].signed_distance(q["pred_feet"]).min(axis=1) for q in seqs]
            )
            cells = [f"{100 * np.mean(c < -d):.1f}" for d in PENETRATION_TOLERANCES]
            cells += [
                f"{100 * np.mean(sd < -0.001):.1f}",
                f"{1000 * max(0.0, -float(c.min())):.1f}",
                f"{1000 * max(0.0, -float(sd.min())):.1f}",
            ]
            lines.append(f"| {sc} | {row} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


CAL_KEYS = ("MPJPE", "PA-MPJPE", "W-MPJPE", "RTE", "jitter", "foot_sliding", "penetration_pct")


def _cal_row(label: str, v: dict[str, float]) -> str:
    cells = []
    for k in CAL_KEYS:
        inside = 0.7 * PAPER_4DH[k] <= v[k] <= 1.3 * PAPER_4DH[k]
        cells.append(f"{v[k]:.3g}" + ("" if inside else " ✗"))
    return f"| {label} | " + " | ".join(cells) + " |"


def calibration_table(rows: list[tuple[str, dict[str, float]]]) -> str:
    """The error model's statistics against the paper's 4D-Humans row (✗ = outside ±30 %)."""
    lines = ["| | " + " | ".join(CAL_KEYS) + " |", "|" + "---|" * (len(CAL_KEYS) + 1)]
    lines.append(
        "| paper's 4D-Humans (MoviCam) | "
        + " | ".join(f"{PAPER_4DH[k]:g}" for k in CAL_KEYS)
        + " |"
    )
    lines.append(
        "| ±30 % band | "
        + " | ".join(f"{0.7 * PAPER_4DH[k]:.3g}–{1.3 * PAPER_4DH[k]:.3g}" for k in CAL_KEYS)
        + " |"
    )
    lines += [_cal_row(label, v) for label, v in rows]
    return "\n".join(lines)


#: Error-model variants of the trade-off table: each raises W-MPJPE one way.
SWEEP = (
    ("default `EstimatorErrors()`", {}),
    ("depth_drift 0.05", {"depth_drift": 0.05}),
    ("depth_drift 0.10", {"depth_drift": 0.10}),
    ("depth_drift 0.20", {"depth_drift": 0.20}),
    ("depth_drift 0.10, depth_drift_time 1 s", {"depth_drift": 0.10, "depth_drift_time": 1.0}),
    ("root_rot_corr_deg 25", {"root_rot_corr_deg": 25.0}),
    ("root_rot_corr_deg 35", {"root_rot_corr_deg": 35.0}),
    ("camera_motion_scale 4", {"camera_motion_scale": 4.0}),
    ("slam_tracking off (key frames only)", {"slam_tracking": False}),
)


#: Length of the chained walk of the calibration check [s] (the TUM camera allows 18.6 s).
CHAIN_SECONDS = 16.0


def steady_cycle(motion: physdyn.Motion) -> tuple[int, int]:
    """Frames [a, b) of one gait cycle in the middle half of a walk.

    Of the frame pairs 0.9-1.4 s apart, the one whose joint rotations (mean
    geodesic angle over the 23 joints) and pelvis velocities match best, so that
    b can follow b - 1 as a continues from a - 1.
    """
    from scipy.spatial.transform import Rotation

    T, fps = motion.n_frames, motion.fps
    R = Rotation.from_rotvec(motion.poses[:, 1:].reshape(-1, 3))
    R = R.as_matrix().reshape(T, 23, 3, 3)
    vel = np.diff(motion.pelvis, axis=0) * fps
    best, pair = np.inf, (0, 0)
    for a in range(T // 4, 3 * T // 4):
        for b in range(a + round(0.9 * fps), min(a + round(1.4 * fps), 3 * T // 4)):
            cos = (np.einsum("jik,jik->j", R[a], R[b]) - 1.0) / 2.0
            angle = np.arccos(np.clip(cos, -1.0, 1.0)).mean()
            score = angle + 0.2 * np.linalg.norm(vel[a] - vel[b])  # 5 m/s per rad
            if score < best:
                best, pair = score, (a, b)
    return pair


def chained_walk(motion: physdyn.Motion, seconds: float) -> tuple[physdyn.Motion, np.ndarray]:
    """The steady gait cycle of a real walk (:func:`steady_cycle`) repeated to ``seconds``.

    Each copy of frames [a, b) is placed where the previous one ended horizontally;
    poses, headings and heights are the recording's own, so the walk goes straight
    on (each seam undoes the cycle's small turn, 0.6 degrees on CMU 131_01) and every
    copy's feet stand where the recording's do. The seams are jerks: frame a follows
    b - 1 where the recording has frame b, 11 degrees away per joint on average and
    its pelvis 5.7 cm lower, which puts the chained ground truth's jitter at 48
    against the recording's 15. Spreading that height difference over the cycle
    instead (the earlier version) floated one foot 3.2 cm above the floor in every
    stance, which kept its toe out of the 5 cm labels; spreading the rotations
    made the planted feet slide (4.7 -> 13.7 mm).

    For the calibration check: the recordings here are too short for W-MPJPE's
    100-frame windows to travel as far as the paper's walks do.

    Returns:
        The chained motion and its seams: the frames that follow a seam (the step
        into each is not motion).
    """
    a, b = steady_cycle(motion)
    step = (motion.pelvis[b] - motion.pelvis[a]) * np.array([1.0, 0.0, 1.0])
    rel = motion.pelvis[a:b] - motion.pelvis[a] * np.array([1.0, 0.0, 1.0])
    copies = int(np.ceil(seconds * motion.fps / (b - a)))
    n = round(seconds * motion.fps)
    seams = np.arange(1, copies) * (b - a)
    chained = physdyn.Motion(
        poses=np.concatenate([motion.poses[a:b]] * copies)[:n],
        pelvis=np.concatenate([rel + k * step for k in range(copies)])[:n],
        fps=motion.fps,
        source=f"{motion.source}: frames {a}-{b} chained to {seconds:g} s",
    )
    return chained, seams[seams < n]


def flat_truth(
    gt: physdyn.Motion, body: physdyn.Humanoid, unscored: np.ndarray | None = None
) -> dict[str, Any]:
    """The ground-truth fields of an ``evaluate_many`` item on the flat floor: gt,
    contacts (:func:`gt_labels_of`), scene, gt_feet."""
    scene = physdyn.Scene.flat()
    Pg = body.point_positions(body.q_from_smpl(gt.poses, gt.pelvis))
    return {
        "gt": Pg[:, :24],
        "contacts": gt_labels_of(Pg[:, 24:], scene, unscored),
        "scene": scene,
        "gt_feet": Pg[:, 24:],
    }


def flat_cases(
    motions: list[tuple[str, physdyn.Motion, physdyn.Humanoid]],
    seeds: tuple[int, ...],
    params: EstimatorErrors | None = None,
    unscored: np.ndarray | None = None,
) -> list[tuple[physdyn.Humanoid, physdyn.Motion, np.ndarray, dict[str, Any]]]:
    """The simulated estimates on the flat floor, one per motion and seed.

    ``unscored``: frames whose ground-truth labels are cleared (:func:`gt_labels_of`).

    Returns:
        (body, estimate, the estimate's 28 points (T, 28, 3), the ground-truth fields of
        an ``evaluate_many`` item: gt, contacts, scene, gt_feet).
    """
    cases = []
    for _, gt, body in motions:
        truth = flat_truth(gt, body, unscored)
        for seed in seeds:
            est = simulate(gt, body, seed=seed, params=params or EstimatorErrors()).motion
            Pe = body.point_positions(body.q_from_smpl(est.poses, est.pelvis))
            cases.append((body, est, Pe, truth))
    return cases


def input_metrics(
    motions: list[tuple[str, physdyn.Motion, physdyn.Humanoid]],
    params: EstimatorErrors,
    seeds: tuple[int, ...],
    unscored: np.ndarray | None = None,
) -> dict[str, float]:
    """The estimates' metrics on the flat floor, pooled over motions and seeds."""
    return _inputs_pooled(flat_cases(motions, seeds, params, unscored))


#: A chained walk: (name, motion, body, frames whose ground-truth labels are cleared).
Chain = tuple[str, physdyn.Motion, physdyn.Humanoid, np.ndarray]


def chained_cmu_walk(motions: list[tuple[str, physdyn.Motion, physdyn.Humanoid]]) -> Chain:
    """The CMU walk's steady cycle chained to ``CHAIN_SECONDS``, grounded, with its body.

    The last item is the frames after the seams: their ground-truth labels are
    cleared (:func:`gt_labels_of`), so foot sliding does not count the seams' jumps.
    """
    name, walk, body = next(m for m in motions if m[0] == "cmu_walk")
    chained, seams = chained_walk(walk, CHAIN_SECONDS)
    return f"{name}_chained", ground_motion(chained, body), body, seams


def gt_labels_of(
    feet: np.ndarray, scene: physdyn.Scene, unscored: np.ndarray | None = None
) -> np.ndarray:
    """Ground-truth labels by the 5 cm rule, cleared at the ``unscored`` frames.

    A step t -> t + 1 counts for foot sliding when both frames are labelled, so
    clearing frame s leaves out the steps into and out of it.
    """
    labels = labels_from_ground_truth(feet, scene)
    if unscored is not None:
        labels[np.asarray(unscored, dtype=np.intp)] = 0.0
    return labels


def long_walk_table(chain: Chain, seeds: tuple[int, ...]) -> str:
    """The error model on the chained walk (:func:`chained_cmu_walk`), inputs only."""
    name, chained, body, unscored = chain
    pelvis = chained.pelvis[:, [0, 2]]
    path = np.linalg.norm(np.diff(pelvis, axis=0), axis=1).sum()
    rows = [
        (
            f"chained walk, {label}",
            input_metrics(
                [(name, chained, body)], replace(EstimatorErrors(), **kw), seeds, unscored
            ),
        )
        for label, kw in (
            ("default `EstimatorErrors()`", {}),
            ("depth_drift 0.05", {"depth_drift": 0.05}),
        )
    ]
    (_, d), (_, drift) = rows
    lo, hi = 0.7 * PAPER_4DH["foot_sliding"], 1.3 * PAPER_4DH["foot_sliding"]
    where = (
        "inside"
        if lo <= d["foot_sliding"] <= hi
        else "above"
        if d["foot_sliding"] > hi
        else "below"
    )
    summary = (
        f"On it W-MPJPE is {d['W-MPJPE']:.0f} mm ({drift['W-MPJPE']:.0f} with depth_drift "
        f"0.05; the band starts at {0.7 * PAPER_4DH['W-MPJPE']:.0f}) at RTE {d['RTE']:.2f} % "
        f"({drift['RTE']:.2f}), and its input's foot sliding, {d['foot_sliding']:.1f} mm, is "
        f"{where} the band ({lo:.1f}–{hi:.1f})."
    )
    return f"{chained.source}, {path:.1f} m of path:\n\n{calibration_table(rows)}\n\n{summary}"


def long_walk_refined(chain: Chain, seeds: tuple[int, ...]) -> str:
    """``paper`` and ``default`` on the chained walk's estimates, flat floor, with targets."""
    name, motion, body, unscored = chain
    runs = [
        run_sequence(
            name,
            motion,
            body,
            physdyn.Scene.flat(),
            simulate(motion, body, seed=seed, params=EstimatorErrors()).motion,
            ("paper", "default"),
            gt_contacts=False,
            unscored=unscored,
        )
        for seed in seeds
    ]
    rows = {row: evaluate_many([r["seqs"][row] for r in runs], fps=FPS) for row in runs[0]["rows"]}
    targets = "; ".join(target_lines(rows))
    return f"{format_table(rows, markdown=True)}\n\nTargets for `default` vs input: {targets}."


def _inputs_pooled(cases: list[tuple[Any, Any, np.ndarray, dict[str, Any]]]) -> dict[str, float]:
    seqs = [{**truth, "pred": Pe[:, :24], "pred_feet": Pe[:, 24:]} for _, _, Pe, truth in cases]
    return evaluate_many(seqs, fps=FPS)


def sweep_table(
    motions: list[tuple[str, physdyn.Motion, physdyn.Humanoid]], seeds: tuple[int, ...]
) -> str:
    """W-MPJPE against RTE and MPJPE as the error model's knobs are turned (inputs only)."""
    rows = [
        (label, input_metrics(motions, replace(EstimatorErrors(), **kw), seeds))
        for label, kw in SWEEP
    ]
    return calibration_table(rows)


#: Refinement knobs that move foot sliding or RTE, each from ``Config.default()``.
CONFIG_SWEEP = (
    ("`default`", {}),
    ("tilt_correction off", {"tilt_correction": False}),
    ("foot_lock 0 (off)", {"foot_lock": 0.0}),
    ("foot_lock 0.5", {"foot_lock": 0.5}),
    ("foot_lock 1", {"foot_lock": 1.0}),
    ("slide_gate 0.05 m", {"slide_gate": 0.05}),
    ("slide_gate 0.08 m", {"slide_gate": 0.08}),
    ("slide_gate None (the label alone)", {"slide_gate": None}),
    ("slide_release 0.01 s", {"slide_release": 0.01}),
    ("slide_release 0.03 s", {"slide_release": 0.03}),
    ("w_hover 0 (off)", {"w_hover": 0.0}),
    ("w_hover 10", {"w_hover": 10.0}),
    ("w_hover 30", {"w_hover": 30.0}),
    ("w_hover 100", {"w_hover": 100.0}),
    ("w_touch 10", {"w_touch": 10.0}),
    ("w_touch 30", {"w_touch": 30.0}),
    ("touch_lead 0", {"touch_lead": 0.0}),
    ("touch_range 0.15 m", {"touch_range": 0.15}),
    ("touch_range 0.5 m", {"touch_range": 0.5}),
    ("ground_reference off", {"ground_reference": False}),
    ("ground_smoothing 0.1 s", {"ground_smoothing": 0.1}),
    ("ground_smoothing 0.5 s", {"ground_smoothing": 0.5}),
    ("ground_smoothing 2 s", {"ground_smoothing": 2.0}),
    ("w_drift 100", {"w_drift": 100.0}),
    ("w_drift 400", {"w_drift": 400.0}),
)
#: The same, refined on the ground truth's labels (the 5 cm rule the metrics score on)
#: instead of labels estimated from the input: what better contact labels would buy.
GT_LABEL_SWEEP = (
    ("`default`, the ground truth's labels", {}),
    ("slide_gate 0.08 m, the ground truth's labels", {"slide_gate": 0.08}),
    ("slide_gate None, the ground truth's labels", {"slide_gate": None}),
)


def _refined_item(
    est: physdyn.Motion,
    body: physdyn.Humanoid,
    truth: dict[str, Any],
    config: physdyn.Config | None = None,
    contacts: np.ndarray | None = None,
) -> tuple[dict[str, Any], Any]:
    """``refine`` an estimate on its case's scene: the ``evaluate_many`` item and the result.

    ``truth`` is a :func:`flat_cases` case's ground-truth fields; the item scores the
    refined joints and the body's own sole points against them.
    """
    res = refine(
        est, body=body, scene=truth["scene"], config=config, contacts=contacts, progress=False
    )
    pts = body.point_positions(res.q)[:, 24:]
    return {**truth, "pred": res.joints, "pred_feet": pts}, res


def config_sweep_table(
    motions: list[tuple[str, physdyn.Motion, physdyn.Humanoid]], seeds: tuple[int, ...]
) -> str:
    """`default` with one knob changed: its metrics and the targets it meets (flat floor)."""
    cases = flat_cases(motions, seeds)
    inp = _inputs_pooled(cases)
    keys = ("MPJPE", "PA-MPJPE", "W-MPJPE", "RTE", "foot_sliding", "penetration_pct")
    lines = [
        "| | " + " | ".join(keys) + " | targets met |",
        "|---" * (len(keys) + 2) + "|",
        "| input | " + " | ".join(f"{inp[k]:.3g}" for k in keys) + " | |",
    ]
    runs = [(label, kw, False) for label, kw in CONFIG_SWEEP]
    runs += [(label, kw, True) for label, kw in GT_LABEL_SWEEP]
    for label, kw, gt_labels in runs:
        cfg = replace(physdyn.Config.default(), **kw)
        seqs = []
        for body, est, _, truth in cases:
            labels = truth["contacts"] if gt_labels else None
            seqs.append(_refined_item(est, body, truth, cfg, labels)[0])
        m = evaluate_many(seqs, fps=FPS)
        met = [name for name, ok in TARGETS if ok(inp, m)]
        lines.append(
            f"| {label} | " + " | ".join(f"{m[k]:.3g}" for k in keys) + f" | {len(met)} of "
            f"{len(TARGETS)} |"
        )
    return "\n".join(lines)


#: The error model of a raw per-frame track: no temporal smoothing (4D-Humans run frame
#: by frame), its white noise raised until the input's jitter is the real PHALP walk's
#: (204; the default model's 7.3 is the paper's, for estimates smoothed by their tracker).
RAW_TRACK_ERRORS = replace(
    EstimatorErrors(),
    output_smoothing=0.0,
    joint_rot_white_deg=1.0,
    root_rot_white_deg=0.7,
    depth_jitter=0.016,
    lateral_jitter=0.004,
)
#: Front-end smoothings compared on raw tracks: (row, smooth_motion's arguments or None).
SMOOTHINGS = (
    ("none (raw)", None),
    ("causal 1 Hz (`ESTIMATE_SMOOTHING`, `--smooth auto`)", (*ESTIMATE_SMOOTHING, False)),
    ("zero-lag 1 Hz", (1.0, 0.7, True)),
    ("zero-lag 1.5 Hz (`ZERO_LAG_SMOOTHING`, `--smooth zero-lag`)", (*ZERO_LAG_SMOOTHING, True)),
    ("zero-lag 2 Hz", (2.0, 0.7, True)),
)


def _raw_errors() -> str:
    """The fields of :data:`RAW_TRACK_ERRORS` that differ from ``EstimatorErrors()``."""
    base = EstimatorErrors()
    return ", ".join(
        f"{f.name} {getattr(RAW_TRACK_ERRORS, f.name):g}"
        for f in fields(EstimatorErrors)
        if getattr(RAW_TRACK_ERRORS, f.name) != getattr(base, f.name)
    )


def smoothing_table(
    motions: list[tuple[str, physdyn.Motion, physdyn.Humanoid]], seeds: tuple[int, ...]
) -> str:
    """Front-end smoothings of simulated raw tracks, scored on the ground truth.

    The estimates of :data:`RAW_TRACK_ERRORS` on the flat floor, smoothed as each row
    of :data:`SMOOTHINGS` says, then refined with ``default``: the smoothed input's
    metrics and the refined motion's.
    """
    cases = flat_cases(motions, seeds, RAW_TRACK_ERRORS)
    keys = ("MPJPE", "PA-MPJPE", "W-MPJPE", "RTE", "jitter", "foot_sliding")
    head = " | ".join(f"input {k}" for k in keys) + " | " + " | ".join(keys)
    lines = [
        f"| smoothing | {head} | penetration_pct | weight_share_mean | root_force_mean (N) |",
        "|---" * (2 * len(keys) + 4) + "|",
    ]
    for label, args in SMOOTHINGS:
        ins, outs, phys = [], [], []
        for body, est, _, truth in cases:
            if args is not None:
                cutoff, beta, zero_lag = args
                est = smooth_motion(est, cutoff, beta, zero_lag=zero_lag)
            pts = body.point_positions(body.q_from_smpl(est.poses, est.pelvis))
            ins.append({**truth, "pred": pts[:, :24], "pred_feet": pts[:, 24:]})
            item, res = _refined_item(est, body, truth)
            outs.append(item)
            d = res.physics(truth["scene"])
            phys.append((len(res.q), d["weight_share_mean"], d["root_force_mean"]))
        i, o = evaluate_many(ins, fps=FPS), evaluate_many(outs, fps=FPS)
        n, share, root = np.array(phys).T  # frame-weighted over the sequences
        lines.append(
            f"| {label} | "
            + " | ".join(f"{i[k]:.3g}" for k in keys)
            + " | "
            + " | ".join(f"{o[k]:.3g}" for k in keys)
            + f" | {o['penetration_pct']:.2g} | {np.average(share, weights=n):.2f} | "
            f"{np.average(root, weights=n):.0f} |"
        )
    return "\n".join(lines)


#: Real 4D-Humans / PHALP tracks of ``../shared/data/estimator`` with their hand labels.
REAL_TRACKS = ("phalp_walk", "phalp_stair_up")
#: Foothold boxes moved by up to BOX_SHIFT [m] along x and z, BOX_DRAWS draws (seeded).
BOX_SHIFT, BOX_DRAWS = 0.015, 10


def shifted_boxes(
    motion: physdyn.Motion,
    body: physdyn.Humanoid,
    holds: list[Any],
    hand: np.ndarray,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """``default`` on ``--scene auto``'s boxes, each moved by up to :data:`BOX_SHIFT`.

    Where a box is found is uncertain by centimetres (a median over a plant); this
    shows how much the result depends on it. The track is refined at the rate of
    ``refine``'s loop (30 fps: resampled to 60 fps, which is what ``refine`` does
    inside), so that the depth is read at every step of the loop, not only at the
    frames a 30 fps result returns; sliding is scored on those frames.

    Returns:
        (BOX_DRAWS,) foot sliding on the hand labels [mm], (BOX_DRAWS,) the feet's
        share of the body weight and (BOX_DRAWS,) the deepest a sole point ends a
        step inside the scene (signed distance) [mm].
    """
    from physdyn.frontend import foothold_scene
    from physdyn.metrics import foot_sliding

    rng = np.random.default_rng(seed)
    slides, shares, depths = [], [], []
    k = substeps(motion.fps)
    fine = motion.resample(k * motion.fps) if k > 1 else motion
    for _ in range(BOX_DRAWS):
        moved = []
        for h in holds:
            d = np.zeros(3)
            d[[0, 2]] = rng.uniform(-BOX_SHIFT, BOX_SHIFT, 2)
            moved.append(
                replace(h, centre=h.centre + d, feet=None if h.feet is None else h.feet + d)
            )
        scene = foothold_scene(moved)
        res = refine(fine, body=body, scene=scene, progress=False)
        soles = body.point_positions(res.q)[:, 24:]
        slides.append(foot_sliding(soles[::k], contacts=hand))
        shares.append(res.physics(scene)["weight_share_mean"])
        depths.append(max(0.0, -1000.0 * float(scene.signed_distance(soles.reshape(-1, 3)).min())))
    return np.array(slides), np.array(shares), np.array(depths)


#: Headings the real tracks are turned to about the vertical before ``--scene auto`` [deg].
TURNS = (90, 180, 270)


def turned_track(name: str, smoothed: physdyn.Motion, hand: np.ndarray, recorded: float) -> str:
    """``default`` on ``--scene auto`` with the track turned about the vertical (:data:`TURNS`).

    Where a motion faces in its world should not matter; before 2026-12-24 it did (the
    front-end's sole points depended on the heading). ``recorded``: the feet's share of
    the body weight as recorded, for comparison. Returns the note's text.
    """
    from scipy.spatial.transform import Rotation

    from physdyn.frontend import auto_scene, torso_up, transform_motion
    from physdyn.metrics import foot_sliding

    shares, slides, boxes = [], [], []
    for deg in TURNS:
        turn = np.eye(4)
        turn[:3, :3] = Rotation.from_rotvec(np.radians(deg) * torso_up(smoothed)).as_matrix()
        motion, scene, _, holds = auto_scene(transform_motion(smoothed, turn))
        body = subject_body(motion)
        res = refine(motion, body=body, scene=scene, progress=False)
        shares.append(f"{res.physics(scene)['weight_share_mean']:.2f}")
        slides.append(f"{foot_sliding(body.point_positions(res.q)[:, 24:], contacts=hand):.1f}")
        boxes.append(str(len(holds)))
    return (
        f"{name}, `default`, the track turned about the vertical by "
        f"{' / '.join(str(d) for d in TURNS)} deg before `--scene auto`: the feet's share "
        f"{' / '.join(shares)} ({recorded:.2f} as recorded), foot sliding "
        f"{' / '.join(slides)} mm, footholds {' / '.join(boxes)}"
    )


def real_tracks_table() -> str:
    """Real estimator outputs, no ground truth: what can be measured on them.

    Each track is read as ``physdyn refine`` reads it (``--focal 1500``, smoothed by
    :data:`physdyn.frontend.ESTIMATE_SMOOTHING`, ``--scene auto``: the floor fitted to
    the feet and a box under each plant above it, :func:`physdyn.frontend.auto_scene`),
    refined with ``paper`` and ``default`` on contact labels estimated from it (as
    without annotation), and scored against its hand-annotated
    contacts: foot sliding on those labels (the toes' displacement per frame while the
    annotation says they are down: no ground-truth motion is needed), the estimated
    labels' precision and recall, and the physics diagnostics. The rows "zero-lag" do
    the same with ``--smooth zero-lag`` (:data:`physdyn.frontend.ZERO_LAG_SMOOTHING`).
    """
    from physdyn.formats.csv import read_contact_labels
    from physdyn.frontend import auto_scene, smooth_estimate
    from physdyn.metrics import foot_sliding, jitter

    lines = [
        "| track | row | foot sliding on the hand labels (mm) | jitter | feet's share of the body "
        "weight | root residual force (N) | force above 1 cm | airborne_share | "
        "root_force_airborne (N) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    notes, moved_notes, turned_notes = [], [], []

    def row(
        name: str, label: str, sliding: float, jit: float, d: dict[str, float] | None = None
    ) -> None:
        phys = ["", "", "", "", ""]
        if d is not None:
            air = d["root_force_airborne"]
            phys = [
                f"{d['weight_share_mean']:.2f}",
                f"{d['root_force_mean']:.0f}",
                f"{d['force_above_1cm']:.2f}",
                f"{d['airborne_share']:.2f}",
                "" if np.isnan(air) else f"{air:.0f}",
            ]
        lines.append(f"| {name} | {label} | {sliding:.1f} | {jit:.0f} | " + " | ".join(phys) + " |")

    for name in REAL_TRACKS:
        raw = physdyn.formats.read(DATA / "estimator" / f"{name}.pkl", focal=1500)
        hand = read_contact_labels(DATA / "estimator" / f"{name}_labels.csv")
        for zero_lag in (False, True):
            smoothed = smooth_estimate(raw, zero_lag=zero_lag)
            motion, scene, _, holds = auto_scene(smoothed)
            body = subject_body(motion)
            inputs = (
                [("input, zero-lag smoothed", motion)]
                if zero_lag
                else [
                    ("input", raw),
                    ("input, smoothed", motion),
                ]
            )
            # Sliding is a displacement: the same in the track's frame and the levelled one.
            for label, m in inputs:
                pts = body.point_positions(body.q_from_smpl(m.poses, m.pelvis))
                row(
                    name,
                    label,
                    foot_sliding(pts[:, 24:], contacts=hand),
                    jitter(pts[:, :24], m.fps),
                )
            for cfg in ("default",) if zero_lag else ("paper", "default"):
                res = refine(
                    motion,
                    body=body,
                    scene=scene,
                    config=physdyn.Config.preset(cfg),
                    progress=False,
                )
                pts = body.point_positions(res.q)[:, 24:]
                label = f"{cfg}, zero-lag smoothed" if zero_lag else cfg
                sliding = foot_sliding(pts, contacts=hand)
                physics = res.physics(scene)
                row(name, label, sliding, jitter(res.joints, res.fps), physics)
            if holds:
                slides, shares, depths = shifted_boxes(motion, body, holds, hand)
                moved_notes.append(
                    f"{name}, `default`{', zero-lag smoothed' if zero_lag else ''}, its "
                    f"{len(holds)} boxes each moved by up to {100 * BOX_SHIFT:g} cm along x and z "
                    f"({BOX_DRAWS} draws): foot sliding {np.median(slides):.1f} mm at the median, "
                    f"{slides.max():.1f} at worst; the feet's share {np.median(shares):.2f} at the "
                    f"median, {shares.min():.2f} at worst; the deepest a sole point ends a "
                    f"step of the {substeps(motion.fps) * motion.fps:g} Hz loop inside a box "
                    f"{np.median(depths):.1f} mm at the median, {depths.max():.1f} at worst"
                )
            if zero_lag:
                continue
            share = physics["weight_share_mean"]  # default's, as recorded
            turned_notes.append(turned_track(name, smoothed, hand, share))
            on, truth = res.contact_labels >= 0.5, hand >= 0.5  # default's labels
            hits = (on & truth).sum()
            notes.append(
                f"{name} ({motion.n_frames} frames at {motion.fps:g} fps, scene {scene.name}): "
                "`default`'s estimated "
                f"labels' precision {hits / max(on.sum(), 1):.2f}, recall "
                f"{hits / max(truth.sum(), 1):.2f} against the hand annotation"
            )
    every = notes + moved_notes + turned_notes
    return "\n".join(lines) + "\n\n" + "\n".join(f"- {n}." for n in every)


#: DeepMimic's reference clips in ``pybullet_data`` (motion capture retargeted to its
#: humanoid, then to SMPL by :mod:`physdyn.formats.deepmimic`), looped to 7-8 s:
#: (clip, cycles). Left out: the clips whose feet are not on the floor in the data
#: (``dance_b`` and ``kick`` stand 4-9 cm above it for most frames, ``spin`` lifts its
#: soles 1.2 m), the single takes too short to loop (``punch``), and those that touch the
#: floor with other body parts (cartwheel, crawl, roll, get-ups).
DEEPMIMIC_CLIPS = (("walk", 6), ("run", 10), ("jump", 4), ("dance_a", 5), ("spinkick", 6))
MOTION_TYPE_ROWS = ("ground truth", "input", "paper", "default")


def deepmimic_motions() -> list[tuple[str, physdyn.Motion, physdyn.Humanoid]] | None:
    """The looped DeepMimic clips at 30 fps, grounded, each with its body; None without
    ``pybullet_data``."""
    try:
        import pybullet_data
    except ImportError:
        return None
    folder = Path(pybullet_data.getDataPath()) / "data" / "motions"
    out = []
    for clip, cycles in DEEPMIMIC_CLIPS:
        name = f"deepmimic_{clip}"
        m = _decimate(physdyn.formats.read(folder / f"humanoid3d_{clip}.txt", cycles=cycles), name)
        body = subject_body(m)
        out.append((name, ground_motion(m, body), body))
    return out


def motion_types_table(
    motions: list[tuple[str, physdyn.Motion, physdyn.Humanoid]] | None, seeds: tuple[int, ...]
) -> str:
    """Input, ``paper`` and ``default`` on the DeepMimic clips (:func:`deepmimic_motions`,
    None when ``pybullet_data`` is missing), flat floor."""
    if motions is None:
        return "(not run: pybullet_data is missing; `pip install -e .[test]` installs it)"
    scene = physdyn.Scene.flat()
    keys = ("MPJPE", "PA-MPJPE", "W-MPJPE", "RTE", "jitter", "foot_sliding", "penetration_pct")
    phys = (
        "weight_share_mean",
        "root_force_mean",
        "flight_impulse_share",
        "airborne_share",
        "root_force_airborne",
    )
    lines = [
        "| motion | row | "
        + " | ".join(keys + ("foot_sliding, GT toe < 1 cm per frame",) + phys)
        + " |",
        "|" + "---|" * (len(keys) + len(phys) + 3),
    ]
    for name, gt, body in motions:
        runs = [
            run_sequence(
                name,
                gt,
                body,
                scene,
                simulate(gt, body, seed=seed).motion,
                ("paper", "default"),
                gt_contacts=False,
            )
            for seed in seeds
        ]
        labels = np.concatenate([r["seqs"]["ground truth"]["contacts"] for r in runs])
        flight = 100.0 * float(np.mean(flight_frames(labels)))
        for row in MOTION_TYPE_ROWS:
            seqs = [r["seqs"][row] for r in runs]
            m = evaluate_many(seqs, fps=FPS)
            still = evaluate_many([{**q, "contacts": None} for q in seqs], fps=FPS)
            vals = [m[k] for k in keys] + [still["foot_sliding"]]
            cells = [f"{0.0 if abs(v) < 1e-6 else v:.3g}" for v in vals]  # GT: 1e-13
            for k in phys:
                v = _mean_or_none([r["rows"][row].get("physics", {}).get(k) for r in runs])
                cells.append(
                    "" if v is None else f"{v:.0f}" if k.startswith("root_force") else f"{v:.2f}"
                )
            label = f"{name} ({gt.n_frames} frames, {flight:.0f} % in flight)"
            lines.append(f"| {label} | {row} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


PLOT_ROWS = ("input", "paper", "default")


def comparison_plots(
    flat: dict[tuple[str, int], Any], names: list[str], seed: int, out_dir: Path
) -> str:
    """``viz.plot_comparison`` of each motion's flat-floor run of ``seed``; Markdown links."""
    from physdyn.viz import plot_comparison

    links = []
    for name in names:
        seqs = flat[(name, seed)]["seqs"]
        truth = seqs["ground truth"]
        paths = plot_comparison(
            {row: seqs[row]["pred"] for row in PLOT_ROWS},
            truth["pred"],
            FPS,
            out_dir / "plots" / name,
            scene=truth["scene"],
            contacts=truth["contacts"],
            feet={row: seqs[row]["pred_feet"] for row in PLOT_ROWS},
            gt_feet=truth["pred_feet"],
        )
        rel = {k: p.relative_to(OUT.parent).as_posix() for k, p in paths.items()}
        links.append(
            f"{name}, seed {seed}: " + " ".join(f"![{name} {k}]({r})" for k, r in rel.items())
        )
    return "\n\n".join(links)


def path_lengths(motions: list[tuple[str, physdyn.Motion, physdyn.Humanoid]]) -> str:
    out = []
    for name, gt, _ in motions:
        length = float(np.linalg.norm(np.diff(gt.pelvis, axis=0), axis=1).sum())
        out.append(f"{name} {gt.n_frames / gt.fps:.1f} s, pelvis path {length:.1f} m")
    return "; ".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="write JSON and the RESULTS.md section")
    ap.add_argument("--quick", action="store_true", help="first 4 s of each motion, seed 0")
    ap.add_argument(
        "--motion",
        type=Path,
        action="append",
        default=[],
        metavar="FILE",
        help="add a motion capture file of your own (BVH, AMASS .npz, ...); repeatable",
    )
    ap.add_argument(
        "--seeds",
        type=int,
        default=len(SEEDS),
        metavar="N",
        help=f"error-model seeds 0..N-1 (default {len(SEEDS)}, RESULTS.md's; with another "
        "number --write writes the report to accuracy/seedsN/RESULTS.md instead)",
    )
    args = ap.parse_args(argv)
    if args.seeds < 1:
        print(f"accuracy: --seeds {args.seeds}: at least 1 seed is needed", file=sys.stderr)
        return 2
    for path in args.motion:
        if not path.exists():
            print(f"accuracy: --motion {path}: no such file", file=sys.stderr)
            return 2
    if not DATA.is_dir():
        print(f"accuracy: real data not available: {DATA} is missing", file=sys.stderr)
        return 2
    t_start = time.perf_counter()
    params = EstimatorErrors()
    seeds = SEEDS[:1] if args.quick else tuple(range(args.seeds))
    custom = args.motion or seeds != SEEDS
    try:
        motions = load_motions(args.quick, tuple(args.motion))
    except physdyn.InputError as exc:
        print(f"accuracy: {exc}", file=sys.stderr)
        return 2
    names = [n for n, _, _ in motions]
    per_scene: dict[str, dict[tuple[str, int], Any]] = {}
    placements: dict[str, dict[str, str]] = {}
    out_dir = (
        OUT / "user"
        if args.motion
        else OUT / "quick"
        if args.quick
        else OUT / f"seeds{args.seeds}"
        if custom
        else OUT
    )
    for mname, gt, body in motions:
        qg = body.q_from_smpl(gt.poses, gt.pelvis)
        feet = body.point_positions(qg)[:, 24:]
        docs: dict[str, dict[str, Any]] = {}
        scenes = make_scenes(feet)
        for seed in seeds:
            sim = simulate(gt, body, seed=seed, params=params)
            for sname, (scene, desc) in scenes.items():
                h_max = check_consistent(scene, feet)
                assert h_max < 1e-4, f"{sname}: ground truth of {mname} steps on an object"
                placements.setdefault(sname, {})[mname] = desc
                t0 = time.perf_counter()
                res = run_sequence(mname, gt, body, scene, sim.motion, CONFIGS)
                print(
                    f"{mname:13s} seed {seed} {sname:7s} {time.perf_counter() - t0:5.1f} s  "
                    + "  ".join(
                        f"{k}: MPJPE {v['metrics']['MPJPE']:.0f} slide "
                        f"{v['metrics']['foot_sliding']:.1f} pen "
                        f"{v['metrics']['penetration_pct']:.0f}%"
                        for k, v in res["rows"].items()
                        if k in ("input", "default")
                    ),
                    flush=True,
                )
                per_scene.setdefault(sname, {})[(mname, seed)] = res
                doc = docs.setdefault(
                    sname,
                    {
                        "motion": mname,
                        "source": gt.source,
                        "scene": sname,
                        "placement": desc,
                        "frames": gt.n_frames,
                        "fps": gt.fps,
                        "gt_max_height_under_feet_m": h_max,
                        "estimator_errors": asdict(params),
                        "contacts_given_to_refine": "none: refine estimates them (default "
                        "and paper rows); ground truth's / speed-rule labels on the rows "
                        "that say so",
                        "seeds": {},
                    },
                )
                doc["seeds"][str(seed)] = {
                    "slam_scale": sim.slam_scale,
                    "labels_in_contact_pct": res["labels_in_contact_pct"],
                    "rows": res["rows"],
                }
        if args.write:
            out_dir.mkdir(parents=True, exist_ok=True)
            for sname, doc in docs.items():
                (out_dir / f"{mname}_{sname}.json").write_text(json.dumps(doc, indent=1) + "\n")

    aggs: dict[str, dict[str, dict[str, float]]] = {}
    parts = []
    for sname, runs in per_scene.items():
        first = next(iter(runs.values()))
        rows = {
            row: evaluate_many([r["seqs"][row] for r in runs.values()], fps=FPS)
            for row in first["rows"]
        }
        aggs[sname] = rows
        table = format_table(rows, markdown=True)
        print(f"\n{sname}\n{format_table(rows)}")
        lines = target_lines(rows)
        print("targets (default vs input): " + "; ".join(lines))
        parts.append(
            f"### {sname}\n\n{table}\n\nTargets for `default` vs input: " + "; ".join(lines) + "."
        )
    flat = per_scene["flat"]
    cal_rows = []
    for m in names:
        seqs = [r["seqs"]["input"] for (mm, _), r in flat.items() if mm == m]
        cal_rows.append((f"estimate of {m}", evaluate_many(seqs, fps=FPS)))
    cal_rows.append(("estimates, pooled", aggs["flat"]["input"]))
    calibration = calibration_table(cal_rows)
    print("\n" + calibration)
    diagnosis = diagnosis_tables(flat)
    print("\n" + diagnosis)
    sweep = "" if args.quick else sweep_table(motions, seeds)
    knobs = "" if args.quick else config_sweep_table(motions, seeds)
    print("\n" + knobs)
    long_walk = long_refined = ""
    if not args.quick:
        chain = chained_cmu_walk(motions)
        long_walk, long_refined = long_walk_table(chain, seeds), long_walk_refined(chain, seeds)
        print(f"\n{long_walk}\n\n{long_refined}")
    plots = comparison_plots(flat, names, seeds[0], out_dir) if args.write else ""
    real = "" if args.quick else real_tracks_table()
    print("\n" + real)
    smoothing = "" if args.quick else smoothing_table(motions, seeds)
    print("\n" + smoothing)
    clips = deepmimic_motions()
    types = "" if args.quick else motion_types_table(clips, seeds)
    print("\n" + types)
    planted = planted_feet_table(motions + (clips or []))
    print("\n" + planted)
    clean = clean_input_table(motions)
    print("\n" + clean)
    wall = time.perf_counter() - t_start
    print(f"\ntotal {wall:.0f} s")
    if args.write and args.motion:
        print(f"--motion given: JSON written to {out_dir}, RESULTS.md left as it is")
    if args.write and not args.quick and not args.motion:
        text = report(
            seeds,
            parts,
            per_scene,
            names,
            placements,
            wall,
            params,
            aggs,
            calibration,
            sweep,
            path_lengths(motions),
            diagnosis,
            knobs,
            long_walk,
            long_refined,
            plots,
            real,
            smoothing,
            types,
            planted,
            clean,
        )
        if custom:  # --seeds N: a report of its own beside the JSON
            path = out_dir / "RESULTS.md"
            path.write_text(f"# Accuracy on seeds 0-{seeds[-1]}\n{text}")
            print(f"--seeds {args.seeds}: report written to {path}, RESULTS.md left as it is")
        else:
            _report.write_section("Accuracy", text)
    return 0


def report(
    seed_list: tuple[int, ...],
    parts: list[str],
    per_scene: dict[str, Any],
    names: list[str],
    placements: dict[str, dict[str, str]],
    wall: float,
    params: EstimatorErrors,
    aggs: dict[str, dict[str, dict[str, float]]],
    calibration: str,
    sweep: str,
    lengths: str,
    diagnosis: str,
    knobs: str,
    long_walk: str,
    long_refined: str,
    plots: str,
    real: str,
    smoothing: str,
    types: str,
    planted: str,
    clean: str,
) -> str:
    today = datetime.date.today().isoformat()
    mach = _report.machine(("numpy", "scipy", "pin", "proxsuite", "trimesh", "coal"))
    place = "\n".join(f"- {s}, {m}: {d}" for s, by in placements.items() for m, d in by.items())
    flat = aggs["flat"]
    gt_slide, in_slide = flat["ground truth"]["foot_sliding"], flat["input"]["foot_sliding"]
    paper_w, plain_w = flat["paper"]["W-MPJPE"], flat[PAPER_PLAIN]["W-MPJPE"]
    clear = np.concatenate(
        [foot_clearance(r["seqs"]["default"]["pred_feet"]) for r in per_scene["flat"].values()]
    )
    deepest = 1000.0 * max(0.0, -float(clear.min()))
    pooled = flat["input"]
    outside = (
        ", ".join(k for k in CAL_KEYS if not 0.7 * PAPER_4DH[k] <= pooled[k] <= 1.3 * PAPER_4DH[k])
        or "none"
    )
    seeds = ", ".join(str(s) for s in seed_list)
    option = "" if seed_list == SEEDS else f" --seeds {len(seed_list)}"
    command = f"OPENBLAS_NUM_THREADS=1 python benchmarks/accuracy.py --write{option}"
    return f"""
Command: `{command}` ({today}, {wall:.0f} s wall)

Machine: {mach}; single process

Motions (real motion capture in `../shared/data`), both at 30 fps, the video rate of
the paper's inputs: CMU 131_01 "start, walk, stop" (every 4th frame of the 120 fps BVH,
body `Humanoid.from_joints` of its joints) and AIST++ gWA dance (every other frame,
`Humanoid.default()`); {lengths}. Each is grounded on the floor by
`physdyn.estimate.ground_motion` (5th percentile of the lowest of the body's sole points at
y = 0). Inputs = `physdyn.estimate.simulate_estimate(motion, body, seed)` for seeds {seeds}
with the default `EstimatorErrors()` (TUM fr1_xyz hand-held camera
{params.camera_distance} m from the path, ORB-SLAM mono key frames aligned on 2 frames,
the world estimate low-passed with a {params.output_smoothing} s Gaussian).
`refine(estimate, body, scene, config)`: the contact labels are **predicted from the
input** by `refine` itself (`estimate_contacts` on the reference's foot points; with
`Config.tilt_correction` again on the tilted body), as in the paper and as `physdyn
refine` does, not the ground truth's; `refine` runs a 30 fps input at 60 Hz
(`Config.min_fps`) and returns 30 fps.
Metrics: `physdyn.metrics.evaluate(pred, gt, 30, scene, contacts=gt_labels, pred_feet=,
gt_feet=)` on the body's own joints and sole points (`body.point_positions`), with
`gt_labels = labels_from_ground_truth(gt sole points, scene)` (the 5 cm rule), pooled over
both motions and the {len(seed_list)} seeds, frame-weighted (`evaluate_many`). Per-sequence
numbers, physics diagnostics, solver statuses and timings: `benchmarks/accuracy/*.json`.

Scene placements (chosen so that the ground-truth motion itself is consistent with the
scene: every object is at least {GAP} m horizontally from every ground-truth foot point,
checked: |h(x, z)| < 0.1 mm under all of them):
{place}

Row "default (GT contacts)" is `default` given the ground-truth labels instead of
the predicted ones (not the paper's setting; it shows what better contact labels buy).
Row "{PAPER_PLAIN}" is `paper` given the labels of the contact estimator's speed
rule alone, without `ContactEstimator.landing_lead` (0.07 s: a contact starts over the
low frames before the foot slows), `stance_ratio` (the foot twice as slow as the
other is planted) and `still_time` (a foot held slow and level for 0.3 s is planted at
any height below 35 cm): `paper` gates contact by the label alone, so the extra labels
freeze feet that are not down (its W-MPJPE {paper_w:.0f} against {plain_w:.0f}),
while `default` gates by the state's height and gains from them.
Penetration % counts every frame whose lowest sole point is below the surface at all
(min c < 0, DESIGN.md §8): `default`'s penetrating frames on the flat floor are at most
{deepest:.2f} mm deep, within the QP's tolerance of the non-penetration rows.
The "ground truth" row scores the clean motion itself: it shows the floor of each
metric. Its foot sliding ({gt_slide:.1f} mm) is the ground truth's own toe motion in frames
the 5 cm rule labels as contact (heel strike and toe-off), so the -75 % target
({0.25 * in_slide:.1f} mm from the input's {in_slide:.1f}) asks for less sliding than the
ground truth has.

#### Estimator-error model vs the paper's 4D-Humans row

Flat scene, seeds {seeds}; ✗ = outside ±30 %.

{calibration}

Pooled over the motions and seeds, outside the band: {outside}. W-MPJPE cannot be brought
into it on these clips without pushing RTE or MPJPE out: every knob that raises W-MPJPE
raises one of them faster (inputs only, flat scene, same seeds):

{sweep}

W-MPJPE aligns each 100-frame window on its first 2 frames, so it grows with the
distance travelled within a window; RTE divides the error by the whole path's length.
The paper's MoviCam sequences are long walks, where 830 mm and 1.2 % can hold together;
on an 8 s walk and a 12 s dance in place they cannot. A longer walk made from the
recording (its steady gait cycle, real poses, placed end to end:
`accuracy.chained_walk`; the TUM camera trajectory allows at most 18.6 s) shows the
effect, inputs only, the same seeds:

{long_walk}

{chr(10).join(parts)}

#### Where the foot-sliding miss comes from, and RTE's margin

Flat scene, pooled over both motions and the seeds. **Foot sliding**: every toe step
t -> t+1 that the ground-truth labels count (toe in contact at t and t+1), split by the
labels the row was refined with (the input row: the labels predicted from it; ground
truth: its own): held in contact with the toe at most `slide_gate`
({physdyn.Config.default().slide_gate} m) above the surface at t (the no-sliding rows
apply), held but higher, or not held. A row's sliding is the sum of its contributions.
The mean step is split into its horizontal part `||(dx, dz)||` and its vertical part
`|dy|` (the metric counts both): where the no-sliding rows hold a toe it hardly moves
horizontally, and what is left is the toe coming down at a heel strike and rising at a
toe-off, as the ground truth's does.

{diagnosis}

What these tables average, one sequence each (flat floor; `physdyn.viz.plot_comparison`,
which `physdyn eval --plots DIR` also draws): the pelvis path and height, the distance the
toes travelled while the ground truth's labels hold them in contact, and the lowest sole
point's clearance.

{plots}

**RTE** splits the aligned root error into its vertical and horizontal parts (each
divided by the path length; RTE is the mean of their Euclidean combination).

The last table scores the same motions' foot sliding under DESIGN.md §8's other
contact rule, the one it uses without labels: a toe step counts when the ground truth's
toe moves less than 1 cm over it (so the ground truth scores under 10 mm by
construction). It counts planted feet only, not the heel strikes and toe-offs that the
5 cm rule adds.

On the longer walk of the calibration check (the CMU walk's steady cycle chained to
{CHAIN_SECONDS:g} s, flat floor, the same seeds), refined the same way. Its seams are
jerks (the ground truth's jitter comes from them, see `chained_walk`); the steps into
and out of a seam frame are not scored for foot sliding. Until 2026-12-17 the chain
spread the seams' pelvis-height step over each cycle, which floated one foot 3.2 cm
above the floor in every stance and kept its toe out of the 5 cm labels (12 % of the
frames labelled against 65 % now): that chain scored `default`'s foot sliding
25.3 -> 9.8 mm (-61 %) against the ground truth's 4.7.

{long_refined}

Real 4D-Humans / PHALP tracks (`../shared/data/estimator`, no ground-truth motion),
read, smoothed and floor-fitted as `physdyn refine TRACK --focal 1500 --scene auto` does
(the One-Euro filter of `frontend.ESTIMATE_SMOOTHING`; before 2026-12-17 the tracks
were refined raw: the walk's root residual averaged 506 N, the stair climb's 595 N),
refined on labels `refine` estimates from the track (`estimate_contacts`), and scored against
their hand-annotated contacts. `--scene auto` fits the floor to the feet and puts a
box under each plant standing more than 8 cm above it (`physdyn.frontend.auto_scene`;
the scenes found are named under the table). On its one fitted floor alone (before
2026-12-17) the stair climb's feet carried 0.13 of the body weight, `default` slid
26.8 mm and the root residual averaged 1018 N. Where `--scene auto` puts a box is a
median over a plant, uncertain by centimetres, and a refined foot that stands near a
box's edge is sensitive to it; the last notes under the table refine the climb again
with each box moved at random by up to {100 * BOX_SHIFT:g} cm (`accuracy.shifted_boxes`):

{real}

#### Front-end smoothing of raw per-frame tracks

The One-Euro filter `physdyn refine` applies to a per-frame estimate is causal: it
trails the motion (on the two real tracks above by 1.5-2 frames at 30 fps, 62-75 mm of
pelvis on average). `--smooth zero-lag` runs it forward and backward and takes the mean
(`frontend.smooth_motion(..., zero_lag=True)`): no lag. The real tracks have no
ground-truth motion, so the two are compared on simulated raw tracks: the error model
with no temporal smoothing and its white noise raised until the input's jitter is the
real walk's (`accuracy.RAW_TRACK_ERRORS`: {_raw_errors()}), flat floor, seeds
{seeds} pooled; the first six columns score the smoothed input, the
others `default`'s refinement of it:

{smoothing}

#### Other motion types: DeepMimic's walk, run, forward jumps, dance and spin kick

The reference clips of DeepMimic in `pybullet_data` (motion capture retargeted to its
13-joint humanoid, read by `physdyn.formats.deepmimic`, which retargets them to SMPL),
each loop played end to end ({", ".join(f"{c} x {n}" for c, n in DEEPMIMIC_CLIPS)}) and
taken at 30 fps; flat floor, the same error model and seeds, labels predicted by
`refine`. "In flight": frames where the ground truth has no sole point within 5 cm of
the floor. `flight_impulse_share`: the share of the refined feet's vertical impulse
applied in those frames. `airborne_share`: the frames where the refined feet push with
less than 1 % of the body weight in all; `root_force_airborne`: the mean root residual
force there, all that holds the body up or turns it (0 in a ballistic flight). The
walk's swinging toe passes 2-5 cm above the floor at full speed before each heel strike,
so the 5 cm rule counts it as contact and the ground truth itself "slides" 24 mm; the
column after it scores planted toes only (the ground truth's toe moving under 1 cm per
frame, DESIGN.md §8's rule without labels).

{types}

`default` with one refinement knob changed (flat scene, the same inputs and predicted
labels; targets as above, against the input row). The last rows are refined on the
ground truth's labels instead (not available to a user: they show what better contact
labels would buy; no-sliding applied to labelled points higher above the floor pays
for less sliding with W-MPJPE):

{knobs}

#### Physics diagnostics

`RefinedMotion.physics` of the refined motions, means over the seeds; forces N, torques N m;
normal forces and friction cones are about the surface each foot point touches as the QP
models it (the mesh's over a riser's steep height-map cell, a wall's side beside it);
`force_above_1cm` is the share of the normal contact impulse applied at foot points more
than 1 cm above the surface (the QP lets a labelled point within `gate_distance`, 3 cm,
push; `paper` gates by the label alone); `airborne_share` the frames where the feet push
with less than 1 % of the body weight in all, `root_force_airborne` the mean root residual
force in them (on these motions the feet are always near the floor, so those frames are
a labelled foot hovering above `gate_distance` or a contact the labels missed);
`joint_sphere_depth_mm` the deepest any of the 24 joints' spheres ends inside the scene
over the seeds (its radius less the mesh's signed distance of its centre; DESIGN.md §5
keeps every joint sphere out; `SceneQuery._edge_rows` since 2026-12-24).

{diag_table(per_scene, names)}

Part of `force_above_1cm` is the ground truth's own: its planted feet do not stand on the
floor. The body's sole points (heel under the ankle, toe 2 cm under the foot joint, level
in SMPL's rest pose) meet the recorded feet's angles and the grounding at the 5th
percentile of the lowest sole point, and a planted foot's lower sole point stands above
the floor by (flat floor; a (frame, foot) sample is planted when both its sole points move
less than {1000 * PLANTED_STEP:g} mm to the next frame):

{planted}

A refinement whose planted feet stood where the ground truth's do would push from above
1 cm as often; one that put them on the floor would sit lower than the ground truth and
score worse on the metrics that compare the root's height (RTE, W-MPJPE).

#### Refining clean motion capture

What a user who refines motion capture gets: each motion's grounded ground truth given
to `refine` as the input (flat floor, 30 fps, the labels estimated by `refine`), scored
against itself; physics diagnostics as above. The tilt correction is tuned on estimates
that lean by 12-15 deg; on an upright body it only tilts it, so `physdyn refine --tilt
auto` (its default) turns it off for motion capture files.

{clean}

The dance's feet carry the least of its weight: its planted feet stand above the floor
(the table before), and where a labelled foot is more than `gate_distance` up the root
residual holds the body.

#### Penetration at a tolerance

The share of frames with a sole point in the scene, by how deep it must be to count and
by how depth is read: DESIGN.md §8's vertical clearance `c = y - h(x, z)` of the lowest
sole point (the tables' "Penetration %" is its first column), and the scene's signed
distance, the point's true depth inside a solid. Beside a riser the vertical clearance
is the step's height above the point: a toe 1 mm into a stair's side counts as 17 cm
deep.

{penetration_table(per_scene)}
"""


if __name__ == "__main__":
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    raise SystemExit(main())
