# %% [markdown]
# # Water–air shock tube, and its gradient
#
# A column of stiffened-gas water at $p = 10^9$ Pa expands into air at $10^5$ Pa
# (Saurel & Abgrall 1999). The five-equation model keeps pressure and velocity continuous
# across the diffused interface; the contact state is compared with the exact Riemann
# solution. Then `jax.grad` gives the sensitivity of the contact pressure to the water's
# stiffening pressure $p_\infty$, checked against a central difference.
#
# Run as a script (`python notebooks/01_water_air_shock_tube.py`) or open it in Jupyter
# with jupytext. `JAXIMPLODE_NB_CELLS` sets the resolution (default 400).

# %%
import os

import jax

jax.config.update("jax_enable_x64", True)
import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from jaximplode.cases.fluid_kind import build  # noqa: E402
from jaximplode.config import load_case  # noqa: E402
from jaximplode.simulate import simulate  # noqa: E402

cells = int(os.environ.get("JAXIMPLODE_NB_CELLS", "400"))
case = load_case("water-air-shock-tube")
case["grid"]["cells"] = cells
solver, U0, sensors, opts = build(case, "float64")

# %% [markdown]
# ## The run: one jitted, scanned call
# The pressure at the contact is read where the water volume fraction crosses 1/2.


# %%
def contact_pressure(p_inf):
    model = eqx.tree_at(lambda m: m.materials[0].p_inf, solver.model, p_inf)
    s = eqx.tree_at(lambda s: s.model, solver, model)
    U = model.prim_to_cons(solver.model.cons_to_prim(U0))  # same primitives, new EOS
    sol = simulate(
        s,
        s.init(U),
        t1=240e-6,
        n_blocks=20,
        save_every=cells // 8,
        sensors=sensors,
        save_fields=False,
    )
    q = model.cons_to_prim(sol.state.U)
    a = q[model.i_alpha]
    w = jax.nn.softmax(-(((a - 0.5) / 0.05) ** 2))  # smooth pick of the alpha = 1/2 cell
    return jnp.sum(w * q[model.i_E]), sol


p_c, sol = contact_pressure(6e8)
print(f"t = {float(sol.state.t) * 1e6:.1f} us, steps = {int(sol.state.step)}")
print(f"contact pressure {float(p_c) / 1e6:.3f} MPa (exact 14.190 MPa)")

# %% [markdown]
# ## Sensitivity to the stiffening pressure

# %%
g = jax.grad(lambda pi: contact_pressure(pi)[0])(6e8)
h = 6e8 * 1e-6
fd = (contact_pressure(6e8 + h)[0] - contact_pressure(6e8 - h)[0]) / (2 * h)
print(f"d p_contact / d p_inf: grad {float(g):.6e}, central difference {float(fd):.6e}")
np.testing.assert_allclose(float(g), float(fd), rtol=1e-3)
