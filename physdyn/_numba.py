"""numba for the compiled kernels (``_*_kernel.py``), and what to do without it.

numba is a dependency, but each kernel keeps a numpy twin (the reference in the
tests) so that physdyn degrades gracefully where numba cannot be installed.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

try:
    from numba import njit
except ImportError:  # pragma: no cover - numba is a dependency, but degrade gracefully
    njit = None  # type: ignore[assignment]

__all__ = ["AVAILABLE", "compiled"]

AVAILABLE = njit is not None


def compiled(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``fn`` compiled in nopython mode (cached on disk, no fast-math).

    Without numba, ``fn`` itself: callers choose their numpy path by :data:`AVAILABLE`.
    """
    return njit(cache=True, fastmath=False, nogil=True)(fn) if AVAILABLE else fn
