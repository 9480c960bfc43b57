"""Helpers shared by the example scripts (not an example itself).

``shared_data(rel)`` finds the project's real test data in ``../shared/data``
beside the repository (or under ``$PHYSDYN_DATA``); examples fall back to
:mod:`physdyn.synthetic` when it is absent and say so. ``error_model_walk``
is the estimate the walk examples refine (``walk_arguments`` their command
line), ``compare`` their report against the ground truth. ``run(main)`` turns
bad input into one line and exit code 2, as ``physdyn`` does; ``positive``,
``finite`` and ``suffixed`` are the argument types that refuse it first.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

import physdyn
from physdyn import metrics, synthetic, viz
from physdyn.contacts import labels_from_ground_truth
from physdyn.errors import InputError


def run(main: Callable[[], int | None]) -> int:
    """An example's exit code: bad input is one line on stderr and 2, not a traceback."""
    try:
        return main() or 0
    except InputError as exc:
        print(f"{Path(sys.argv[0]).name}: error: {exc}", file=sys.stderr)
        return 2


def _number(kind: type, text: str) -> float:
    try:
        value = kind(text)
    except ValueError:
        what = "an integer" if kind is int else "a number"
        raise argparse.ArgumentTypeError(f"expected {what}, found {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, found {text}")
    return value


def positive(kind: type = float) -> Callable[[str], float]:
    """Argument type: a finite number > 0 of ``kind`` (float or int)."""

    def parse(text: str) -> float:
        value = _number(kind, text)
        if value <= 0:
            what = "integer" if kind is int else "number"
            raise argparse.ArgumentTypeError(f"expected a positive {what}, found {text}")
        return value

    return parse


def finite(text: str) -> float:
    """Argument type: any finite float."""
    return _number(float, text)


def suffixed(suffix: str) -> Callable[[str], str]:
    """Argument type: a file name ending in ``suffix`` (what the file holds)."""

    def parse(text: str) -> str:
        if Path(text).suffix.lower() != suffix:
            raise argparse.ArgumentTypeError(f"expected a name ending in {suffix}, found {text!r}")
        return text

    return parse


def shared_data(rel: str) -> Path | None:
    """Path of ``rel`` inside the shared data folder, or None when it is missing."""
    roots = [
        os.environ.get("PHYSDYN_DATA"),
        Path(__file__).resolve().parents[2] / "shared" / "data",
    ]
    for root in roots:
        if root and (Path(root) / rel).exists():
            return Path(root) / rel
    return None


#: Shortest walk the walk examples refine and score (W-MPJPE aligns on 2 frames).
MIN_WALK_FRAMES = 10


def error_model_walk(
    seed: int, seconds: float
) -> tuple[physdyn.Motion, physdyn.Motion, physdyn.Humanoid, str]:
    """(ground truth, estimate, body, description) of a walk, at 30 fps.

    The CMU 131_01 walk of ``../shared/data`` seen through
    ``physdyn.estimate.simulate`` (a 4D-Humans + SLAM-like error model on a real
    hand-held camera trajectory); without that folder, ``physdyn.synthetic``'s
    walk corrupted by ``synthetic.corrupt`` (its errors are smaller).
    """
    if round(seconds * 30.0) < MIN_WALK_FRAMES:
        raise InputError(
            "--seconds",
            "seconds",
            f"a walk of at least {MIN_WALK_FRAMES} frames at 30 fps",
            f"{seconds:g} s",
        )
    bvh = shared_data("motion/cmu_131_01_walk.bvh")
    camera = shared_data("camera/tum_fr1_xyz_orb_mono.txt")
    if bvh is not None and camera is not None:
        from physdyn.estimate import EstimatorErrors, ground_motion, simulate

        walk = physdyn.formats.read(bvh).resample(30.0)
        walk = walk.slice(0, min(walk.n_frames, round(seconds * 30.0)))
        body = physdyn.Humanoid.from_joints(walk.joints)
        gt = ground_motion(walk, body)
        params = EstimatorErrors(camera_dir=str(camera.parent))
        est = simulate(gt, body, seed=seed, params=params).motion
        return gt, est, body, f"CMU 131_01 walk, {gt.n_frames} frames at 30 fps, error model"
    body = physdyn.Humanoid.default()
    gt = synthetic.walk(body, n_steps=max(2, round(seconds * 2)))
    est = synthetic.corrupt(gt, seed=seed, body=body)
    return gt, est, body, "../shared/data not found: physdyn.synthetic's walk, corrupted"


def walk_arguments(doc: str, out: str, seed: int = 0) -> argparse.Namespace:
    """``--seed``, ``--seconds`` and ``--out`` of a walk example."""
    ap = argparse.ArgumentParser(
        description=doc.split("\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    ap.add_argument("--seed", type=int, default=seed, help="seed of the estimate's error")
    ap.add_argument("--seconds", type=positive(), default=8.0, help="length of the walk [s]")
    ap.add_argument("--out", default=out, help="folder of the plots")
    return ap.parse_args()


def compare(
    points: dict[str, np.ndarray],
    truth: np.ndarray,
    fps: float,
    scene: physdyn.Scene,
    out: str | Path,
) -> None:
    """Print the metrics of each row against the ground truth and write the comparison plots.

    Args:
        points: Row name -> (T, 28, 3) body points [m] (``Humanoid.point_positions``).
        truth: (T, 28, 3) the ground truth's points [m].
        fps: Frame rate [1/s].
        scene: The scene the metrics and the ground truth's 5 cm labels are on.
        out: Folder of ``physdyn.viz.plot_comparison``'s PNGs.
    """
    gt_labels = labels_from_ground_truth(truth[:, 24:], scene)
    joints = {name: p[:, :24] for name, p in points.items()}
    feet = {name: p[:, 24:] for name, p in points.items()}
    rows = {
        name: metrics.evaluate(
            joints[name],
            truth[:, :24],
            fps,
            scene=scene,
            contacts=gt_labels,
            pred_feet=feet[name],
            gt_feet=truth[:, 24:],
        )
        for name in points
    }
    print(metrics.format_table(rows))
    paths = viz.plot_comparison(
        joints, truth[:, :24], fps, out, scene, gt_labels, feet, truth[:, 24:]
    )
    for path in paths.values():
        print(f"wrote {path}")
