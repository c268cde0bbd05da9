"""The ``shell`` case kind: structure-only collapse-pressure prediction of a sealed tube.

A case is a nested dict (a TOML file resolved against :data:`SHELL_DEFAULTS`). Host side only:
:func:`validate` checks it before any compile (raising :class:`jaximplode.errors.InputError`
that names the field), :func:`build_model` turns it into a
:class:`jaximplode.shell.ShellModel`, and :func:`collapse` runs
:func:`jaximplode.shell.predict_collapse` and returns a JSON-ready dict. Units SI.

The ``solver`` section picks the predictor: ``method = "static"`` (default) follows the
equilibrium path by Newton's method under volume control
(:func:`jaximplode.shell.predict_collapse_static`), and the collapse pressure is the first loss
of stability under pressure control (a smooth pressure maximum, or a bifurcation). Past a
bifurcation of the volume-controlled path it hands over to the dynamic predictor for the
collapsed state and the lobe count. ``method = "dynamic"`` is the dynamic-relaxation ramp alone
(:func:`jaximplode.shell.predict_collapse`), whose ramp the other ``solver`` numbers size (see
:func:`jaximplode.shell.ramp_settings`): fast to ``fast_fraction`` of the reference pressure in
``fast_periods`` lowest-mode periods, then to ``overshoot`` of it in ``slow_periods`` more. A
ramp overshoots the limit when the imperfections are small (the buckling mode grows slowly
near the bifurcation): the specimen gives 2.27 MPa dynamic with the default ramp, 2.20 MPa with
``fast_fraction = 0.85, overshoot = 1.2``, and 2.108 MPa static.

Material numbers set to 0 take the value of the named CASES.md material (``Al6061-T6`` or
``Ti-6Al-4V``; the tangent modulus then follows the CASES.md rule). The built-in case
``specimen`` is the CASES.md validation tube (38.1 mm OD x 0.87 mm x 302 mm Al 6061-T6, ovality
0.01 %, eccentricity 2.53 %, air at 1 atm inside).
"""

from __future__ import annotations

import copy
import time
import warnings

import numpy as np

from jaximplode.cases.registry import BuiltinCase, CaseKind, register_case, register_kind
from jaximplode.checks import finite_tree, integer, number
from jaximplode.errors import InputError

__all__ = ["SHELL_DEFAULTS", "validate", "build_model", "collapse", "resolved_material"]

SHELL_DEFAULTS: dict = {
    "kind": "shell",
    "description": "",
    "tube": {"outer_diameter": 0.0381, "thickness": 0.00087, "length": 0.302},
    "material": {
        "name": "Al6061-T6",
        "E": 0.0,
        "nu": 0.0,
        "rho": 0.0,
        "yield_stress": 0.0,
        "tangent_modulus": 0.0,
        "beta": 0.0,
        "cowper_symonds_C": 0.0,
        "cowper_symonds_P": 0.0,
        "elastic": False,
    },
    "imperfections": {"ovality": 0.0, "eccentricity": 0.0, "modes": []},
    # "free": the classical simply supported edge of von Mises' theory, each end node sliding
    # axially on its own; the CASES.md specimen's cases set "rigid" (its press-fitted caps)
    "ends": {"condition": "free", "rotation": "pinned", "cap_mass": 0.0},
    "mesh": {"n_theta": 32, "n_z": 17, "n_zeta": 5},
    "load": {"internal_pressure": 101325.0, "gas_gamma": 1.4},
    "solver": {
        "dtype": "float64",
        "method": "static",
        "fast_periods": 3.0,
        "fast_fraction": 0.7,
        "slow_periods": 10.0,
        "overshoot": 1.3,
        "damping_ratio": 0.1,
        "max_ramps": 1.5,
        "linear_buckling": True,
        "contact": False,
    },
}


def _get(case, path):
    d = case
    for k in path.split("."):
        d = d[k]
    return d


def resolved_material(case) -> dict:
    """The material numbers, zeros replaced by the named material's values."""
    from jaximplode.shell.material import library_material, tangent_modulus_rule

    m = case["material"]
    lib = library_material(str(m.get("name", "Al6061-T6")))
    out = {}
    for k in ("E", "nu", "rho", "yield_stress"):
        v = float(m.get(k, 0.0))
        out[k] = v if v != 0.0 else lib[k]
    Et = float(m.get("tangent_modulus", 0.0))
    if Et == 0.0:
        Et = tangent_modulus_rule(out["E"], out["yield_stress"], lib["uts"], lib["eu"])
    out["tangent_modulus"] = Et
    out["beta"] = float(m.get("beta", 0.0))
    out["cowper_symonds_C"] = float(m.get("cowper_symonds_C", 0.0))
    out["cowper_symonds_P"] = float(m.get("cowper_symonds_P", 0.0))
    out["elastic"] = bool(m.get("elastic", False))
    return out


def tube_geometry(case):
    """``(R, t, L)`` (m) of the case's tube: its mid-surface radius (the outer diameter
    less the wall, halved), wall thickness and length."""
    t = float(case["tube"]["thickness"])
    D = float(case["tube"]["outer_diameter"])
    return (D - t) / 2.0, t, float(case["tube"]["length"])


def imperfection_modes(case):
    """The case's Fourier imperfection modes as ``(n, m, amplitude (m), phase (rad))``
    tuples, checked (an `InputError` naming the mode's table)."""
    out = []
    for i, md in enumerate(case["imperfections"].get("modes", []) or []):
        try:
            out.append(
                (
                    int(md["n"]),
                    int(md.get("m", 1)),
                    float(md["amplitude"]),
                    float(md.get("phase", 0.0)),
                )
            )
        except (KeyError, TypeError, ValueError, AttributeError, OverflowError) as e:
            raise InputError(
                f"imperfections.modes[{i}]", md, "a table {n, m, amplitude (m), phase (rad)}"
            ) from e
    return out


def _check_positive(case, path):
    number(path, _get(case, path), 0, accepted="a finite number > 0 (m)")


# Aspect ratios the closed forms and the predictor's float64 arithmetic hold for: far
# outside them (a wall of 1e-300 radii, a tube of 1e300 radii) the buckling formulas
# overflow, and no metal tube comes near them.
MAX_RADIUS_OVER_THICKNESS = 1.0e4
LENGTH_OVER_RADIUS = (1.0e-3, 1.0e5)
# Material numbers (Pa, kg/m^3): bounds above anything metallic (diamond: E = 1.2e12 Pa).
MATERIAL_MAX = {"E": 1.0e13, "rho": 1.0e5, "yield_stress": 1.0e11}

# Solver numbers: (path, lower bound, upper bound, accepted) with lo < v <= hi.
_SOLVER_BOUNDS = (
    ("fast_periods", 0.0, None, "> 0 (lowest-mode periods)"),
    ("fast_fraction", 0.0, 1.0, "in (0, 1]"),
    ("slow_periods", 0.0, None, "> 0 (lowest-mode periods)"),
    ("overshoot", 0.0, None, "> 0 (times the reference pressure)"),
    ("damping_ratio", 0.0, None, "> 0"),
    ("max_ramps", 0.0, None, "> 0"),
)


def validate(case: dict) -> None:
    """Check a shell case; raise :class:`InputError` naming the field, warn on thick walls."""
    finite_tree(case)
    for p in ("tube.thickness", "tube.outer_diameter", "tube.length"):
        _check_positive(case, p)
    R, t, L = tube_geometry(case)
    D = float(case["tube"]["outer_diameter"])
    if R <= t / 2:
        raise InputError(
            "tube.thickness",
            case["tube"]["thickness"],
            f"< outer_diameter / 2 = {D / 2:.6g} m (tube.outer_diameter = {D:.6g} m)",
        )
    if not R / t <= MAX_RADIUS_OVER_THICKNESS:
        raise InputError(
            "tube.thickness",
            case["tube"]["thickness"],
            f">= {R / MAX_RADIUS_OVER_THICKNESS:.3g} m: a radius over thickness of at most "
            f"{MAX_RADIUS_OVER_THICKNESS:g} (R/t = {R / t:.3g})",
        )
    lo, hi = LENGTH_OVER_RADIUS
    if not lo <= L / R <= hi:
        raise InputError(
            "tube.length",
            case["tube"]["length"],
            f"{lo * R:.3g} to {hi * R:.3g} m: a length of {lo:g} to {hi:g} radii",
        )
    if not isinstance(case["material"].get("name", "Al6061-T6"), str):
        raise InputError("material.name", case["material"]["name"], "a material name")
    if t / R > 0.1:
        warnings.warn(
            f"tube.thickness = {t} m gives t/R = {t / R:.3f}, above the thin-shell range "
            "(t/R <= 0.1): Kirchhoff shell results lose accuracy",
            UserWarning,
            stacklevel=2,
        )
    mat = resolved_material(case)
    for key, top in MATERIAL_MAX.items():
        if mat[key] > top:
            raise InputError(f"material.{key}", mat[key], f"at most {top:g}")
    if not (mat["E"] > 0):
        raise InputError("material.E", mat["E"], "> 0 Pa")
    if not (-1.0 < mat["nu"] < 0.5):
        raise InputError("material.nu", mat["nu"], "a value in (-1, 0.5)")
    if not (mat["rho"] > 0):
        raise InputError("material.rho", mat["rho"], "> 0 kg/m^3")
    if not (mat["yield_stress"] > 0):
        raise InputError("material.yield_stress", mat["yield_stress"], "> 0 Pa")
    if not (0 <= mat["tangent_modulus"] < mat["E"]):
        raise InputError(
            "material.tangent_modulus", mat["tangent_modulus"], f"0 <= Et < E = {mat['E']} Pa"
        )
    if not (0.0 <= mat["beta"] <= 1.0):
        raise InputError("material.beta", mat["beta"], "a value in [0, 1]")
    cs_c, cs_p = mat["cowper_symonds_C"], mat["cowper_symonds_P"]
    if (cs_c != 0.0 or cs_p != 0.0) and not (cs_c > 0 and cs_p > 0):
        raise InputError(
            "material.cowper_symonds_C",
            cs_c,
            "both C > 0 (1/s) and P > 0, or both 0 (rate independent)",
        )
    imp = case["imperfections"]
    ov, ecc = float(imp["ovality"]), float(imp["eccentricity"])
    if not (0.0 <= ov < 1.0):
        raise InputError("imperfections.ovality", ov, "a value in [0, 1)")
    if not (0.0 <= ecc < 1.0):
        raise InputError("imperfections.eccentricity", ecc, "a value in [0, 1)")
    modes = imperfection_modes(case)
    for i, (n, m, _, _) in enumerate(modes):
        if n < 0 or m < 0:
            raise InputError(f"imperfections.modes[{i}]", imp["modes"][i], "n >= 0 and m >= 0")
    _check_self_intersection(case, R, t, L, ov, ecc, modes)
    ends = case["ends"]
    if ends["condition"] not in ("free", "rigid", "held"):
        raise InputError("ends.condition", ends["condition"], '"free", "rigid" or "held"')
    if ends.get("rotation", "pinned") not in ("pinned", "clamped"):
        raise InputError("ends.rotation", ends["rotation"], '"pinned" or "clamped"')
    number("ends.cap_mass", ends.get("cap_mass", 0.0), 0.0, lo_open=False, accepted=">= 0 kg")
    mesh = case["mesh"]
    nt = integer("mesh.n_theta", mesh["n_theta"], 16)
    nz = integer("mesh.n_z", mesh["n_z"], 5)
    integer("mesh.n_zeta", mesh.get("n_zeta", 5), 5)
    # the lobe count the mesh must resolve: von Mises' n and any imperfection harmonic
    from jaximplode.shell.buckling import von_mises_minimum

    _, n_vm = von_mises_minimum(mat["E"], mat["nu"], R, t, L)
    n_need = max([n_vm] + [n for n, _, a, _ in modes if a != 0.0])
    if nt < 8 * n_need:
        raise InputError(
            "mesh.n_theta", nt, f">= {8 * n_need} (8 nodes per wave for n = {n_need} lobes)"
        )
    m_need = max([1] + [m for _, m, a, _ in modes if a != 0.0])
    if nz < 4 * m_need + 1:
        raise InputError("mesh.n_z", nz, f">= {4 * m_need + 1} for m = {m_need} half-waves")
    load = case["load"]
    number(
        "load.internal_pressure", load["internal_pressure"], 0.0, lo_open=False, accepted=">= 0 Pa"
    )
    number("load.gas_gamma", load["gas_gamma"], 1.0, accepted="> 1")
    for key, lo, hi, accepted in _SOLVER_BOUNDS:
        if key in case["solver"]:
            number(f"solver.{key}", case["solver"][key], lo, hi, accepted=accepted)
    if case["solver"]["dtype"] not in ("float32", "float64"):
        raise InputError("solver.dtype", case["solver"]["dtype"], '"float32" or "float64"')
    if case["solver"].get("method", "static") not in ("static", "dynamic"):
        raise InputError("solver.method", case["solver"]["method"], '"static" or "dynamic"')


def _check_self_intersection(case, R, t, L, ov, ecc, modes):
    """The imperfect wall must stay a simple closed curve in every section, with a radius of
    curvature above half the local thickness (otherwise its inner face crosses itself)."""
    th = np.linspace(0.0, 2.0 * np.pi, 720, endpoint=False)
    zs = np.linspace(0.0, L, 41)
    tt = t * (1.0 + ecc * np.cos(th))
    for z in zs:
        w = ov * R * np.cos(2 * th) * np.sin(np.pi * z / L)
        for n, m, a, ph in modes:
            w = w + a * np.cos(n * (th - ph)) * (np.sin(m * np.pi * z / L) if m > 0 else 1.0)
        r = R + w
        field = "imperfections.modes" if modes else "imperfections.ovality"
        if np.min(r - tt / 2) <= 0:
            raise InputError(
                field,
                case["imperfections"].get("modes") if modes else ov,
                "amplitudes that keep the inner wall off the axis (r > t/2)",
            )
        dr = np.gradient(r, th)
        d2r = np.gradient(dr, th)
        k = (r**2 + 2 * dr**2 - r * d2r) / (r**2 + dr**2) ** 1.5  # signed curvature
        if np.min(k) < 0 and np.min(1.0 / np.abs(k[k < 0])) < tt[k < 0].max() / 2:
            raise InputError(
                field,
                case["imperfections"].get("modes") if modes else ov,
                "amplitudes that do not make the wall fold over itself",
            )
        if np.max(k) > 2.0 / np.min(tt):
            raise InputError(
                field,
                case["imperfections"].get("modes") if modes else ov,
                "amplitudes giving a radius of curvature above t/2 everywhere",
            )


def build_model(
    case: dict,
    *,
    contact=None,
    thickness=None,
    E=None,
    ovality=None,
    contact_stiffness=1.0,
    contact_rows=False,
):
    """The :class:`~jaximplode.shell.ShellModel` of a validated case, through
    :class:`~jaximplode.params.Params` and :func:`jaximplode.builders.shell_model`.

    `thickness` (m), `E` (Pa) and `ovality` (-) may be given as (traced) arrays instead of
    the case's numbers, for design gradients: the outer diameter stays the case's, so the
    mid-surface radius follows the thickness; the tangent modulus stays the case's value.
    `contact` (default the case's ``solver.contact``), `contact_stiffness` and
    `contact_rows` set the self-contact. Static choices (the contact exclusion) are taken
    from the case's concrete numbers, so a traced build is the same program as a concrete
    one."""
    import dataclasses

    from jaximplode.builders import shell_model
    from jaximplode.cases.implosion.build import with_design
    from jaximplode.discretisation import Discretisation
    from jaximplode.params import Params

    params = with_design(Params.from_case(case), thickness=thickness, E=E, ovality=ovality)
    disc = dataclasses.replace(
        Discretisation.from_case(case),
        contact=bool(case["solver"]["contact"]) if contact is None else bool(contact),
        contact_stiffness=float(contact_stiffness),
        contact_rows=bool(contact_rows),
    )
    return shell_model(params, disc)


def collapse(case: dict, *, progress: bool = False) -> dict:
    """Structure-only collapse prediction of a shell case, as a JSON-ready dict:
    ``collapse_pressure_Pa`` (external overpressure over the initial internal pressure at the
    limit point), ``lobes``, ``buckling_pressure_linear_Pa`` and its ``lobes``, von Mises'
    closed form, ``collapsed`` (whether the pressure fell past a peak), ``wall_time_s``.
    `progress`: the predictor's compile and increments on stderr (no result changes)."""
    import jax

    from jaximplode.progress import Progress
    from jaximplode.shell.buckling import von_mises_minimum

    t0 = time.perf_counter()
    validate(case)
    x64 = case["solver"]["dtype"] == "float64"
    ctx = jax.enable_x64(True) if x64 else _nullcontext()
    with ctx:
        model = build_model(case)
        linear = bool(case["solver"]["linear_buckling"])
        shown = Progress(progress)
        if shown.enabled:
            with shown.counter("predictor", **counted(case)) as tick:
                res = predict(model, case, linear=linear, log=tick)
        else:
            res = predict(model, case, linear=linear)
    R, t, L = tube_geometry(case)
    mat = resolved_material(case)
    p_vm, n_vm = von_mises_minimum(mat["E"], mat["nu"], R, t, L)
    h = res.history
    extra = {}
    if "status" in h:
        p0 = float(model.gas_pressure)
        extra = {
            "path_status": h["status"],
            "bifurcation": h["bifurcation"],
            "peak_volume_control_Pa": h["peak_volume_control"] - p0,
            "increments": res.steps,
            "newton_iterations": h["iterations"],
            "dynamic_steps": h["dynamic_steps"],
        }
    return {
        "collapse_pressure_Pa": res.collapse_pressure,
        "collapse_pressure_absolute_Pa": res.collapse_pressure_absolute,
        "lobes": res.lobes,
        "collapsed": res.collapsed,
        "buckling_pressure_linear_Pa": res.buckling_pressure_linear,
        "buckling_lobes_linear": res.buckling_lobes_linear,
        "von_mises_pressure_Pa": p_vm,
        "von_mises_lobes": n_vm,
        "mesh": [case["mesh"]["n_theta"], case["mesh"]["n_z"]],
        "dtype": case["solver"]["dtype"],
        "method": case["solver"].get("method", "static"),
        **({"steps": res.steps} if not extra else extra),
        "wall_time_s": time.perf_counter() - t0,
    }


def ramp_options(case) -> dict:
    """The dynamic-relaxation ramp of the case's ``solver`` section."""
    s = case["solver"]
    return dict(
        fast_periods=s["fast_periods"],
        slow_periods=s["slow_periods"],
        fast_fraction=s["fast_fraction"],
        overshoot=s["overshoot"],
        damping_ratio=s["damping_ratio"],
    )


def predict(model, case, *, linear=False, log=None):
    """Run the case's collapse predictor (``solver.method``: ``static`` path following, the
    default, or ``dynamic`` relaxation) on `model`; a :class:`CollapseResult`. `log` as for
    :func:`~jaximplode.shell.predict_collapse_static` and
    :func:`~jaximplode.shell.predict_collapse`."""
    from jaximplode.shell.collapse import predict_collapse
    from jaximplode.shell.static import predict_collapse_static

    if case["solver"].get("method", "static") == "static":
        return predict_collapse_static(model, linear=linear, ramp=ramp_options(case), log=log)
    return predict_collapse(
        model,
        ramp=ramp_options(case),
        max_ramps=case["solver"]["max_ramps"],
        linear=linear,
        log=log,
    )


def counted(case) -> dict:
    """How a predictor's progress counts its loop: ``unit`` and ``counts(msg)``, the lines
    of :func:`predict`'s `log` that tick it (the static path's increments, the dynamic
    ramp's chunks of steps)."""
    unit = "increment" if case["solver"].get("method", "static") == "static" else "chunk"
    return {"unit": unit, "counts": lambda msg: msg.startswith(f"{unit} ")}


def x64_context(case):
    """``jax.enable_x64(True)`` for a case whose ``solver.dtype`` is float64, else a
    context that does nothing."""
    import jax

    return jax.enable_x64(True) if case["solver"]["dtype"] == "float64" else _nullcontext()


class _nullcontext:
    def __enter__(self):
        return None

    def __exit__(self, *a):
        return False


def with_overrides(overrides: dict) -> dict:
    """A shell case: :data:`SHELL_DEFAULTS` with `overrides` (a section's table updated,
    any other value replaced)."""
    out = copy.deepcopy(SHELL_DEFAULTS)
    for sec, vals in overrides.items():
        if isinstance(vals, dict):
            out[sec].update(vals)
        else:
            out[sec] = vals
    return out


SHELL_KIND = register_kind(
    CaseKind(
        name="shell",
        defaults=SHELL_DEFAULTS,
        collapse=collapse,
        validate=validate,
        open_keys=("imperfections.modes",),
    )
)

SPECIMEN = register_case(
    BuiltinCase(
        name="specimen",
        description="CASES.md validation tube alone (38.1 x 0.87 x 302 mm Al 6061-T6, "
        "ovality 0.01 %, eccentricity 2.53 %): collapse pressure and lobes",
        kind="shell",
        overrides={
            "description": "CASES.md validation specimen, structure only",
            "tube": {"outer_diameter": 0.0381, "thickness": 0.00087, "length": 0.302},
            "material": {"name": "Al6061-T6"},
            "imperfections": {"ovality": 1.0e-4, "eccentricity": 0.0253},
            # CASES.md section 3: press-fitted end caps, "treat as rigid caps"
            "ends": {"condition": "rigid"},
        },
    )
)
