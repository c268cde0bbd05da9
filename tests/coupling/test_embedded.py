"""The moving embedded boundary on its own: a body of revolution r < R_j(t) in water.

Checks that cannot pass by construction of the test: a uniform state at rest around an
arbitrary staircase body stays at rest (the pressure source, wall and step forces balance
exactly); a prescribed moving body in a closed box conserves mass exactly and changes the
energy by exactly the work its wall did (mixing and moving cut cells are conservative); a
body expanding at speed w drives p - p0 = rho c w (acoustic regime, within 2 %).
"""

import jax
import jax.numpy as jnp
import numpy as np

from jaximplode.coupling import embedded_geometry, mix
from jaximplode.coupling.coupled import CoupledSolver

from .helpers import water_at, water_solver


def _advance(cs_fluid, U, R0, R1, dt, t=0.0):
    """One SSP-RK3 step of the embedded fluid between body radii R0 -> R1 (m)."""
    w = (R1 - R0) / dt
    # a CoupledSolver only for its fluid step (the shell is not used by _advance_fluid)
    return CoupledSolver._advance_fluid(_Holder(cs_fluid), U, t, R0, R1, w, dt)


class _Holder:
    phi_mix = 0.5

    def __init__(self, fluid):
        self.fluid = fluid

    def geometry(self, R):
        return embedded_geometry(self.fluid.grid, R)


def _body(nz, rng, rmax):
    R = rng.uniform(0.2, 0.8, nz) * rmax
    R[: nz // 4] = 0.0
    R[-nz // 5 :] = 0.0
    return jnp.asarray(R)


def test_uniform_state_at_rest_stays_at_rest_around_a_staircase_body():
    fl = water_solver(24, 40, 0.05, 0.1)
    R = _body(40, np.random.default_rng(0), 0.05)
    geo = embedded_geometry(fl.grid, R)
    U, _ = mix(fl.grid, geo, water_at(fl, 2.0e6) * (fl.grid.volumes() * geo.phi)[None])
    step = jax.jit(lambda U: _advance(fl, U, R, R, 1e-7)[0])
    for _ in range(50):
        U = step(U)
    q = fl.model.cons_to_prim(U)
    act = np.asarray(geo.phi) > 0
    du = float(np.max(np.abs(np.asarray(q[1:3]))[:, act]))
    dp = float(np.max(np.abs(np.asarray(q[3])[act] - 2.0e6))) / 2.0e6
    print(f"\nat rest around a staircase body, 50 steps: max |u| = {du:.2e} m/s, |dp|/p = {dp:.2e}")
    assert du < 1e-9
    assert dp < 1e-10  # round-off: the MG pressure of a 2 MPa state is ~1e-16 * rho c^2


def test_moving_body_conserves_mass_and_energy_equals_wall_work():
    fl = water_solver(20, 32, 0.04, 0.08)
    rng = np.random.default_rng(1)
    Rb = np.zeros(32)
    Rb[8:24] = 0.012 + 0.004 * rng.uniform(size=16)
    Rb = jnp.asarray(Rb)
    body = Rb > 0
    geo0 = embedded_geometry(fl.grid, Rb)
    vol = fl.grid.volumes()
    U, _ = mix(fl.grid, geo0, water_at(fl, 1.0e6) * (vol * geo0.phi)[None])
    dt = 2e-7
    # the body breathes by +-40 % of a cell at up to 30 m/s: cells are uncovered and covered
    radius = lambda t: jnp.where(body, Rb * (1.0 + 0.07 * jnp.sin(2 * np.pi * t / 8e-5)), 0.0)

    def total(U, R):
        g = embedded_geometry(fl.grid, R)
        return jnp.sum(U * (vol * g.phi)[None], axis=(1, 2))

    step = jax.jit(lambda U, t: _advance(fl, U, radius(t), radius(t + dt), dt, t))
    m0 = total(U, radius(0.0))
    W = 0.0
    for i in range(400):
        t = i * dt
        U, p_bar, _, (e_in, power) = step(U, t)
        W += float(dt * power) / fl.grid.angular_factor
    m1 = total(U, radius(400 * dt))
    dm = abs(float(m1[0] - m0[0])) / float(m0[0])
    dE = float(m1[3] - m0[3])
    print(
        f"\nmoving body, 400 steps: |dm|/m = {dm:.1e}, energy change {dE:.6e} J/rad, "
        f"wall work {W:.6e} J/rad, relative mismatch {abs(dE - W) / abs(W):.1e}"
    )
    assert dm < 1e-12
    assert abs(dE - W) < 1e-9 * abs(float(m0[3])) + 1e-8 * abs(W)
    q = fl.model.cons_to_prim(U)
    assert np.all(np.isfinite(np.asarray(q)))


def test_expanding_body_drives_rho_c_w():
    """A long body (all columns) pushed outwards at w = 1 m/s: the wall pressure rises by
    rho0 c w, less the first-order cylindrical-spreading relief ``1 - c t / (2 R)`` of an
    outgoing cylindrical wave (p ~ f(t - r/c) / sqrt(r)); checked at c t = 0.05 R and
    0.2 R, both within 2 %."""
    nr, nz = 80, 4
    fl = water_solver(nr, nz, 0.04, 0.002)
    R0v, w, dt, c = 0.0201, 1.0, 1e-8, 1490.0
    U = water_at(fl, 1.0e5)
    geo = embedded_geometry(fl.grid, jnp.full(nz, R0v))
    U, _ = mix(fl.grid, geo, U * (fl.grid.volumes() * geo.phi)[None])
    Rt = lambda t: jnp.full(nz, R0v + w * t)
    step = jax.jit(lambda U, t: _advance(fl, U, Rt(t), Rt(t + dt), dt, t))
    rho_c_w = 1000.0 * c * w
    checks = {67: None, 270: None}  # c t = 0.05 R, 0.2 R
    for i in range(270):
        U, p_bar, _, _ = step(U, i * dt)
        if i + 1 in checks:
            t = (i + 1) * dt
            dp = float(jnp.mean(p_bar)) - 1.0e5
            theory = rho_c_w * (1.0 - c * t / (2.0 * R0v))
            checks[i + 1] = (t, dp / rho_c_w, dp / theory)
    for _, (t, r_plane, r_cyl) in checks.items():
        print(
            f"\nexpanding body at ct/R = {c * t / R0v:.2f}: (p - p0)/(rho c w) = {r_plane:.4f}, "
            f"/ (rho c w (1 - ct/2R)) = {r_cyl:.4f}"
        )
        assert abs(r_cyl - 1.0) < 0.02
