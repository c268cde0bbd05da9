"""Shell–fluid coupling: the moving embedded boundary, the added mass, the coupled step."""

from .added_mass import AddedMass
from .coupled import CoupledSolver, CoupledState, advance, column_maps, station_areas
from .embedded import (
    ColumnBody,
    EmbeddedGeometry,
    embedded_geometry,
    embedded_rhs,
    mix,
    wall_pressure,
)

__all__ = [
    "AddedMass",
    "ColumnBody",
    "CoupledSolver",
    "CoupledState",
    "EmbeddedGeometry",
    "advance",
    "column_maps",
    "embedded_geometry",
    "embedded_rhs",
    "mix",
    "station_areas",
    "wall_pressure",
]
