"""``physdyn demo``: the embedded example, end to end, with no data files.

A procedural walk (:func:`physdyn.synthetic.walk`) approaches a short
staircase over flat ground, climbs it and continues on the landing: that is
the ground truth. :func:`physdyn.synthetic.corrupt` turns it into a
"monocular estimate" (sunk ~3 cm into the floor, noisy joint rotations,
pelvis jitter, slow drift), which is refined with the ``paper`` preset and
with the chosen preset (``default``). Everything is measured against the
ground truth with :func:`physdyn.metrics.evaluate` and written to one folder:

=================  ==============================================================
``result.npz``     the refined motion (:meth:`physdyn.RefinedMotion.save`)
``input.npz``      the corrupted estimate (motion file, input of ``physdyn refine``)
``gt.npz``         the ground-truth walk (motion file with contact labels)
``viewer.html``    MeshCat viewer: result, input (blue) and ground truth (green)
``plots/*.png``    contact forces, foot clearance, root residual, solve time
``report.md``      the metrics table in the paper's layout and the run's numbers
=================  ==============================================================

Every file is written atomically (:mod:`physdyn.io`).
"""

from __future__ import annotations

import os
import sys
import time
import warnings
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from physdyn.errors import InputError

__all__ = ["DEMO_N_STEPS", "demo_scene", "run_demo"]

#: Heel strikes of the demo walk: ~6.5 s at 60 fps (~390 frames).
DEMO_N_STEPS = 13

# The staircase: first riser 2.5 m ahead of the start, 3 x 15 cm, 35 cm treads,
# a landing long enough for the rest of the walk.
_STAIRS: dict[str, Any] = {"step_height": 0.15, "step_depth": 0.35, "n_steps": 3, "landing": 4.5}
_STAIRS_ORIGIN = (0.0, 0.0, 2.5)


def demo_scene() -> Any:
    """The demo scene: a floor at y = 0 with 3 stairs starting 2.5 m along +z.

    Returns:
        A :class:`physdyn.Scene`.
    """
    from physdyn.scene import Scene

    return Scene.stairs(origin=_STAIRS_ORIGIN, name="demo: flat approach + 3 stairs", **_STAIRS)


def _status_summary(status: np.ndarray) -> str:
    from physdyn.qp import QPStatus
    from physdyn.refinement import REFERENCE_FILLED

    counts = Counter(int(s) for s in np.asarray(status))
    parts = []
    for code, n in sorted(counts.items()):
        name = QPStatus.NAMES.get(code & ~REFERENCE_FILLED, f"status {code}")
        if code & REFERENCE_FILLED:
            name += " (reference filled)"
        parts.append(f"{n} {name}")
    return ", ".join(parts)


def _say(msg: str, quiet: bool) -> None:
    if not quiet:
        print(msg, flush=True)


def run_demo(
    out_dir: str | os.PathLike[str] = "physdyn-demo",
    n_steps: int = DEMO_N_STEPS,
    progress: bool | None = None,
    preset: str = "default",
    viewer: bool = True,
    plots: bool = True,
    quiet: bool = False,
    seed: int = 0,
) -> dict[str, Any]:
    """Run the embedded example and write its files to ``out_dir``.

    Args:
        out_dir: Output folder (created).
        n_steps: Heel strikes of the walk (13: ~6.5 s; a small number such as
            4 is a quick check that stays on the flat approach).
        progress: Progress bars of the refinement (default: only when stderr
            is a terminal).
        preset: The preset compared with ``paper`` (a name of
            :data:`physdyn.config.PRESETS`).
        viewer: Write ``viewer.html``.
        plots: Write ``plots/*.png``.
        quiet: Print nothing.
        seed: Seed of the estimate's error.

    Returns:
        Dict with ``files`` (name -> Path), ``metrics`` (row name -> metrics
        dict, rows ``input``, ``paper`` and the preset), ``results`` (preset
        name -> :class:`physdyn.RefinedMotion`), ``gt`` and ``input``
        (:class:`physdyn.Motion`), ``scene``, ``body``, ``frames``,
        ``fps_achieved`` (preset -> frames per second of the refinement) and
        ``seconds`` (total wall time).

    Raises:
        InputError: For an unknown preset, or a folder where a file goes (or the
            other way round) in ``out_dir``, before any work.
    """
    from physdyn import metrics, synthetic
    from physdyn.body import Humanoid
    from physdyn.config import Config
    from physdyn.io import atomic_write_text
    from physdyn.refinement import RefineWarning, refine

    t_start = time.perf_counter()
    cfg = Config.preset(preset)  # fail early on a bad name
    out = Path(out_dir)
    # Fail before the work, not with half the files written.
    for name in ("result.npz", "input.npz", "gt.npz", "viewer.html", "report.md", "plots"):
        if (out / name).is_dir() != (name == "plots") and (out / name).exists():
            found = "a file" if name == "plots" else "a folder"
            expected = "a folder to write into" if name == "plots" else "a file to write"
            raise InputError(str(out / name), "(file)", expected, found)
    out.mkdir(parents=True, exist_ok=True)
    body = Humanoid.default()
    scene = demo_scene()

    _say(f"{scene.name}; subject {body.height:.2f} m, {body.mass:g} kg", quiet)
    gt = synthetic.walk(body, n_steps=n_steps, scene=scene)
    est = synthetic.corrupt(gt, seed=seed, body=body)
    T, fps = gt.n_frames, gt.fps
    _say(f"ground truth: procedural walk, {T} frames at {fps:g} fps ({T / fps:.1f} s)", quiet)
    _say("input: the walk sunk 3 cm, with pose noise, pelvis jitter and drift", quiet)

    names = ["paper"] if preset == "paper" else ["paper", preset]
    results: dict[str, Any] = {}
    rate: dict[str, float] = {}
    # The compiled kernels are built on a machine's first run (numba caches them on
    # disk): outside the timed runs, so that a rate is the refinement's, not the build's.
    t0 = time.perf_counter()
    for name in names:
        c = cfg if name == preset else Config.preset(name)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RefineWarning)
            refine(est.slice(0, 4), body=body, scene=scene, config=c, progress=False)
    if time.perf_counter() - t0 > 2.0:
        _say(f"compiled the numba kernels in {time.perf_counter() - t0:.0f} s (once)", quiet)
    for name in names:
        c = cfg if name == preset else Config.preset(name)
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            if name != preset:  # the published method's weak support is its row's finding
                warnings.simplefilter("ignore", RefineWarning)
            results[name] = refine(est, body=body, scene=scene, config=c, progress=progress)
        dt = time.perf_counter() - t0
        rate[name] = T / dt if dt > 0 else float("inf")
        _say(f"refined with preset '{name}' in {dt:.2f} s ({rate[name]:.0f} frames/s)", quiet)

    gt_points = body.point_positions(body.q_from_smpl(gt.poses, gt.pelvis))

    def score(q: np.ndarray) -> dict[str, float]:
        # The body's own joints and sole points, for every row alike.
        points = body.point_positions(q)
        return metrics.evaluate(
            points[:, :24],
            gt_points[:, :24],
            fps=fps,
            scene=scene,
            contacts=gt.contacts,
            pred_feet=points[:, 24:],
            gt_feet=gt_points[:, 24:],
        )

    rows = {"input": score(body.q_from_smpl(est.poses, est.pelvis))}
    rows.update({name: score(results[name].q) for name in names})
    floor_gt = score(body.q_from_smpl(gt.poses, gt.pelvis))
    table = metrics.format_table(rows, markdown=True)

    files: dict[str, Path] = {}
    main = results[preset]
    files["result"] = main.save(out / "result.npz")
    files["input"] = est.save(out / "input.npz")
    files["gt"] = gt.save(out / "gt.npz")
    if viewer:
        from physdyn.viz import view_result

        files["viewer"] = view_result(
            main,
            body,
            scene,
            reference_q=body.q_from_smpl(est.poses, est.pelvis),
            gt_q=body.q_from_smpl(gt.poses, gt.pelvis),
            out=out / "viewer.html",
        )
    if plots:
        from physdyn.viz import plot_all

        for name, path in plot_all(main, body, scene, out / "plots").items():
            files[f"plot:{name}"] = path

    phys = {name: results[name].physics(scene) for name in names}
    lines = [
        "# physdyn demo",
        "",
        f"Scene: {scene.name}. Subject: SMPL neutral skeleton, {body.height:.2f} m, "
        f"{body.total_mass:g} kg.",
        f"Ground truth: `physdyn.synthetic.walk`, {T} frames at {fps:g} fps "
        f"({T / fps:.1f} s). Input: `physdyn.synthetic.corrupt(seed={seed})` of it.",
        "Contact labels: the ground truth's (as MoviCam provides them).",
        "",
        "Metrics against the ground truth (mm, RTE %, jitter 10 m/s^3; DESIGN.md §8):",
        "",
        table,
        "",
        "For scale, the ground truth scored against itself has penetration "
        f"{floor_gt['penetration_pct']:.1f} % / {floor_gt['penetration_mm']:.1f} mm and "
        f"foot sliding {floor_gt['foot_sliding']:.1f} mm: the walk puts the soles exactly on "
        "the surface, and in SMPL's rest pose the left toe point sits 0.35 mm under the sole.",
        "",
        "Run:",
        "",
    ]
    for name in names:
        r = results[name]
        lines.append(
            f"- `{name}`: {r.n_frames} frames, {rate[name]:.0f} frames/s achieved "
            f"(QP {1000 * float(np.mean(r.solve_time)):.2f} ms/frame); "
            f"status: {_status_summary(r.status)}; the feet carry "
            f"{phys[name]['weight_share_mean']:.0%} of the body weight on average"
        )
    lines += [
        f"- `{preset}` physics: root residual force mean "
        f"{phys[preset]['root_force_mean']:.1f} N (max {phys[preset]['root_force_max']:.1f} N), "
        f"feet carry {phys[preset]['weight_share_mean']:.2f} body weights on average, "
        f"friction-cone violations {100 * phys[preset]['friction_violation']:.1f} %",
        "",
        "Files: " + ", ".join(f"`{p.relative_to(out)}`" for p in files.values()),
        "",
    ]
    files["report"] = atomic_write_text(out / "report.md", "\n".join(lines))
    seconds = time.perf_counter() - t_start

    if not quiet:
        print()
        print(metrics.format_table(rows))
        print()
        for key, path in files.items():
            print(f"wrote {path}  ({key})")
        if viewer:
            print(f"open {files['viewer']} in a browser to watch the result")
        print(f"done in {seconds:.1f} s")
    return {
        "files": files,
        "metrics": rows,
        "results": results,
        "gt": gt,
        "input": est,
        "scene": scene,
        "body": body,
        "frames": T,
        "fps_achieved": rate,
        "seconds": seconds,
    }


if __name__ == "__main__":  # pragma: no cover
    run_demo(sys.argv[1] if len(sys.argv) > 1 else "physdyn-demo")
