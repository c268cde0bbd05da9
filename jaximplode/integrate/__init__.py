"""Time integration of any :class:`AbstractSystem`: :func:`simulate` (one traced call) and
:func:`drive` (the host driver: jitted blocks, progress, snapshots, Ctrl-C)."""

from .adjoint import AbstractAdjoint as AbstractAdjoint
from .adjoint import CheckpointAdjoint as CheckpointAdjoint
from .adjoint import DirectAdjoint as DirectAdjoint
from .adjoint import ForwardAdjoint as ForwardAdjoint
from .base import AbstractSystem as AbstractSystem
from .coupled_system import AbstractCoupledSystem as AbstractCoupledSystem
from .coupled_system import CoupledPolarSystem as CoupledPolarSystem
from .coupled_system import CoupledSystem as CoupledSystem
from .driver import DriveResult as DriveResult
from .driver import drive as drive
from .driver import status_of as status_of
from .fluid_system import FluidSystem as FluidSystem
from .implosion_system import ImplosionSystem as ImplosionSystem
from .saveat import SaveAt as SaveAt
from .shell_system import ShellSystem as ShellSystem
from .simulate import simulate as simulate
from .solution import Solution as Solution
