"""Approximate Riemann solvers for the five-equation model.

HLLC (Toro, Spruce & Speares, Shock Waves 4, 1994) with the volume-fraction treatment of
Johnsen & Colonius (J. Comput. Phys. 219, 2006): the volume fractions are upwinded by the sign
of the contact speed S*, and the face velocity of both the α flux and ∇·u is the star mass
flux per unit density, fac_K S* with fac_K = (S_K - u_K)/(S_K - S*) (as in MFC, Coralic &
Colonius, J. Comput. Phys. 274, 2014). Wave
speeds are Davis's estimates (SIAM J. Sci. Stat. Comput. 9, 1988). The robust fallback is HLL
(Harten, Lax & van Leer 1983) wherever the HLLC star state is not ordered or not finite.

`JumpScaledHLLC` is HLLC on face states whose normal-velocity jump is scaled down where the
jump is not acoustic: the form of Thornber, Mosedale, Drikakis, Youngs & Williams (J.
Comput. Phys. 227, 2008, eq. 11), with this project's acoustic sensor in place of their
local Mach number (see the class).
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax.numpy as jnp


class AbstractRiemannSolver(eqx.Module):
    @abc.abstractmethod
    def __call__(self, model, qL, qR, axis: int):
        """Numerical flux through faces normal to velocity component `axis`.

        **Arguments:** `model` the `FluidModel`; `qL`, `qR` primitive face states
        ``(nvar, *faces)``. **Returns:** ``(flux (nvar, *faces), face velocity (*faces))``
        with the flux of the volume-fraction rows being ``α u_face``.
        """


def _physical(model, q, axis):
    rho_k, u, p, alpha = model.split_prim(q)
    ar = alpha * rho_k
    rho = jnp.sum(ar, axis=0)
    un = u[axis]
    rhoe = model.internal_energy_density(rho_k, alpha, p)
    rE = rhoe + 0.5 * rho * jnp.sum(u**2, axis=0)
    U = jnp.concatenate([ar, rho * u, rE[None]], axis=0)
    mom = rho * u * un
    mom = mom.at[axis].add(p)
    F = jnp.concatenate([ar * un, mom, ((rE + p) * un)[None]], axis=0)
    c = jnp.sqrt(jnp.maximum(model.sound_speed_sq(rho_k, alpha, p), 1e-30))
    return U, F, rho, un, p, c, u


class HLLC(AbstractRiemannSolver):
    """HLLC with an HLL fallback (see module docstring)."""

    def __call__(self, model, qL, qR, axis: int):
        nm = model.nm
        UL, FL, rL, uL, pL, cL, vL = _physical(model, qL, axis)
        UR, FR, rR, uR, pR, cR, vR = _physical(model, qR, axis)
        SL = jnp.minimum(uL - cL, uR - cR)
        SR = jnp.maximum(uL + cL, uR + cR)
        mL = rL * (SL - uL)
        mR = rR * (SR - uR)
        den = mL - mR
        den = jnp.where(den == 0, 1e-30, den)
        Ss = (pR - pL + mL * uL - mR * uR) / den

        def star(U, rho, un, p, S, v):
            dS = S - Ss
            dS = jnp.where(dS == 0, 1e-30, dS)
            fac = (S - un) / dS
            vs = v.at[axis].set(Ss)
            rE = U[-1]
            Es = rE + (Ss - un) * (rho * Ss + p / jnp.where(S == un, 1e-30, S - un))
            return jnp.concatenate([U[:nm] * fac, rho * fac * vs, (fac * Es)[None]], axis=0)

        # Only the star state on the side of the contact is needed: select it first.
        left = Ss >= 0
        pick = lambda a, b: jnp.where(left, a, b)
        UK, FK, SK = pick(UL, UR), pick(FL, FR), pick(SL, SR)
        Fs = FK + SK * (star(UK, pick(rL, rR), pick(uL, uR), pick(pL, pR), SK, pick(vL, vR)) - UK)
        F = jnp.where(SL >= 0, FL, jnp.where(SR <= 0, FR, Fs))

        dSLR = jnp.where(SR - SL == 0, 1e-30, SR - SL)
        Fhll = (SR * FL - SL * FR + SL * SR * (UR - UL)) / dSLR
        Fhll = jnp.where(SL >= 0, FL, jnp.where(SR <= 0, FR, Fhll))
        good = (SL <= Ss) & (Ss <= SR) & jnp.all(jnp.isfinite(F), axis=0)
        F = jnp.where(good, F, Fhll)

        # The face velocity of the volume-fraction flux and of ∇·u is the HLLC star mass flux
        # per unit density, fac_K S* (Coralic & Colonius 2014; as in MFC): the same
        # compression the partial densities see, so that each phase density follows its own
        # compression under Kapila's term. With uniform (p, u), fac_K = 1 and it is u.
        us = jnp.clip(Ss, SL, SR)
        facL = (SL - uL) / jnp.where(SL - us == 0, 1e-30, SL - us)
        facR = (SR - uR) / jnp.where(SR - us == 0, 1e-30, SR - us)
        ustar = jnp.where(Ss >= 0, facL, facR) * us
        ustar = jnp.where(good, ustar, us)
        uf = jnp.where(SL >= 0, uL, jnp.where(SR <= 0, uR, ustar))
        if nm > 1:
            aL = qL[model.i_alpha :]
            aR = qR[model.i_alpha :]
            a_up = jnp.where(uf >= 0, aL, aR)
            F = jnp.concatenate([F, a_up * uf], axis=0)
        return F, uf


class JumpScaledHLLC(AbstractRiemannSolver):
    """HLLC on face states whose normal-velocity jump is scaled by ``z`` in [0, 1]:
    ``u_L, u_R -> (u_L + u_R)/2 +- z (u_L - u_R)/2`` (Thornber et al. 2008, eq. 11).

    HLLC's face pressure carries the dissipation ``rho c (u_L - u_R)/2``. In a flow that
    varies slowly against the acoustic time (the near field of a wall moving at a low
    Helmholtz number kR) that term is ``1/kR`` times larger than the flow's own pressure, and
    on coarse cells it dominates: a wall moving in lobe mode 2 at kR = 0.1 sees 1.42 times
    the exact added mass with plain HLLC on 8 cells across R
    (``docs/method/mode-a.md``, "Why that scheme: the lobe added mass"). Thornber's
    ``z = min(1, M)`` removes it but, in a liquid, also at shocks and acoustic fronts (whose
    flow Mach number is small: 0.005 behind a 10 MPa shock in water). `sensor`:

    - ``"acoustic"`` (default; this project's sensor, not from a paper):
      ``z = min(1, |p_L - p_R| / (Z |u_L - u_R|))`` with ``Z`` the mean impedance
      ``rho c`` of the two states. A simple acoustic wave or shock has ``|dp| = Z |du|`` and
      keeps plain HLLC; a jump with no velocity difference (a contact) too. There is no
      constant to set.
    - ``"mach"``: Thornber's ``z = min(1, max(M_L, M_R))``, for comparison.

    `base` is the HLLC solver applied to the scaled states.
    """

    sensor: str = "acoustic"
    base: HLLC = HLLC()

    def __check_init__(self):
        if self.sensor not in ("acoustic", "mach"):
            raise ValueError(f"JumpScaledHLLC.sensor = {self.sensor!r}: use 'acoustic' or 'mach'")

    def __call__(self, model, qL, qR, axis: int):
        iu = model.i_mom + axis
        uL, uR = qL[iu], qR[iu]
        cL, cR = model.sound_speed_prim(qL), model.sound_speed_prim(qR)
        if self.sensor == "mach":
            nd, i0 = model.nd, model.i_mom
            speed = lambda q: jnp.sqrt(jnp.sum(q[i0 : i0 + nd] ** 2, axis=0))
            z = jnp.minimum(1.0, jnp.maximum(speed(qL) / cL, speed(qR) / cR))
        else:
            Z = 0.5 * (model.density(qL) * cL + model.density(qR) * cR)
            du = Z * jnp.abs(uL - uR)
            dp = jnp.abs(qL[model.i_E] - qR[model.i_E])
            z = jnp.where(du > dp, dp / jnp.where(du > 0, du, 1.0), 1.0)
        mean, half = 0.5 * (uL + uR), 0.5 * (uL - uR)
        qL = qL.at[iu].set(mean + z * half)
        qR = qR.at[iu].set(mean - z * half)
        return self.base(model, qL, qR, axis)
