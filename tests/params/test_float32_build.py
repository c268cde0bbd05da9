"""A float32 build from host parameters raises no dtype-promotion warning.

``Params.from_case`` holds float64 host numbers; the float32 shell model takes them in its
own dtype (the README's float32 quickstart builds its shell this way, inside ``load``). Each
cap's share of the end rings' nodal masses is divided in float64 and rounded once, so the
float32 masses equal the float64 build's rounded.
"""

import warnings

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from jaximplode import Discretisation, Params, shell_model

from ..coupling.helpers import implosion_case


def test_float32_shell_from_host_params_warns_nothing():
    case = implosion_case(
        "free-field", "mesh.n_theta=8", "mesh.n_z=5", "ends.cap_mass=0.037", "solver.dtype=float32"
    )
    params = Params.from_case(case)
    assert np.asarray(params.caps.mass).dtype == np.float64
    with warnings.catch_warnings():
        warnings.simplefilter("error", FutureWarning)
        m32 = shell_model(params, Discretisation.from_case(case, "float32"))
    assert m32.mass.dtype == jnp.float32
    disc64 = Discretisation.from_case(case, "float64")
    m64 = shell_model(params, disc64)
    np.testing.assert_allclose(np.asarray(m32.mass), np.asarray(m64.mass), rtol=1e-6)
    bare = shell_model(eqx.tree_at(lambda p: p.caps.mass, params, np.float64(0.0)), disc64)
    caps = float(np.sum(np.asarray(m64.mass)) - np.sum(np.asarray(bare.mass)))
    np.testing.assert_allclose(caps, 2 * 0.037, rtol=1e-12)
