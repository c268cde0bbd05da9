"""The ``fluid`` case kind: a multi-material fluid run from a case dict (host side).

Fields (all SI) — see the README section "Case files" for the full reference:

- ``grid.geometry``: ``planar`` | ``cylindrical`` | ``spherical`` | ``axisymmetric``;
  ``grid.<axis>`` for axes ``x, y, z`` (planar) or ``r`` (radial) / ``r, z``
  (axisymmetric): ``points`` (m), ``cells`` (per segment), ``ratios`` (per segment);
  ``grid.cells``: if > 0, rescales every axis's cell counts so the first axis has this many.
- ``materials.<name>``: ``eos`` = ``mie-gruneisen`` | ``stiffened-gas`` | ``ideal-gas`` |
  ``linear-polynomial`` with its constants, and ``cutoff`` (Pa).
- ``initial``: the background ``material``, ``density``, ``pressure``, ``velocity``.
- ``regions``: list of tables ``{shape, material, density, pressure, velocity, ...}`` with
  ``shape`` = ``box`` (``lo``, ``hi``), ``sphere`` (``centre``, ``radius``), ``cylinder``
  (``centre``, ``radius``, ``z0``, ``z1``), ``half-space`` (``normal``, ``offset``),
  ``polygon`` (``nodes``), filled in order with exact cut-cell fractions.
- ``boundaries.<axis>_lo`` / ``<axis>_hi``: ``wall`` | ``symmetry`` | ``axis`` |
  ``transmissive`` | ``periodic`` | ``nonreflecting`` | ``pressure``; ``far_pressure`` (Pa);
  ``pressure_times`` (s) / ``pressure_values`` (Pa) for ``pressure`` faces.
- ``numerics``: ``cfl``, ``reconstruction``, ``limiter``, ``riemann`` (``hllc`` |
  ``jump-scaled``), ``stepper``,
  ``kapila``, ``alpha_min``, ``dt`` (0 = CFL), ``block_steps``.
- ``run``: ``t_end`` (s), ``snapshots`` (count), ``max_steps``.
- ``sensors.<name>``: position (m).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from .. import results as R
from ..checks import MAX_AXIS_CELLS, MAX_CELLS, finite_tree, integer
from ..eos import IdealGas, LinearPolynomial, MieGruneisen, StiffenedGas
from ..errors import InputError
from ..fluid import boundary as B
from ..fluid.diagnostics import Sensors
from ..fluid.fill import Box, ClosedCurve, Cylinder, HalfSpace, Sphere, volume_fraction
from ..fluid.model import FluidModel
from ..fluid.reconstruction import MUSCL, FirstOrder, Minmod, MonotonizedCentral, VanLeer
from ..fluid.riemann import HLLC, JumpScaledHLLC
from ..fluid.solver import SSPRK2, SSPRK3, FluidSolver, ForwardEuler
from ..grid import Grid, progressive_nodes
from ..output import RunOutput
from .registry import CaseKind, register_kind

AXES = ("x", "y", "z", "r")
FACES = tuple(f"{a}_{s}" for a in AXES for s in ("lo", "hi"))

FLUID_DEFAULTS = {
    "kind": "fluid",
    "description": "",
    "grid": {
        "geometry": "planar",
        "cells": 0,
        **{a: {"points": [], "cells": [], "ratios": []} for a in AXES},
    },
    "materials": {},
    "initial": {"material": "", "density": 0.0, "pressure": 0.0, "velocity": []},
    "regions": [],
    "boundaries": {
        **{f: "" for f in FACES},
        "far_pressure": 1.0e5,
        "pressure_times": [],
        "pressure_values": [],
    },
    "numerics": {
        "cfl": 0.5,
        "reconstruction": "muscl",
        "limiter": "van-leer",
        "riemann": "hllc",
        "stepper": "ssprk3",
        "kapila": True,
        "alpha_min": 1.0e-6,
        "dt": 0.0,
        "block_steps": 100,
    },
    "run": {"t_end": 0.0, "snapshots": 5, "max_steps": 1_000_000},
    "sensors": {},
}

EOS_PARAMS = {
    "mie-gruneisen": {
        "rho0": 1000.0,
        "C": 1490.0,
        "S1": 1.79,
        "S2": 0.0,
        "S3": 0.0,
        "gamma0": 0.11,
        "a": 0.0,
    },
    "stiffened-gas": {"gamma": 4.4, "p_inf": 6.0e8, "rho_ref": 1000.0},
    "ideal-gas": {"gamma": 1.4, "rho_ref": 1.3},
    "linear-polynomial": {"rho0": 1.3, **{f"c{i}": 0.0 for i in range(7)}},
}

LIMITERS = {"van-leer": VanLeer, "minmod": Minmod, "mc": MonotonizedCentral}
STEPPERS = {"ssprk3": SSPRK3, "ssprk2": SSPRK2, "euler": ForwardEuler}
RIEMANN_SOLVERS = {"hllc": HLLC, "jump-scaled": JumpScaledHLLC}
BCS = {
    "wall": B.Wall,
    "symmetry": B.Symmetry,
    "axis": B.Axis,
    "transmissive": B.Transmissive,
    "periodic": B.Periodic,
}
REGION_KEYS = {
    "box": ("lo", "hi"),
    "sphere": ("centre", "radius", "segments"),
    "cylinder": ("centre", "radius", "z0", "z1", "segments"),
    "half-space": ("normal", "offset"),
    "polygon": ("nodes",),
}
REGION_COMMON = ("shape", "material", "density", "pressure", "velocity")


def axis_names(geometry: str, ndim: int | None = None):
    if geometry == "axisymmetric":
        return ("r", "z")
    if geometry in ("cylindrical", "spherical"):
        return ("r",)
    return ("x", "y", "z")[: ndim or 3]


def _num(field, v, lo=None, hi=None, *, lo_open=True, hi_open=False, accepted=None):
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


# -- validation (before any compile) ----------------------------------------------------------
def _grid_axes(case):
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


def _scaled_cells(case, names):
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


def build_material(name, spec, field=None):
    """The EOS of a material table; `field` is its dotted path (default ``materials.<name>``)."""
    f = field or f"materials.{name}"
    spec = dict(spec)
    eos = spec.pop("eos", None)
    if eos not in EOS_PARAMS:
        raise InputError(f"{f}.eos", eos, ", ".join(EOS_PARAMS))
    cutoff = spec.pop("cutoff", 0.0)
    params = dict(EOS_PARAMS[eos])
    for k, v in spec.items():
        if k not in params:
            raise InputError(f"{f}.{k}", v, f"a key of {eos}: {', '.join(params)}, cutoff")
        params[k] = v
    cut = _num(f"{f}.cutoff", cutoff, accepted="a pressure (Pa)") if cutoff != "none" else -1e30
    if eos == "mie-gruneisen":
        _num(f"{f}.rho0", params["rho0"], 0, accepted="> 0 (kg/m^3)")
        _num(f"{f}.C", params["C"], 0, accepted="> 0 (m/s)")
        _num(f"{f}.S1", params["S1"], 0, accepted="> 0")
        _num(f"{f}.gamma0", params["gamma0"], 0, accepted="> 0")
        return MieGruneisen(**params, p_cut=cut)
    if eos == "stiffened-gas":
        _num(f"{f}.gamma", params["gamma"], 1, accepted="> 1")
        _num(f"{f}.p_inf", params["p_inf"], 0, lo_open=False, accepted=">= 0 (Pa)")
        _num(f"{f}.rho_ref", params["rho_ref"], 0, accepted="> 0 (kg/m^3)")
        return StiffenedGas(**params, p_cut=cut)
    if eos == "ideal-gas":
        _num(f"{f}.gamma", params["gamma"], 1, accepted="> 1")
        _num(f"{f}.rho_ref", params["rho_ref"], 0, accepted="> 0 (kg/m^3)")
        return IdealGas(**params, p_cut=cut)
    _num(f"{f}.rho0", params["rho0"], 0, accepted="> 0 (kg/m^3)")
    if float(params["c4"]) <= 0:
        raise InputError(f"{f}.c4", params["c4"], "> 0 (the energy coefficient)")
    return LinearPolynomial(**params, p_cut=cut)


def _state_of(field, tab, materials, nd):
    mat = tab.get("material", "")
    if mat not in materials:
        raise InputError(f"{field}.material", mat, f"one of {', '.join(materials) or '(none)'}")
    rho = _num(f"{field}.density", tab.get("density", 0.0), 0, accepted="> 0 (kg/m^3)")
    p = _num(f"{field}.pressure", tab.get("pressure", 0.0), accepted="a pressure (Pa)")
    vel = list(tab.get("velocity", []) or [0.0] * nd)
    if len(vel) != nd:
        raise InputError(f"{field}.velocity", vel, f"{nd} components (m/s)")
    return mat, rho, p, [float(v) for v in vel]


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
    geom, names = _grid_axes(case)
    for a in names:
        _check_axis(case["grid"][a], f"grid.{a}")
    cells = _scaled_cells(case, names)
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


def _shape_of(field, reg, geom, nd):
    shape = reg.get("shape")
    if shape not in REGION_KEYS:
        raise InputError(f"{field}.shape", shape, ", ".join(REGION_KEYS))
    for k in reg:
        if k not in REGION_KEYS[shape] + REGION_COMMON:
            raise InputError(
                f"{field}.{k}",
                reg[k],
                f"a key of a {shape} region: " + ", ".join(REGION_COMMON + REGION_KEYS[shape]),
            )

    def vec(k, n=nd):
        v = reg.get(k)
        if v is None or len(v) != n:
            raise InputError(f"{field}.{k}", v, f"{n} coordinates (m)")
        return [float(x) for x in v]

    if shape == "box":
        lo, hi = vec("lo"), vec("hi")
        if any(a >= b for a, b in zip(lo, hi, strict=True)):
            raise InputError(f"{field}.hi", hi, "> lo in every axis")
        return Box(lo, hi)
    if shape in ("sphere", "cylinder"):
        r = _num(f"{field}.radius", reg.get("radius"), 0, accepted="> 0 (m)")
        c = vec("centre")
        seg = int(reg.get("segments", 512))
        if shape == "sphere":
            if geom in ("axisymmetric", "cylindrical", "spherical") and abs(c[0]) > 0:
                raise InputError(f"{field}.centre", c, "on the axis (r = 0) in this geometry")
            return Sphere(c, r, seg)
        return Cylinder(c, r, reg.get("z0", -1e30), reg.get("z1", 1e30), seg)
    if shape == "half-space":
        n = vec("normal")
        if not any(n):
            raise InputError(f"{field}.normal", n, "a non-zero vector")
        return HalfSpace(n, _num(f"{field}.offset", reg.get("offset"), accepted="(m)"))
    nodes = np.asarray(reg.get("nodes"), float)
    if nd != 2 or nodes.ndim != 2 or nodes.shape[1] != 2 or nodes.shape[0] < 3:
        raise InputError(f"{field}.nodes", reg.get("nodes"), "at least 3 (x, y) nodes in 2D")
    return ClosedCurve(nodes)


def build(case, dtype="float32"):
    """Build ``(solver, U0, sensors, run options)`` from a case dict. Validation happens
    here, on host values, before anything is compiled. ``dtype=None`` only validates."""
    geom, names = _grid_axes(case)
    nd = len(names)
    cells = _scaled_cells(case, names)
    nodes = []
    for a in names:
        ax = case["grid"][a]
        nodes.append(
            np.asarray(
                progressive_nodes(
                    ax["points"], cells[a], ax["ratios"] or [1.0] * len(cells[a]), field=f"grid.{a}"
                )
            )
        )
    if geom != "planar" and nodes[0][0] < 0:
        raise InputError("grid.r.points", case["grid"]["r"]["points"], "r >= 0")
    mats = case["materials"]
    if not mats:
        raise InputError("materials", {}, "at least one material table")
    names_m = tuple(mats)
    materials = tuple(build_material(k, v) for k, v in mats.items())
    num = case["numerics"]
    cfl = _num("numerics.cfl", num["cfl"], 0, 1, accepted="a Courant number in (0, 1]")
    if num["reconstruction"] not in ("muscl", "first-order"):
        raise InputError("numerics.reconstruction", num["reconstruction"], "muscl, first-order")
    if num["limiter"] not in LIMITERS:
        raise InputError("numerics.limiter", num["limiter"], ", ".join(LIMITERS))
    if num["riemann"] not in RIEMANN_SOLVERS:
        raise InputError("numerics.riemann", num["riemann"], ", ".join(RIEMANN_SOLVERS))
    if num["stepper"] not in STEPPERS:
        raise InputError("numerics.stepper", num["stepper"], ", ".join(STEPPERS))
    amin = _num("numerics.alpha_min", num["alpha_min"], 0, 0.1, accepted="in (0, 0.1]")
    dt_fixed = _num("numerics.dt", num["dt"], 0, lo_open=False, accepted=">= 0 s (0 = CFL)")
    bsteps = int(num["block_steps"])
    if bsteps < 1:
        raise InputError("numerics.block_steps", bsteps, ">= 1")
    run = case["run"]
    t_end = _num("run.t_end", run["t_end"], 0, accepted="> 0 (s)")
    nsnap = int(run["snapshots"])
    if nsnap < 0:
        raise InputError("run.snapshots", nsnap, ">= 0")
    # Boundaries.
    bnd = case["boundaries"]
    far = _num("boundaries.far_pressure", bnd["far_pressure"], accepted="a pressure (Pa)")
    pt, pv = list(bnd["pressure_times"]), list(bnd["pressure_values"])
    if len(pt) != len(pv) or (pt and np.any(np.diff(pt) <= 0)):
        raise InputError(
            "boundaries.pressure_times", pt, "increasing times, as many as pressure_values"
        )
    bcs = []
    for a, name in enumerate(names):
        pair = []
        for side in ("lo", "hi"):
            key = f"{name}_{side}"
            kind = bnd[key] or (
                "axis" if (geom != "planar" and a == 0 and side == "lo") else "transmissive"
            )
            if kind in BCS:
                pair.append(BCS[kind]())
            elif kind == "nonreflecting":
                pair.append(B.Characteristic(far))
            elif kind == "pressure":
                if not pt:
                    raise InputError(
                        "boundaries.pressure_values",
                        pv,
                        f"a pressure history for the pressure face {key}",
                    )
                pair.append(B.PressureInlet(pv, pt))
            else:
                raise InputError(
                    f"boundaries.{key}", kind, ", ".join([*BCS, "nonreflecting", "pressure"])
                )
        if isinstance(pair[0], B.Periodic) != isinstance(pair[1], B.Periodic):
            raise InputError(
                f"boundaries.{name}_hi", bnd[f"{name}_hi"], "periodic on both faces of an axis"
            )
        if geom != "planar" and a == 0 and nodes[0][0] == 0 and not isinstance(pair[0], B.Wall):
            raise InputError(f"boundaries.{name}_lo", bnd[f"{name}_lo"], "axis (r = 0)")
        bcs.append(tuple(pair))
    for key in FACES:
        if bnd[key] and key.split("_")[0] not in names:
            raise InputError(f"boundaries.{key}", bnd[key], f"faces of axes {', '.join(names)}")
    # Sensors.
    sens_names = tuple(case["sensors"])
    pos = []
    for s in sens_names:
        p = case["sensors"][s]
        if not isinstance(p, list | tuple) or len(p) != nd:
            raise InputError(f"sensors.{s}", p, f"a position with {nd} coordinates (m)")
        for a in range(nd):
            if not (nodes[a][0] <= float(p[a]) <= nodes[a][-1]):
                raise InputError(
                    f"sensors.{s}",
                    p,
                    f"inside the domain: {names[a]} in [{nodes[a][0]:.6g}, {nodes[a][-1]:.6g}] m",
                )
        pos.append([float(x) for x in p])
    background = _state_of("initial", case["initial"], names_m, nd)
    regions = []
    for i, reg in enumerate(case["regions"]):
        f = f"regions[{i}]"
        regions.append((_shape_of(f, reg, geom, nd), _state_of(f, reg, names_m, nd)))
    if dtype is None:
        return None
    # -- construction ----------------------------------------------------------------
    dt = jnp.dtype(dtype)
    grid = Grid(tuple(jnp.asarray(x, dt) for x in nodes), geom)
    model = FluidModel(materials, names_m, nd, kapila=bool(num["kapila"]))
    rec = MUSCL(LIMITERS[num["limiter"]]()) if num["reconstruction"] == "muscl" else FirstOrder()
    solver = FluidSolver(
        model,
        grid,
        tuple(bcs),
        reconstruction=rec,
        riemann=RIEMANN_SOLVERS[num["riemann"]](),
        stepper=STEPPERS[num["stepper"]](),
        cfl=cfl,
        dt_fixed=None if dt_fixed == 0 else jnp.asarray(dt_fixed, dt),
    )
    U0 = initial_state(model, grid, background, regions, amin)
    sensors = Sensors(jnp.asarray(np.reshape(pos, (len(pos), nd)), dt), sens_names)
    opts = {
        "t_end": t_end,
        "snapshots": nsnap,
        "block_steps": bsteps,
        "max_steps": int(run["max_steps"]),
    }
    return solver, U0, sensors, opts


def initial_state(model, grid, background, regions, alpha_min):
    """Conservative initial state from a background state and regions filled in order.

    Each region's cut-cell fraction `f` mixes its state in: volume fractions and pressure and
    velocity linearly in `f`, phase densities by mass. Trace amounts `alpha_min` of absent
    materials (at their region or reference density) keep every phase present, as the
    diffuse-interface model needs.
    """
    nm, nd = model.nm, model.nd
    shape = grid.shape
    names = model.names
    mat, rho, p, vel = background
    k0 = names.index(mat)
    alpha = jnp.zeros((nm,) + shape).at[k0].set(1.0)
    rhok = jnp.stack([jnp.full(shape, m.rho_ref) for m in model.materials]).at[k0].set(rho)
    pres = jnp.full(shape, p)
    u = jnp.stack([jnp.full(shape, v) for v in vel]) if nd else jnp.zeros((0,) + shape)
    for shp, (mat, rho, p, vel) in regions:
        f = volume_fraction(grid, shp)
        k = names.index(mat)
        onehot = jnp.zeros((nm,) + (1,) * len(shape)).at[k].set(1.0)
        a_new = alpha * (1 - f) + f * onehot
        mass_k = alpha[k] * (1 - f) * rhok[k] + f * rho
        rhok = rhok.at[k].set(jnp.where(a_new[k] > 0, mass_k / jnp.maximum(a_new[k], 1e-300), rho))
        alpha = a_new
        pres = pres * (1 - f) + f * p
        u = u * (1 - f) + f * jnp.asarray(vel).reshape((nd,) + (1,) * len(shape))
    alpha = jnp.maximum(alpha, alpha_min)
    alpha = alpha / jnp.sum(alpha, axis=0, keepdims=True)
    q = jnp.concatenate([rhok, u, pres[None], alpha[: nm - 1]], axis=0)
    return model.prim_to_cons(q)


# -- running ------------------------------------------------------------------------------
def run(case, *, dtype="float32", progress=False) -> RunOutput:
    """Run a fluid case with the host driver (:func:`jaximplode.integrate.drive`). The
    status says why a run stopped short of ``run.t_end``: ``unphysical``, ``max-steps``,
    ``stalled`` (a time step that no longer advances the time) or ``interrupted``."""
    from ..integrate import FluidSystem, drive
    from ..simulate import diagnose, diagnose_stall

    solver, U0, sensors, opts = build(case, dtype)
    state0 = solver.init(U0)
    t_end = opts["t_end"]
    snaps = [t_end * (i + 1) / opts["snapshots"] for i in range(opts["snapshots"])]
    try:
        res = drive(
            FluidSystem(solver, sensors),
            state0,
            t1=t_end,
            ts=snaps,
            block_steps=opts["block_steps"],
            max_steps=opts["max_steps"],
            progress=progress,
            desc="fluid",
        )
    except KeyboardInterrupt as exc:
        res = exc.args[0]
        hist = {k: v[1:] for k, v in res.history.items()}
        out = to_output(solver, sensors, state0, hist, res.snapshots, "interrupted", None)
        raise KeyboardInterrupt(out) from None
    diagnosis = None
    if res.result == R.STALLED:
        diagnosis = diagnose_stall(solver, res.state)
    elif int(res.state.result) != R.OK:
        diagnosis = diagnose(solver, res.state)
    elif res.result != R.OK:
        diagnosis = res.message
    hist = {k: v[1:] for k, v in res.history.items()}  # to_output adds the initial record
    return to_output(solver, sensors, state0, hist, res.snapshots, res.status, diagnosis)


def to_output(solver, sensors, state0, hist, snapshots, status, diagnosis) -> RunOutput:
    from ..fluid.diagnostics import reductions

    m, g = solver.model, solver.grid
    r0 = jax.tree_util.tree_map(np.asarray, reductions(solver, state0.U, sensors))
    r0["t"] = np.asarray(state0.t)
    hist = hist or {k: v[None][:0] for k, v in r0.items()}
    H = {k: np.concatenate([np.asarray(r0[k])[None], hist[k]]) for k in r0}
    time = H["t"]
    sens = {
        n: (tuple(float(x) for x in np.asarray(sensors.positions[i])), H["sensors"][:, i])
        for i, n in enumerate(sensors.names)
    }
    totals = {f"mass_{n}": H["mass"][:, k] for k, n in enumerate(m.names)}
    axes = g.axis_names
    for a in range(m.nd):
        totals[f"momentum_{axes[a]}"] = H["momentum"][:, a]
    totals["energy"] = H["energy"]
    for k, n in enumerate(m.names):
        totals[f"volume_{n}"] = H["volume"][:, k]
    fields = {}
    if snapshots:
        ts = np.array([t for t, _ in snapshots])
        Q = np.stack([q for _, q in snapshots])
        nm, nd = m.nm, m.nd
        rho_k = Q[:, :nm]
        if nm > 1:
            last = 1.0 - np.sum(Q[:, m.i_alpha :], axis=1, keepdims=True)
            alpha = np.concatenate([Q[:, m.i_alpha :], last], axis=1)
        else:
            alpha = np.ones_like(rho_k)
        fields = {
            "time": ts,
            "coords": {axes[a]: np.asarray(g.centres(a)) for a in range(g.ndim)},
            "density": np.sum(alpha * rho_k, axis=1),
            "pressure": Q[:, m.i_E],
            "velocity": np.moveaxis(Q[:, m.i_mom : m.i_mom + nd], 1, -1),
            "volume_fraction": {n: alpha[:, k] for k, n in enumerate(m.names)},
        }
    summary = {
        "peak_fluid_speed": float(np.max(H["max_speed"])),
        "final_time": float(time[-1]),
        "steps": int(len(time) - 1),
    }
    for i, n in enumerate(sensors.names):
        p = H["sensors"][:, i]
        j = int(np.argmax(p))
        summary[f"peak_pressure_{n}"] = float(p[j])
        summary[f"peak_time_{n}"] = float(time[j])
        summary[f"min_pressure_{n}"] = float(np.min(p))
    for k, n in enumerate(m.names):
        m0 = float(H["mass"][0, k])
        summary[f"mass_change_{n}"] = float((H["mass"][-1, k] - m0) / m0) if m0 else 0.0
    return RunOutput(
        status=status,
        time=time,
        sensors=sens,
        energy={"fluid_kinetic": H["fluid_kinetic"]},
        totals=totals,
        fields=fields,
        summary=summary,
        diagnosis=diagnosis,
    )


FLUID = register_kind(
    CaseKind(
        name="fluid",
        defaults=FLUID_DEFAULTS,
        run=run,
        validate=validate,
        open_keys=("materials", "sensors", "regions"),
    )
)
