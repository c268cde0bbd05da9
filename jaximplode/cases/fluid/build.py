"""The fluid case's build: its solver, initial state, sensors and run options from a case
dict (host side; checks on host values before anything is compiled)."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ...errors import InputError
from ...fluid import boundary as B
from ...fluid.diagnostics import Sensors
from ...fluid.fill import Box, ClosedCurve, Cylinder, HalfSpace, Sphere, volume_fraction
from ...fluid.model import FluidModel
from ...fluid.reconstruction import MUSCL, FirstOrder
from ...fluid.solver import FluidSolver
from ...grid import Grid, progressive_nodes
from .axes import grid_axes, scaled_cells
from .defaults import (
    BCS,
    FACES,
    LIMITERS,
    REGION_COMMON,
    REGION_KEYS,
    RIEMANN_SOLVERS,
    STEPPERS,
)
from .materials import build_material
from .number import checked_number


def _state_of(field, tab, materials, nd):
    mat = tab.get("material", "")
    if mat not in materials:
        raise InputError(f"{field}.material", mat, f"one of {', '.join(materials) or '(none)'}")
    rho = checked_number(f"{field}.density", tab.get("density", 0.0), 0, accepted="> 0 (kg/m^3)")
    p = checked_number(f"{field}.pressure", tab.get("pressure", 0.0), accepted="a pressure (Pa)")
    vel = list(tab.get("velocity", []) or [0.0] * nd)
    if len(vel) != nd:
        raise InputError(f"{field}.velocity", vel, f"{nd} components (m/s)")
    return mat, rho, p, [float(v) for v in vel]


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
        r = checked_number(f"{field}.radius", reg.get("radius"), 0, accepted="> 0 (m)")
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
        return HalfSpace(n, checked_number(f"{field}.offset", reg.get("offset"), accepted="(m)"))
    nodes = np.asarray(reg.get("nodes"), float)
    if nd != 2 or nodes.ndim != 2 or nodes.shape[1] != 2 or nodes.shape[0] < 3:
        raise InputError(f"{field}.nodes", reg.get("nodes"), "at least 3 (x, y) nodes in 2D")
    return ClosedCurve(nodes)


def build(case, dtype="float32"):
    """Build ``(solver, U0, sensors, run options)`` from a case dict. Validation happens
    here, on host values, before anything is compiled. ``dtype=None`` only validates."""
    geom, names = grid_axes(case)
    nd = len(names)
    cells = scaled_cells(case, names)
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
    cfl = checked_number("numerics.cfl", num["cfl"], 0, 1, accepted="a Courant number in (0, 1]")
    if num["reconstruction"] not in ("muscl", "first-order"):
        raise InputError("numerics.reconstruction", num["reconstruction"], "muscl, first-order")
    if num["limiter"] not in LIMITERS:
        raise InputError("numerics.limiter", num["limiter"], ", ".join(LIMITERS))
    if num["riemann"] not in RIEMANN_SOLVERS:
        raise InputError("numerics.riemann", num["riemann"], ", ".join(RIEMANN_SOLVERS))
    if num["stepper"] not in STEPPERS:
        raise InputError("numerics.stepper", num["stepper"], ", ".join(STEPPERS))
    amin = checked_number("numerics.alpha_min", num["alpha_min"], 0, 0.1, accepted="in (0, 0.1]")
    dt_fixed = checked_number(
        "numerics.dt", num["dt"], 0, lo_open=False, accepted=">= 0 s (0 = CFL)"
    )
    bsteps = int(num["block_steps"])
    if bsteps < 1:
        raise InputError("numerics.block_steps", bsteps, ">= 1")
    run = case["run"]
    t_end = checked_number("run.t_end", run["t_end"], 0, accepted="> 0 (s)")
    nsnap = int(run["snapshots"])
    if nsnap < 0:
        raise InputError("run.snapshots", nsnap, ">= 0")
    # Boundaries.
    bnd = case["boundaries"]
    far = checked_number("boundaries.far_pressure", bnd["far_pressure"], accepted="a pressure (Pa)")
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
