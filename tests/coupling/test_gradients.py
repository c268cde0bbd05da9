"""Design gradients through the whole coupled path, against central finite differences.

The path a user differentiates: the wall thickness, Young's modulus and ovality enter the
shell model; the predictor's fixed-length volume-controlled run gives the pre-collapse state
and pressure; the coupled run (free field, coarse: 4.5 mm cells, 16 x 9 shell nodes, 2500
steps through the collapse onset) gives the sensor pressure; the output is its peak.
Forward mode (``jax.jacfwd``), float64. ``slow`` (about 5 minutes on two cores): run with
``python -m pytest -m slow tests/coupling/test_gradients.py -s``.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode.cases import implosion_kind as IK
from jaximplode.cases import shell_cases as SC
from jaximplode.coupling.coupled import block
from jaximplode.shell.collapse import _load, ramp_settings
from jaximplode.shell.dynamics import init_state, simulate

from .helpers import implosion_case

SETS = (
    "grid.cell_size=0.0045",
    "mesh.n_theta=16",
    "mesh.n_z=9",
    "setup.domain_radius=0.15",
    "setup.domain_half_length=0.3",
    "grid.ratio=1.08",
    "loading.trigger_overpressure=0.05",
    "coupling.shell_substeps=3",
    "shell_contact.enabled=false",
)


@pytest.mark.slow
def test_peak_pressure_gradients_match_central_differences():
    case = implosion_case("free-field", *SETS)
    IK.validate(case)
    n_pred = int(IK.predict(case, method="dynamic").steps)
    rs = ramp_settings(SC.build_model(case, contact=False), **IK._ramp(case))

    def peak(theta):
        t, E, ov = theta[0], theta[1], theta[2]
        model = SC.build_model(case, contact=False, thickness=t, E=E, ovality=ov)
        load = _load(model, rs)
        s0 = init_state(model, load, dt=rs.dt)
        s, _ = simulate(
            model,
            s0,
            load,
            dt=jnp.asarray(rs.dt),
            n_save=1,
            save_every=n_pred,
            damping=jnp.asarray(rs.damping),
        )
        cs, st, sens = IK.build_coupled(
            case, "float64", s.x_peak, s.hist_peak, s.p_peak, thickness=t, E=E, ovality=ov
        )
        st, h = block(cs, sens, jnp.asarray(1.0), 2500)(st)
        return jnp.max(h["sensors"][:, 0])

    th0 = jnp.asarray([float(case["tube"]["thickness"]), 68.9e9, 1.0e-4])
    J = jax.jit(jax.jacfwd(peak))(th0)
    f = jax.jit(peak)
    for k, name in enumerate(("thickness", "E", "ovality")):
        h = 1e-4 * float(th0[k])
        e = jnp.zeros(3).at[k].set(h)
        fd = (float(f(th0 + e)) - float(f(th0 - e))) / (2 * h)
        rel = abs(float(J[k]) - fd) / abs(fd)
        print(f"\nd peak / d {name}: forward {float(J[k]):.6e}, central FD {fd:.6e}, rel {rel:.1e}")
        assert np.isfinite(float(J[k]))
        assert rel < 0.10
