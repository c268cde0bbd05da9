"""``jaximplode.ImplosionDesign``: the coupled implosion as a function of the tube's design.

- CI: bad designs' set-ups are refused before any compile, naming the field.
- slow: its forward-mode gradient of the peak sensor pressure against central finite
  differences is ``tests/coupling/test_gradients.py``; here reverse mode through the
  checkpointed blocks equals forward mode, ``vmap`` equals a loop, ``jit`` equals no-jit,
  and a block length that does not divide the steps gives the same run.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode import Design, ImplosionDesign
from jaximplode.errors import InputError

from .helpers import COARSE_FREE_FIELD, implosion_case

SETS = COARSE_FREE_FIELD


@pytest.mark.parametrize(
    "sets, kwargs, field",
    [
        (("coupling.fluid=3d",), {}, "coupling.fluid"),
        (
            ("calibration.target_collapse_pressure=3.59e6",),
            {},
            "calibration.target_collapse_pressure",
        ),
        ((), {"dtype": "float16"}, "dtype"),
        ((), {"checkpoint_every": 0}, "checkpoint_every"),
        ((), {"substep_margin": 0.5}, "substep_margin"),
        ((), {"t_end": -1.0}, "t_end"),
        ((), {"n_steps": 0}, "n_steps"),
        (("tube.thickness=-0.001",), {}, "tube.thickness"),
    ],
)
def test_bad_design_setups_are_refused_naming_the_field(sets, kwargs, field):
    case = implosion_case("free-field", *SETS, *sets)
    with pytest.raises(InputError) as e:
        ImplosionDesign(case, **kwargs)
    assert e.value.field == field


@pytest.mark.slow
def test_reverse_mode_vmap_and_jit_agree():
    """Reverse mode through the checkpointed blocks (3 blocks of 20 steps) against forward
    mode; vmap over two thicknesses against a loop; jit against no-jit; blocks of 7 steps
    (rounded up to 63 steps) against blocks of 20 over their common 60 steps; an unknown
    sensor is refused naming the field."""
    case = implosion_case("free-field", *SETS)
    P = ImplosionDesign(case, n_steps=60, checkpoint_every=20)
    d = P.nominal
    v = lambda D: np.asarray([D.thickness, D.E, D.ovality], float)
    g = v(jax.jit(jax.grad(P.peak_pressure))(d))
    J = v(jax.jit(jax.jacfwd(P.peak_pressure))(d))
    print(f"\nreverse {g}, forward {J}, rel {np.abs(g - J) / np.abs(J)}")
    np.testing.assert_allclose(g, J, rtol=1e-8)
    f = jax.jit(P.peak_pressure)
    ds = Design(d.thickness * jnp.asarray([0.98, 1.02]), jnp.full(2, d.E), jnp.full(2, d.ovality))
    vv = np.asarray(jax.jit(jax.vmap(P.peak_pressure))(ds))
    loop = np.asarray([float(f(jax.tree.map(lambda a, i=i: a[i], ds))) for i in range(2)])
    print(f"vmap {vv}, loop {loop}")
    np.testing.assert_allclose(vv, loop, rtol=1e-12)
    assert vv[1] != vv[0]
    np.testing.assert_allclose(float(P.peak_pressure(d)), float(f(d)), rtol=1e-12)
    P7 = ImplosionDesign(case, n_steps=60, checkpoint_every=7)
    assert P7.n_steps == 63
    h20, h7 = jax.jit(P.trace)(d), jax.jit(P7.trace)(d)
    np.testing.assert_allclose(
        np.asarray(h7["sensors"][:60]), np.asarray(h20["sensors"]), rtol=1e-12
    )
    assert int(h20["result"]) == 0
    with pytest.raises(InputError) as e:
        P.peak_pressure(d, sensor="sensor9")
    assert e.value.field == "sensor" and "sensor2" in str(e.value)
