# %% [markdown]
# # 05 - Batched parameter sweeps: many cases as one `vmap`
#
# `jaximplode.workflows.sweep` takes a case and lists of values for dotted case keys (those
# of `--set`), resolves and validates every member on the host (bad input is refused
# before anything compiles), stacks the members' `Params` and runs the coupled model under
# `jax.vmap`, in chunks sized to a memory budget. The members share one static
# `Discretisation`; each takes its own stable steps. `jaximplode sweep CASE --vary
# KEY=V1,V2` is the same from the shell, with a CSV/JSON/HDF5 table and a figure.
#
# With `JAXIMPLODE_NB_CELLS` set (the tiny variant, as the tests run it) the notebook stops
# short of the coupled run, whose compile takes minutes on two cores: it resolves and
# plans the batch (the host side, every member validated) and evaluates the stacked
# members' `Params` in one `vmap` of closed forms (the wall's mass per length and the
# elastic ring's buckling pressure). Without it, the same four members run coupled:
# 8 steps of a free-field specimen on a 22 x 89 grid, started in water at 3 MPa.

# %%
import os

import jax
import jax.numpy as jnp
import numpy as np

from jaximplode.params import Params
from jaximplode.workflows import sweep as S
from jaximplode.workflows.coarse import TINY_SWEEP
from jaximplode.workflows.optimize_problems import geometric

jax.config.update("jax_enable_x64", True)
TINY = "JAXIMPLODE_NB_CELLS" in os.environ
SETS = TINY_SWEEP  # 22 x 89 cells, 16 x 9 shell nodes, 6 us
VARY = {"tube.thickness": [0.85e-3, 0.9e-3], "tube.length": [0.29, 0.302]}
HOLD = 3.0e6  # Pa, absolute

# %% [markdown]
# ## The members, resolved and planned (host side)

# %%
members = S.resolve("free-field", VARY, sets=SETS, dtype="float64", hold_pressure=HOLD)
chunk, memory = S.plan_chunk(members, "4G")
print(f"{len(members)} members, {chunk} per vmapped call, at most {members.max_steps} steps")
for inp, cells in zip(members.inputs, members.own_cells, strict=True):
    print(f"  {inp}: own cells {cells}")
assert len(members) == 4 and chunk >= 1

# %% [markdown]
# ## The stacked `Params` in one `vmap`

# %%
stacked = jax.tree.map(lambda *a: jnp.stack([jnp.asarray(x) for x in a]), *members.params)
assert isinstance(stacked, Params)
closed = jax.jit(
    jax.vmap(lambda p: {k: geometric(p, k) for k in ("mass_per_length", "ring_buckling_pressure")})
)(stacked)
loop = [geometric(p, "ring_buckling_pressure") for p in members.params]
for i, inp in enumerate(members.inputs):
    m, pr = float(closed["mass_per_length"][i]), float(closed["ring_buckling_pressure"][i])
    print(f"  {inp}: {m:.4f} kg/m, ring buckling {pr / 1e6:.3f} MPa")
np.testing.assert_allclose(closed["ring_buckling_pressure"], loop, rtol=1e-12)

# %% [markdown]
# ## The coupled sweep (full variant)

# %%
if not TINY:
    res = S.sweep("free-field", VARY, sets=SETS, dtype="float64", hold_pressure=HOLD, chunk=2)
    for row in res.rows():
        print(row)
    assert all(s in ("done", "no-collapse") for s in res.status)
    # the vmapped batch equals a single member's own run (float64)
    one = S.run_member(S.start(members), 0)
    assert int(one["n_steps"]) == int(res.n_steps[0]) > 0
    np.testing.assert_allclose(res.history["sensors"][0], one["history"]["sensors"], rtol=1e-10)
