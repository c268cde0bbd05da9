# %% [markdown]
# # 07 - Design optimisation: the lightest wall that still holds
#
# Minimise the wall's mass per length $m' = \rho \pi t (D - t)$ over the wall thickness $t$
# and the outer diameter $D$, subject to a collapse pressure above a target $p^*$ and a
# bore $D - 2t$ above $d_{min}$:
# $$\min_{t, D} m'(t, D) \quad \text{s.t.} \quad p_c(t, D) \ge p^*, \quad D - 2t \ge d_{min}.$$
# Both constraints hold with equality at the optimum (mass falls with $t$ and with $D$,
# while $p_c$ needs $t / R$). `jaximplode.workflows.optimize` runs Adam on the
# logistic-transformed leaves with an augmented Lagrangian (multiplier updates, a growing
# penalty) and stops on a KKT test; `jaximplode optimize CASE` is the same from the shell.
#
# With `JAXIMPLODE_NB_CELLS` set (the tiny variant, as the tests run it) $p_c$ is the
# elastic ring's buckling pressure $E t^3 / (4 R^3 (1 - \nu^2))$, whose optimum is known in
# closed form; otherwise it is the shell predictor's collapse pressure (the traced,
# volume-controlled dynamic ramp on a coarse 16 x 5 mesh; minutes). Either way the optimum
# is compared with a brute-force grid of 8 x 8 designs evaluated in one `jax.vmap`.

# %%
import os
import pathlib
import tempfile

import jax
import jax.numpy as jnp
import numpy as np

from jaximplode.workflows._common import implosion_case, with_leaves
from jaximplode.workflows.coarse import SHELL_ONLY
from jaximplode.workflows.optimize import optimize
from jaximplode.workflows.optimize_cli import plot_history
from jaximplode.workflows.optimize_problems import design_problem

jax.config.update("jax_enable_x64", True)
TINY = "JAXIMPLODE_NB_CELLS" in os.environ
KEYS = ("tube.thickness", "tube.outer_diameter")
BOUNDS = {"tube.thickness": (5e-4, 1.5e-3), "tube.outer_diameter": (0.035, 0.045)}
BORE = 0.036  # m
case = implosion_case("free-field", SHELL_ONLY, purpose="the notebook")
pc = "ring_buckling_pressure" if TINY else "collapse_pressure"
names = ("mass_per_length", pc, "inner_diameter")
problem = design_problem(case, names, bounds=BOUNDS)
quantities = jax.jit(lambda p: problem.quantities(p, names))
q0 = {k: float(v) for k, v in quantities(problem.nominal_params).items()}
target = 1.2 * q0[pc]
print(f"nominal: {q0}; target {pc} >= {target:.4g} Pa, bore >= {BORE} m")

# %% [markdown]
# ## The optimisation

# %%
res = optimize(
    problem,
    params=KEYS,
    constraints=[f"{pc}>={target}", f"inner_diameter>={BORE}"],
    bounds=BOUNDS,
    progress=lambda r: print(
        f"outer {r['outer']}: mass {r['objective']:.5f} kg/m, infeasibility "
        f"{r['feasibility']:.1e}, stationarity {r['stationarity']:.1e}"
    ),
)
print(f"{res.reason}: {res.x}, {res.constraint_values}, {res.n_evaluations} evaluations")
assert res.converged and res.feasible()

# %% [markdown]
# ## Against a brute-force grid of 64 designs (one `vmap`)

# %%
axes = [np.linspace(*BOUNDS[k], 8) for k in KEYS]
T, D = (a.ravel() for a in np.meshgrid(*axes, indexing="ij"))
f = lambda t, d: problem.quantities(with_leaves(problem.nominal_params, KEYS, [t, d]), names)
grid = {k: np.asarray(v) for k, v in jax.jit(jax.vmap(f))(jnp.asarray(T), jnp.asarray(D)).items()}
ok = (grid[pc] >= target) & (grid["inner_diameter"] >= BORE)
best = np.flatnonzero(ok)[np.argmin(grid["mass_per_length"][ok])]
spacing = [a[1] - a[0] for a in axes]
print(f"grid: {ok.sum()} of 64 feasible; lightest t = {T[best]:.4e} m, D = {D[best]:.4e} m")
for k, x, h in zip(KEYS, (T[best], D[best]), spacing, strict=True):
    print(f"{k}: optimum {res.x[k]:.5e}, grid {x:.5e}, spacing {h:.2e}")
    assert abs(res.x[k] - x) <= h  # within one grid spacing
if TINY:  # the closed form: t / R = k from the ring formula, D - 2t = the bore
    E, nu = (
        float(v) for v in (problem.nominal_params.material.E, problem.nominal_params.material.nu)
    )
    k = (4 * target * (1 - nu**2) / E) ** (1 / 3)
    t_exact = k * BORE / (2 - k)
    print(f"closed form: t = {t_exact:.5e} m, D = {BORE + 2 * t_exact:.5e} m")
    assert abs(res.x["tube.thickness"] - t_exact) <= 1e-3 * t_exact

# %% [markdown]
# The history figure (objective, each constraint against its limit, each leaf per Adam
# iteration) is what `jaximplode optimize` writes as `optimize.png`:

# %%
path = plot_history(res, pathlib.Path(tempfile.mkdtemp()) / "optimize.png")
print(f"wrote {path}")
