"""Collapse-pressure predictor: imperfections, plasticity, contact, energy, mesh, gradients.

The fast checks use the plane-strain ring (one cross-section) with the full elastic-plastic
physics; the yield-governed tube case runs the three-dimensional predictor on a coarse mesh.
"""

import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode.shell import (
    PressureRamp,
    aluminium_6061_t6,
    init_state,
    lobe_count,
    make_cylinder,
    make_ring,
    peak_pressure,
    predict_collapse,
    ramp_settings,
    ring_buckling_pressure,
    simulate,
    von_mises_minimum,
)

R, T = 0.02, 0.001
MAT = aluminium_6061_t6()


def _ring(nt=32, **kw):
    kw.setdefault("contact", False)
    return make_ring(R, T, MAT, nt, **kw)


def _settings(model):
    rs = ramp_settings(model, slow_periods=10.0)
    return rs, int(np.ceil(rs.ramp_time / rs.dt))


OVALITIES = [0.001, 0.003, 0.01, 0.03]
ECCENTRICITIES = [0.0, 0.05, 0.1, 0.2]


@functools.cache
def _sweeps():
    """Both imperfection sweeps in one vmapped run (one compile): ovality at no eccentricity,
    eccentricity at ovality 0.005."""
    base = _ring(ovality=0.005)
    rs, n = _settings(base)
    ov = jnp.asarray(OVALITIES + [0.005] * len(ECCENTRICITIES))
    ecc = jnp.asarray([0.0] * len(OVALITIES) + ECCENTRICITIES)
    models = eqx.filter_vmap(lambda o, e: _ring(ovality=o, eccentricity=e))(ov, ecc)
    p = eqx.filter_jit(eqx.filter_vmap(lambda m: peak_pressure(m, rs, n)))(models)
    p = np.asarray(p)
    return p[: len(OVALITIES)], p[len(OVALITIES) :]


@pytest.mark.slow  # slow, to keep CI in time
def test_collapse_pressure_falls_with_ovality():
    p = _sweeps()[0]
    print("ovality", OVALITIES, "->", p)
    assert np.all(np.diff(p) < 0)
    assert p[0] < ring_buckling_pressure(68.9e9, 0.33, R, T)


def test_collapse_pressure_falls_with_eccentricity():
    p = _sweeps()[1]
    print("eccentricity", ECCENTRICITIES, "->", p)
    assert np.all(np.diff(p) < 0)


@pytest.mark.slow  # a minute or more of compile: kept out of CI for its time
def test_mesh_convergence():
    ps = []
    for nt in (16, 24, 32):
        r = _ring(nt, ovality=0.005)
        rs, n = _settings(r)
        ps.append(float(peak_pressure(r, rs, n)))
    d = np.abs(np.diff(ps))
    print("ring collapse pressure on 16/24/32 nodes:", ps, "differences", d)
    assert d[1] < d[0]
    assert d[1] / ps[-1] < 0.01


def test_collapse_gradients_match_finite_differences():
    """d p_collapse / d (thickness, modulus, ovality) by forward mode vs central FD."""
    base = _ring(ovality=0.005)
    rs, n = _settings(base)

    def p_of(q):
        t, E, ov = q[0], q[1], q[2]
        mat = aluminium_6061_t6()
        mat = eqx.tree_at(lambda m: m.E, mat, E)
        return peak_pressure(make_ring(R, t, mat, 32, ovality=ov, contact=False), rs, n)

    q0 = jnp.asarray([T, 68.9e9, 0.005])
    f = eqx.filter_jit(p_of)
    g = np.asarray(eqx.filter_jit(jax.jacfwd(p_of))(q0))
    fd = []
    for i in range(3):
        h = 1e-4 * q0[i]
        e = jnp.zeros(3).at[i].set(h)
        fd.append(float((f(q0 + e) - f(q0 - e)) / (2 * h)))
    fd = np.asarray(fd)
    print("AD", g, "FD", fd, "dlnp/dln(t, E, ov)", g * np.asarray(q0) / float(f(q0)))
    np.testing.assert_allclose(g, fd, rtol=0.02)


def test_contact_and_energy_balance_through_collapse():
    """Collapse under a constant pressure above the limit, undamped: the walls meet without
    crossing, and external work = strain + plastic + kinetic + contact energy within 2 %.
    (The step is 0.25 x the stable estimate: with 0.5 the post-contact rattling of the folded
    hinges drifts the balance by about 1.5 %/ms; 48 nodes at 0.3 x gave 0.988, 0.2 x 0.997.)"""
    r = _ring(48, ovality=0.01, contact=True)
    p_c = 1.91e6  # the 32-node ring's collapse pressure at this ovality (test above)
    load = PressureRamp(p0=1.3 * p_c)
    s0 = init_state(r, load)
    dt = float(r.stable_dt(0.25))
    n_save = 40
    s, h = simulate(
        r, s0, load, dt=dt, n_save=n_save, save_every=int(np.ceil(1.2e-3 / dt / n_save))
    )
    gap = float(r.min_wall_gap(s.x))
    h = jax.tree.map(np.asarray, h)
    E_in = h["Wext"]
    E_out = h["U"] + h["Wp"] + h["K"] + h["Ec"] + h["Wd"]
    bal = E_out / E_in
    print(
        f"r_min/R {h['r_min'][-1] / R:.3f}; min gap/t {gap / T:.4f}; "
        f"max Ec {h['Ec'].max():.3e} J; Wext {E_in[-1]:.4e} J; Wp {h['Wp'][-1]:.4e} J; "
        f"balance min {bal.min():.5f} max {bal.max():.5f}"
    )
    assert h["Ec"].max() > 0  # contact happened
    assert h["r_min"][-1] < 0.3 * R  # walls flattened together
    assert gap > -0.05 * T
    assert np.all(np.abs(bal - 1) < 0.02)
    assert lobe_count(r, s.x) == 2


@pytest.mark.parametrize("ends", ["free", "rigid"])
def test_plastic_short_tube_collapse_closes_its_energy_balance(ends):
    """The shell of the ``Al_150_2`` case (25.4 x 1 mm Al 6061-T6, L/D = 2, the measured
    imperfections, air at 1 bar inside) crushed in vacuum at 1.1 x its 25 MPa collapse
    pressure, undamped, until its walls lie on each other: external work (pressure and air)
    = strain + plastic + kinetic + contact energy within 1 %, with the end rings free to
    warp axially and with rigid caps. Before the fold contact measured a neighbour against
    the hinge's other segment and the stepper carried the turning angle's winding, hinges
    folded past flat and each wrap of the turning angle flipped their curvature: this run's
    balance was off by 332 J of 616 J at 0.54 ms (and by 1.8 kJ at 9 ms), all of it
    spurious plastic work. With rigid caps the tube folds axially as well, and before the
    same guard along the generator it was off by 1728 J of 616 J (axial hinges closing to
    172 degrees)."""
    from jaximplode.cases import implosion_kind as IK
    from jaximplode.cases import shell_cases as SC
    from jaximplode.config import load_case

    case = load_case("Al_150_2")
    case["ends"]["condition"] = ends
    IK.validate(case)
    case["solver"]["dtype"] = "float64"
    m = SC.build_model(case, contact=True)
    t = float(case["tube"]["thickness"])
    load = PressureRamp(p0=float(m.gas_pressure) + 1.1 * 25e6)
    dt = float(m.stable_dt(0.8))
    n_save = 20
    s0 = init_state(m, load, dt=dt)
    # the rigid caps' crush has its walls on each other by 0.14 ms (and the hinge flip the
    # test guards against came at 0.14-0.15 ms): 0.25 ms of it, to keep CI short
    t_end = 6e-4 if ends == "free" else 2.5e-4
    s, h = simulate(m, s0, load, dt=dt, n_save=n_save, save_every=int(np.ceil(t_end / dt / n_save)))
    h = jax.tree.map(np.asarray, h)
    res = h["Wext"] - (h["U"] + h["Wp"] + h["K"] + h["Ec"] + h["Wd"])
    rel = np.abs(res).max() / np.abs(h["Wext"]).max()
    gap = float(m.min_wall_gap(s.x))
    Rm = float(m.radius)
    print(
        f"lobes {lobe_count(m, s.x)}, r_min/R {h['r_min'][-1] / Rm:.3f}, min gap/t {gap / t:.3f}, "
        f"Wext {h['Wext'][-1]:.1f} J, Wp {h['Wp'][-1]:.1f} J, "
        f"max |residual| {np.abs(res).max():.3f} J = {rel:.2e}"
    )
    assert h["r_min"][-1] < 0.2 * Rm  # the walls lie on each other
    assert gap > -0.05 * t  # and do not cross
    assert rel < 0.01
    if ends == "free":
        # the short tube crushes in a higher mode than the specimen's n = 2 (the shell alone
        # in vacuum; docs/method/coupling.md, "Short tubes: shortening and lobe count").
        # With rigid caps this sudden 1.1 x load crushes the mid-section in n = 2 (measured
        # 2026-12-14), so no lobe count is claimed for it here.
        assert lobe_count(m, s.x) >= 3


def test_yield_governed_tube_collapses_below_elastic_buckling():
    """25.4 mm x 1 mm Al 6061-T6 at L/D = 2: yield governs the collapse."""
    t = 0.001
    Rm = (0.0254 - t) / 2
    L = 2 * 0.0254
    m = make_cylinder(Rm, L, t, MAT, 24, 9, ovality=0.001, contact=False)
    res = predict_collapse(m, linear=False)
    # elastic buckling: von Mises (the discrete eigenvalue agrees within 2 %, test_verification)
    p_el, n_el = von_mises_minimum(68.9e9, 0.33, Rm, t, L)
    # hoop yield under hydrostatic load (sigma_z = sigma_theta / 2): 2/sqrt(3) sigma_y t / R
    p_y = 2.0 / np.sqrt(3.0) * 276e6 * t / Rm
    print(
        f"elastic-plastic collapse {res.collapse_pressure:.4e} Pa, linear elastic "
        f"{p_el:.4e} (von Mises, n={n_el}), hoop yield {p_y:.4e}, "
        f"collapsed={res.collapsed}, {res.steps} steps, {res.wall_time:.1f} s"
    )
    assert res.collapse_pressure < p_el
    assert res.collapse_pressure < 1.05 * p_y
    assert res.collapse_pressure < 0.8 * p_el
    assert float(res.history["Wp"].max()) > 0
    # the pre-collapse equilibrium is kept: the state at the peak pressure, restartable
    peak = res.state_at_peak
    assert float(peak.p) == pytest.approx(res.collapse_pressure_absolute)
    assert float(jnp.max(jnp.abs(peak.v))) == 0.0
    assert float(jnp.max(peak.hist.ebar)) <= float(jnp.max(res.final_state.hist.ebar))


@pytest.mark.slow
@pytest.mark.parametrize("ends", ["free", "rigid"])
def test_specimen_predictor(ends):
    """With the end rings free to warp axially (the simply supported edge of von Mises'
    theory) the specimen collapses near von Mises' 2.1 MPa; with rigid caps (the specimen
    case's, CASES.md) higher, at its own linear buckling pressure (ovality 0.01 %)."""
    from jaximplode.cases.registry import CASES, KINDS
    from jaximplode.cases.shell_cases import with_overrides

    case = with_overrides(CASES["specimen"].overrides)
    case["ends"]["condition"] = ends
    out = KINDS["shell"].collapse(case)
    print(out)
    assert out["lobes"] == 2
    assert out["method"] == "static"
    if ends == "free":
        assert abs(out["collapse_pressure_Pa"] / 2.1e6 - 1) < 0.03
    else:
        assert out["collapse_pressure_Pa"] > 1.15 * out["von_mises_pressure_Pa"]
        assert abs(out["collapse_pressure_Pa"] / out["buckling_pressure_linear_Pa"] - 1) < 0.02
    # its wall time is printed, not asserted: timings belong in benchmarks/
