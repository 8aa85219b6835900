"""Input coercion for the problem types: one array validator, one scalar coercion.

Both raise :class:`~footforce.errors.ProblemError` naming the value, so a wrong shape, a
NaN, a string, a bool, a complex number or an out-of-range number is reported where it
was passed, not deep in a solve. Every entry is bounded by ``MAX_MAGNITUDE`` (1e15 in its
SI unit; infinite bounds where a field allows them).
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from footforce.errors import ProblemError

#: the largest magnitude of any entry of a problem, in its SI unit [N, N m, m, rad/s, ...]:
#: ten orders beyond any robot, and far enough below 1e20 -- which HiGHS reads as an
#: infinite bound -- that products with Jacobians and joint rates stay finite rows
MAX_MAGNITUDE = 1e15


def as_array(name: str, value, shape: tuple, *, broadcast: bool = False,
             at_least: float | None = None, above: float | None = None,
             allow_inf: bool = False) -> np.ndarray:
    """``value`` as a read-only float64 array of ``shape``, validated.

    ``value``: anything ``np.asarray`` reads as real numbers -- floats or integers of any
    type, nested lists of them; not strings (even numeric ones), bools or complex
    numbers. ``shape`` entries that are ``None`` match any length. With ``broadcast`` the
    value may instead have any trailing part of ``shape`` (e.g. ``()``, ``(3,)`` or ``(n,
    3)`` for ``(n, 3)``) and is broadcast to it (a read-only view). Entries must be finite
    (``allow_inf``: +-inf pass, NaN never does), at most ``MAX_MAGNITUDE`` in magnitude,
    ``>= at_least`` and ``> above`` where given. Raises :class:`ProblemError` naming
    ``name``, the shapes expected, or the first bad entry and its index.
    """
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in "iuf" and not (raw.dtype.kind == "O" and all(
                _is_real(entry) for entry in raw.flat)):
            raise TypeError(f"its entries are {raw.dtype}; real numbers only")
        if isinstance(value, (list, tuple)) and any(  # a bool among numbers: float dtype
                isinstance(entry, (bool, np.bool_)) for entry in np.array(value, dtype=object).flat):
            raise TypeError("it holds a bool; real numbers only")
        array = np.array(raw, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ProblemError(f"{name} is not a numeric array: {value!r} ({exc})") from exc
    accepted = [shape[i:] for i in range(len(shape) + 1)] if broadcast else [shape]
    if not any(_matches(array.shape, want) for want in accepted):
        expected = " or ".join(_shape_text(want) for want in reversed(accepted))
        raise ProblemError(f"{name} has shape {array.shape}, expected {expected}")
    magnitude = np.abs(array)
    bad = ~(magnitude <= MAX_MAGNITUDE)  # NaN, +-inf and beyond the bound
    if allow_inf:
        bad &= magnitude != math.inf
    if bad.any():
        where = _first(bad)
        what = ("beyond the bound |x| <= MAX_MAGNITUDE = "
                f"{MAX_MAGNITUDE:g}" if np.isfinite(array[where]) else
                "not a number" if allow_inf else "not finite")
        raise ProblemError(f"{name} is {what} at index {where}: {array[where]}")
    for text, bound, breaks in ((">=", at_least, np.less), (">", above, np.less_equal)):
        if bound is not None and breaks(array, bound).any():
            where = _first(breaks(array, bound))
            raise ProblemError(f"{name} must be {text} {bound:g}"
                               f"{' (may be inf)' if allow_inf else ''}, got {array[where]} "
                               f"at index {where}")
    if broadcast and array.shape != shape:
        return np.broadcast_to(array, shape)  # a read-only view
    array.flags.writeable = False
    return array


def as_scalar(name: str, value, *, above: float | None = None, at_least: float | None = None,
              allow_inf: bool = False, allow_none: bool = False) -> float | None:
    """``value`` as a Python float, or :class:`ProblemError` naming ``name`` and the value.

    Takes what numpy users pass: Python ints and floats, numpy integer and floating
    scalars, 0-d arrays of them; None only with ``allow_none``. Refuses bools, strings,
    complex numbers, NaN, +-inf (unless ``allow_inf``), magnitudes beyond
    ``MAX_MAGNITUDE`` and values not ``> above`` / ``>= at_least``.
    """
    if value is None and allow_none:
        return None
    number = value[()] if isinstance(value, np.ndarray) and value.ndim == 0 else value
    try:
        number = float(number) if _is_real(number) else math.nan  # not a number: refused below
    except OverflowError:  # an int beyond float range
        number = math.nan
    if math.isfinite(number) and abs(number) > MAX_MAGNITUDE:
        raise ProblemError(f"{name} must be of magnitude <= MAX_MAGNITUDE = "
                           f"{MAX_MAGNITUDE:g}, got {value!r}")
    if not (not math.isnan(number) and (allow_inf or math.isfinite(number))
            and (above is None or number > above) and (at_least is None or number >= at_least)):
        wanted = " ".join(filter(None, [
            "a number" if allow_inf else "a finite number",
            f"> {above:g}" if above is not None else "",
            f">= {at_least:g}" if at_least is not None else "",
            "(inf allowed)" if allow_inf else "", "or None" if allow_none else ""]))
        raise ProblemError(f"{name} must be {wanted}, got {value!r}")
    return number


def read_only(array: np.ndarray) -> np.ndarray:
    """A contiguous, write-protected array (a view where ``array`` already is contiguous)."""
    array = np.ascontiguousarray(array)
    array.flags.writeable = False
    return array


def _is_real(value) -> bool:
    """Whether ``value`` is a real number: a Python or numpy int or float, not a bool."""
    return type(value) is float or (isinstance(value, numbers.Real)
                                    and not isinstance(value, (bool, np.bool_)))


def _matches(got: tuple, want: tuple) -> bool:
    return len(got) == len(want) and all(w is None or g == w for g, w in zip(got, want))


def _shape_text(shape: tuple) -> str:
    """A shape as Python writes it, ``*`` for any length: ``()``, ``(3,)``, ``(*, 3)``."""
    return "(" + ", ".join("*" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"


def _first(mask: np.ndarray) -> tuple[int, ...]:
    return tuple(int(i) for i in np.argwhere(mask)[0])
