"""The embedded boundary on a 3D polar (r, θ, z) fluid grid: a body whose radius varies with
the sector, ``r < R(θ_k, z_j, t)``, in water (groundwork of issue 4's mode (a)).

- A uniform state at rest around an arbitrary staircase in θ and z (with end caps) stays
  at rest: the pressure source, the radial walls and the θ and z step walls balance.
- A non-axisymmetric moving body in a closed box conserves mass exactly, and the fluid's
  energy changes by exactly the work of its wall.
- A body expanding at w drives p - p0 = rho c w (as on the axisymmetric grid).
- A wall moving in the lobe mode ``a(t) cos(nθ)`` meets the water's added mass: the wall
  pressure's mode-n part is ``m_a ä`` with the 2D potential-flow value ``m_a = rho R / n``,
  corrected for compressibility by the exact outgoing wave ``φ ∝ H_n(kr) cos(nθ) e^{-iωt}``
  (``u_r = ∂φ/∂r``, ``p = -rho ∂φ/∂t``), whose wall pressure is ``m_a ä`` plus radiation with
  ``m_a = -(rho R / kR) Re[H_n(kR) / H_n'(kR)]`` (-> rho R / n as kR -> 0). This is the
  added mass that mode (b) puts on the shell's lobes
  (:mod:`jaximplode.coupling.added_mass`), here from the fluid itself.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import special

from jaximplode.coupling import embedded_geometry, mix
from jaximplode.coupling.coupled import advance_embedded
from jaximplode.coupling.embedded import ColumnBody
from jaximplode.eos import MieGruneisen
from jaximplode.fluid import boundary as B
from jaximplode.fluid.model import FluidModel
from jaximplode.fluid.riemann import HLLC, JumpScaledHLLC
from jaximplode.fluid.solver import FluidSolver
from jaximplode.grid import Grid, progressive_nodes, uniform_nodes

RHO, C = 1000.0, 1490.0


def polar_water(r_nodes, nth, z1, nz, outer=None, riemann=None):
    grid = Grid((r_nodes, uniform_nodes(0.0, 2 * np.pi, nth), uniform_nodes(0.0, z1, nz)), "polar")
    water = MieGruneisen(rho0=RHO, C=C, S1=1.79, S2=0.0, S3=0.0, gamma0=0.11, a=0.0)
    model = FluidModel((water,), ("water",), 3)
    bcs = ((B.Axis(), outer or B.Wall()), (B.Periodic(), B.Periodic()), (B.Wall(), B.Wall()))
    return FluidSolver(model, grid, bcs, cfl=0.5, riemann=riemann or HLLC())


def water_at(fl, p):
    z = jnp.zeros(fl.grid.shape)
    return fl.model.prim_to_cons(jnp.stack([z + RHO, z, z, z, z + p]))


def _advance(fl, U, b0, b1, w, dt, t=0.0, wall_model="riemann"):
    return advance_embedded(fl, U, t, b0, b1, w, dt, wall_model=wall_model)


# mode (a)'s scheme (PolarCoupledSolver) against the plain one of mode (b)
SCHEMES = {"hllc-riemann": (HLLC(), "riemann"), "mode-a": (JumpScaledHLLC(), "flux")}


def _mixed(fl, geo, U):
    return mix(fl.grid, geo, U * (fl.grid.volumes() * geo.phi)[None])[0]


def test_polar_geometry_volume_is_the_sector_cylinders():
    fl = polar_water(uniform_nodes(0.0, 0.05, 20), 12, 0.1, 16)
    rng = np.random.default_rng(3)
    R = jnp.asarray(rng.uniform(0.005, 0.04, (12, 16)))
    geo = embedded_geometry(fl.grid, R)
    body = np.sum(np.asarray(fl.grid.volumes() * (1 - geo.phi)))
    exact = np.sum(0.5 * np.asarray(R) ** 2 * (2 * np.pi / 12) * (0.1 / 16))
    assert abs(body / exact - 1) < 1e-12


def test_uniform_state_at_rest_stays_at_rest_around_a_sector_staircase():
    nth, nz = 12, 20
    fl = polar_water(uniform_nodes(0.0, 0.05, 16), nth, 0.1, nz)
    rng = np.random.default_rng(0)
    R = rng.uniform(0.01, 0.04, (nth, nz))
    R[:, :4] = 0.0
    R[:, -4:] = 0.0
    g = np.zeros(nz)
    g_lo, g_hi = g.copy(), g.copy()
    g_lo[4], g_hi[-5] = 0.4, 0.3  # end caps inside their columns
    body = ColumnBody(jnp.asarray(R), jnp.asarray(g_lo), jnp.asarray(g_hi))
    geo = embedded_geometry(fl.grid, body)
    assert float(jnp.min(geo.ap_t)) < 1.0 and float(jnp.max(geo.blk_tlo)) > 0.0
    p0 = 2.0e6
    U = _mixed(fl, geo, water_at(fl, p0))
    w = jnp.zeros((nth, nz))
    step = jax.jit(lambda U: _advance(fl, U, body, body, w, 1e-7)[0])
    for _ in range(50):
        U = step(U)
    q = fl.model.cons_to_prim(U)
    act = np.asarray(geo.phi) > 0
    du = float(np.max(np.abs(np.asarray(q[1:4]))[:, act]))
    dp = float(np.max(np.abs(np.asarray(q[4])[act] - p0))) / p0
    print(f"\npolar staircase at rest, 50 steps: max |u| = {du:.2e} m/s, |dp|/p = {dp:.2e}")
    assert du < 1e-9
    assert dp < 1e-10


# mode (a)'s own scheme runs in CI; the HLLC/riemann variant is slow (CI time)
_SCHEMES_CI = [
    pytest.param(k, marks=pytest.mark.slow) if k == "hllc-riemann" else k for k in SCHEMES
]


@pytest.mark.parametrize("scheme", _SCHEMES_CI)
def test_lobed_moving_body_conserves_mass_and_energy_equals_wall_work(scheme):
    riemann, wall_model = SCHEMES[scheme]
    nth, nz = 16, 16
    fl = polar_water(uniform_nodes(0.0, 0.04, 20), nth, 0.06, nz, riemann=riemann)
    th = np.asarray(fl.grid.centres(1))
    R0 = np.zeros((nth, nz))
    R0[:, 4:12] = 0.015 * (1 + 0.2 * np.cos(2 * th))[:, None]
    R0 = jnp.asarray(R0)
    dt, T = 2e-7, 8e-5
    # a mode-2 and a breathing motion: cells in θ and r are covered and uncovered
    phase = jnp.asarray(np.cos(2 * th)[:, None] + 0.5)

    def radius(t):
        return jnp.where(R0 > 0, R0 * (1.0 + 0.08 * phase * jnp.sin(2 * np.pi * t / T)), 0.0)

    vol = fl.grid.volumes()

    def totals(U, t):
        return jnp.sum(U * (vol * embedded_geometry(fl.grid, radius(t)).phi)[None], axis=(1, 2, 3))

    U = _mixed(fl, embedded_geometry(fl.grid, radius(0.0)), water_at(fl, 1.0e6))
    m0 = totals(U, 0.0)

    @jax.jit
    def step(U, t):
        b0, b1 = radius(t), radius(t + dt)
        return _advance(fl, U, b0, b1, (b1 - b0) / dt, dt, t, wall_model)

    W = 0.0
    n = 300
    for i in range(n):
        U, _, _, (_, power) = step(U, i * dt)
        W += float(dt * power)
    m1 = totals(U, n * dt)
    dm = abs(float(m1[0] - m0[0])) / float(m0[0])
    dE = float(m1[4] - m0[4])
    print(f"\n{scheme}: lobed body, {n} steps: |dm|/m = {dm:.1e}, dE = {dE:.6e} J, W = {W:.6e} J")
    assert dm < 1e-12
    assert abs(dE - W) < 1e-9 * abs(float(m0[4])) + 1e-8 * abs(W)
    assert abs(W) > 1e-6 * abs(float(m0[4]))  # the wall did work


@pytest.mark.parametrize("scheme", _SCHEMES_CI)
def test_expanding_polar_body_drives_rho_c_w(scheme):
    """As ``test_embedded.py::test_expanding_body_drives_rho_c_w``, on 8 sectors, with the
    plain scheme and with mode (a)'s (the jump-scaled HLLC must keep the acoustic front, and
    the flux wall model the impulsive start)."""
    riemann, wall_model = SCHEMES[scheme]
    fl = polar_water(uniform_nodes(0.0, 0.04, 80), 8, 0.002, 2, riemann=riemann)
    R0v, w, dt = 0.0201, 1.0, 1e-8
    Rt = lambda t: jnp.full((8, 2), R0v + w * t)
    U = _mixed(fl, embedded_geometry(fl.grid, Rt(0.0)), water_at(fl, 1.0e5))
    step = jax.jit(
        lambda U, t: _advance(fl, U, Rt(t), Rt(t + dt), jnp.full((8, 2), w), dt, t, wall_model)
    )
    for i in range(270):
        U, p_bar, _, _ = step(U, i * dt)
        if i + 1 in (67, 270):
            t = (i + 1) * dt
            theory = RHO * C * w * (1.0 - C * t / (2.0 * R0v))
            ratio = (float(jnp.mean(p_bar)) - 1.0e5) / theory
            print(f"\n{scheme}: polar expanding body at ct/R = {C * t / R0v:.2f}: {ratio:.4f}")
            assert abs(ratio - 1.0) < 0.02


def exact_added_mass(n, kR, R):
    """Mode-n added mass (kg/m^2) of a cylinder radiating into an unbounded 2D fluid."""
    ratio = special.hankel1(n, kR) / special.h1vp(n, kR)
    return -(RHO * R / kR) * ratio.real


_PLAIN_MISS = pytest.mark.xfail(
    strict=True,
    reason="target missed with the plain scheme (HLLC, wall-Riemann u of the cut cell): "
    "1.182 (n = 2), 1.387 (n = 3) on a3ed373 (1.125, 1.294 before); HLLC's rho c du/2 "
    "dissipation at the low Helmholtz number and the wall penalty on the near field's "
    "decay (docs/method/mode-a.md); mode (a) uses the jump-scaled HLLC and the flux wall model",
)


@pytest.mark.slow
@pytest.mark.parametrize(
    "scheme, n",
    [
        pytest.param("hllc-riemann", 2, marks=_PLAIN_MISS),
        pytest.param("hllc-riemann", 3, marks=_PLAIN_MISS),
        ("mode-a", 2),
        ("mode-a", 3),
    ],
)
def test_lobe_mode_meets_the_added_mass_of_potential_flow(scheme, n):
    """Wall ``R0 + a(t) cos(nθ)``, ``a = A (1 - cos ωt)``, kR = 0.1, 48 sectors, far field
    non-reflecting: the least-squares fit of the wall pressure's mode-n part on ``ä`` and
    ``ȧ`` gives the added mass within 5 % (about 200 s each)."""
    R0, nth = 0.0205, 48
    r_nodes = progressive_nodes([0.0, 0.04, 0.4], [20, 30], [1.0, 1.09])
    riemann, wall_model = SCHEMES[scheme]
    fl = polar_water(r_nodes, nth, 0.004, 2, outer=B.Characteristic(1.0e6), riemann=riemann)
    th = np.asarray(fl.grid.centres(1))
    shape = jnp.asarray(np.cos(n * th)[:, None] * np.ones((1, 2)))
    kR = 0.1
    om = kR * C / R0
    A, dt = 1e-4, 2e-7
    a = lambda t: A * (1 - jnp.cos(om * t))
    Rt = lambda t: R0 + a(t) * shape
    U = _mixed(fl, embedded_geometry(fl.grid, Rt(0.0)), water_at(fl, 1.0e6))

    @jax.jit
    def step(U, t):
        b0, b1 = Rt(t), Rt(t + dt)
        return _advance(fl, U, b0, b1, (b1 - b0) / dt, dt, t, wall_model)

    T = 2 * np.pi / om
    n_steps = int(2.0 * T / dt)
    proj = np.asarray(shape) / np.sum(np.asarray(shape) ** 2)
    ts, pn = [], []
    for i in range(n_steps):
        U, p_bar, _, _ = step(U, i * dt)
        ts.append((i + 0.5) * dt)
        pn.append(float(jnp.sum(p_bar * proj)))
    ts, pn = np.asarray(ts), np.asarray(pn)
    win = ts > 0.25 * T
    acc = A * om**2 * np.cos(om * ts[win])
    vel = A * om * np.sin(om * ts[win])
    X = np.stack([acc, vel, np.ones_like(acc)], axis=1)
    coef, *_ = np.linalg.lstsq(X, pn[win], rcond=None)
    fit_err = np.std(pn[win] - X @ coef) / np.std(pn[win])
    m_exact = exact_added_mass(n, kR, R0)
    print(
        f"\n{scheme}, mode {n}: fluid added mass {coef[0]:.4f} kg/m^2, exact {m_exact:.4f}, "
        f"rho R / n {RHO * R0 / n:.4f}; ratio {coef[0] / m_exact:.4f}, fit residual {fit_err:.3f}"
    )
    assert fit_err < 0.1
    assert abs(coef[0] / m_exact - 1) < 0.05
