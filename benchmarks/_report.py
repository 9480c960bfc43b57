"""Shared by the benchmark scripts: machine description and RESULTS.md sections."""

from __future__ import annotations

import re
from pathlib import Path

from physdyn.bench import machine

__all__ = ["RESULTS", "machine", "write_section"]

RESULTS = Path(__file__).with_name("RESULTS.md")


def write_section(title: str, body: str, path: Path = RESULTS) -> None:
    """Replace (or append) the ``## title`` section of RESULTS.md, keeping the others."""
    old = path.read_text() if path.is_file() else "# Benchmark results\n"
    section = f"## {title}\n\n{body.strip()}\n"
    pat = re.compile(rf"^## {re.escape(title)}\n.*?(?=^## |\Z)", re.S | re.M)
    if pat.search(old):
        new = pat.sub(lambda _m: section + "\n", old, count=1).rstrip() + "\n"
    else:
        new = old.rstrip() + "\n\n" + section
    path.write_text(new)
