"""Errors raised at the host boundary.

Traced code never raises: failures travel as result codes (see :mod:`jaximplode.results`)
and are turned into these exceptions by the host-side drivers.
"""

from __future__ import annotations

import math


def plain(value):
    """``value`` with numpy scalars and arrays turned into Python numbers and lists, so that a
    message shows ``1.0`` rather than ``np.float64(1.0)``."""
    if isinstance(value, dict):
        return {plain(k): plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    tolist = getattr(value, "tolist", None)
    if tolist is not None and not isinstance(value, str | bytes):
        try:
            return plain(tolist())
        except Exception:  # an object whose tolist is not numpy's: show it as it is
            return value
    return value


def show(value) -> str:
    """A short plain text of a value for messages (numbers as Python writes them)."""
    value = plain(value)
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)  # nan, inf, -inf
    text = repr(value)
    return text if len(text) <= 200 else text[:197] + "..."


class InputError(ValueError):
    """Invalid user input, raised before any compile.

    **Arguments:**

    - `field`: dotted path of the offending field, e.g. ``"grid.x.ratio"``.
    - `value`: the value given.
    - `accepted`: human-readable description of what is accepted, e.g. ``"> 0"``.
    """

    def __init__(self, field: str, value, accepted: str, hint: str | None = None):
        self.field = field
        self.value = value
        self.accepted = accepted
        msg = f"{field} = {show(value)} is invalid: accepted {accepted}"
        if hint:
            msg += f" ({hint})"
        super().__init__(msg)


class UnphysicalError(RuntimeError):
    """A run went unphysical; ``diagnosis`` names the quantity, cell, step and time."""

    def __init__(self, diagnosis: str, partial=None):
        self.diagnosis = diagnosis
        self.partial = partial
        super().__init__(diagnosis)
