r"""LS-DYNA's linear-polynomial EOS (``*EOS_LINEAR_POLYNOMIAL``).

:math:`p = C_0 + C_1\mu + C_2\mu^2 + C_3\mu^3 + (C_4 + C_5\mu + C_6\mu^2)E`, with
:math:`\mu = \rho/\rho_0 - 1` and :math:`E = \rho_0 e` the internal energy per unit reference
volume (J/m^3). As in LS-DYNA, the :math:`C_2` and :math:`C_6` terms are dropped in expansion
(:math:`\mu < 0`). With :math:`C_0..C_3 = C_6 = 0`, :math:`C_4 = C_5 = \gamma - 1` it is the ideal
gas (CASES.md, air).
"""

from __future__ import annotations

import equinox as eqx

from .._custom_types import Array
from .base import AbstractEOS, as_leaf, check_positive


class LinearPolynomial(AbstractEOS):
    """Linear polynomial EOS. Constants `c0`..`c3` in Pa, `c4`..`c6` dimensionless,
    `rho0` (kg/m^3) the reference density, `p_cut` (Pa) the pressure floor."""

    rho0: Array = eqx.field(converter=as_leaf)
    c0: Array = eqx.field(converter=as_leaf, default=0.0)
    c1: Array = eqx.field(converter=as_leaf, default=0.0)
    c2: Array = eqx.field(converter=as_leaf, default=0.0)
    c3: Array = eqx.field(converter=as_leaf, default=0.0)
    c4: Array = eqx.field(converter=as_leaf, default=0.0)
    c5: Array = eqx.field(converter=as_leaf, default=0.0)
    c6: Array = eqx.field(converter=as_leaf, default=0.0)
    p_cut: Array = eqx.field(converter=as_leaf, default=0.0)

    def __check_init__(self):
        check_positive(self, "rho0", self.rho0, minimum=0.0)

    @property
    def rho_ref(self):
        return self.rho0

    def ref_pressure(self, rho):
        mu = rho / self.rho0 - 1.0
        comp = (mu > 0).astype(mu.dtype)
        return self.c0 + self.c1 * mu + comp * self.c2 * mu**2 + self.c3 * mu**3

    def gruneisen_rho(self, rho):
        mu = rho / self.rho0 - 1.0
        comp = (mu > 0).astype(mu.dtype)
        return (self.c4 + self.c5 * mu + comp * self.c6 * mu**2) * self.rho0

    @classmethod
    def ideal_gas(cls, gamma=1.4, rho0=1.3, p_cut=0.0):
        """The ideal gas written as a linear polynomial (CASES.md air)."""
        return cls(rho0=rho0, c4=gamma - 1.0, c5=gamma - 1.0, p_cut=p_cut)
