"""Readers and writers: one module per format, and :func:`read` that picks one.

Formats (``format=`` names): ``"phalp"`` (4D-Humans ``out_list.pkl`` / PHALP
joblib tracks), ``"physdyn"`` (motion ``.npz``), ``"amass"`` (AMASS ``.npz``, z
up), ``"aistpp"`` (AIST++ SMPL ``.pkl``), ``"bvh"`` (CMU or SMPL skeleton),
``"movicam"`` (sequence folder), ``"deepmimic"`` (DeepMimic humanoid3d clip). Camera
trajectories are read by :mod:`physdyn.formats.trajectory`.

Detection (by content first, then extension): a folder with ``cam_ext.npy`` ->
movicam; text starting with ``HIERARCHY`` -> bvh; JSON with ``Frames`` -> deepmimic;
``.npz`` with ``poses`` and ``pelvis`` -> physdyn, with ``poses`` and ``trans`` -> amass;
a pickle/joblib of records with ``smpl`` -> phalp, a dict with ``smpl_poses`` -> aistpp.
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from physdyn.errors import InputError
from physdyn.io import describe_file
from physdyn.motion import Motion

__all__ = ["FORMATS", "detect_format", "is_estimate", "read", "write"]

FORMATS = ("phalp", "physdyn", "amass", "aistpp", "bvh", "movicam", "deepmimic")


def is_estimate(path: str | os.PathLike[str], fmt: str) -> bool:
    """Whether ``path`` (of format ``fmt``) holds a per-frame estimator output.

    A 4D-Humans / PHALP pickle, or a MoviCam folder whose motion is one
    (:func:`physdyn.formats.movicam.motion_source`): such motion jitters frame to
    frame, and ``physdyn refine --smooth auto`` smooths it first. Motion capture and
    physdyn motion files are taken as they are.

    Args:
        path: The motion file or folder.
        fmt: Its format name (one of :data:`FORMATS`, e.g. from :func:`detect_format`).

    Returns:
        True for ``"phalp"``, and for ``"movicam"`` when the folder's motion is a
        pickle; False otherwise.
    """
    if fmt == "phalp":
        return True
    if fmt == "movicam":
        from physdyn.formats.movicam import motion_source

        return motion_source(path)[0] == "pkl"
    return False


def _pickle_kind(path: Path) -> str | None:
    from physdyn.formats.phalp import _load, is_phalp

    obj = _load(path)
    if is_phalp(obj):
        return "phalp"
    if isinstance(obj, dict) and "smpl_poses" in obj:
        return "aistpp"
    if isinstance(obj, dict | list):
        recs = list(obj.values()) if isinstance(obj, dict) else obj
        if recs and isinstance(recs[0], dict) and "camera" in recs[0]:
            return "phalp"  # records without smpl: read_phalp names the problem
    return None


def detect_format(path: str | os.PathLike[str]) -> str:
    """The format name of ``path`` from its content (see the module docstring).

    Args:
        path: A motion file or a MoviCam sequence folder.

    Returns:
        One of :data:`FORMATS`.

    Raises:
        InputError: Missing path or unknown content.
    """
    path = Path(path)
    if path.is_dir():
        if (path / "cam_ext.npy").is_file():
            return "movicam"
        raise InputError(
            str(path), "(folder)", "a MoviCam folder with cam_ext.npy", "a folder without it"
        )
    if not path.is_file():
        raise InputError(str(path), "(file)", "an existing motion file", "no such file")
    with open(path, "rb") as fh:
        head = fh.read(64)
    if head.lstrip().upper().startswith(b"HIERARCHY"):
        return "bvh"
    from physdyn.formats.deepmimic import is_deepmimic

    if is_deepmimic(head):
        return "deepmimic"
    zip_magic = head[:4] in (b"PK\x03\x04", b"PK\x05\x06")
    if (zip_magic or zipfile.is_zipfile(path)) and path.suffix != ".pkl":
        what = describe_file(path)
        if what != "a zip archive":  # a cut-off download keeps the magic, not the directory
            raise InputError(str(path), "(file)", "a .npz archive", what)
        try:
            with np.load(path, allow_pickle=False) as z:
                keys = list(z.files)
        except Exception as exc:
            raise InputError(str(path), "(file)", "a readable .npz", repr(exc)) from exc
        if "poses" in keys and "pelvis" in keys:
            return "physdyn"
        if "poses" in keys and "trans" in keys:
            return "amass"
        raise InputError(
            str(path),
            "(keys)",
            "poses+pelvis (physdyn) or poses+trans (AMASS)",
            f"keys {sorted(keys)}",
        )
    if head[:1] == b"\x80" or path.suffix in (".pkl", ".pickle", ".joblib"):
        kind = _pickle_kind(path)
        if kind:
            return kind
        raise InputError(
            str(path),
            "(content)",
            "PHALP/4D-Humans records or AIST++ smpl_poses",
            "an unknown pickle",
        )
    if path.suffix == ".bvh":
        return "bvh"
    raise InputError(
        str(path),
        "(format)",
        f"one of {', '.join(FORMATS)}",
        f"unrecognised content: {describe_file(path)}",
    )


def read(
    path: str | os.PathLike[str],
    format: str | None = None,
    camera: str | os.PathLike[str] | np.ndarray | None = None,
    **options: Any,
) -> Motion:
    """Read any supported motion file into a world-frame :class:`Motion`.

    Args:
        path: File or folder.
        format: Force a format (one of :data:`FORMATS`); default detected.
        camera: Camera trajectory for camera-frame estimates (phalp): world-to-camera
            (N, 4, 4) array or ``.npy``, a TUM/DROID camera-to-world file, or a
            DROID-SLAM reconstruction folder (:func:`trajectory.read_droid`).
        **options: Passed to the format's reader (``track``, ``focal``, ``fps``, ``scale`` ...).

    Returns:
        The motion in the physdyn world (y up, metres).

    Raises:
        InputError: Unknown format or bad content, a ``camera`` with a format other
            than phalp, or an option the format's reader does not take.
    """
    fmt = detect_format(path) if format is None else format
    if fmt not in FORMATS:
        raise InputError("format", "format", f"one of {', '.join(FORMATS)}", repr(fmt))
    if camera is not None and fmt != "phalp":
        raise InputError(
            "camera", "camera", "a camera only with camera-frame input (phalp)", f"format {fmt}"
        )
    reader = _reader(fmt)
    _check_options(path, fmt, reader, options)
    if fmt == "phalp":
        return reader(path, camera=camera, **options)
    return reader(path, **options)


def _reader(fmt: str) -> Any:
    """The reading function of a format."""
    if fmt == "phalp":
        from physdyn.formats.phalp import read_phalp

        return read_phalp
    if fmt == "physdyn":
        return Motion.load
    if fmt == "amass":
        from physdyn.formats.amass import read_amass

        return read_amass
    if fmt == "aistpp":
        from physdyn.formats.amass import read_aistpp

        return read_aistpp
    if fmt == "bvh":
        from physdyn.formats.bvh import read_bvh

        return read_bvh
    if fmt == "deepmimic":
        from physdyn.formats.deepmimic import read_deepmimic

        return read_deepmimic
    from physdyn.formats.movicam import read_movicam

    return read_movicam


def _check_options(path: Any, fmt: str, reader: Any, options: dict[str, Any]) -> None:
    """One clear error for an option the format's reader does not take (``--fps`` on a BVH)."""
    import inspect

    params = list(inspect.signature(reader).parameters.values())[1:]  # after the path
    if any(p.kind is p.VAR_KEYWORD for p in params):
        return  # the reader checks its own options
    accepted = [p.name for p in params]
    for name in options:
        if name not in accepted:
            raise InputError(
                str(path),
                name,
                f"an option of the {fmt} reader ({', '.join(accepted) or 'none'}); "
                f"{fmt} files store it themselves",
                f"{name}={options[name]!r}",
            )


def write(
    path: str | os.PathLike[str], motion: Motion, format: str | None = None, **options: Any
) -> Path:
    """Write a motion atomically as ``physdyn`` (.npz), ``amass`` (.npz) or ``bvh``.

    The format defaults from the extension: ``.bvh`` -> bvh, otherwise physdyn.
    Contact forces are not a motion: write them with
    :func:`physdyn.formats.csv.write_contacts_csv` (``format="csv"`` is refused).

    Args:
        path: Output file (``.npz`` or ``.bvh``).
        motion: The motion to write.
        format: ``"physdyn"``, ``"amass"`` or ``"bvh"``; default from the extension.
        **options: Passed to the writer: ``gender`` for amass
            (:func:`physdyn.formats.amass.write_amass`, default ``"neutral"``);
            ``offsets`` (24, 3) [m], ``units_per_metre`` and ``order`` for bvh
            (:func:`physdyn.formats.bvh.write_bvh`). Ignored for physdyn.

    Returns:
        The written path.

    Raises:
        InputError: A format other than physdyn, amass or bvh, or a bad bvh
            ``order`` or ``units_per_metre``.
        TypeError: An option the chosen writer does not take.
    """
    fmt = format or ("bvh" if Path(path).suffix.lower() == ".bvh" else "physdyn")
    if fmt == "physdyn":
        return motion.save(path)
    if fmt == "amass":
        from physdyn.formats.amass import write_amass

        return write_amass(path, motion, **options)
    if fmt == "bvh":
        from physdyn.formats.bvh import write_bvh

        return write_bvh(path, motion, **options)
    raise InputError("format", "format", "physdyn, amass or bvh", repr(fmt))
