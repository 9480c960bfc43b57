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
