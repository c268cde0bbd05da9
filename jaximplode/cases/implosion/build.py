"""The coupled model of an ``implosion`` case: ``(CoupledSolver, CoupledState, Sensors)``
from a validated case and the shell's start (host side, traceable in the design leaves).

The case is loaded as :class:`~jaximplode.params.Params` and a
:class:`~jaximplode.discretisation.Discretisation` and built by
:func:`jaximplode.builders.coupled_solver`. A concrete float32 build takes its shell's
reference metrics and its split start from a float64 build, once, on the host.
"""

from __future__ import annotations

import copy

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import shell_cases as SC
from .geometry import fluid_nodes


def _dtype(name):
    return jnp.float64 if name == "float64" else jnp.float32


def riemann_solver(case):
    """The fluid's Riemann solver of `case` (``numerics.riemann``): a name of
    :data:`~jaximplode.cases.fluid_kind.RIEMANN_SOLVERS` (``"hllc"``, ``"jump-scaled"``:
    :class:`~jaximplode.fluid.riemann.JumpScaledHLLC`, HLLC without the velocity-jump
    dissipation where the jump is not acoustic), or ``"auto"``: HLLC in mode (b), the
    validated path, and the jump-scaled solver in mode (a), whose lobes the fluid carries
    (docs/method/mode-a.md)."""
    from ..fluid.defaults import RIEMANN_SOLVERS

    name = case["numerics"]["riemann"]
    if name == "auto":
        name = "jump-scaled" if case["coupling"]["fluid"] == "3d" else "hllc"
    return RIEMANN_SOLVERS[name]()


def build_coupled(
    case, dtype, shell_x0, shell_hist0, p_hold, *, thickness=None, E=None, ovality=None
):
    """``(CoupledSolver, CoupledState, Sensors)`` of a validated case: the shell starts at
    `shell_x0` / `shell_hist0` (its own frame, e.g. the predictor's pre-collapse
    equilibrium), the water at rest at `p_hold` (Pa, absolute). `thickness`, `E`,
    `ovality` may be traced (design gradients).

    The case is loaded as :class:`~jaximplode.params.Params` and a
    :class:`~jaximplode.discretisation.Discretisation` and built by
    :func:`jaximplode.builders.coupled_solver`. A concrete float32 build takes its shell's
    reference metrics and its split start from the float64 build
    (:func:`_float32_reference`)."""
    from ...builders import coupled_solver
    from ...discretisation import Discretisation
    from ...params import Params

    params = with_design(Params.from_case(case), thickness=thickness, E=E, ovality=ovality)
    disc = Discretisation.from_case(case, dtype)
    concrete = all(
        v is None or not isinstance(v, jax.core.Tracer) for v in (shell_x0, thickness, E, ovality)
    )
    reference = None
    if _dtype(dtype) == jnp.float32 and concrete:
        c = copy.deepcopy(case)
        c["solver"]["dtype"] = dtype
        design = {"thickness": thickness, "E": E, "ovality": ovality}
        contact = bool(case["shell_contact"]["enabled"])

        def reference(shell, za):
            return _float32_reference(c, shell, shell_x0, za, contact, design)

    return coupled_solver(
        params, disc, shell_x0, shell_hist0, p_hold, nodes=fluid_nodes(case), reference=reference
    )


def with_design(params, *, thickness=None, E=None, ovality=None):
    """`params` with the given wall thickness (m; the outer diameter kept), Young's modulus
    (Pa) and ovality (-) in place of its own (None keeps a leaf)."""
    for get, v in (
        (lambda p: p.tube.thickness, thickness),
        (lambda p: p.material.E, E),
        (lambda p: p.imperfections.ovality, ovality),
    ):
        if v is not None:
            params = eqx.tree_at(get, params, v)
    return params


def _float32_reference(case, shell, shell_x0, za, contact, design):
    """A float32 shell in the fluid's frame whose reference metrics are those of the exact
    (float64) reference, and its start split into rounded positions and their low-order
    part ``(shell, x0, x_lo)`` (m). Shifting the float32 reference by ``z_a`` (it keeps
    the metrics of the unshifted one) and rounding the start moved each node's displacement
    by up to a rounding unit (3e-8 m at z = 0.45 m): a membrane-strain error of 7.6e-6
    (0.9 % of the largest strain of the specimen's start, measured; 3.7e-6 on the CI mesh,
    tests/coupling/test_float32.py) against the float64 run's equilibrium. The float64
    build is done once per run, on the host. `design`: the thickness, E and ovality
    overrides of the build."""
    import equinox as eqx

    c = copy.deepcopy(case)
    c["solver"]["dtype"] = "float64"
    with jax.enable_x64(True):
        d64 = {k: None if v is None else np.asarray(v, np.float64) for k, v in design.items()}
        s64 = SC.build_model(
            c,
            contact=contact,
            contact_stiffness=float(case["shell_contact"]["stiffness"]),
            **d64,
        )
        metrics = [np.asarray(getattr(s64, f), np.float64) for f in _METRICS]
        X64 = np.asarray(s64.X, np.float64)
    shift = np.asarray([0.0, 0.0, float(za)])
    x_true = np.asarray(shell_x0, np.float64) + shift
    x_hi = x_true.astype(np.float32)
    x_lo = (x_true - x_hi.astype(np.float64)).astype(np.float32)
    shell = eqx.tree_at(
        lambda m: (m.X,) + tuple(getattr(m, f) for f in _METRICS),
        shell,
        (jnp.asarray((X64 + shift).astype(np.float32)),)
        + tuple(jnp.asarray(a.astype(np.float32)) for a in metrics),
    )
    return shell, jnp.asarray(x_hi), jnp.asarray(x_lo)


_METRICS = ("A_corner", "A_node", "B_node")


@eqx.filter_jit
def water_density_at(water, p):
    """Density (kg/m^3) of `water` (its equation of state) compressed to pressure `p` (Pa)
    on its reference curve (zero internal energy): Newton steps on ``ref_pressure(rho) = p``."""
    rho = water.rho_ref * (1.0 + p / (water.rho_ref * water.sound_speed_sq(water.rho_ref, 0.0)))
    for _ in range(4):
        val, d = jax.jvp(water.ref_pressure, (rho,), (jnp.ones_like(rho),))
        rho = rho - (val - p) / d
    return rho
