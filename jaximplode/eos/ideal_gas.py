r"""Ideal gas, :math:`p = (\gamma - 1)\rho e`."""

from __future__ import annotations

import equinox as eqx

from .._custom_types import Array
from .base import AbstractEOS, as_leaf, check_positive


class IdealGas(AbstractEOS):
    """Calorically perfect ideal gas.

    **Arguments:**

    - `gamma`: ratio of specific heats (-), > 1. Air: 1.4.
    - `rho_ref`: reference density (kg/m^3). Air at 1 atm, 15 °C: 1.225; CASES.md uses 1.3.
    - `p_cut`: pressure floor (Pa). Default 0.
    """

    gamma: Array = eqx.field(converter=as_leaf)
    rho_ref: Array = eqx.field(converter=as_leaf, default=1.3)
    p_cut: Array = eqx.field(converter=as_leaf, default=0.0)

    def __check_init__(self):
        check_positive(self, "gamma", self.gamma, minimum=1.0)

    def ref_pressure(self, rho):
        return 0.0 * rho

    def gruneisen_rho(self, rho):
        return (self.gamma - 1.0) * rho
