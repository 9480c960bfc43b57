"""Refine an estimate of a person walking up stairs, with the staircase as the scene.

What it shows: scene-aware refinement. A procedural walk climbs a staircase
(``physdyn.synthetic.walk`` with ``scene=``: the footholds land on the
treads); a seeded "monocular estimate" of it (``physdyn.synthetic.corrupt``:
sunk ~3 cm, noisy, jittery, drifting) is refined with ``physdyn.refine`` on
``physdyn.Scene.stairs``, so the feet end up on the treads, not inside the
steps. Prints the paper-style metrics table of the input and the result
against the ground truth, on the body's own sole points, and saves the result.
Penetration is DESIGN.md's vertical clearance ``y - h(x, z)``: a toe touching a
riser's face, a millimetre or two inside it, counts as deep as the step is high
(on the default walk no sole point ends inside: a standing foot's joint sphere
keeps it off the riser ahead, and a sphere lifted over a riser's edge ends at
most 4.3 mm inside it, for a frame).

Run::

    python examples/refine_on_stairs.py [--steps 10] [--rise 0.15] [--out refined_stairs.npz]

(The real stair clip in ../shared/data, ``phalp_stair_up.pkl``, has no known
stair geometry, so this example uses the synthetic walk, where it is exact.)
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from _common import finite, positive, run, suffixed

import physdyn
from physdyn import metrics, synthetic


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    ap.add_argument("--steps", type=positive(int), default=10, help="heel strikes of the walk")
    ap.add_argument("--rise", type=positive(), default=0.15, help="riser height [m]")
    ap.add_argument("--tread", type=positive(), default=0.35, help="tread depth [m]")
    ap.add_argument("--stairs", type=positive(int), default=3, help="number of steps")
    ap.add_argument("--start", type=finite, default=1.0, help="first riser distance along z [m]")
    ap.add_argument(
        "--out", type=suffixed(".npz"), default="refined_stairs.npz", help="result file"
    )
    args = ap.parse_args()

    scene = physdyn.Scene.stairs(
        step_height=args.rise,
        step_depth=args.tread,
        n_steps=args.stairs,
        origin=(0.0, 0.0, args.start),
        landing=6.0,
    )
    body = physdyn.Humanoid.default()
    print("data: physdyn.synthetic walk (ground truth) and its corrupted estimate")
    gt = synthetic.walk(body, n_steps=args.steps, scene=scene)
    est = synthetic.corrupt(gt, seed=0, body=body)
    top = gt.joints[-1, [10, 11], 1].min() - body.skeleton.toe_drop
    print(
        f"scene: {scene.name}; walk of {gt.n_frames} frames at {gt.fps:g} fps, "
        f"climbs to y = {top:.2f} m"
    )

    result = physdyn.refine(est, body=body, scene=scene, config=physdyn.Config.default())
    print(
        f"refined: {int(np.sum(result.status == 0))}/{result.n_frames} frames solved; "
        f"wrote {result.save(args.out)}"
    )
    # Scored on the body's own sole points, the ones the optimizer keeps out of the
    # steps (the joints' approximation of the soles sits a few millimetres off them).
    soles = {
        name: body.point_positions(q)[:, 24:]
        for name, q in (
            ("gt", body.q_from_smpl(gt.poses, gt.pelvis)),
            ("input", body.q_from_smpl(est.poses, est.pelvis)),
            ("refined", result.q),
        )
    }
    rows = {
        name: metrics.evaluate(
            j,
            gt.joints,
            fps=gt.fps,
            scene=scene,
            contacts=gt.contacts,
            pred_feet=soles[name],
            gt_feet=soles["gt"],
        )
        for name, j in (("input", est.joints), ("refined", result.joints))
    }
    print(metrics.format_table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(run(main))
