"""benchmarks/qp_solver.py's condensed QP solves the same problem as the full one.

The study reports the time of a Schur-complement elimination of the upper-body
accelerations; this pins its algebra: on a short procedural motion (no data files
needed), both chains solved to high accuracy give the same accelerations and
forces wherever no dropped row is violated.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "qp_solver.py"


def _load() -> ModuleType:
    sys.path.insert(0, str(BENCH.parent))  # the script imports its siblings
    spec = importlib.util.spec_from_file_location("physdyn_bench_qp_solver", BENCH)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_condensed_qp_matches_full_qp() -> None:
    study = _load()
    chain, desc = study.record(40, procedural=True)
    assert "PROCEDURAL" in desc
    assert list(chain.upper) == list(range(30, 75))  # spine, neck, head, arms
    tight = {"eps_abs": 1e-9, "max_iter": 5000, "max_iter_in": 5000}
    full = study.solve_chain(chain, **tight)
    cond = study.solve_condensed(chain, **tight)
    assert cond.note.startswith("0 frames")
    scale = np.abs(full.x).max(axis=1, keepdims=True)
    assert np.abs(cond.x - full.x).max() < 1e-5 * scale.max()
