"""physdyn motion files (``.npz``, DESIGN.md §9) via :class:`physdyn.motion.Motion`."""

from __future__ import annotations

import os
from pathlib import Path

from physdyn.motion import Motion

__all__ = ["is_physdyn", "read_npz", "write_npz"]


def is_physdyn(keys: list[str]) -> bool:
    """True for npz keys of a physdyn motion or result file."""
    return "poses" in keys and "pelvis" in keys


def read_npz(path: str | os.PathLike[str]) -> Motion:
    """Read a physdyn motion (or result) file."""
    return Motion.load(path)


def write_npz(path: str | os.PathLike[str], motion: Motion) -> Path:
    """Write a physdyn motion file atomically."""
    return motion.save(path)
