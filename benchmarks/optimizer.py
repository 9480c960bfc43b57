"""Optimizer benchmark: physdyn.refine vs the earlier published QP formulation (clarabel).

Run::

    python benchmarks/optimizer.py [--frames 3000] [--baseline-frames 300] [--repeat 3] [--write]

Input: a >= 3000-frame 60 fps reference made from the AIST++ dance in
``../shared/data`` played forward, backward, forward... (continuous), shifted so
the lowest foot point is on y = 0, with seeded small noise; contact labels from
:func:`physdyn.contacts.labels_from_ground_truth` on its foot points. Without the
data folder a procedural motion is used (and the report says so).

Measured:

1. ``physdyn.refine`` end to end (frames/s) and its ``result.timings`` split per
   frame, statuses, mean ProxSuite iterations; ``--repeat`` runs, min / median.
2. The per-frame QP build + solve of physdyn (:class:`physdyn.qp.FrameQP`,
   warm-started, as in ``refine``) replayed on the states q[t], v[t] of the
   refined trajectory, and the earlier published formulation on the same states:
   unknowns ``x = [a; lambda; tau]`` (nv + 12 + nv), the equation of motion
   ``M a + h = tau + Jc^T lambda`` as equality rows (tau a full nv vector whose
   root entries are penalised, or with ``--root-residual hard`` constrained to
   zero), the friction cone as linear inequalities on lambda (the published
   4-face pyramid along +y: |lambda_x|, |lambda_z| <= mu lambda_y), the same PD and
   regulariser costs and the same no-sliding (anchored) and non-penetration rows, solved with
   ``qpsolvers.solve_problem(..., solver="clarabel")`` (no warm start: clarabel
   has none). Only build + solve is timed for both; the dynamics pass
   (``Dynamics.compute``), which both need, is reported separately.

BLAS threads default to 1 (``OPENBLAS_NUM_THREADS`` etc., unless already set):
the per-frame matrices are ~100 x 100 and a multi-threaded BLAS on a shared
machine makes the assembly several times slower.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import datetime  # noqa: E402
import shlex  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from dataclasses import dataclass, replace  # noqa: E402
from pathlib import Path  # noqa: E402

import _report  # noqa: E402  (benchmarks/_report.py, beside this script)
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402
import scipy.sparse as sp  # noqa: E402

import physdyn  # noqa: E402
from physdyn.body import Humanoid  # noqa: E402
from physdyn.config import Config  # noqa: E402
from physdyn.contacts import labels_from_ground_truth  # noqa: E402
from physdyn.dynamics import DynamicsState  # noqa: E402
from physdyn.motion import Motion  # noqa: E402
from physdyn.qp import (  # noqa: E402
    ANCHOR_REACH,
    N_CONTACT,
    FrameQP,
    FrameReference,
    QPStatus,
    Surface,
    tangents,
)
from physdyn.reference import frame_reference, tracked_reference  # noqa: E402
from physdyn.refinement import RefinedMotion, carried_anchors  # noqa: E402
from physdyn.scene import Scene  # noqa: E402

RESULTS = _report.RESULTS
REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data"
AISTPP = DATA / "motion" / "aistpp_gWA_dance_smpl.pkl"
FPS = 60.0


# --------------------------------------------------------------------------- input
def ping_pong_indices(n: int, frames: int) -> np.ndarray:
    """Frame indices 0..n-1, n-2..0, 1..n-1, ... (no repeated turning frame), ``frames`` long."""
    out: list[int] = []
    forward = True
    while len(out) < frames:
        seg = list(range(n)) if forward else list(range(n - 1, -1, -1))
        out.extend(seg[1:] if out else seg)
        forward = not forward
    return np.array(out[:frames])


def procedural_motion(frames: int, body: Humanoid) -> tuple[np.ndarray, np.ndarray]:
    """A dance-in-place motion (poses (T, 24, 3), pelvis (T, 3)) when no real data is present."""
    t = np.arange(frames) / FPS
    poses = np.zeros((frames, 24, 3))
    s = np.sin(2 * np.pi * 0.8 * t)
    poses[:, 0, 1] = 0.4 * np.sin(2 * np.pi * 0.2 * t)  # slow turn
    poses[:, 1, 0] = -0.35 * np.maximum(s, 0)  # left hip flexion
    poses[:, 2, 0] = -0.35 * np.maximum(-s, 0)  # right hip flexion
    poses[:, 4, 0] = 0.6 * np.maximum(s, 0)  # knees
    poses[:, 5, 0] = 0.6 * np.maximum(-s, 0)
    poses[:, 16, 2] = -1.0 + 0.3 * s  # arms down-ish, swinging
    poses[:, 17, 2] = 1.0 + 0.3 * s
    pelvis = np.tile(body.pelvis_rest, (frames, 1))
    pelvis[:, 0] = 0.3 * np.sin(2 * np.pi * 0.1 * t)
    return poses, pelvis


def build_reference(
    frames: int,
    body: Humanoid,
    seed: int = 0,
    rot_noise: float = 0.005,
    pos_noise: float = 0.002,
    procedural: bool = False,
) -> tuple[Motion, np.ndarray, str]:
    """The benchmark reference, its contact labels (T, 4) and a description of its source.

    Args:
        frames: Number of 60 fps frames.
        body: The body the lowest-foot shift is computed on.
        seed: Noise seed.
        rot_noise: Std of the white noise added to every joint rotation vector [rad].
        pos_noise: Std of the white noise added to the pelvis [m].
        procedural: Use the procedural motion even when the real data is present.
    """
    if AISTPP.is_file() and not procedural:
        from physdyn.formats.amass import read_aistpp

        src = read_aistpp(AISTPP)
        idx = ping_pong_indices(len(src.poses), frames)
        poses, pelvis = src.poses[idx].copy(), src.pelvis[idx].copy()
        desc = (
            f"AIST++ gWA dance ({len(src.poses)} frames, 60 fps) ping-pong to {frames} frames, "
            f"noise {rot_noise} rad / {pos_noise * 1000:.0f} mm (seed {seed})"
        )
    else:
        poses, pelvis = procedural_motion(frames, body)
        why = "requested" if procedural else f"{AISTPP} missing"
        desc = f"PROCEDURAL motion ({why}), {frames} frames"
    rng = np.random.default_rng(seed)
    poses = poses + rot_noise * rng.standard_normal(poses.shape)
    pelvis = pelvis + pos_noise * rng.standard_normal(pelvis.shape)
    feet = body.point_positions(body.q_from_smpl(poses, pelvis))[:, 24:]
    low = float(feet[..., 1].min())
    pelvis[:, 1] -= low
    feet = feet - np.array([0.0, low, 0.0])
    labels = labels_from_ground_truth(feet, Scene.flat())
    motion = Motion(poses=poses, pelvis=pelvis, fps=FPS, source="benchmark reference")
    return motion, labels, desc


def flat_surface(points: np.ndarray, scene: Scene, radius: np.ndarray) -> Surface:
    """Distances and normals of the 28 QP points (foot points first), as ``refine`` on floors."""
    p = np.concatenate([points[24:], points[:24]])
    h, n = scene.surface(p[:, 0], p[:, 2])
    return Surface(n[:, 1] * (p[:, 1] - h) - radius, n)


# ------------------------------------------------------------------------ baseline
@dataclass(frozen=True, eq=False)
class BaselineQP:
    """One frame of the published formulation: min 1/2 x'Px + q'x, A x = b, G x <= h.

    ``x = [a (nv); lambda (12, world, stacked per point); tau (nv)]``.
    """

    P: sp.csc_matrix
    q: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    G: sp.csc_matrix
    h: np.ndarray
    nv: int

    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(a, lambda (4, 3), tau) from a solution vector."""
        nv = self.nv
        return x[:nv], x[nv : nv + 12].reshape(N_CONTACT, 3), x[nv + 12 :]


def baseline_problem(
    s: DynamicsState,
    q: np.ndarray,
    v: np.ndarray,
    ref: FrameReference,
    surf: Surface,
    frame_qp: FrameQP,
    root_residual: str = "soft",
    cone: str = "box",
) -> BaselineQP:
    """The published formulation's QP for one frame, from the same data as ``FrameQP.assemble``.

    Args:
        s: Dynamics at (q, v) (28 points: 24 joints, then the 4 foot points).
        q: (nq,) state configuration.
        v: (nv,) state velocity.
        ref: The frame's reference.
        surf: Scene distances and normals of the 28 points (foot points first).
        frame_qp: The physdyn QP of the same config (for model, dt, joint sets, radii).
        root_residual: ``"soft"``: tau[:6] penalised with ``w_root``; ``"hard"``: tau[:6] = 0.
        cone: ``"box"``: the published pyramid |lambda_x|, |lambda_z| <= mu lambda_y;
            ``"edges"``: physdyn's pyramid (edges n +- mu t1, n +- mu t2 along +y),
            |lambda.t1| + |lambda.t2| <= mu lambda.n, for like-for-like checks.

    Returns:
        The :class:`BaselineQP` (sparse matrices, as clarabel takes them).
    """
    cfg, dt, model = frame_qp.cfg, frame_qp.dt, frame_qp.model
    nv, nl = model.nv, 3 * N_CONTACT
    n = 2 * nv + nl
    ia, il, it = slice(0, nv), slice(nv, nv + nl), slice(nv + nl, n)
    J_pts = s.jacobians
    Jc = J_pts[24:].reshape(nl, nv)
    R = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
    P = np.zeros((n, n))
    g = np.zeros(n)
    rot = frame_qp.rot

    # Angular PD.
    if cfg.w_ang > 0:
        dq = pin.difference(model, q, ref.q)
        damp = (ref.v - v) if cfg.ang_feedforward else -v
        target = cfg.kp_ang * dq[rot] + cfg.kd_ang * damp[rot]
        P[rot, rot] += cfg.w_ang**2
        g[rot] -= cfg.w_ang**2 * target
    rows: list[tuple[np.ndarray, np.ndarray, float]] = []
    # Linear PD.
    if cfg.w_lin > 0:
        rows.append((*frame_qp.linear_pd_rows(s, ref), cfg.w_lin))
    # Root supervision.
    root_target = frame_qp.root_target(q, v, ref, R)
    A_root = np.zeros((3, nv))
    A_root[:, :3] = R
    if cfg.root == "soft" and cfg.w_drift > 0:
        rows.append((A_root, root_target, cfg.w_drift))
    # Touchdown of labelled feet hovering above the surface.
    d_feet = surf.distance[:N_CONTACT]
    near = ref.contact if ref.approach is None else ref.approach  # as FrameQP: the touch lead
    hover = near & (d_feet > 0) & (d_feet < cfg.touch_range)
    if cfg.w_touch > 0 and hover.any():
        k = np.flatnonzero(hover)
        Jn = np.einsum("ki,kij->kj", surf.normal[k], J_pts[24 + k])
        rows.append((Jn, (-d_feet[k] / cfg.touch_time - Jn @ v) / dt, cfg.w_touch))
    # Hover: labelled feet above the slide gate keep their tangential velocity, softly.
    if cfg.w_hover > 0:
        t1, t2 = tangents(surf.normal[:N_CONTACT])
        rows.append((*frame_qp.hover_rows(s, v, ref, d_feet, t1, t2), cfg.w_hover))
    for A_, b_, w in rows:
        P[ia, ia] += w * w * (A_.T @ A_)
        g[ia] -= w * w * (A_.T @ b_)
    P[ia, ia] += cfg.w_acc**2 * np.eye(nv)  # the same acceleration regulariser
    # Torque regulariser (diagonal in this layout) and the vertical root force.
    wt = np.full(nv, cfg.w_tau)
    wt[:6] = cfg.w_root
    P[it, it][np.diag_indices(nv)] += wt**2
    if cfg.w_root_vertical > 0:
        P[nv + nl : nv + nl + 3, nv + nl : nv + nl + 3] += cfg.w_root_vertical**2 * np.outer(
            R[1], R[1]
        )
    # Height-weighted contact-force regulariser.
    d = surf.distance[:N_CONTACT]
    wl = cfg.w_lambda * np.maximum(d, cfg.lambda_min_height)
    P[il, il][np.diag_indices(nl)] += np.repeat(wl**2, 3)

    # Equalities: M a + h = tau + Jc^T lambda; tau_root = 0 (hard); lambda_k = 0 (may not push).
    eq_A = [np.hstack([s.M, -Jc.T, -np.eye(nv)])]
    eq_b = [-s.h]
    if root_residual == "hard":
        E = np.zeros((6, n))
        E[:, nv + nl : nv + nl + 6] = np.eye(6)
        eq_A.append(E)
        eq_b.append(np.zeros(6))
    if cfg.root == "hard":
        E = np.zeros((3, n))
        E[:, ia] = A_root
        eq_A.append(E)
        eq_b.append(root_target)
    push = ref.contact.copy()
    if cfg.gate_distance is not None:
        push &= d <= cfg.gate_distance
    off = np.flatnonzero(~push)
    if off.size:
        E = np.zeros((3 * off.size, n))
        cols = (nv + 3 * off[:, None] + np.arange(3)).ravel()
        E[np.arange(3 * off.size), cols] = 1.0
        eq_A.append(E)
        eq_b.append(np.zeros(3 * off.size))

    # Inequalities G x <= h: friction pyramid along +y for pushing points, no sliding,
    # non-penetration (only the rows with a finite bound).
    G_rows: list[np.ndarray] = []
    h_rows: list[np.ndarray] = []
    mu = cfg.mu
    if cone == "box":
        face = np.array([[1.0, -mu, 0.0], [-1.0, -mu, 0.0], [0.0, -mu, 1.0], [0.0, -mu, -1.0]])
    else:
        up = np.array([[0.0, 1.0, 0.0]])
        t1, t2 = tangents(up)
        face = np.array([sa * t1[0] + sb * t2[0] - mu * up[0] for sa in (1, -1) for sb in (1, -1)])
    on = np.flatnonzero(push)
    if on.size:
        Gf = np.zeros((4 * on.size, n))
        for i, k in enumerate(on):
            Gf[4 * i : 4 * i + 4, nv + 3 * k : nv + 3 * k + 3] = face
        G_rows.append(Gf)
        h_rows.append(np.zeros(4 * on.size))
    J_all = np.concatenate([J_pts[24:], J_pts[:24]])
    free = np.einsum("kij,j->ki", J_all, v)  # this step's displacement rate at a = 0
    if cfg.no_sliding:
        planted = ref.contact.copy()
        if cfg.slide_gate is not None:
            planted &= d <= cfg.slide_gate
        t1, t2 = tangents(surf.normal[:N_CONTACT])
        anchor = ref.anchor if cfg.slide_anchors else None
        for k in np.flatnonzero(planted):
            # physdyn's anchors (Config.slide_anchors): the same rows, shifted by the
            # point's slide from where it was planted, if within ANCHOR_REACH.
            slid = np.zeros(2)
            if anchor is not None and np.isfinite(anchor[k]).all():
                e = s.positions[24 + k] - anchor[k]
                slid = np.array([t1[k] @ e, t2[k] @ e])
                if slid @ slid > ANCHOR_REACH**2:
                    slid[:] = 0.0
            for t, e_t in zip((t1[k], t2[k]), slid, strict=True):
                row = np.zeros(n)
                row[ia] = dt * (t @ J_all[k])
                ft = float(t @ free[k]) + e_t / dt
                G_rows.append(np.stack([row, -row]))
                h_rows.append(np.array([cfg.slide_eps - ft, cfg.slide_eps + ft]))
    if cfg.non_penetration:
        keep = np.flatnonzero(surf.distance < 1e5)
        Jn = np.einsum("ki,kij->kj", surf.normal[keep], J_all[keep])
        fn = np.einsum("ki,ki->k", surf.normal[keep], free[keep])
        Gp = np.zeros((keep.size, n))
        Gp[:, ia] = -dt * Jn
        G_rows.append(Gp)
        h_rows.append(surf.distance[keep] / dt + fn)
    return BaselineQP(
        P=sp.csc_matrix(P),
        q=g,
        A=sp.csc_matrix(np.vstack(eq_A)),
        b=np.concatenate(eq_b),
        G=sp.csc_matrix(np.vstack(G_rows)),
        h=np.concatenate(h_rows),
        nv=nv,
    )


def solve_baseline(prob: BaselineQP, **settings: float) -> tuple[np.ndarray | None, str]:
    """Solve with clarabel through qpsolvers (no warm start); (x or None, clarabel status)."""
    from qpsolvers import Problem, solve_problem

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sol = solve_problem(
            Problem(prob.P, prob.q, prob.G, prob.h, prob.A, prob.b), solver="clarabel", **settings
        )
    status = str(sol.extras.get("status", "unknown")) if sol.extras else "unknown"
    x = sol.x if sol.found and sol.x is not None and np.all(np.isfinite(sol.x)) else None
    return x, status


def baseline_residuals(
    prob: BaselineQP, x: np.ndarray, s: DynamicsState, mu: float
) -> tuple[float, float]:
    """(max |M a + h - tau - Jc^T lambda|, max cone violation max(|lx|, |lz|) - mu ly)."""
    a, lam, tau = prob.split(x)
    Jc = s.jacobians[24:].reshape(3 * N_CONTACT, prob.nv)
    eom = float(np.max(np.abs(s.M @ a + s.h - tau - Jc.T @ lam.ravel())))
    cone = float(np.max(np.maximum(np.abs(lam[:, 0]), np.abs(lam[:, 2])) - mu * lam[:, 1]))
    return eom, cone


# ------------------------------------------------------------------------- runs
def replay_reference(
    motion: Motion, body: Humanoid, cfg: Config, labels: np.ndarray
) -> dict[str, np.ndarray]:
    """The reference exactly as ``refine`` builds it on a flat floor (its own function)."""
    return tracked_reference(motion, body, Scene.flat(), cfg, labels)[0]


def run_refine(
    motion: Motion, labels: np.ndarray, repeat: int
) -> tuple[list[float], list[dict[str, float]], RefinedMotion]:
    """``repeat`` end-to-end runs: (wall times [s], timings dicts, last result)."""
    walls, timings = [], []
    result = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = physdyn.refine(
            motion,
            body=Humanoid.default(),
            scene=Scene.flat(),
            config=Config.default(),
            contacts=labels,
            progress=False,
        )
        walls.append(time.perf_counter() - t0)
        timings.append(dict(result.timings))
    assert result is not None
    return walls, timings, result


def replay(
    result: RefinedMotion,
    ref: dict[str, np.ndarray],
    labels: np.ndarray,
    body: Humanoid,
    cfg: Config,
    frames: np.ndarray,
    root_residual: str,
    check: bool = False,
) -> tuple[dict[str, np.ndarray], dict[str, object]]:
    """physdyn's QP replayed on the refined states, with the published QP interleaved.

    physdyn's ``FrameQP.assemble`` + ``FrameQP.solve`` run on every frame (the warm
    start chain of ``refine``); on the frames in ``frames`` the published
    formulation is built and solved with clarabel right after, on the same state,
    so both timings of a frame see the same machine load (these machines are
    shared). ``check`` adds an untimed solve of the published formulation with
    physdyn's edge pyramid, to separate the cone's effect in the agreement check.

    Returns:
        (physdyn per-frame arrays ``dyn``, ``asm``, ``sol``, ``proxsuite`` (the same
        problem's solve by ProxSuite alone, right after), ``a``, ``status``;
        baseline arrays over ``frames``: ``build``, ``solve``, ``a``, ``a_edges``,
        ``eom``, ``cone``, ``statuses``, ``sizes``).
    """
    model, dt = body.model, 1.0 / result.fps
    dyn = body.dynamics()
    rot = np.concatenate([[3, 4, 5], np.arange(6, model.nv)])
    qp = FrameQP(model, cfg, dt, body.joint_radius, rot)
    # The same problems solved by ProxSuite alone (no active-set hot start), paired.
    qp_px = FrameQP(model, replace(cfg, active_set_trials=0), dt, body.joint_radius, rot)
    scene = Scene.flat()
    T = result.n_frames
    t_dyn, t_asm, t_sol, t_px = np.zeros(T), np.zeros(T), np.zeros(T), np.zeros(T)
    acc = np.full((T, model.nv), np.nan)
    status = np.full(T, -1)
    n = len(frames)
    slot = {int(t): i for i, t in enumerate(frames)}
    t_build, t_solve = np.zeros(n), np.zeros(n)
    b_acc = np.full((n, model.nv), np.nan)
    acc_edges = np.full((n, model.nv), np.nan)
    eom, cone = np.full(n, np.nan), np.full(n, np.nan)
    statuses: dict[str, int] = {}
    sizes = set()
    anchor = None
    for t in range(T):
        q, v = result.q[t], result.v[t]
        c0 = time.perf_counter()
        s = dyn.compute(q, v)
        surf = flat_surface(s.positions, scene, qp.radius)
        fr = frame_reference(ref, t, anchor)
        c1 = time.perf_counter()
        problem, G = qp.assemble(s, q, v, fr, surf)
        c2 = time.perf_counter()
        Jc = s.jacobians[24:].reshape(3 * N_CONTACT, model.nv)
        sol = qp.solve(problem, G, s.h, s.M, Jc)
        c3 = time.perf_counter()
        qp_px.solve(problem, G, s.h, s.M, Jc)
        t_px[t] = time.perf_counter() - c3
        t_dyn[t], t_asm[t], t_sol[t] = c1 - c0, c2 - c1, c3 - c2
        if sol is not None:
            acc[t], status[t] = sol.a, sol.status
        # The run's anchors, from its own statuses, so the replay assembles its QPs.
        anchor = carried_anchors(problem, int(result.status[t]))
        i = slot.get(t)
        if i is None:
            continue
        c0 = time.perf_counter()
        prob = baseline_problem(s, q, v, fr, surf, qp, root_residual=root_residual, cone="box")
        c1 = time.perf_counter()
        x, st = solve_baseline(prob)
        c2 = time.perf_counter()
        t_build[i], t_solve[i] = c1 - c0, c2 - c1
        statuses[st] = statuses.get(st, 0) + 1
        sizes.add((prob.P.shape[0], prob.A.shape[0], prob.G.shape[0]))
        if x is not None:
            b_acc[i] = prob.split(x)[0]
            eom[i], cone[i] = baseline_residuals(prob, x, s, cfg.mu)
        if check:
            xe, _ = solve_baseline(
                baseline_problem(s, q, v, fr, surf, qp, root_residual=root_residual, cone="edges")
            )
            if xe is not None:
                acc_edges[i] = xe[: model.nv]
    physdyn_times = {
        "dyn": t_dyn,
        "asm": t_asm,
        "sol": t_sol,
        "proxsuite": t_px,
        "a": acc,
        "status": status,
    }
    base = {
        "build": t_build,
        "solve": t_solve,
        "a": b_acc,
        "a_edges": acc_edges,
        "eom": eom,
        "cone": cone,
        "statuses": statuses,
        "sizes": sorted(sizes),
    }
    return physdyn_times, base


# ------------------------------------------------------------------------ report
def machine() -> list[str]:
    """Machine and package versions."""
    return [
        "Machine: "
        + _report.machine(("numpy", "pin", "proxsuite", "numba", "clarabel", "qpsolvers"))
        + "; single process"
    ]


def us(x: float) -> str:
    """Seconds as microseconds text."""
    return f"{x * 1e6:,.0f} µs"


def _cmd(argv: list[str] | None) -> str:
    args = sys.argv[1:] if argv is None else argv
    return " ".join(["python", "benchmarks/optimizer.py", *map(shlex.quote, args)])


def _ratio(rep: dict[str, np.ndarray], base: dict[str, object], frames: np.ndarray) -> float:
    """Mean baseline build + solve over mean physdyn build + solve, on the paired frames."""
    if not len(frames):
        return float("nan")
    pd = rep["asm"][frames] + rep["sol"][frames]
    b = np.asarray(base["build"]) + np.asarray(base["solve"])
    return float(b.mean() / pd.mean())


def report(
    args: argparse.Namespace,
    argv: list[str] | None,
    desc: str,
    labels: np.ndarray,
    walls: list[float],
    timings: list[dict[str, float]],
    result: RefinedMotion,
    rep: dict[str, np.ndarray],
    same_a: str,
    frames: np.ndarray,
    base: dict[str, object] | None,
    base_wall: float,
    ratios: list[float],
) -> str:
    """The Markdown text of the Optimizer section."""
    T = result.n_frames
    fps_runs = [T / w for w in walls]
    best, med = max(fps_runs), statistics.median(fps_runs)
    contact = ", ".join(f"{x:.0%}" for x in labels.mean(0))
    statuses = {
        QPStatus.NAMES.get(int(k), str(k)): int(c)
        for k, c in zip(*np.unique(result.status, return_counts=True), strict=True)
    }
    L = [f"Command: `{_cmd(argv)}` ({datetime.date.today().isoformat()})", "", *machine(), ""]
    L.append(
        f"Input: {desc}; shifted so the lowest foot point is at y = 0; contact labels from "
        f"`labels_from_ground_truth` (5 cm) on its foot points (in contact: {contact} of the "
        "frames for left heel, left toe, right heel, right toe). Run: `physdyn.refine(motion, "
        "body=Humanoid.default(), scene=Scene.flat(), config=Config.default(), contacts=labels, "
        "progress=False)`."
    )
    L += ["", "| physdyn end to end | best | median | runs |", "| --- | --- | --- | --- |"]
    L.append(f"| frames/s ({T} frames) | {best:,.0f} | {med:,.0f} | {len(walls)} |")
    L.append(f"| wall per frame | {us(min(walls) / T)} | {us(statistics.median(walls) / T)} | |")
    for k in timings[0]:
        vals = [tm[k] / T for tm in timings]
        L.append(
            f"| `timings[{k!r}]` per frame | {us(min(vals))} | {us(statistics.median(vals))} | |"
        )
    it = result.iterations
    px = result.kkt_solves == 0  # frames ProxSuite solved
    it_px = it[px] if px.any() else np.zeros(1, int)
    L += [
        "",
        f"Statuses (last run): {statuses}. The active-set hot start "
        f"(`Config.active_set_trials` = {result.config.active_set_trials}) solved "
        f"{(~px).mean():.1%} of the frames, with {result.kkt_solves[~px].mean():.2f} KKT "
        f"solves each on average; ProxSuite solved the other {int(px.sum())}. ProxSuite "
        f"iterations on those: mean {it_px.mean():.1f}, median {np.median(it_px):.0f}, 99th "
        f"pct {np.percentile(it_px, 99):.0f}, max {int(it_px.max())} (`info.iter` counts "
        f"inner iterations: it can exceed `max_iter` = 200, which bounds the outer ones).",
        "",
    ]
    summary: dict[str, float] = {}
    body = Humanoid.default()
    rot = np.concatenate([[3, 4, 5], np.arange(6, body.model.nv)])
    pd_qp = FrameQP(body.model, Config.default(), 1.0 / FPS, body.joint_radius, rot)
    if base is not None:
        pd_b, pd_s = rep["asm"][frames], rep["sol"][frames]
        b_b, b_s = np.asarray(base["build"]), np.asarray(base["solve"])
        pd_t, b_t = pd_b + pd_s, b_b + b_s
        n = len(frames)
        L += [
            f"Per-frame QP on the same states: physdyn's refined q[t], v[t] replayed through "
            f"`FrameQP.assemble` + `FrameQP.solve` (warm start chain over all {T} frames, as in "
            f"`refine`; accelerations against the run's: {same_a}), and on {n} frames "
            f"spread uniformly (every ~{T / n:.0f}th) the published formulation built and "
            f"solved right after physdyn's solve of the same frame, so that each pair of "
            f"timings sees the same load on this shared machine. {args.repeat} replays; ratio "
            f"of the means per replay: {', '.join(f'{r:.1f}x' for r in ratios)}; the replay "
            f"with the median ratio is shown. Means over its {n} frames:",
            "",
            "| per frame | physdyn (hot start, then ProxSuite warm) | published (clarabel, "
            "cold) | ratio |",
            "| --- | --- | --- | --- |",
        ]
        for name, x, y in (("QP build", pd_b, b_b), ("QP solve", pd_s, b_s)):
            L.append(f"| {name} | {us(x.mean())} | {us(y.mean())} | {y.mean() / x.mean():.1f}x |")
        ratio = float(b_t.mean() / pd_t.mean())
        L.append(
            f"| **QP build + solve** | {us(pd_t.mean())} | {us(b_t.mean())} | **{ratio:.1f}x** |"
        )
        L.append(
            f"| QP build + solve, median | {us(np.median(pd_t))} | {us(np.median(b_t))} | "
            f"{np.median(b_t) / np.median(pd_t):.1f}x |"
        )
        L.append(
            f"| dynamics pass (both need it, not in the ratios) | {us(rep['dyn'].mean())} | "
            "same | |"
        )
        pd_px = pd_b + rep["proxsuite"][frames]
        L.append(
            f"| QP build + solve by ProxSuite alone (`active_set_trials=0`, the same problems, "
            f"paired) | {us(pd_px.mean())} | {us(b_t.mean())} | {b_t.mean() / pd_px.mean():.1f}x |"
        )
        e2e = min(walls) / T
        ratio_e2e = float(b_t.mean() / e2e)
        L.append(
            f"| physdyn whole frame (best run) vs clarabel build + solve only | {us(e2e)} | "
            f"{us(b_t.mean())} | {ratio_e2e:.1f}x |"
        )
        summary["ratio"], summary["ratio_e2e"] = ratio, ratio_e2e
        a_pd = rep["a"][frames]
        ok = (rep["status"][frames] == QPStatus.SOLVED) & np.all(
            np.isfinite(np.asarray(base["a"])), axis=1
        )
        diff = np.asarray(base["a"])[ok] - a_pd[ok]
        dmax = np.abs(diff).max(axis=1)
        rel = np.linalg.norm(diff, axis=1) / np.maximum(np.linalg.norm(a_pd[ok], axis=1), 1e-9)
        a_e = np.asarray(base["a_edges"])
        ok_e = (rep["status"][frames] == QPStatus.SOLVED) & np.all(np.isfinite(a_e), axis=1)
        dmax_e = np.abs(a_e[ok_e] - a_pd[ok_e]).max(axis=1)
        sizes = base["sizes"]
        n_in = [s_[2] for s_ in sizes]
        L += [
            "",
            f"Baseline details: x = [a; λ; τ], n = {sizes[0][0]}, {sizes[0][1]}-"
            f"{max(s_[1] for s_ in sizes)} equality rows (equation of motion, λ = 0 for points "
            f"that may not push), {min(n_in)}-{max(n_in)} inequality rows (pyramid, no sliding, "
            f"non-penetration; only rows with a finite bound); root residual "
            f"{args.root_residual}; same cost terms and weights as `Config.default()`; sparse "
            f"(CSC) matrices; clarabel default settings via `qpsolvers.solve_problem`; statuses "
            f"{base['statuses']}; {base_wall:.1f} s wall for the {args.repeat} replays (physdyn "
            f"on every frame, the published formulation on the {n} frames, and the untimed "
            f"check below in the first). physdyn's QP: n = {pd_qp.n} ([a; f]), "
            f"{pd_qp.n_in} inequality rows always present (8 no sliding, 28 non-penetration, "
            f"16 f >= 0, 4 + 3 force caps; rows of points that may not push are left free).",
            "",
            f"Agreement on the {int(ok.sum())} frames both solved: max over the 75 coordinates of "
            f"|a_baseline - a_physdyn|: median {np.median(dmax):.2g}, 90th pct "
            f"{np.percentile(dmax, 90):.2g}, max {dmax.max():.2g} (rad/s², m/s²); median "
            f"||Δa|| / ||a|| = {np.median(rel):.1e}. The published pyramid |λx|, |λz| <= μ λy "
            f"is larger than physdyn's edge pyramid |λx| + |λz| <= μ λy, so the two differ "
            f"where friction is at its limit; with physdyn's pyramid in the same [a; λ; τ] "
            f"formulation (untimed) the difference is median {np.median(dmax_e):.2g}, 90th pct "
            f"{np.percentile(dmax_e, 90):.2g}, max {dmax_e.max():.2g} on {int(ok_e.sum())} "
            f"frames (what is left: ProxSuite's eps_abs 1e-5 and physdyn's 1e-6 ||f||² term). "
            f"Baseline's own constraints: max |M a + h - τ - Jcᵀλ| "
            f"{np.nanmax(np.asarray(base['eom'])):.1e}, max cone violation "
            f"{np.nanmax(np.asarray(base['cone'])):.1e} N.",
        ]
    L += ["", "Targets:"]
    L.append(
        f"- physdyn end to end >= 1000 frames/s on one core: "
        f"**{'met' if best >= 1000 else 'NOT met'}** ({best:,.0f} best, {med:,.0f} median)."
    )
    if "ratio" in summary:
        L.append(
            f"- physdyn QP build + solve >= 20x faster than the clarabel path: "
            f"**{'met' if summary['ratio'] >= 20 else 'NOT met'}** ({summary['ratio']:.1f}x; "
            f"physdyn's whole frame incl. dynamics vs clarabel build + solve: "
            f"{summary['ratio_e2e']:.1f}x)."
        )
    return "\n".join(L)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print the report and optionally write it into RESULTS.md."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    ap.add_argument("--frames", type=int, default=3000, help="frames of the 60 fps reference")
    ap.add_argument(
        "--baseline-frames", type=int, default=300, help="uniformly spread frames for clarabel"
    )
    ap.add_argument("--repeat", type=int, default=3, help="end-to-end runs (best / median)")
    ap.add_argument(
        "--root-residual",
        choices=("soft", "hard"),
        default="soft",
        help="baseline: penalise tau[:6] (soft) or constrain it to 0 (hard)",
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--write", action="store_true", help='replace "## Optimizer" in RESULTS.md')
    args = ap.parse_args(argv)

    body = Humanoid.default()
    cfg = Config.default()
    motion, labels, desc = build_reference(args.frames, body, seed=args.seed)
    T = len(motion.poses)
    print(f"input: {desc}", flush=True)

    walls, timings, result = run_refine(motion, labels, args.repeat)
    print("end-to-end frames/s:", ", ".join(f"{T / w:.0f}" for w in walls), flush=True)
    ref = replay_reference(motion, body, cfg, labels)
    nb = min(args.baseline_frames, T)
    frames = np.unique(np.linspace(0, T - 1, max(nb, 1)).round().astype(int)) if nb else []
    frames = np.asarray(frames, dtype=int)
    t0 = time.perf_counter()
    reps = [
        replay(result, ref, labels, body, cfg, frames, args.root_residual, check=(k == 0))
        for k in range(args.repeat)
    ]
    base_wall = time.perf_counter() - t0
    ratios = [_ratio(rep, base, frames) for rep, base in reps]
    # The replay of median ratio is reported; every replay's ratio is listed.
    k = int(np.argsort(ratios)[len(ratios) // 2]) if nb else 0
    rep, base = reps[k]
    base["a_edges"] = reps[0][1]["a_edges"]
    a_run = (result.v[1:] - result.v[:-1]) * result.fps
    dev = np.abs(rep["a"][:-1] - a_run).max(axis=1)
    n_off = int((dev > 1e-6).sum())
    same_a = f"within 1e-6 on {len(dev) - n_off} of {len(dev)} frames" + (
        f", up to {dev.max():.2g} on the others: the replayed problems are not all the run's"
        if n_off
        else ""
    )
    text = report(
        args,
        argv,
        desc,
        labels,
        walls,
        timings,
        result,
        rep,
        same_a,
        frames,
        base if nb else None,
        base_wall,
        ratios,
    )
    print(text)
    if args.write:
        _report.write_section("Optimizer", text)
        print(f"wrote the Optimizer section of {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
