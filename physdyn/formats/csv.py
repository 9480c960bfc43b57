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
from physdyn.io import atomic_write_text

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
    or the four ``<point>_label`` columns :func:`write_contacts_csv` writes.

    Raises:
        InputError: Missing file or columns, values outside [0, 1].
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(str(path), "(file)", "an existing CSV", "no such file")
    with open(path, newline="") as fh:
        rows = list(_csv.DictReader(fh))
    cols = list(rows[0].keys()) if rows else []
    try:
        if all(f"{p}_label" in cols for p in CONTACT_POINTS):
            L = np.array([[float(r[f"{p}_label"]) for p in CONTACT_POINTS] for r in rows])
        elif "left_touch" in cols and "right_touch" in cols:
            lt = np.array([float(r["left_touch"]) for r in rows])
            rt = np.array([float(r["right_touch"]) for r in rows])
            L = np.stack([lt, lt, rt, rt], axis=1)
        else:
            raise InputError(
                str(path),
                "(columns)",
                "left_touch and right_touch, or left_heel_label ... right_toe_label",
                f"{cols[:6]}...",
            )
    except ValueError as exc:
        raise InputError(str(path), "labels", "numbers 0..1", str(exc)) from exc
    if not np.all(np.isfinite(L)) or L.min() < 0 or L.max() > 1:
        raise InputError(str(path), "labels", "values in [0, 1]", f"range [{L.min()}, {L.max()}]")
    return L
