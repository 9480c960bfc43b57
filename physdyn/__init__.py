"""physdyn: physically plausible, scene-aware human motion from monocular estimates.

The public names of DESIGN.md §9 are imported here lazily, so ``import physdyn``
stays fast and the command line starts quickly.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_LAZY = {
    "Humanoid": "physdyn.body",
    "Dynamics": "physdyn.dynamics",
    "Skeleton": "physdyn.skeleton",
    "Motion": "physdyn.motion",
    "InputError": "physdyn.errors",
    "Config": "physdyn.config",
    "refine": "physdyn.refinement",
    "RefinedMotion": "physdyn.refinement",
    "RefineWarning": "physdyn.refinement",
    "Scene": "physdyn.scene",
    "formats": "physdyn.formats",
    "metrics": "physdyn.metrics",
    "contacts": "physdyn.contacts",
    "frontend": "physdyn.frontend",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module = importlib.import_module(_LAZY[name])
        # Submodules (formats, metrics, ...) are exported as modules, the rest as objects.
        value = getattr(module, name) if _LAZY[name] != f"physdyn.{name}" else module
        globals()[name] = value
        return value
    raise AttributeError(f"module 'physdyn' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
