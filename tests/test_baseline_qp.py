"""The published [a; lambda; tau] formulation of benchmarks/optimizer.py against physdyn's QP.

Two frames of a short procedural motion (no data files needed): with the same
friction pyramid and both solvers run to high accuracy, the accelerations agree;
with the published +y pyramid, the solution satisfies its own constraints.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip(
    "qpsolvers", reason="qpsolvers is not installed (pip install 'qpsolvers[clarabel]')"
)
pytest.importorskip(
    "clarabel", reason="clarabel is not installed (pip install 'qpsolvers[clarabel]')"
)

from conftest import load_benchmark

import physdyn
from physdyn.config import Config
from physdyn.qp import N_CONTACT, FrameQP, QPStatus
from physdyn.reference import frame_reference
from physdyn.scene import Scene

TIGHT = {"tol_feas": 1e-10, "tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10}


@pytest.fixture(scope="module")
def setup() -> dict[str, object]:
    """A 40-frame procedural motion refined with the default config, and its frame data."""
    bench = load_benchmark("optimizer")
    body = physdyn.Humanoid.default()
    motion, labels, _ = bench.build_reference(40, body, procedural=True)
    result = physdyn.refine(
        motion,
        body=body,
        scene=Scene.flat(),
        config=Config.default(),
        contacts=labels,
        progress=False,
    )
    # High accuracy for physdyn; w_f small so its force-free-direction regulariser is negligible.
    cfg = replace(Config.default(), eps_abs=1e-10, max_iter=2000, w_f=1e-6)
    rot = np.concatenate([[3, 4, 5], np.arange(6, body.model.nv)])
    return {
        "bench": bench,
        "motion": motion,
        "body": body,
        "labels": labels,
        "result": result,
        "cfg": cfg,
        "rot": rot,
        "ref": bench.replay_reference(motion, body, cfg, labels),
        "dyn": body.dynamics(),
    }


def _frame(setup: dict, t: int) -> tuple:
    bench, body, cfg = setup["bench"], setup["body"], setup["cfg"]
    qp = FrameQP(body.model, cfg, 1.0 / 60.0, body.joint_radius, setup["rot"])
    q, v = setup["result"].q[t], setup["result"].v[t]
    s = setup["dyn"].compute(q, v)
    surf = bench.flat_surface(s.positions, Scene.flat(), qp.radius)
    fr = frame_reference(setup["ref"], t)
    return qp, q, v, s, surf, fr


@pytest.mark.parametrize("t", [10, 18, 25])  # 18: a foot within its touch lead
def test_same_cone_same_acceleration(setup: dict, t: int) -> None:
    """With physdyn's edge pyramid the [a; lambda; tau] QP gives physdyn's acceleration."""
    bench = setup["bench"]
    qp, q, v, s, surf, fr = _frame(setup, t)
    assert fr.contact.any(), "the frame should have a foot in contact"
    if t == 18:
        assert (fr.approach & ~fr.contact).any(), "a foot should be approaching contact"
    problem, G = qp.assemble(s, q, v, fr, surf)
    sol = qp.solve(problem, G, s.h, s.M, s.jacobians[24:].reshape(3 * N_CONTACT, -1))
    assert sol is not None and sol.status == QPStatus.SOLVED
    prob = bench.baseline_problem(s, q, v, fr, surf, qp, root_residual="soft", cone="edges")
    x, status = bench.solve_baseline(prob, **TIGHT)
    assert x is not None, status
    a, lam, tau = prob.split(x)
    scale = max(1.0, float(np.abs(sol.a).max()))
    assert np.abs(a - sol.a).max() < 1e-3 * scale
    assert np.allclose(lam, sol.forces, atol=1e-2 * max(1.0, float(np.abs(sol.forces).max())))
    assert np.allclose(tau, sol.tau, atol=1e-2 * max(1.0, float(np.abs(sol.tau).max())))


@pytest.mark.parametrize("root_residual", ["soft", "hard"])
def test_published_formulation_satisfies_its_constraints(setup: dict, root_residual: str) -> None:
    """Published +y pyramid: M a + h = tau + Jc^T lambda, lambda in the pyramid, G x <= h."""
    bench = setup["bench"]
    qp, q, v, s, surf, fr = _frame(setup, 10)
    prob = bench.baseline_problem(s, q, v, fr, surf, qp, root_residual=root_residual, cone="box")
    x, status = bench.solve_baseline(prob, **TIGHT)
    assert x is not None, status
    eom, cone = bench.baseline_residuals(prob, x, s, qp.cfg.mu)
    assert eom < 1e-6
    assert cone < 1e-6
    _, lam, tau = prob.split(x)
    assert lam[:, 1].min() > -1e-8  # unilateral
    assert float(np.max(prob.G @ x - prob.h)) < 1e-6
    if root_residual == "hard":
        assert np.abs(tau[:6]).max() < 1e-6


def test_replay_rebuilds_refines_problems(setup: dict) -> None:
    """The benchmark's replay solves exactly the QPs ``refine`` solved: same accelerations."""
    bench, result, body, labels = setup["bench"], setup["result"], setup["body"], setup["labels"]
    cfg = Config.default()
    ref = bench.replay_reference(setup["motion"], body, cfg, labels)
    rep, _ = bench.replay(result, ref, labels, body, cfg, np.zeros(0, int), "soft")
    a_run = (result.v[1:] - result.v[:-1]) * result.fps
    assert np.abs(rep["a"][:-1] - a_run).max() < 1e-9 * max(1.0, float(np.abs(a_run).max()))
