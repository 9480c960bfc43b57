"""Refine a stair climb nobody scanned: footholds from the plants (``--scene auto``).

What it shows: :func:`physdyn.frontend.auto_scene`. A monocular estimate of a person
climbing stairs comes without the stairs. Levelled on one fitted floor, its raised
feet stand on nothing, and the root residual ("a hand of god") carries the body.
``auto_scene`` finds the plants that stand above the floor and bear the body, and
puts a box under each. The script refines the same estimate on the one floor and on
the footholds, after smoothing it as ``physdyn refine`` smooths a per-frame estimate
(:data:`physdyn.frontend.ESTIMATE_SMOOTHING`). It prints the footholds, the share of
the body weight the feet carry, the mean root residual force and (for the real clip)
the foot sliding on its hand-annotated contacts. It plots the feet's vertical force
over time as ``--out``/footholds.png and writes a viewer of the result on its
footholds (``--out``/viewer.html, unless ``--no-viewer``).

The estimate is the real 4D-Humans / PHALP stair climb of ``../shared/data``
(``estimator/phalp_stair_up.pkl``, focal length 1500 px). Without that folder the
script uses ``physdyn.synthetic``'s walk up the demo's stairs, corrupted.

Run::

    python examples/stand_a_stair_climb_on_footholds.py [--out footholds] [--no-viewer]
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np
from _common import run, shared_data

import physdyn
from physdyn import synthetic
from physdyn.frontend import auto_scene, level_on_fitted_floor, smooth_estimate
from physdyn.metrics import foot_sliding
from physdyn.refinement import RefineWarning, subject_body


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    ap.add_argument("--out", default="footholds", help="folder of the plot and the viewer")
    ap.add_argument("--no-viewer", action="store_true", help="do not write viewer.html")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    track = shared_data("estimator/phalp_stair_up.pkl")
    labels = None
    if track is not None:
        from physdyn.formats.csv import read_contact_labels

        motion = physdyn.formats.read(track, focal=1500)
        labels = read_contact_labels(track.with_name("phalp_stair_up_labels.csv"))
        print(f"data: {track.name}, {motion.n_frames} frames at {motion.fps:g} fps (real)")
    else:
        from physdyn.demo import demo_scene

        body = physdyn.Humanoid.default()
        walk = synthetic.walk(body, n_steps=13, scene=demo_scene())
        motion = synthetic.corrupt(walk, seed=0, body=body)
        print("data: ../shared/data not found: physdyn.synthetic's walk up stairs, corrupted")

    motion = smooth_estimate(motion)  # as `physdyn refine` does
    one_floor, _ = level_on_fitted_floor(motion)
    levelled, scene, fit, holds = auto_scene(motion)
    print(f"floor fitted to the feet: residual {fit.residual_rms * 1000:.1f} mm")
    print(f"footholds: {scene.name}")
    for f in holds:
        side = "left " if f.side == 0 else "right"
        print(
            f"  {side} foot, frames {f.frames[0]:3d}-{f.frames[1]:3d}: top {f.centre[1]:.2f} m "
            f"at x {f.centre[0]:+.2f}, z {f.centre[2]:+.2f}"
        )
    body = subject_body(levelled)
    weight = body.total_mass * 9.81
    runs = {
        "one floor": (one_floor, physdyn.Scene.flat()),
        "footholds": (levelled, scene),
    }
    forces = {}
    for name, (m, s) in runs.items():
        with warnings.catch_warnings():
            # The one floor's weak support is what this example shows: printed below.
            warnings.simplefilter("ignore", RefineWarning)
            r = physdyn.refine(m, body=body, scene=s, progress=False)
        d = r.physics(s)
        slide = ""
        if labels is not None:
            sliding = foot_sliding(body.point_positions(r.q)[:, 24:], contacts=labels)
            slide = f", foot sliding on the hand labels {sliding:.1f} mm"
        print(
            f"{name:9s}: the feet carry {d['weight_share_mean']:.2f} of the body weight, "
            f"the root residual {d['root_force_mean']:.0f} N{slide}"
        )
        forces[name] = r.contact_forces[..., 1].sum(axis=1) / weight
        if name == "footholds" and not args.no_viewer:
            html = physdyn.viz.view_result(r, body, s, out=out / "viewer.html")
            print(f"wrote {html}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.arange(len(forces["footholds"])) / motion.fps
    fig, ax = plt.subplots(figsize=(10, 4), dpi=100)
    for name, f in forces.items():
        ax.plot(t, f, lw=1.5, label=name)
    ax.axhline(1.0, color="gray", lw=0.8, ls="--")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("feet's vertical force [body weights]")
    ax.set_title("what carries the body: the feet (lines) or the root residual (the rest)")
    ax.legend()
    fig.tight_layout()
    png = out / "footholds.png"
    fig.savefig(png)
    plt.close(fig)
    print(f"wrote {png}")
    return 0


if __name__ == "__main__":
    sys.exit(run(main))
