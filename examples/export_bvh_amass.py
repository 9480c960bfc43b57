"""Export a motion and its contact forces to standard files, then read them back.

What it shows: the writers of ``physdyn.formats``: a refined motion written as
a BVH file with the SMPL skeleton (opens in Blender, MotionBuilder, ...), as
an AMASS-style ``.npz`` (z up, SMPL-H pose vector), and its contact forces and
labels as CSV; each file is read back with ``physdyn.formats.read`` /
``read_contact_labels`` and compared with what was written.

Run::

    python examples/export_bvh_amass.py [RESULT.npz] [--out-dir exported]

Without a result file it refines a short synthetic walk first
(``physdyn.synthetic``).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np
from _common import positive, run
from scipy.spatial.transform import Rotation

import physdyn
from physdyn import formats, synthetic
from physdyn.formats.csv import read_contact_labels, write_contacts_csv


def angle_error_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Largest rotation angle between two pose arrays (T, 24, 3) [deg]."""
    d = Rotation.from_rotvec(a.reshape(-1, 3)).inv() * Rotation.from_rotvec(b.reshape(-1, 3))
    return float(np.degrees(d.magnitude().max()))


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    ap.add_argument("result", nargs="?", help="a physdyn result .npz (physdyn refine --out)")
    ap.add_argument("--out-dir", default="exported", help="output folder")
    ap.add_argument(
        "--steps", type=positive(int), default=4, help="walk length without a result file"
    )
    args = ap.parse_args()
    out = Path(args.out_dir)

    if args.result:
        print(f"data: {args.result}")
        result = physdyn.RefinedMotion.load(args.result)
    else:
        print("data: no result given; refining a short physdyn.synthetic walk")
        body = physdyn.Humanoid.default()
        gt = synthetic.walk(body, n_steps=args.steps)
        result = physdyn.refine(synthetic.corrupt(gt, body=body), body=body)
    motion = result.to_motion()

    bvh = formats.write(out / "motion.bvh", motion)
    back = formats.read(bvh)
    print(
        f"wrote {bvh}: {back.n_frames} frames at {back.fps:g} fps; read back: "
        f"max rotation error {angle_error_deg(motion.poses, back.poses):.2e} deg, "
        f"max pelvis error {np.abs(back.pelvis - motion.pelvis).max():.2e} m"
    )

    amass = formats.write(out / "motion_amass.npz", motion, format="amass")
    with warnings.catch_warnings():  # SMPL-H has no SMPL hand joints: the reader says so
        warnings.simplefilter("ignore", UserWarning)
        back = formats.read(amass)
    print(
        f"wrote {amass} (z up, SMPL-H poses (T, 156)); read back: "
        f"max rotation error {angle_error_deg(motion.poses[:, :22], back.poses[:, :22]):.2e} "
        f"deg (joints 0-21; SMPL-H has no SMPL hand joints), "
        f"max pelvis error {np.abs(back.pelvis - motion.pelvis).max():.2e} m"
    )

    csv = write_contacts_csv(
        out / "contacts.csv", result.contact_forces, result.contact_labels, fps=result.fps
    )
    labels = read_contact_labels(csv)
    print(
        f"wrote {csv}: forces [N] and labels of 4 foot points; read back labels: "
        f"max error {np.abs(labels - result.contact_labels).max():.2e}"
    )
    peak = np.linalg.norm(result.contact_forces, axis=-1).sum(axis=1).max()
    print(f"peak total ground reaction force {peak:.0f} N")
    return 0


if __name__ == "__main__":
    sys.exit(run(main))
