"""Inverse dynamics of motion capture: joint torques and ground reaction forces.

What it shows: the body as a plain rigid-body dynamics library, no optimizer:

1. read real motion capture (the CMU walk ``cmu_131_01_walk.bvh``, retargeted
   to SMPL's 24 joints) or, without the data, ``physdyn.synthetic.walk``;
2. fit the body to it (``Humanoid.from_joints``: bone lengths from the data),
   ``body.q_from_smpl`` for configurations, ``body.velocities`` (Lie-group
   differences) and accelerations by Lie finite differences of those;
3. ``pinocchio.rnea`` on ``body.model`` gives the generalised forces that
   produce the motion with no contact: the root rows are the external wrench
   the ground must supply (the "root residual");
4. ``physdyn.Dynamics`` gives the foot-point Jacobians; a least-squares split
   of that wrench over the feet in contact (no friction cone, for brevity)
   gives ground reaction forces, and the joint torques that go with them.
   Velocities and accelerations are low-passed (6 Hz by default), as is usual
   in inverse dynamics, since finite differences amplify marker noise.

Prints the peak knee torques, the root residual before and after the
contact forces, and the body-weight share carried by the feet.

Run::

    python examples/inverse_dynamics_of_mocap.py [MOTION.bvh|.npz] [--frames 240]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.ndimage import gaussian_filter1d

import physdyn
from physdyn.contacts import estimate_contacts
from physdyn.errors import InputError

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import finite, positive, run, shared_data


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    ap.add_argument("motion", nargs="?", help="BVH / AMASS / physdyn motion file")
    ap.add_argument("--frames", type=int, default=0, help="use only the first N frames (0: all)")
    ap.add_argument("--mass", type=positive(), default=70.0, help="subject mass [kg]")
    ap.add_argument(
        "--cutoff",
        type=finite,
        default=6.0,
        help="low-pass cutoff of velocities and accelerations [Hz] (0: none)",
    )
    args = ap.parse_args()
    if args.frames < 0 or 0 < args.frames < 3:  # accelerations need 3 frames
        raise InputError("--frames", "frames", "0 (all) or at least 3", str(args.frames))

    path = Path(args.motion) if args.motion else shared_data("motion/cmu_131_01_walk.bvh")
    if path is not None:
        print(f"data: {path}")
        motion = physdyn.formats.read(path)
    else:
        print("data: ../shared/data not found; using physdyn.synthetic.walk")
        motion = physdyn.synthetic.walk(n_steps=6)
    if args.frames:
        motion = motion.slice(0, args.frames)
    if motion.joints is not None:
        body = physdyn.Humanoid.from_joints(motion.joints, mass=args.mass)
    else:
        body = physdyn.Humanoid.default(mass=args.mass)
    model, data = body.model, body.model.createData()
    fps, T = motion.fps, motion.n_frames
    print(f"{T} frames at {fps:g} fps; body {body.height:.2f} m, {body.total_mass:g} kg")

    q = body.q_from_smpl(motion.poses, motion.pelvis)
    q[:, 1] -= body.point_positions(q)[:, 24:, 1].min()  # soles on y = 0 (mocap floor offset)
    v = body.velocities(q, fps)  # v[t] = difference(q[t-1], q[t]) fps
    a = np.zeros_like(v)
    a[:-1] = (v[1:] - v[:-1]) * fps  # consistent with v[t+1] = v[t] + dt a[t]
    a[-1] = a[-2]
    if args.cutoff > 0:  # the usual low-pass of inverse dynamics: differences amplify noise
        sigma = fps / (2 * np.pi * args.cutoff)  # Gaussian with a -3 dB point near cutoff
        v = gaussian_filter1d(v, sigma, axis=0, mode="nearest")
        a = gaussian_filter1d(a, sigma, axis=0, mode="nearest")
    tau = np.array([pin.rnea(model, data, q[t], v[t], a[t]) for t in range(T)])

    # Contact forces at the feet that are on the floor: least squares on the root rows.
    dyn = body.dynamics()
    feet = body.point_positions(q)[:, 24:]
    on = estimate_contacts(feet, fps, physdyn.Scene.flat()) >= 0.5
    forces = np.zeros((T, 4, 3))
    tau_c = tau.copy()
    for t in range(T):
        k = np.flatnonzero(on[t])
        if not len(k):
            continue
        s = dyn.compute(q[t], v[t])
        Jc = s.jacobians[24:][k].reshape(-1, model.nv)  # (3k, 75), world frame
        lam, *_ = np.linalg.lstsq(Jc[:, :6].T, tau[t, :6], rcond=None)
        forces[t, k] = lam.reshape(-1, 3)
        tau_c[t] = tau[t] - Jc.T @ lam

    # Trim the ends: finite differences there are one-sided.
    sl = slice(2, T - 2)
    for side in ("left", "right"):
        idx = body.v_slices[physdyn.Skeleton.neutral().index(f"{side}_knee")]
        knee = np.linalg.norm(tau_c[sl][:, idx], axis=1)
        print(f"{side} knee torque: peak {knee.max():.1f} N m, median {np.median(knee):.1f} N m")
    weight = body.total_mass * 9.81
    r0 = np.linalg.norm(tau[sl, :3], axis=1)
    r1 = np.linalg.norm(tau_c[sl, :3], axis=1)
    print(
        f"root residual force without contacts: mean {r0.mean():.0f} N "
        f"({r0.mean() / weight:.2f} body weights: the ground must carry the body)"
    )
    print(
        f"root residual force with foot forces: mean {r1.mean():.1f} N, max {r1.max():.1f} N "
        "(what the foot forces cannot supply: a frame with no foot down, or a single "
        "contact point, whose force cannot also give the root's torque)"
    )
    share = forces[sl, :, 1].sum(axis=1) / weight
    print(
        f"feet carry {share.mean():.2f} body weights on average "
        f"(peak {share.max():.2f}); contact in {100 * on[sl].any(axis=1).mean():.0f} % of frames"
    )
    return 0


if __name__ == "__main__":
    sys.exit(run(main))
