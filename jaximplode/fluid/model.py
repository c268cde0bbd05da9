r"""The multi-material diffuse-interface model (five-equation model).

Conservative variables per cell, in this order (``nm`` materials, ``nd`` velocity components):

``[α_1ρ_1 … α_nmρ_nm, ρu_1 … ρu_nd, ρE, α_1 … α_{nm-1}]``

and primitive variables ``[ρ_1 … ρ_nm, u_1 … u_nd, p, α_1 … α_{nm-1}]`` (phase densities
kg/m^3, velocities m/s, pressure Pa, volume fractions -). The last volume fraction is
:math:`1 - \sum_{k<nm} α_k`.

Equations (Kapila et al., Phys. Fluids 13, 2001; Allaire, Clerc & Kokh, J. Comput. Phys. 181,
2002), with the volume-fraction equation in the form of Johnsen & Colonius
(J. Comput. Phys. 219, 2006) and Coralic & Colonius (J. Comput. Phys. 274, 2014):

.. math::  \partial_t (α_kρ_k) + ∇·(α_kρ_k u) = 0,\quad
           \partial_t (ρu) + ∇·(ρu⊗u + p I) = 0,\quad
           \partial_t (ρE) + ∇·((ρE + p)u) = 0,
.. math::  \partial_t α_k + ∇·(α_k u) = (α_k + K_k)\,∇·u,\qquad
           α_k + K_k = α_k\,\frac{ρc_W^2}{ρ_kc_k^2}\ \ (\text{Kapila}),\ \ α_k\ \ (\text{Allaire}),

with Wood's mixture sound speed :math:`1/(ρc_W^2) = \sum_k α_k/(ρ_kc_k^2)`. The mixture
pressure is closed-form for EOS in Mie–Grüneisen form (see :mod:`jaximplode.eos.base`), which
keeps pressure and velocity exactly uniform across a material interface advected at uniform
(p, u): each phase keeps its own density and the closure is linear in α at fixed phase density.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from ..eos.base import AbstractEOS
from ..errors import InputError


def check_volume_fractions(alpha, field="volume_fraction", tol=1e-9):
    """Host-side check of user-given volume fractions ``(nm, ...)``: each in [0, 1] and
    summing to 1 (within `tol`). Raises `InputError` naming the field."""
    import numpy as np

    a = np.asarray(alpha, dtype=float)
    if np.any(~np.isfinite(a)) or np.any(a < -tol) or np.any(a > 1 + tol):
        bad = a[(a < -tol) | (a > 1 + tol) | ~np.isfinite(a)].ravel()[0]
        raise InputError(field, float(bad), "volume fractions in [0, 1]")
    s = a.sum(axis=0)
    if np.any(np.abs(s - 1) > tol):
        raise InputError(
            field,
            float(s.ravel()[np.argmax(np.abs(s - 1).ravel())]),
            "fractions whose sum over materials is 1",
        )


class FluidModel(eqx.Module):
    """The physics of the fluid: materials and model options.

    **Arguments:**

    - `materials`: tuple of `AbstractEOS`, one per material (``nm >= 1``).
    - `names`: material names (static), used for outputs.
    - `nd`: number of velocity components (static) = grid dimension.
    - `kapila`: include Kapila's K∇·u term (static, default True). It gives Wood's mixture
      sound speed and lets each phase compress along its own isentrope; without it
      (Allaire's model) a collapsing bubble stalls at R ≈ 0.87 R0 (tests/fluid/test_bubble.py
      setting) and a Mie–Grüneisen/air interface advected with the MC limiter went unstable.
      The K term needs the face velocity of the α equation to be the HLLC star mass flux
      per unit density (see `jaximplode.fluid.riemann`); with S* alone it blew up in the
      water–air shock tube.
    - `alpha_eps`: volume fraction (-) below which a phase's density is not trusted and its
      reference density is used in the closure instead (default 1e-12); set well below the
      trace fraction used for initial data (see `jaximplode.fluid.fill`). A phase whose
      density is zero (its partial density clipped after a step) is treated the same way;
      for an ideal gas this is the exact limit rho -> 0 of its closure terms.
    """

    materials: tuple
    names: tuple = eqx.field(static=True)
    nd: int = eqx.field(static=True)
    kapila: bool = eqx.field(static=True, default=True)
    alpha_eps: float = eqx.field(static=True, default=1e-12)

    def __check_init__(self):
        if len(self.materials) < 1:
            raise InputError("materials", len(self.materials), "at least one material")
        if len(self.names) != len(self.materials):
            raise InputError("materials", self.names, "one name per material")
        for m in self.materials:
            if not isinstance(m, AbstractEOS):
                raise InputError("materials", type(m).__name__, "AbstractEOS instances")

    # -- layout (static) --------------------------------------------------------
    @property
    def nm(self) -> int:
        return len(self.materials)

    @property
    def nvar(self) -> int:
        return 2 * self.nm + self.nd

    @property
    def i_mom(self) -> int:
        return self.nm

    @property
    def i_E(self) -> int:
        return self.nm + self.nd

    @property
    def i_alpha(self) -> int:
        return self.nm + self.nd + 1

    # -- closures -------------------------------------------------------------------
    def alphas(self, alpha_stored):
        """All ``nm`` volume fractions from the stored ``nm - 1`` (leading axis)."""
        if self.nm == 1:
            return jnp.ones((1,) + alpha_stored.shape[1:], alpha_stored.dtype)
        last = 1.0 - jnp.sum(alpha_stored, axis=0, keepdims=True)
        return jnp.concatenate([alpha_stored, last], axis=0)

    def _phase_rho_safe(self, rho_k, alpha):
        """Phase densities with trace phases replaced by the reference density."""
        ref = jnp.stack([jnp.broadcast_to(m.rho_ref, rho_k.shape[1:]) for m in self.materials])
        # a phase present in volume whose partial density was clipped to zero has no
        # density of its own: 0/0 in its closure (the ideal gas's xi = rho/((gamma-1) rho))
        ok = (alpha > self.alpha_eps) & (rho_k > 0)
        return jnp.where(ok, rho_k, ref.astype(rho_k.dtype))

    def mixture_terms(self, rho_k, alpha):
        """``(Σ α_k ξ_k, Σ α_k ξ_k π_k, pressure floor)`` of the mixture closure."""
        rs = self._phase_rho_safe(rho_k, alpha)
        sxi = 0.0
        sxipi = 0.0
        pcut = 0.0
        for k, m in enumerate(self.materials):
            xi = m.xi(rs[k])
            sxi = sxi + alpha[k] * xi
            sxipi = sxipi + alpha[k] * xi * m.ref_pressure(rs[k])
            pcut = pcut + alpha[k] * m.p_cut
        return sxi, sxipi, pcut

    def pressure_raw(self, rho_k, alpha, rhoe):
        """Mixture pressure (Pa) before the cutoff."""
        sxi, sxipi, _ = self.mixture_terms(rho_k, alpha)
        return (rhoe + sxipi) / sxi

    def pressure(self, rho_k, alpha, rhoe):
        """Mixture pressure (Pa), floored at the volume-fraction-weighted cutoff."""
        sxi, sxipi, pcut = self.mixture_terms(rho_k, alpha)
        return jnp.maximum((rhoe + sxipi) / sxi, pcut)

    def internal_energy_density(self, rho_k, alpha, p):
        """Mixture internal energy per unit volume ρe (J/m^3) at pressure p (Pa)."""
        sxi, sxipi, _ = self.mixture_terms(rho_k, alpha)
        return sxi * p - sxipi

    def phase_impedances(self, rho_k, alpha, p):
        """``ρ_k c_k^2`` (Pa) per phase, floored at a tiny positive value."""
        rs = self._phase_rho_safe(rho_k, alpha)
        z = jnp.stack([rs[k] * m.sound_speed_sq(rs[k], p) for k, m in enumerate(self.materials)])
        return jnp.maximum(z, 1e-30)

    def sound_speed_sq(self, rho_k, alpha, p):
        """Frozen mixture sound speed squared (m^2/s^2) of the five-equation model,
        :math:`ξc^2 = Σ_k α_kξ_k ρ_k c_k^2/ρ` (Allaire et al. 2002). It bounds Wood's
        speed from above, which is what the wave-speed estimates need."""
        rs = self._phase_rho_safe(rho_k, alpha)
        rho = jnp.sum(alpha * rho_k, axis=0)
        num = 0.0
        sxi = 0.0
        for k, m in enumerate(self.materials):
            xi = m.xi(rs[k])
            num = num + alpha[k] * xi * rs[k] * m.sound_speed_sq(rs[k], p)
            sxi = sxi + alpha[k] * xi
        return num / (sxi * rho)

    def divergence_coefficient(self, rho_k, alpha, p):
        """:math:`α_k + K_k` for the stored volume fractions, shape ``(nm-1, ...)``."""
        a = alpha[: self.nm - 1]
        if not self.kapila:
            return a
        z = self.phase_impedances(rho_k, alpha, p)
        zw = 1.0 / jnp.sum(alpha / z, axis=0)
        return a * zw / z[: self.nm - 1]

    # -- conversions -------------------------------------------------------------------
    def split_prim(self, q):
        nm, nd = self.nm, self.nd
        rho_k = q[:nm]
        u = q[nm : nm + nd]
        p = q[nm + nd]
        alpha = self.alphas(q[nm + nd + 1 :])
        return rho_k, u, p, alpha

    def to_partial(self, q):
        """Primitives with phase densities replaced by partial densities α_kρ_k."""
        alpha = self.alphas(q[self.i_alpha :])
        return jnp.concatenate([alpha * q[: self.nm], q[self.nm :]], axis=0)

    def from_partial(self, w):
        """Inverse of `to_partial`."""
        alpha = self.alphas(w[self.i_alpha :])
        rho_k = w[: self.nm] / jnp.maximum(alpha, self.alpha_eps)
        return jnp.concatenate([rho_k, w[self.nm :]], axis=0)

    def prim_to_cons(self, q):
        rho_k, u, p, alpha = self.split_prim(q)
        ar = alpha * rho_k
        rho = jnp.sum(ar, axis=0)
        rhoe = self.internal_energy_density(rho_k, alpha, p)
        rE = rhoe + 0.5 * rho * jnp.sum(u**2, axis=0)
        return jnp.concatenate([ar, rho * u, rE[None], q[self.i_alpha :]], axis=0)

    def cons_to_prim(self, U):
        nm, nd = self.nm, self.nd
        ar = U[:nm]
        rho = jnp.sum(ar, axis=0)
        u = U[nm : nm + nd] / rho
        rhoe = U[nm + nd] - 0.5 * rho * jnp.sum(u**2, axis=0)
        a_st = U[nm + nd + 1 :]
        alpha = self.alphas(a_st)
        rho_k = ar / jnp.maximum(alpha, self.alpha_eps)
        p = self.pressure(rho_k, alpha, rhoe)
        return jnp.concatenate([rho_k, u, p[None], a_st], axis=0)

    def density(self, q):
        rho_k, _, _, alpha = self.split_prim(q)
        return jnp.sum(alpha * rho_k, axis=0)

    def sound_speed_prim(self, q):
        rho_k, _, p, alpha = self.split_prim(q)
        return jnp.sqrt(jnp.maximum(self.sound_speed_sq(rho_k, alpha, p), 1e-30))
