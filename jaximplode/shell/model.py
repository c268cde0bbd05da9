"""A rotation-free Kirchhoff thin shell of a closed cylinder on a structured (theta, z) grid.

**Why rotation-free Kirchhoff.** The walls of interest have D/t of 25-45, i.e. t/R <= 0.08, so
transverse shear is negligible and Kirchhoff–Love kinematics are accurate. A rotation-free
discretisation (Oñate & Zárate 2000, "Rotation-free triangular plate and shell elements",
IJNME 47; Flores & Oñate 2005; Brunet & Sabourin 2006) carries only node positions, so large
rotations need no rotation update at all: the curvature is measured from second differences of
the positions, frame-invariant by construction, and there is no shear locking and no hourglass
control to tune. On the structured grid of a cylinder the finite-difference stencils are
simple, exact for the reference circle, and vectorise as array rolls.

**Kinematics (total Lagrangian).** With ``x(theta, z)`` the mid-surface, ``a_a = dx/da`` and
``b_ab = n . d^2x/(da db)`` (``n`` the outward normal), the membrane Green strains are
``E_ab = (a_ab - A_ab) / 2`` and the bending strains ``kappa_ab = -(b_ab - B_ab)`` (Koiter's
measures), both scaled to physical components with the reference metric. The strain at the
fibre at distance ``zeta`` (outward) from the mid-surface is ``eps = E + zeta kappa``.

- Membrane strains are evaluated at the four *corners* of each node (one-sided differences
  along the two grid edges leaving the node): every quad is covered by four constant-strain
  triangles, which has no zero-energy (hourglass) mode.
- Curvatures are evaluated at nodes by central second differences (periodic in theta, ghost
  rows at the ends expressing a pinned, ``M_zz = 0``, or a clamped end).
- Each corner carries ``n_zeta`` Gauss points through the thickness (default 5), where the
  plane-stress J2 return map of :mod:`jaximplode.shell.material` runs, so plastic hinges form.

Internal forces are the exact virtual work of those stresses,
``f = -(d eps / d x)^T (sigma w)``, taken with ``jax.vjp`` of the strain map.

**Ends.** Rigid end caps are rigid in their own plane: the end rings stay round and do not
rotate (radial and circumferential motion held; the wall is hinged to the cap, the classical
simply supported edge of von Mises), and the cap carries the pressure on its face. With
``end_axial = "free"`` each end node moves axially under that end load (the classical
simply supported edge, ``N_x`` prescribed and ``u`` free node by node); with ``"rigid"`` the
end ring moves with its cap, a rigid body: one axial translation shared by the ring's
nodes (the cap's tilt is held), as a cap press-fitted or welded to the wall; with
``"held"`` it is fixed (the load then goes to the supports).

**Loads.** The enclosed volume is computed exactly from the nodes (wall quads as the mean of
their two triangulations, which is the exact flux of a bilinear patch; caps as fans to the
centroid of the end ring), so a uniform external pressure is the conservative follower load
``-p dV/dx`` (end load on the caps included) and the internal adiabatic gas
``p_g = p_g0 (V0/V)^gamma`` gives ``+p_g dV/dx``. Non-uniform pressure is applied face by face.

**Self-contact.** A penalty between every node and every non-neighbouring wall segment of the
same cross-section: energy ``k/2 max(0, (t_a+t_b)/2 - d)^2`` with ``d`` the point-segment
distance, differentiable almost everywhere. Walls that meet across node rows (a short tube
folding axially) are seen by the between-rows contact (``contact_rows``): each node against
the nearest 3 x 3 patch of the wall's triangulated quads outside its neighbourhood, less what
the section contact already applies to the node's own row's edges. A fold guard keeps each
hinge from closing through itself, around the section and along the generator: a node's
neighbour may not come closer than a wall thickness to the node's other segment (at a closed
hinge the central tangent, and with it the normal of the bending strains, vanishes and
reverses).

**The ring.** With ``n_z = 1`` the same code is a plane-strain ring of depth ``L``
(``eps_zz = 0``, so the bending stiffness is ``E t^3 / (12 (1 - nu^2))``).
All lengths m, pressures Pa, masses kg.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaximplode.shell.material import J2PlaneStress, PlasticState

__all__ = ["ShellModel", "make_cylinder", "make_ring", "radial_mode"]


def _cross(a, b):
    return jnp.cross(a, b)


def _dot(a, b):
    return jnp.sum(a * b, axis=-1)


def _safe_norm(a):
    return jnp.sqrt(jnp.maximum(_dot(a, a), jnp.finfo(a.dtype).tiny))


def _unit(a):
    return a / _safe_norm(a)[..., None]


def _turning_angle(x, xp, xm, tz):
    """Turning angle (rad) of the section at each node, in ``(-pi, pi]``, about the axial
    direction ``tz``: ``atan2(a . (e_- x e_+), e_- . e_+)``."""
    a = _unit(tz)

    def in_plane(e):
        return _unit(e - _dot(e, a)[..., None] * a)

    em, ep = in_plane(x - xm), in_plane(xp - x)
    return jnp.arctan2(_dot(a, _cross(em, ep)), _dot(em, ep)), em, a


def _section_normal(x, xp, xm, tz, wind=None):
    """Unit normal at each node: the bisector of the normals of its two circumferential
    segments, ``m_- `` rotated about the axial direction by half the turning angle
    ``phi = atan2(a . (e_- x e_+), e_- . e_+)``.

    Equal to the normal of the central tangent ``(x_+ - x_-) x t_z`` for a circle and to
    second order in the node spacing on a smooth section, but smooth in the node positions
    through a hairpin fold: there ``x_+ - x_-`` tends to zero and its normal turns by a finite
    angle for a motion of a fraction of the wall gap (the bending stiffness of a fold tip grew
    as ``1 / |x_+ - x_-|``, 300 times the nominal in a flattened section, beyond any stable
    step; measured in the coupled collapse, where it fed kJ into the folds).

    `wind` (integer-valued, ``(nt, nz)``, default 0) adds ``2 pi wind`` to the turning angle:
    atan2 wraps at a hairpin (``phi = +-pi``), where the bisector, and with it the curvature,
    would flip. A time-stepper carries the winding from step to step
    (:meth:`ShellModel.unwrap`), so the normal stays continuous in time through a hinge that
    folds past flat (measured in a three-lobe coupled collapse: each wrap return-mapped up to
    27 J of spurious plastic work)."""
    phi, em, a = _turning_angle(x, xp, xm, tz)
    if wind is not None:
        phi = phi + (2.0 * jnp.pi) * wind
    m = _cross(em, a)
    return m * jnp.cos(0.5 * phi)[..., None] + _cross(a, m) * jnp.sin(0.5 * phi)[..., None]


def _triple(p, q, r):
    return _dot(p, _cross(q, r))


def radial_mode(theta, z, L, n, m, amplitude, phase):
    """Radial displacement ``A cos(n (theta - phase)) sin(m pi z / L)`` (m). For ``m = 0``
    the mode is uniform along z."""
    shape = jnp.sin(m * jnp.pi * z / L) if m > 0 else jnp.ones_like(z)
    return amplitude * jnp.cos(n * (theta - phase)) * shape


class ShellModel(eqx.Module):
    """Reference configuration, material and options of a shell. Build it with
    :func:`make_cylinder` or :func:`make_ring`.

    Shapes: nodes ``(n_theta, n_z, 3)``; corners ``(n_theta, n_z, 4)``; through-thickness
    points last. Static: grid sizes and method switches; everything physical is a leaf.
    """

    # -- reference geometry -------------------------------------------------------------
    X: jax.Array  # (nt, nz, 3) reference mid-surface positions (m)
    thickness: jax.Array  # (nt, nz) wall thickness (m)
    radius: jax.Array  # nominal mid-surface radius (m)
    length: jax.Array  # tube length, or ring depth (m)
    dz: jax.Array  # axial grid step (m); the ring depth for a ring
    # -- derived reference quantities (leaves, consistent with X) -------------------------
    A_corner: jax.Array  # (nt, nz, 4, 3) reference corner metric a11, a22, a12
    w_corner: jax.Array  # (nt, nz, 4) corner area weights (m^2)
    A_node: jax.Array  # (nt, nz, 2) reference |a_theta|^2, |a_z|^2 at nodes
    B_node: jax.Array  # (nt, nz, 3) reference b11, b22, b12
    mass: jax.Array  # (nt, nz) lumped nodal mass (kg)
    free: jax.Array  # (nt, nz, 3) 1 where the DOF is free, 0 where held
    zeta: jax.Array  # (n_zeta,) Gauss points in [-1/2, 1/2]
    zeta_w: jax.Array  # (n_zeta,) weights summing to 1
    # -- physics --------------------------------------------------------------------------
    material: J2PlaneStress
    gas_pressure: jax.Array  # initial internal gas pressure (Pa); 0 switches gas off
    gas_gamma: jax.Array  # adiabatic exponent (-)
    volume0: jax.Array  # reference enclosed volume (m^3)
    contact_stiffness: jax.Array  # dimensionless penalty factor
    # -- static ---------------------------------------------------------------------------
    n_theta: int = eqx.field(static=True)
    n_z: int = eqx.field(static=True)
    end_rotation: str = eqx.field(static=True, default="pinned")
    end_axial: str = eqx.field(static=True, default="free")
    contact: bool = eqx.field(static=True, default=True)
    contact_exclude: int = eqx.field(static=True, default=2)
    contact_exclude_z: int = eqx.field(static=True, default=1)
    contact_rows: bool = eqx.field(static=True, default=False)

    @property
    def ring(self) -> bool:
        return self.n_z == 1

    @property
    def dtheta(self) -> float:
        return 2.0 * math.pi / self.n_theta

    # ---------------------------------------------------------------------- kinematics
    def _corner_tangents(self, x):
        dth = self.dtheta
        tp = (jnp.roll(x, -1, 0) - x) / dth
        tm = (x - jnp.roll(x, 1, 0)) / dth
        if self.ring:
            ez = jnp.zeros_like(x).at[..., 2].set(1.0)
            zp = zm = ez
        else:
            d = (x[:, 1:] - x[:, :-1]) / self.dz
            zp = jnp.concatenate([d, d[:, -1:]], axis=1)
            zm = jnp.concatenate([d[:, :1], d], axis=1)
        th = jnp.stack([tp, tm, tp, tm], axis=2)
        zz = jnp.stack([zp, zp, zm, zm], axis=2)
        return th, zz

    def _split(self, x, x_lo):
        """``(X, u)``: the reference and the displacement ``x + x_lo - X`` (m), whose linear
        stencils summed give those of the true positions ``x + x_lo`` without the rounding
        of ``x`` (a difference of two float32 positions 19 mm apart at z = 0.45 m is
        quantised at 1.6e-6 of strain, 110 kPa of axial stress)."""
        return self.X, (x - self.X) + x_lo

    def _extend_lin(self, u):
        """:meth:`_extend`'s linear part (the ghost rows of a displacement)."""
        if self.end_rotation == "clamped":
            g0, gn = u[:, 1], u[:, -2]
        else:
            g0, gn = 2.0 * u[:, 0] - u[:, 1], 2.0 * u[:, -1] - u[:, -2]
        return jnp.concatenate([g0[:, None], u, gn[:, None]], axis=1)

    def _extend(self, x):
        """Ghost rows below z=0 and above z=L: ``(nt, nz+2, 3)``."""
        X = self.X
        if self.end_rotation == "clamped":
            g0 = x[:, 1] + 2.0 * (X[:, 0] - X[:, 1])
            gn = x[:, -2] + 2.0 * (X[:, -1] - X[:, -2])
        else:  # pinned: zero second difference at the end ring
            g0 = 2.0 * x[:, 0] - x[:, 1]
            gn = 2.0 * x[:, -1] - x[:, -2]
        return jnp.concatenate([g0[:, None], x, gn[:, None]], axis=1)

    def _axial_tangent(self, x):
        """Axial tangent at the nodes (central differences with the end ghost rows)."""
        if self.ring:
            return jnp.zeros_like(x).at[..., 2].set(1.0)
        xe = self._extend(x)
        return (xe[:, 2:] - xe[:, :-2]) / (2.0 * self.dz)

    def turning_angles(self, x):
        """The section's turning angle at each node (rad, ``(nt, nz)``, in ``(-pi, pi]``)."""
        xp, xm = jnp.roll(x, -1, 0), jnp.roll(x, 1, 0)
        return _turning_angle(x, xp, xm, self._axial_tangent(x))[0]

    def unwrap(self, x, phi_prev):
        """``(wind, phi)``: the winding that keeps the turning angle within pi of
        `phi_prev` (the last step's unwrapped angle, rad) and the unwrapped angle at `x`. Not
        differentiated (the winding is piecewise constant)."""
        raw = jax.lax.stop_gradient(self.turning_angles(x))
        wind = jnp.round((jax.lax.stop_gradient(phi_prev) - raw) / (2.0 * jnp.pi))
        return wind, raw + (2.0 * jnp.pi) * wind

    def _curvature(self, x, wind=None, x_lo=None):
        dth = self.dtheta
        xp, xm = jnp.roll(x, -1, 0), jnp.roll(x, 1, 0)

        def theta_stencils(y):
            yp, ym = jnp.roll(y, -1, 0), jnp.roll(y, 1, 0)
            return (yp - 2.0 * y + ym) / dth**2, (yp - ym) / (2.0 * dth)

        def z_stencils(ye, y):
            up, dn = ye[:, 2:], ye[:, :-2]
            dz = self.dz
            xtz = (
                jnp.roll(up, -1, 0) - jnp.roll(dn, -1, 0) - jnp.roll(up, 1, 0) + jnp.roll(dn, 1, 0)
            ) / (4.0 * dth * dz)
            return (up - dn) / (2.0 * dz), (up - 2.0 * y + dn) / dz**2, xtz

        if x_lo is None:
            xtt, tt = theta_stencils(x)
        else:
            X, u = self._split(x, x_lo)
            (aX, bX), (au, bu) = theta_stencils(X), theta_stencils(u)
            xtt, tt = aX + au, bX + bu
        if self.ring:
            tz = jnp.zeros_like(x).at[..., 2].set(1.0)
            n = _section_normal(x, xp, xm, tz, wind)
            b = jnp.stack(
                [_dot(n, xtt), jnp.zeros_like(xtt[..., 0]), jnp.zeros_like(xtt[..., 0])], axis=-1
            )
        else:
            if x_lo is None:
                tz, xzz, xtz = z_stencils(self._extend(x), x)
            else:
                sX = z_stencils(self._extend(X), X)
                su = z_stencils(self._extend_lin(u), u)
                tz, xzz, xtz = (a + b for a, b in zip(sX, su, strict=True))
            n = _section_normal(x, xp, xm, tz, wind)
            b = jnp.stack([_dot(n, xtt), _dot(n, xzz), _dot(n, xtz)], axis=-1)
        a = jnp.stack([_dot(tt, tt), _dot(tz, tz)], axis=-1)
        return b, a

    def strains(self, x, wind=None, x_lo=None):
        """Membrane strains at corners ``(nt, nz, 4, 3)`` and bending strains at nodes
        ``(nt, nz, 3)`` (1/m), Voigt ``[theta theta, zz, 2 theta z]``; `wind` as in
        :meth:`unwrap`. With `x_lo` (m, the positions' low-order part of a compensated
        update) the positions are ``x + x_lo`` and the linear stencils are taken of the
        reference and the displacement apart (:meth:`_split`)."""
        if x_lo is None:
            th, zz = self._corner_tangents(x)
        else:
            X, u = self._split(x, x_lo)
            (thX, zzX), (thu, zzu) = self._corner_tangents(X), self._corner_tangents(u)
            th, zz = thX + thu, (zzX if self.ring else zzX + zzu)
        a11, a22, a12 = _dot(th, th), _dot(zz, zz), _dot(th, zz)
        A = self.A_corner
        A11, A22, A12 = A[..., 0], A[..., 1], A[..., 2]
        em = jnp.stack(
            [0.5 * (a11 - A11) / A11, 0.5 * (a22 - A22) / A22, (a12 - A12) / jnp.sqrt(A11 * A22)],
            axis=-1,
        )
        b, _ = self._curvature(x, wind, x_lo)
        B, An = self.B_node, self.A_node
        kap = jnp.stack(
            [
                -(b[..., 0] - B[..., 0]) / An[..., 0],
                -(b[..., 1] - B[..., 1]) / An[..., 1],
                -2.0 * (b[..., 2] - B[..., 2]) / jnp.sqrt(An[..., 0] * An[..., 1]),
            ],
            axis=-1,
        )
        return em, kap

    def _points(self, em, kap):
        """Fibre strains ``(nt, nz, 4, n_zeta, 3)``, fibre offsets and volume weights."""
        zeta = self.thickness[:, :, None, None] * self.zeta  # (nt, nz, 1, nzeta)
        eps = em[:, :, :, None, :] + zeta[..., None] * kap[:, :, None, None, :]
        W = self.w_corner[:, :, :, None] * self.thickness[:, :, None, None] * self.zeta_w
        return eps, zeta, W

    def material_strains(self, x, wind=None, x_lo=None):
        em, kap = self.strains(x, wind, x_lo)
        eps, _, _ = self._points(em, kap)
        return eps

    # -------------------------------------------------------------------------- energy
    def elastic_energy(self, x):
        """Strain energy of a purely elastic deformation (J); for Hessians and tests."""
        em, kap = self.strains(x)
        eps, _, W = self._points(em, kap)
        return jnp.sum(W * self.material.energy_density(eps))

    def internal_force(self, x, hist: PlasticState, rate=None, wind=None, x_lo=None):
        """Internal nodal forces (N) ``(nt, nz, 3)`` with the return-mapped history (`wind`
        as in :meth:`unwrap`, `x_lo` as in :meth:`strains`).

        Returns ``(force, new_hist, elastic_energy, plastic_work)``."""
        (em, kap), vjp = jax.vjp(lambda y: self.strains(y, wind, x_lo), x)
        eps, zeta, W = self._points(em, kap)
        if rate is None:
            rate = jnp.zeros(eps.shape[:-1], x.dtype)
        sig, new = self.material.update(eps, hist, rate)
        Ws = W[..., None] * sig
        N = jnp.sum(Ws, axis=3)
        M = jnp.sum(zeta[..., None] * Ws, axis=(2, 3))
        (g,) = vjp((N, M))
        U = jnp.sum(W * self.material.energy_density(eps - new.eps_p))
        Wp = jnp.sum(W * new.wp)
        return -g, new, U, Wp

    # ------------------------------------------------------------------------- volume
    def face_volumes(self, x):
        """Signed volume contributions (m^3): wall quads ``(nt, nz-1)`` and two caps."""
        if self.ring:
            xp = jnp.roll(x[:, 0], -1, 0)
            a = 0.5 * (x[:, 0, 0] * xp[:, 1] - xp[:, 0] * x[:, 0, 1]) * self.dz
            return a[:, None], jnp.zeros((), x.dtype), jnp.zeros((), x.dtype)
        a = x[:, :-1]
        b = jnp.roll(x, -1, 0)[:, :-1]
        c = jnp.roll(x, -1, 0)[:, 1:]
        d = x[:, 1:]
        t1 = _triple(a, b, c) + _triple(a, c, d)
        t2 = _triple(a, b, d) + _triple(b, c, d)
        wall = (t1 + t2) / 12.0
        r0, rn = x[:, 0], x[:, -1]
        c0, cn = jnp.mean(r0, axis=0), jnp.mean(rn, axis=0)
        cap_n = jnp.sum(_triple(cn, rn, jnp.roll(rn, -1, 0))) / 6.0
        cap_0 = jnp.sum(_triple(c0, jnp.roll(r0, -1, 0), r0)) / 6.0
        return wall, cap_0, cap_n

    def volume(self, x):
        """Exactly enclosed volume (m^3) of the closed surface (wall + caps)."""
        wall, c0, cn = self.face_volumes(x)
        return jnp.sum(wall) + c0 + cn

    def pressure_force(self, x, p):
        """Nodal forces (N) of external pressure `p` (Pa): a scalar (exact ``-p dV/dx``) or a
        nodal field ``(nt, nz)`` (applied face by face, caps at their ring's mean)."""
        p = jnp.asarray(p, x.dtype)
        if p.ndim == 0:
            return -p * jax.grad(self.volume)(x)
        if self.ring:
            pw = 0.5 * (p[:, 0] + jnp.roll(p[:, 0], -1))[:, None]
            p0 = pn = jnp.zeros((), x.dtype)
        else:
            pw = 0.25 * (
                p[:, :-1] + p[:, 1:] + jnp.roll(p[:, :-1], -1, 0) + jnp.roll(p[:, 1:], -1, 0)
            )
            p0, pn = jnp.mean(p[:, 0]), jnp.mean(p[:, -1])

        def work(y):
            wall, c0, cn = self.face_volumes(y)
            return jnp.sum(pw * wall) + p0 * c0 + pn * cn

        return -jax.grad(work)(x)

    def gas_pressure_at(self, V):
        """Adiabatic internal gas pressure (Pa) at enclosed volume `V`."""
        return self.gas_pressure * (self.volume0 / V) ** self.gas_gamma

    def gas_energy(self, V):
        """Energy stored in the gas relative to the reference state (J)."""
        g = self.gas_gamma
        return (
            self.gas_pressure * self.volume0 / (g - 1.0) * ((self.volume0 / V) ** (g - 1.0) - 1.0)
        )

    # ------------------------------------------------------------------------ contact
    def contact_energy(self, x):
        """Penalty self-contact energy (J) within each cross-section."""
        if not self.contact:
            return jnp.zeros((), x.dtype)
        t = jnp.moveaxis(self.thickness, 1, 0)
        tseg = 0.5 * (t + jnp.roll(t, -1, 1))
        nt = self.n_theta
        ia = np.arange(nt)[:, None]
        ib = np.arange(nt)[None, :]
        sep = np.minimum(np.abs(ia - ib) % nt, nt - np.abs(ia - ib) % nt)
        sep = np.minimum(sep, np.minimum(np.abs(ia - ib - 1) % nt, nt - np.abs(ia - ib - 1) % nt))
        keep = jnp.asarray(sep > self.contact_exclude)
        # node a against segment [b, b+1] of its own section, (nz, nt_a, nt_b), on separate
        # x, y, z components (nz, nt): the (nz, nt, nt, 3) form with a trailing axis of 3
        # vectorises poorly on the CPU (the shell's sub-step spent a third of its time here).
        # An excluded pair's distance is masked below; its own segments' is exactly 0,
        # where _pseg3's floor on the squared distance keeps the gradient 0, not 0/0
        pc = tuple(jnp.moveaxis(x[..., i], 1, 0) for i in range(3))
        d = _pseg3(
            tuple(v[:, :, None] for v in pc),
            tuple(v[:, None, :] for v in pc),
            tuple(jnp.roll(v, -1, 1)[:, None, :] for v in pc),
        )
        gap0 = 0.5 * (t[:, :, None] + tseg[:, None, :])
        pen = jnp.where(keep[None], jnp.maximum(gap0 - d, 0.0), 0.0)
        h = self.radius * self.dtheta
        area = jnp.moveaxis(jnp.sum(self.w_corner, axis=-1), 1, 0)
        k = self.contact_stiffness * self.material.E * t * area / h**2  # (nz, nt) N/m

        # the two walls of a fold: a node's neighbours are excluded from the pairs above,
        # yet neither may come closer than a wall thickness to the node's other segment
        # (without this a hinge of one node closes through itself: its turning angle passes
        # pi, where the section normal, and with it the curvature, flips; measured in a
        # three-lobe collapse, where each flip return-mapped ~1 J of spurious plastic work)
        def fold_distance(c):
            cp, cm = tuple(jnp.roll(v, -1, 1) for v in c), tuple(jnp.roll(v, 1, 1) for v in c)
            return jnp.minimum(_pseg3(cp, c, cm), _pseg3(cm, c, cp))

        xc = tuple(jnp.moveaxis(self.X[..., i], 1, 0) for i in range(3))
        d_fold, d_ref = fold_distance(pc), fold_distance(xc)
        gap_fold = jnp.minimum(0.5 * (jnp.roll(t, -1, 1) + jnp.roll(t, 1, 1)), 0.5 * d_ref)
        pen_fold = jnp.maximum(gap_fold - d_fold, 0.0)
        E = 0.5 * jnp.sum(k[:, :, None] * pen**2) + 0.5 * jnp.sum(k * pen_fold**2)
        if self.ring or self.n_z < 3:
            return E

        # the same guard along the generator: an axial hinge (rows j-1, j, j+1 of one
        # column) may not close through itself either. There the central axial tangent
        # (x_{j+1} - x_{j-1}) / 2 dz, and with it the section normal of the bending strains,
        # vanishes and reverses; measured on the `Al_150_2` shell crushed alone with rigid
        # caps (the tube folds axially), the fold passed 170 degrees and 1.7 kJ of spurious
        # plastic work appeared within 15 us (`tests/shell/test_collapse.py`)
        def axial_fold_distance(c):
            up, mid, dn = (tuple(v[sl] for v in c) for sl in (np.s_[2:], np.s_[1:-1], np.s_[:-2]))
            return jnp.minimum(_pseg3(up, mid, dn), _pseg3(dn, mid, up))

        d_ax, d_ax_ref = axial_fold_distance(pc), axial_fold_distance(xc)
        gap_ax = jnp.minimum(0.5 * (t[2:] + t[:-2]), 0.5 * d_ax_ref)
        pen_ax = jnp.maximum(gap_ax - d_ax, 0.0)
        E = E + 0.5 * jnp.sum(k[1:-1] * pen_ax**2)
        if not self.contact_rows:
            return E
        return E + self._rows_contact_energy(x, jnp.moveaxis(k, 0, 1))

    def _rows_contact_energy(self, x, k):
        """Between-rows self-contact (J): each node against the nearest patch of the wall's
        triangulated quads outside its neighbourhood, so that walls meeting across node
        rows are seen (the section contact above only sees its own row's segments). The
        search takes the nearest non-excluded quad centroid (not differentiated) and its
        3 x 3 patch of quads; the penalty is on the node's distance ``d`` to the patch's
        surface, ``k/2 max(0, t - d)^2``, less the part the section contact already
        applies to its own row's edges in the patch, ``k/2 max(0, t - d_row)^2``
        (``d <= d_row``), so that a node against its own row's segment is not counted
        twice. `k` ``(nt, nz)`` (N/m). Written on separate x, y, z components (a trailing
        axis of 3 vectorises poorly on the CPU: about 9 times slower here)."""
        nt, nz = self.n_theta, self.n_z
        nn = nt * nz
        excl = jnp.asarray(
            _row_contact_tables(nt, nz, self.contact_exclude, self.contact_exclude_z)
        )
        xc = tuple(x[..., c] for c in range(3))  # (nt, nz) each
        sg = tuple(jax.lax.stop_gradient(v) for v in xc)
        cen = tuple(
            (
                0.25
                * (v[:, :-1] + jnp.roll(v, -1, 0)[:, :-1] + jnp.roll(v, -1, 0)[:, 1:] + v[:, 1:])
            ).reshape(-1)
            for v in sg
        )
        pn = tuple(v.reshape(-1) for v in sg)
        d2 = sum((a[:, None] - b[None, :]) ** 2 for a, b in zip(pn, cen, strict=True))
        big = jnp.asarray(jnp.finfo(x.dtype).max, x.dtype)
        qs = jnp.argmin(jnp.where(excl, big, d2), axis=1)  # (nn,)
        kq, lq = qs // (nz - 1), qs % (nz - 1)
        kk = (kq[:, None] + _NEAR[None, :, 0]) % nt  # (nn, 9)
        kp = (kk + 1) % nt
        ll = jnp.clip(lq[:, None] + _NEAR[None, :, 1], 0, nz - 2)
        ex = excl[jnp.arange(nn)[:, None], kk * (nz - 1) + ll]
        A = tuple(v[kk, ll] for v in xc)
        B = tuple(v[kp, ll] for v in xc)
        C = tuple(v[kp, ll + 1] for v in xc)
        D = tuple(v[kk, ll + 1] for v in xc)
        q = tuple(v.reshape(-1)[:, None] for v in xc)
        d_tri = jnp.minimum(_ptri3(q, A, B, C), _ptri3(q, A, C, D))
        far = jnp.asarray(10.0, x.dtype) * (self.radius + self.length)
        d = jnp.min(jnp.where(ex, far, d_tri), axis=1)
        # the node's own row among the patch's edges: a quad's lower edge (l = j) or upper
        # edge (l + 1 = j), the segments the section contact measures
        j = (jnp.arange(nn) % nz)[:, None]
        d_lo = jnp.where(ll == j, _pseg3(q, A, B), far)
        d_up = jnp.where(ll + 1 == j, _pseg3(q, D, C), far)
        d_row = jnp.min(jnp.where(ex, far, jnp.minimum(d_lo, d_up)), axis=1)
        gap = self.thickness.reshape(-1)
        pen, pen_row = jnp.maximum(gap - d, 0.0), jnp.maximum(gap - d_row, 0.0)
        return 0.5 * jnp.sum(k.reshape(-1) * (pen**2 - pen_row**2))

    def contact_force(self, x):
        if not self.contact:
            return jnp.zeros_like(x), jnp.zeros((), x.dtype)
        Ec, g = jax.value_and_grad(self.contact_energy)(x)
        return -g, Ec

    def min_wall_gap(self, x):
        """Smallest clearance (m) between a node's wall face and a non-neighbouring segment
        of its cross-section, ``d - (t_a + t_b)/2``; negative means interpenetration."""
        P = jnp.moveaxis(x, 1, 0)
        t = jnp.moveaxis(self.thickness, 1, 0)
        Q1 = jnp.roll(P, -1, 1)
        tseg = 0.5 * (t + jnp.roll(t, -1, 1))
        a, s0, s1 = P[:, :, None, :], P[:, None, :, :], Q1[:, None, :, :]
        e = s1 - s0
        u = jnp.clip(_dot(a - s0, e) / jnp.maximum(_dot(e, e), jnp.finfo(x.dtype).tiny), 0.0, 1.0)
        d = _safe_norm(a - s0 - u[..., None] * e)
        gap = d - 0.5 * (t[:, :, None] + tseg[:, None, :])
        nt = self.n_theta
        ia, ib = np.arange(nt)[:, None], np.arange(nt)[None, :]
        sep = np.minimum(np.abs(ia - ib) % nt, nt - np.abs(ia - ib) % nt)
        sep = np.minimum(sep, np.minimum(np.abs(ia - ib - 1) % nt, nt - np.abs(ia - ib - 1) % nt))
        # pairs on opposite walls only: a quarter of the circumference apart or more
        far = jnp.asarray(sep >= max(nt // 4, self.contact_exclude + 1))
        return jnp.min(jnp.where(far, gap, jnp.inf))

    # --------------------------------------------------------------------------- misc
    def stable_dt(self, safety=0.8):
        """Stable explicit step (s): ``safety * 2 / omega_max`` with the bound
        ``omega_max^2 = c^2 s + (c^2 t^2 / 12) s^2 (+ 8 c_k E / (rho h^2))``,
        ``s = 4/h_theta^2 + 4/h_z^2``, c the plate wave speed, h = R dtheta (matches power
        iteration on the discrete stiffness within a few per cent, see the tests).

        The contact term is the penalty springs' own highest frequency where two walls lie
        flat on each other with their nodes facing: each node then sits in two node-segment
        pairs as the node and in two more as a segment's end, each pair of stiffness
        ``k = c_k E t A / h^2`` (``contact_energy``), and the two facing nodes moving
        against each other give ``omega^2 = 8 k / m``, m = rho t A the node's mass. (The
        earlier bound counted one spring, ``k / m``; a shell crushed alone at the default
        safety then gained spurious energy in a slam, ``benchmarks/shell_slam_energy.py``.)
        """
        c = self.material.wave_speed
        t = jnp.max(self.thickness)
        h = self.radius * self.dtheta
        s = 4.0 / h**2
        if not self.ring:
            s = s + 4.0 / self.dz**2
        w2 = c**2 * s + (c**2 * t**2 / 12.0) * s**2
        if self.contact:
            w2 = w2 + 8.0 * self.contact_stiffness * self.material.E / (self.material.rho * h**2)
        return safety * 2.0 / jnp.sqrt(w2)

    def constrain(self, a):
        """`a` ``(nt, nz, 3)`` (an acceleration or velocity field) restricted to the
        supports' admissible motions: held components zeroed, and with ``end_axial =
        "rigid"`` each end ring's axial components replaced by their mass-weighted mean
        (the M-orthogonal projection, so ``constrain(f / m)`` is the acceleration of the
        constrained system under forces `f` and momentum is kept)."""
        return tie_end_rings(a * self.free, self.mass, self.end_axial == "rigid")

    def cross_section(self, x, j=None):
        """Nodes of the cross-section ``j`` (default mid-length): ``(nt, 3)``."""
        j = self.n_z // 2 if j is None else j
        return x[:, j]


def tie_end_rings(a, mass, tie: bool):
    """`a` ``(nt, nz, 3)`` with each end ring's axial components set to their mean weighted
    by the nodal masses `mass` ``(nt, nz)`` (kg) when `tie` (static), else unchanged: the
    end rings then translate axially as rigid bodies."""
    if not tie or a.shape[1] < 2:
        return a
    m0, m1 = mass[:, 0], mass[:, -1]
    a0 = jnp.sum(m0 * a[:, 0, 2]) / jnp.sum(m0)
    a1 = jnp.sum(m1 * a[:, -1, 2]) / jnp.sum(m1)
    return a.at[:, 0, 2].set(a0).at[:, -1, 2].set(a1)


def _exclusion(thickness, radius, n_theta):
    """Neighbouring segments excluded from self-contact: those within 1.5 t along the wall
    (at least 2). Needs concrete numbers; under a trace it falls back to 2."""
    try:
        t, R = float(jnp.max(thickness)), float(radius)
    except (jax.errors.ConcretizationTypeError, TypeError):
        return 2
    return int(max(2, math.ceil(1.5 * t / (R * 2.0 * math.pi / n_theta))))


def _exclusion_z(thickness, dz):
    """Node rows excluded from the between-rows contact on either side: those within 1.5 t
    along the generator (at least 1). Needs concrete numbers; under a trace 1."""
    try:
        t, h = float(jnp.max(thickness)), float(dz)
    except (jax.errors.ConcretizationTypeError, TypeError):
        return 1
    return int(max(1, math.ceil(1.5 * t / h)))


def _row_contact_tables(nt, nz, c_ex, z_ex):
    """Static tables of the between-rows contact: for every node ``n = i nz + j`` and wall
    quad ``q = k (nz-1) + l`` (corners ``(k, l), (k+1, l), (k+1, l+1), (k, l+1)``) whether
    the pair is excluded (the quad within ``c_ex`` columns and ``z_ex`` rows of the node)."""
    i = np.arange(nt)[:, None, None, None]
    j = np.arange(nz)[None, :, None, None]
    k = np.arange(nt)[None, None, :, None]
    ll = np.arange(nz - 1)[None, None, None, :]

    def circ(a, b):
        d = np.abs(a - b) % nt
        return np.minimum(d, nt - d)

    cs = np.minimum(circ(i, k), circ(i, (k + 1) % nt))
    zs = np.minimum(np.abs(j - ll), np.abs(j - ll - 1))
    return ((cs <= c_ex) & (zs <= z_ex)).reshape(nt * nz, nt * (nz - 1))


def _sub3(a, b):
    return tuple(u - v for u, v in zip(a, b, strict=True))


def _dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross3(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _pseg3(q, a, b):
    """Distance (m) from points `q` to the segments ``[a, b]``, all component tuples
    ``(x, y, z)`` (broadcast)."""
    e, w = _sub3(b, a), _sub3(q, a)
    tiny = jnp.finfo(e[0].dtype).tiny
    u = jnp.clip(_dot3(w, e) / jnp.maximum(_dot3(e, e), tiny), 0.0, 1.0)
    r = tuple(wi - u * ei for wi, ei in zip(w, e, strict=True))
    return jnp.sqrt(jnp.maximum(_dot3(r, r), tiny))


def _ptri3(q, a, b, c):
    """Distance (m) from points `q` to the triangles ``(a, b, c)``, all component tuples
    ``(x, y, z)`` (broadcast): the normal distance where the projection falls inside, else
    the nearest edge."""
    ab, bc, ca = _sub3(b, a), _sub3(c, b), _sub3(a, c)
    n = _cross3(ab, _sub3(c, a))
    nn = _dot3(n, n)
    tiny = jnp.finfo(nn.dtype).tiny
    inside = (
        (_dot3(_cross3(ab, _sub3(q, a)), n) >= 0.0)
        & (_dot3(_cross3(bc, _sub3(q, b)), n) >= 0.0)
        & (_dot3(_cross3(ca, _sub3(q, c)), n) >= 0.0)
        & (nn > tiny)
    )
    dn = jnp.abs(_dot3(_sub3(q, a), n)) / jnp.sqrt(jnp.maximum(nn, tiny))
    de = jnp.minimum(jnp.minimum(_pseg3(q, a, b), _pseg3(q, b, c)), _pseg3(q, c, a))
    return jnp.where(inside, dn, de)


_NEAR = np.array([(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1)])


def _gauss(n):
    g, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * g, 0.5 * w


def _finish(
    X,
    thickness,
    radius,
    length,
    dz,
    material,
    n_theta,
    n_z,
    *,
    end_rotation,
    end_axial,
    contact,
    gas_pressure,
    gas_gamma,
    cap_mass,
    contact_stiffness,
    n_zeta,
    dtype,
    contact_rows=False,
):
    if end_axial not in ("free", "rigid", "held"):
        raise ValueError(f'end_axial = {end_axial!r}: "free", "rigid" or "held"')
    zg, zw = _gauss(n_zeta)
    proto = ShellModel(
        X=X,
        thickness=thickness,
        radius=radius,
        length=length,
        dz=dz,
        A_corner=jnp.ones((n_theta, n_z, 4, 3), dtype),
        w_corner=jnp.ones((n_theta, n_z, 4), dtype),
        A_node=jnp.ones((n_theta, n_z, 2), dtype),
        B_node=jnp.zeros((n_theta, n_z, 3), dtype),
        mass=jnp.ones((n_theta, n_z), dtype),
        free=jnp.ones((n_theta, n_z, 3), dtype),
        zeta=jnp.asarray(zg, dtype),
        zeta_w=jnp.asarray(zw, dtype),
        material=material,
        gas_pressure=jnp.asarray(gas_pressure, dtype),
        gas_gamma=jnp.asarray(gas_gamma, dtype),
        volume0=jnp.ones((), dtype),
        contact_stiffness=jnp.asarray(contact_stiffness, dtype),
        n_theta=n_theta,
        n_z=n_z,
        end_rotation=end_rotation,
        end_axial=end_axial,
        contact=contact,
        contact_exclude=_exclusion(thickness, radius, n_theta),
        contact_exclude_z=_exclusion_z(thickness, dz),
        contact_rows=contact_rows,
    )
    model = _with_reference_metrics(proto, X, thickness, cap_mass)
    return eqx.tree_at(lambda m: m.volume0, model, _volume(model, X))


@eqx.filter_jit
def _volume(model, x):
    return model.volume(x)


@eqx.filter_jit
def _with_reference_metrics(proto, X, thickness, cap_mass):
    """`proto` with its reference metrics, nodal masses and free-direction masks at `X`
    (one compiled program: op by op, these dozens of small operations cost seconds of
    dispatch and compilation at every model build)."""
    n_theta, n_z, dtype = proto.n_theta, proto.n_z, X.dtype
    th, zz = proto._corner_tangents(X)
    A_corner = jnp.stack([_dot(th, th), _dot(zz, zz), _dot(th, zz)], axis=-1)
    area = _safe_norm(_cross(th, zz)) * proto.dtheta * proto.dz / 4.0
    if n_z > 1:
        valid = np.ones((n_theta, n_z, 4))
        valid[:, -1, 0:2] = 0.0
        valid[:, 0, 2:4] = 0.0
        area = area * jnp.asarray(valid, dtype)
    B, A_node = proto._curvature(X)
    node_area = jnp.sum(area, axis=-1)
    mass = proto.material.rho * thickness * node_area
    free = np.ones((n_theta, n_z, 3))
    if n_z == 1:
        free[..., 2] = 0.0
    else:
        free[:, 0, :2] = 0.0
        free[:, -1, :2] = 0.0
        if proto.end_axial == "held":
            free[:, 0, 2] = 0.0
            free[:, -1, 2] = 0.0
        mass = mass.at[:, 0].add(cap_mass / n_theta).at[:, -1].add(cap_mass / n_theta)
    return eqx.tree_at(
        lambda m: (m.A_corner, m.w_corner, m.A_node, m.B_node, m.mass, m.free),
        proto,
        (A_corner, area, A_node, B, mass, jnp.asarray(free, dtype)),
    )


def _imperfect_positions(theta, z, R, L, ovality, modes, field):
    w = radial_mode(theta, z, L, 2, 1, ovality * R, 0.0)
    for n, m, amp, ph in modes:
        w = w + radial_mode(theta, z, L, n, m, amp, ph)
    r = R + w
    X = jnp.stack([r * jnp.cos(theta), r * jnp.sin(theta), z], axis=-1)
    if field is not None:
        X = X + field
    return X


def make_cylinder(
    radius,
    length,
    thickness,
    material: J2PlaneStress,
    n_theta=32,
    n_z=17,
    *,
    ovality=0.0,
    eccentricity=0.0,
    modes=(),
    imperfection_field=None,
    end_axial="free",
    end_rotation="pinned",
    contact=True,
    gas_pressure=0.0,
    gas_gamma=1.4,
    cap_mass=0.0,
    contact_stiffness=1.0,
    n_zeta=5,
    ovality_shape="sine",
    dtype=None,
    contact_rows=False,
) -> ShellModel:
    """A closed cylinder with rigid end caps.

    **Arguments:**

    - `radius`: mid-surface radius R (m). `length`: L (m). `thickness`: t0 (m).
    - `material`: a :class:`J2PlaneStress`.
    - `n_theta`, `n_z`: nodes around and along (static; ``n_z >= 3``).
    - `ovality`: Delta0 = (a_max - a_min)/(a_max + a_min) of CASES.md, applied as the radial
      mode ``Delta0 R cos(2 theta) sin(pi z / L)`` (``ovality_shape="sine"``) or uniform along z
      (``"uniform"``).
    - `eccentricity`: Xi0, with ``t(theta) = t0 (1 + Xi0 cos theta)``.
    - `modes`: radial Fourier modes ``(n, m, amplitude (m), phase (rad))``:
      ``A cos(n (theta - phase)) sin(m pi z / L)`` (uniform in z if ``m = 0``).
    - `imperfection_field`: optional ``(n_theta, n_z, 3)`` displacement added to the nodes
      (e.g. a scaled buckling mode from :func:`jaximplode.shell.buckling_mode`).
    - `end_axial`: ``"free"`` (caps carry the end load, each end node free axially),
      ``"rigid"`` (the same load, each end ring translating as one rigid cap) or
      ``"held"``.
    - `end_rotation`: ``"pinned"`` (simply supported) or ``"clamped"``.
    - `gas_pressure`: initial internal gas pressure (Pa), 0 for none; `gas_gamma`.
    - `cap_mass`: mass of each end cap (kg), lumped onto its ring's axial motion.
    - `contact_rows`: with `contact`, also the between-rows self-contact (each node against
      the nearest patch of the wall's quads), for walls that meet across node rows
      (experimental and about four times the shell step's cost, so off by default).
    """
    dtype = dtype or jnp.result_type(float)
    f = lambda v: jnp.asarray(v, dtype)
    R, L, t0 = f(radius), f(length), f(thickness)
    th = jnp.asarray(np.arange(n_theta) * 2.0 * np.pi / n_theta, dtype)
    z = jnp.linspace(0.0, 1.0, n_z, dtype=dtype) * L
    TH, Z = jnp.meshgrid(th, z, indexing="ij")
    modes = tuple((int(n), int(m), f(a), f(p)) for n, m, a, p in modes)
    ov = f(ovality)
    if ovality_shape == "uniform":
        modes = modes + ((2, 0, ov * R, f(0.0)),)
        ov = f(0.0)
    X = _imperfect_positions(TH, Z, R, L, ov, modes, imperfection_field)
    t = t0 * (1.0 + f(eccentricity) * jnp.cos(TH))
    return _finish(
        X,
        t,
        R,
        L,
        L / (n_z - 1),
        material,
        n_theta,
        n_z,
        end_rotation=end_rotation,
        end_axial=end_axial,
        contact=contact,
        gas_pressure=gas_pressure,
        gas_gamma=gas_gamma,
        cap_mass=cap_mass,
        contact_stiffness=contact_stiffness,
        contact_rows=contact_rows,
        n_zeta=n_zeta,
        dtype=dtype,
    )


def make_ring(
    radius,
    thickness,
    material: J2PlaneStress,
    n_theta=64,
    *,
    depth=1.0,
    ovality=0.0,
    eccentricity=0.0,
    modes=(),
    imperfection_field=None,
    contact=True,
    gas_pressure=0.0,
    gas_gamma=1.4,
    contact_stiffness=1.0,
    n_zeta=5,
    dtype=None,
) -> ShellModel:
    """A plane-strain ring (one cross-section of depth `depth` m) with the same physics.
    `ovality` is ``Delta0 R cos(2 theta)``; `modes` are ``(n, amplitude, phase)``."""
    dtype = dtype or jnp.result_type(float)
    f = lambda v: jnp.asarray(v, dtype)
    R, t0, Ld = f(radius), f(thickness), f(depth)
    th = jnp.asarray(np.arange(n_theta) * 2.0 * np.pi / n_theta, dtype)[:, None]
    z = jnp.zeros_like(th)
    modes3 = tuple((int(n), 0, f(a), f(p)) for n, a, p in modes) + ((2, 0, f(ovality) * R, f(0.0)),)
    X = _imperfect_positions(th, z, R, Ld, f(0.0), modes3, imperfection_field)
    t = t0 * (1.0 + f(eccentricity) * jnp.cos(th))
    return _finish(
        X,
        t,
        R,
        Ld,
        Ld,
        material,
        n_theta,
        1,
        end_rotation="pinned",
        end_axial="free",
        contact=contact,
        gas_pressure=gas_pressure,
        gas_gamma=gas_gamma,
        cap_mass=0.0,
        contact_stiffness=contact_stiffness,
        n_zeta=n_zeta,
        dtype=dtype,
    )
