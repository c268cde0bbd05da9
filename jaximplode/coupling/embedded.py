"""A moving embedded boundary r = R(z, t) in a 2D axisymmetric finite-volume fluid.

The shell is seen by the fluid as a body of revolution whose radius in each axial column of
the fluid grid is the *equivalent radius* ``R_j(t)`` (the radius of the circle with the area
enclosed by the shell's outer surface at that station). The body occupies ``r < R_j`` in
column ``j``; the fluid occupies the rest. The scheme is the conservative cut-cell method of
the level-set sharp-interface solvers (Meyer, Devesa, Hickel, Hu & Adams, J. Comput. Phys.
229, 2010; Hu, Khoo, Adams & Huang, J. Comput. Phys. 219, 2006; JAX-Fluids, Bezgin, Schmidt &
Adams, Comput. Phys. Commun. 282, 2023), specialised to a boundary that is a cylinder in each
column, so every geometric quantity is exact and closed-form:

- the fluid fraction of a cell, ``phi = (r+^2 - clip(R, r-, r+)^2) / (r+^2 - r-^2)``;
- the apertures of the radial faces (1 outside the body, 0 inside) and of the axial faces
  (the annulus outside ``max(R_j, R_j+1)``), and the *step* walls where two columns of
  different radius meet (the end caps are such steps);
- the wall area ``R_j dz_j`` (per radian) in the cut cell of each column.

Conserved quantities are stored as cell averages ``U``; the update acts on the extensive
amounts ``Q = phi V U``, so a moving wall changes the cell volume while the wall flux carries
no mass (impermeable), only the pressure force and its work: momentum ``+p* A_w`` radially and
energy ``+p* w A_w``, where ``p*`` solves the wall Riemann problem in the acoustic
(two-shock, linearised) approximation ``p* = p + rho c (w - u_r)``, bounded below by the
material's cavitation cutoff. The pressure source of the radial momentum uses the same face
and wall areas, so a uniform state at rest stays at rest to round-off whatever R is.

Small and newly uncovered cells are handled by conservative *mixing* (Hu et al. 2006): in
each column, every cell inside or just cut by the body whose fluid fraction is below
`phi_mix` is pooled with the first cell outward with ``phi >= phi_mix``; the pool's extensive
amounts are shared as one average state. Mass, momentum and energy are conserved exactly,
cells that become covered hand their content to the pool, and the time step is that of full
cells. Cells inside the body hold the pool state (a ghost value for the reconstruction, whose
flux through closed faces is zero), mirrored about the wall velocity.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jax import lax

from ..fluid.boundary import pad, padded_metrics

__all__ = ["EmbeddedGeometry", "embedded_geometry", "embedded_rhs", "mix", "wall_pressure"]


class EmbeddedGeometry(eqx.Module):
    """Cut-cell geometry of one body position (per-radian areas and volumes, m^2 / m^3).

    Shapes for a grid ``(nr, nz)``: `phi` ``(nr, nz)``; `ap_r` ``(nr+1, nz)``; `ap_z`
    ``(nr, nz+1)``; `blk_lo` / `blk_hi` ``(nr, nz)`` the fractions of a cell's low / high
    z-face closed by the neighbour column's body; `wall_area` ``(nr, nz)`` nonzero in cut
    cells; `cut` ``(nr, nz)`` one-hot per body column; `R` ``(nz,)`` (m).
    """

    phi: jax.Array
    ap_r: jax.Array
    ap_z: jax.Array
    blk_lo: jax.Array
    blk_hi: jax.Array
    wall_area: jax.Array
    cut: jax.Array
    R: jax.Array


def embedded_geometry(grid, R) -> EmbeddedGeometry:
    """Geometry for column radii `R` ``(nz,)`` (m; 0 where there is no body)."""
    r = grid.nodes[0]
    rm, rp = r[:-1, None], r[1:, None]
    dz = grid.widths(1)[None, :]
    R2 = R[None, :]
    ring = rp**2 - rm**2

    def clipped_sq(Rc):
        return jnp.clip(Rc, rm, rp) ** 2

    phi = (rp**2 - clipped_sq(R2)) / ring
    ap_r = (r[:, None] > R2).astype(r.dtype)
    Rpad = jnp.concatenate([jnp.zeros((1,), R.dtype), R, jnp.zeros((1,), R.dtype)])
    Rlo, Rhi = Rpad[:-1][None, :], Rpad[1:][None, :]  # (1, nz+1): columns either side of a face
    ap_z = (rp**2 - clipped_sq(jnp.maximum(Rlo, Rhi))) / ring
    own = clipped_sq(R2)
    nb_hi = clipped_sq(Rpad[2:][None, :])  # the body of column j+1
    nb_lo = clipped_sq(Rpad[:-2][None, :])  # the body of column j-1
    blk_hi = jnp.maximum(nb_hi - own, 0.0) / ring
    blk_lo = jnp.maximum(nb_lo - own, 0.0) / ring
    cut = ((R2 >= rm) & (R2 < rp) & (R2 > 0)).astype(r.dtype)
    wall_area = cut * R2 * dz
    return EmbeddedGeometry(phi, ap_r, ap_z, blk_lo, blk_hi, wall_area, cut, R)


def _cutoff(model):
    return jnp.max(jnp.stack([jnp.asarray(m.p_cut) for m in model.materials]))


def wall_pressure(model, q, w, normal_velocity):
    """Acoustic wall-Riemann pressure ``max(p + rho c (w - u_n), p_cut)`` (Pa): `q`
    primitives, `w` wall velocity and `normal_velocity` fluid velocity, both along the
    normal pointing into the fluid (m/s)."""
    rho = model.density(q)
    c = model.sound_speed_prim(q)
    p = q[model.i_E]
    return jnp.maximum(p + rho * c * (w - normal_velocity), _cutoff(model))


def cut_state(q, geo):
    """Primitive state of each column's cut cell, ``(nvar, nz)`` (the outermost cell's in
    columns without a body, so that every column holds an admissible state)."""
    qc = jnp.sum(q * geo.cut[None], axis=1)
    has = jnp.sum(geo.cut, axis=0) > 0
    return jnp.where(has[None], qc, q[:, -1, :])


def ghost_fill(model, q, geo, w):
    """Cells inside the body take their column's cut-cell state with the radial velocity
    mirrored about the wall velocity `w` ``(nz,)`` (m/s)."""
    qc = cut_state(q, geo)
    iu = model.i_mom
    qc = qc.at[iu].set(2.0 * w - qc[iu])
    inside = geo.phi <= 0.0
    return jnp.where(inside[None], qc[:, None, :], q)


def embedded_rhs(solver, U, t, geo: EmbeddedGeometry, w):
    """``(dQ/dt, e_in)``: the rate of the extensive amounts (per radian) of the fluid outside
    the body, shape of `U`, and the energy inflow through the domain's faces (W per radian).

    `solver` is a 2D axisymmetric :class:`~jaximplode.fluid.solver.FluidSolver`; `w` the
    wall velocity of each column (m/s, along +r).
    """
    model, grid = solver.model, solver.grid
    q = model.cons_to_prim(U)
    q = ghost_fill(model, q, geo, w)
    dQ = jnp.zeros_like(U)
    e_in = jnp.zeros((), U.dtype)
    aps = (geo.ap_r, geo.ap_z)
    for a in range(2):
        ax = a + 1
        n = grid.shape[a]
        qp = pad(model, q, ax, solver.boundaries[a], t)
        xc, h = padded_metrics(grid.nodes[a])
        bshape = [1, 1, 1]
        bshape[ax] = n + 4
        wL, wR = solver.reconstruction(
            model.to_partial(qp), xc.reshape(bshape), h.reshape(bshape), ax
        )
        qL, qR = model.from_partial(wL), model.from_partial(wR)
        qL, qR = solver._positivity_fallback(qL, qR, qp, ax, n)
        F, _ = solver.riemann(model, qL, qR, a)
        AF = (grid.face_areas(a) * aps[a])[None] * F
        e_in = e_in + jnp.sum(
            lax.index_in_dim(AF[model.i_E], 0, axis=a, keepdims=False)
            - lax.index_in_dim(AF[model.i_E], n, axis=a, keepdims=False)
        )
        dQ = dQ - (lax.slice_in_dim(AF, 1, n + 1, axis=ax) - lax.slice_in_dim(AF, 0, n, axis=ax))
    iu, iv, iE = model.i_mom, model.i_mom + 1, model.i_E
    p = q[iE]
    a0 = grid.face_areas(0) * geo.ap_r
    dQ = dQ.at[iu].add(p * (a0[1:] - a0[:-1] - geo.wall_area))
    # the moving wall of each column: pressure force and its work, no mass
    qc = cut_state(q, geo)
    pw = wall_pressure(model, qc, w, qc[iu])[None, :]
    dQ = dQ.at[iu].add(pw * geo.wall_area)
    dQ = dQ.at[iE].add(pw * w[None, :] * geo.wall_area)
    # step walls (caps and the staircase between columns), at rest along z
    az = grid.face_areas(1)
    # a wall on a cell's high face has its fluid-side normal along -z, and vice versa
    p_hi = wall_pressure(model, q, 0.0, -q[iv])
    p_lo = wall_pressure(model, q, 0.0, q[iv])
    dQ = dQ.at[iv].add(-p_hi * geo.blk_hi * az + p_lo * geo.blk_lo * az)
    return dQ, e_in


def extensive(grid, geo, U):
    return U * (grid.volumes() * geo.phi)[None]


def mix(grid, geo, Q, phi_mix=0.5):
    """Cell averages from extensive amounts `Q`, pooling small and covered cells (see the
    module docstring). Returns ``(U, Q)`` with `Q` redistributed."""
    vol = grid.volumes() * geo.phi
    big = (geo.phi >= phi_mix).astype(jnp.int32)
    pool = (jnp.cumsum(big, axis=0) - big) == 0  # up to and including the first big cell
    Qp = jnp.sum(jnp.where(pool[None], Q, 0.0), axis=1)
    Vp = jnp.sum(jnp.where(pool, vol, 0.0), axis=0)
    Up = Qp / Vp[None]
    safe = jnp.where(vol > 0, vol, 1.0)
    U = jnp.where(pool[None], Up[:, None, :], Q / safe[None])
    return U, U * vol[None]
