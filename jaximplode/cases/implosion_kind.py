"""The ``implosion`` case kind: a sealed tube collapsing in water, free-field or inside a tube
closed at one end (the CASES.md experiment and parametric study). Host side only.

This module registers the kind and re-exports the names other code uses; the code lives
in :mod:`jaximplode.cases.implosion`, one concept per module: the schema
(:mod:`~jaximplode.cases.implosion.defaults`, with the set-ups), the case side of the
geometry (:mod:`~jaximplode.cases.implosion.geometry`: cell size, fluid nodes, sensors),
validation (:mod:`~jaximplode.cases.implosion.validate`), the collapse-pressure predictor
and the thickness calibration (:mod:`~jaximplode.cases.implosion.predict`), the coupled
model (:mod:`~jaximplode.cases.implosion.build`), the run and its sequence
(:mod:`~jaximplode.cases.implosion.run`) and its report
(:mod:`~jaximplode.cases.implosion.report`).
"""

from __future__ import annotations

from . import shell_cases as SC
from .implosion.build import build_coupled as build_coupled
from .implosion.build import riemann_solver as riemann_solver
from .implosion.build import water_density_at as water_density_at
from .implosion.build import with_design as with_design
from .implosion.defaults import IMPLOSION_DEFAULTS as IMPLOSION_DEFAULTS
from .implosion.geometry import cell_size as cell_size
from .implosion.geometry import default_sensors as default_sensors
from .implosion.geometry import fluid_nodes as fluid_nodes
from .implosion.geometry import graded_cells as graded_cells
from .implosion.geometry import segment_cells as segment_cells
from .implosion.geometry import sensor_table as sensor_table
from .implosion.geometry import shell_geometry as shell_geometry
from .implosion.predict import calibrate as calibrate
from .implosion.predict import predict as predict
from .implosion.report import collapse_onset as collapse_onset
from .implosion.report import to_output as to_output
from .implosion.run import diagnose as diagnose
from .implosion.run import run as run
from .implosion.run import run_coupled as run_coupled
from .implosion.validate import validate as validate
from .registry import CaseKind, register_kind
from .shell_cases import x64_context as x64_context

__all__ = ["IMPLOSION_DEFAULTS", "validate", "run", "predict", "calibrate", "build_coupled"]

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
