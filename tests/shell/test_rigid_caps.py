"""Rigid end caps (``end_axial = "rigid"``): each end ring translates axially as one body.

- The constraint is the mass-weighted (M-orthogonal) projection: the ring's axial motion is
  one rigid translation, the axial momentum of the forces is kept, and the explicit step
  keeps an end ring planar under a non-uniform axial load (the ``free`` ends warp).
- The static predictor ties the ring's axial unknowns (``T^T K T``) independently of the
  linear buckling analysis, which drops the ring's axial slots for harmonics n >= 1. An
  elastic tube given its own rigid-cap buckling mode as imperfection amplifies it as
  ``a / a0 = 1 / (1 - p / p_cr)`` (Timoshenko & Gere 1961, 7.5) with the rigid caps' p_cr,
  well above the free caps' p_cr, and its end rings stay planar with the caps in
  equilibrium.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode.coupling.added_mass import AddedMass
from jaximplode.coupling.coupled import impedance_kick
from jaximplode.shell import (
    J2PlaneStress,
    StaticSettings,
    buckling_mode,
    linear_buckling,
    make_cylinder,
    predict_collapse_static,
)
from jaximplode.shell.colouring import jacobian_pattern
from jaximplode.shell.dynamics import PressureRamp, init_state, step

ELASTIC = J2PlaneStress(68.9e9, 0.33, 2700.0, 276e6, 1e9, elastic=True)
R, L, T = 0.0122, 0.1, 0.0005


def _tube(end_axial, **kw):
    return make_cylinder(R, L, T, ELASTIC, 16, 9, contact=False, end_axial=end_axial, **kw)


def test_the_constraint_is_the_mass_weighted_projection():
    m = _tube("rigid", eccentricity=0.1)  # unequal nodal masses around the ring
    f = jax.random.normal(jax.random.PRNGKey(1), m.X.shape)
    a = m.constrain(f / m.mass[..., None])
    for j in (0, -1):
        assert np.ptp(np.asarray(a[:, j, 2])) < 1e-12 * np.abs(np.asarray(a[:, j, 2])).max()
        # the cap's axial momentum rate is the ring's total axial force
        np.testing.assert_allclose(
            float(jnp.sum(m.mass[:, j] * a[:, j, 2])), float(jnp.sum(f[:, j, 2])), rtol=1e-12
        )
    # M-orthogonal: the force the constraint removes does no work on admissible motions
    v = m.constrain(jax.random.normal(jax.random.PRNGKey(2), m.X.shape))
    removed = f - m.mass[..., None] * a
    assert abs(float(jnp.sum(removed * v))) < 1e-12 * float(jnp.sum(jnp.abs(f * v)))
    # the added-mass inverse of the coupling applies the same constraint
    am = AddedMass.build(m, 1000.0)
    b = am(f)
    for j in (0, -1):
        assert np.ptp(np.asarray(b[:, j, 2])) < 1e-12 * np.abs(np.asarray(b[:, j, 2])).max()
    np.testing.assert_allclose(np.asarray(b[:, :, 2]), np.asarray(a[:, :, 2]), rtol=1e-12)
    # and so does the implicit impedance kick with the rows' axial rates (caps' columns)
    nz = m.n_z
    G = jax.random.normal(jax.random.PRNGKey(3), m.X.shape) * m.free
    B = jax.random.normal(jax.random.PRNGKey(4), (2 * nz, 2 * nz))
    v = impedance_kick(am, v, f, 1e-7, G, B @ B.T, axial=True)
    for j in (0, -1):
        assert np.ptp(np.asarray(v[:, j, 2])) < 1e-12 * np.abs(np.asarray(v[:, j, 2])).max()


@jax.jit
def _steps(m, s, load, dt):
    return jax.lax.fori_loop(0, 400, lambda i, q: step(m, q, load, dt), s)


def test_explicit_step_keeps_the_end_rings_planar():
    """A pressure load on a tube whose wall is eccentric puts a non-uniform axial force on
    the end rings: free ends warp, rigid caps translate."""
    spread = {}
    for e in ("free", "rigid"):
        m = _tube(e, eccentricity=0.2, ovality=0.01)
        load = PressureRamp(rate=2e9, p_max=2e6)
        dt = float(m.stable_dt())
        s = init_state(m, load, dt=dt)
        s = _steps(m, s, load, dt)
        z = np.asarray(s.x[:, [0, -1], 2])
        spread[e] = np.ptp(z, axis=0).max()
        if e == "rigid":
            p = np.asarray(s.v[:, [0, -1], 2])
            assert np.ptp(p, axis=0).max() < 1e-12 * max(np.abs(p).max(), 1e-30)
    print("end-ring axial spread after 400 steps (m):", spread)
    assert spread["rigid"] < 1e-12 * L
    assert spread["free"] > 1e-9


@pytest.mark.slow  # a minute or more of compile: kept out of CI for its time
def test_static_path_with_rigid_caps_amplifies_its_own_buckling_mode():
    rigid = _tube("rigid")
    p_r, n_r, _ = linear_buckling(rigid)
    p_f, n_f, _ = linear_buckling(_tube("free"))
    print(f"linear buckling: rigid caps {p_r:.5e} Pa (n = {n_r}), free caps {p_f:.5e} (n = {n_f})")
    assert p_r > 1.2 * p_f
    pat = jacobian_pattern(rigid)
    assert pat.n_red == pat.n_free - 2 * (rigid.n_theta - 1)

    a0 = 1e-4 * R
    field = buckling_mode(rigid, n_r, a0)
    tube = _tube("rigid", imperfection_field=field)
    res = predict_collapse_static(
        tube,
        p_ref=p_r,
        settings=StaticSettings(max_lambda=0.6, drop=0.0, continue_dynamic=False),
        linear=False,
    )
    h = res.history
    x = np.asarray(res.final_state.x)
    assert np.ptp(x[:, 0, 2]) < 1e-12 and np.ptp(x[:, -1, 2]) < 1e-12
    # the cap's equilibrium: the ring's nodes carry axial forces, their sum is balanced
    y = res.final_state.x
    f = tube.internal_force(y, res.final_state.hist)[0] - h["p"][-1] * jax.grad(tube.volume)(y)
    f = np.asarray(f)
    for j in (0, -1):
        assert abs(f[:, j, 2].sum()) < 1e-6 * np.abs(f[:, j, 2]).max()
    # the mode's amplitude at mid-length (the radii's spread; the prebuckling squeeze is
    # uniform around) against the rigid caps' critical pressure
    a = 0.5 * (h["r_max"] - h["r_min"])
    p = h["p"][1:] - float(tube.gas_pressure)
    a_mid0 = 0.5 * (h["r_max"][0] - h["r_min"][0])
    sel = p < 0.8 * p_r
    ratio = (a[1:] / a_mid0 * (1.0 - p / p_r))[sel]
    print(
        f"p / p_cr up to {p.max() / p_r:.3f}; (a/a0)(1 - p/p_cr) in "
        f"[{ratio.min():.4f}, {ratio.max():.4f}]"
    )
    assert p[sel].max() > 0.6 * p_r and sel.sum() >= 4
    np.testing.assert_allclose(ratio, 1.0, atol=0.02)
