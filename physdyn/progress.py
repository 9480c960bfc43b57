"""Progress bars for long work, on stderr (tqdm), shown only to a terminal by default."""

from __future__ import annotations

import sys
from typing import Any

__all__ = ["progress_bar"]


def progress_bar(total: int, desc: str, unit: str = "it", enabled: bool | None = None) -> Any:
    """A ``tqdm`` bar on stderr, or None.

    Args:
        total: Units of work.
        desc: What is done ("refine", "height map").
        unit: Name of a unit ("frame").
        enabled: True / False; None shows it when stderr is a terminal (not in logs,
            pipes or tests).

    Returns:
        The bar (call ``update(n)`` and ``close()``), or None when not shown.
    """
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr)
