"""The coupled fluid step takes the fluid's configured stepper (``FluidSolver.stepper``).

- Each stepper's stage table: its effective stage weights are the products of its increment
  scales (``b_k = prod_{j >= k} a_j``), and they sum to one.
- slow: with no body (every cell open) the embedded step is the fluid solver's own step of the
  same stepper, within round-off, on a non-uniform state; the three steppers give
  different states, so the comparison tells them apart.
- A stepper without a stage table is refused before any trace.
"""

import math
from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode.coupling.embedded_step import advance_embedded
from jaximplode.coupling.stages import embedded_stages
from jaximplode.fluid.solver import SSPRK2, SSPRK3, AbstractStepper, ForwardEuler

from .helpers import water_at, water_solver

STEPPERS = (ForwardEuler(), SSPRK2(), SSPRK3())


@pytest.mark.parametrize("stepper", STEPPERS, ids=lambda s: type(s).__name__)
def test_stage_weights_are_the_products_of_the_increment_scales(stepper):
    st = embedded_stages(stepper)
    b = [math.prod(st.scale[k:]) for k in range(len(st.scale))]
    np.testing.assert_allclose(np.asarray(st.weights) / st.denominator, b, rtol=1e-15)
    assert abs(sum(b) - 1.0) < 1e-15
    assert len(st.scale) == stepper.order


def _pulse(fl):
    """Water at 1 MPa with a 0.5 MPa Gaussian pulse and a swirl-free radial flow."""
    r, z = (0.5 * (n[1:] + n[:-1]) for n in fl.grid.nodes)
    rr, zz = jnp.meshgrid(r, z, indexing="ij")
    p = 1.0e6 + 5.0e5 * jnp.exp(-((rr - 0.02) ** 2 + (zz - 0.05) ** 2) / 0.01**2)
    U = water_at(fl, 1.0e6, u=(0.3 * jnp.sin(rr / 0.04), 0.2 * jnp.cos(zz / 0.05)))
    q = fl.model.cons_to_prim(U).at[fl.model.i_E].set(p)
    return fl.model.prim_to_cons(q)


@pytest.mark.slow  # 57 s on the shared 2-core machine (three steppers, eager)
def test_embedded_step_without_a_body_is_the_solvers_step():
    base = water_solver(12, 20, 0.06, 0.1)
    U = _pulse(base)
    dt = 0.4 * float(base.time_step(U))
    R = jnp.zeros(base.grid.shape[1])
    outs = []
    for stepper in STEPPERS:
        fl = eqx.tree_at(lambda f: f.stepper, base, stepper)
        mine = advance_embedded(fl, U, 0.0, R, R, jnp.zeros_like(R), dt)[0]
        ref = fl.stepper(lambda V, f=fl: f.rhs(V, 0.0), U, dt)
        scale = jnp.max(jnp.abs(U), axis=(1, 2), keepdims=True)
        err = float(jnp.max(jnp.abs(mine - ref) / scale))
        change = float(jnp.max(jnp.abs(ref - U) / scale))
        print(f"\n{type(stepper).__name__}: {err:.2e} of each variable's scale; step {change:.2e}")
        assert err < 1e-12 and change > 1e-6
        outs.append(ref)
    for a, b in ((0, 1), (1, 2), (0, 2)):
        assert float(jnp.max(jnp.abs(outs[a] - outs[b]))) > 1e6 * err


class _Midpoint(AbstractStepper):
    order: ClassVar[int] = 2

    def __call__(self, L, U, dt):
        return U + dt * L(U + 0.5 * dt * L(U))


def test_a_stepper_without_a_stage_table_is_refused():
    fl = eqx.tree_at(lambda f: f.stepper, water_solver(4, 4, 0.06, 0.1), _Midpoint())
    R = jnp.zeros(fl.grid.shape[1])
    U = water_at(fl, 1.0e6)
    with pytest.raises(TypeError, match="_Midpoint"):
        advance_embedded(fl, U, 0.0, R, R, jnp.zeros_like(R), 1e-7)
