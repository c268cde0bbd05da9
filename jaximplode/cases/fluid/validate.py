"""Validation of a fluid case before any compile: each check raises an
:class:`~jaximplode.errors.InputError` naming the field, the value and what is accepted
(host side)."""

from __future__ import annotations

import numpy as np

from ...checks import MAX_AXIS_CELLS, MAX_CELLS, finite_tree, integer
from ...errors import InputError
from .axes import grid_axes, scaled_cells
from .build import build
from .defaults import DTYPES, EOS_PARAMS


def validate(case):
    """Check a fluid case; raises `InputError` naming the field.

    Beyond what `build` checks while building: every number finite, the types inside the
    free tables (materials, regions, sensors), the cell counts (at most
    :data:`jaximplode.checks.MAX_AXIS_CELLS` per axis and
    :data:`jaximplode.checks.MAX_CELLS` in all), ``run.max_steps >= 1``, each region
    overlapping the domain and each initial pressure above its material's floor (the
    cutoff, which would clip it, and zero for a gas or ``-p_inf`` for a stiffened gas)."""
    finite_tree(case)
    _check_tables(case)
    geom, names = grid_axes(case)
    for a in names:
        _check_axis(case["grid"][a], f"grid.{a}")
    cells = scaled_cells(case, names)
    total = 1
    for a in names:
        n = sum(cells[a])
        if n > MAX_AXIS_CELLS:
            field = "grid.cells" if int(case["grid"]["cells"]) > 0 else f"grid.{a}.cells"
            value = case["grid"]["cells"] if field == "grid.cells" else case["grid"][a]["cells"]
            raise InputError(field, value, f"at most {MAX_AXIS_CELLS} cells along {a} (got {n})")
        total *= n
    if total > MAX_CELLS:
        raise InputError("grid.cells", case["grid"]["cells"], f"at most {MAX_CELLS} cells in all")
    integer("run.max_steps", case["run"]["max_steps"], 1)
    integer("run.snapshots", case["run"]["snapshots"], 0)
    integer("numerics.block_steps", case["numerics"]["block_steps"], 1)
    if case["numerics"]["dtype"] not in DTYPES:
        raise InputError("numerics.dtype", case["numerics"]["dtype"], " or ".join(DTYPES))
    build(case, dtype=None)
    lo = [float(case["grid"][a]["points"][0]) for a in names]
    hi = [float(case["grid"][a]["points"][-1]) for a in names]
    _check_pressure("initial", case["initial"], case["materials"])
    for i, reg in enumerate(case["regions"]):
        _check_overlap(f"regions[{i}]", reg, geom, lo, hi)
        _check_pressure(f"regions[{i}]", reg, case["materials"])


def _is_num(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _numbers(field, v, n=None, what="coordinates (m)"):
    if not isinstance(v, list | tuple) or not all(_is_num(x) for x in v):
        raise InputError(field, v, f"a list of {what}")
    if n is not None and len(v) != n:
        raise InputError(field, v, f"{n} {what}")


def _check_axis(ax, field):
    _numbers(f"{field}.points", ax["points"])
    _numbers(f"{field}.ratios", ax["ratios"], what="spacing ratios")
    cells = ax["cells"]
    if not isinstance(cells, list | tuple):
        raise InputError(f"{field}.cells", cells, "a list of cell counts")
    for j, c in enumerate(cells):
        integer(f"{field}.cells[{j}]", c, 1)


# The value types of a region's keys: a number, a list of numbers, a name, or nodes.
_REGION_TYPES = {
    "density": "number",
    "pressure": "number",
    "radius": "number",
    "offset": "number",
    "z0": "number",
    "z1": "number",
    "segments": "int",
    "lo": "vector",
    "hi": "vector",
    "centre": "vector",
    "normal": "vector",
    "velocity": "vector",
    "material": "name",
    "shape": "name",
}


def _check_tables(case):
    """The free tables hold what the build reads from them (types only)."""
    mats = case["materials"]
    for name, spec in mats.items():
        f = f"materials.{name}"
        if not isinstance(spec, dict):
            raise InputError(f, spec, "a table with eos and its constants")
        if not isinstance(spec.get("eos"), str) or spec.get("eos") not in EOS_PARAMS:
            raise InputError(f"{f}.eos", spec.get("eos"), ", ".join(EOS_PARAMS))
        for k, v in spec.items():
            if k == "eos" or (k == "cutoff" and v == "none"):
                continue
            if not _is_num(v):
                raise InputError(
                    f"{f}.{k}", v, "a number" + (' or "none"' if k == "cutoff" else "")
                )
    ini = case["initial"]
    _numbers("initial.velocity", ini["velocity"], what="velocity components (m/s)")
    regions = case["regions"]
    if not isinstance(regions, list):
        raise InputError("regions", regions, "a list of region tables")
    for i, reg in enumerate(regions):
        f = f"regions[{i}]"
        if not isinstance(reg, dict):
            raise InputError(f, reg, "a table {shape, material, density, pressure, ...}")
        for k, v in reg.items():
            kind = _REGION_TYPES.get(k)
            if kind == "number" and not _is_num(v):
                raise InputError(f"{f}.{k}", v, "a number")
            if kind == "int":
                integer(f"{f}.{k}", v, 8, 1 << 16)
            if kind == "vector":
                _numbers(f"{f}.{k}", v)
            if kind == "name" and not isinstance(v, str):
                raise InputError(f"{f}.{k}", v, "a name")
        if "nodes" in reg:
            nodes = reg["nodes"]
            if not isinstance(nodes, list) or not all(
                isinstance(p, list) and len(p) == 2 and all(_is_num(x) for x in p) for p in nodes
            ):
                raise InputError(f"{f}.nodes", nodes, "a list of [x, y] nodes (m)")
    for name, pos in case["sensors"].items():
        _numbers(f"sensors.{name}", pos, what="coordinates (m)")
    bnd = case["boundaries"]
    _numbers("boundaries.pressure_times", bnd["pressure_times"], what="times (s)")
    _numbers("boundaries.pressure_values", bnd["pressure_values"], what="pressures (Pa)")


def _pressure_floor(spec):
    """The lowest initial pressure (Pa) a material table keeps as given, and why."""
    eos = spec.get("eos")
    cutoff = spec.get("cutoff", 0.0)
    floors = []
    if cutoff != "none":
        floors.append((float(cutoff), True, f"the cutoff {float(cutoff):g} Pa"))
    if eos == "ideal-gas":
        floors.append((0.0, False, "0 Pa for a gas"))
    if eos == "stiffened-gas":
        p_inf = float(spec.get("p_inf", EOS_PARAMS["stiffened-gas"]["p_inf"]))
        floors.append((-p_inf, False, f"-p_inf = {-p_inf:g} Pa"))
    return max(floors, key=lambda x: (x[0], not x[1]), default=None)


def _check_pressure(field, tab, materials):
    spec = materials.get(tab.get("material"))
    if not isinstance(spec, dict) or "pressure" not in tab:
        return
    floor = _pressure_floor(spec)
    if floor is None:
        return
    value, inclusive, why = floor
    p = float(tab["pressure"])
    if p < value or (p == value and not inclusive):
        rel = ">=" if inclusive else ">"
        raise InputError(
            f"{field}.pressure",
            tab["pressure"],
            f"{rel} {value:g} Pa for materials.{tab['material']} ({why}; a lower pressure "
            "would be clipped)",
        )


def _check_overlap(field, reg, geom, lo, hi):
    """A region must cover part of the domain ``[lo, hi]`` (m), else it fills nothing."""
    shape, nd = reg["shape"], len(lo)
    if shape == "box":
        rlo, rhi = list(reg["lo"]), list(reg["hi"])
    elif shape == "sphere" or (shape == "cylinder" and geom != "axisymmetric"):
        c, r = reg["centre"], float(reg["radius"])
        rlo, rhi = [x - r for x in c], [x + r for x in c]
        if shape == "cylinder" and nd == 3:
            rlo[2], rhi[2] = float(reg.get("z0", -1e30)), float(reg.get("z1", 1e30))
    elif shape == "cylinder":
        r = float(reg["radius"])
        rlo, rhi = [-r, float(reg.get("z0", -1e30))], [r, float(reg.get("z1", 1e30))]
    elif shape == "half-space":
        n, off = [float(x) for x in reg["normal"]], float(reg["offset"])
        # the corner of the domain furthest along -normal lies inside if any point does
        corner = [lo[a] if n[a] > 0 else hi[a] for a in range(nd)]
        if sum(n[a] * corner[a] for a in range(nd)) < off:
            return
        raise InputError(
            f"{field}.offset",
            reg["offset"],
            "a half-space normal . x <= offset that cuts the domain",
        )
    else:
        pts = np.asarray(reg["nodes"], float)
        rlo, rhi = list(pts.min(axis=0)), list(pts.max(axis=0))
    for a in range(nd):
        if not (rlo[a] < hi[a] and rhi[a] > lo[a]):
            dom = ", ".join(f"[{lo[b]:.6g}, {hi[b]:.6g}]" for b in range(nd))
            raise InputError(
                field,
                {
                    k: reg[k]
                    for k in reg
                    if k not in ("material", "density", "pressure", "velocity")
                },
                f"a {shape} that overlaps the domain {dom} m",
            )
