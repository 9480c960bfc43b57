"""Foot locking: refine an estimate whose planted feet slide, with and without it.

What it shows: ``Config.foot_lock`` (:mod:`physdyn.foot_lock`). A monocular
estimate's planted feet slide; the QP's no-sliding rows hold a labelled foot, but
without the lock its PD terms keep pulling the leg after the sliding reference and
the foot jumps when its label ends. The script refines the same estimate with
``foot_lock`` 0 and with the default (0.75 of each contact's drift taken out of the
reference by inverse kinematics on the legs), prints the metrics against the
ground truth and the physics diagnostics, and writes
``physdyn.viz.plot_comparison``'s PNGs (pelvis paths, the planted toes' travel,
foot clearance) to ``--out``.

The estimate is the CMU 131_01 walk of ``../shared/data`` at 30 fps seen through
``physdyn.estimate.simulate`` (a 4D-Humans + SLAM-like error model on a real
hand-held camera trajectory); without that folder, ``physdyn.synthetic``'s walk
corrupted by ``synthetic.corrupt`` (it slides less, so the difference is smaller).
``refine`` estimates the contacts from the estimate itself, as for a video.

Run::

    python examples/lock_sliding_feet.py [--seed 0] [--seconds 8] [--out lock_sliding_feet]
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

from _common import error_model_walk

import physdyn
from physdyn import metrics, viz
from physdyn.contacts import labels_from_ground_truth


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=0, help="seed of the estimate's error")
    ap.add_argument("--seconds", type=float, default=8.0, help="length of the walk [s]")
    ap.add_argument("--out", default="lock_sliding_feet", help="folder of the plots")
    args = ap.parse_args()

    gt, est, body, what = error_model_walk(args.seed, args.seconds)
    print(f"data: {what}")
    scene = physdyn.Scene.flat()
    truth = body.point_positions(body.q_from_smpl(gt.poses, gt.pelvis))
    inp = body.point_positions(body.q_from_smpl(est.poses, est.pelvis))
    gt_labels = labels_from_ground_truth(truth[:, 24:], scene)

    joints = {"input": inp[:, :24]}
    feet = {"input": inp[:, 24:]}
    physics = {}
    for name, share in (("foot_lock 0", 0.0), ("foot_lock 0.75 (default)", None)):
        cfg = physdyn.Config.default()
        cfg = cfg if share is None else replace(cfg, foot_lock=share)
        res = physdyn.refine(est, body=body, scene=scene, config=cfg, progress=False)
        pts = body.point_positions(res.q)
        joints[name], feet[name] = pts[:, :24], pts[:, 24:]
        physics[name] = res.physics(scene)

    rows = {
        name: metrics.evaluate(
            j,
            truth[:, :24],
            est.fps,
            scene=scene,
            contacts=gt_labels,
            pred_feet=feet[name],
            gt_feet=truth[:, 24:],
        )
        for name, j in joints.items()
    }
    print(metrics.format_table(rows))
    for name, p in physics.items():
        print(
            f"{name}: root residual force mean {p['root_force_mean']:.0f} N, "
            f"feet carry {p['weight_share_mean']:.2f} of the body weight"
        )
    paths = viz.plot_comparison(
        joints, truth[:, :24], est.fps, args.out, scene, gt_labels, feet, truth[:, 24:]
    )
    for path in paths.values():
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
