# %% [markdown]
# # 06 - Fitting parameters to a measured sensor trace
#
# `jaximplode.workflows.fit` fits chosen `Params` leaves $x$ (and the record's time offset
# $\tau$) to a record $(t_i, p_i)$ by Levenberg-Marquardt on the weighted residuals
# $$r_i = \frac{m(t_i - \tau; x) - p_i}{w},$$
# with each quantity kept within its bounds by a scaled logistic transform; it reports the
# estimates, their standard deviations from the Jacobian at the optimum, and which of them
# the record cannot identify. `jaximplode fit CASE --trace FILE.csv` is the same from the
# shell.
#
# Here the record is synthetic: the model's own trace with 2 % noise and an offset, fitted
# from a start 20-50 % off. With `JAXIMPLODE_NB_CELLS` set (the tiny variant, as the tests
# run it) the model is an analytic pressure pulse $p_0 + A \exp(-((t - t_c)/w)^2)$ through
# the same fitting code; otherwise it is the coarse free-field specimen's coupled run
# (400 steps, the loading phase; its compile takes minutes), fitted in its eccentricity and
# wall thickness.

# %%
import os

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaximplode.workflows._common import get_leaf, implosion_case
from jaximplode.workflows.fit import fit

jax.config.update("jax_enable_x64", True)
TINY = "JAXIMPLODE_NB_CELLS" in os.environ


class Pulse(eqx.Module):
    """The analytic model's parameters: amplitude `A` (Pa) and width `w` (s)."""

    A: jax.Array
    w: jax.Array


class PulseProblem:
    """A trace problem (``nominal_params``, ``sensor_names``, traced ``trace``)."""

    sensor_names = ("s",)
    nominal_params = Pulse(jnp.asarray(2e5), jnp.asarray(1e-3))

    def trace(self, p):
        t = jnp.linspace(0.0, 1e-2, 400)
        return {"t": t, "sensors": (1e5 + p.A * jnp.exp(-(((t - 3e-3) / p.w) ** 2)))[:, None]}


if TINY:
    problem, keys, max_steps = PulseProblem(), ("A", "w"), 30
else:
    from jaximplode import ImplosionDesign
    from jaximplode.workflows.coarse import COARSE_FREE_FIELD as COARSE

    case = implosion_case("free-field", COARSE, purpose="the notebook")
    problem = ImplosionDesign(case, n_steps=400)
    keys, max_steps = ("imperfections.eccentricity", "tube.thickness"), 12

# %% [markdown]
# ## A synthetic record: 2 % noise and an offset

# %%
h = jax.jit(problem.trace)(problem.nominal_params)
tm, pm = np.asarray(h["t"]), np.asarray(h["sensors"][:, 0])
tau = 0.01 * (tm[-1] - tm[0])
t = np.linspace(tm[0] + 0.1 * (tm[-1] - tm[0]), tm[0] + 0.7 * (tm[-1] - tm[0]), 150)
clean = np.interp(t - tau, tm, pm)
p = clean + np.random.default_rng(0).normal(0.0, 0.02 * np.ptp(clean), t.size)
truth = {k: float(get_leaf(problem.nominal_params, k)) for k in keys} | {"offset": tau}
x0 = {k: (1.5 if i == 0 else 1.2) * truth[k] for i, k in enumerate(keys)}
print(f"truth {truth}; start {x0}")

# %% [markdown]
# ## The fit

# %%
res = fit(problem, t, p, params=keys, x0=x0, max_steps=max_steps)
for k, v in truth.items():
    ok = "identified" if res.identified[k] else f"NOT identified: {res.not_identified[k]}"
    print(f"{k}: {res.estimate[k]:.5g} ± {res.sigma[k]:.2g} (truth {v:.5g}), {ok}")
    if res.identified[k]:  # within 10 % and 2 sigma of the truth
        err = abs(res.estimate[k] - v)
        assert err <= 0.1 * abs(v) and err <= 2.0 * res.sigma[k], k
assert any(res.identified[k] for k in keys)
print(f"{'converged' if res.converged else 'step limit'} after {res.n_steps} steps")
