"""The shell's axial motion, end caps included, in the fluid's fixed axial columns (mode (b)).

The fluid sees the body as one cylinder per axial column, ``A_j = sum_k W[j, k] A_k`` from
the shell's row areas at the rows' *reference* stations (:func:`~jaximplode.coupling.
stations.column_maps`), and the caps stay on the fluid nodes where they start. When the
shell moves axially, a segment between two node rows stretches or shortens, and a cap that
moves by ``e`` changes the body's volume by ``-A_c e`` (``A_c`` the cap's area). That has to
reach the fluid, or the caps' end load does work the water never gives: with the caps'
``p A / 3`` through their fan volumes (``coupling.cap_load = "fan"``) the fluid sees nothing
of it (12.3 % of the work of ``Al_150_2``, which shortens as it collapses;
``docs/method/coupling.md``).

Here each column's area is the rows' times the *axial stretch* of the shell there:
``A_j = (W A)_j  sum_k S[j, k] l_k(x) / l_k``, with ``l_k`` the length of segment ``k``
between rows ``k`` and ``k+1`` (the rows' mean axial positions; ``l_k`` at the reference)
and ``S[j, k]`` the fraction of column ``j`` that segment ``k`` covers at the reference (so
``sum_j dz_j S[j, k] = l_k``: the columns tile the body). So

- the volume the fluid sees changes by ``A dl`` where a segment shortens or stretches, in
  the columns where it does: a collapsed middle that shortens takes little volume, a cap
  that moves in takes ``A_c e`` from the end segment's columns (the leakage measures the
  rest, first order in the section's taper within a segment);
- the load that is work-conjugate to it, ``-d/dx sum_j dz_j p_j A_j(x)``, gives each row
  the axial force of the pressure on the taper of its two segments, and each cap the full
  ``p A_c`` of its end segment's columns (the exact ``-p dV/dx`` of a uniform pressure,
  while the end segment is round), shared equally by the end ring's nodes;
- the fluid's wall velocity carries the axial motion (its area rate), and the shell's
  implicit impedance takes the rows' axial rates as ``n_z`` more generalised rates
  (:func:`~jaximplode.coupling.substep.shell_substep`); no column's area goes to zero
  unless a segment is crushed axially to nothing.

Taking the caps' swept volume out of the end columns instead, column by column, would
shrink a column swept by a cap to a zero radius, a fictitious implosion of the end columns
(measured: its timing made float32 and float64 part by 1.15 % in the validation peak).
What neither models is the water's axial flow onto a moving cap: it comes in radially to the
columns whose areas change. The embedded boundary's axially moving cap
walls (:class:`~jaximplode.coupling.embedded.ColumnBody`) are the geometric model for that;
the coupling on them is not finished (``docs/verification.md``, "The coupling").
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["CapColumns"]


class CapColumns(eqx.Module):
    """The shell's axial stretch in the fluid's columns.

    **Fields:** `S` ``(nz_f, n_z - 1)`` the fraction of each fluid column each shell segment
    covers at the reference (-); `inv_len` ``(n_z - 1,)`` (1/m) the segments' reference
    lengths, inverted."""

    S: jax.Array
    inv_len: jax.Array

    @classmethod
    def build(cls, z_nodes, z0, length, X):
        """From the fluid's axial nodes `z_nodes` (m, host), the body's low end `z0` and
        length `length` (m, host; the ends on fluid nodes) and the shell's reference nodes
        `X` (m; may be traced), whose segments' lengths the stretch is measured against
        (so it is exactly 1 at `X`, in either precision)."""
        zn = np.asarray(z_nodes, np.float64)
        n_z = X.shape[1]
        Zr = float(z0) + np.arange(n_z) * (float(length) / (n_z - 1))
        lo = np.maximum(zn[:-1, None], Zr[None, :-1])
        hi = np.minimum(zn[1:, None], Zr[None, 1:])
        S = np.maximum(hi - lo, 0.0) / np.diff(zn)[:, None]
        z = cls._rows_z(X)
        return cls(jnp.asarray(S, X.dtype), 1.0 / (z[1:] - z[:-1]))

    # ------------------------------------------------------------------ kinematics
    @staticmethod
    def _rows_z(x):
        return jnp.mean(x[..., 2], axis=0)

    def stretch(self, x):
        """``(n_z - 1,)``: each segment's length over its reference length at nodes `x`."""
        z = self._rows_z(x)
        return (z[1:] - z[:-1]) * self.inv_len

    def areas(self, A_rows, x):
        """The columns' areas (m^2) at nodes `x` (m): the rows' column areas `A_rows`
        ``(nz_f,)`` (m^2) times the columns' axial stretch."""
        return A_rows * (self.S @ self.stretch(x))

    def area_step(self, A_rows, dA_rows, x0, d):
        """``areas(A_rows + dA_rows, x0 + d) - areas(A_rows, x0)`` (m^2) for the precise
        displacement `d` (m): exact, without the cancellation of two rounded stretches (in
        float32 that would quantise the wall velocity)."""
        dz = self._rows_z(d)
        dl = (dz[1:] - dz[:-1]) * self.inv_len
        return dA_rows * (self.S @ self.stretch(x0)) + (A_rows + dA_rows) * (self.S @ dl)

    def rate_map(self, W, A_rows, x):
        """``(nz_f, 2 n_z)``: the columns' area rates per generalised rate, the rows' area
        rates (m^2/s) and then their mean axial velocities (m/s)."""
        n = W.shape[1]
        D = jnp.eye(n, dtype=W.dtype)[1:] - jnp.eye(n, dtype=W.dtype)[:-1]
        axial = (self.S * self.inv_len[None, :]) @ D
        return jnp.concatenate(
            [W * (self.S @ self.stretch(x))[:, None], A_rows[:, None] * axial], axis=1
        )
