"""Diagnostic plots of a refinement result (matplotlib, Agg, PNG).

Every figure is drawn with an explicit ``Figure`` + Agg canvas (no pyplot state,
no display needed) at ``FIGSIZE`` inches and ``DPI`` dots per inch, so each PNG
is exactly ``FIGSIZE * DPI`` = 1000 x 400 pixels; files are written atomically.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from physdyn.errors import InputError, check_shape

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from physdyn.body import Humanoid

__all__ = [
    "DPI",
    "FIGSIZE",
    "plot_all",
    "plot_clearance",
    "plot_comparison",
    "plot_contact_forces",
    "plot_root_residual",
    "plot_solve_time",
]

#: Figure size [inch] and resolution [dot/inch]: 1000 x 400 pixel PNGs.
FIGSIZE = (10.0, 4.0)
DPI = 100
G = 9.81
FOOT_POINTS = ("left_heel", "left_toe", "right_heel", "right_toe")


def _figure() -> tuple[Figure, Axes]:
    fig = _blank()
    return fig, fig.add_subplot(1, 1, 1)


def _blank() -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=FIGSIZE, dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: str | os.PathLike[str]) -> Path:
    from physdyn.io import atomic_write

    fig.tight_layout()
    return atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=DPI))


def _fps(fps: Any) -> float:
    f = float(np.asarray(fps).reshape(()))
    if not np.isfinite(f) or f <= 0:
        raise InputError("plot", "fps", "a positive frame rate [Hz]", f"{f}")
    return f


def _time_axis(
    ax: Axes,
    t: np.ndarray,
    fps: float,
    ylabel: str,
    title: str,
    loc: str = "upper right",
    ncol: int = 1,
) -> None:
    """Labels, the time span of ``t`` [s] (one frame when T = 1), legend and grid."""
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.set_xlim(t[0], t[-1] if len(t) > 1 else t[0] + 1 / fps)
    ax.legend(loc=loc, fontsize=8, ncol=ncol)  # type: ignore[call-overload]
    ax.grid(alpha=0.3)


def _shade(
    ax: Axes,
    t: np.ndarray,
    on: np.ndarray,
    color: str,
    label: str | None,
    band: tuple[float, float] = (0.0, 1.0),
    alpha: float = 0.15,
) -> None:
    """Shade the time spans where ``on`` (T,) bool is true.

    ``band``: the shade's vertical extent as fractions of the axes' height; two
    series in separate bands never overlap into a colour the legend lacks.
    """
    if not on.any():
        return
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    edges = np.diff(np.concatenate([[0], on.astype(int), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    for k, (a, b) in enumerate(zip(starts, stops, strict=True)):
        ax.axvspan(
            t[a] - dt / 2,
            t[b - 1] + dt / 2,
            ymin=band[0],
            ymax=band[1],
            color=color,
            alpha=alpha,
            lw=0,
            label=label if k == 0 else None,
        )


def plot_contact_forces(
    forces: np.ndarray,
    labels: np.ndarray | None,
    fps: float,
    mass: float,
    path: str | os.PathLike[str],
) -> Path:
    """Vertical ground reaction force per foot and in total, against body weight.

    Args:
        forces: (T, 4, 3) contact forces [N] in world (y up) at the foot points
            ``left_heel, left_toe, right_heel, right_toe``.
        labels: (T, 4) contact labels in [0, 1] (shaded where a foot's heel or
            toe label is >= 0.5), or ``None``.
        fps: Frame rate [Hz].
        mass: Body mass [kg]; the dashed line is the weight m g [N].
        path: Output PNG.

    Returns:
        The path written (1000 x 400 px).
    """
    forces = check_shape(forces, (None, 4, 3), "contact_forces", "plot_contact_forces")
    T = forces.shape[0]
    fps = _fps(fps)
    t = np.arange(T) / fps
    fy = forces[:, :, 1]
    left, right = fy[:, 0] + fy[:, 1], fy[:, 2] + fy[:, 3]
    fig, ax = _figure()
    # The total under the feet: in single support a foot's line covers it, not the reverse.
    ax.plot(t, left + right, color="k", lw=2.2, label="total", zorder=2)
    ax.plot(t, left, color="tab:red", lw=1.3, label="left foot (heel + toe)", zorder=3)
    ax.plot(t, right, color="tab:purple", lw=1.3, label="right foot (heel + toe)", zorder=3)
    ax.axhline(mass * G, color="0.4", ls="--", lw=1.0, label=f"body weight m g = {mass * G:.0f} N")
    ax.axhline(0.0, color="0.7", lw=0.8)
    if labels is not None:
        labels = check_shape(labels, (T, 4), "contact_labels", "plot_contact_forces")
        # A gait diagram under the zero line, one strip per foot: double support shows
        # as both strips, not as a blend of their colours that the legend lacks.
        lo, hi = ax.get_ylim()
        lo = min(lo, -0.12 * hi)
        ax.set_ylim(lo, hi)
        zero = -lo / (hi - lo)  # the zero line's height as a fraction of the axes
        strips = (
            ("left", slice(0, 2), "tab:red", (0.5 * zero, 0.9 * zero)),
            ("right", slice(2, 4), "tab:purple", (0.05 * zero, 0.45 * zero)),
        )
        for name, points, color, band in strips:
            on = (labels[:, points] >= 0.5).any(axis=1)
            _shade(ax, t, on, color, f"{name} foot in contact", band=band, alpha=0.5)
    _time_axis(
        ax, t, fps, "vertical force [N]", "Vertical ground reaction force", "upper right", ncol=2
    )
    return _save(fig, path)


def plot_clearance(
    points: np.ndarray, scene: Any, fps: float, path: str | os.PathLike[str]
) -> Path:
    """Foot clearance above the scene over time.

    Args:
        points: (T, 4, 3) world positions [m] of ``left_heel, left_toe, right_heel,
            right_toe``.
        scene: A :class:`~physdyn.scene.Scene` (its ``clearance(points)``), or
            ``None`` for a floor at y = 0.
        fps: Frame rate [Hz].
        path: Output PNG.

    Returns:
        The path written (1000 x 400 px). Negative clearance = penetration.
    """
    points = check_shape(points, (None, 4, 3), "points", "plot_clearance")
    T = points.shape[0]
    fps = _fps(fps)
    t = np.arange(T) / fps
    c = points[..., 1] if scene is None else np.asarray(scene.clearance(points), dtype=float)
    c = c * 100.0  # cm
    fig, ax = _figure()
    colors = ("tab:red", "salmon", "tab:purple", "plum")
    for j, name in enumerate(FOOT_POINTS):
        ax.plot(t, c[:, j], color=colors[j], lw=1.2, label=name.replace("_", " "))
    ax.axhline(0.0, color="k", lw=1.0)
    lo = min(float(c.min()), 0.0)
    if lo < 0:
        ax.axhspan(lo * 1.1 - 0.1, 0.0, color="tab:red", alpha=0.08, lw=0, label="penetration")
    _time_axis(
        ax,
        t,
        fps,
        "clearance y - h(x, z) [cm]",
        f"Foot clearance (min {c.min():.2f} cm)",
        "upper right",
        ncol=3,
    )
    return _save(fig, path)


def plot_root_residual(
    tau: np.ndarray,
    fps: float,
    mass: float,
    path: str | os.PathLike[str],
    contact_forces: np.ndarray | None = None,
) -> Path:
    """Norm of the root residual force over time, in body weights.

    Args:
        tau: (T, 75) generalised forces; ``tau[:, :3]`` is the residual force on
            the root [N] (``tau[:, 3:6]`` its torque [N m], not plotted).
        fps: Frame rate [Hz].
        mass: Body mass [kg] (1 body weight = m g).
        path: Output PNG.
        contact_forces: Optional (T, 4, 3) contact forces [N]: the frames where the
            feet do not push (:func:`physdyn.metrics.airborne_frames`) are shaded;
            only the residual holds the body up there.

    Returns:
        The path written (1000 x 400 px).
    """
    tau = check_shape(tau, (None, None), "tau", "plot_root_residual")
    if tau.shape[1] < 6:
        raise InputError("plot_root_residual", "tau", "an array (T, 75)", f"{tau.shape}")
    T = tau.shape[0]
    fps = _fps(fps)
    t = np.arange(T) / fps
    r = np.linalg.norm(tau[:, :3], axis=1) / (mass * G)
    fig, ax = _figure()
    if contact_forces is not None:
        from physdyn.metrics import airborne_frames

        forces = check_shape(contact_forces, (T, 4, 3), "contact_forces", "plot_root_residual")
        air = airborne_frames(forces, mass)
        _shade(ax, t, air, "tab:orange", f"no foot pushes ({air.mean():.0%} of frames)")
    ax.plot(t, r, color="tab:blue", lw=1.3, label="|root residual force| / (m g)")
    ax.axhline(0.0, color="0.7", lw=0.8)
    _time_axis(
        ax,
        t,
        fps,
        "residual force [body weights]",
        f"Root residual force (mean {r.mean():.3f}, max {r.max():.3f} body weights)",
    )
    return _save(fig, path)


def plot_solve_time(
    solve_time: np.ndarray, status: np.ndarray | None, path: str | os.PathLike[str]
) -> Path:
    """Per-frame solve time, failing frames (status != 0) marked.

    Args:
        solve_time: (T,) wall time per frame [s].
        status: (T,) int solver status (0 = solved), or ``None``.
        path: Output PNG.

    Returns:
        The path written (1000 x 400 px).
    """
    st = check_shape(solve_time, (None,), "solve_time", "plot_solve_time") * 1000.0
    T = st.shape[0]
    frames = np.arange(T)
    fig, ax = _figure()
    ax.plot(frames, st, color="tab:blue", lw=1.0, label="solve time")
    ax.axhline(
        float(np.median(st)), color="0.4", ls="--", lw=1.0, label=f"median {np.median(st):.2f} ms"
    )
    n_bad = 0
    if status is not None:
        status = np.asarray(status)
        if status.shape != (T,):
            raise InputError("plot_solve_time", "status", f"an array ({T},)", f"{status.shape}")
        bad = status != 0
        n_bad = int(bad.sum())
        if n_bad:
            ax.scatter(
                frames[bad],
                st[bad],
                color="tab:red",
                marker="x",
                s=25,
                zorder=3,
                label=f"status != 0 ({n_bad} frames)",
            )
    ax.set_xlabel("frame")
    ax.set_ylabel("time [ms]")
    ax.set_title(f"Per-frame solve time ({T} frames, {n_bad} not solved)")
    ax.set_xlim(0, max(T - 1, 1))
    ax.set_ylim(bottom=0)
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_all(
    result: Any, body: Humanoid, scene: Any, outdir: str | os.PathLike[str]
) -> dict[str, Path]:
    """Every plot the result has data for, as PNGs in ``outdir``.

    Args:
        result: Result-like (see :func:`physdyn.viz.meshcat_view.result_arrays`).
        body: The body (mass for the body weight; foot points for clearance).
        scene: Scene with ``height(x, z)`` or ``None``: the scene the result
            carries (:func:`physdyn.viz.meshcat_view.result_scene`), else the floor y = 0.
        outdir: Output folder (created).

    Returns:
        ``{"contact_forces", "clearance", "root_residual", "solve_time"}`` ->
        path, for those the result has data for (clearance always).
    """
    from physdyn.viz.meshcat_view import FOOT_POINTS as _FP
    from physdyn.viz.meshcat_view import result_arrays, result_scene

    r = result_arrays(result, body)
    if scene is None:
        scene = result_scene(result)
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    mass = float(body.total_mass)
    fps = r["fps"]
    paths: dict[str, Path] = {}
    if "contact_forces" in r:
        paths["contact_forces"] = plot_contact_forces(
            r["contact_forces"], r.get("contact_labels"), fps, mass, out / "contact_forces.png"
        )
    idx = [body.point_names.index(n) for n in _FP]
    feet = body.point_positions(r["q"])[:, idx]
    paths["clearance"] = plot_clearance(feet, scene, fps, out / "clearance.png")
    if "tau" in r:
        paths["root_residual"] = plot_root_residual(
            r["tau"], fps, mass, out / "root_residual.png", r.get("contact_forces")
        )
    if "solve_time" in r:
        paths["solve_time"] = plot_solve_time(
            r["solve_time"], r.get("status"), out / "solve_time.png"
        )
    return paths


def plot_comparison(
    rows: Mapping[str, Any],
    gt: Any,
    fps: float,
    outdir: str | os.PathLike[str],
    scene: Any = None,
    contacts: Any = None,
    feet: Mapping[str, Any] | None = None,
    gt_feet: Any = None,
) -> dict[str, Path]:
    """Predicted motions against the ground truth: what the metrics' tables average.

    Three PNGs (1000 x 400 px) in ``outdir``:

    * ``trajectories.png``: the pelvis path seen from above (x, z) and its height
      over time, in the world frame as given (no alignment);
    * ``foot_sliding.png``: the distance the planted toes travelled so far [cm],
      the cumulative sum of :func:`physdyn.metrics.foot_sliding_steps` over both
      toes (its slope is the sliding; the ground truth's own line is the floor);
    * ``foot_clearance.png``: the lowest sole point's clearance above the scene
      [cm] (:func:`physdyn.metrics.foot_clearance`; below 0 = penetration).

    Args:
        rows: Row name -> (T, 24, 3) predicted joints [m], SMPL order (e.g.
            ``{"input": ..., "default": ...}``).
        gt: (T, 24, 3) ground-truth joints [m]; drawn as ``ground truth``.
        fps: Frame rate [Hz].
        outdir: Output folder (created).
        scene: Scene with ``height(x, z)``, or ``None`` for a floor at y = 0.
        contacts: (T, 4) ground-truth contact labels for the sliding (else the
            ground-truth toe moving < 1 cm per frame), as in ``metrics.evaluate``.
        feet: Row name -> (T, 4, 3) exact sole points [m] (left_heel, left_toe,
            right_heel, right_toe); rows without them use the joints' approximation.
        gt_feet: (T, 4, 3) ground-truth sole points [m], or ``None``.

    Returns:
        ``{"trajectories", "foot_sliding", "foot_clearance"}`` -> path.

    Raises:
        InputError: Shapes that do not match, NaN, or no rows.
    """
    from physdyn import metrics

    g = check_shape(gt, (None, 24, 3), "gt", "plot_comparison")
    T = g.shape[0]
    fps = _fps(fps)
    if not rows:
        raise InputError("plot_comparison", "rows", "at least one predicted motion", "none")
    joints = {"ground truth": g}
    for name, j in rows.items():
        joints[name] = check_shape(j, (T, 24, 3), name, "plot_comparison")
    sole = {n: (feet or {}).get(n, j) for n, j in joints.items()}  # else from the joints
    if gt_feet is not None:
        sole["ground truth"] = gt_feet
    gt_sole = sole["ground truth"]
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    t = np.arange(T) / fps
    palette = ("k", *(f"C{k}" for k in range(10)))  # the truth in black, then matplotlib's cycle
    colors = dict(zip(joints, palette, strict=False))

    def style(name: str) -> dict[str, Any]:
        truth = name == "ground truth"
        return {"color": colors.get(name, "0.5"), "lw": 2.0 if truth else 1.2, "label": name}

    paths: dict[str, Path] = {}
    fig = _blank()
    top, height = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    for name, j in joints.items():
        top.plot(j[:, 0, 0], j[:, 0, 2], **style(name))
        height.plot(t, j[:, 0, 1], **style(name))
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("x [m]")
    top.set_ylabel("z [m]")
    top.set_title("Pelvis path, from above")
    top.grid(alpha=0.3)
    _time_axis(height, t, fps, "pelvis height y [m]", "Pelvis height", "best")
    paths["trajectories"] = _save(fig, out / "trajectories.png")

    fig, ax = _figure()
    for name, f in sole.items():
        steps = metrics.foot_sliding_steps(f, contacts, gt_sole)  # (T-1, 2) [mm]
        travelled = np.concatenate([[0.0], np.cumsum(np.nansum(steps, axis=1))]) / 10.0
        ax.plot(t, travelled, **{**style(name), "label": f"{name} ({travelled[-1]:.0f} cm)"})
    rule = "ground-truth labels" if contacts is not None else "ground-truth toe < 1 cm per frame"
    _time_axis(
        ax,
        t,
        fps,
        "planted toes' travel [cm]",
        f"Foot sliding: distance travelled by toes in contact ({rule})",
        "upper left",
    )
    paths["foot_sliding"] = _save(fig, out / "foot_sliding.png")

    fig, ax = _figure()
    lo = 0.0
    for name, f in sole.items():
        c = metrics.foot_clearance(f, scene) * 100.0  # cm
        lo = min(lo, float(c.min()))
        ax.plot(t, c, **{**style(name), "lw": style(name)["lw"] * 0.8})
    ax.axhline(0.0, color="k", lw=0.8)
    if lo < 0:
        ax.axhspan(lo * 1.1 - 0.1, 0.0, color="tab:red", alpha=0.08, lw=0, label="penetration")
    _time_axis(
        ax,
        t,
        fps,
        "lowest sole point y - h(x, z) [cm]",
        "Foot clearance above the scene",
        "upper right",
        ncol=3,
    )
    paths["foot_clearance"] = _save(fig, out / "foot_clearance.png")
    return paths
