"""Tilt correction: refine an estimate whose body leans, with and without it.

What it shows: ``Config.tilt_correction`` (:mod:`physdyn.tilt`). A monocular
estimate's global orientation is its largest error; its roll and pitch lean the
whole body about the pelvis, lifting one planted foot and sinking the other.
``refine`` fits that lean to the heights of the foot points labelled in contact,
turns the reference upright, and estimates the labels again on the corrected
body. The script refines the same estimate with ``tilt_correction`` off and on
(the default), prints the metrics against the ground truth and how far each
body's up axis is from the ground truth's, and writes ``tilt_error.png`` (that
angle over time) and ``physdyn.viz.plot_comparison``'s PNGs to ``--out``.

The estimate is the CMU 131_01 walk of ``../shared/data`` at 30 fps seen through
``physdyn.estimate.simulate`` (without that folder, ``physdyn.synthetic``'s walk
corrupted by ``synthetic.corrupt``). One sequence can lose: on the first 8 s,
tilt_correction off -> on took MPJPE from 92.9 to 94.5 mm on seed 0, from 107.2
to 75.3 on seed 1 (the default) and from 90.2 to 68.7 on seed 2; W-MPJPE rose on
seeds 0 and 1 (147.9 -> 176.6, 211.8 -> 260.6) and fell on seed 2 (180.2 ->
162.9): the 2-frame alignment of each window turns a small tilt left at the
start into a rotation that grows with the distance walked
(benchmarks/RESULTS.md pools 9 sequences).

Run::

    python examples/correct_estimate_tilt.py [--seed 1] [--seconds 8] [--out correct_estimate_tilt]
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from _common import compare, error_model_walk, run, walk_arguments
from scipy.spatial.transform import Rotation

import physdyn


def up_axis_error_deg(q: np.ndarray, q_gt: np.ndarray) -> np.ndarray:
    """(T,) angle between the pelvis' up axes of two configuration sequences [deg]."""
    up = Rotation.from_quat(q[:, 3:7]).apply([0.0, 1.0, 0.0])
    up_gt = Rotation.from_quat(q_gt[:, 3:7]).apply([0.0, 1.0, 0.0])
    return np.degrees(np.arccos(np.clip((up * up_gt).sum(axis=1), -1.0, 1.0)))


def main() -> int:
    args = walk_arguments(__doc__, "correct_estimate_tilt", seed=1)
    gt, est, body, what = error_model_walk(args.seed, args.seconds)
    print(f"data: {what}")
    scene = physdyn.Scene.flat()
    qs = {"input": body.q_from_smpl(est.poses, est.pelvis)}
    for name, on in (("tilt_correction off", False), ("tilt_correction on (default)", True)):
        cfg = replace(physdyn.Config.default(), tilt_correction=on)
        qs[name] = physdyn.refine(est, body=body, scene=scene, config=cfg, progress=False).q
    q_gt = body.q_from_smpl(gt.poses, gt.pelvis)
    points = {name: body.point_positions(q) for name, q in qs.items()}
    compare(points, body.point_positions(q_gt), est.fps, scene, args.out)
    lean = {name: up_axis_error_deg(q, q_gt) for name, q in qs.items()}
    for name, err in lean.items():
        print(f"{name}: pelvis up axis off the ground truth's by {err.mean():.1f} deg (mean)")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 3.5))
    t = np.arange(len(q_gt)) / est.fps
    for name, err in lean.items():
        ax.plot(t, err, label=name)
    ax.set(xlabel="time [s]", ylabel="up axis error [deg]", title="How far each body leans")
    ax.legend()
    fig.tight_layout()
    path = Path(args.out) / "tilt_error.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(run(main))
