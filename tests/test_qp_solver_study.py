"""benchmarks/qp_solver.py's condensed QP solves the same problem as the full one.

The study reports the time of a Schur-complement elimination of the upper-body
accelerations; this pins its algebra: on a short procedural motion (no data files
needed), both chains solved to high accuracy give the same accelerations and
forces wherever no dropped row is violated.
"""

from __future__ import annotations

import numpy as np
from conftest import load_benchmark


def test_condensed_qp_matches_full_qp() -> None:
    study = load_benchmark("qp_solver")
    chain, desc = study.record(40, procedural=True)
    assert "PROCEDURAL" in desc
    assert list(chain.upper) == list(range(30, 75))  # spine, neck, head, arms
    tight = {"eps_abs": 1e-9, "max_iter": 5000, "max_iter_in": 5000}
    full = study.solve_chain(chain, **tight)
    cond = study.solve_condensed(chain, **tight)
    assert cond.note.startswith("0 frames")
    scale = np.abs(full.x).max(axis=1, keepdims=True)
    assert np.abs(cond.x - full.x).max() < 1e-5 * scale.max()
