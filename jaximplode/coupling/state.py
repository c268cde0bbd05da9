"""The coupling's carry: the fluid, the shell, the column geometry and the energy ledgers."""

from __future__ import annotations

import equinox as eqx
import jax

from ..fluid.solver import FluidState
from ..shell.dynamics import ShellState

__all__ = ["CoupledState"]


class CoupledState(eqx.Module):
    """The carry: fluid (cell averages), shell, the column radii ``R`` (m) and wall
    velocities ``w`` (m/s), the work the fluid did on the shell ``W_fs`` (J) and the energy
    that came in through the domain's faces ``W_bd`` (J).

    The elastic confinement
    (:class:`~jaximplode.coupling.confinement.ElasticConfinement`; zeros for a rigid one): its
    rings' displacement `conf_xi` (m), velocity `conf_v` (m/s) and face pressure `conf_p`
    (Pa, the last step's), each ``(n_z,)``; and, through its face, the energy `conf_flux`
    (J) and water mass `conf_mass` (kg) that left the grid, the work of the face pressure
    on the wall `conf_work` (J) and that of the vessel's pressure outside `vessel_work` (J).

    `x_lo` (m) is the low-order part of the shell's positions (``shell.x + x_lo`` the true
    ones) that the compensated position update of
    :func:`~jaximplode.coupling.substep.shell_substep` carries.

    `p_wall` (Pa), with the ``"flux"`` wall model only (mode (a)): the wall pressure each
    column's fluid took in the last step (stage-weighted), which loads the shell in the next
    one; None otherwise.
    """

    fluid: FluidState
    shell: ShellState
    R: jax.Array
    w: jax.Array
    W_fs: jax.Array
    W_bd: jax.Array
    conf_xi: jax.Array
    conf_v: jax.Array
    conf_p: jax.Array
    conf_flux: jax.Array
    conf_mass: jax.Array
    conf_work: jax.Array
    vessel_work: jax.Array
    x_lo: jax.Array
    p_wall: jax.Array | None = None
