"""A moving embedded boundary r = R(z, t) in a 2D axisymmetric finite-volume fluid.

The shell is seen by the fluid as a body of revolution whose radius in each axial column of
the fluid grid is the *equivalent radius* ``R_j(t)`` (the radius of the circle with the
body's mean section in that column). The body occupies ``r < R_j`` in column ``j``, over the
axial part of the column it spans (all of it but in the end caps' columns); the fluid
occupies the rest. The scheme is the conservative cut-cell method of
the level-set sharp-interface solvers (Meyer, Devesa, Hickel, Hu & Adams, J. Comput. Phys.
229, 2010; Hu, Khoo, Adams & Huang, J. Comput. Phys. 219, 2006; JAX-Fluids, Bezgin, Schmidt &
Adams, Comput. Phys. Commun. 282, 2023), specialised to a boundary that is a cylinder in each
column, so every geometric quantity is exact and closed-form:

- the fluid fraction of a cell, ``phi = (r+^2 - clip(R, r-, r+)^2) / (r+^2 - r-^2)``;
- the apertures of the radial faces (1 outside the body, closed over the spanned part
  inside) and of the axial faces (the annulus outside the largest radius of the bodies that
  reach the face), and the *step* walls where two columns of different radius meet;
- the wall area ``R_j L_j`` (per radian, ``L_j`` the span) in the cut cell of each column;
- an end cap inside its column: an axial wall over ``r < R_j`` that moves with the cap, with
  its own wall Riemann problem in each cell it crosses (a cap on a face lies at the start of
  the next column's gap, so the caps are always such walls).

Conserved quantities are stored as cell averages ``U``; the update acts on the extensive
amounts ``Q = phi V U``, so a moving wall changes the cell volume while the wall flux carries
no mass (impermeable), only the pressure force and its work: momentum ``+p* A_w`` radially and
energy ``+p* w A_w``, where ``p*`` solves the wall Riemann problem in the acoustic
(two-shock, linearised) approximation ``p* = p + rho c (w - u_r)``, bounded below by the
material's cavitation cutoff. The pressure source of the radial momentum uses the same face
and wall areas, so a uniform state at rest stays at rest to round-off whatever R is. In the
``"flux"`` wall model (mode (a)) ``u_r`` is the cut cell's volume outflow through its open
faces per unit wall area instead of its velocity, so ``rho c`` acts on the cut cell's
compression and not on the near field's decay between the wall and the cell centre, and
the θ and z step walls take the cell's pressure (see :func:`embedded_rhs`).

Small and newly uncovered cells are handled by conservative *mixing* (Hu et al. 2006): in
each column, every cell inside or just cut by the body whose fluid fraction is below
`phi_mix` is pooled with the first cell outward with ``phi >= phi_mix``; in a cap's column a
small cell (the fluid between the cap and the column's outer face) is pooled axially with
the cell beyond that face. The pool's extensive amounts are shared as one average state.
Mass, momentum and energy are conserved exactly, cells that become covered hand their
content to the pool, and the time step is that of full cells. Cells inside the body hold
the pool state (a zero-gradient ghost value for the reconstruction, whose flux through
closed faces is zero; see :func:`ghost_fill`).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jax import lax

from ..fluid.boundary import pad, padded_metrics
from ..fluid.solver import polar_sources
from ..grid import Grid

__all__ = [
    "ColumnBody",
    "EmbeddedGeometry",
    "as_body",
    "embedded_geometry",
    "embedded_rhs",
    "mix",
    "mix_increment",
    "polar_geometry",
    "wall_pressure",
]


class ColumnBody(eqx.Module):
    """The body as the fluid sees it, one cylinder per axial column ``j``: radius `R`
    ``(nz,)`` (m; 0 where there is no body) and the gaps `g_lo`, `g_hi` ``(nz,)`` (-) between
    the column's low / high face and the body's ends, as fractions of the column width. The
    gaps are 0 where the body reaches the face; a column with ``g_hi > 0`` holds the body's
    high end cap, an axial wall at ``z_{j+1} - g_hi dz_j`` with the fluid on its +z side (and
    ``g_lo > 0`` the low cap, fluid on its -z side)."""

    R: jax.Array
    g_lo: jax.Array
    g_hi: jax.Array


def as_body(body) -> ColumnBody:
    """A :class:`ColumnBody` from itself or from column radii alone (no gaps: the body fills
    its columns and its ends are steps on the fluid's faces)."""
    if isinstance(body, ColumnBody):
        return body
    R = jnp.asarray(body)
    z = jnp.zeros_like(R)
    return ColumnBody(R, z, z)


class EmbeddedGeometry(eqx.Module):
    """Cut-cell geometry of one body position (per-radian areas and volumes, m^2 / m^3).

    Shapes for a grid ``(nr, nz)``: `phi` ``(nr, nz)``; `ap_r` ``(nr+1, nz)``; `ap_z`
    ``(nr, nz+1)``; `blk_lo` / `blk_hi` ``(nr, nz)`` the fractions of a cell's low / high
    z-face closed by a body the cell's fluid touches there (the neighbour column's, a
    staircase step); `wall_area` ``(nr, nz)`` the radial wall in cut cells; `cut` ``(nr, nz)``
    one-hot per body column; `R` ``(nz,)`` (m); `cap_area` ``(nr, nz)`` the axial wall of an
    end cap inside a column; `cap_dir` ``(nz,)`` +1 in the high cap's column (fluid on the
    cap's +z side), -1 in the low cap's, 0 elsewhere.
    """

    phi: jax.Array
    ap_r: jax.Array
    ap_z: jax.Array
    blk_lo: jax.Array
    blk_hi: jax.Array
    wall_area: jax.Array
    cut: jax.Array
    R: jax.Array
    cap_area: jax.Array
    cap_dir: jax.Array
    ap_t: jax.Array | None = None
    blk_tlo: jax.Array | None = None
    blk_thi: jax.Array | None = None

    @property
    def apertures(self):
        """The face apertures, one array per grid axis."""
        if self.ap_t is None:
            return (self.ap_r, self.ap_z)
        return (self.ap_r, self.ap_t, self.ap_z)


def embedded_geometry(grid, body) -> EmbeddedGeometry:
    """Geometry of a :class:`ColumnBody` (or of column radii `R` ``(nz,)``, m, alone).

    In column ``j`` the body is the cylinder ``r < R_j`` over the axial fraction
    ``ell_j = 1 - g_lo - g_hi`` of the column, so a cell's fluid fraction is
    ``1 - ell_j c_ij`` with ``c_ij`` the part of its ring inside ``R_j``; its radial faces
    inside ``R_j`` are closed over ``ell_j``; an axial face is closed up to the largest
    radius of the columns whose body reaches it; an end cap inside a column is an axial
    wall over ``r < R_j``. With no gaps this is the plain staircase of columns. On a 3D
    polar grid, see :func:`polar_geometry`."""
    if grid.geometry == "polar":
        return polar_geometry(grid, body)
    b = as_body(body)
    R = b.R
    r = grid.nodes[0]
    rm, rp = r[:-1, None], r[1:, None]
    dz = grid.widths(1)[None, :]
    ring = rp**2 - rm**2
    has = R > 0
    zero = jnp.zeros_like(R)
    ell = jnp.where(has, 1.0 - b.g_lo - b.g_hi, 0.0)
    reach_lo = has & (b.g_lo <= 0)
    reach_hi = has & (b.g_hi <= 0)

    def covered(Rc):
        # exact 0 and 1 outside the cut ring: a fused multiply-add rounds the clipped
        # numerator apart from `ring`, which left covered cells 1 ulp of fluid (6e-8 in
        # float32) and their axial faces an aperture of that size
        Rc = Rc[None, :]
        c = (jnp.clip(Rc, rm, rp) ** 2 - rm**2) / ring
        return jnp.where(Rc >= rp, 1.0, jnp.where(Rc <= rm, 0.0, c))

    cR = covered(R)
    phi = 1.0 - ell[None, :] * cR
    ap_r = 1.0 - ell[None, :] * (r[:, None] <= R[None, :]).astype(r.dtype)
    # face f lies between columns f-1 and f: closed up to the larger radius of the bodies
    # that reach it
    Rh = jnp.where(reach_hi, R, zero)
    Rl = jnp.where(reach_lo, R, zero)
    z1 = jnp.zeros((1,), R.dtype)
    rho_f = jnp.maximum(jnp.concatenate([z1, Rh]), jnp.concatenate([Rl, z1]))
    cf = covered(rho_f)
    ap_z = 1.0 - cf
    blk_lo = jnp.maximum(cf[:, :-1] - reach_lo[None, :] * cR, 0.0)
    blk_hi = jnp.maximum(cf[:, 1:] - reach_hi[None, :] * cR, 0.0)
    cut = ((R[None, :] >= rm) & (R[None, :] < rp) & has[None, :] & (ell[None, :] > 0)).astype(
        r.dtype
    )
    wall_area = cut * R[None, :] * ell[None, :] * dz
    cap_dir = jnp.where(has & (b.g_hi > 0), 1, jnp.where(has & (b.g_lo > 0), -1, 0)).astype(r.dtype)
    cap_area = 0.5 * cR * ring * jnp.abs(cap_dir)[None, :]
    return EmbeddedGeometry(phi, ap_r, ap_z, blk_lo, blk_hi, wall_area, cut, R, cap_area, cap_dir)


def polar_geometry(grid, body) -> EmbeddedGeometry:
    """Cut-cell geometry on a 3D polar grid ``(r, θ, z)`` of a body that is, in each sector
    column ``(θ_k, z_j)``, the cylinder sector ``r < R_kj`` (`body` a :class:`ColumnBody`
    whose fields are ``(nθ, nz)``, or the radii alone).

    Each sector column is the axisymmetric column of :func:`embedded_geometry` (per radian),
    scaled by its angle ``Δθ_k``. The θ face between sectors ``k-1`` and ``k`` is a flat
    strip, closed up to the larger of their radii (over the axial fraction the bodies span);
    the part a cell's fluid touches beyond its own body is a step wall, the θ analogue of the
    axial staircase. The θ axis is periodic (the neighbour of the first sector is the last)
    if it spans 2π, else its end faces are symmetry planes (the neighbour is the sector
    itself)."""
    b = as_body(body)
    g2 = Grid((grid.nodes[0], grid.nodes[2]), "axisymmetric")
    gmap = jax.vmap(lambda R, lo, hi: embedded_geometry(g2, ColumnBody(R, lo, hi)))
    shp = jnp.shape(b.R)
    col = gmap(b.R, jnp.broadcast_to(b.g_lo, shp), jnp.broadcast_to(b.g_hi, shp))
    dth = grid.widths(1)
    sec = lambda a: jnp.moveaxis(a, 0, 1)  # (nθ, nr, ...) -> (nr, nθ, ...)
    R = b.R
    has = R > 0
    ell = jnp.where(has, 1.0 - jnp.broadcast_to(b.g_lo, shp) - jnp.broadcast_to(b.g_hi, shp), 0)
    th = grid.nodes[1]
    periodic = jnp.abs(th[-1] - th[0] - 2 * jnp.pi) < 1e-6
    prev = lambda a, first: jnp.concatenate([first, a[:-1]], axis=0)
    R_prev = jnp.where(periodic, prev(R, R[-1:]), prev(R, R[:1]))
    e_prev = jnp.where(periodic, prev(ell, ell[-1:]), prev(ell, ell[:1]))
    # face k between sectors k-1 and k; face nθ is face 0 (periodic) or the end's mirror
    R_face = jnp.maximum(R_prev, R)
    e_face = jnp.maximum(e_prev, ell)
    R_face = jnp.concatenate([R_face, jnp.where(periodic, R_face[:1], R[-1:])], axis=0)
    e_face = jnp.concatenate([e_face, jnp.where(periodic, e_face[:1], ell[-1:])], axis=0)
    r = grid.nodes[0]
    rm, rp = r[:-1, None, None], r[1:, None, None]

    def lin(Rc):  # the part of a θ face [r-, r+] below Rc
        return (jnp.clip(Rc[None], rm, rp) - rm) / (rp - rm)

    closed_face = e_face[None] * lin(R_face)
    own = ell[None] * lin(R)
    ap_t = 1.0 - closed_face
    blk_tlo = jnp.maximum(closed_face[:, :-1] - own, 0.0)
    blk_thi = jnp.maximum(closed_face[:, 1:] - own, 0.0)
    per_rad = dth[None, :, None]
    return EmbeddedGeometry(
        phi=sec(col.phi),
        ap_r=sec(col.ap_r),
        ap_z=sec(col.ap_z),
        blk_lo=sec(col.blk_lo),
        blk_hi=sec(col.blk_hi),
        wall_area=sec(col.wall_area) * per_rad,
        cut=sec(col.cut),
        R=R,
        cap_area=sec(col.cap_area) * per_rad,
        cap_dir=col.cap_dir,
        ap_t=ap_t,
        blk_tlo=blk_tlo,
        blk_thi=blk_thi,
    )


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
    """Cells inside the body take their column's cut-cell state: a zero-gradient ghost for
    the reconstruction of the cut cell's open faces (the wall's own flux is the wall
    Riemann problem's, and the closed faces carry none).

    Not mirrored about the wall velocity `w` ``(nz,)`` (m/s, kept for the signature): a
    mirrored ghost steepens the velocity profile the cut cell's reconstruction sees. On the
    expanding polar body of ``tests/coupling/test_embedded_polar.py`` (``p - p0 = rho c w``,
    at ct/R = 0.05) mirrored ghosts gave 0.9275 with mode (a)'s flux wall model and 1.0034
    with mode (b)'s; zero-gradient ones give 1.0008 and 1.0043. A mirror also depends on
    which cells count as covered, and the geometry's rounding leaves some with a fluid
    fraction of one ulp: that choice would follow the compiler's fused multiply-adds."""
    del w
    qc = cut_state(q, geo)
    inside = geo.phi <= 0.0
    return jnp.where(inside[None], qc[:, None], q)


def cap_velocity(geo: EmbeddedGeometry, w_cap):
    """Axial velocity (m/s, +z) of the cap wall in each column ``(nz,)``, from the low and
    high caps' velocities `w_cap` ``(2,)``."""
    w_cap = jnp.asarray(w_cap, geo.R.dtype)
    return jnp.where(geo.cap_dir > 0, w_cap[1], jnp.where(geo.cap_dir < 0, w_cap[0], 0.0))


def embedded_rhs(
    solver,
    U,
    t,
    geo: EmbeddedGeometry,
    w,
    w_cap=(0.0, 0.0),
    outer=False,
    wall_model="riemann",
    with_wall=False,
    phi_mix=0.5,
):
    """``(dQ/dt, e_in, power)``: the rate of the extensive amounts (per radian) of the fluid
    outside the body, shape of `U`, the energy inflow through the domain's faces and the
    power the moving walls put into the fluid (both W per radian). With `outer`, also the
    fluxes through the domain's outer radial face ``(n_var, n_z)`` (per radian, outward).

    `solver` is a 2D axisymmetric :class:`~jaximplode.fluid.solver.FluidSolver` (amounts
    per radian) or a 3D polar one (physical amounts, with ``(nθ, nz)`` sector columns); `w`
    the radial wall velocity of each column (m/s, along +r); `w_cap` the axial velocities of
    the low and high end caps (m/s, along +z), walls inside their columns.

    `wall_model` sets the fluid velocity ``u`` of the moving radial wall's Riemann problem
    ``p* = p + rho c (w - u)``: ``"riemann"`` the cut cell's radial velocity (the default);
    ``"cell"`` the wall's own (so ``p*`` is the cut cell's pressure); ``"flux"`` the volume
    outflow through the open faces of the cut cell's mixing pool (threshold `phi_mix`) per
    unit wall area, so that ``rho c`` acts on the pool's compression rate and not on the near
    field's decay between the wall and the cell centre, and the step walls of the θ and z
    staircases take the cell's pressure (see ``docs/method/mode-a.md``). With
    `with_wall`, the wall pressure of each column (Pa) is appended to the returned tuple.
    """
    model, grid = solver.model, solver.grid
    nd = grid.ndim
    # the staircases' step walls stand for a smooth wall the flow slides along: with the
    # flux model they take the cell's pressure, without rho c times the tangential flow
    slip = 0.0 if wall_model == "flux" else 1.0
    q = model.cons_to_prim(U)
    q = ghost_fill(model, q, geo, w)
    dQ = jnp.zeros_like(U)
    e_in = jnp.zeros((), U.dtype)
    out_volume = jnp.zeros_like(U[0])
    aps = geo.apertures
    for a in range(nd):
        ax = a + 1
        n = grid.shape[a]
        qp = pad(model, q, ax, solver.boundaries[a], t)
        xc, h = padded_metrics(grid.nodes[a])
        bshape = [1] * (nd + 1)
        bshape[ax] = n + 4
        wL, wR = solver.reconstruction(
            model.to_partial(qp), xc.reshape(bshape), h.reshape(bshape), ax
        )
        qL, qR = model.from_partial(wL), model.from_partial(wR)
        qL, qR = solver.admissible_faces(qL, qR, qp, ax, n)
        F, uf = solver.riemann(model, qL, qR, a)
        AF = (grid.face_areas(a) * aps[a])[None] * F
        if wall_model == "flux":
            Vf = grid.face_areas(a) * aps[a] * uf
            out_volume = out_volume + (
                lax.slice_in_dim(Vf, 1, n + 1, axis=a) - lax.slice_in_dim(Vf, 0, n, axis=a)
            )
        if a == 0:
            F_outer = lax.index_in_dim(AF, n, axis=ax, keepdims=False)
        e_in = e_in + jnp.sum(
            lax.index_in_dim(AF[model.i_E], 0, axis=a, keepdims=False)
            - lax.index_in_dim(AF[model.i_E], n, axis=a, keepdims=False)
        )
        dQ = dQ - (lax.slice_in_dim(AF, 1, n + 1, axis=ax) - lax.slice_in_dim(AF, 0, n, axis=ax))
    iu, iv, iE = model.i_mom, model.i_mom + nd - 1, model.i_E
    p = q[iE]
    a0 = grid.face_areas(0) * geo.ap_r
    dQ = dQ.at[iu].add(p * (a0[1:] - a0[:-1] - geo.wall_area))
    if geo.ap_t is not None:
        full = grid.face_areas(0)
        vol = grid.volumes()
        dQ = dQ + polar_sources(model, q, (full[1:] - full[:-1]) / vol) * (vol * geo.phi)[None]
        # the θ staircase's step walls, at rest along θ (they move radially)
        it = model.i_mom + 1
        at = grid.face_areas(1)
        pt_hi = wall_pressure(model, q, 0.0, -slip * q[it])
        pt_lo = wall_pressure(model, q, 0.0, slip * q[it])
        dQ = dQ.at[it].add(-pt_hi * geo.blk_thi * at + pt_lo * geo.blk_tlo * at)
    # the moving wall of each column: pressure force and its work, no mass
    qc = cut_state(q, geo)
    if wall_model == "riemann":
        un = qc[iu]
    elif wall_model == "cell":
        un = w
    else:
        # the outflow of the cut cell's mixing pool (one state: its inner faces cancel)
        pool = _mix_masks(geo, phi_mix)[2]
        A_w = jnp.sum(geo.wall_area, axis=0)
        D = jnp.sum(jnp.where(pool, out_volume, 0.0), axis=0)
        un = jnp.where(A_w > 0, D / jnp.where(A_w > 0, A_w, 1.0), qc[iu])
    pw_col = wall_pressure(model, qc, w, un)
    pw = pw_col[None]
    dQ = dQ.at[iu].add(pw * geo.wall_area)
    dQ = dQ.at[iE].add(pw * w[None] * geo.wall_area)
    power = jnp.sum(pw * w[None] * geo.wall_area)
    # the end caps inside their columns: axial walls moving at w_cap, normal n = cap_dir
    # into the fluid, each cell's wall Riemann problem with its own state
    n = geo.cap_dir[None]
    wn = n * cap_velocity(geo, w_cap)[None]
    pc = wall_pressure(model, q, wn, n * q[iv])
    dQ = dQ.at[iv].add(n * pc * geo.cap_area)
    dQ = dQ.at[iE].add(pc * wn * geo.cap_area)
    power = power + jnp.sum(pc * wn * geo.cap_area)
    # step walls (the staircase between columns, caps on a face), at rest along z
    az = grid.face_areas(nd - 1)
    # a wall on a cell's high face has its fluid-side normal along -z, and vice versa
    p_hi = wall_pressure(model, q, 0.0, -slip * q[iv])
    p_lo = wall_pressure(model, q, 0.0, slip * q[iv])
    dQ = dQ.at[iv].add(-p_hi * geo.blk_hi * az + p_lo * geo.blk_lo * az)
    res = (dQ, e_in, power) + ((F_outer,) if outer else ())
    return res + ((pw_col,) if with_wall else ())


def extensive(grid, geo, U):
    return U * (grid.volumes() * geo.phi)[None]


def _to_next(a):
    """``out[..., j+1] = a[..., j]`` (zero in the first column)."""
    return jnp.concatenate([jnp.zeros_like(a[..., :1]), a[..., :-1]], axis=-1)


def _to_prev(a):
    """``out[..., j-1] = a[..., j]`` (zero in the last column)."""
    return jnp.concatenate([a[..., 1:], jnp.zeros_like(a[..., :1])], axis=-1)


def _mix_masks(geo, phi_mix):
    cdir = geo.cap_dir[None]
    small = geo.phi < phi_mix
    to_hi = small & (cdir > 0)
    to_lo = small & (cdir < 0)
    big = (geo.phi >= phi_mix) | (cdir != 0)
    n_big = big.astype(jnp.int32)
    pool = (jnp.cumsum(n_big, axis=0) - n_big) == 0  # up to and including the first big cell
    return to_hi, to_lo, pool, pool & big


def mix(grid, geo, Q, phi_mix=0.5):
    """Cell averages from extensive amounts `Q`, pooling small and covered cells (see the
    module docstring). Returns ``(U, Q)`` with `Q` redistributed.

    In an end cap's column a small cell is the fluid between the cap and the column's outer
    face, so it is pooled axially, with the cell beyond that face (which has no body); in
    the other columns, radially outwards."""
    U, Q, _ = _mix(grid, geo, Q, phi_mix)
    return U, Q


def _mix(grid, geo, Q, phi_mix):
    vol = grid.volumes() * geo.phi
    to_hi, to_lo, pool, _ = _mix_masks(geo, phi_mix)
    moved = to_hi | to_lo
    Qa = jnp.where(moved[None], 0.0, Q) + _to_next(jnp.where(to_hi[None], Q, 0.0))
    Qa = Qa + _to_prev(jnp.where(to_lo[None], Q, 0.0))
    Va = jnp.where(moved, 0.0, vol) + _to_next(jnp.where(to_hi, vol, 0.0))
    Va = Va + _to_prev(jnp.where(to_lo, vol, 0.0))
    Qp = jnp.sum(jnp.where(pool[None], Qa, 0.0), axis=1)
    Vp = jnp.sum(jnp.where(pool, Va, 0.0), axis=0)
    # a column the body closes completely has no fluid: its cells hold the domain's mean
    # state, admissible and finite, which no open face ever sees
    U_mean = jnp.sum(Q, axis=tuple(range(1, Q.ndim))) / jnp.sum(vol)
    U_mean = U_mean.reshape((-1,) + (1,) * (Qp.ndim - 1))
    Up = jnp.where(Vp[None] > 0, Qp / jnp.where(Vp > 0, Vp, 1.0)[None], U_mean)
    safe = jnp.where(Va > 0, Va, 1.0)
    U = jnp.where(pool[None], Up[:, None], Qa / safe[None])
    U = jnp.where(to_hi[None], _to_prev(U), U)
    U = jnp.where(to_lo[None], _to_next(U), U)
    return U, U * vol[None], (vol, to_hi, to_lo, pool)


def mix_increment(grid, geo, U0, vol0, D, phi_mix=0.5):
    """:func:`mix` of ``Q = U0 vol0 + D`` (cell averages `U0` on the volumes `vol0` of the
    step's start, m^3 per radian, and the increment `D` of the extensive amounts), returning
    ``(U, D)`` with the increment redistributed.

    Computed in compensated form: each mixing group (a pool, or a cap cell and the cell it
    is handed to) is written about a reference state ``U_ref``, its destination's ``U0``,
    so ``Q = U_ref vol0 + E`` and, the mixing being linear,

        ``U = U_ref + (U_ref M(vol0 - vol) + M(E)) / V``,

    with ``M`` the pooling and ``V`` the group's volume: the same in real arithmetic as
    ``M(Q) / V``, but exactly ``U0`` where nothing flows and no volume changes, and rounded
    once, at the end. In float32 the round trip through the extensive amounts moved the
    water's density by a rounding unit (135 Pa) in about one cell of three each step
    (measured), a drift that SSP-RK3's stages then accumulate; in a pool of several cells
    (a cut cell below `phi_mix`) the pooled average ``sum(Q) / sum(V)`` rounded every stage
    even at rest (8 quanta, 1 kPa, in 400 steps on 3.81 mm cells, against 2 with cut cells
    that are not pooled; ``tests/coupling/test_float32.py``)."""
    vol = grid.volumes() * geo.phi
    to_hi, to_lo, pool, first = _mix_masks(geo, phi_mix)
    # the pool's destination is the first big cell of its column
    U_dest = jnp.sum(jnp.where(first[None], U0, 0.0), axis=1, keepdims=True)
    U_ref = jnp.where(pool[None], U_dest, U0)
    # a cap cell handed to the next (previous) column takes its receiver's reference
    U_ref = jnp.where(to_hi[None], _to_prev(U_ref), U_ref)
    U_ref = jnp.where(to_lo[None], _to_next(U_ref), U_ref)
    E = (U0 - U_ref) * vol0[None] + D
    dU = U_ref * _mix(grid, geo, (vol0 - vol)[None], phi_mix)[0] + _mix(grid, geo, E, phi_mix)[0]
    U = U_ref + dU
    # the redistributed increment, ``U vol - U0 vol0``, without cancelling the states
    D_out = (U_ref - U0 + dU) * vol[None] + U0 * (vol - vol0)[None]
    # a column the body closes completely has no fluid and no reference: its cells keep
    # their admissible start state, which no open face sees, and hold no amounts (as in
    # mix, whose pool of no volume holds none)
    closed = pool & (jnp.sum(jnp.where(pool, vol, 0.0), axis=0, keepdims=True) <= 0)
    U = jnp.where(closed[None], U0, U)
    return U, jnp.where(closed[None], -U0 * vol0[None], D_out)
