"""Dynamics benchmark: physdyn's one-pass dynamics against bare crba + nonLinearEffects.

The pass (:meth:`physdyn.Dynamics.compute`) returns M (symmetric), h, and the
Jacobians, drifts J̇v, positions and velocities of the 28 points (24 SMPL joints
and 4 foot points). It is timed against ``pinocchio.crba`` + ``nonLinearEffects``
on the same model in the same process, interleaved, best of many repeats, so
the ratio holds on a shared machine. Also timed: the naive per-point alternative
(``getFrameJacobian`` + ``getFrameClassicalAcceleration`` for each of the 28
frames), which the bulk computation replaces.

Run: ``python benchmarks/dynamics.py [--write]`` (``--write`` replaces the
"## Dynamics" section of benchmarks/RESULTS.md).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # tiny matrices: threads only wait

import argparse
import datetime
import sys
import timeit

import _report
import numpy as np
import pinocchio as pin

from physdyn import Dynamics, Humanoid


def per_call(fn, number: int, repeat: int) -> float:
    """Best time of one call [s] over ``repeat`` batches of ``number`` calls."""
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--write", action="store_true", help='replace "## Dynamics" in RESULTS.md')
    ap.add_argument("--states", type=int, default=20, help="random states to cycle through")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds")
    args = ap.parse_args(argv)

    body = Humanoid.default()
    model, data = body.model, body.model.createData()
    dyn = body.dynamics()  # the compiled (numba) point pass when available
    dyn_np = Dynamics(model, body.point_names, backend="numpy")
    rng = np.random.default_rng(0)
    states = []
    for _ in range(args.states):
        poses = rng.normal(0.0, 0.5, (24, 3))
        states.append((body.q_from_smpl(poses, rng.normal(0, 1, 3)), rng.normal(0, 2.0, model.nv)))
    it = iter(range(10**12))

    def bare() -> None:
        q, v = states[next(it) % len(states)]
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, v)

    def physdyn_pass() -> None:
        q, v = states[next(it) % len(states)]
        dyn.compute(q, v)

    def numpy_pass() -> None:
        q, v = states[next(it) % len(states)]
        dyn_np.compute(q, v)

    fids = [model.getFrameId(n) for n in body.point_names]
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def naive() -> None:
        q, v = states[next(it) % len(states)]
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, v)
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        J = np.empty((len(fids), 3, model.nv))
        out = np.empty((3, len(fids), 3))  # drifts, velocities, positions
        for k, f in enumerate(fids):
            J[k] = pin.getFrameJacobian(model, data, f, lwa)[:3]
            out[0, k] = pin.getFrameClassicalAcceleration(model, data, f, lwa).linear
            out[1, k] = pin.getFrameVelocity(model, data, f, lwa).linear
            out[2, k] = data.oMf[f].translation

    physdyn_pass()  # compile (or load from numba's cache) outside the timing
    rows = {"bare": [], "physdyn": [], "numpy": [], "naive": []}
    for _ in range(args.rounds):  # interleave so load changes hit all three alike
        rows["bare"].append(per_call(bare, 2000, 5))
        rows["physdyn"].append(per_call(physdyn_pass, 2000, 5))
        rows["numpy"].append(per_call(numpy_pass, 2000, 5))
        rows["naive"].append(per_call(naive, 500, 5))
    best = {k: min(v) for k, v in rows.items()}
    ratios = [p / b for p, b in zip(rows["physdyn"], rows["bare"], strict=True)]
    ratio = min(ratios)
    median = float(np.median(ratios))
    np_median = float(np.median([n / b for n, b in zip(rows["numpy"], rows["bare"], strict=True)]))
    met = "met" if ratio < 4.0 else "NOT met"
    cmd = "python benchmarks/dynamics.py" + (" " + " ".join(argv) if argv else " --write")
    text = "\n".join(
        [
            f"Command: `{cmd}` ({datetime.date.today().isoformat()})",
            "",
            "Machine: " + _report.machine(("numpy", "pin", "numba")),
            "",
            f"Model: `Humanoid.default()`, nq {model.nq}, nv {model.nv}; {len(fids)} points "
            f"(24 SMPL joints + 4 foot points); {args.states} random states cycled; best of "
            f"{args.rounds} interleaved rounds x 5 repeats.",
            "",
            "| per call | time |",
            "| --- | --- |",
            f"| `pinocchio.crba` + `nonLinearEffects` (bare) | {best['bare'] * 1e6:.1f} µs |",
            f"| `Dynamics.compute` (backend `{dyn.backend}`): M (symmetric), h, 28 Jacobians, "
            f"drifts, positions, velocities | {best['physdyn'] * 1e6:.1f} µs |",
            f"| the same with `backend='numpy'` (no numba) | {best['numpy'] * 1e6:.1f} µs "
            f"(median {np_median:.2f}x bare) |",
            f"| same quantities with `getFrameJacobian`, `getFrameClassicalAcceleration`, "
            f"`getFrameVelocity` per point | {best['naive'] * 1e6:.1f} µs |",
            "",
            f"Ratio physdyn / bare, per round: {', '.join(f'{r:.2f}' for r in ratios)}; best "
            f"**{ratio:.2f}x**, median {median:.2f}x (target < 4x: {met} for the best round, "
            f"{'met' if median < 4.0 else 'NOT met'} for the median). The per-point calls cost "
            f"{best['naive'] / best['physdyn']:.1f}x the compiled pass.",
        ]
    )
    print(text)
    if args.write:
        _report.write_section("Dynamics", text)
        print(f"wrote the Dynamics section of {_report.RESULTS}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
