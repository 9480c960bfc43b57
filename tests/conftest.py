"""Shared fixtures: the real data in ../shared/data (skipped with a reason when absent)."""

from __future__ import annotations

import importlib.util
import pickle
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def load_benchmark(name: str) -> ModuleType:
    """A script of benchmarks/ as a module (``name`` without ``.py``), importable by its helpers."""
    sys.path.insert(0, str(BENCHMARKS))  # the scripts import their siblings (_report.py, ...)
    spec = importlib.util.spec_from_file_location(
        f"physdyn_bench_{name}", BENCHMARKS / f"{name}.py"
    )
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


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


def _grounded(motion, body):
    """Shift a motion so the 5th percentile of its lowest sole point is at y = 0."""
    from dataclasses import replace

    q = body.q_from_smpl(motion.poses, motion.pelvis)
    low = float(np.percentile(body.point_positions(q)[:, 24:, 1].min(axis=1), 5))
    joints = None if motion.joints is None else motion.joints - [0.0, low, 0.0]
    return replace(motion, pelvis=motion.pelvis - [0.0, low, 0.0], joints=joints)


@pytest.fixture(scope="session")
def cmu_walk():
    """CMU 131_01 "start, walk, stop" at 60 fps (every other frame), on a floor at y = 0.

    Returns ``(motion, body)``: the clean motion (497 frames, with ground-truth
    contact labels from the 5 cm rule) and the body fitted to its joints.
    """
    from dataclasses import replace

    import physdyn
    from physdyn.contacts import labels_from_ground_truth

    raw = physdyn.formats.read(shared_file("motion/cmu_131_01_walk.bvh"))
    half = replace(
        raw, poses=raw.poses[::2], pelvis=raw.pelvis[::2], joints=raw.joints[::2], fps=raw.fps / 2
    )
    body = physdyn.Humanoid.from_joints(half.joints)
    clean = _grounded(half, body)
    q = body.q_from_smpl(clean.poses, clean.pelvis)
    labels = labels_from_ground_truth(body.point_positions(q)[:, 24:], physdyn.Scene.flat())
    return replace(clean, contacts=labels), body


def corrupt(motion, seed: int = 0, rot_deg: float = 2.0, jitter: float = 0.01, sink: float = 0.03):
    """A noisy, sunken copy of a motion: white rotation noise on every joint [deg],
    pelvis jitter [m] and the whole body moved down by ``sink`` [m]."""
    from dataclasses import replace

    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    T = motion.n_frames
    noise = Rotation.from_rotvec(np.radians(rot_deg) * rng.normal(size=(T * 24, 3)) / np.sqrt(3))
    poses = (
        (Rotation.from_rotvec(motion.poses.reshape(-1, 3)) * noise).as_rotvec().reshape(T, 24, 3)
    )
    pelvis = motion.pelvis + rng.normal(0.0, jitter, (T, 3)) - [0.0, sink, 0.0]
    return replace(motion, poses=poses, pelvis=pelvis, joints=None, source="corrupted")
