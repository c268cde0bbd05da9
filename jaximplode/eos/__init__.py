"""Equations of state (layer 1: pure functions of state and constants)."""

from .base import AbstractEOS as AbstractEOS
from .ideal_gas import IdealGas as IdealGas
from .linear_polynomial import LinearPolynomial as LinearPolynomial
from .mie_gruneisen import MieGruneisen as MieGruneisen
from .stiffened_gas import StiffenedGas as StiffenedGas
