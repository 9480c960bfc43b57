"""Compare the optimizer presets and the paper's ablations on one sequence.

What it shows: the configurations of ``physdyn.Config`` side by side, the way
the paper's Tables 1 and 2 are laid out: the input estimate, the published
formulation (``paper``), physdyn's ``default``, and the ablations on top of
``paper`` (``only_angular``, ``only_linear``, ``no_scene_no_root``), all
scored against the ground truth with ``physdyn.metrics.evaluate`` and printed
with ``physdyn.metrics.format_table``.

The sequence is the demo's: a procedural walk over a flat approach and up
three stairs (``physdyn.synthetic``), corrupted by a seeded estimator error.

Run::

    python examples/compare_presets.py [--steps 13] [--seed 0] [--markdown] [--flat]
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings

from _common import positive, run

import physdyn
from physdyn import metrics, synthetic
from physdyn.demo import demo_scene
from physdyn.refinement import RefineWarning

PRESETS = ("paper", "default", "only_angular", "only_linear", "no_scene_no_root")


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    ap.add_argument("--steps", type=positive(int), default=13, help="heel strikes of the walk")
    ap.add_argument("--seed", type=int, default=0, help="seed of the estimate's error")
    ap.add_argument("--flat", action="store_true", help="flat floor instead of the stairs")
    ap.add_argument("--markdown", action="store_true", help="print a Markdown table")
    args = ap.parse_args()

    body = physdyn.Humanoid.default()
    scene = physdyn.Scene.flat() if args.flat else demo_scene()
    print("data: physdyn.synthetic walk (ground truth) and its corrupted estimate")
    gt = synthetic.walk(body, n_steps=args.steps, scene=scene)
    est = synthetic.corrupt(gt, seed=args.seed, body=body)
    print(f"scene: {scene.name}; {gt.n_frames} frames at {gt.fps:g} fps")

    def soles(q):  # the body's own sole points, which the optimizer controls
        return body.point_positions(q)[:, 24:]

    gt_feet = soles(body.q_from_smpl(gt.poses, gt.pelvis))

    def score(joints, feet):
        return metrics.evaluate(
            joints,
            gt.joints,
            fps=gt.fps,
            scene=scene,
            contacts=gt.contacts,
            pred_feet=feet,
            gt_feet=gt_feet,
        )

    rows = {"input": score(est.joints, soles(body.q_from_smpl(est.poses, est.pelvis)))}
    for name in PRESETS:
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            # The scene is the ground truth's: weak support is the preset's, printed below.
            warnings.simplefilter("ignore", RefineWarning)
            r = physdyn.refine(est, body=body, scene=scene, config=physdyn.Config.preset(name))
        rows[name] = score(r.joints, soles(r.q))
        print(
            f"{name}: {r.n_frames / (time.perf_counter() - t0):.0f} frames/s, "
            f"{int((r.status != 0).sum())} frames not solved normally, the feet carry "
            f"{r.physics(scene)['weight_share_mean']:.2f} of the body weight"
        )
    print()
    print(metrics.format_table(rows, markdown=args.markdown))
    return 0


if __name__ == "__main__":
    sys.exit(run(main))
