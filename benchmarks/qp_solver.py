"""QP solver study: where ProxSuite's time goes on physdyn's per-frame QPs, and what does not help.

Run::

    python benchmarks/qp_solver.py [--frames 1500] [--repeat 3] [--write]

The QPs are the ones ``refine`` solves on the optimizer benchmark's input (the
AIST++ dance, 60 fps; see ``benchmarks/optimizer.py``): ``refine`` runs once,
then :meth:`physdyn.qp.FrameQP.assemble` rebuilds every frame's problem on the
refined states, and the problems are kept in memory. Every variant below then
solves the whole chain of problems, warm-starting each from the previous
solution as ``refine`` does, and only ``update`` + ``solve`` is timed. The
variants run interleaved, ``--repeat`` rounds, and each variant's time is
reported as a ratio to ProxSuite alone with physdyn's settings *in the same
round* (the machines are shared and noisy).

Variants:

* ``ProxSuite alone``: :class:`physdyn.qp.FrameQP`'s ProxSuite solver (its
  settings, the preconditioner recomputed every ``PRECONDITIONER_INTERVAL``
  frames) on every frame, ``Config.active_set_trials = 0``; the reference.
* ``hot start, k trials``: what ``FrameQP.solve`` does: the
  active-set hot start of :mod:`physdyn.active_set` first, ProxSuite on the frames
  where it is not verified (k = 10 by default).
* ProxSuite settings: ``mu_in`` 1e-3 / 1e-5, ``rho`` 1e-6, ``eps_abs`` 1e-4, the
  preconditioner on every update, no preconditioner, the ``PrimalLDLT`` backend,
  ``bcl_update`` off, the PDAL merit function.
* ``joint rows removed``: the 24 joint non-penetration rows dropped, and with them
  the 7 force caps (smaller problems, not equivalent ones: an upper bound on what
  gating those rows could buy; the frames whose solution violates a dropped row,
  which would need the full QP, are counted).
* ``condensed``: the accelerations of the 45 upper-body coordinates, which appear
  in no constraint row but the 14 upper-body joint non-penetration rows and the 3
  root-force caps, eliminated by their Schur complement (Cholesky of their 45 x 45
  block of H), the 46-variable QP solved, the 45 recovered; the dropped rows
  are checked afterwards (a violated one would need the full QP; the count is
  reported). The condensing is timed with the solve.
* ``unconstrained``: the same H and g with no rows at all, the floor of a
  ProxSuite solve of this size.

Also fitted: solve time = fixed + per-iteration x iterations over the ProxSuite
alone variant's frames, and, for scale, one LAPACK Cholesky (``dpotrf``) of H.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import datetime  # noqa: E402
import shlex  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import timeit  # noqa: E402
from collections.abc import Callable  # noqa: E402
from dataclasses import dataclass  # noqa: E402

import _report  # noqa: E402  (benchmarks/_report.py, beside this script)
import numpy as np  # noqa: E402
import proxsuite  # noqa: E402
import scipy.linalg as sl  # noqa: E402
from optimizer import (  # noqa: E402  (benchmarks/optimizer.py, beside this script)
    build_reference,
    flat_surface,
    replay_reference,
    run_refine,
)

from physdyn.active_set import hot_start  # noqa: E402
from physdyn.body import Humanoid  # noqa: E402
from physdyn.config import Config  # noqa: E402
from physdyn.qp import (  # noqa: E402
    INF,
    PRECONDITIONER_INTERVAL,
    FrameProblem,
    FrameQP,
)
from physdyn.reference import frame_reference  # noqa: E402
from physdyn.refinement import carried_anchors  # noqa: E402
from physdyn.scene import Scene  # noqa: E402


@dataclass(frozen=True)
class Chain:
    """The recorded problems of one sequence and the physdyn solver that made them.

    Attributes:
        problems: One :class:`FrameProblem` per frame, in order.
        qp: The :class:`FrameQP` they were assembled by (its settings are physdyn's).
        upper: (45,) acceleration coordinates that only the dropped rows involve.
        kept: Row indices of C that involve no ``upper`` coordinate.
    """

    problems: list[FrameProblem]
    qp: FrameQP
    upper: np.ndarray
    kept: np.ndarray


@dataclass(frozen=True)
class Run:
    """One variant's pass over the chain: per-frame times [s], iterations, solutions."""

    time: np.ndarray
    iters: np.ndarray
    x: np.ndarray
    note: str = ""


def record(frames: int, procedural: bool = False) -> tuple[Chain, str]:
    """Run ``refine`` once on the optimizer benchmark's input and rebuild its QPs."""
    body = Humanoid.default()
    cfg = Config.default()
    motion, labels, desc = build_reference(frames, body, procedural=procedural)
    _, _, result = run_refine(motion, labels, 1)
    ref = replay_reference(motion, body, cfg, labels)
    model = body.model
    rot = np.concatenate([[3, 4, 5], np.arange(6, model.nv)])
    qp = FrameQP(model, cfg, 1.0 / result.fps, body.joint_radius, rot)
    dyn, scene = body.dynamics(), Scene.flat()
    problems = []
    anchor = None
    for t in range(result.n_frames):
        q, v = result.q[t], result.v[t]
        s = dyn.compute(q, v)
        problem, _ = qp.assemble(
            s,
            q,
            v,
            frame_reference(ref, t, anchor),
            flat_surface(s.positions, scene, qp.radius),
        )
        problems.append(problem)
        anchor = carried_anchors(problem, int(result.status[t]))
    # Coordinates outside the support of every foot point: root and legs are 0..29.
    foot_support = set()
    for name in body.point_names[24:]:
        joint = model.frames[model.getFrameId(name)].parentJoint
        for j in model.supports[joint]:
            if j > 0:
                idx, nv = model.joints[j].idx_v, model.joints[j].nv
                foot_support.update(range(idx, idx + nv))
    upper = np.array(sorted(set(range(model.nv)) - foot_support))
    C_abs = np.max([np.abs(p.C[:, upper]).max(axis=1) for p in problems], axis=0)
    kept = np.flatnonzero(C_abs == 0.0)
    return Chain(problems, qp, upper, kept), desc


def _solver(chain: Chain, n: int, n_in: int, **settings: object) -> proxsuite.proxqp.dense.QP:
    """A solver with physdyn's settings (FrameQP's own), then ``settings`` overrides."""
    backend = settings.pop("dense_backend", None)
    physdyn_qp = chain.qp._new_solver()
    if backend is None and n == chain.qp.n and n_in == chain.qp.n_in:
        qp = physdyn_qp
    else:
        kw = {} if backend is None else {"dense_backend": backend}
        qp = proxsuite.proxqp.dense.QP(n, 0, n_in, **kw)
        for name in dir(physdyn_qp.settings):  # every setting FrameQP chose, whatever it is
            if not name.startswith("_"):
                setattr(qp.settings, name, getattr(physdyn_qp.settings, name))
    for name, value in settings.items():
        setattr(qp.settings, name, value)
    return qp


def _violations(chain: Chain, x: np.ndarray, rows: np.ndarray, tol: float) -> int:
    """Frames whose solution x (T, n) violates one of ``rows`` by more than ``tol``."""
    count = 0
    for P, xt in zip(chain.problems, x, strict=True):
        Cx = P.C[rows] @ xt
        count += bool(np.any(Cx < P.l[rows] - tol) or np.any(Cx > P.u[rows] + tol))
    return count


def solve_chain(
    chain: Chain,
    rows: np.ndarray | None = None,
    mu_in: float | None = None,
    interval: int | None = PRECONDITIONER_INTERVAL,
    **settings: object,
) -> Run:
    """Solve every problem in order, warm-started; ``rows`` keeps a subset of C's rows.

    ``interval``: frames between preconditioner updates (0 = every update, None = never
    computed).
    """
    P0 = chain.problems[0]
    rows = np.arange(P0.C.shape[0]) if rows is None else rows
    mu = chain.qp.cfg.mu_in if mu_in is None else mu_in
    n, T = P0.H.shape[0], len(chain.problems)
    qp = _solver(chain, n, len(rows), **settings)
    times, iters, xs = np.zeros(T), np.zeros(T), np.zeros((T, n))
    since = 0
    for t, P in enumerate(chain.problems):
        C, lo, hi = (P.C[rows], P.l[rows], P.u[rows]) if len(rows) else (None, None, None)
        c0 = time.perf_counter()
        if t == 0:
            qp.init(P.H, P.g, None, None, C, lo, hi, mu_in=mu,
                    compute_preconditioner=interval is not None)  # fmt: skip
        else:
            refresh = interval is not None and since + 1 >= max(interval, 1)
            since = 0 if refresh else since + 1
            qp.update(H=P.H, g=P.g, C=C, l=lo, u=hi, mu_in=mu, update_preconditioner=refresh)
        qp.solve()
        times[t] = time.perf_counter() - c0
        iters[t], xs[t] = qp.results.info.iter, qp.results.x
    dropped = np.setdiff1d(np.arange(P0.C.shape[0]), rows)
    if not len(dropped):
        return Run(times, iters, xs)
    tol = float(qp.settings.eps_abs)
    return Run(
        times, iters, xs, f"{_violations(chain, xs, dropped, tol)} frames violate a dropped row"
    )


def solve_condensed(chain: Chain, **settings: object) -> Run:
    """The chain with the upper-body accelerations eliminated (Schur complement of H).

    With x = [x_c; x_u] and x_u in no kept row, minimising over x_u first gives
    x_u = -H_uu^-1 (H_uc x_c + g_u) and the reduced QP in x_c with
    H_r = H_cc - H_cu H_uu^-1 H_uc, g_r = g_c - H_cu H_uu^-1 g_u; with
    H_uu = L L', W = L^-1 H_uc and w = L^-1 g_u: H_r = H_cc - W'W, g_r = g_c - W'w.
    """
    P0 = chain.problems[0]
    n, T = P0.H.shape[0], len(chain.problems)
    u = chain.upper
    c = np.setdiff1d(np.arange(n), u)
    kept, dropped = chain.kept, np.setdiff1d(np.arange(P0.C.shape[0]), chain.kept)
    qp = _solver(chain, len(c), len(kept), **settings)
    mu = chain.qp.cfg.mu_in
    times, iters, xs = np.zeros(T), np.zeros(T), np.zeros((T, n))
    since = 0
    for t, P in enumerate(chain.problems):
        c0 = time.perf_counter()
        L = sl.cholesky(P.H[np.ix_(u, u)], lower=True, check_finite=False)
        W = sl.solve_triangular(L, P.H[np.ix_(u, c)], lower=True, check_finite=False)
        w = sl.solve_triangular(L, P.g[u], lower=True, check_finite=False)
        H = P.H[np.ix_(c, c)] - W.T @ W
        g = P.g[c] - W.T @ w
        C = P.C[np.ix_(kept, c)]
        if t == 0:
            qp.init(H, g, None, None, C, P.l[kept], P.u[kept], mu_in=mu)
        else:
            refresh = since + 1 >= PRECONDITIONER_INTERVAL
            since = 0 if refresh else since + 1
            qp.update(
                H=H, g=g, C=C, l=P.l[kept], u=P.u[kept], mu_in=mu, update_preconditioner=refresh
            )
        qp.solve()
        xc = qp.results.x
        x = np.empty(n)
        x[c] = xc
        x[u] = -sl.solve_triangular(L, W @ xc + w, lower=True, trans="T", check_finite=False)
        times[t] = time.perf_counter() - c0
        iters[t], xs[t] = qp.results.info.iter, x
    violated = _violations(chain, xs, dropped, float(qp.settings.eps_abs))
    return Run(times, iters, xs, f"{violated} frames violate a dropped row")


def solve_hot(chain: Chain, trials: int) -> Run:
    """The chain as ``FrameQP.solve`` runs it: the active-set hot start, then ProxSuite.

    Each frame first tries :func:`physdyn.active_set.hot_start` (up to ``trials``
    KKT solves from the previous frame's tight rows); where it is not verified, the
    persistent ProxSuite solver (physdyn's settings) is updated and solves, and its
    multipliers give the next guess. ``iters`` counts ProxSuite iterations (0 on
    accepted frames); the note gives the accepted share and the mean KKT solves.
    """
    P0 = chain.problems[0]
    n, T = P0.H.shape[0], len(chain.problems)
    mu, eps = chain.qp.cfg.mu_in, chain.qp.cfg.eps_abs
    qp = _solver(chain, n, P0.C.shape[0])
    times, iters, xs = np.zeros(T), np.zeros(T), np.zeros((T, n))
    kkt = np.zeros(T, dtype=int)
    side = np.zeros(P0.C.shape[0], np.int8)  # the first frame's guess: no row tight
    started, since = False, 0
    for t, P in enumerate(chain.problems):
        c0 = time.perf_counter()
        guess = side.copy()
        hot = hot_start(P.H, P.g, P.A, P.b, P.C, P.l, P.u, guess, eps, INF, trials)
        if hot is not None:
            side, xs[t], kkt[t] = guess, hot[0], hot[3]
        else:
            if not started:
                qp.init(P.H, P.g, None, None, P.C, P.l, P.u, mu_in=mu)
                started = True
            else:
                refresh = since + 1 >= PRECONDITIONER_INTERVAL
                since = 0 if refresh else since + 1
                qp.update(H=P.H, g=P.g, C=P.C, l=P.l, u=P.u, mu_in=mu,
                          update_preconditioner=refresh)  # fmt: skip
            qp.solve()
            iters[t], xs[t] = qp.results.info.iter, qp.results.x
            side = np.sign(qp.results.z).astype(np.int8)
        times[t] = time.perf_counter() - c0
    hit = kkt > 0
    note = (
        f"hot start accepted on {hit.mean():.1%} of frames, {kkt[hit].mean():.2f} KKT solves each"
    )
    return Run(times, iters, xs, note)


def variants(chain: Chain) -> dict[str, Callable[[], Run]]:
    """Name -> one pass over the chain. The first is the reference of the ratios."""
    backend = proxsuite.proxqp.dense.DenseBackend.PrimalLDLT
    m = chain.problems[0].C.shape[0]
    pdal = proxsuite.proxqp.MeritFunctionType.PDAL
    no_joints = np.r_[0:12, 36:m]  # rows 12..35 are the 24 joints' non-penetration
    no_joints_caps = np.r_[0:12, 36 : m - 7]  # and the last 7: the force caps
    return {
        "ProxSuite alone (FrameQP settings)": lambda: solve_chain(chain),
        "hot start, 3 trials, then ProxSuite": lambda: solve_hot(chain, 3),
        "hot start, 5 trials, then ProxSuite": lambda: solve_hot(chain, 5),
        "hot start, 10 trials, then ProxSuite (physdyn)": lambda: solve_hot(chain, 10),
        "hot start, 20 trials, then ProxSuite": lambda: solve_hot(chain, 20),
        "mu_in 1e-3": lambda: solve_chain(chain, mu_in=1e-3),
        "mu_in 1e-5": lambda: solve_chain(chain, mu_in=1e-5),
        "rho 1e-6": lambda: solve_chain(chain, default_rho=1e-6),
        "eps_abs 1e-4": lambda: solve_chain(chain, eps_abs=1e-4),
        "preconditioner on every update": lambda: solve_chain(chain, interval=0),
        "no preconditioner": lambda: solve_chain(chain, interval=None),
        "PrimalLDLT backend": lambda: solve_chain(chain, dense_backend=backend),
        "bcl_update off": lambda: solve_chain(chain, bcl_update=False),
        "PDAL merit function": lambda: solve_chain(chain, merit_function_type=pdal),
        "joint rows removed (not equivalent)": lambda: solve_chain(chain, rows=no_joints),
        "joint rows and force caps removed (not equivalent)": lambda: solve_chain(
            chain, rows=no_joints_caps
        ),
        "condensed (Schur complement, n = 46)": lambda: solve_condensed(chain),
        "unconstrained (no rows)": lambda: solve_chain(chain, rows=np.zeros(0, dtype=int)),
    }


def study(chain: Chain, repeat: int) -> tuple[dict[str, list[Run]], float]:
    """Every variant ``repeat`` times, interleaved; and one dpotrf of H [s]."""
    runs: dict[str, list[Run]] = {}
    table = variants(chain)
    for _ in range(repeat):
        for name, fn in table.items():
            runs.setdefault(name, []).append(fn())
    H = chain.problems[len(chain.problems) // 2].H
    potrf = min(timeit.repeat(lambda: sl.lapack.dpotrf(H), number=200, repeat=5)) / 200
    return runs, potrf


def report(chain: Chain, desc: str, runs: dict[str, list[Run]], potrf: float, argv: list[str],
           repeat: int) -> str:  # fmt: skip
    """The RESULTS.md section."""
    names = list(runs)
    ref = runs[names[0]]
    nv = chain.qp.nv
    T = len(chain.problems)
    n, m = chain.problems[0].H.shape[0], chain.problems[0].C.shape[0]
    lines = [
        f"Command: `{shlex.join(['python', 'benchmarks/qp_solver.py', *argv])}` "
        f"({datetime.date.today().isoformat()})",
        "",
        "Machine: " + _report.machine(("numpy", "scipy", "pin", "proxsuite", "numba")),
        "",
        f"Problems: the {T} per-frame QPs `refine` solves on {desc} (`Config.default()`, "
        f"n = {n}, {m} inequality rows), rebuilt by `FrameQP.assemble` on the refined states "
        "and solved in order, each warm-started from the previous solution. Only "
        "`update` + `solve` is timed (the condensing too, for that variant). "
        f"{repeat} interleaved rounds; ratio = variant / ProxSuite alone in the same round, "
        "median over rounds; Δa = max over the 75 coordinates of the absolute difference to "
        "ProxSuite alone's accelerations (first round).",
        "",
        "| variant | mean per frame | ratio to ProxSuite alone | ProxSuite iterations (mean) | "
        "Δa, median over frames | Δa, max | note |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    ratios: dict[str, float] = {}
    for name in names:
        rs = runs[name]
        mean = float(np.median([r.time.mean() for r in rs]))
        ratio = float(
            np.median([r.time.mean() / b.time.mean() for r, b in zip(rs, ref, strict=True)])
        )
        ratios[name] = ratio
        da = np.abs(rs[0].x[:, :nv] - ref[0].x[:, :nv]).max(axis=1)
        lines.append(
            f"| {name} | {mean * 1e6:.0f} µs | {ratio:.2f} | {rs[0].iters.mean():.2f} | "
            f"{np.median(da):.2g} | {da.max():.2g} | {rs[0].note} |"
        )
    base = ref[0]
    at_min = float((base.iters == base.iters.min()).mean())
    frame_time = np.median([r.time for r in ref], axis=0)  # per frame, over the rounds
    fit = np.linalg.lstsq(np.c_[np.ones(T), base.iters], frame_time, rcond=None)[0]
    lines += [
        "",
        "Fit over ProxSuite alone's frames (median time of each frame over the rounds): solve time "
        f"= {fit[0] * 1e6:.0f} µs + "
        f"{fit[1] * 1e6:.0f} µs x iterations; one LAPACK `dpotrf` of H ({n} x {n}) takes "
        f"{potrf * 1e6:.0f} µs here. ProxSuite took at least "
        f"{int(base.iters.min())} iterations on every frame ({at_min * 100:.0f} % "
        "of the frames took that many).",
        "",
    ]
    equivalent = {k: v for k, v in ratios.items() if k != names[0] and "not equivalent" not in k
                  and "unconstrained" not in k}  # fmt: skip
    best = min(equivalent, key=equivalent.get)
    lines.append(
        f"Fastest variant that solves the same problem: {best}, {equivalent[best]:.2f}x "
        f"ProxSuite alone's time; with no rows at all the same H and g take "
        f"{ratios['unconstrained (no rows)']:.2f}x."
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Record the chain, run the study, print (and optionally write) the report."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    ap.add_argument("--frames", type=int, default=1500, help="frames of the 60 fps reference")
    ap.add_argument("--repeat", type=int, default=3, help="interleaved rounds")
    ap.add_argument("--write", action="store_true", help='replace "## QP solver" in RESULTS.md')
    args = ap.parse_args(argv)
    raw = sys.argv[1:] if argv is None else argv
    chain, desc = record(args.frames)
    print(f"recorded {len(chain.problems)} QPs; upper-body coordinates {chain.upper[[0, -1]]}, "
          f"{len(chain.kept)} rows kept by the condensed variant", flush=True)  # fmt: skip
    runs, potrf = study(chain, args.repeat)
    text = report(chain, desc, runs, potrf, raw, args.repeat)
    print(text)
    if args.write:
        _report.write_section("QP solver", text)
        print(f"wrote the QP solver section of {_report.RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
