"""The number check of the fluid case's fields (host side)."""

from __future__ import annotations

import math

from ...errors import InputError


def checked_number(field, v, lo=None, hi=None, *, lo_open=True, hi_open=False, accepted=None):
    """`v` as a float, or an `InputError` for `field` unless it is finite and inside
    (`lo`, `hi`] (the bounds' openness set by `lo_open`, `hi_open`; in the field's units)."""
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise InputError(field, v, accepted or "a number") from None
    bad = not math.isfinite(x)
    if lo is not None:
        bad |= x <= lo if lo_open else x < lo
    if hi is not None:
        bad |= x > hi if not hi_open else x >= hi
    if bad:
        raise InputError(field, v, accepted or f"a number in ({lo}, {hi}]")
    return x
