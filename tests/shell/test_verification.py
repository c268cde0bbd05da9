"""Verification against classical shell theory (linear eigenvalues of the discrete shell).

- plane-strain ring buckling ``E t^3 / (4 R^3 (1 - nu^2))`` within 3 %;
- ring flexural frequencies n = 2, 3, 4 and the cylinder breathing mode within 3 %;
- von Mises hydrostatic buckling (simply supported, minimised over n) within 5 % with the
  right lobe count at L/D = 2, 5, 8 and D/t = 25, 45; the CASES.md specimen near 2.1 MPa, n = 2.
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode.shell import (
    aluminium_6061_t6,
    cylinder_breathing_frequency,
    linear_buckling,
    linear_buckling_pressure,
    make_cylinder,
    make_ring,
    modal_frequencies,
    ring_buckling_pressure,
    ring_flexural_frequency,
    von_mises_minimum,
)

E, NU, RHO = 68.9e9, 0.33, 2700.0
MAT = aluminium_6061_t6(elastic=True)


def test_ring_buckling_pressure():
    R, t = 0.02, 0.0008
    ring = make_ring(R, t, MAT, 128, contact=False)
    p = float(linear_buckling_pressure(ring, 2))
    ratio = p / ring_buckling_pressure(E, NU, R, t)
    print(f"ring buckling p/p_theory = {ratio:.5f}")
    assert abs(ratio - 1) < 0.03
    assert float(linear_buckling_pressure(ring, 3)) > 2.5 * p


@pytest.mark.parametrize("n", [2, 3, 4])
def test_ring_flexural_frequencies(n):
    R, t = 0.02, 0.0008
    ring = make_ring(R, t, MAT, 128, contact=False)
    w = float(modal_frequencies(ring, n)[0])
    ratio = w / ring_flexural_frequency(E, NU, RHO, R, t, n)
    print(f"ring n={n} omega/omega_theory = {ratio:.5f}")
    assert abs(ratio - 1) < 0.03


def test_cylinder_breathing_frequency():
    R, t, L = 0.02, 0.001, 0.2
    m = make_cylinder(R, L, t, MAT, 32, 41, contact=False)
    w, modes = modal_frequencies(m, 0, return_modes=True)
    z = np.asarray(m.X[0, :, 2])
    shape = np.sin(np.pi * z / L)
    # the breathing mode: the mode whose radial displacement is closest to sin(pi z / L)
    wr = np.asarray(modes[:, 0, :, 0])  # radial (x) displacement at theta = 0
    wa = np.asarray(modes[:, 0, :, 2])
    corr = np.abs(wr @ shape) / (np.linalg.norm(wr, axis=1) * np.linalg.norm(shape) + 1e-300)
    radial = np.linalg.norm(wr, axis=1) / (np.linalg.norm(wr, axis=1) + np.linalg.norm(wa, axis=1))
    k = int(np.argmax(corr * radial))
    ratio = float(w[k]) / cylinder_breathing_frequency(E, NU, RHO, R, t, L)
    print(f"breathing omega/omega_theory = {ratio:.5f}")
    assert abs(ratio - 1) < 0.03


CONFIGS = [(dt, ld) for dt in (25, 45) for ld in (2, 5, 8)]


@pytest.mark.parametrize("d_over_t,l_over_d", CONFIGS)
def test_von_mises(d_over_t, l_over_d):
    R = 0.02
    t, L = 2 * R / d_over_t, l_over_d * 2 * R
    p_vm, n_vm = von_mises_minimum(E, NU, R, t, L)
    # one mesh for every configuration (one compile): 16 nodes per wave up to n = 3
    assert n_vm <= 3
    m = make_cylinder(R, L, t, MAT, 64, 21, contact=False)
    p, n, ps = linear_buckling(m, range(2, 5))
    print(f"D/t={d_over_t} L/D={l_over_d}: p/p_vm = {p / p_vm:.4f}, n = {n} (von Mises {n_vm})")
    assert n == n_vm
    assert abs(p / p_vm - 1) < 0.05


def test_specimen_linear_buckling():
    t = 0.00087
    R = (0.0381 - t) / 2
    m = make_cylinder(R, 0.302, t, MAT, 64, 21, contact=False)
    p, n, _ = linear_buckling(m, range(2, 5))
    p_vm, n_vm = von_mises_minimum(E, NU, R, t, 0.302)
    print(f"specimen linear buckling {p:.4e} Pa, n = {n}; von Mises {p_vm:.4e}")
    assert n == 2 == n_vm
    assert abs(p / 2.1e6 - 1) < 0.05
    assert abs(p / p_vm - 1) < 0.05


@pytest.mark.slow  # a minute or more of compile: kept out of CI for its time
def test_ring_buckling_gradient_is_cubic_in_thickness():
    """The long-tube limit (plane-strain ring): d ln p / d ln t = 3 and d ln p / d ln E = 1
    by AD through the eigenvalue, matching central differences."""
    import jax

    R = 0.02

    @eqx.filter_jit
    def p_of(q):
        mat = eqx.tree_at(lambda m: m.E, aluminium_6061_t6(elastic=True), q[1])
        return linear_buckling_pressure(make_ring(R, q[0], mat, 64, contact=False), 2)

    q0 = jnp.asarray([0.0008, E])
    p0 = p_of(q0)
    g = eqx.filter_jit(jax.grad(p_of))(q0)
    fd = [
        (p_of(q0.at[i].multiply(1 + 1e-6)) - p_of(q0.at[i].multiply(1 - 1e-6))) / (2e-6 * q0[i])
        for i in range(2)
    ]
    elast = g * q0 / p0
    print(f"ring: AD {np.asarray(g)} FD {np.asarray(fd)}; dlnp/dln(t, E) = {np.asarray(elast)}")
    np.testing.assert_allclose(np.asarray(g), np.asarray(fd), rtol=0.02)
    assert abs(float(elast[0]) - 3.0) < 0.01
    assert abs(float(elast[1]) - 1.0) < 1e-6


@pytest.mark.slow
def test_buckling_is_differentiable_and_cubic_in_thickness():
    """d ln p / d ln t ~ 3 for a long elastic tube; gradients match central differences."""
    import jax

    R, L = 0.02, 0.8

    @eqx.filter_jit
    def p_of(t, E_):
        mat = aluminium_6061_t6(elastic=True)
        mat = type(mat)(E_, mat.nu, mat.rho, mat.yield_stress, mat.tangent_modulus, elastic=True)
        return linear_buckling_pressure(make_cylinder(R, L, t, mat, 24, 9, contact=False), 2)

    t0, E0 = jnp.asarray(0.0008), jnp.asarray(E)
    p0, (gt, gE) = eqx.filter_jit(jax.value_and_grad(p_of, argnums=(0, 1)))(t0, E0)
    h_t, h_E = 1e-6 * t0, 1e-6 * E0
    fd_t = (p_of(t0 + h_t, E0) - p_of(t0 - h_t, E0)) / (2 * h_t)
    fd_E = (p_of(t0, E0 + h_E) - p_of(t0, E0 - h_E)) / (2 * h_E)
    print(
        f"dp/dt AD {float(gt):.6e} FD {float(fd_t):.6e}; dp/dE AD {float(gE):.6e} "
        f"FD {float(fd_E):.6e}; dlnp/dlnt = {float(gt * t0 / p0):.4f}"
    )
    assert abs(float(gt / fd_t) - 1) < 0.02
    assert abs(float(gE / fd_E) - 1) < 0.02
    assert abs(float(gt * t0 / p0) - 3.0) < 0.15
    assert abs(float(gE * E0 / p0) - 1.0) < 1e-6


@pytest.mark.slow  # a minute or more of compile: kept out of CI for its time
def test_buckling_mode_imperfection():
    """A buckling-mode-shaped imperfection has the requested amplitude and lobe count."""
    from jaximplode.shell import buckling_mode, lobe_count

    R, t, L = 0.02, 0.0008, 0.16
    m = make_cylinder(R, L, t, MAT, 64, 21, contact=False)
    phi = buckling_mode(m, 2, 1e-4)
    r = m.X[..., :2] / jnp.linalg.norm(m.X[..., :2], axis=-1, keepdims=True)
    w = jnp.sum(phi[..., :2] * r, -1)
    np.testing.assert_allclose(float(jnp.max(jnp.abs(w))), 1e-4, rtol=1e-10)
    imp = make_cylinder(R, L, t, MAT, 64, 21, contact=False, imperfection_field=phi * 100)
    assert lobe_count(m, imp.X) == 2
