"""Two-way coupling of the Lagrangian shell and the 2D axisymmetric Eulerian fluid.

**Method.** The shell is a moving impermeable wall to the fluid, treated by the conservative
cut-cell embedded boundary of :mod:`jaximplode.coupling.embedded`: the fluid sees, in each of
its axial columns, the area enclosed by the shell's outer surface at that station as a body
of revolution of equivalent radius ``R_j = sqrt(A_j / pi)``; the rigid end caps are the steps
where the body ends. The wall pressure of each column (the wall-Riemann pressure the fluid
flux uses, so the work exchanged is the same on both sides) loads the shell; the shell's
non-axisymmetric motion carries the potential-flow added mass of the water
(:mod:`jaximplode.coupling.added_mass`). The air inside is the shell's adiabatic gas, whose
volume is the exact enclosed volume, so no air can leak into the water or vice versa.

**Why a cut-cell embedded boundary.** Penalty coupling (LS-DYNA's constrained
Lagrange-in-solid, used by the study) needs a penalty stiffness and leaks in proportion to
it; an immersed boundary smears the wall over a few cells and is not conservative. The
cut-cell method is conservative, sharp, its leakage is zero by construction, and with a
cylinder per column every geometric quantity is exact and differentiable in R. What remains
is the mapping error between the shell's true volume and the fluid's columns, measured and
reported as the *leakage* (:func:`volume_mismatch`).

**Time stepping (partitioned, explicit, staggered).** Per fluid step ``dt`` (the CFL step,
bounded by `n_sub` stable shell steps): the shell advances `n_sub` central-difference
sub-steps under the wall pressure of the fluid state at the start of the step; the new radii
give the wall velocity ``w = (R^{n+1} - R^n) / dt``, which keeps the swept volume exact; then
the fluid takes its SSP-RK3 step with the geometry at the stage times (linear in time) and the
extensive update + mixing. Explicit staggering is stable here because the fluid's added
impedance in one step, ``rho c dt``, is below the shell's areal mass ``rho_s t`` (0.25 for the
specimen at 2 mm cells); the lobe modes' added mass, which is larger than the shell mass, is
taken implicitly in the shell's mass matrix.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import results as RC
from ..fluid.solver import FluidSolver, FluidState
from ..shell.collapse import lobe_count_traced
from ..shell.dynamics import ShellState, _forces, kinetic_energy
from ..shell.model import ShellModel
from .added_mass import AddedMass
from .caps import CapColumns
from .confinement import ElasticConfinement
from .embedded import (
    EmbeddedGeometry,
    as_body,
    cut_state,
    embedded_geometry,
    embedded_rhs,
    mix,
    mix_increment,
    wall_pressure,
)

__all__ = [
    "CoupledSolver",
    "CoupledState",
    "advance_embedded",
    "area_load_force",
    "station_areas",
    "station_area_change",
    "column_maps",
]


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


def _impedance_kick(am: AddedMass, vh, f, h, G, K, axial=False):
    """``(M + M_a + h/2 C) v = (M + M_a) vh + h/2 f`` with ``C = G K G^T``: ``G`` holds the
    row-area gradients ``g_k = dA_k/dx`` (one row each) and ``K`` ``(nz, nz)`` the impedance
    between row area rates. Woodbury on the row-wise added-mass solve: ``G^T (M + M_a)^-1 G``
    is diagonal because each ``g_k`` lives on its own row. With `axial` the rows' mean
    axial velocities join as ``nz`` more rates (``K`` then ``(2 nz, 2 nz)``): the gradient
    of row ``k``'s is ``1/n_theta`` on its axial components, and the added mass is radial,
    so ``(M + M_a)^-1`` of it is ``1/(n_theta m)`` there and the product stays diagonal
    (closed forms below, no field per rate)."""
    y = am.kick(vh, f, h)
    u = am(G)
    alpha = jnp.sum(G * y, axis=(0, 2))
    beta = jnp.sum(G * u, axis=(0, 2))
    nt, nz = G.shape[:2]
    if axial:
        # (M + M_a)^-1 of each axial gradient (a rigid cap's ring moves as one: 1 / its mass)
        ua = am.constrain(jnp.zeros_like(y).at[..., 2].set(1.0 / (nt * am.mass)))[..., 2]
        alpha = jnp.concatenate([alpha, jnp.mean(y[..., 2], axis=0)])
        beta = jnp.concatenate([beta, jnp.sum(ua, axis=0) / nt])
    n = K.shape[0]
    hK = 0.5 * h * K
    coef = jnp.linalg.solve(jnp.eye(n, dtype=K.dtype) + hK * beta[None, :], hK @ alpha)
    out = y - coef[None, :nz, None] * u
    if axial:
        out = out.at[..., 2].add(-coef[None, nz:] * ua)
    return am.constrain(out)


def _rates(G, v, axial=False):
    r = jnp.sum(G * v, axis=(0, 2))
    if not axial:
        return r
    return jnp.concatenate([r, jnp.mean(v[..., 2], axis=0)])


def shell_substep(model: ShellModel, s: ShellState, load, h, am: AddedMass, p_cut, x_lo=None):
    """One central-difference step of the shell (as :func:`jaximplode.shell.dynamics.step`)
    under a :class:`StationLoad`, with the water's added mass for the lobe modes and the
    fluid's acoustic impedance implicit, in exactly the form the fluid's wall flux has:
    column ``j`` presses with ``J_j + Z_j w_j``, ``w_j = (dA_j/dt) / (2 pi R_j)`` the rate of
    its equivalent radius, ``A_j = sum_k W[j, k] A_k``. So the impedance force on the shell is
    ``-G K G^T v`` with ``K = W^T diag(Z_j dz_j / (2 pi R_j)) W`` (work-conjugate to the
    fluid's; a row-lumped impedance on the nodes' mean radial velocity instead dissipated
    more than the fluid received and, once the section was lobed, fed the shell energy the
    fluid never gave, measured).

    A column whose wall pressure would fall below the cutoff `p_cut` (Pa) is redone at the
    cutoff and without impedance: the water cannot hold tension.

    With `x_lo` (m, the positions' low-order part; the true positions are ``s.x + x_lo``) the
    position update is compensated (Kahan summation) and the new low-order part is returned
    with the state: in float32 a sub-step's displacement near collapse onset is below the
    positions' rounding unit (3e-8 m at z = 0.3 m, 2e-9 m at r = 19 mm), so the plain sum
    rounds it away and the slow pre-collapse creep is frozen or exaggerated. The strains are
    then those of the true positions too (:meth:`ShellModel.strains` with `x_lo`)."""
    dz = load.dz
    caps = getattr(load, "caps", None)
    axial = caps is not None  # the rows' axial velocities as more rates (static)

    def kmat(x, Z):
        A = load.column_areas(model, x)
        Wx = load.rate_map(model, x)
        two_pi_R = 2.0 * jnp.sqrt(jnp.pi * jnp.maximum(A, jnp.finfo(x.dtype).tiny))
        d = jnp.where(A > 0, Z * dz / two_pi_R, 0.0)
        return (Wx.T * d[None, :]) @ Wx, two_pi_R, Wx

    grad_areas = jax.grad(lambda y: jnp.sum(station_areas(model, y)))
    G0 = grad_areas(s.x)
    K0, _, _ = kmat(s.x, load.Z)
    # both half-kicks take the impedance implicitly: its rate on a row, Z (perimeter) /
    # (2 pi R_eq rho_s t), grows as the section flattens (perimeter / 2 pi R_eq = 6 at 3 % of
    # the area), and an explicit first half-kick then went unstable in full wall contact
    # (measured: the shell gained 10^3 J of kinetic energy in a few steps)
    vh = _impedance_kick(am, s.v, s.f, h, G0, K0, axial)
    dx = h * vh
    if x_lo is None:
        x = s.x + dx
    else:
        dx_c = dx + x_lo
        x = s.x + dx_c
        x_lo = dx_c - (x - s.x)
    t = s.t + h
    f, fe, hist, eps, U, Wp, Ec, V, p, phi = _forces(
        model, x, s.hist, s.eps, t, load, h, s.phi, x_lo
    )
    G1 = grad_areas(x)
    K1, two_pi_R, W1 = kmat(x, load.Z)
    v = _impedance_kick(am, vh, f, h, G1, K1, axial)
    w_col = (W1 @ _rates(G1, v, axial)) / two_pi_R
    dry = (load.J + load.Z * w_col < p_cut) & (load.Z > 0)
    J2 = jnp.where(dry, p_cut, load.J)
    if caps is None:
        df = load.force_of(model, x, load.W.T @ (dz * (J2 - load.J)))
    else:
        df = load.force_of_columns(model, x, J2 - load.J)
    f, fe = f + df, fe + df
    K1, _, _ = kmat(x, jnp.where(dry, 0.0, load.Z))
    v = _impedance_kick(am, vh, f, h, G1, K1, axial)
    Wext = s.Wext + 0.5 * jnp.sum((s.f_ext + fe) * (x - s.x if x_lo is None else dx))
    # the work the impedance forces take out of the kinetic energy of the two half-kicks,
    # -(h/4) [(v0 + vh) . f_d0(vh) + (vh + v1) . f_d1(v1)], with f_d = -G K G^T v
    r0h, r1h = _rates(G0, vh, axial), _rates(G1, v, axial)
    Wd = s.Wd + 0.25 * h * (
        _rates(G0, s.v + vh, axial) @ (K0 @ r0h) + _rates(G1, vh + v, axial) @ (K1 @ r1h)
    )
    new = eqx.tree_at(
        lambda q: (
            q.x,
            q.v,
            q.hist,
            q.eps,
            q.phi,
            q.f,
            q.f_ext,
            q.t,
            q.p,
            q.V,
            q.U,
            q.Wp,
            q.Ec,
            q.Wext,
            q.Wd,
        ),
        s,
        (x, v, hist, eps, phi, f, fe, t, p, V, U, Wp, Ec, Wext, Wd),
    )
    return new if x_lo is None else (new, x_lo)


class StationLoad(eqx.Module):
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
    not used. Without (``coupling.cap_load = "fan"``, the old path), the caps take `p_cap`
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


class CoupledState(eqx.Module):
    """The carry: fluid (cell averages), shell, the column radii ``R`` (m) and wall
    velocities ``w`` (m/s), the work the fluid did on the shell ``W_fs`` (J) and the energy
    that came in through the domain's faces ``W_bd`` (J).

    The elastic confinement (:class:`ElasticConfinement`; zeros for a rigid one): its
    rings' displacement `conf_xi` (m), velocity `conf_v` (m/s) and face pressure `conf_p`
    (Pa, the last step's), each ``(n_z,)``; and, through its face, the energy `conf_flux`
    (J) and water mass `conf_mass` (kg) that left the grid, the work of the face pressure
    on the wall `conf_work` (J) and that of the vessel's pressure outside `vessel_work` (J).

    `x_lo` (m) is the low-order part of the shell's positions (``shell.x + x_lo`` the true
    ones) that the compensated position update of :func:`shell_substep` carries.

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


class CoupledSolver(eqx.Module):
    """Fluid + shell + coupling.

    **Fields:** `fluid` a 2D axisymmetric :class:`FluidSolver` (grid ``(r, z)``);
    `shell` a :class:`ShellModel` whose axis is the fluid's axis and whose low end ring sits
    at ``z = z0`` (m); `W_col`, `W_row` from :func:`column_maps`; `added_mass` an
    :class:`AddedMass`; `n_sub` shell sub-steps per fluid step (static); `shell_safety`
    the shell's stable-step safety factor; `phi_mix` the mixing threshold (static);
    `confinement` an :class:`ElasticConfinement` for the fluid's outer radial face (a wall
    whose normal velocity the fluid's boundary takes each step), or None for a rigid wall;
    `wall_model` (static) the moving wall's Riemann velocity, see
    :func:`~jaximplode.coupling.embedded.embedded_rhs` (``"riemann"`` here; mode (a) uses
    ``"flux"``, whose shell load is the fluid's wall pressure of the last step);
    `caps` a :class:`~jaximplode.coupling.caps.CapColumns`, by which the shell's axial
    stretch (its caps' motion included) is part of the columns' areas and the caps take the
    full end load (None: the caps' fan-volume load, ``p A / 3``, unseen by the fluid; mode
    (a) takes the same choice, :mod:`~jaximplode.coupling.coupled_polar`).
    """

    fluid: FluidSolver
    shell: ShellModel
    z0: jax.Array
    W_col: jax.Array
    W_row: jax.Array
    added_mass: AddedMass
    shell_safety: jax.Array
    n_sub: int = eqx.field(static=True, default=2)
    phi_mix: float = eqx.field(static=True, default=0.5)
    confinement: ElasticConfinement | None = None
    wall_model: str = eqx.field(static=True, default="riemann")
    caps: CapColumns | None = None

    # -- geometry ----------------------------------------------------------------------
    def column_areas(self, x):
        """The body's area (m^2) in each fluid column with the shell at `x` (m)."""
        A = self.W_col @ station_areas(self.shell, x)
        if self.caps is None:
            return A
        return self.caps.areas(A, x)

    def radii(self, x):
        A = self.column_areas(x)
        safe = jnp.where(A > 0, A, 1.0)
        return jnp.where(A > 0, jnp.sqrt(safe / jnp.pi), 0.0)

    def geometry(self, R) -> EmbeddedGeometry:
        return embedded_geometry(self.fluid.grid, R)

    def excluded_volume(self, R):
        """Volume (m^3) the fluid grid sees occupied by the body."""
        g = self.fluid.grid
        geo = self.geometry(R)
        return jnp.sum(g.volumes() * (1.0 - geo.phi)) * g.angular_factor

    # -- state -------------------------------------------------------------------------
    @eqx.filter_jit
    def init(self, U0, shell_state: ShellState, t0=0.0, x_lo=None) -> CoupledState:
        """The coupled state with the fluid `U0` mixed onto the body; `x_lo` (m) the
        starting positions' low-order part (default zeros)."""
        R = self.radii(shell_state.x)
        geo = self.geometry(R)
        vol = self.fluid.grid.volumes()
        U, _ = mix(self.fluid.grid, geo, U0 * (vol * geo.phi)[None], self.phi_mix)
        fs = self.fluid.init(U, t0)
        shell_state = eqx.tree_at(lambda s: s.t, shell_state, jnp.asarray(t0, U0.dtype))
        z = jnp.zeros((), U0.dtype)
        rings = jnp.zeros(self.fluid.grid.shape[1], U0.dtype)  # the confinement's, at rest
        p_face = self.fluid.model.cons_to_prim(U)[self.fluid.model.i_E][-1]
        return CoupledState(
            fs,
            shell_state,
            R,
            jnp.zeros_like(R),
            z,
            z,
            rings,
            rings,
            p_face,
            z,
            z,
            z,
            z,
            jnp.zeros_like(shell_state.x) if x_lo is None else x_lo,
            self.wall_pressures(U, R, jnp.zeros_like(R))[0] if self.wall_model == "flux" else None,
        )

    def wall_pressures(self, U, R, w):
        """Wall-Riemann pressure of each column's cut cell (Pa), and at the shell's rows."""
        m = self.fluid.model
        geo = self.geometry(R)
        q = m.cons_to_prim(U)
        qc = cut_state(q, geo)
        p_col = wall_pressure(m, qc, w, qc[m.i_mom])
        return p_col, self.W_row @ p_col

    def shell_load(self, U, R, w):
        """Column pressures ``J`` (Pa) and breathing impedances ``Z`` (Pa s/m) for the
        shell: where the wall stays wetted, ``J = p - Z u_r`` of the cut cell with
        ``Z = rho c`` (the ``Z w`` part is taken implicitly by the shell); where it would
        cavitate (``J + Z w < p_cut`` at the last wall velocity), the cutoff and ``Z = 0``."""
        m = self.fluid.model
        geo = self.geometry(R)
        q = m.cons_to_prim(U)
        qc = cut_state(q, geo)
        Z = m.density(qc) * m.sound_speed_prim(qc)
        J = qc[m.i_E] - Z * qc[m.i_mom]
        p_cut = jnp.max(jnp.stack([jnp.asarray(e.p_cut) for e in m.materials]))
        wet = J + Z * w > p_cut
        return jnp.where(wet, J, p_cut), jnp.where(wet, Z, 0.0)

    def time_step(self, U, R):
        geo = self.geometry(R)
        rate = jnp.where(geo.phi > 0, self.fluid.signal_rates(U), 0.0)
        dt_f = self.fluid.cfl / jnp.max(rate)
        if self.fluid.dt_fixed is not None:
            dt_f = jnp.asarray(self.fluid.dt_fixed, U.dtype)
        dt_s = self.shell.stable_dt(self.shell_safety)
        return jnp.minimum(dt_f, self.n_sub * dt_s), dt_f

    # -- one coupled step ---------------------------------------------------------------
    def _advance_shell(self, shell_state, J_col, Z_col, dt, x_lo):
        """`n_sub` shell sub-steps under column pressures `J_col` (Pa) with the breathing
        impedance `Z_col` (Pa s/m) implicit; `x_lo` (m) the positions' low-order part
        (returned updated with the state)."""
        shell = self.shell
        load = self.station_load(J_col, Z_col)
        h = dt / self.n_sub
        m = self.fluid.model
        p_cut = jnp.max(jnp.stack([jnp.asarray(e.p_cut) for e in m.materials]))

        def sub(c, _):
            return shell_substep(shell, c[0], load, h, self.added_mass, p_cut, c[1]), None

        return jax.lax.scan(sub, (shell_state, x_lo), None, length=self.n_sub)[0]

    def station_load(self, p_col, Z_col=None):
        dz = self.fluid.grid.widths(1)
        P = self.W_col.T @ (dz * p_col)
        rows = jnp.sum(self.W_col, axis=1) > 0
        first = jnp.argmax(rows)
        last = rows.shape[0] - 1 - jnp.argmax(rows[::-1])
        p_cap = jnp.stack([p_col[first], p_col[last]])
        p_mean = jnp.sum(jnp.where(rows, p_col, 0.0)) / jnp.sum(rows)
        Z_col = jnp.zeros_like(p_col) if Z_col is None else Z_col
        if self.caps is None:
            return StationLoad(P, p_cap, p_mean, self.W_col, dz, p_col, Z_col)
        z = jnp.zeros_like(p_cap)
        return StationLoad(P, z, p_mean, self.W_col, dz, p_col, Z_col, self.caps)

    def _advance_fluid(self, U, t, b0, b1, w, dt, w_cap=(0.0, 0.0), bh=None, outer=False):
        """:func:`advance_embedded` with this solver's fluid and mixing threshold."""
        return advance_embedded(
            self.fluid, U, t, b0, b1, w, dt, w_cap, bh, outer, self.phi_mix, self.wall_model
        )

    def step(self, st: CoupledState, t1) -> CoupledState:
        fs = st.fluid
        U = fs.U
        dt_c, _ = self.time_step(U, st.R)
        dt = jnp.maximum(jnp.minimum(dt_c, t1 - fs.t), 0.0)
        active = (fs.result == RC.OK) & (dt > 0)
        dt = jnp.where(active, dt, 0.0)
        R0, t = st.R, fs.t
        # the shell under the fluid's incoming characteristic J, its own impedance implicit;
        # then the fluid with the swept geometry (sub-iterating this pair changed nothing
        # measurable once both sides exchange work-conjugate loads, so there is one pass)
        if st.p_wall is None:
            J, Z = self.shell_load(U, st.R, st.w)
        else:
            J, Z = st.p_wall, jnp.zeros_like(st.p_wall)
        sh, x_lo = self._advance_shell(st.shell, J, Z, dt, st.x_lo)
        R1 = self.radii(sh.x)
        w = self._wall_velocity(st.shell.x, (sh.x - st.shell.x) + (x_lo - st.x_lo), R0, R1, dt)
        # the elastic confinement first, under its face pressure of the last step; the
        # fluid then sees its new velocity on the outer face
        xi1, v1 = st.conf_xi, st.conf_v
        if self.confinement is None:
            # the rigid wall's step is the plain one, with no outer-face fluxes to carry
            Un, p_bar, g1, (e_bar, p_wall_power) = self._advance_fluid(U, t, R0, R1, w, dt)
            p_face, d_flux, d_mass, d_work, d_ves = st.conf_p, 0.0, 0.0, 0.0, 0.0
        else:
            p_out = self.fluid.boundaries[1][1].pressure_at(t)
            xi1, v1 = self.confinement.advance(st.conf_xi, st.conf_v, st.conf_p, p_out, dt)
            # the outer face's Wall takes the rings' velocity as is (no dtype conversion)
            cs = eqx.tree_at(lambda c: c.fluid.boundaries[0][1].velocity, self, v1)
            Un, p_bar, g1, (e_bar, p_wall_power), fo = cs._advance_fluid(
                U, t, R0, R1, w, dt, outer=True
            )
            m = self.fluid.model
            a_out = self.fluid.grid.face_areas(0)[-1]
            af = self.fluid.grid.angular_factor
            f_mass = jnp.sum(fo[: m.nm], axis=0)
            p_face = jnp.where(a_out > 0, (fo[m.i_mom] - f_mass * v1) / a_out, st.conf_p)
            d_flux = dt * af * jnp.sum(fo[m.i_E])
            d_mass = dt * af * jnp.sum(f_mass)
            d_work = dt * af * jnp.sum(p_face * v1 * a_out)
            d_ves = -dt * af * jnp.sum(p_out * v1 * a_out)
        dW = dt * p_wall_power
        code, cell = self._check(Un, g1, sh)
        fail = active & (code != RC.OK)
        ok = active & ~fail
        keep = lambda new, old: jnp.where(ok, new, old)
        new_fluid = FluidState(
            U=keep(Un, U),
            t=keep(t + dt, t),
            step=fs.step + ok.astype(jnp.int32),
            result=jnp.where(fail, code, fs.result),
            fail_cell=jnp.where(fail, cell, fs.fail_cell),
            fail_step=jnp.where(fail, fs.step + 1, fs.fail_step),
            fail_time=jnp.where(fail, t + dt, fs.fail_time),
        )
        return CoupledState(
            fluid=new_fluid,
            shell=jax.tree.map(keep, sh, st.shell),
            R=keep(R1, R0),
            w=keep(w, st.w),
            W_fs=keep(st.W_fs - dW, st.W_fs),
            W_bd=keep(st.W_bd + dt * e_bar, st.W_bd),
            conf_xi=keep(xi1, st.conf_xi),
            conf_v=keep(v1, st.conf_v),
            conf_p=keep(p_face, st.conf_p),
            conf_flux=keep(st.conf_flux + d_flux, st.conf_flux),
            conf_mass=keep(st.conf_mass + d_mass, st.conf_mass),
            conf_work=keep(st.conf_work + d_work, st.conf_work),
            vessel_work=keep(st.vessel_work + d_ves, st.vessel_work),
            x_lo=keep(x_lo, st.x_lo),
            p_wall=None if st.p_wall is None else keep(p_bar, st.p_wall),
        )

    def _wall_velocity(self, x0, d, R0, R1, dt):
        """Radial wall velocity (m/s) of each column, ``(R1 - R0) / dt``, from the area
        change of the precise displacement `d` (m) from positions `x0` (the difference of
        the two rounded radii is quantised in float32)."""
        dA = self.W_col @ station_area_change(x0, d)
        if self.caps is not None:
            A0 = self.W_col @ station_areas(self.shell, x0)
            dA = self.caps.area_step(A0, dA, x0, d)
        R_sum = R0 + R1
        ok_w = (dt > 0) & (R_sum > 0)
        safe_dt = jnp.where(dt > 0, dt, 1.0)
        return jnp.where(ok_w, dA / (jnp.pi * jnp.where(ok_w, R_sum, 1.0) * safe_dt), 0.0)

    def _wall_energy(self, st):
        """Kinetic + strain energy (J) of the elastic confinement (0 if rigid)."""
        if self.confinement is None:
            return jnp.zeros((), st.W_bd.dtype)
        g = self.fluid.grid
        e = self.confinement.energy(st.conf_xi, st.conf_v)
        return g.angular_factor * jnp.sum(e * g.face_areas(0)[-1])

    def _check(self, Un, geo, sh):
        m = self.fluid.model
        act = geo.phi > 0
        rho = jnp.sum(Un[: m.nm], axis=0)
        nanc = ~jnp.all(jnp.isfinite(Un), axis=0) & act
        negr = (rho <= 0) & act
        codes = jnp.where(nanc, RC.NAN, jnp.where(negr, RC.NEGATIVE_DENSITY, RC.OK))
        flat = codes.reshape(-1)
        idx = jnp.argmax(flat != RC.OK)
        code, cell = flat[idx], idx.astype(jnp.int32)
        shell_bad = ~jnp.all(jnp.isfinite(sh.x))
        code = jnp.where((code == RC.OK) & shell_bad, RC.SHELL_INVALID, code)
        return code, cell

    # -- outputs -------------------------------------------------------------------------
    @eqx.filter_jit
    def reductions(self, st: CoupledState, sensors):
        F = self.fluid
        m, g = F.model, F.grid
        geo = self.geometry(st.R)
        U = st.fluid.U
        q = m.cons_to_prim(U)
        vol = g.volumes() * geo.phi * g.angular_factor
        rho = jnp.sum(U[: m.nm], axis=0)
        u = q[m.i_mom : m.i_mom + m.nd]
        speed2 = jnp.where(geo.phi > 0, jnp.sum(u**2, axis=0), 0.0)
        sh, shell = st.shell, self.shell
        xs = shell.cross_section(sh.x)
        c = jnp.mean(xs[:, :2], axis=0)
        r_mid = jnp.sqrt(jnp.sum((xs[:, :2] - c) ** 2, axis=-1))
        f_c, _ = shell.contact_force(sh.x) if shell.contact else (jnp.zeros_like(sh.x), 0.0)
        p_col = self.wall_pressures(U, st.R, st.w)[0] if st.p_wall is None else st.p_wall
        return {
            "t": st.fluid.t,
            "sensors": sensors.sample(g, q[m.i_E]),
            "fluid_kinetic": jnp.sum(0.5 * rho * speed2 * vol),
            "fluid_kinetic_lobes": self.added_mass.kinetic_energy(sh.v),
            "fluid_mass": jnp.sum(rho * vol),
            "fluid_energy": jnp.sum(U[m.i_E] * vol),
            "shell_strain": sh.U,
            "shell_plastic": sh.Wp,
            "shell_kinetic": kinetic_energy(shell, sh.v),
            "contact": sh.Ec,
            "shell_external_work": sh.Wext,
            "shell_radiation_work": sh.Wd,
            "fluid_work_on_shell": st.W_fs,
            "boundary_work": st.W_bd,
            "confinement_flux": st.conf_flux,
            "confinement_mass": st.conf_mass,
            "confinement_work": st.conf_work,
            "vessel_work": st.vessel_work,
            "confinement_wall": self._wall_energy(st),
            "confinement_max_xi": jnp.max(jnp.abs(st.conf_xi)),
            "air_volume": sh.V,
            "air_pressure": shell.gas_pressure_at(sh.V),
            "air_energy": shell.gas_energy(sh.V),
            "excluded_volume": self.excluded_volume(st.R),
            "contact_force": jnp.sum(jnp.sqrt(jnp.sum(f_c**2, axis=-1))),
            "r_min": jnp.min(r_mid),
            "v_mid": jnp.mean(
                jnp.sum(sh.v[:, shell.n_z // 2] * self.added_mass.e_r[:, shell.n_z // 2], -1)
            ),
            "r_max": jnp.max(r_mid),
            # the tube's axial shortening and the mean axial motion of its two ends (m)
            "shortening": (jnp.mean(shell.X[:, -1, 2]) - jnp.mean(shell.X[:, 0, 2]))
            - (jnp.mean(sh.x[:, -1, 2]) - jnp.mean(sh.x[:, 0, 2])),
            "axial_drift": 0.5
            * (
                jnp.mean(sh.x[:, -1, 2] - shell.X[:, -1, 2])
                + jnp.mean(sh.x[:, 0, 2] - shell.X[:, 0, 2])
            ),
            "lobes_mid": lobe_count_traced(shell, sh.x),
            "max_speed": jnp.sqrt(jnp.max(speed2)),
            "wall_pressure_mid": jnp.mean(
                p_col[..., jnp.argmax(jnp.abs(self.W_row[shell.n_z // 2]))]
            ),
            "min_pressure": jnp.min(jnp.where(geo.phi > 0, q[m.i_E], jnp.inf)),
        }


def advance_embedded(
    fluid,
    U,
    t,
    b0,
    b1,
    w,
    dt,
    w_cap=(0.0, 0.0),
    bh=None,
    outer=False,
    phi_mix=0.5,
    wall_model="riemann",
):
    """One step of the fluid around a moving embedded body (no shell), on `fluid` (a
    :class:`~jaximplode.fluid.solver.FluidSolver`, axisymmetric or polar) with the mixing
    threshold `phi_mix`: SSP-RK3 on the extensive amounts with the geometry at the stage
    times (bodies `b0`, `b1` and `bh` at the step's start, end and middle, by default the
    mean of the two). Returns the new cell averages, the stage-weighted wall pressure of each column
    (Pa), the new geometry and ``(boundary inflow power, wall power)`` (W), the rates by
    which the step changes the fluid's total energy; with `outer`, also the
    stage-weighted fluxes through the outer radial face ``(n_var, n_z)`` (per second,
    per radian, outward). `wall_model`: see
    :func:`~jaximplode.coupling.embedded.embedded_rhs`."""
    F, grid = fluid, fluid.grid
    m = F.model
    b0, b1 = as_body(b0), as_body(b1)
    if bh is None:
        bh = jax.tree.map(lambda a, b: 0.5 * (a + b), b0, b1)
    geometry = lambda b: embedded_geometry(grid, b)
    g0, g1, gh = geometry(b0), geometry(b1), geometry(bh)
    vol0 = grid.volumes() * g0.phi
    e_in, pw_in, f_out, p_rhs = [], [], [], []

    def L(V, g, tt):
        r = embedded_rhs(F, V, tt, g, w, w_cap, outer, wall_model, wall_model == "flux", phi_mix)
        e_in.append(r[1])
        pw_in.append(r[2])
        if outer:
            f_out.append(r[3])
        p_rhs.append(r[-1])
        return r[0]

    def p_wall(V, g):
        qc = cut_state(m.cons_to_prim(V), g)
        return wall_pressure(m, qc, w, qc[m.i_mom] if wall_model == "riemann" else w)

    # SSP-RK3 on Q = Q0 + D in the increment form of jaximplode.fluid.solver.SSPRK3:
    # Q1 = Q0 + D1, Q2 = 3 Q0 / 4 + (Q1 + dt L1) / 4, Q3 = Q0 / 3 + 2 (Q2 + dt L2) / 3
    D1 = dt * L(U, g0, t)
    U1, D1 = mix_increment(grid, g1, U, vol0, D1, phi_mix)
    D2 = 0.25 * (D1 + dt * L(U1, g1, t + dt))
    U2, D2 = mix_increment(grid, gh, U, vol0, D2, phi_mix)
    D3 = (2.0 / 3.0) * (D2 + dt * L(U2, gh, t + 0.5 * dt))
    Un, _ = mix_increment(grid, g1, U, vol0, D3, phi_mix)
    # SSP-RK3's effective weights of its three stage operators: 1/6, 1/6, 2/3
    if wall_model == "flux":
        pw = p_rhs
    else:
        pw = [p_wall(U, g0), p_wall(U1, g1), p_wall(U2, gh)]
    p_bar = (pw[0] + pw[1] + 4.0 * pw[2]) / 6.0
    power = (pw_in[0] + pw_in[1] + 4.0 * pw_in[2]) / 6.0
    e_bar = (e_in[0] + e_in[1] + 4.0 * e_in[2]) / 6.0
    af = grid.angular_factor
    if outer:
        fo = (f_out[0] + f_out[1] + 4.0 * f_out[2]) / 6.0
        return Un, p_bar, g1, (af * e_bar, af * power), fo
    return Un, p_bar, g1, (af * e_bar, af * power)


def block(cs: CoupledSolver, sensors, t1, n_steps: int):
    """`n_steps` coupled steps towards `t1` (s), recording :meth:`reductions` each step."""

    def body(st, _):
        new = cs.step(st, t1)
        out = cs.reductions(new, sensors)
        out["valid"] = new.fluid.step > st.fluid.step
        return new, out

    def run(st):
        return jax.lax.scan(body, st, None, length=n_steps)

    return run


@eqx.filter_jit
def advance(cs: CoupledSolver, st: CoupledState, t_stop, sensors, n_steps: int):
    return block(cs, sensors, t_stop, n_steps)(st)
