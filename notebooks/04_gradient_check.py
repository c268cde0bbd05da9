# %% [markdown]
# # 04 - Gradient check: forward and reverse mode against central differences
#
# Every physical input is a leaf of `jaximplode.Params`, so a derivative of any output in
# any leaf is `jax.jacfwd` (forward mode: one tangent per leaf) or `jax.grad` (reverse
# mode, through checkpointed blocks of steps). Both are checked here against central
# finite differences in float64,
# $$\frac{\partial f}{\partial x} \approx \frac{f(x + h) - f(x - h)}{2h}, \qquad h = 10^{-4} x,$$
# for the wall thickness $t$ and Young's modulus $E$.
#
# What is differentiated, plainly:
#
# - always: the elastic ring's buckling pressure $E t^3 / (4 R^3 (1 - \nu^2))$ (Pa) of the
#   case's `Params` (a closed form: it checks the leaf plumbing, not a simulation);
# - without `JAXIMPLODE_NB_CELLS` (the full variant; the tests set it for the tiny one,
#   since each compile below takes a minute or more on two cores): the load pressure (Pa)
#   at the end of 100 steps of the shell predictor's volume-controlled ramp (the shell
#   alone, 16 x 5 nodes, before any buckling), and the pressure (Pa) at the first sensor
#   after 60 coupled steps of the coarse free-field specimen (about 0.1 ms after the
#   trigger: the loading phase, before the collapse).
#
# Derivatives through the collapse and wall contact are
# `tests/analysis/test_pulse_gradients.py`'s, and do not yet agree with central
# differences (docs/method/pulse.md).

# %%
import os

import jax
import jax.numpy as jnp
import numpy as np

from jaximplode.workflows._common import get_leaf, implosion_case, with_leaves
from jaximplode.workflows.coarse import COARSE_FREE_FIELD as COARSE
from jaximplode.workflows.coarse import SHELL_ONLY
from jaximplode.workflows.optimize_problems import geometric

jax.config.update("jax_enable_x64", True)  # gradients are checked in float64
TINY = "JAXIMPLODE_NB_CELLS" in os.environ
KEYS = ("tube.thickness", "material.E")
SHELL = SHELL_ONLY[:3]  # the shell alone, 16 x 5 nodes


def ring(case):
    from jaximplode.params import Params

    return Params.from_case(case).astype("float64"), lambda p: geometric(
        p, "ring_buckling_pressure"
    )


def shell_ramp(case):
    from jaximplode.builders import shell_model
    from jaximplode.cases import shell_cases as SC
    from jaximplode.discretisation import Discretisation
    from jaximplode.params import Params
    from jaximplode.shell.collapse import ramp_load, ramp_settings
    from jaximplode.shell.dynamics import init_state, simulate

    disc = Discretisation.from_case(case, "float64")
    params = Params.from_case(case).astype("float64")
    ramp = ramp_settings(shell_model(params, disc, contact=False), **SC.ramp_options(case))

    def f(p):
        model = shell_model(p, disc, contact=False)
        load = ramp_load(model, ramp)
        dt, damp = jnp.asarray(ramp.dt), jnp.asarray(ramp.damping)
        s0 = init_state(model, load, dt=ramp.dt)
        _, h = simulate(
            model, s0, load, dt=dt, n_save=2, save_every=50, damping=damp, checkpoint=True
        )
        return h["p"][-1]

    return params, f


def coupled(case):
    from jaximplode import ImplosionDesign

    problem = ImplosionDesign(case, n_steps=60, checkpoint_every=20)
    return problem.nominal_params, lambda p: problem.trace(p)["sensors"][-1, 0]


checks = [("elastic ring buckling", ring, SHELL)]
if not TINY:
    checks += [("shell ramp, 100 steps", shell_ramp, SHELL), ("coupled, 60 steps", coupled, COARSE)]

# %% [markdown]
# ## Forward mode, reverse mode, central differences

# %%
for label, build, sets in checks:
    params, f = build(implosion_case("free-field", sets, purpose="the notebook"))
    x0 = jnp.asarray([float(get_leaf(params, k)) for k in KEYS])
    g = lambda x, f=f, params=params: f(with_leaves(params, KEYS, [x[0], x[1]]))
    value = jax.jit(g)
    fwd = np.asarray(jax.jit(jax.jacfwd(g))(x0))
    rev = np.asarray(jax.jit(jax.grad(g))(x0))
    print(f"{label}: f = {float(value(x0)):.6e} Pa")
    for i, k in enumerate(KEYS):
        h = 1e-4 * float(x0[i])
        e = jnp.zeros(2).at[i].set(h)
        fd = (float(value(x0 + e)) - float(value(x0 - e))) / (2 * h)
        print(f"  d f / d {k}: forward {fwd[i]:.6e}, reverse {rev[i]:.6e}, central {fd:.6e}")
        assert abs(fwd[i] - fd) <= 0.1 * abs(fd)  # forward mode within 10 % of central
        assert abs(rev[i] - fwd[i]) <= 1e-6 * abs(fwd[i])  # the two modes agree
