"""Argument checks shared by the Python entry points: a bad argument is an
:class:`dualasm.InputError` naming it, before it reaches a C++ binding (whose own
conversion errors are untyped ``TypeError``s listing overloads)."""

from __future__ import annotations

import numbers

from ._core import InputError

#: Seeds are unsigned 64-bit in the C++ core.
MAX_SEED = 2**64 - 1


def seed(value, field: str = "seed") -> int:
    """``value`` as a seed: a whole number in 0..2**64 - 1 (numpy integers too)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(f"{field} must be a whole number, got {type(value).__name__} {value!r}")
    if not 0 <= int(value) <= MAX_SEED:
        raise InputError(f"{field} must be in 0..2**64 - 1, got {int(value)}")
    return int(value)
