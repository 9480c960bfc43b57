"""File helpers: atomic output and checked ``.npz`` / ``.npy`` loaders.

Atomic output: a crash or a bad frame never leaves a half-written file. The loaders'
errors say what a file really is when it is not the ``.npz`` or ``.npy`` expected.
"""

from __future__ import annotations

import os
import tempfile
import zipfile
import zlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from physdyn.errors import InputError

__all__ = [
    "atomic_path",
    "atomic_savez",
    "atomic_write",
    "atomic_write_text",
    "describe_file",
    "is_number",
    "load_npy",
    "load_npz",
    "nearest_existing",
]


@contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    The temporary file lives in the same folder so the final ``os.replace`` is
    atomic. On an exception the temporary file is removed and ``path`` is untouched.

    Raises:
        InputError: ``path`` is a folder, or one of its folders is a file.
    """
    path = Path(path)
    if path.is_dir():  # before the work: os.replace would fail after it
        raise InputError(str(path), "(file)", "a file path to write", "a folder")
    base = nearest_existing(path.parent)
    if not base.is_dir():
        raise InputError(str(path), "(file)", "a path whose folders exist", f"{base} is a file")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(
        dir=path.parent, prefix=f".{path.name}.", suffix=suffix or path.suffix or ".tmp"
    )
    os.close(fd)
    try:
        yield Path(tmp)
        # mkstemp creates 0600 files; give the result the permissions open() would.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def nearest_existing(path: Path) -> Path:
    """``path`` or, if it does not exist, its nearest ancestor that does.

    The folders a write would create start below it; a file there means they cannot.
    """
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def atomic_savez(path: str | os.PathLike[str], **arrays: Any) -> Path:
    """``numpy.savez`` written atomically (the ``.npz`` suffix is kept as given)."""
    path = Path(path)
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
    return path


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write a text file atomically."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return path


def atomic_write(path: str | os.PathLike[str], write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp_path)`` and move the result onto ``path`` atomically."""
    path = Path(path)
    with atomic_path(path) as tmp:
        write(tmp)
    return path


#: Which command reads the pickles users meet here.
_PICKLE_READER = "? `physdyn refine` reads those"
#: A zlib stream's first two bytes (deflate, 32 KiB window) at its four levels.
_ZLIB_HEADERS = (b"\x78\x01", b"\x78\x5e", b"\x78\x9c", b"\x78\xda")


def is_number(text: str) -> bool:
    """True when ``float(text)`` reads ``text`` (a text file's cell or token)."""
    try:
        float(text)
    except ValueError:
        return False
    return True


def describe_file(path: str | os.PathLike[str]) -> str:
    """What a file holds, judged from its first bytes, for the "found ..." of an error.

    Returns:
        E.g. "an empty file", "a truncated or corrupt zip file", "a zip archive",
        "a single .npy array", "a pickle (...)", "a BVH motion capture file",
        "a text file starting 'hello'".
    """
    path = Path(path)
    if path.is_dir():
        return "a folder"
    if not path.is_file():
        return "no such file"
    with open(path, "rb") as fh:
        head = fh.read(64)
    if not head:
        return "an empty file"
    if head[:4] in (b"PK\x03\x04", b"PK\x05\x06"):
        # The zip directory sits at the end: a cut-off download has the magic but not it.
        return "a zip archive" if zipfile.is_zipfile(path) else "a truncated or corrupt zip file"
    if head.startswith(b"\x93NUMPY"):
        return "a single .npy array"
    if head[:1] == b"\x80":
        return f"a pickle (an AIST++ motion or a 4D-Humans/PHALP track{_PICKLE_READER})"
    if head[:2] in _ZLIB_HEADERS:
        track = "a 4D-Humans/PHALP track, as joblib writes them"
        return f"a zlib-compressed file ({track}{_PICKLE_READER})"
    if head[:2] == b"\x1f\x8b":
        return "a gzip file"
    if head.lstrip().upper().startswith(b"HIERARCHY"):
        return "a BVH motion capture file"
    text = head.decode("utf-8", errors="ignore").strip()
    if text and all(c.isprintable() or c.isspace() for c in text):
        return f"a text file starting {text[:30]!r}"
    return f"binary data starting {head[:8]!r}"


def load_npy(
    path: str | os.PathLike[str], expected: str = "a numeric .npy array", field: str = "(file)"
) -> np.ndarray:
    """A numeric ``.npy`` array, loaded without pickle (its dtype kept).

    Args:
        path: The file.
        expected: What the caller wants, for the error ("a .npy (T, 4) array").
        field: The field the error names.

    Raises:
        InputError: A missing file, a file that is not a ``.npy`` (naming what it
            is), an unreadable one, or an array that is not numeric.
    """
    src = str(path)
    what = describe_file(path)
    if what != "a single .npy array":
        raise InputError(src, field, expected, what)
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise InputError(src, field, expected, f"unreadable ({exc})") from exc
    if arr.dtype.kind not in "biuf":
        raise InputError(src, field, expected, f"{arr.dtype} values")
    return arr


def load_npz(path: str | os.PathLike[str], expected: str = "a .npz archive") -> dict[str, Any]:
    """All arrays of an ``.npz`` file, loaded without pickle.

    Args:
        path: The file.
        expected: What the caller wants, for the error ("a physdyn result .npz").

    Returns:
        Dict name -> array.

    Raises:
        InputError: A missing file, a file that is not a zip archive (naming what
            it is), a truncated or corrupt archive, or an object (pickled) array.
    """
    path = Path(path)
    src = str(path)
    what = describe_file(path)
    if what != "a zip archive":
        raise InputError(src, "(file)", expected, what)
    out: dict[str, Any] = {}
    try:
        with np.load(path, allow_pickle=False) as data:
            for key in data.files:
                try:
                    out[key] = data[key]
                except ValueError as exc:
                    if "allow_pickle" not in str(exc):
                        raise
                    raise InputError(
                        src, key, "a numeric or text array", "an object (pickled) array"
                    ) from exc
    except InputError:
        raise
    except (OSError, EOFError, ValueError, zipfile.BadZipFile, zlib.error) as exc:
        raise InputError(
            src, "(file)", expected, f"a truncated or corrupt zip file ({exc})"
        ) from exc
    return out
