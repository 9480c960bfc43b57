"""The active-set hot start (physdyn.active_set) against ProxSuite.

Random strictly convex QPs with equality and inequality rows, solved to high
accuracy by ProxSuite: the hot start from ProxSuite's own active set returns the
same minimiser in one KKT solve; a wrong guess is either corrected (the same
minimiser) or refused, never accepted; an indefinite H is refused. Then
``refine`` with the hot start (the default) and without it (ProxSuite on every
frame) gives the same motion, with most frames solved by the hot start.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import proxsuite
import pytest

import physdyn
from physdyn import active_set
from physdyn.active_set import hot_start
from physdyn.config import Config
from physdyn.qp import INF
from physdyn.synthetic import walk


def random_qp(seed: int, n: int = 30, n_eq: int = 3, n_in: int = 40) -> tuple[np.ndarray, ...]:
    """H (n, n) positive definite, g, A, b, C, l, u with some rows one-sided or free."""
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n + 5, n))
    H = X.T @ X + 0.1 * np.eye(n)
    g = 3.0 * rng.standard_normal(n)
    A = rng.standard_normal((n_eq, n))
    b = rng.standard_normal(n_eq)
    C = rng.standard_normal((n_in, n))
    lo = -rng.uniform(0.1, 1.0, n_in)
    hi = rng.uniform(0.1, 1.0, n_in)
    lo[::4] = -INF  # one-sided rows
    hi[1::5] = INF
    lo[2::9], hi[2::9] = -INF, INF  # absent rows
    return H, g, A, b, C, lo, hi


def proxsuite_solve(H, g, A, b, C, lo, hi) -> tuple[np.ndarray, np.ndarray]:
    qp = proxsuite.proxqp.dense.QP(H.shape[0], A.shape[0], C.shape[0])
    qp.settings.eps_abs, qp.settings.eps_rel = 1e-11, 0.0
    qp.settings.max_iter, qp.settings.max_iter_in = 10_000, 10_000
    qp.init(H, g, A, b, C, lo, hi)
    qp.solve()
    assert qp.results.info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
    return qp.results.x.copy(), qp.results.z.copy()


@pytest.mark.parametrize("seed", range(6))
def test_the_right_guess_gives_proxsuites_minimiser_in_one_solve(seed: int) -> None:
    P = random_qp(seed)
    x_ref, z_ref = proxsuite_solve(*P)
    side = np.sign(np.where(np.abs(z_ref) > 1e-9, z_ref, 0.0)).astype(np.int8)
    assert 0 < np.count_nonzero(side) < len(side)  # a real active set, not a trivial one
    out = hot_start(*P, side.copy(), eps=1e-8, inf=INF, max_trials=1)
    assert out is not None
    x, y, z, trials = out
    assert trials == 1
    np.testing.assert_allclose(x, x_ref, atol=1e-7)
    np.testing.assert_allclose(z, z_ref, atol=1e-5 * max(1.0, np.abs(z_ref).max()))
    H, g, A, b, C, _, _ = P
    np.testing.assert_allclose(H @ x + g + A.T @ y + C.T @ z, 0.0, atol=1e-8)
    np.testing.assert_allclose(A @ x, b, atol=1e-9)


@pytest.mark.parametrize("seed", range(6))
def test_a_wrong_guess_is_corrected_or_refused_never_accepted(seed: int) -> None:
    P = random_qp(seed)
    x_ref, z_ref = proxsuite_solve(*P)
    right = np.sign(np.where(np.abs(z_ref) > 1e-9, z_ref, 0.0)).astype(np.int8)
    rng = np.random.default_rng(100 + seed)
    wrong = right.copy()
    flip = rng.choice(len(wrong), 6, replace=False)
    wrong[flip] = rng.choice(np.array([-1, 0, 1], dtype=np.int8), 6)
    if np.array_equal(wrong, right):
        wrong[flip[0]] = 1 if right[flip[0]] != 1 else -1
    # One KKT solve cannot accept a set that is not the optimal one ...
    side = wrong.copy()
    one = hot_start(*P, side, eps=1e-8, inf=INF, max_trials=1)
    if one is not None:  # only if the flips left the same minimiser (e.g. a row exactly at zero z)
        np.testing.assert_allclose(one[0], x_ref, atol=1e-7)
    # ... and any accepted correction is the minimiser.
    side = wrong.copy()
    many = hot_start(*P, side, eps=1e-8, inf=INF, max_trials=20)
    if many is not None:
        np.testing.assert_allclose(many[0], x_ref, atol=1e-7)
        C, lo, hi = P[4:]
        Cx = C @ many[0]
        assert np.all(Cx >= lo - 1e-8) and np.all(Cx <= hi + 1e-8)


def test_the_correction_finds_the_active_set_from_an_empty_guess() -> None:
    found = 0
    for seed in range(6):
        P = random_qp(seed)
        x_ref, _ = proxsuite_solve(*P)
        out = hot_start(*P, np.zeros(P[4].shape[0], np.int8), eps=1e-8, inf=INF, max_trials=30)
        if out is not None:
            found += 1
            np.testing.assert_allclose(out[0], x_ref, atol=1e-7)
    assert found >= 4  # the primal-dual active-set iteration converges on most of them


def test_a_guess_at_an_absent_bound_is_dropped() -> None:
    H, g, A, b, C, lo, hi = random_qp(0)
    side = np.zeros(C.shape[0], np.int8)
    side[2] = 1  # row 2 has no bounds at all
    hot_start(H, g, A, b, C, lo, hi, side, eps=1e-8, inf=INF, max_trials=1)
    assert side[2] == 0


def test_an_indefinite_hessian_is_refused() -> None:
    H, g, A, b, C, lo, hi = random_qp(1)
    H = H - (np.linalg.eigvalsh(H)[0] + 1.0) * np.eye(H.shape[0])
    side = np.zeros(C.shape[0], np.int8)
    assert hot_start(H, g, A, b, C, lo, hi, side, eps=1e-8, inf=INF) is None


@pytest.mark.skipif(not active_set.COMPILED, reason="numba is not installed")
def test_compiled_kernel_matches_python() -> None:
    P = random_qp(4)
    _, z_ref = proxsuite_solve(*P)
    guess = np.sign(np.where(np.abs(z_ref) > 1e-9, z_ref, 0.0)).astype(np.int8)
    guess[:3] = 0
    outs = []
    for fn in (active_set._hot_start, active_set._hot_start.py_func):
        n, ne, ni = P[0].shape[0], P[2].shape[0], P[4].shape[0]
        x, y, z = np.empty(n), np.empty(ne), np.empty(ni)
        side = guess.copy()
        trials = fn(*P, side, 1e-8, INF, 10, x, y, z)
        outs.append((trials, x, z, side))
    assert outs[0][0] == outs[1][0] > 0
    np.testing.assert_allclose(outs[0][1], outs[1][1], atol=1e-10)
    np.testing.assert_array_equal(outs[0][3], outs[1][3])


@pytest.mark.parametrize("preset", ["default", "paper"])  # soft root; hard root (equality rows)
def test_refine_with_and_without_the_hot_start_agree(preset: str) -> None:
    body = physdyn.Humanoid.default()
    motion = walk(n_steps=4, fps=60.0)
    cfg = Config.preset(preset)
    runs = [
        physdyn.refine(motion, body=body, config=replace(cfg, active_set_trials=k), progress=False)
        for k in (0, cfg.active_set_trials)
    ]
    off, on = runs
    assert np.all(off.kkt_solves == 0)
    assert np.mean(on.kkt_solves > 0) > 0.8  # the hot start solves most frames
    assert np.all(on.iterations[on.kkt_solves > 0] == 0)
    assert np.array_equal(on.status, off.status)
    assert np.abs(on.joints - off.joints).max() < 1e-3  # [m]
    force = np.linalg.norm(on.contact_forces - off.contact_forces, axis=-1)
    assert force.max() < 1e-2 * body.total_mass * 9.81
