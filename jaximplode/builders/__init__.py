"""Builders: the traced functions from :class:`~jaximplode.params.Params` and a
:class:`~jaximplode.discretisation.Discretisation` to the solvers and their initial states."""

from .coupled import coupled_solver as coupled_solver
from .grid import fluid_nodes as fluid_nodes
from .shell import shell_model as shell_model
