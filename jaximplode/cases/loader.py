"""A case as the four things a Python user runs: :func:`load`.

``load(CASE)`` turns a built-in name, a TOML path or a case dict (of the ``implosion``
kind) into ``(system, state0, params, disc)``: the
:class:`~jaximplode.integrate.ImplosionSystem`, its initial state, the
:class:`~jaximplode.params.Params` and the
:class:`~jaximplode.discretisation.Discretisation`, ready for
:func:`jaximplode.simulate`. The host side of a run happens here, once: validation, the
calibration of the wall thickness (where the case asks for it), the collapse-pressure
predictor (:func:`~jaximplode.cases.implosion_kind.predict`: the shell's pre-collapse
equilibrium, where the coupled run starts, in water at rest at the collapse pressure) and
the shell's sub-step count (the case's ``coupling.shell_substeps``, or the nominal build's
when it is 0). Nothing traced reads the case dict: a traced run differentiates ``params``,
the start held at the nominal equilibrium (:class:`~jaximplode.ImplosionDesign` also traces
the predictor).

A float32 start built this way rounds the shell's reference metrics in float32 (a
membrane-strain error of order 1e-5 at the start); ``jaximplode run`` takes them from a
float64 build instead (:func:`~jaximplode.cases.implosion_kind.build_coupled`).
"""

from __future__ import annotations

import copy
from typing import NamedTuple

import jax
import jax.numpy as jnp

from ..errors import InputError

__all__ = ["Loaded", "load"]


class Loaded(NamedTuple):
    """What :func:`load` returns."""

    system: object  # ImplosionSystem
    state0: object  # CoupledState
    params: object  # Params (JAX arrays of the case's dtype)
    disc: object  # Discretisation
    case: dict  # the resolved case (calibrated thickness in place)


def load(case, *sets: str, dtype: str = "float32") -> Loaded:
    """``(system, state0, params, disc, case)`` of an ``implosion`` case.

    **Arguments:** `case`: a built-in name (``jaximplode cases``), a TOML path or a case
    dict; `sets`: ``"KEY=VALUE"`` overrides as ``--set`` takes them; `dtype`: the coupled
    run's ``"float32"`` (default, as ``jaximplode run``) or ``"float64"`` (x64 enabled).
    The predictor runs in the case's ``solver.dtype``, as in ``jaximplode run``.
    Switches JAX's persistent compilation cache on unless one is configured
    (:func:`jaximplode.cache.enable_compilation_cache`: ``JAXIMPLODE_CACHE_DIR`` or
    ``~/.cache/jaximplode/jax``).
    """
    from ..cache import enable_compilation_cache
    from ..config import apply_overrides, check_unknown_keys, get_kind, load_case
    from ..discretisation import Discretisation
    from ..integrate import ImplosionSystem
    from ..params import Params
    from . import implosion_kind as IK

    enable_compilation_cache()
    c = copy.deepcopy(case) if isinstance(case, dict) else load_case(str(case))
    apply_overrides(c, list(sets))
    kind = get_kind(c.get("kind"))
    if kind.name != "implosion":
        raise InputError("kind", kind.name, '"implosion" (load builds the coupled run)')
    check_unknown_keys(c, kind)
    IK.validate(c)
    if dtype not in ("float32", "float64"):
        raise InputError("dtype", dtype, '"float32" or "float64"')
    if dtype == "float64" and not jax.config.jax_enable_x64:
        raise InputError("dtype", dtype, "float64 only with jax_enable_x64 set")
    if c["coupling"]["fluid"] != "axisymmetric":
        raise InputError("coupling.fluid", c["coupling"]["fluid"], '"axisymmetric" (mode (b))')
    if float(c["calibration"]["target_collapse_pressure"]) > 0:
        c["tube"]["thickness"] = IK.calibrate(c)[0]
    pred = IK.predict(c)
    sp, p_hold = pred.state_at_peak, float(pred.collapse_pressure_absolute)
    disc = Discretisation.from_case(c, dtype)
    if disc.shell_substeps <= 0:
        with IK.x64_context(c):
            cs = IK.build_coupled(c, dtype, sp.x, sp.hist, p_hold)[0]
        disc = disc.with_substeps(int(cs.n_sub))
    params = Params.from_case(c).astype(dtype)
    f = jnp.float64 if dtype == "float64" else jnp.float32
    cast = lambda v: jnp.asarray(v, f)
    system = ImplosionSystem(disc, cast(sp.x), jax.tree.map(cast, sp.hist), cast(p_hold))
    return Loaded(system, system.init(params), params, disc, c)
