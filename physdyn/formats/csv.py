"""CSV: contact forces and labels out, per-frame foot contact labels in.

Written columns: ``frame, time`` [s], then for each contact point
(``left_heel, left_toe, right_heel, right_toe``) ``<point>_fx, _fy, _fz`` [N]
in world, then ``<point>_label`` in [0, 1].

Read labels: a CSV with ``left_touch`` / ``right_touch`` columns (0/1, one row
per frame, as the PHALP clips' ``*_labels.csv``) gives (T, 4) labels with the
heel and toe of a foot both set from that foot's column.
"""

from __future__ import annotations

import csv as _csv
import io
import os
from pathlib import Path

import numpy as np

from physdyn.errors import InputError
from physdyn.io import atomic_write_text, is_number

__all__ = ["CONTACT_POINTS", "read_contact_labels", "write_contacts_csv"]

CONTACT_POINTS = ("left_heel", "left_toe", "right_heel", "right_toe")


def write_contacts_csv(
    path: str | os.PathLike[str],
    forces: np.ndarray,
    labels: np.ndarray | None = None,
    fps: float = 60.0,
) -> Path:
    """Write contact forces (T, 4, 3) [N] and labels (T, 4) as CSV (atomically)."""
    F = np.asarray(forces, dtype=np.float64)
    if F.ndim != 3 or F.shape[1:] != (4, 3):
        raise InputError("forces", "forces", "(T, 4, 3) contact forces [N]", f"{F.shape}")
    T = F.shape[0]
    L = np.full((T, 4), np.nan) if labels is None else np.asarray(labels, dtype=np.float64)
    if L.shape != (T, 4):
        raise InputError("labels", "labels", f"({T}, 4) to match forces", f"{L.shape}")
    buf = io.StringIO()
    w = _csv.writer(buf, lineterminator="\n")
    head = ["frame", "time"]
    head += [f"{p}_f{a}" for p in CONTACT_POINTS for a in "xyz"]
    head += [f"{p}_label" for p in CONTACT_POINTS]
    w.writerow(head)
    for t in range(T):
        w.writerow(
            [
                t,
                f"{t / fps:.6f}",
                *(f"{v:.6g}" for v in F[t].ravel()),
                *("" if np.isnan(v) else f"{v:.6g}" for v in L[t]),
            ]
        )
    return atomic_write_text(path, buf.getvalue())


def read_contact_labels(path: str | os.PathLike[str]) -> np.ndarray:
    """(T, 4) contact labels from a CSV.

    Accepts ``left_touch, right_touch`` columns (heel = toe = the foot's value)
    or the four ``<point>_label`` columns :func:`write_contacts_csv` writes. The
    first non-blank line is the header; blank lines are skipped.

    Raises:
        InputError: Missing file, no header or no label columns, no data rows, a
            row with another number of fields than the header, or a value that
            is not a number in [0, 1]; row errors name the line.
    """
    path = Path(path)
    src = str(path)
    if not path.is_file():
        raise InputError(src, "(file)", "an existing CSV", "no such file")
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            reader = _csv.reader(fh)
            # line_num after a row = its (last) line in the file, for the messages.
            rows = [(reader.line_num, r) for r in reader if any(c.strip() for c in r)]
    except (UnicodeDecodeError, _csv.Error) as exc:
        raise InputError(src, "(file)", "a text CSV file", f"unreadable text ({exc})") from exc
    wanted = "a header line with left_touch and right_touch, or left_heel_label ... right_toe_label"
    if not rows:
        raise InputError(src, "(header)", wanted, "an empty file")
    head_line, header = rows[0][0], [h.strip() for h in rows[0][1]]
    if all(f"{p}_label" in header for p in CONTACT_POINTS):
        names = [f"{p}_label" for p in CONTACT_POINTS]
    elif "left_touch" in header and "right_touch" in header:
        names = ["left_touch", "left_touch", "right_touch", "right_touch"]
    else:
        if all(is_number(h) for h in header):
            found = f"numbers {','.join(header[:4])!r} (no header line)"
        else:
            missing = [c for c in ("left_touch", "right_touch") if c not in header]
            found = f"no {' or '.join(missing)} column among {len(header)} columns {header[:3]}..."
        raise InputError(src, f"line {head_line} (header)", wanted, found)
    if len(rows) == 1:
        raise InputError(
            src, "(rows)", "one label row per frame after the header", "only the header"
        )
    cols = [header.index(n) for n in names]
    L = np.empty((len(rows) - 1, 4))
    for t, (line, row) in enumerate(rows[1:]):
        if len(row) != len(header):
            raise InputError(
                src, f"line {line}", f"{len(header)} fields as in the header", f"{len(row)} fields"
            )
        for k, (c, name) in enumerate(zip(cols, names, strict=True)):
            v = float(row[c]) if is_number(row[c]) else np.nan
            if not 0.0 <= v <= 1.0:  # NaN fails too
                raise InputError(src, f"line {line}: {name}", "a number in [0, 1]", repr(row[c]))
            L[t, k] = v
    return L
