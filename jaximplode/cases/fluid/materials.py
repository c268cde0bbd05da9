"""The fluid case's materials: the equation of state of a material table (host side).

A table names its ``eos`` (``mie-gruneisen``, ``stiffened-gas``, ``ideal-gas``,
``linear-polynomial``: :data:`~.defaults.EOS_PARAMS`), overrides its constants and sets a
``cutoff`` pressure (Pa, ``"none"`` for no cutoff)."""

from __future__ import annotations

from ...eos import IdealGas, LinearPolynomial, MieGruneisen, StiffenedGas
from ...errors import InputError
from .defaults import EOS_PARAMS
from .number import checked_number


def build_material(name, spec, field=None):
    """The EOS of a material table; `field` is its dotted path (default ``materials.<name>``)."""
    f = field or f"materials.{name}"
    spec = dict(spec)
    eos = spec.pop("eos", None)
    if eos not in EOS_PARAMS:
        raise InputError(f"{f}.eos", eos, ", ".join(EOS_PARAMS))
    cutoff = spec.pop("cutoff", 0.0)
    params = dict(EOS_PARAMS[eos])
    for k, v in spec.items():
        if k not in params:
            raise InputError(f"{f}.{k}", v, f"a key of {eos}: {', '.join(params)}, cutoff")
        params[k] = v
    cut = (
        checked_number(f"{f}.cutoff", cutoff, accepted="a pressure (Pa)")
        if cutoff != "none"
        else -1e30
    )
    if eos == "mie-gruneisen":
        checked_number(f"{f}.rho0", params["rho0"], 0, accepted="> 0 (kg/m^3)")
        checked_number(f"{f}.C", params["C"], 0, accepted="> 0 (m/s)")
        checked_number(f"{f}.S1", params["S1"], 0, accepted="> 0")
        checked_number(f"{f}.gamma0", params["gamma0"], 0, accepted="> 0")
        return MieGruneisen(**params, p_cut=cut)
    if eos == "stiffened-gas":
        checked_number(f"{f}.gamma", params["gamma"], 1, accepted="> 1")
        checked_number(f"{f}.p_inf", params["p_inf"], 0, lo_open=False, accepted=">= 0 (Pa)")
        checked_number(f"{f}.rho_ref", params["rho_ref"], 0, accepted="> 0 (kg/m^3)")
        return StiffenedGas(**params, p_cut=cut)
    if eos == "ideal-gas":
        checked_number(f"{f}.gamma", params["gamma"], 1, accepted="> 1")
        checked_number(f"{f}.rho_ref", params["rho_ref"], 0, accepted="> 0 (kg/m^3)")
        return IdealGas(**params, p_cut=cut)
    checked_number(f"{f}.rho0", params["rho0"], 0, accepted="> 0 (kg/m^3)")
    if float(params["c4"]) <= 0:
        raise InputError(f"{f}.c4", params["c4"], "> 0 (the energy coefficient)")
    return LinearPolynomial(**params, p_cut=cut)
