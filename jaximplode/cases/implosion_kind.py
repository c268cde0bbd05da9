"""The ``implosion`` case kind: a sealed tube collapsing in water, free-field or inside a tube
closed at one end (the CASES.md experiment and parametric study). Host side only.

**Sequence of a run.**

1. *(optional)* calibration: ``calibration.target_collapse_pressure > 0`` fits the wall
   thickness (secant steps on ln p_c vs ln t, see :func:`calibrate`) so that the
   structure-only predictor collapses at that pressure.
2. The collapse-pressure predictor (``solver.method``: by default the static path following
   of :func:`jaximplode.shell.predict_collapse_static`, the same as ``jaximplode collapse``)
   loads the tube quasi-statically and returns its collapse pressure ``p_c`` (the first
   loss of stability under pressure control) and the equilibrium there: the collapse
   pressure comes out of the shell's physics, never out of the case file.
3. The coupled dynamic run starts from that equilibrium, in water at rest at the hydrostatic
   pressure ``p_c`` (absolute); the loading boundary then raises the pressure by
   ``loading.trigger_overpressure`` (fraction) over ``loading.trigger_time`` (s), the slow
   pressurisation of the experiment compressed into a trigger, and the tube collapses.
   Hydrostatic gravity is neglected (a 1.27 m water column is 12 kPa, 0.3 % of 3.6 MPa).

**Set-ups.** ``semi-confined``: the fluid fills the confinement tube (inner radius =
``setup.confinement_inner_diameter / 2``, rigid closed base at z = 0; its wall rigid, or
with ``setup.confinement_wall = "elastic"`` a thick elastic tube of
``setup.confinement_{thickness, E, nu, rho}``, by default the experiment's Al 6061-T6 of
25.4 mm, :mod:`jaximplode.coupling.confinement`) and its
open top at ``z = setup.confinement_length`` is a reservoir held at the loading pressure
(``setup.open_end = "reservoir"``, pressure-release reflection) or a non-reflecting face
(``"nonreflecting"``). ``setup.end_correction`` (m, default 0) moves that face out by the
open end's acoustic end correction, the low-frequency inertia of the water just outside the
mouth (Levine & Schwinger 1948: 0.6133 a for an unflanged thin-walled pipe of radius a; an
infinite flange gives 0.8216 a): the pipe is extended by it, with the confinement's wall.
``free-field``: a cylinder of water of radius ``setup.domain_radius`` and length
``2 setup.domain_half_length`` around the tube, non-reflecting on all outer faces, through
which the loading pressure is applied.

**Grid.** Axisymmetric ``(r, z)``: uniform cells of ``grid.cell_size`` (m) around the tube
and along the confinement up to ``grid.refined_length`` beyond the tube, then growing by
``grid.ratio`` per cell; the end caps lie on cell faces.

Units SI. The shell sections (``tube``, ``material``, ``imperfections``, ``ends``, ``mesh``,
``load``, ``solver``) are those of the ``shell`` kind (see
:mod:`jaximplode.cases.shell_cases`); ``solver`` sets the predictor.
"""

from __future__ import annotations

import copy
import math
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import results as RC
from ..errors import InputError, UnphysicalError
from ..output import RunOutput
from ..shell.enclosure import air_mass_change, wall_crossings
from . import shell_cases as SC
from .fluid_kind import EOS_PARAMS, build_material
from .registry import CaseKind, register_kind

__all__ = ["IMPLOSION_DEFAULTS", "validate", "run", "predict", "calibrate", "build_coupled"]

IMPLOSION_DEFAULTS: dict = {
    **copy.deepcopy({k: v for k, v in SC.SHELL_DEFAULTS.items() if k != "kind"}),
    "kind": "implosion",
    "water": {"eos": "mie-gruneisen", **EOS_PARAMS["mie-gruneisen"], "cutoff": 0.0},
    "setup": {
        "kind": "semi-confined",
        "confinement_inner_diameter": 0.178,
        "confinement_length": 1.27,
        "mid_height": 0.305,
        "open_end": "reservoir",
        "end_correction": 0.0,
        "confinement_wall": "rigid",
        "confinement_thickness": 0.0254,
        "confinement_E": 68.9e9,
        "confinement_nu": 0.33,
        "confinement_rho": 2700.0,
        "domain_radius": 0.3,
        "domain_half_length": 0.45,
    },
    "grid": {"cell_size": 0.0, "cells_across": 10, "refined_length": 0.1, "ratio": 1.02},
    "loading": {"trigger_overpressure": 0.02, "trigger_time": 1.0e-4},
    "coupling": {
        "added_mass": True,
        "phi_mix": 0.5,
        "shell_substeps": 0,
        "shell_safety": 0.8,
        "fluid": "axisymmetric",
        "sectors": 16,
        "cap_load": "columns",
    },
    "numerics": {
        "cfl": 0.5,
        "reconstruction": "muscl",
        "limiter": "van-leer",
        "riemann": "auto",
        "block_steps": 200,
    },
    "run": {"t_end": 0.006, "snapshots": 6, "deflection": 0.1, "max_steps": 2_000_000},
    "calibration": {
        "target_collapse_pressure": 0.0,
        "tolerance": 0.002,
        "max_iterations": 8,
        "slope_step": 0.02,
    },
    "sensors": {},
}
IMPLOSION_DEFAULTS["solver"] = dict(IMPLOSION_DEFAULTS["solver"], contact=False)
IMPLOSION_DEFAULTS["shell_contact"] = {"enabled": True, "stiffness": 1.0, "rows": False}


# -- geometry ------------------------------------------------------------------------------
def _shell_geometry(case):
    R, t, L = SC._geometry(case)
    return R, t, L, R + t / 2.0


def cell_size(case):
    """The fluid cell size (m): ``grid.cell_size``, or if 0 the tube's outer diameter over
    ``grid.cells_across``."""
    h = float(case["grid"]["cell_size"])
    if h > 0:
        return h
    D = float(case["tube"]["outer_diameter"])
    return D / float(case["grid"]["cells_across"])


def _segments(lengths, h):
    return [max(1, int(round(seg / h))) for seg in lengths]


def fluid_nodes(case):
    """Host-side node coordinates ``(r_nodes, z_nodes, z_a, z_b)`` (m) of the fluid grid;
    the caps are at ``z_a``, ``z_b``. Concrete even when called under a trace (a design
    gradient through :func:`build_coupled`)."""
    with jax.ensure_compile_time_eval():
        return _fluid_nodes(case)


def _fluid_nodes(case):
    from ..grid import progressive_nodes

    st, g = case["setup"], case["grid"]
    R, t, L, Ro = _shell_geometry(case)
    h = cell_size(case)
    ratio = float(g["ratio"])
    if st["kind"] == "semi-confined":
        Rc = 0.5 * float(st["confinement_inner_diameter"])
        zmid = float(st["mid_height"])
        za, zb = zmid - L / 2, zmid + L / 2
        top = float(st["confinement_length"]) + float(st.get("end_correction", 0.0))
        rn = np.asarray(progressive_nodes([0.0, Rc], [max(1, int(round(Rc / h)))], [1.0]))
        zr = min(zb + float(g["refined_length"]), top)
        pts, cells, rts = [0.0, za, zb, zr], _segments([za, L, zr - zb], h), [1.0, 1.0, 1.0]
        if top > zr + 1e-12:
            n = _graded_cells(top - zr, h, ratio)
            pts.append(top)
            cells.append(n)
            rts.append(ratio)
        zn = np.asarray(progressive_nodes(pts, cells, rts, field="grid.z"))
        return rn, zn, za, zb
    Rd, H = float(st["domain_radius"]), float(st["domain_half_length"])
    za, zb = -L / 2, L / 2
    r1 = min(Rd, Ro + float(g["refined_length"]))
    rp, rc, rr = [0.0, r1], [max(1, int(round(r1 / h)))], [1.0]
    if Rd > r1 + 1e-12:
        rp.append(Rd)
        rc.append(_graded_cells(Rd - r1, h, ratio))
        rr.append(ratio)
    rn = np.asarray(progressive_nodes(rp, rc, rr, field="grid.r"))
    z1 = min(H, zb + float(g["refined_length"]))
    zp = [-z1, za, zb, z1]
    zc = _segments([z1 - zb, L, z1 - zb], h)
    zr_ = [1.0, 1.0, 1.0]
    if H > z1 + 1e-12:
        n = _graded_cells(H - z1, h, ratio)
        zp = [-H] + zp + [H]
        zc = [n] + zc + [n]
        zr_ = [1.0 / ratio] + zr_ + [ratio]
    zn = np.asarray(progressive_nodes(zp, zc, zr_, field="grid.z"))
    return rn, zn, za, zb


def _graded_cells(length, h, ratio):
    if abs(ratio - 1.0) < 1e-9:
        return max(1, int(round(length / h)))
    return max(1, int(round(math.log(1.0 + length * (ratio - 1.0) / h) / math.log(ratio))))


def default_sensors(case):
    st = case["setup"]
    if st["kind"] == "semi-confined":
        Rc = 0.5 * float(st["confinement_inner_diameter"])
        return {"sensor2": [Rc, float(st["mid_height"])]}
    return {"sensor2": [0.089, 0.0]}


def sensor_table(case):
    return dict(case["sensors"]) if case["sensors"] else default_sensors(case)


# -- validation ---------------------------------------------------------------------------
def _check_counts(case, h):
    """Step and snapshot counts, the remaining coupling numbers, and the fluid grid's size
    (bounded before its nodes are built: uniform cells of `h` (m) bound each axis)."""
    from ..checks import MAX_AXIS_CELLS, MAX_CELLS, integer, number

    r, num, cp = case["run"], case["numerics"], case["coupling"]
    integer("run.max_steps", r["max_steps"], 1)
    integer("run.snapshots", r["snapshots"], 0)
    number("run.deflection", r["deflection"], 0.0, 1.0, hi_open=True, accepted="in (0, 1)")
    integer("numerics.block_steps", num["block_steps"], 1)
    from .fluid_kind import LIMITERS

    if num["reconstruction"] not in ("muscl", "first-order"):
        raise InputError("numerics.reconstruction", num["reconstruction"], "muscl, first-order")
    if num["limiter"] not in LIMITERS:
        raise InputError("numerics.limiter", num["limiter"], ", ".join(LIMITERS))
    integer(
        "coupling.shell_substeps", cp["shell_substeps"], 0, accepted="an integer >= 0 (0: auto)"
    )
    number("coupling.shell_safety", cp["shell_safety"], 0.0, 1.0, accepted="in (0, 1]")
    number("shell_contact.stiffness", case["shell_contact"]["stiffness"], 0.0, accepted="> 0")
    refined = number("grid.refined_length", case["grid"]["refined_length"], 0.0, accepted="> 0 m")
    if refined < h:
        raise InputError("grid.refined_length", refined, f">= the cell size, {h:.4g} m")
    st = case["setup"]
    number("setup.confinement_length", st["confinement_length"], 0.0, accepted="> 0 m")
    if st["kind"] == "semi-confined":
        extent = {
            "r": (
                0.5 * float(st["confinement_inner_diameter"]),
                "setup.confinement_inner_diameter",
            ),
            "z": (
                float(st["confinement_length"]) + float(st["end_correction"]),
                "setup.confinement_length",
            ),
        }
    else:
        extent = {
            "r": (float(st["domain_radius"]), "setup.domain_radius"),
            "z": (2.0 * float(st["domain_half_length"]), "setup.domain_half_length"),
        }
    total = int(cp["sectors"]) if cp["fluid"] == "3d" else 1
    for axis, (length, field) in extent.items():
        n = math.ceil(length / h)
        if n > MAX_AXIS_CELLS:
            raise InputError(
                "grid.cell_size",
                h,
                f"at least {length / MAX_AXIS_CELLS:.3g} m: {field} would need {n} cells along "
                f"{axis} (at most {MAX_AXIS_CELLS})",
            )
        total *= n
    if total > MAX_CELLS:
        raise InputError("grid.cell_size", h, f"a grid of at most {MAX_CELLS} cells ({total})")


def validate(case):
    """Shell checks (as ``jaximplode collapse``) plus the fluid set-up; raises
    :class:`InputError` naming the field, before any compile."""
    SC.validate(case)
    build_material("water", case["water"], field="water")
    st = case["setup"]
    if st["kind"] not in ("semi-confined", "free-field"):
        raise InputError("setup.kind", st["kind"], '"semi-confined" or "free-field"')
    if st["open_end"] not in ("reservoir", "nonreflecting"):
        raise InputError("setup.open_end", st["open_end"], '"reservoir" or "nonreflecting"')
    dl = float(st["end_correction"])
    if not (math.isfinite(dl) and 0.0 <= dl <= float(st["confinement_length"])):
        raise InputError(
            "setup.end_correction", st["end_correction"], "0 to setup.confinement_length m"
        )
    if st["confinement_wall"] not in ("rigid", "elastic"):
        raise InputError("setup.confinement_wall", st["confinement_wall"], '"rigid" or "elastic"')
    if st["kind"] == "semi-confined" and st["confinement_wall"] == "elastic":
        _confinement(case)
    R, t, L, Ro = _shell_geometry(case)
    if float(case["grid"]["cell_size"]) < 0:
        raise InputError("grid.cell_size", case["grid"]["cell_size"], "> 0 m, or 0 for auto")
    if not float(case["grid"]["cells_across"]) > 0:
        raise InputError("grid.cells_across", case["grid"]["cells_across"], "> 0")
    h = cell_size(case)
    if 2 * Ro / h < 8:
        raise InputError(
            "grid.cell_size", h, f"<= {2 * Ro / 8:.4g} m (8 cells across the tube's diameter)"
        )
    if not float(case["grid"]["ratio"]) >= 1.0:
        raise InputError("grid.ratio", case["grid"]["ratio"], ">= 1 (growth per cell)")
    if st["kind"] == "semi-confined":
        Rc = 0.5 * float(st["confinement_inner_diameter"])
        if not Rc > 0:
            raise InputError("setup.confinement_inner_diameter", 2 * Rc, "> 0 m")
        if Ro + 2 * h > Rc:
            raise InputError(
                "setup.confinement_inner_diameter",
                2 * Rc,
                f"> {2 * (Ro + 2 * h):.4g} m: the tube (outer radius {Ro:.4g} m) must clear the "
                "confinement wall by two cells",
            )
        zmid, top = float(st["mid_height"]), float(st["confinement_length"])
        if zmid - L / 2 < 2 * h or zmid + L / 2 > top - 2 * h:
            raise InputError(
                "setup.mid_height",
                zmid,
                f"in [{L / 2 + 2 * h:.4g}, {top - L / 2 - 2 * h:.4g}] m: the tube must lie "
                "inside the confinement, two cells from its ends",
            )
    else:
        Rd, H = float(st["domain_radius"]), float(st["domain_half_length"])
        if Rd < Ro + 4 * h:
            raise InputError("setup.domain_radius", Rd, f">= {Ro + 4 * h:.4g} m (the tube inside)")
        if H < L / 2 + 4 * h:
            raise InputError(
                "setup.domain_half_length", H, f">= {L / 2 + 4 * h:.4g} m (the tube inside)"
            )
    ld = case["loading"]
    if not float(ld["trigger_overpressure"]) >= 0:
        raise InputError("loading.trigger_overpressure", ld["trigger_overpressure"], ">= 0")
    if not float(ld["trigger_time"]) > 0:
        raise InputError("loading.trigger_time", ld["trigger_time"], "> 0 s")
    cfl = float(case["numerics"]["cfl"])
    if not 0 < cfl <= 1:
        raise InputError("numerics.cfl", cfl, "a Courant number in (0, 1]")
    from .fluid_kind import RIEMANN_SOLVERS

    if case["numerics"]["riemann"] not in ("auto", *RIEMANN_SOLVERS):
        accepted = ", ".join(("auto", *RIEMANN_SOLVERS))
        raise InputError("numerics.riemann", case["numerics"]["riemann"], accepted)
    if not float(case["run"]["t_end"]) > 0:
        raise InputError("run.t_end", case["run"]["t_end"], "> 0 s")
    cal = case["calibration"]
    if not float(cal["target_collapse_pressure"]) >= 0:
        raise InputError(
            "calibration.target_collapse_pressure", cal["target_collapse_pressure"], ">= 0 Pa"
        )
    if not 0 < float(cal["slope_step"]) <= 0.2:
        raise InputError("calibration.slope_step", cal["slope_step"], "in (0, 0.2]")
    if not float(cal["tolerance"]) > 0:
        raise InputError("calibration.tolerance", cal["tolerance"], "> 0 (relative)")
    mi = cal["max_iterations"]
    if isinstance(mi, bool) or not isinstance(mi, int) or mi < 1:
        raise InputError("calibration.max_iterations", mi, "an integer >= 1")
    pm = float(case["coupling"]["phi_mix"])
    if not 0 < pm <= 1:
        raise InputError("coupling.phi_mix", pm, "in (0, 1]")
    mode = case["coupling"]["fluid"]
    if mode not in ("axisymmetric", "3d"):
        raise InputError("coupling.fluid", mode, '"axisymmetric" (mode (b)) or "3d" (mode (a))')
    cl = case["coupling"]["cap_load"]
    if cl not in ("columns", "fan"):
        raise InputError(
            "coupling.cap_load", cl, '"columns" (full end load, seen by the fluid) or "fan"'
        )
    ns = case["coupling"]["sectors"]
    if isinstance(ns, bool) or not isinstance(ns, int) or not 4 <= ns <= 512:
        raise InputError("coupling.sectors", ns, "an integer in [4, 512]")
    if mode == "3d" and st["kind"] == "semi-confined" and st["confinement_wall"] == "elastic":
        raise InputError("setup.confinement_wall", "elastic", '"rigid" with coupling.fluid = "3d"')
    _check_counts(case, h)
    rn, zn, za, zb = fluid_nodes(case)
    for name, pos in sensor_table(case).items():
        f = f"sensors.{name}"
        if not (
            isinstance(pos, (list, tuple))
            and len(pos) == 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in pos)
        ):
            raise InputError(f, pos, "a position [r, z] (m)")
        r, z = float(pos[0]), float(pos[1])
        tol = 1e-6 * float(rn[-1])
        if not (-tol <= r <= rn[-1] + tol and zn[0] - tol <= z <= zn[-1] + tol):
            raise InputError(
                f,
                pos,
                f"inside the water: r in [0, {rn[-1]:.4g}], z in [{zn[0]:.4g}, {zn[-1]:.4g}]",
            )
        if za <= z <= zb and r < Ro:
            raise InputError(
                f, pos, f"outside the tube (r >= {Ro:.4g} m for z in [{za:.4g}, {zb:.4g}])"
            )


# -- the predictor and the calibration ------------------------------------------------------
def _x64(case):
    return jax.enable_x64(True) if case["solver"]["dtype"] == "float64" else SC._nullcontext()


def _ramp(case):
    return SC.ramp_options(case)


def predict(case, *, method=None):
    """The structure-only collapse prediction of the case's tube: a
    :class:`~jaximplode.shell.CollapseResult` (positions in the shell's own frame).

    `method` (default ``solver.method``): ``static``, the volume-controlled path following
    of :func:`~jaximplode.shell.predict_collapse_static` stopped at the first loss of
    stability (the coupled run then does the collapse, so no dynamic continuation), the same
    collapse pressure as ``jaximplode collapse``; or ``dynamic``, the relaxation ramp of
    :func:`~jaximplode.shell.predict_collapse` (a fixed number of steps, which the
    design-gradient path differentiates)."""
    from ..shell.collapse import predict_collapse
    from ..shell.static import StaticSettings, predict_collapse_static

    method = method or case["solver"].get("method", "static")
    with _x64(case):
        model = SC.build_model(case, contact=False)
        if method == "static":
            return predict_collapse_static(
                model,
                linear=False,
                ramp=_ramp(case),
                settings=StaticSettings(continue_dynamic=False),
            )
        return predict_collapse(
            model, ramp=_ramp(case), max_ramps=case["solver"]["max_ramps"], linear=False
        )


def calibrate(case, *, log=None):
    """Fit ``tube.thickness`` (outer diameter kept) so that the predictor collapses at
    ``calibration.target_collapse_pressure`` (Pa, overpressure): secant steps on
    ``ln p_c(ln t)``, started from the one-sided slope of two predictor runs
    ``calibration.slope_step`` (relative thickness step) apart. A secant and not the
    predictor's own derivative because the specimen's collapse is a loss of stability
    located by bisection, where the static path has no smooth maximum to differentiate.
    Returns ``(thickness (m), list of (thickness, p_c, d ln p_c / d ln t))``."""
    cal = case["calibration"]
    target = float(cal["target_collapse_pressure"])
    tol = float(cal["tolerance"])
    c = copy.deepcopy(case)
    hist = []

    def p_of(t):
        c["tube"]["thickness"] = t
        return float(predict(c).collapse_pressure)

    t = float(case["tube"]["thickness"])
    p = p_of(t)
    slope = None
    for _ in range(int(cal["max_iterations"])):
        if slope is None:
            t2 = t * (1.0 + float(cal["slope_step"]))
            slope = math.log(p_of(t2) / p) / math.log(t2 / t)
        hist.append((t, p, slope))
        if log:
            log(
                f"calibration: t = {t * 1e3:.5f} mm -> p_c = {p / 1e6:.4f} MPa "
                f"(d ln p / d ln t = {slope:.3f})"
            )
        if abs(p / target - 1.0) < tol:
            return t, hist
        if not slope > 0.5:
            raise UnphysicalError(
                f"calibration: d ln p_c / d ln t = {slope:.3g} at t = {t} m is not above 0.5; "
                "the collapse pressure does not respond to the thickness"
            )
        t_new = t * (target / p) ** (1.0 / slope)
        p_new = p_of(t_new)
        slope = math.log(p_new / p) / math.log(t_new / t)
        t, p = t_new, p_new
    hist.append((t, p, slope))
    if abs(p / target - 1.0) >= tol and log:
        log(f"calibration: not converged in {cal['max_iterations']} steps, p_c = {p / 1e6:.4f} MPa")
    return t, hist


# -- the coupled model ---------------------------------------------------------------------
def _dtype(name):
    return jnp.float64 if name == "float64" else jnp.float32


def riemann_solver(case):
    """The fluid's Riemann solver of `case` (``numerics.riemann``): a name of
    :data:`~jaximplode.cases.fluid_kind.RIEMANN_SOLVERS` (``"hllc"``, ``"jump-scaled"``:
    :class:`~jaximplode.fluid.riemann.JumpScaledHLLC`, HLLC without the velocity-jump
    dissipation where the jump is not acoustic), or ``"auto"``: HLLC in mode (b), the
    validated path, and the jump-scaled solver in mode (a), whose lobes the fluid carries
    (README, "Mode (a)")."""
    from .fluid_kind import RIEMANN_SOLVERS

    name = case["numerics"]["riemann"]
    if name == "auto":
        name = "jump-scaled" if case["coupling"]["fluid"] == "3d" else "hllc"
    return RIEMANN_SOLVERS[name]()


def build_coupled(
    case, dtype, shell_x0, shell_hist0, p_hold, *, thickness=None, E=None, ovality=None
):
    """``(CoupledSolver, CoupledState, Sensors)`` of a validated case: the shell starts at
    `shell_x0` / `shell_hist0` (its own frame, e.g. the predictor's pre-collapse
    equilibrium), the water at rest at `p_hold` (Pa, absolute). `thickness`, `E`,
    `ovality` may be traced (design gradients).

    The case is loaded as :class:`~jaximplode.params.Params` and a
    :class:`~jaximplode.discretisation.Discretisation` and built by
    :func:`jaximplode.builders.coupled_solver`. A concrete float32 build takes its shell's
    reference metrics and its split start from the float64 build
    (:func:`_float32_reference`)."""
    from ..builders import coupled_solver
    from ..discretisation import Discretisation
    from ..params import Params

    params = with_design(Params.from_case(case), thickness=thickness, E=E, ovality=ovality)
    disc = Discretisation.from_case(case, dtype)
    concrete = all(
        v is None or not isinstance(v, jax.core.Tracer) for v in (shell_x0, thickness, E, ovality)
    )
    reference = None
    if _dtype(dtype) == jnp.float32 and concrete:
        c = copy.deepcopy(case)
        c["solver"]["dtype"] = dtype
        design = {"thickness": thickness, "E": E, "ovality": ovality}
        contact = bool(case["shell_contact"]["enabled"])

        def reference(shell, za):
            return _float32_reference(c, shell, shell_x0, za, contact, design)

    return coupled_solver(
        params, disc, shell_x0, shell_hist0, p_hold, nodes=fluid_nodes(case), reference=reference
    )


def with_design(params, *, thickness=None, E=None, ovality=None):
    """`params` with the given wall thickness (m; the outer diameter kept), Young's modulus
    (Pa) and ovality (-) in place of its own (None keeps a leaf)."""
    for get, v in (
        (lambda p: p.tube.thickness, thickness),
        (lambda p: p.material.E, E),
        (lambda p: p.imperfections.ovality, ovality),
    ):
        if v is not None:
            params = eqx.tree_at(get, params, v)
    return params


def _float32_reference(case, shell, shell_x0, za, contact, design):
    """A float32 shell in the fluid's frame whose reference metrics are those of the exact
    (float64) reference, and its start split into rounded positions and their low-order
    part ``(shell, x0, x_lo)`` (m). Shifting the float32 reference by ``z_a`` (it keeps
    the metrics of the unshifted one) and rounding the start moved each node's displacement
    by up to a rounding unit (3e-8 m at z = 0.45 m): a membrane-strain error of 7.6e-6
    (0.9 % of the largest strain of the specimen's start, measured; 3.7e-6 on the CI mesh,
    tests/coupling/test_float32.py) against the float64 run's equilibrium. The float64
    build is done once per run, on the host. `design`: the thickness, E and ovality
    overrides of the build."""
    import equinox as eqx

    c = copy.deepcopy(case)
    c["solver"]["dtype"] = "float64"
    with jax.enable_x64(True):
        d64 = {k: None if v is None else np.asarray(v, np.float64) for k, v in design.items()}
        s64 = SC.build_model(
            c,
            contact=contact,
            contact_stiffness=float(case["shell_contact"]["stiffness"]),
            **d64,
        )
        metrics = [np.asarray(getattr(s64, f), np.float64) for f in _METRICS]
        X64 = np.asarray(s64.X, np.float64)
    shift = np.asarray([0.0, 0.0, float(za)])
    x_true = np.asarray(shell_x0, np.float64) + shift
    x_hi = x_true.astype(np.float32)
    x_lo = (x_true - x_hi.astype(np.float64)).astype(np.float32)
    shell = eqx.tree_at(
        lambda m: (m.X,) + tuple(getattr(m, f) for f in _METRICS),
        shell,
        (jnp.asarray((X64 + shift).astype(np.float32)),)
        + tuple(jnp.asarray(a.astype(np.float32)) for a in metrics),
    )
    return shell, jnp.asarray(x_hi), jnp.asarray(x_lo)


_METRICS = ("A_corner", "A_node", "B_node")


def _confinement(case, dtype=None):
    """The elastic confinement of a semi-confined case (None if its wall is rigid)."""
    import equinox as eqx

    from ..coupling.confinement import ElasticConfinement

    st = case["setup"]
    if st["kind"] != "semi-confined" or st["confinement_wall"] != "elastic":
        return None
    conf = ElasticConfinement.tube(
        0.5 * float(st["confinement_inner_diameter"]),
        float(st["confinement_thickness"]),
        float(st["confinement_E"]),
        float(st["confinement_nu"]),
        float(st["confinement_rho"]),
    )
    if dtype is None:
        return conf
    return jax.tree.map(lambda v: jnp.asarray(v, dtype) if eqx.is_inexact_array(v) else v, conf)


@eqx.filter_jit
def _fluid_fraction(cs, x):
    """The fluid's volume fractions with the shell at nodes `x` (m)."""
    return cs.geometry(cs.radii(x)).phi


@eqx.filter_jit
def _water_density_at(water, p):
    """Density (kg/m^3) of water compressed to pressure `p` (Pa) on its reference curve
    (zero internal energy): Newton steps on ``ref_pressure(rho) = p``."""
    rho = water.rho_ref * (1.0 + p / (water.rho_ref * water.sound_speed_sq(water.rho_ref, 0.0)))
    for _ in range(4):
        val, d = jax.jvp(water.ref_pressure, (rho,), (jnp.ones_like(rho),))
        rho = rho - (val - p) / d
    return rho


# -- running ------------------------------------------------------------------------------
def _host(tree):
    return jax.tree.map(np.asarray, tree)


def run_coupled(cs, state, sensors, *, t_end, snapshots, block_steps, max_steps, progress=False):
    """Host loop over jitted blocks of coupled steps (:func:`jaximplode.integrate.drive`):
    stops at `t_end` (s), at a failure, at `max_steps` or where the time step stops
    advancing the time (the fluid state's result then ``MAX_STEPS`` or ``STALLED``);
    snapshots (fluid primitives, shell nodes) at `snapshots` times. Returns ``(state,
    history dict (the start and the valid steps), snapshots list of (t, prim, x))``; a
    ``KeyboardInterrupt`` carries the partial results in ``args[0]``."""
    import equinox as eqx

    from ..coupling.coupled_polar import PolarCoupledSolver
    from ..integrate import CoupledPolarSystem, CoupledSystem, drive

    mode = CoupledPolarSystem if isinstance(cs, PolarCoupledSolver) else CoupledSystem
    flat = lambda snaps: [(t, q, x) for t, (q, x) in snaps]
    try:
        res = drive(
            mode(cs, sensors),
            state,
            t1=t_end,
            ts=snapshots,
            block_steps=block_steps,
            max_steps=max_steps,
            progress=progress,
            desc="implosion",
        )
    except KeyboardInterrupt as exc:
        res = exc.args[0]
        raise KeyboardInterrupt((res.state, res.history, flat(res.snapshots))) from exc
    state = res.state
    if res.result != RC.OK and int(state.fluid.result) == RC.OK:
        code = jnp.asarray(res.result, jnp.int32)
        state = eqx.tree_at(lambda s: s.fluid.result, state, code)
    return state, res.history, flat(res.snapshots)


def _snap(m, state):
    return (
        float(state.fluid.t),
        np.asarray(m.cons_to_prim(state.fluid.U)),
        np.asarray(state.shell.x),
    )


def _cat(chunks):
    h = {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}
    keep = h.pop("valid")
    return {k: v[keep] for k, v in h.items()}


def diagnose(cs, state) -> str:
    from ..simulate import diagnose as fluid_diagnose

    return fluid_diagnose(cs.fluid, state.fluid)


def run(case, *, dtype="float32", progress=False, log=None) -> RunOutput:
    """Calibrate (if asked), predict, then run the coupled implosion; a RunOutput."""
    import sys

    log = log or (lambda msg: print(msg, file=sys.stderr) if progress else None)
    t_wall = time.perf_counter()
    if dtype not in ("float32", "float64"):
        raise InputError("dtype", dtype, '"float32" or "float64"')
    if dtype == "float64" and not jax.config.jax_enable_x64:
        # JAX would silently truncate every array to float32
        raise InputError(
            "dtype", dtype, "float64 only with jax_enable_x64 set (the CLI's --dtype sets it)"
        )
    validate(case)
    case = copy.deepcopy(case)
    info = {}
    if float(case["calibration"]["target_collapse_pressure"]) > 0:
        t_fit, hist = calibrate(case, log=log)
        info["calibrated_thickness"] = t_fit
        info["calibration_iterations"] = len(hist)
        info["uncalibrated_thickness"] = float(case["tube"]["thickness"])
        case["tube"]["thickness"] = t_fit
    t0 = time.perf_counter()
    pred = predict(case)
    info["predictor_wall_time_s"] = time.perf_counter() - t0
    info["predictor_method"] = case["solver"].get("method", "static")
    if "status" in pred.history:
        info["predictor_path_status"] = str(pred.history["status"])
        info["predictor_increments"] = int(pred.steps)
    if log:
        log(
            f"predictor: p_c = {pred.collapse_pressure / 1e6:.4f} MPa, n = {pred.lobes}, "
            f"{info['predictor_wall_time_s']:.1f} s"
        )
    p_hold = float(pred.collapse_pressure_absolute)
    sp = pred.state_at_peak
    cs, st0, sensors = build_coupled(case, dtype, sp.x, sp.hist, p_hold)
    if case["coupling"]["fluid"] == "3d":
        from ..coupling.coupled_polar import to_polar

        cs, st0, sensors = to_polar(
            cs, st0, int(case["coupling"]["sectors"]), sensors, riemann=riemann_solver(case)
        )
        if log:
            log(
                "coupling.fluid = 3d (mode (a)) is experimental: its collapse has not been "
                "validated against mode (b) or the experiment (README, section Mode (a))"
            )
    info["fluid_mode"] = case["coupling"]["fluid"]
    r = case["run"]
    t_end = float(r["t_end"])
    snaps = [t_end * (i + 1) / int(r["snapshots"]) for i in range(int(r["snapshots"]))]
    status, diagnosis = "done", None
    t0 = time.perf_counter()
    try:
        state, H, S = run_coupled(
            cs,
            st0,
            sensors,
            t_end=t_end,
            snapshots=snaps,
            block_steps=int(case["numerics"]["block_steps"]),
            max_steps=int(r["max_steps"]),
            progress=progress,
        )
    except KeyboardInterrupt as exc:
        state, H, S = exc.args[0]
        out = to_output(case, cs, sensors, H, S, "interrupted", None, pred, info)
        raise KeyboardInterrupt(out) from None
    info["coupled_wall_time_s"] = time.perf_counter() - t0
    if int(state.fluid.result) != RC.OK:
        status, diagnosis = "unphysical", diagnose(cs, state)
    out = to_output(case, cs, sensors, H, S, status, diagnosis, pred, info)
    out.summary["wall_time_total_s"] = time.perf_counter() - t_wall
    return out


def collapse_onset(H, radius, deflection):
    """First time (s) the mid-length section's inner-most node has moved in by
    `deflection` of the radius, or None."""
    idx = np.nonzero(H["r_min"] < (1.0 - deflection) * radius)[0]
    return float(H["t"][idx[0]]) if idx.size else None


def to_output(case, cs, sensors, H, S, status, diagnosis, pred, info) -> RunOutput:
    from ..shell.collapse import lobe_count

    time_ = H["t"]
    R, t, L, Ro = _shell_geometry(case)
    onset = collapse_onset(H, R, float(case["run"]["deflection"]))
    if status == "done" and onset is None:
        status = "no-collapse"
    sens = {
        n: (tuple(float(v) for v in np.asarray(sensors.positions[i])), H["sensors"][:, i])
        for i, n in enumerate(sensors.names)
    }
    energy = {
        "fluid_kinetic": H["fluid_kinetic"],
        "fluid_kinetic_lobes": H["fluid_kinetic_lobes"],
        "shell_strain": H["shell_strain"],
        "shell_plastic": H["shell_plastic"],
        "shell_kinetic": H["shell_kinetic"],
        "contact": H["contact"],
        # the loading's work through the open end (the domain's faces, less what left
        # through an elastic confinement's face) and the vessel's on the confinement
        "external_work": H["boundary_work"] + H["confinement_flux"] + H["vessel_work"],
        "fluid_work_on_shell": H["fluid_work_on_shell"],
        "air_internal": H["air_energy"],
    }
    if cs.confinement is not None:
        # the wall's kinetic + strain energy and that of the water in its swell
        energy["confinement"] = (
            H["confinement_wall"] + H["confinement_flux"] - H["confinement_work"]
        )
    totals = {
        "mass_water": H["fluid_mass"],
        "mass_water_in_swell": H["confinement_mass"],
        "energy": H["fluid_energy"],
        "air_volume": H["air_volume"],
        "air_pressure": H["air_pressure"],
        "excluded_volume": H["excluded_volume"],
        "contact_force": H["contact_force"],
        "wall_pressure_mid": H["wall_pressure_mid"],
        "shell_external_work": H["shell_external_work"],
        "shell_radiation_work": H["shell_radiation_work"],
        "v_mid": H["v_mid"],
        "r_min": H["r_min"],
        "r_max": H["r_max"],
        "lobes_mid": H["lobes_mid"],
        "shortening": H["shortening"],
        "axial_drift": H["axial_drift"],
    }
    g = cs.fluid.grid
    m = cs.fluid.model
    fields, shell = {}, None
    if S:
        ts = np.array([s[0] for s in S])
        Q = np.stack([s[1] for s in S])
        X = np.stack([s[2] for s in S])
        phis = np.stack([np.asarray(_fluid_fraction(cs, jnp.asarray(x))) for x in X])
        fields = {
            "time": ts,
            "coords": {a: np.asarray(g.centres(i)) for i, a in enumerate(g.axis_names)},
            "density": np.where(phis > 0, Q[:, 0], np.nan),
            "pressure": np.where(phis > 0, Q[:, m.i_E], np.nan),
            "velocity": np.moveaxis(
                np.where(phis[:, None] > 0, Q[:, 1 : 1 + g.ndim], np.nan), 1, -1
            ),
            "volume_fraction": {"water": phis},
        }
        shell = {"time": ts, "positions": X, "thickness": np.asarray(cs.shell.thickness)}
    summary = {
        "collapse_pressure": float(pred.collapse_pressure),
        "collapse_pressure_absolute": float(pred.collapse_pressure_absolute),
        "loading_pressure_final": float(pred.collapse_pressure_absolute)
        * (1.0 + float(case["loading"]["trigger_overpressure"])),
        "lobes": int(lobe_count(cs.shell, jnp.asarray(S[-1][2]))) if S else -1,
        "lobes_predictor": int(pred.lobes),
        # the mode the shell collapses in: the mid-section's dominant wave number at the
        # onset, before contact and folding rework the section (`lobes` is the last
        # snapshot's count)
        "lobes_collapse": int(H["lobes_mid"][np.searchsorted(time_, onset)])
        if onset is not None
        else -1,
        "peak_fluid_speed": float(np.max(H["max_speed"])),
        "final_time": float(time_[-1]),
        "steps": int(len(time_) - 1),
        "shell_substeps": int(cs.n_sub),
    }
    # the enclosed air's mass at the snapshots: its density (fixed mass over the signed
    # volume) against the region the wall really encloses (jaximplode.shell.enclosure)
    if S:
        v_gas = np.array([float(cs.shell.volume(jnp.asarray(x))) for x in X])
        dm = air_mass_change(X, v_gas)
        summary["air_mass_change"] = float(dm[int(np.argmax(np.abs(dm)))])
        # the direct 3D check: edges of the wall piercing its own triangles (0 unless the
        # wall passes through itself; the sections' check above can miss walls that cross
        # between node rows)
        summary["wall_crossings"] = int(max(wall_crossings(x) for x in X))
    else:
        summary["air_mass_change"] = float("nan")
    if onset is not None:
        summary["collapse_time"] = onset
    for i, n in enumerate(sensors.names):
        p = H["sensors"][:, i]
        j = int(np.argmax(p))
        summary[f"peak_pressure_{n}"] = float(p[j])
        summary[f"peak_time_{n}"] = float(time_[j])
        summary[f"min_pressure_{n}"] = float(np.min(p))
        # the peak as a dynamic (AC-coupled, piezoelectric) gauge records it: the rise above
        # the sensor's pressure at the start of the dynamic run, the hydrostatic level
        summary[f"peak_rise_{n}"] = float(p[j] - p[0])
    summary["max_shortening"] = float(np.max(H["shortening"]))
    summary["max_axial_drift"] = float(np.max(np.abs(H["axial_drift"])))
    m0 = float(H["fluid_mass"][0])
    m1 = float(H["fluid_mass"][-1] + H["confinement_mass"][-1])
    summary["mass_change_water"] = float((m1 - m0) / m0)
    if cs.confinement is not None:
        summary["confinement_max_displacement"] = float(np.max(H["confinement_max_xi"]))
    # leakage: the volume the fluid grid gives up vs the change of the shell's outer volume
    dv_fluid = H["excluded_volume"] - H["excluded_volume"][0]
    dv_shell = H["air_volume"] - H["air_volume"][0]
    scale = max(float(np.max(np.abs(dv_shell))), 1e-30)
    summary["leakage"] = float(np.max(np.abs(dv_fluid - dv_shell)) / scale)
    summary.update(info)
    return RunOutput(
        status=status,
        time=time_,
        sensors=sens,
        energy=energy,
        totals=totals,
        fields=fields,
        shell=shell,
        summary=summary,
        diagnosis=diagnosis,
        plots=("sensors", "energy", "fields", "implosion"),
    )


IMPLOSION = register_kind(
    CaseKind(
        name="implosion",
        defaults=IMPLOSION_DEFAULTS,
        run=run,
        collapse=SC.collapse,
        validate=validate,
        open_keys=("imperfections.modes", "sensors"),
    )
)
