"""Shell–fluid coupling: the moving embedded boundary, the added mass, the coupled step."""

from .added_mass import AddedMass
from .caps import CapColumns
from .embedded import (
    ColumnBody,
    EmbeddedGeometry,
    embedded_geometry,
    embedded_rhs,
    mix,
    polar_geometry,
    wall_pressure,
)
from .scan import advance
from .sectors import equivalent_radii, sector_areas
from .solver import CoupledSolver
from .state import CoupledState
from .stations import column_maps, station_areas

__all__ = [
    "AddedMass",
    "CapColumns",
    "ColumnBody",
    "CoupledSolver",
    "CoupledState",
    "EmbeddedGeometry",
    "advance",
    "column_maps",
    "embedded_geometry",
    "embedded_rhs",
    "equivalent_radii",
    "mix",
    "polar_geometry",
    "sector_areas",
    "station_areas",
    "wall_pressure",
]
