"""Shared fixtures: the real data in ../shared/data (skipped with a reason when absent)."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest

SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def shared_file(rel: str) -> Path:
    """Path of a file in ../shared/data, or skip the test with the reason."""
    path = SHARED_DATA / rel
    if not path.exists():
        pytest.skip(
            f"real data not available: {path} is missing (it lives in ../shared/data "
            "beside the repository; see the README)"
        )
    return path


@pytest.fixture(scope="session")
def aistpp() -> dict[str, np.ndarray]:
    """The AIST++ dance: poses (720, 24, 3) axis-angle, transl (720, 3) metres, 60 fps, y up."""
    with open(shared_file("motion/aistpp_gWA_dance_smpl.pkl"), "rb") as fh:
        raw = pickle.load(fh)
    scale = float(np.asarray(raw["smpl_scaling"]).ravel()[0])
    return {
        "poses": np.asarray(raw["smpl_poses"], dtype=np.float64).reshape(-1, 24, 3),
        "transl": np.asarray(raw["smpl_trans"], dtype=np.float64) / scale,
        "fps": 60.0,
    }
