"""Helpers shared by the example scripts (not an example itself).

``shared_data(rel)`` finds the project's real test data in ``../shared/data``
beside the repository (or under ``$PHYSDYN_DATA``); examples fall back to
:mod:`physdyn.synthetic` when it is absent and say so.
"""

from __future__ import annotations

import os
from pathlib import Path


def shared_data(rel: str) -> Path | None:
    """Path of ``rel`` inside the shared data folder, or None when it is missing."""
    roots = [
        os.environ.get("PHYSDYN_DATA"),
        Path(__file__).resolve().parents[2] / "shared" / "data",
    ]
    for root in roots:
        if root and (Path(root) / rel).exists():
            return Path(root) / rel
    return None


def resample(motion, fps: float, contacts=None):
    """A motion resampled to ``fps`` (rotations by slerp, pelvis linearly, labels nearest).

    Args:
        motion: A :class:`physdyn.Motion`.
        fps: New frame rate [1/s].
        contacts: Optional (T, 4) labels to resample instead of ``motion.contacts``.

    Returns:
        ``(motion, contacts)`` at the new rate (contacts None if there were none).
    """
    import numpy as np
    from scipy.spatial.transform import Rotation, Slerp

    import physdyn

    T = motion.n_frames
    t = np.arange(T) / motion.fps
    tn = np.arange(int(np.floor(t[-1] * fps + 1e-9)) + 1) / fps
    poses = np.stack(
        [Slerp(t, Rotation.from_rotvec(motion.poses[:, j]))(tn).as_rotvec() for j in range(24)],
        axis=1,
    )
    pelvis = np.stack([np.interp(tn, t, motion.pelvis[:, c]) for c in range(3)], axis=1)
    lab = motion.contacts if contacts is None else contacts
    if lab is not None:
        lab = np.asarray(lab)[np.clip(np.round(tn * motion.fps).astype(int), 0, T - 1)]
    out = physdyn.Motion(
        poses=poses,
        pelvis=pelvis,
        fps=fps,
        contacts=lab,
        betas=motion.betas,
        height=motion.height,
        mass=motion.mass,
        source=motion.source,
    )
    return out, lab
