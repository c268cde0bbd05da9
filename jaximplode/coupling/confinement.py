"""An elastic, thick-walled confinement tube: the bore as a locally reacting compliant wall.

The confinement of the semi-confined set-up (CASES.md: Al 6061-T6, inner diameter 178 mm,
wall 25.4 mm) is by default rigid. An elastic one lowers the water-hammer peak, because the
tube's bore swells under the pressure and stores water: the pressure waves in the column
travel at the Korteweg speed

    c_K = c / sqrt(1 + 2 rho c^2 C / a)

with ``C`` the bore's radial compliance (m/Pa) and ``a`` its radius (Korteweg 1878; Wylie &
Streeter, *Fluid Transients*, 1978, ch. 2, for the thick-walled form), and the arrest of a
column moving at ``u`` gives ``rho c_K u`` instead of ``rho c u`` (about 12 % less for the
experiment's confinement).

**Model.** Each axial column of the fluid's outer face is a wall ring of its own (a locally
reacting wall: the tube's axial bending, whose length scale ``sqrt(a h)`` = 48 mm is much
shorter than the water hammer's wavelengths, is left out), whose radial displacement ``xi``
(m) and velocity ``v`` (m/s) follow

    m xi'' = (p - p_out) - xi / C,

with

- the Lamé compliance of a thick tube with open ends (plane stress) at its bore,
  ``C = (a / E) ((a^2 + b^2) / (b^2 - a^2) + nu)`` (m/Pa), ``b`` the outer radius;
- ``m = rho_s (b^2 - a^2) / (2 a)`` (kg/m^2), the wall's mass per unit bore area (its
  kinetic energy as if it moved with the bore; the wall's ring frequency, 7.6 kHz for the
  experiment, is far above the water hammer's, so the inertia hardly matters);
- ``p`` the fluid's face pressure and ``p_out`` the pressure outside the tube (the vessel's
  water, the loading pressure; at the start both are equal and ``xi = 0``).

The fluid sees the wall where its grid face is (the small-displacement, acoustic
approximation of :class:`jaximplode.fluid.boundary.Wall`: the face's Riemann problem has
the wall's normal velocity, so water flows through the fixed face into the swell; 50 µm at
10 MPa). The mass and energy that leave the grid that way are the swell's and are kept in
the ledger.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from ..eos.base import as_leaf
from ..errors import InputError

__all__ = ["ElasticConfinement", "lame_compliance"]


def lame_compliance(a, b, E, nu):
    """Radial displacement of the bore (m) per unit bore pressure (Pa) of a thick tube of
    inner radius `a` and outer radius `b` (m), Young's modulus `E` (Pa) and Poisson's ratio
    `nu`, open ends (plane stress, Lamé)."""
    return a / E * ((a * a + b * b) / (b * b - a * a) + nu)


class ElasticConfinement(eqx.Module):
    """The compliant bore (see the module docstring). **Fields:** `compliance` (m/Pa),
    `mass` (kg/m^2 of bore). Build with :meth:`tube`."""

    compliance: object = eqx.field(converter=as_leaf)
    mass: object = eqx.field(converter=as_leaf)

    @classmethod
    def tube(cls, a, thickness, E, nu, rho):
        """A tube of bore radius `a` (m), wall `thickness` (m), Young's modulus `E` (Pa),
        Poisson's ratio `nu` and density `rho` (kg/m^3)."""
        for name, v, ok, rng in (
            ("setup.confinement_inner_diameter", 2.0 * a, a > 0, "> 0 m"),
            ("setup.confinement_thickness", thickness, thickness > 0, "> 0 m"),
            ("setup.confinement_E", E, E > 0, "> 0 Pa"),
            ("setup.confinement_nu", nu, -1 < nu < 0.5, "in (-1, 0.5)"),
            ("setup.confinement_rho", rho, rho > 0, "> 0 kg/m^3"),
        ):
            if not ok:
                raise InputError(name, v, rng)
        b = a + thickness
        return cls(lame_compliance(a, b, E, nu), rho * (b * b - a * a) / (2.0 * a))

    def korteweg_speed(self, rho, c, a):
        """The long-wave speed (m/s) of pressure waves in water of density `rho` (kg/m^3)
        and sound speed `c` (m/s) filling the bore of radius `a` (m)."""
        return c / jnp.sqrt(1.0 + 2.0 * rho * c * c * self.compliance / a)

    def advance(self, xi, v, p, p_out, dt):
        """One step `dt` (s) of the rings ``(xi, v)`` (m, m/s; outward) under the face
        pressure `p` (Pa, the step's mean) and the outside pressure `p_out` (Pa):
        symplectic Euler (the velocity first, then the position with the new velocity)."""
        a = ((p - p_out) - xi / self.compliance) / self.mass
        v1 = v + dt * a
        return xi + dt * v1, v1

    def energy(self, xi, v):
        """Kinetic plus strain energy per unit bore area (J/m^2)."""
        return 0.5 * self.mass * v * v + 0.5 * xi * xi / self.compliance
