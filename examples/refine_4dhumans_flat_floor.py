"""Refine a real 4D-Humans / PHALP track of a person walking on a flat floor.

What it shows: the monocular pipeline end to end on real estimator output:

1. ``physdyn.formats.read`` on a PHALP pickle (camera-frame SMPL), with the
   real camera's focal length (1500 px, the formats author's choice for the
   clip; the stored depths assume a 37500 px telephoto);
2. smooth it as ``physdyn refine`` does a per-frame estimate (a One-Euro filter,
   ``physdyn.frontend.ESTIMATE_SMOOTHING``: the raw track's jitter is about 30 times
   the benchmark's simulated estimates');
3. the floor is unknown (static camera of unknown tilt): fit a plane to the
   body's sole points where the feet are slow and low
   (``physdyn.frontend.fit_floor``) and level the world to it
   (``physdyn.frontend.level_to_floor``);
4. resample the 30 fps video rate to the optimizer's 60 fps (explicitly: at
   30 fps the semi-implicit step is too coarse for this clip) and
   ``physdyn.refine`` on ``Scene.flat()`` with the clip's hand-annotated
   contact labels when present;
5. save the result and print physics metrics (no ground truth exists for a
   web video): foot sliding, penetration, floating, jitter, root residual.
   They are per frame of the 60 fps result: foot sliding per frame is about half
   the figure at the video's 30 fps that README.md and benchmarks/RESULTS.md quote
   (16.6 -> 6.2 mm here against 31.9 -> 13.1 mm there, on the same hand labels).

Run::

    python examples/refine_4dhumans_flat_floor.py [TRACK.pkl [LABELS.csv]] [--out OUT.npz]

Without arguments it reads ``../shared/data/estimator/phalp_walk.pkl`` (and its
labels) when present, else a synthetic walk seen through a made-up tilted
static camera (``physdyn.synthetic``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

import physdyn
from physdyn import frontend, metrics, synthetic
from physdyn.formats.csv import read_contact_labels

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import positive, run, shared_data, suffixed


def synthetic_tilted(body: physdyn.Humanoid) -> physdyn.Motion:
    """A corrupted synthetic walk in a world tilted by 8 degrees and shifted down 1.2 m."""
    m = synthetic.corrupt(synthetic.walk(body, n_steps=5, fps=30.0), seed=1, body=body)
    R = Rotation.from_rotvec([np.radians(8.0), 0.0, np.radians(-3.0)])
    poses = m.poses.copy()
    poses[:, 0] = (R * Rotation.from_rotvec(poses[:, 0])).as_rotvec()
    pelvis = R.apply(m.pelvis) + [0.0, -1.2, 0.0]
    return physdyn.Motion(
        poses=poses,
        pelvis=pelvis,
        fps=m.fps,
        contacts=m.contacts,
        source="synthetic walk, tilted camera",
    )


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    ap.add_argument("track", nargs="?", help="PHALP / 4D-Humans .pkl")
    ap.add_argument("labels", nargs="?", help="contact labels CSV (left_touch, right_touch)")
    ap.add_argument("--focal", type=positive(), default=1500.0, help="real focal length [px]")
    ap.add_argument("--fps", type=positive(), default=30.0, help="video frame rate")
    ap.add_argument("--rate", type=positive(), default=60.0, help="optimizer frame rate")
    ap.add_argument(
        "--out", type=suffixed(".npz"), default="refined_4dhumans.npz", help="result file"
    )
    args = ap.parse_args()

    body = physdyn.Humanoid.default()
    track = Path(args.track) if args.track else shared_data("estimator/phalp_walk.pkl")
    labels = None
    if track is not None:
        print(f"data: {track} (real 4D-Humans/PHALP output, focal {args.focal:g} px)")
        motion = physdyn.formats.read(track, format="phalp", focal=args.focal, fps=args.fps)
        lab = Path(args.labels) if args.labels else track.with_name(track.stem + "_labels.csv")
        if lab.is_file():
            labels = read_contact_labels(lab)
            if labels.shape[0] != motion.n_frames:
                print(
                    f"labels: {lab} has {labels.shape[0]} rows for {motion.n_frames} frames; "
                    "estimating contacts instead"
                )
                labels = None
            else:
                print(f"labels: {lab}")
    else:
        print(
            "data: ../shared/data not found; using physdyn.synthetic (a walk seen through a "
            "tilted static camera)"
        )
        motion = synthetic_tilted(body)
        labels = motion.contacts

    motion = frontend.smooth_estimate(motion)  # as `physdyn refine` smooths an estimate
    cutoff, beta = frontend.ESTIMATE_SMOOTHING
    print(f"smoothed: One-Euro filter, min cutoff {cutoff:g} Hz, beta {beta:g}")

    # The floor: plane through the body's sole points (heel, toe) where the feet rest.
    q = body.q_from_smpl(motion.poses, motion.pelvis)
    soles = body.point_positions(q)[:, 24:]
    fit = frontend.fit_floor(soles, motion.fps)
    tilt = np.degrees(np.arccos(np.clip(fit.normal[1], -1.0, 1.0)))
    print(
        f"floor fit: normal {np.round(fit.normal, 3)} ({tilt:.1f} deg from +y), "
        f"residual {1000 * fit.residual_rms:.1f} mm, "
        f"{int(fit.inliers.sum())} inlier foot points"
    )
    motion = frontend.level_to_floor(motion, fit)
    scene = physdyn.Scene.flat()
    if motion.fps != args.rate:
        print(f"resampled {motion.n_frames} frames at {motion.fps:g} fps to {args.rate:g} fps")
        motion = motion.with_contacts(labels).resample(args.rate)
        labels = motion.contacts

    result = physdyn.refine(
        motion, body=body, scene=scene, config=physdyn.Config.default(), contacts=labels
    )
    path = result.save(args.out)
    print(
        f"refined {result.n_frames} frames at {result.fps:g} fps; "
        f"{int(np.sum(result.status == 0))} solved; wrote {path}"
    )

    ref_joints = body.joint_positions(body.q_from_smpl(motion.poses, motion.pelvis))
    rows = {}
    for name, joints in (("input (leveled)", ref_joints), ("refined", result.joints)):
        s = metrics.scene_metrics(joints, scene)
        rows[name] = {
            "jitter": metrics.jitter(joints, result.fps),
            "foot_sliding": metrics.foot_sliding(joints, contacts=result.contact_labels),
            **s,
        }
    print(metrics.format_table(rows))
    phys = metrics.physics_diagnostics(result.contact_forces, result.tau, mass=body.total_mass)
    print(
        f"root residual force: mean {phys['root_force_mean']:.1f} N, "
        f"max {phys['root_force_max']:.1f} N; feet carry {phys['weight_share_mean']:.2f} "
        "body weights on average"
    )
    return 0


if __name__ == "__main__":
    sys.exit(run(main))
