"""Mode (a): the 3D shell coupled to the 3D polar fluid (issue 4).

- For an axisymmetric section the sectors' mean area is the station's.
- A lobed (mode-2) elastic tube vibrating in a closed box of water: the total energy (water,
  shell, air) is conserved, and the water moves around the tube (θ velocity), which mode (b)
  cannot represent.
- slow: the breathing frequency of ``test_breathing.py`` in mode (a), against the same
  analytical fluid-loaded value (within 5 %).
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode.cases import implosion_kind as IK
from jaximplode.cases import shell_cases as SC
from jaximplode.coupling.coupled import advance
from jaximplode.coupling.coupled_polar import to_polar
from jaximplode.fluid import boundary as B
from jaximplode.shell.material import PlasticState

from .helpers import implosion_case
from .test_breathing import SETS

SMALL = (
    "setup.domain_radius=0.1",
    "setup.domain_half_length=0.2",
    "grid.cell_size=0.005",
    "grid.refined_length=0.03",
    "mesh.n_z=9",
)


def _lobed_start(model, L, n=2, amplitude=2e-5):
    """The shell displaced in the inextensional lobe shape ``w = W cos(nθ)``,
    ``v = -(W/n) sin(nθ)``, ``W = amplitude sin(pi z / L)``."""
    th = jnp.arctan2(model.X[..., 1], model.X[..., 0])
    e_r = jnp.stack([jnp.cos(th), jnp.sin(th), jnp.zeros_like(th)], axis=-1)
    e_t = jnp.stack([-jnp.sin(th), jnp.cos(th), jnp.zeros_like(th)], axis=-1)
    zz = (model.X[..., 2] - jnp.min(model.X[..., 2])) / L
    W = amplitude * jnp.sin(jnp.pi * zz)
    d = (W * jnp.cos(n * th))[..., None] * e_r - (W / n * jnp.sin(n * th))[..., None] * e_t
    return model.X + d * model.free


def _build(sets, x0_of=None, closed=False):
    case = implosion_case("experiment", *sets)
    IK.validate(case)
    model = SC.build_model(case, contact=False)
    hist0 = PlasticState.zeros(model.X.shape[:2] + (4, model.zeta.shape[0]), model.X.dtype)
    R, t, L, Ro = IK._shell_geometry(case)
    x0 = model.X if x0_of is None else x0_of(model, L)
    cs, st, sens = IK.build_coupled(case, "float64", x0, hist0, 1.0e5)
    if closed:
        w = B.Wall()
        cs = eqx.tree_at(lambda c: c.fluid.boundaries, cs, ((B.Axis(), w), (w, w)))
    return case, cs, st, sens


def test_lobed_tube_in_a_closed_box_conserves_energy_and_moves_the_water_around():
    sets = SETS + SMALL
    _, cs, st, sens = _build(sets, _lobed_start, closed=True)
    pcs, pst, psens = to_polar(cs, st, 16, sens)
    # the reference section is axisymmetric: the sectors' mean area is the station's (a
    # polygon's sectors differ by their share of it, less than 1 % in radius here)
    R2, R3 = np.asarray(cs.radii(cs.shell.X)), np.asarray(pcs.radii(pcs.shell.X))
    assert R3.shape == (16, R2.shape[0])
    np.testing.assert_allclose(np.mean(R3**2, axis=0), R2**2, rtol=1e-12, atol=1e-15)
    assert np.max(np.abs(R3 - R2[None])) < 0.01 * np.max(R2)
    run = jax.jit(lambda s: advance(pcs, s, jnp.asarray(1.0), psens, 100))
    hs = []
    for _ in range(4):
        pst, h = run(pst)
        hs.append(jax.tree.map(np.asarray, h))
    assert int(pst.fluid.result) == 0
    H = {k: np.concatenate([h[k] for h in hs]) for k in hs[0]}
    shell = H["shell_strain"] + H["shell_plastic"] + H["shell_kinetic"]
    total = (H["fluid_energy"] - H["fluid_energy"][0]) + (shell - shell[0])
    total = total + (H["air_energy"] - H["air_energy"][0])
    scale = shell[0]  # the lobe's strain energy, the energy in play
    drift = np.max(np.abs(total)) / scale
    q = pcs.fluid.model.cons_to_prim(pst.fluid.U)
    u_theta = float(jnp.max(jnp.abs(q[2])))
    u_r = float(jnp.max(jnp.abs(q[1])))
    dE_fluid = np.max(np.abs(H["fluid_energy"] - H["fluid_energy"][0]))
    print(
        f"\nmode (a), lobed tube, 400 steps: energy drift {np.max(np.abs(total)):.2e} J, "
        f"{drift:.2e} of the lobe's {scale:.3e} J and "
        f"{np.max(np.abs(total)) / dE_fluid:.2e} of the water's energy change {dE_fluid:.3e} J; "
        f"max |u_θ| {u_theta:.3e}, |u_r| {u_r:.3e} m/s"
    )
    # measured 1.3e-3 and 1.5e-4
    assert drift < 0.01
    assert np.max(np.abs(total)) < 1e-3 * dE_fluid
    assert u_theta > 0.2 * u_r > 0


@pytest.mark.slow
def test_breathing_frequency_in_mode_a():
    """``test_breathing.py``'s set-up on 8 sectors (measured 1.0097 of the analytical
    value; mode (b) 0.992); about 5 minutes."""
    from .test_breathing import breathing, breathing_frequencies

    setup = breathing.__wrapped__()
    _, cs, st, sens = setup[:4]
    pcs, pst, psens = to_polar(cs, st, 8, sens)
    w0, w_an, w, n = breathing_frequencies(setup, pcs, pst, psens)
    print(f"\nmode (a) breathing: analytical {w_an:.0f} rad/s, coupled {w:.0f} ({n} crossings)")
    assert abs(w / w_an - 1.0) < 0.05
