"""Exceptions that carry their context.

Every error that bad input can cause is an :class:`InputError`: it names the
source (a file or an argument), the field, what was expected and what was
found, so the command line can print it as one line and exit with code 2.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "InputError",
    "check_at_least",
    "check_finite",
    "check_positive",
    "check_shape",
    "check_unit_range",
    "describe_value",
]


class InputError(ValueError):
    """Bad user input: wrong shape, NaN, missing field, unknown name.

    Args:
        source: Where the value came from: a file path or an argument name.
        field: The field inside ``source`` ("poses", "fps", a joint name...).
        expected: What a valid value looks like.
        found: What was found instead.
        hint: Optional advice on how to fix it.
    """

    def __init__(
        self, source: str, field: str, expected: str, found: str, hint: str | None = None
    ) -> None:
        self.source = str(source)
        self.field = field
        self.expected = expected
        self.found = found
        self.hint = hint
        msg = f"{self.source}: field '{field}': expected {expected}, found {found}"
        if hint:
            msg += f" ({hint})"
        super().__init__(msg)

    def about(self, source: str) -> InputError:
        """The same error said of ``source``.

        For a file whose content a function checked under a generic name ("argument").
        """
        return InputError(source, self.field, self.expected, self.found, self.hint)


def _shape_str(shape: tuple[int | None, ...]) -> str:
    """``(None, 24, 3)`` -> ``"(T, 24, 3)"``; later free sizes are N, M."""
    free = iter(("T", "N", "M", "K"))
    return "(" + ", ".join(next(free) if s is None else str(s) for s in shape) + ")"


def check_shape(
    value: Any,
    shape: tuple[int | None, ...],
    field: str,
    source: str = "argument",
    allow_nan: bool = False,
) -> Any:
    """Check that an array has ``shape`` (``None`` matches any size) and is finite.

    With ``allow_nan`` NaN entries pass (they mark missing data); inf never does.

    Returns:
        The value as a float64 numpy array.

    Raises:
        InputError: On a wrong number of dimensions, a wrong size or a NaN/inf.
    """
    import numpy as np

    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(source, field, f"a numeric array {_shape_str(shape)}", repr(exc)) from exc
    ok = arr.ndim == len(shape) and all(
        s is None or s == n for s, n in zip(shape, arr.shape, strict=False)
    )
    if not ok:
        raise InputError(source, field, f"an array of shape {_shape_str(shape)}", f"{arr.shape}")
    check_finite(np.where(np.isnan(arr), 0.0, arr) if allow_nan else arr, field, source)
    return arr


def check_finite(arr: Any, field: str, source: str = "argument") -> None:
    """Raise :class:`InputError` naming the first non-finite entry of ``arr``."""
    import numpy as np

    bad = ~np.isfinite(arr)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InputError(
            source, field, "finite values", f"{int(bad.sum())} NaN/inf entries, first at {idx}"
        )


def check_unit_range(
    arr: Any, field: str, source: str = "argument", expected: str = "values in [0, 1]"
) -> None:
    """Raise :class:`InputError` naming the first entry of ``arr`` outside [0, 1] (NaN too).

    ``arr`` is (T,) or (T, K), indexed by frame (and column) in the message.
    """
    import numpy as np

    bad = ~((arr >= 0.0) & (arr <= 1.0))
    if bad.any():
        idx = [int(i) for i in np.argwhere(bad)[0]]
        where = f"frame {idx[0]}" + "".join(f", column {i}" for i in idx[1:])
        found = f"{arr[tuple(idx)]:g} at {where} ({int(bad.sum())} such entries)"
        raise InputError(source, field, expected, found)


def describe_value(value: Any) -> str:
    """A short "found ..." for a value that is not a number or numeric array."""
    import numpy as np

    arr = np.asarray(value)
    if arr.dtype.kind in "US":
        return f"text {str(arr.ravel()[0])!r}" if arr.size else "empty text"
    return repr(arr.item()) if arr.ndim == 0 else f"{arr.dtype} values"


def check_positive(
    value: Any, field: str, source: str = "argument", expected: str = "a positive number"
) -> float:
    """One finite number > 0 (a Python number or a one-element numeric array).

    Returns:
        The value as a float.

    Raises:
        InputError: For text, an array of several values, NaN/inf, zero or a negative.
    """
    val = _one_number(value, field, source, expected)
    if val <= 0:
        raise InputError(source, field, expected, f"{val!r}")
    return val


def check_at_least(
    value: Any, minimum: float, field: str, source: str = "argument", expected: str = ""
) -> float:
    """One finite number >= ``minimum`` (a Python number or a one-element numeric array).

    Returns:
        The value as a float.

    Raises:
        InputError: For text, an array of several values, NaN/inf or a smaller number.
    """
    expected = expected or f"a number >= {minimum:g}"
    val = _one_number(value, field, source, expected)
    if val < minimum:
        raise InputError(source, field, expected, f"{val!r}")
    return val


def _one_number(value: Any, field: str, source: str, expected: str) -> float:
    """``value`` as one finite float, or InputError saying what it is instead."""
    import numpy as np

    arr = np.asarray(value)
    if arr.dtype.kind not in "iuf":
        raise InputError(source, field, expected, describe_value(arr))
    if arr.size != 1:
        raise InputError(source, field, f"{expected} (one number)", f"shape {arr.shape}")
    val = float(arr.reshape(()))
    if not np.isfinite(val):
        raise InputError(source, field, expected, f"{val!r}")
    return val
