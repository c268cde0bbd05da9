"""The coupled implosion in mode (b), gathered from its modules.

The names other code imports from here live in their own modules:

- :mod:`~jaximplode.coupling.stations`: the shell's row areas and the row-column maps
  (:func:`station_areas`, :func:`station_area_change`, :func:`column_maps`);
- :mod:`~jaximplode.coupling.substep`: the shell's sub-step with the water's impedance
  implicit (:func:`impedance_kick`, :func:`shell_substep`);
- :mod:`~jaximplode.coupling.station_load`: the fluid's load on the shell
  (:class:`StationLoad`, :func:`area_load_force`);
- :mod:`~jaximplode.coupling.state` and :mod:`~jaximplode.coupling.solver`: the carry and the
  solver (:class:`CoupledState`, :class:`CoupledSolver`);
- :mod:`~jaximplode.coupling.embedded_step`: the fluid's step around the moving body
  (:func:`advance_embedded`), by the stepper's stages of :mod:`~jaximplode.coupling.stages`;
- :mod:`~jaximplode.coupling.scan`: scans of coupled steps (:func:`block`, :func:`advance`).
"""

from __future__ import annotations

from .embedded_step import advance_embedded as advance_embedded
from .scan import advance as advance
from .scan import block as block
from .solver import CoupledSolver as CoupledSolver
from .state import CoupledState as CoupledState
from .station_load import StationLoad as StationLoad
from .station_load import area_load_force as area_load_force
from .stations import column_maps as column_maps
from .stations import station_area_change as station_area_change
from .stations import station_areas as station_areas
from .substep import impedance_kick as impedance_kick
from .substep import shell_substep as shell_substep

__all__ = [
    "CoupledSolver",
    "CoupledState",
    "StationLoad",
    "advance",
    "advance_embedded",
    "area_load_force",
    "block",
    "column_maps",
    "impedance_kick",
    "shell_substep",
    "station_area_change",
    "station_areas",
]
