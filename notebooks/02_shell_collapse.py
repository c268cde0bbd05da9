# %% [markdown]
# # 02 - The Lagrangian shell: buckling, collapse and its gradient
#
# A plane-strain ring of radius $R$ and wall $t$ under hydrostatic pressure buckles at
# $$p_{cr} = \frac{E t^3}{4 R^3 (1-\nu^2)},$$
# the $n = 2$ harmonic of the rotation-free Kirchhoff shell of `jaximplode.shell`.
# An oval ring of elastic-plastic Al 6061-T6 collapses below it; the collapse pressure is the
# peak of a volume-controlled quasi-static run, and it is differentiable.

# %%
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaximplode.shell import (
    aluminium_6061_t6,
    linear_buckling_pressure,
    make_ring,
    peak_pressure,
    ramp_settings,
    ring_buckling_pressure,
)

jax.config.update("jax_enable_x64", True)  # a notebook may choose float64

R, T = 0.02, 0.001
mat = aluminium_6061_t6()

# %% [markdown]
# ## Linear buckling of the perfect ring (eigenvalue of the AD tangent stiffness)

# %%
ring = make_ring(R, T, aluminium_6061_t6(elastic=True), 64, contact=False)
p_lin = float(linear_buckling_pressure(ring, 2))
print(f"p_cr discrete {p_lin:.4e} Pa, theory {ring_buckling_pressure(68.9e9, 0.33, R, T):.4e} Pa")

# %% [markdown]
# ## Collapse pressure against ovality (one compile, `filter_vmap` over the models)

# %%
base = make_ring(R, T, mat, 32, ovality=0.005, contact=False)
rs = ramp_settings(base)
n_steps = int(np.ceil(rs.ramp_time / rs.dt))
ovalities = jnp.asarray([0.001, 0.003, 0.01, 0.03])
models = eqx.filter_vmap(lambda d: make_ring(R, T, mat, 32, ovality=d, contact=False))(ovalities)
p_c = eqx.filter_jit(eqx.filter_vmap(lambda m: peak_pressure(m, rs, n_steps)))(models)
for d, p in zip(np.asarray(ovalities), np.asarray(p_c), strict=True):
    print(f"ovality {d:.3f}: collapse {p:.4e} Pa = {p / p_lin:.3f} p_cr")

# %% [markdown]
# ## Its gradient with respect to thickness, modulus and ovality (forward mode)


# %%
def collapse(q):
    m = eqx.tree_at(lambda mm: mm.E, aluminium_6061_t6(), q[1])
    return peak_pressure(make_ring(R, q[0], m, 32, ovality=q[2], contact=False), rs, n_steps)


q0 = jnp.asarray([T, 68.9e9, 0.005])
# the value and its Jacobian in one compiled call
p0, g = eqx.filter_jit(lambda q: (collapse(q), jax.jacfwd(collapse)(q)))(q0)
print("d ln p / d ln (t, E, ovality) =", np.asarray(g * q0 / p0))
