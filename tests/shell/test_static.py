"""Static (Newton, volume-controlled) collapse predictor.

- The coloured Jacobian assembly equals the dense forward-mode Jacobian.
- Elastic ring: the n = 2 amplitude along the static path follows the classical
  imperfection amplification ``a / a0 = 1 / (1 - p / p_cr)`` (Timoshenko & Gere 1961, 7.5).
- Held ends: the end supports carry the cap load, and hold the tube stiffer than free caps.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode.shell import (
    J2PlaneStress,
    StaticSettings,
    aluminium_6061_t6,
    colouring,
    make_cylinder,
    make_ring,
    newton,
    predict_collapse_static,
    ring_buckling_pressure,
)
from jaximplode.shell.material import PlasticState

MAT = aluminium_6061_t6()


@pytest.mark.parametrize(
    "model",
    [
        make_cylinder(
            0.0186,
            0.1,
            0.0009,
            MAT,
            16,
            9,
            ovality=0.01,
            eccentricity=0.02,
            contact=False,
            gas_pressure=1e5,
        ),
        make_cylinder(
            0.0186,
            0.1,
            0.0009,
            MAT,
            20,
            6,
            ovality=0.01,
            end_axial="held",
            end_rotation="clamped",
            contact=False,
        ),
        make_ring(0.0186, 0.0009, MAT, 24, ovality=0.01, contact=False, gas_pressure=1e5),
        make_cylinder(
            0.0186,
            0.1,
            0.0009,
            MAT,
            32,
            7,
            ovality=0.01,
            end_axial="rigid",
            contact=False,
            gas_pressure=1e5,
        ),
    ],
    ids=["tube-free", "tube-held-clamped", "ring", "tube-rigid-caps-32"],
)
def test_coloured_jacobian_equals_dense(model):
    """The bordered matrix's stiffness block against ``T^T (dF/dx) T`` from a dense
    forward-mode Jacobian (``T`` ties a rigid cap's ring into one unknown), off the
    rigid-body modes. 32 nodes round take 6 colours (no two within 4 steps alike), 16 take
    6, 20 take 5."""
    pat = colouring.jacobian_pattern(model)
    x = model.X + 2e-4 * jax.random.normal(jax.random.PRNGKey(0), model.X.shape) * model.free
    hist = PlasticState.zeros(model.X.shape[:2] + (4, 5), x.dtype)
    p = jnp.asarray(3e6)
    A = jax.jit(lambda y: newton.bordered_matrix(model, pat, y, p, hist)[0])(x)
    n = pat.n_red
    _, n_colours, _ = colouring.colour_pattern(model.n_theta, model.n_z)
    assert pat.tangents.shape[0] == 3 * n_colours
    if model.n_z > 1:
        assert n_colours == {16: 30, 20: 25, 32: 30}[model.n_theta]
    Tm = np.zeros((pat.n_free, n))
    Tm[np.arange(pat.n_free), pat.group] = 1.0

    def res(y):
        V = model.volume(y)
        return newton.out_of_balance(model, y, p, model.gas_pressure_at(V), hist)[0].reshape(-1)

    Jd = np.asarray(jax.jit(jax.jacfwd(res))(x).reshape(x.size, x.size))[
        np.ix_(pat.free_idx, pat.free_idx)
    ]
    Jd = Tm.T @ Jd @ Tm
    # the rigid-body penalty is the only difference: compare off the rigid modes
    # (on the unknowns: a tied ring moves with its cap, the mode's value there is the ring's)
    M = np.asarray(newton.rigid_modes(x, pat.rigid, pat.free_idx, x.dtype)) @ Tm / pat.counts
    Q, _ = np.linalg.qr(M.T) if M.size else (np.zeros((n, 0)), None)
    P = np.eye(n) - Q @ Q.T
    err = np.abs(P @ (np.asarray(A[:n, :n]) - Jd) @ P).max() / np.abs(Jd).max()
    print(model.n_theta, model.n_z, "rigid modes", pat.rigid, "relative difference", err)
    assert err < 1e-12


def test_elastic_ring_follows_the_imperfection_amplification():
    R, t, ov = 0.02, 0.001, 1e-4
    mat = J2PlaneStress(68.9e9, 0.33, 2700.0, 276e6, 1e9, elastic=True)
    ring = make_ring(R, t, mat, 32, ovality=ov, contact=False)
    p_cr = ring_buckling_pressure(68.9e9, 0.33, R, t)
    res = predict_collapse_static(
        ring, p_ref=p_cr, settings=StaticSettings(max_lambda=0.9, drop=0.0), linear=False
    )
    h = res.history
    a = 0.5 * (h["r_max"] - h["r_min"])  # the n = 2 amplitude (m)
    p = h["p"][1:]
    # up to 0.9 p_cr: above, the 1/(1 - p/p_cr) singularity amplifies the discrete ring's
    # 0.04 % error in p_cr (test_verification) and the amplitude leaves the linear range
    sel = p < 0.9 * p_cr
    ratio = (a[1:] / (ov * R) * (1.0 - p / p_cr))[sel]
    print(
        f"p/p_cr up to {p.max() / p_cr:.3f}; (a/a0)(1 - p/p_cr) in [{ratio.min():.4f}, "
        f"{ratio.max():.4f}]; {res.steps} increments, status {h['status']}"
    )
    assert p[sel].max() > 0.8 * p_cr and sel.sum() >= 4
    np.testing.assert_allclose(ratio, 1.0, atol=0.01)


T_TUBE, D_TUBE = 0.001, 0.0254
R_TUBE, L_TUBE = (D_TUBE - T_TUBE) / 2, 2 * D_TUBE


def _tube(thickness=T_TUBE, E=68.9e9, ovality=0.005, nt=16, nz=9, **kw):
    mat = eqx.tree_at(lambda m: m.E, aluminium_6061_t6(), jnp.asarray(E, float))
    return make_cylinder(
        R_TUBE, L_TUBE, thickness, mat, nt, nz, ovality=ovality, contact=False, **kw
    )


@pytest.mark.slow  # slow, to keep CI in time
def test_held_ends_carry_the_cap_load():
    """Held ends: the static path is in equilibrium on the free DOFs with axial reactions at
    the end rings, and the tube, without the end load's axial compression, buckles at a
    higher pressure than with free caps. (Membrane theory puts the reaction at
    p pi R^2 (1 - 2 nu), the cap load less the wall's Poisson compression; it is printed, not
    asserted: the 16 x 9 mesh gives 0.415 p pi R^2 against 0.34.)"""
    free = _tube(ovality=0.0, nt=16, nz=9)
    held = _tube(ovality=0.0, nt=16, nz=9, end_axial="held")
    res = predict_collapse_static(
        held, settings=StaticSettings(max_lambda=0.3, drop=0.0), linear=False
    )
    x, h = res.final_state.x, res.final_state.hist
    p = float(res.history["p"][-1])
    f_int = held.internal_force(x, h)[0]
    f_ext = -p * jax.grad(held.volume)(x)
    total = np.asarray(f_int + f_ext)
    r_end = np.hypot(np.asarray(x)[:, 0, 0], np.asarray(x)[:, 0, 1]).mean()
    react0, react1 = total[:, 0, 2].sum(), total[:, -1, 2].sum()
    cap = p * np.pi * r_end**2
    print(
        f"p {p:.4e} Pa: end reactions {react0:.5e} / {react1:.5e} N = "
        f"{react0 / cap:.4f} / {-react1 / cap:.4f} p pi R^2 (membrane theory 1 - 2 nu = 0.34)"
    )
    assert np.abs(total * np.asarray(held.free)).max() < 1e-6 * cap
    np.testing.assert_allclose(react0, -react1, rtol=1e-6)  # the two ends balance
    assert react0 > 0
    from jaximplode.shell import linear_buckling

    p_free = linear_buckling(free)[0]
    p_held = linear_buckling(held)[0]
    print(f"linear buckling: free caps {p_free:.5e} Pa, held ends {p_held:.5e} Pa")
    assert p_held > p_free


def test_ring_collapse_gradients_by_direct_differentiation_match_finite_differences():
    """d p_c / d (thickness, E, ovality) of the elastic-plastic ring (a smooth pressure
    maximum) by direct differentiation along the static path, against central differences
    of the whole predictor on the same increments (float64)."""
    from jaximplode.shell.collapse import reference_pressure

    R, st = 0.02, StaticSettings(drop=0.99)

    def ring(q):
        mat = eqx.tree_at(lambda m: m.E, aluminium_6061_t6(), jnp.asarray(q[1], float))
        return make_ring(R, q[0], mat, 32, ovality=q[2], contact=False)

    q0 = np.asarray([0.001, 68.9e9, 0.005])
    model, lin = jax.linearize(ring, jnp.asarray(q0))
    p_ref = reference_pressure(model)
    res = predict_collapse_static(
        model, linear=False, settings=st, tangents=[lin(jnp.eye(3)[i]) for i in range(3)]
    )
    lam_ref = res.history["t"][1] * st.increments  # the first increment is lam_ref / increments
    g = res.history["dp_dtheta"]
    fd = []
    for i in range(3):
        h = 1e-5 * q0[i]
        e = np.zeros(3)
        e[i] = h
        pp, pm = (
            predict_collapse_static(
                ring(q), linear=False, settings=st, lam_ref=lam_ref, p_ref=p_ref
            ).collapse_pressure
            for q in (q0 + e, q0 - e)
        )
        fd.append((pp - pm) / (2 * h))
    fd = np.asarray(fd)
    dln = g * q0 / res.collapse_pressure
    print(
        f"p_c {res.collapse_pressure:.6e} Pa ({res.history['status']}); direct {g}; "
        f"central FD {fd}; d ln p / d ln (t, E, ovality) {dln}"
    )
    assert res.collapsed and not res.history["bifurcation"]
    np.testing.assert_allclose(g, fd, rtol=1e-4)
    assert 2.5 < dln[0] < 3.0  # yield lowers it below the elastic ring's 3
