"""MAT_003 plane-stress J2: consistency, hardening slope, Bauschinger effect, rate law."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaximplode.shell import PlasticState, aluminium_6061_t6


def _vm(s):
    return np.sqrt(s[..., 0] ** 2 + s[..., 1] ** 2 - s[..., 0] * s[..., 1] + 3 * s[..., 2] ** 2)


@eqx.filter_jit
def _scan_path(mat, strains):
    def body(st, e):
        sig, st = mat.update(e, st, None)
        return st, sig

    st, sig = jax.lax.scan(body, PlasticState.zeros((), jnp.float64), strains)
    return sig, st


def _path(mat, strains):
    sig, st = _scan_path(mat, jnp.asarray(np.asarray(strains, dtype=float)))
    return np.asarray(sig), st


def test_equibiaxial_yield_and_hardening():
    for beta in (0.0, 1.0):
        mat = aluminium_6061_t6(beta)
        E, nu, sy = float(mat.E), float(mat.nu), float(mat.yield_stress)
        Et = float(mat.tangent_modulus)
        H = E * Et / (E - Et)
        e = np.linspace(0, 4 * sy * (1 - nu) / E, 60)
        sig, st = _path(mat, [[v, v, 0.0] for v in e])
        vm = _vm(sig)
        # elastic branch exact
        el = e < 0.9 * sy * (1 - nu) / E
        np.testing.assert_allclose(sig[el, 0], E * e[el] / (1 - nu), rtol=1e-10)
        # on the yield surface after yielding: vm = sy + H ebar (isotropic), = sy (kinematic,
        # shifted stress)
        if beta == 1.0:
            np.testing.assert_allclose(vm[-1], sy + H * float(st.ebar), rtol=1e-8)
        xi = sig[-1] - np.asarray(st.alpha)
        np.testing.assert_allclose(_vm(xi), sy + beta * H * float(st.ebar), rtol=1e-8)
        assert float(st.wp) > 0


def test_bauschinger_kinematic_vs_isotropic():
    """Tension past yield then reversal: kinematic hardening re-yields earlier."""
    res = {}
    for beta in (0.0, 1.0):
        mat = aluminium_6061_t6(beta)
        sy = float(mat.yield_stress)
        e1 = np.concatenate([np.linspace(0, 0.02, 200), np.linspace(0.02, -0.02, 400)])
        sig, _ = _path(mat, [[v, -0.33 * v, 0.0] for v in e1])
        res[beta] = np.min(sig[:, 0])
        assert np.max(sig[:, 0]) > sy
    assert res[1.0] < res[0.0]


def test_cowper_symonds_raises_flow_stress():
    slow = aluminium_6061_t6()
    fast = aluminium_6061_t6(rate_dependent=True, cs_C=1000.0, cs_P=4.0)
    st = PlasticState.zeros((), jnp.float64)
    e = jnp.asarray([0.01, 0.01, 0.0])
    s1, _ = slow.update(e, st, None)
    s2, _ = fast.update(e, st, jnp.asarray(1000.0))
    np.testing.assert_allclose(_vm(np.asarray(s2)) / _vm(np.asarray(s1)), 2.0, rtol=0.05)


def test_update_is_pointwise_for_any_batch_shape():
    """The return map flattens its points to one axis (for the CPU's vectorisation); each
    point of an ``(nt, nz, 4, n_zeta)``-like batch, with its own history and strain rate,
    must come back in its place with the stress and history of its own update."""
    mat = aluminium_6061_t6(rate_dependent=True, cs_C=1000.0, cs_P=4.0)
    shape = (3, 4, 2, 5)
    rng = np.random.default_rng(0)
    eps = jnp.asarray(rng.normal(0.0, 0.01, shape + (3,)))
    rate = jnp.asarray(rng.uniform(0.0, 2000.0, shape))
    # a history with some plastic strain already, different at every point
    _, st = mat.update(0.5 * jnp.roll(eps, 1, axis=0), PlasticState.zeros(shape, eps.dtype), rate)
    sig, new = eqx.filter_jit(lambda m, *a: m.update(*a))(mat, eps, st, rate)
    assert np.mean(np.asarray(new.ebar > st.ebar)) > 0.3  # many points yield in this step
    for idx in [(0, 0, 0, 0), (2, 3, 1, 4), (1, 2, 0, 3), (2, 0, 1, 2)]:
        s1, n1 = mat.update(eps[idx], jax.tree.map(lambda a, i=idx: a[i], st), rate[idx])
        np.testing.assert_allclose(np.asarray(sig[idx]), np.asarray(s1), rtol=1e-12, atol=1e-3)
        for a, b in zip(jax.tree.leaves(new), jax.tree.leaves(n1), strict=True):
            np.testing.assert_allclose(np.asarray(a[idx]), np.asarray(b), rtol=1e-12, atol=1e-15)
