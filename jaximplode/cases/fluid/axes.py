"""The fluid case's grid section: its axes and their cell counts (host side)."""

from __future__ import annotations

from ...errors import InputError
from .defaults import AXES, axis_names


def grid_axes(case):
    """``(geometry, axis names)`` of the case's grid section, checked: the geometry's axes,
    or for a planar grid those given control points (x, then y, then z)."""
    g = case["grid"]
    geom = g["geometry"]
    if geom not in ("planar", "cylindrical", "spherical", "axisymmetric"):
        raise InputError("grid.geometry", geom, "planar, cylindrical, spherical or axisymmetric")
    names = [a for a in axis_names(geom) if g[a]["points"]]
    if geom != "planar":
        names = list(axis_names(geom))
    if not names:
        raise InputError("grid.x.points", [], "control points for at least one axis")
    for a in AXES:
        if a not in names and g[a]["points"]:
            raise InputError(f"grid.{a}.points", g[a]["points"], f"empty for {geom} geometry")
    if geom == "planar" and names != list(("x", "y", "z")[: len(names)]):
        raise InputError("grid", names, "axes x, then y, then z")
    return geom, names


def scaled_cells(case, names):
    """The cell counts per segment of each axis in `names`, rescaled by ``grid.cells`` (if
    > 0) so that the first axis has that many cells in all."""
    g = case["grid"]
    total = int(g["cells"])
    if total < 0:
        raise InputError("grid.cells", total, ">= 0 (0 keeps the per-axis cells)")
    first = sum(int(c) for c in g[names[0]]["cells"]) or 1
    out = {}
    for a in names:
        cells = [int(c) for c in g[a]["cells"]]
        if total > 0:
            cells = [max(1, round(c * total / first)) for c in cells]
        out[a] = cells
    return out
