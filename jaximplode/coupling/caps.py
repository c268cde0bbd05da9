"""The end caps' axial motion in the fluid's fixed axial columns (mode (b)).

The fluid sees the body as one cylinder per axial column, ``A_j = sum_k W[j, k] A_k`` from
the shell's row areas at the rows' *reference* stations (:func:`~jaximplode.coupling.
coupled.column_maps`), and the caps stay on the fluid nodes where they start. A cap that
moves axially by ``e`` (m, positive into the body) changes the body's volume by ``-A_c e``
(``A_c`` the cap's area), and that change has to reach the fluid, or the cap's end load does
work the water never gives (the shell then sees either no end load, or an end load whose
work the fluid does not balance; ``p A / 3`` through the caps' fan volumes until
2026-12-14, 28 % of the work of ``Al_150_2``, which shortens by 41 % as it collapses).

Here the cap's swept volume is taken out of (or added to) the end columns of the body, as a
change of their area, column by column from the end: with ``u_j = (e - a_j) / dz_j`` the
fraction of column ``j`` the cap has swept (``a_j`` the column's distance from the cap's
reference station), the column's area ``A_j`` (the rows') becomes ``A_j (1 - f_j)``,
``f_j = clip(u_j, 0, 1)`` (the end column's unclipped below 0, so a cap that moves outward
widens it). So

- the volume the fluid sees changes by ``-A_j e`` as the cap moves, ``A_j`` the area of
  the column it is in (the cap's while the end stays round; taking the column's own area,
  not the cap's, keeps the area positive when the sections next to the cap have collapsed,
  as in the short tubes);
- the load that is work-conjugate to it, ``-d/dx sum_j dz_j p_j A_j(x)``, puts the full
  ``p_j A_j`` of the column the cap is in on the cap (the exact ``-p dV/dx`` of a uniform
  pressure while the end column's area is the cap's), shared equally by the end ring's
  nodes;
- the fluid's wall velocity of those columns carries the cap's motion (its area rate), and
  the shell's implicit impedance takes the cap's axial rate as one more generalised rate
  (``coupled.shell_substep``).

What this does not model is the water's axial flow onto a moving cap: the fluid sees the
swept volume as the end column's radius changing. That is exact in volume and work and
first-order in geometry; it is a fair model while the shortening is a few columns (the
specimen's elastic shortening is tens of micrometres). The embedded boundary's axially
moving cap walls (:class:`~jaximplode.coupling.embedded.ColumnBody`) are the geometric
model for larger motion; the coupling on them is not finished (README, "Verification
(coupling)").
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["CapColumns"]


class CapColumns(eqx.Module):
    """The two end caps' share of the fluid's column areas.

    **Fields** (each ``(nz_f,)`` over the fluid's axial columns unless noted): `a_lo`, `a_hi`
    (m) the distance of each column's near face from the low / high cap's reference station
    (``z_j - Z_lo`` and ``Z_hi - z_{j+1}``); `dz` (m) the column widths; `in_lo`, `in_hi`
    (0/1) the body's columns the low / high cap may sweep (the body's lower / upper half,
    so the two never share a column); `first_lo`, `first_hi` (0/1) the end column of each
    side (its area may also grow, as the cap moves outward); `Z` ``(2,)`` (m) the caps'
    reference stations, the mean axial position of the shell's end rings."""

    a_lo: jax.Array
    a_hi: jax.Array
    dz: jax.Array
    in_lo: jax.Array
    in_hi: jax.Array
    first_lo: jax.Array
    first_hi: jax.Array
    Z: jax.Array

    @classmethod
    def build(cls, z_nodes, j0, j1, Z, dtype=None):
        """From the fluid's axial nodes `z_nodes` (m), the body's columns ``j0 .. j1-1``
        (host ints) and the caps' reference stations `Z` ``(2,)`` (m)."""
        zn = np.asarray(z_nodes, np.float64)
        n = zn.size - 1
        j = np.arange(n)
        mid = 0.5 * (j0 + j1)
        in_lo = ((j >= j0) & (j < j1) & (j + 0.5 < mid)).astype(float)
        in_hi = ((j >= j0) & (j < j1) & (j + 0.5 >= mid)).astype(float)
        first_lo = (j == j0).astype(float)
        first_hi = (j == j1 - 1).astype(float)
        dt_ = dtype or jnp.asarray(zn).dtype
        Z = jnp.asarray(Z, dt_)
        zl, zh = jnp.asarray(zn[:-1], dt_), jnp.asarray(zn[1:], dt_)
        as_ = lambda a: jnp.asarray(a, dt_)
        return cls(
            zl - Z[0],
            Z[1] - zh,
            as_(np.diff(zn)),
            as_(in_lo),
            as_(in_hi),
            as_(first_lo),
            as_(first_hi),
            Z,
        )

    # ------------------------------------------------------------------ kinematics
    def displacements(self, x):
        """``(e_lo, e_hi)`` (m): each cap's axial displacement into the body, from the mean
        axial position of its end ring of shell nodes `x` ``(nt, nz, 3)`` (m)."""
        return jnp.stack([jnp.mean(x[:, 0, 2]) - self.Z[0], self.Z[1] - jnp.mean(x[:, -1, 2])])

    def fractions(self, e):
        """``(nz_f,)``: the fraction of each column the two caps have swept at displacements
        `e` ``(2,)`` (m); negative in the end column where a cap has moved outward."""
        u_lo = (e[0] - self.a_lo) / self.dz
        u_hi = (e[1] - self.a_hi) / self.dz
        f_lo = jnp.where(self.first_lo > 0, jnp.minimum(u_lo, 1.0), jnp.clip(u_lo, 0.0, 1.0))
        f_hi = jnp.where(self.first_hi > 0, jnp.minimum(u_hi, 1.0), jnp.clip(u_hi, 0.0, 1.0))
        return f_lo * self.in_lo + f_hi * self.in_hi

    def slopes(self, e):
        """``(nz_f, 2)``: ``d f / d e`` (1/m) of each column's swept fraction for each cap."""
        u_lo = (e[0] - self.a_lo) / self.dz
        u_hi = (e[1] - self.a_hi) / self.dz
        s_lo = jnp.where(self.first_lo > 0, u_lo < 1.0, (u_lo > 0.0) & (u_lo < 1.0))
        s_hi = jnp.where(self.first_hi > 0, u_hi < 1.0, (u_hi > 0.0) & (u_hi < 1.0))
        s = jnp.stack([s_lo * self.in_lo, s_hi * self.in_hi], axis=-1)
        return s / self.dz[:, None]

    def fraction_step(self, e, de):
        """``fractions(e + de) - fractions(e)`` without the rounding of ``e + de`` where
        both lie inside a column's linear range (in float32 the difference of two rounded
        fractions would quantise the wall velocity)."""
        out = 0.0
        for k, (a, first, inside) in enumerate(
            ((self.a_lo, self.first_lo, self.in_lo), (self.a_hi, self.first_hi, self.in_hi))
        ):
            u0 = (e[k] - a) / self.dz
            du = de[k] / self.dz
            u1 = u0 + du
            hi = jnp.maximum(u1 - 1.0, 0.0) - jnp.maximum(u0 - 1.0, 0.0)
            lo = jnp.maximum(-u1, 0.0) - jnp.maximum(-u0, 0.0)
            out = out + (du - hi + jnp.where(first > 0, 0.0, lo)) * inside
        return out

    def areas(self, A_rows, e):
        """The columns' areas (m^2) with the caps at `e` (m): the rows' column areas
        `A_rows` ``(nz_f,)`` (m^2) times the fraction the body still spans."""
        return A_rows * (1.0 - self.fractions(e))

    def area_step(self, A_rows, dA_rows, e, de):
        """``areas(A_rows + dA_rows, e + de) - areas(A_rows, e)`` (m^2), compensated."""
        return dA_rows * (1.0 - self.fractions(e)) - (A_rows + dA_rows) * self.fraction_step(e, de)

    @staticmethod
    def gradients(x):
        """``(2, nt, nz, 3)``: ``d e / d x`` of the two caps' displacements (1/n_theta on
        the end rings' axial components, signed into the body)."""
        g = jnp.zeros((2,) + x.shape, x.dtype)
        n = x.shape[0]
        g = g.at[0, :, 0, 2].set(1.0 / n)
        return g.at[1, :, -1, 2].set(-1.0 / n)
