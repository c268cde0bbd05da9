"""The ``fluid`` case kind: a multi-material fluid run from a case dict (host side).

This module registers the kind and re-exports the names other code uses; the code lives
in :mod:`jaximplode.cases.fluid`, one concept per module: the schema and name tables
(:mod:`~jaximplode.cases.fluid.defaults`, its fields listed there and in
docs/case-files.md), the materials' equations of state
(:mod:`~jaximplode.cases.fluid.materials`), the grid section's axes and cell counts
(:mod:`~jaximplode.cases.fluid.axes`), validation (:mod:`~jaximplode.cases.fluid.validate`),
the build (:mod:`~jaximplode.cases.fluid.build`), the run
(:mod:`~jaximplode.cases.fluid.run`) and its report
(:mod:`~jaximplode.cases.fluid.report`).
"""

from __future__ import annotations

from .fluid.axes import grid_axes as grid_axes
from .fluid.axes import scaled_cells as scaled_cells
from .fluid.build import build as build
from .fluid.build import initial_state as initial_state
from .fluid.defaults import AXES as AXES
from .fluid.defaults import BCS as BCS
from .fluid.defaults import EOS_PARAMS as EOS_PARAMS
from .fluid.defaults import FACES as FACES
from .fluid.defaults import FLUID_DEFAULTS as FLUID_DEFAULTS
from .fluid.defaults import LIMITERS as LIMITERS
from .fluid.defaults import REGION_COMMON as REGION_COMMON
from .fluid.defaults import REGION_KEYS as REGION_KEYS
from .fluid.defaults import RIEMANN_SOLVERS as RIEMANN_SOLVERS
from .fluid.defaults import STEPPERS as STEPPERS
from .fluid.defaults import axis_names as axis_names
from .fluid.materials import build_material as build_material
from .fluid.number import checked_number as checked_number
from .fluid.report import to_output as to_output
from .fluid.run import run as run
from .fluid.validate import validate as validate
from .registry import CaseKind, register_kind

FLUID = register_kind(
    CaseKind(
        name="fluid",
        defaults=FLUID_DEFAULTS,
        run=run,
        validate=validate,
        open_keys=("materials", "sensors", "regions"),
    )
)
