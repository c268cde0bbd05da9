"""The shell's node rows as the fluid's axial columns see them (mode (b)).

The fluid sees, in each of its axial columns, the area enclosed by the shell's mid-surface at
that station as a body of revolution of equivalent radius ``R_j = sqrt(A_j / pi)``; the rigid
end caps are the steps where the body ends. The row areas are the polygons of the rows' nodes
(:func:`station_areas`), their change over a step is taken without cancellation
(:func:`station_area_change`), and :func:`column_maps` interpolates them to the columns and
gives the work-conjugate map back to the rows. The mapping error between the shell's true
volume and the fluid's columns is measured and reported as the *leakage*.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ..shell.model import ShellModel

__all__ = ["column_maps", "station_area_change", "station_areas"]


def station_areas(shell: ShellModel, x):
    """Area (m^2) enclosed by the shell's mid-surface at each node row ``(n_z,)`` (the
    polygon of the row's nodes). The fluid sees the mid-surface, as the shell's own loads do
    (the predictor's equilibrium holds unchanged in the coupled run); the wall's own volume,
    pi D t per length (2 % of the section for D/t = 44), is not displaced."""
    xy = x[..., :2]
    nxt = jnp.roll(xy, -1, axis=0)
    return 0.5 * jnp.sum(xy[..., 0] * nxt[..., 1] - nxt[..., 0] * xy[..., 1], axis=0)


def _shoelace(a, b):
    an, bn = jnp.roll(a, -1, axis=0), jnp.roll(b, -1, axis=0)
    return 0.5 * jnp.sum(a[..., 0] * bn[..., 1] - an[..., 0] * b[..., 1], axis=0)


def station_area_change(x, d):
    """``station_areas(x + d) - station_areas(x)`` (m^2) for positions `x` and displacements
    `d` (m), from the shoelace form's expansion ``S(x, d) + S(d, x) + S(d, d)``: exact, and
    without the cancellation of the difference of two rounded areas (in float32 that
    difference quantises the wall velocity in steps of ~3 mm/s for one fluid step)."""
    xy, dd = x[..., :2], d[..., :2]
    return _shoelace(xy, dd) + _shoelace(dd, xy) + _shoelace(dd, dd)


def column_maps(z_nodes, z0, length, n_z):
    """Host-side maps between the shell's node rows (at ``z0 + k L/(n_z-1)``) and the fluid's
    axial columns: ``W_col (nzf, n_z)`` interpolates row areas linearly to column centres,
    ``W_row (n_z, nzf)`` is its length-weighted transpose, normalised (the row pressure that
    does the same work); columns ``j0 .. j1-1`` are inside the body, whose caps lie on fluid
    nodes."""
    zn = np.asarray(z_nodes, float)
    zc = 0.5 * (zn[1:] + zn[:-1])
    z0, L = float(z0), float(length)
    j0 = int(np.argmin(np.abs(zn - z0)))
    j1 = int(np.argmin(np.abs(zn - (z0 + L))))
    W_col = np.zeros((zc.size, n_z))
    for j in range(j0, j1):
        s = (zc[j] - z0) / L * (n_z - 1)
        k = min(int(np.floor(s)), n_z - 2)
        f = s - k
        W_col[j, k] += 1.0 - f
        W_col[j, k + 1] += f
    # the row loads are the work-conjugate (transpose) of the column areas, so the fluid and
    # the shell exchange exactly the work -sum_j p_j dV_j (a point interpolation instead fed
    # energy into row-scale breathing modes and went unstable)
    dz = np.diff(zn)
    WT = W_col.T * dz[None, :]
    W_row = WT / np.maximum(WT.sum(axis=1, keepdims=True), 1e-300)
    return W_col, W_row, j0, j1
