"""Numba compilation for the allocators' hot loops, cached on disk where it can be.

The compiled functions (the closed forms' kernel, the QP answer check) are compiled on
their first call and cached next to their module, or in the user's cache directory; in a
process where neither is writable they are compiled each time, silently.
"""

from __future__ import annotations

import numba


def jit(function):
    """``numba.njit(cache=True)``, without the disk cache where no directory is writable."""
    try:
        return numba.njit(cache=True)(function)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return numba.njit(function)
