"""Host-side checks shared by the case kinds' validation (no JAX).

Each raises :class:`jaximplode.errors.InputError` naming the dotted field, the value and what
is accepted.
"""

from __future__ import annotations

import math
import numbers

from .errors import InputError

__all__ = ["MAX_CELLS", "MAX_AXIS_CELLS", "finite_tree", "number", "integer"]

# The solvers index cells with int32 (the failing cell of a diagnosis, flat indices): a grid
# beyond 2^31 - 1 cells cannot be addressed, whatever the memory.
MAX_CELLS = 2**31 - 1
# One axis's node coordinates are built on the host while validating: ten million cells
# (80 MB of float64 nodes) bounds that allocation well below any machine's memory.
MAX_AXIS_CELLS = 10_000_000


def _path(parts) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def finite_tree(case, skip: tuple[str, ...] = ("kind", "name", "description")) -> None:
    """Refuse any NaN or infinite number anywhere in `case` (nested dicts and lists)."""

    def walk(value, parts):
        if isinstance(value, dict):
            for k, v in value.items():
                if not parts and k in skip:
                    continue
                walk(v, (*parts, k))
        elif isinstance(value, list | tuple):
            for i, v in enumerate(value):
                walk(v, (*parts, i))
        elif isinstance(value, numbers.Real) and not isinstance(value, bool):
            if not math.isfinite(float(value)):
                raise InputError(_path(parts), value, "a finite number")

    walk(case, ())


def number(field, v, lo=None, hi=None, *, lo_open=True, hi_open=False, accepted=None) -> float:
    """`v` as a finite float within the bounds (``lo < v <= hi`` by default)."""
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise InputError(field, v, accepted or "a number")
    x = float(v)
    bad = not math.isfinite(x)
    if lo is not None:
        bad |= x <= lo if lo_open else x < lo
    if hi is not None:
        bad |= x >= hi if hi_open else x > hi
    if bad:
        lo_s = "" if lo is None else ("(" if lo_open else "[") + f"{lo:g}"
        hi_s = "" if hi is None else f"{hi:g}" + (")" if hi_open else "]")
        raise InputError(
            field, v, accepted or f"a finite number in {lo_s or '(-inf'}, {hi_s or 'inf)'}"
        )
    return x


def integer(field, v, lo=None, hi=None, *, accepted=None) -> int:
    """`v` as an int with ``lo <= v <= hi`` (an integral float is accepted)."""
    ok = isinstance(v, numbers.Integral) and not isinstance(v, bool)
    if not ok and isinstance(v, float) and math.isfinite(v) and v.is_integer():
        v, ok = int(v), True
    if not ok or (lo is not None and v < lo) or (hi is not None and v > hi):
        if accepted is None:
            rng = [f">= {lo}" if lo is not None else "", f"<= {hi}" if hi is not None else ""]
            accepted = "an integer " + " and ".join(r for r in rng if r)
        raise InputError(field, v, accepted.strip())
    return int(v)
