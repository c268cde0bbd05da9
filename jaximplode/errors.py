"""Errors raised at the host boundary.

Traced code never raises: failures travel as result codes (see :mod:`jaximplode.results`)
and are turned into these exceptions by the host-side drivers.
"""

from __future__ import annotations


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
        msg = f"{field} = {value!r} is invalid: accepted {accepted}"
        if hint:
            msg += f" ({hint})"
        super().__init__(msg)


class UnphysicalError(RuntimeError):
    """A run went unphysical; ``diagnosis`` names the quantity, cell, step and time."""

    def __init__(self, diagnosis: str, partial=None):
        self.diagnosis = diagnosis
        self.partial = partial
        super().__init__(diagnosis)
