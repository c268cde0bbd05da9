"""The fluid's load on the shell in mode (b), work-conjugate to the fluid's view of the body.

:class:`StationLoad` is the load the shell's steps take
(:class:`~jaximplode.shell.dynamics.AbstractLoad`): the column pressures through the
transpose of the row-column map, and the caps' load, either through the columns' axial
stretch (:mod:`~jaximplode.coupling.caps`) or on their fan volumes
(:func:`area_load_force`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ..shell.dynamics import AbstractLoad
from .caps import CapColumns
from .stations import station_areas

__all__ = ["StationLoad", "area_load_force"]


class StationLoad(AbstractLoad):
    """The fluid's load on the shell, work-conjugate to the fluid's view of the body:
    with ``V_j = A_j dz_j`` the volume column ``j`` sees and ``A_j = sum_k W_col[j, k] A_k``,
    the work ``-sum_j p_j dV_j = -sum_k P_k dA_k`` with ``P_k = sum_j W_col[j, k] dz_j p_j``
    (Pa m), so the nodal force is ``-d(sum_k P_k A_k(x))/dx`` plus the cap pressures `p_cap`
    (Pa) on the caps. (Face-by-face nodal pressures instead average neighbouring rows, which
    hides the row-alternating breathing mode from the load: it then drew energy from the
    fluid without bound, measured.)

    With `caps` (:class:`~jaximplode.coupling.caps.CapColumns`) the shell's axial stretch
    is part of the columns' areas, so the work ``-sum_j dz_j J_j dA_j`` also holds the axial
    motion and puts on each cap the full load of its end segment's columns; `p_cap` is then
    not used. Without (``coupling.cap_load = "fan"``), the caps take `p_cap`
    on their fan volumes with the frame's origin as apex, ``p A / 3`` per unit of axial
    motion, and the fluid does not see that motion."""

    P: jax.Array
    p_cap: jax.Array
    p_mean: jax.Array
    W: jax.Array
    dz: jax.Array
    J: jax.Array
    Z: jax.Array
    caps: CapColumns | None = None

    def pressure(self, t, V, x):
        return self.p_mean

    def force_of(self, model, x, P):
        """Nodal forces (N) of generalized row pressures `P` alone (no caps)."""
        return -jax.grad(lambda y: jnp.sum(P * station_areas(model, y)))(x)

    def force_of_columns(self, model, x, dp):
        """Nodal forces (N) of column pressures `dp` ``(nz_f,)`` (Pa) alone: on the rows'
        areas and, with `caps`, on their axial stretch."""
        if self.caps is None:
            return self.force_of(model, x, self.W.T @ (self.dz * dp))
        work = lambda y: jnp.sum(self.dz * dp * self.column_areas(model, y))
        return -jax.grad(work)(x)

    def force(self, model, x):
        if self.caps is not None:
            work = lambda y: jnp.sum(self.dz * self.J * self.column_areas(model, y))
            return -jax.grad(work)(x)
        return area_load_force(
            model, x, lambda y: jnp.sum(self.P * station_areas(model, y)), self.p_cap
        )

    def column_areas(self, model, x):
        """The columns' areas (m^2) the fluid sees with the shell at `x` (m)."""
        A = self.W @ station_areas(model, x)
        if self.caps is None:
            return A
        return self.caps.areas(A, x)

    def rate_map(self, model, x):
        """``(nz_f, n_rates)``: column area rates per generalised rate (the rows' area
        rates, and with `caps` the rows' axial velocities, m/s)."""
        if self.caps is None:
            return self.W
        return self.caps.rate_map(self.W, self.W @ station_areas(model, x), x)


def area_load_force(model, x, area_work, p_cap):
    """Nodal forces (N) ``-d/dx [area_work(x) + p_cap[0] V_0(x) + p_cap[1] V_n(x)]``: a
    generalized-pressure work on the shell's areas (J) plus the cap pressures `p_cap` (Pa)
    on the caps' swept volumes."""

    def work(y):
        _, c0, cn = model.face_volumes(y)
        return area_work(y) + p_cap[0] * c0 + (p_cap[1] * cn)

    return -jax.grad(work)(x)
