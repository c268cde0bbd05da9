"""jaximplode: differentiable simulation of the underwater implosion of thin-walled cylinders.

The public surface (re-exports only); see the README for the command line and case files.
"""

__version__ = "0.1.0"

from .builders import coupled_solver as coupled_solver
from .builders import fluid_nodes as fluid_nodes
from .builders import shell_model as shell_model
from .cases.loader import Loaded as Loaded
from .cases.loader import load as load
from .design import Design as Design
from .design import ImplosionDesign as ImplosionDesign
from .discretisation import Discretisation as Discretisation
from .eos import IdealGas as IdealGas
from .eos import LinearPolynomial as LinearPolynomial
from .eos import MieGruneisen as MieGruneisen
from .eos import StiffenedGas as StiffenedGas
from .errors import InputError as InputError
from .errors import UnphysicalError as UnphysicalError
from .fluid.boundary import Axis as Axis
from .fluid.boundary import Characteristic as Characteristic
from .fluid.boundary import Periodic as Periodic
from .fluid.boundary import PressureInlet as PressureInlet
from .fluid.boundary import Symmetry as Symmetry
from .fluid.boundary import Transmissive as Transmissive
from .fluid.boundary import Wall as Wall
from .fluid.diagnostics import Sensors as Sensors
from .fluid.fill import Box as Box
from .fluid.fill import ClosedCurve as ClosedCurve
from .fluid.fill import Cylinder as Cylinder
from .fluid.fill import HalfSpace as HalfSpace
from .fluid.fill import Sphere as Sphere
from .fluid.fill import volume_fraction as volume_fraction
from .fluid.model import FluidModel as FluidModel
from .fluid.reconstruction import MUSCL as MUSCL
from .fluid.reconstruction import FirstOrder as FirstOrder
from .fluid.reconstruction import Minmod as Minmod
from .fluid.reconstruction import MonotonizedCentral as MonotonizedCentral
from .fluid.reconstruction import VanLeer as VanLeer
from .fluid.riemann import HLLC as HLLC
from .fluid.riemann import JumpScaledHLLC as JumpScaledHLLC
from .fluid.solver import SSPRK2 as SSPRK2
from .fluid.solver import SSPRK3 as SSPRK3
from .fluid.solver import FluidSolver as FluidSolver
from .fluid.solver import FluidState as FluidState
from .fluid.solver import ForwardEuler as ForwardEuler
from .grid import Grid as Grid
from .grid import progressive_nodes as progressive_nodes
from .grid import uniform_nodes as uniform_nodes
from .integrate import AbstractSystem as AbstractSystem
from .integrate import CheckpointAdjoint as CheckpointAdjoint
from .integrate import CoupledPolarSystem as CoupledPolarSystem
from .integrate import CoupledSystem as CoupledSystem
from .integrate import DirectAdjoint as DirectAdjoint
from .integrate import FluidSystem as FluidSystem
from .integrate import ForwardAdjoint as ForwardAdjoint
from .integrate import ImplosionSystem as ImplosionSystem
from .integrate import SaveAt as SaveAt
from .integrate import ShellSystem as ShellSystem
from .integrate import Solution as Solution
from .integrate import drive as drive
from .params import Caps as Caps
from .params import Confinement as Confinement
from .params import Gas as Gas
from .params import Imperfections as Imperfections
from .params import Loading as Loading
from .params import Material as Material
from .params import Params as Params
from .params import Tube as Tube
from .simulate import advance as advance
from .simulate import run_host as run_host

# isort: split
# bound after the submodule `.simulate` (the fluid's runners) is imported, which would
# otherwise rebind the name `simulate` to that module
from .integrate import simulate as simulate
