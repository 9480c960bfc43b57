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

import sys
from dataclasses import replace

from _common import compare, error_model_walk, run, walk_arguments

import physdyn


def main() -> int:
    args = walk_arguments(__doc__, "lock_sliding_feet")
    gt, est, body, what = error_model_walk(args.seed, args.seconds)
    print(f"data: {what}")
    scene = physdyn.Scene.flat()
    points = {"input": body.point_positions(body.q_from_smpl(est.poses, est.pelvis))}
    physics = {}
    for name, share in (("foot_lock 0", 0.0), ("foot_lock 0.75 (default)", None)):
        cfg = physdyn.Config.default()
        cfg = cfg if share is None else replace(cfg, foot_lock=share)
        res = physdyn.refine(est, body=body, scene=scene, config=cfg, progress=False)
        points[name] = body.point_positions(res.q)
        physics[name] = res.physics(scene)
    truth = body.point_positions(body.q_from_smpl(gt.poses, gt.pelvis))
    compare(points, truth, est.fps, scene, args.out)
    for name, p in physics.items():
        print(
            f"{name}: root residual force mean {p['root_force_mean']:.0f} N, "
            f"feet carry {p['weight_share_mean']:.2f} of the body weight"
        )
    return 0


if __name__ == "__main__":
    sys.exit(run(main))
