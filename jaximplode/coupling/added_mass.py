"""Added inertia of the water for the shell's non-axisymmetric motion.

In the 2D axisymmetric coupling the fluid only sees the area enclosed at each station, i.e. the
n = 0 (breathing) part of the radial motion; an inextensional lobe mode (n >= 1) changes that
area only to second order. The water it moves is represented by the potential-flow added mass
of a circular cylinder: a radial surface motion ``w_n cos(n theta)`` of a cylinder of radius R
in an unbounded incompressible fluid of density rho carries the surface pressure
``rho (R/n) dw_n/dt cos(n theta)`` (Lamb, *Hydrodynamics*, 1932, art. 68; Junger & Feit,
*Sound, Structures and Their Interaction*, 1986, ch. 7), i.e. an added mass ``rho R / n`` per
unit area for harmonic n (n = 1 is the rigid sideways motion, ``rho pi R^2`` per length).
It is the low-frequency limit of Geers' doubly asymptotic approximation; the radiation damping
of the lobe modes and the axial variation of the mode (``kR = m pi R / L`` small for the tubes
of interest) are neglected.

The added mass is diagonal in the circumferential Fourier index, the structural mass is
diagonal in the nodes, so the radial acceleration solves ``(M + M_a) a_r = f_r`` with a few
fixed-point sweeps about the section-mean mass (the mass varies by the eccentricity, a few
per cent, so three sweeps reach round-off of float32).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from jaximplode.shell.model import tie_end_rings

__all__ = ["AddedMass"]


class AddedMass(eqx.Module):
    """Accelerations of nodal forces with the fluid's added mass on the lobe modes.

    **Fields:** `e_r` ``(nt, nz, 3)`` the reference radial unit vectors; `mass` ``(nt, nz)``
    (kg); `m_add` ``(nt//2 + 1, nz)`` the added mass of each harmonic at each node row (kg,
    zero for n = 0); `free` ``(nt, nz, 3)``; `sweeps` and `tie` (static: the shell's end
    rings translate axially as rigid caps, ``end_axial = "rigid"``).
    """

    e_r: jax.Array
    mass: jax.Array
    m_add: jax.Array
    free: jax.Array
    sweeps: int = eqx.field(static=True, default=3)
    tie: bool = eqx.field(static=True, default=False)

    @classmethod
    def build(cls, shell, rho, radius=None, enabled=True):
        """For a :class:`~jaximplode.shell.ShellModel` in a fluid of density `rho`
        (kg/m^3); `radius` (m) defaults to the shell's outer radius."""
        X = shell.X
        nt, nz = shell.n_theta, shell.n_z
        th = jnp.arctan2(X[..., 1], X[..., 0])
        e_r = jnp.stack([jnp.cos(th), jnp.sin(th), jnp.zeros_like(th)], axis=-1)
        R = shell.radius + 0.5 * jnp.mean(shell.thickness) if radius is None else radius
        w = jnp.ones((nz,), X.dtype).at[0].set(0.5).at[-1].set(0.5)
        area = shell.radius * shell.dtheta * shell.dz * w  # wall area per node (m^2)
        n = jnp.arange(nt // 2 + 1, dtype=X.dtype)
        per_area = jnp.where(n > 0, rho * R / jnp.maximum(n, 1.0), 0.0)
        m_add = per_area[:, None] * area[None, :]
        if not enabled:
            m_add = jnp.zeros_like(m_add)
        return cls(e_r, shell.mass, m_add, shell.free, tie=shell.end_axial == "rigid")

    def _solve(self, rhs, diag):
        nt = rhs.shape[0]
        return jnp.fft.irfft(jnp.fft.rfft(rhs, axis=0) / diag, n=nt, axis=0)

    def _radial_solve(self, rhs):
        """``a`` with ``(M + M_a) a = rhs`` for a radial field ``(nt, nz)``."""
        m = self.mass
        mbar = jnp.mean(m, axis=0, keepdims=True)
        diag = mbar + self.m_add
        a = self._solve(rhs, diag)
        for _ in range(self.sweeps):
            a = self._solve(rhs - (m - mbar) * a, diag)
        return a

    def split(self, f):
        fr = jnp.sum(f * self.e_r, axis=-1)
        return fr, f - fr[..., None] * self.e_r

    def __call__(self, f):
        """Accelerations (m/s^2) of nodal forces `f` (N) with the added mass."""
        fr, ft = self.split(f)
        ar = self._radial_solve(fr)
        return self.constrain(ft / self.mass[..., None] + ar[..., None] * self.e_r)

    def constrain(self, a):
        """`a` restricted to the supports' motions (:meth:`ShellModel.constrain`; the added
        mass is radial, the rigid caps' tie axial, so the two do not mix)."""
        return tie_end_rings(a * self.free, self.mass, self.tie)

    def kick(self, vh, f, h):
        """The second half-kick ``v = vh + h/2 (M + M_a)^-1 f`` (m/s)."""
        return self.constrain(vh + 0.5 * h * self(f))

    def operator(self, vr):
        """``M_a v_r`` (kg m/s per node): the added-mass momentum of a radial velocity field
        ``(nt, nz)``."""
        nt = vr.shape[0]
        return jnp.fft.irfft(jnp.fft.rfft(vr, axis=0) * self.m_add, n=nt, axis=0)

    def kinetic_energy(self, v):
        """Kinetic energy (J) of the water moved by the lobe modes of velocity `v`."""
        vr = jnp.sum(v * self.e_r, axis=-1) * self.free[..., 0]
        return 0.5 * jnp.sum(vr * self.operator(vr))
