"""Design gradients through the whole coupled path, against central finite differences.

The path a user differentiates, :class:`jaximplode.ImplosionDesign`: the wall thickness,
Young's modulus and ovality enter the shell model; the predictor's fixed-length
volume-controlled run gives the pre-collapse state and pressure; the coupled run (free
field, coarse: 4.5 mm cells, 16 x 9 shell nodes, 2500 steps through the collapse onset)
gives the sensor pressure; the output is its peak. Forward mode (``jax.jacfwd``), float64.
``slow`` (about 5 minutes on two cores): run with
``python -m pytest -m slow tests/coupling/test_gradients.py -s``.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode import ImplosionDesign

from .helpers import implosion_case
from .test_design import SETS


@pytest.mark.slow
def test_peak_pressure_gradients_match_central_differences():
    case = implosion_case("free-field", *SETS)
    # t_end beyond the 2500 steps: every step is a real one
    P = ImplosionDesign(case, t_end=1.0, n_steps=2500)
    d0 = P.nominal
    J = jax.jit(jax.jacfwd(P.peak_pressure))(d0)
    f = jax.jit(P.peak_pressure)
    for name in ("thickness", "E", "ovality"):
        x = float(getattr(d0, name))
        h = 1e-4 * x
        at = lambda v, n=name: eqx.tree_at(lambda d: getattr(d, n), d0, jnp.asarray(v))
        fd = (float(f(at(x + h))) - float(f(at(x - h)))) / (2 * h)
        ad = float(getattr(J, name))
        rel = abs(ad - fd) / abs(fd)
        print(f"\nd peak / d {name}: forward {ad:.6e}, central FD {fd:.6e}, rel {rel:.1e}")
        assert np.isfinite(ad)
        assert rel < 0.10
