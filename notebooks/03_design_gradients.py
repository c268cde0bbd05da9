# %% [markdown]
# # 03 - Design gradients of the coupled implosion
#
# The `free-field` case (the CASES.md specimen in open water), coarse, as a function of the
# tube's design: wall thickness $t$, Young's modulus $E$ and ovality $\Delta_0$
# (`jaximplode.ImplosionDesign`). The shell's predictor ramp gives the pre-collapse state
# and the collapse pressure; the coupled run from it gives the sensor pressure. Both are
# traced, so:
#
# 1. `jax.jacfwd` gives the sensitivities of the sensor's largest pressure, checked here
#    against central finite differences;
# 2. `jax.vmap` runs a sweep over thickness in one compile;
# 3. `optax` fits the ovality to a "measured" peak pressure (here a synthetic one, from a
#    run at a known ovality).
#
# Coarse on purpose (4.5 mm cells, 16 x 9 shell nodes, the first 0.3 ms after the
# trigger): the resolution of `tests/coupling/test_gradients.py`. For real designs use the
# case's default mesh; the code is the same.
#
# **What is differentiated.** The run ends 0.3 ms after the trigger (0.1 ms in the tiny
# variant), before the walls collapse (about 1 ms later), so its "peak pressure" is the
# loading plateau at the sensor (about the collapse pressure plus the trigger's
# overpressure). Every derivative, sweep and fit below is of that plateau, not of the
# implosion pulse (the collapse spike, the trough, the water hammer). The pulse's
# features and their smooth forms are `ImplosionDesign.pulse`'s
# (`jaximplode.analysis`); their forward-mode derivatives through the collapse and wall
# contact do not yet agree with central differences
# (`tests/analysis/test_pulse_gradients.py`, docs/method/pulse.md).

# %%
import copy
import os

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from jaximplode import Design, ImplosionDesign
from jaximplode.cases.registry import KINDS
from jaximplode.config import apply_overrides, resolve_case

jax.config.update("jax_enable_x64", True)  # gradients are checked in float64

case = copy.deepcopy(resolve_case(KINDS["implosion"], "free-field"))
apply_overrides(
    case,
    [
        "grid.cell_size=0.0045",
        "mesh.n_theta=16",
        "mesh.n_z=9",
        "setup.domain_radius=0.15",
        "setup.domain_half_length=0.3",
        "grid.ratio=1.08",
        "loading.trigger_overpressure=0.05",
        "shell_contact.enabled=false",
    ],
)
# JAXIMPLODE_NB_CELLS (set by the tests) shortens the run; the default is 0.3 ms
short = "JAXIMPLODE_NB_CELLS" in os.environ
problem = ImplosionDesign(case, t_end=1e-4 if short else 3e-4, checkpoint_every=50)
d0 = problem.nominal
print(
    f"nominal: t = {float(d0.thickness) * 1e3:.3f} mm, E = {float(d0.E) / 1e9:.1f} GPa, "
    f"ovality {float(d0.ovality):.2e}; {problem.n_predictor_steps} predictor steps, "
    f"{problem.n_steps} coupled steps, sensors {problem.sensor_names}"
)

# %% [markdown]
# ## Sensitivities of the loading plateau, against central finite differences

# %%
peak = jax.jit(problem.peak_pressure)
J = jax.jit(jax.jacfwd(problem.peak_pressure))(d0)
p0 = float(peak(d0))
print(f"peak pressure {p0 / 1e6:.4f} MPa")
for name in ("thickness", "E", "ovality"):
    x = float(getattr(d0, name))
    h = 1e-4 * x
    dp = eqx.tree_at(lambda d, n=name: getattr(d, n), d0, jnp.asarray(x + h))
    dm = eqx.tree_at(lambda d, n=name: getattr(d, n), d0, jnp.asarray(x - h))
    fd = (float(peak(dp)) - float(peak(dm))) / (2 * h)
    ad = float(getattr(J, name))
    rel = abs(ad - fd) / abs(fd)
    print(f"d peak / d {name}: forward mode {ad:.5e}, central FD {fd:.5e}, rel {rel:.1e}")
    assert abs(ad - fd) <= 0.1 * abs(fd)

# %% [markdown]
# ## A thickness sweep in one compile (`jax.vmap`)

# %%
ts = float(d0.thickness) * jnp.asarray([0.95, 1.0, 1.05])
sweep = Design(ts, jnp.full(3, d0.E), jnp.full(3, d0.ovality))
p_c = jax.jit(jax.vmap(problem.collapse_pressure))(sweep)
p_pk = jax.jit(jax.vmap(problem.peak_pressure))(sweep)
for t, a, b in zip(np.asarray(ts), np.asarray(p_c), np.asarray(p_pk), strict=True):
    print(f"t = {t * 1e3:.3f} mm: collapse {a / 1e6:.3f} MPa, peak {b / 1e6:.4f} MPa")
assert abs(float(p_pk[1]) - p0) <= 1e-9 * p0  # the vmapped nominal is the plain run
assert np.all(np.diff(np.asarray(p_c)) > 0)  # thicker walls collapse later

# %% [markdown]
# ## Fitting the ovality to a measured peak (optax)
#
# The "measurement" is the peak of a run at ovality 3e-4; the fit starts from the nominal
# 1e-4 and minimises the squared relative misfit in log-ovality (positive by construction).

# %%
target = float(peak(eqx.tree_at(lambda d: d.ovality, d0, jnp.asarray(3e-4))))


def misfit(log_ov):
    d = eqx.tree_at(lambda d: d.ovality, d0, jnp.exp(log_ov))
    return (problem.peak_pressure(d) / target - 1.0) ** 2


value_and_grad = jax.jit(lambda x: (misfit(x), jax.jacfwd(misfit)(x)))
opt = optax.adam(0.5)
x = jnp.log(d0.ovality)
state = opt.init(x)
for it in range(3 if short else 12):
    f, g = value_and_grad(x)
    upd, state = opt.update(g, state)
    x = optax.apply_updates(x, upd)
    print(f"iteration {it}: ovality {float(jnp.exp(x)):.3e}, misfit {float(f):.2e}")
f_end = float(misfit(x))
print(f"fitted ovality {float(jnp.exp(x)):.3e} (truth 3.0e-4), misfit {f_end:.2e}")
assert f_end < float(misfit(jnp.log(d0.ovality)))
