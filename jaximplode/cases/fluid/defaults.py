"""The ``fluid`` case kind's schema: the default case dict and the tables of names a case
may choose from (host side).

Fields (all SI) — see docs/case-files.md (section "Kind `fluid`") for the full reference:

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
  ``kapila``, ``alpha_min``, ``dt`` (0 = CFL), ``block_steps``, ``dtype`` (``float32`` |
  ``float64``: the precision ``jaximplode run`` uses unless ``--dtype`` is given).
- ``run``: ``t_end`` (s), ``snapshots`` (count), ``max_steps``.
- ``sensors.<name>``: position (m).
"""

from __future__ import annotations

from ...fluid import boundary as B
from ...fluid.reconstruction import Minmod, MonotonizedCentral, VanLeer
from ...fluid.riemann import HLLC, JumpScaledHLLC
from ...fluid.solver import SSPRK2, SSPRK3, ForwardEuler

AXES = ("x", "y", "z", "r")
DTYPES = ("float32", "float64")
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
        "dtype": "float32",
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
    """The axis names of a grid geometry (planar: the first `ndim` of x, y, z)."""
    if geometry == "axisymmetric":
        return ("r", "z")
    if geometry in ("cylindrical", "spherical"):
        return ("r",)
    return ("x", "y", "z")[: ndim or 3]
