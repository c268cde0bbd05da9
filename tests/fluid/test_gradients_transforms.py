"""Gradients through a 200-step run vs central finite differences; jit, vmap invariance."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode.eos import IdealGas, StiffenedGas
from jaximplode.fluid import boundary as B
from jaximplode.fluid.diagnostics import Sensors
from jaximplode.fluid.fill import Box, volume_fraction
from jaximplode.fluid.model import FluidModel
from jaximplode.fluid.solver import FluidSolver
from jaximplode.grid import Grid, uniform_nodes
from jaximplode.simulate import simulate

N = 80


def peak_pressure(ratio, gamma_air, checkpoint=True, n_blocks=10):
    """Peak pressure at a sensor in the air of a water|air tube, 200 steps of fixed dt."""
    g = Grid((uniform_nodes(0.0, 1.0, N),))
    m = FluidModel((StiffenedGas(4.4, 6e8), IdealGas(gamma_air)), ("water", "air"), 1)
    s = FluidSolver(m, g, ((B.Wall(), B.Transmissive()),), dt_fixed=jnp.asarray(2.0e-6))
    f = volume_fraction(g, Box([0.0], [0.5]))
    a = jnp.clip(f, 1e-6, 1 - 1e-6)
    p = 1e5 * (1 + (ratio - 1) * f)
    x = jnp.zeros(N)
    U0 = m.prim_to_cons(jnp.stack([1000 + x, 1.2 + x, x, p, a]))
    sens = Sensors(jnp.asarray([[0.6]]), ("s",))
    sol = simulate(
        s,
        s.init(U0),
        t1=jnp.inf,
        n_blocks=n_blocks,
        save_every=20,
        sensors=sens,
        save_fields=False,
        checkpoint=checkpoint,
    )
    return jnp.max(sol.history["sensors"][:, 0]), sol


@pytest.mark.slow  # a minute or more of compile: kept out of CI for its time
def test_gradient_of_peak_pressure_matches_central_differences():
    ratio, gam = 20.0, 1.4
    f = lambda r, g: peak_pressure(r, g)[0]
    _, sol = peak_pressure(ratio, gam)
    assert int(sol.state.result) == 0 and int(sol.state.step) == 200
    gr, gg = jax.grad(f, argnums=(0, 1))(ratio, gam)
    hr, hg = 1e-5 * ratio, 1e-6 * gam
    fd_r = (f(ratio + hr, gam) - f(ratio - hr, gam)) / (2 * hr)
    fd_g = (f(ratio, gam + hg) - f(ratio, gam - hg)) / (2 * hg)
    print("d/dratio", float(gr), float(fd_r), "d/dgamma", float(gg), float(fd_g))
    assert abs(float(gr) / float(fd_r) - 1) < 1e-4
    assert abs(float(gg) / float(fd_g) - 1) < 1e-4
    # Plain scan and checkpointed scan agree; forward mode agrees too.
    g_plain = jax.grad(lambda r: peak_pressure(r, gam, checkpoint=False)[0])(ratio)
    g_fwd = jax.jacfwd(lambda r: f(r, gam))(ratio)
    np.testing.assert_allclose(g_plain, gr, rtol=1e-10)
    np.testing.assert_allclose(g_fwd, gr, rtol=1e-10)


def test_jit_equals_no_jit_and_vmap_equals_loop():
    f = lambda r: peak_pressure(r, 1.4, n_blocks=3)[0]
    ratios = jnp.asarray([5.0, 10.0, 20.0])
    fj = eqx.filter_jit(f)
    loop = jnp.stack([fj(r) for r in ratios])
    batched = jax.vmap(f)(ratios)
    np.testing.assert_allclose(batched, loop, rtol=1e-12)
    short = lambda r: peak_pressure(r, 1.4, n_blocks=1)[0]
    with jax.disable_jit():
        nojit = short(10.0)
    np.testing.assert_allclose(eqx.filter_jit(short)(10.0), nojit, rtol=1e-10)
