"""The 3D cylindrical-polar (r, θ, z) fluid grid against independent solutions.

- The acoustic modes of a rigid circular cavity, ``p' = J_m(kr) cos(mθ) cos(ckt)`` with
  ``J_m'(ka) = 0`` (Morse & Ingard, *Theoretical Acoustics*, 1968, section 9.2): the
  frequency tests the θ faces' metrics (area Δr Δz) and the local basis at the axis.
- A θ-uniform flow on the polar grid is the 2D axisymmetric solution, to round-off.
- A gas in solid-body rotation in its isentropic radial equilibrium
  (``h(r) = h_0 + Ω² r²/2``) stays at rest radially: this needs the centrifugal term.
- A rotating gas that expands radially keeps its angular momentum (no torque at a
  frictionless wall): this needs the Coriolis term.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import special

from jaximplode.eos import IdealGas
from jaximplode.fluid.boundary import Axis, Periodic, Wall
from jaximplode.fluid.model import FluidModel
from jaximplode.fluid.solver import FluidSolver
from jaximplode.grid import Grid, uniform_nodes

GAMMA, RHO0, P0, A = 1.4, 1.0, 1.0e5, 1.0
C0 = float(np.sqrt(GAMMA * P0 / RHO0))


def polar_solver(nr, nth, nz=2, dt_fixed=None, cfl=0.5):
    grid = Grid(
        (uniform_nodes(0.0, A, nr), uniform_nodes(0.0, 2 * np.pi, nth), uniform_nodes(0, 0.1, nz)),
        "polar",
    )
    model = FluidModel((IdealGas(GAMMA),), ("gas",), 3)
    bcs = ((Axis(), Wall()), (Periodic(), Periodic()), (Wall(), Wall()))
    return FluidSolver(model, grid, bcs, cfl=cfl, dt_fixed=dt_fixed)


def centres(grid):
    return [np.asarray(grid.centres(a)) for a in range(grid.ndim)]


def prim(model, rho, ur, ut, uz, p):
    return model.prim_to_cons(jnp.stack([rho, ur, ut, uz, p]))


def run(solver, U0, n_steps, probe):
    """`n_steps` steps; returns the final state and ``(t, probe(U))`` at every step."""

    @jax.jit
    def go(st):
        def body(s, _):
            s = solver.step(s, jnp.inf)
            return s, (s.t, probe(s.U))

        return jax.lax.scan(body, st, None, length=n_steps)

    st, (t, y) = go(solver.init(U0))
    assert int(st.result) == 0
    return st, np.asarray(t), np.asarray(y)


def zero_crossings(t, y):
    s = np.nonzero(np.sign(y[1:]) != np.sign(y[:-1]))[0]
    return t[s] - y[s] * (t[s + 1] - t[s]) / (y[s + 1] - y[s])


# m = 2 runs in CI; m = 1 (23 s) is slow, to keep CI in time
@pytest.mark.parametrize("m", [pytest.param(1, marks=pytest.mark.slow), 2])
def test_cavity_mode_frequency(m):
    """Mode (m, 1) of a rigid cylinder, 24 x 32 cells: period within 1 % (measured -0.23 %
    for m = 1, -0.73 % for m = 2; -0.06 % and -0.24 % on 48 x 64)."""
    solver = polar_solver(24, 32)
    r, th, _ = centres(solver.grid)
    k = special.jnp_zeros(m, 1)[0] / A
    shape = special.jv(m, k * r)[:, None, None] * np.cos(m * th)[None, :, None]
    shape = np.broadcast_to(shape, (r.size, th.size, 2))
    dp = 1e-4 * P0 * shape
    rho = RHO0 + dp / C0**2
    z = np.zeros_like(dp)
    U0 = prim(solver.model, rho, z, z, z, P0 + dp)
    vol = np.asarray(solver.grid.volumes())
    w = jnp.asarray(shape * vol / np.sum(shape**2 * vol))
    T = 2 * np.pi / (C0 * k)
    dt = float(solver.time_step(U0))
    n = int(1.4 * T / dt)

    def amplitude(U):
        return jnp.sum(solver.model.cons_to_prim(U)[4] * w) - P0 * jnp.sum(w)

    _, t, a = run(solver, U0, n, amplitude)
    tc = zero_crossings(t, a)
    period = tc[2] - tc[0]
    assert abs(period / T - 1) < 0.01, (period / T, tc / T)


def test_theta_uniform_flow_is_the_axisymmetric_solution():
    nr, nz = 12, 10
    r_nodes, z_nodes = uniform_nodes(0.0, A, nr), uniform_nodes(0.0, 1.2, nz)
    gas = (IdealGas(GAMMA),)
    dt = 2e-4 * A / C0
    axi = FluidSolver(
        FluidModel(gas, ("gas",), 2),
        Grid((r_nodes, z_nodes), "axisymmetric"),
        ((Axis(), Wall()), (Wall(), Wall())),
        dt_fixed=dt,
    )
    pol = FluidSolver(
        FluidModel(gas, ("gas",), 3),
        Grid((r_nodes, uniform_nodes(0.0, 2 * np.pi, 6), z_nodes), "polar"),
        ((Axis(), Wall()), (Periodic(), Periodic()), (Wall(), Wall())),
        dt_fixed=dt,
    )
    r, z = np.asarray(axi.grid.centres(0)), np.asarray(axi.grid.centres(1))
    bump = 0.2 * P0 * np.exp(-((r[:, None] - 0.3) ** 2 + (z[None, :] - 0.7) ** 2) / 0.05)
    uz = 30.0 * np.exp(-((r[:, None] - 0.5) ** 2 + (z[None, :] - 0.5) ** 2) / 0.05)
    rho, p = RHO0 + bump / C0**2, P0 + bump
    zero = np.zeros_like(p)
    U2 = axi.model.prim_to_cons(jnp.stack([rho, zero, uz, p]))
    ext = [x[:, None, :].repeat(6, axis=1) for x in (rho, zero, zero, uz, p)]
    U3 = pol.model.prim_to_cons(jnp.stack(ext))
    _, _, _ = run(axi, U2, 1, lambda U: 0.0)
    s2, _, _ = run(axi, U2, 60, lambda U: 0.0)
    s3, _, _ = run(pol, U3, 60, lambda U: 0.0)
    a, b = np.asarray(s2.U), np.asarray(s3.U)
    scale = np.max(np.abs(a), axis=(1, 2))
    assert np.max(np.abs(b[2])) < 1e-10 * scale[1]
    for k3, k2 in ((0, 0), (1, 1), (3, 2), (4, 3)):
        err = np.max(np.abs(b[k3] - a[k2][:, None, :])) / scale[k2]
        assert err < 1e-12, (k3, err)
    # and it changed: the check is not of a state at rest
    assert np.max(np.abs(a[3] - np.asarray(U2)[3])) > 1e-3 * scale[3]


def rotating_equilibrium(solver, omega):
    """Isentropic ``p = K rho^gamma`` with ``h = gamma p/((gamma-1) rho) = h0 + Ω² r²/2``."""
    r, th, _ = centres(solver.grid)
    K = P0 / RHO0**GAMMA
    h0 = GAMMA * P0 / ((GAMMA - 1) * RHO0)
    h = h0 + 0.5 * omega**2 * r**2
    rho_r = ((GAMMA - 1) * h / (GAMMA * K)) ** (1 / (GAMMA - 1))
    shp = (r.size, th.size, 2)
    rho = np.broadcast_to(rho_r[:, None, None], shp)
    p = K * rho**GAMMA
    ut = np.broadcast_to((omega * r)[:, None, None], shp)
    z = np.zeros(shp)
    return prim(solver.model, rho, z, ut, z, p)


def test_solid_body_rotation_stays_in_equilibrium():
    """Ω a = 0.3 c: the radial velocity after two acoustic crossings is a truncation error.
    Its volume mean falls at second order (measured 1.1e-3, 2.9e-4, 7.4e-5 of Ω a at 16, 32,
    64 cells); its maximum, in the wall cell, whose mirrored ghost has no pressure gradient,
    at first order (8.8e-3, 4.5e-3, 2.3e-3). Without the centrifugal term the mean is 0.04
    at every resolution."""
    omega = 0.3 * C0 / A
    err = []
    for nr in (16, 32):
        solver = polar_solver(nr, 4)
        U0 = rotating_equilibrium(solver, omega)
        n = int(2 * A / C0 / float(solver.time_step(U0)))
        st, _, _ = run(solver, U0, n, lambda U: 0.0)
        q = solver.model.cons_to_prim(st.U)
        vol = solver.grid.volumes()
        err.append(float(jnp.sum(jnp.abs(q[1]) * vol) / jnp.sum(vol)) / (omega * A))
    assert err[1] < 1e-3, err
    assert err[0] / err[1] > 3.0, err


def test_expanding_rotating_gas_keeps_its_angular_momentum():
    """Solid-body rotation at uniform pressure is out of equilibrium: the gas moves out and
    spins down locally, and the total angular momentum ``sum rho u_θ r V`` (and the mass)
    stay constant: the scheme does not conserve it exactly, so its drift must fall with the
    resolution (second order)."""
    omega = 0.3 * C0 / A
    drift = []
    for nr in (16, 32):
        solver = polar_solver(nr, 4)
        r, th, _ = centres(solver.grid)
        shp = (r.size, th.size, 2)
        z = np.zeros(shp)
        ut = np.broadcast_to((omega * r)[:, None, None], shp)
        U0 = prim(solver.model, RHO0 + z, z, ut, z, P0 + z)
        vol = np.asarray(solver.grid.volumes())
        rv = jnp.asarray(r[:, None, None] * vol)
        n = int(1.0 * A / C0 / float(solver.time_step(U0)))
        st, _, _ = run(solver, U0, n, lambda U: 0.0)
        L0, L1 = float(jnp.sum(U0[2] * rv)), float(jnp.sum(st.U[2] * rv))
        m0, m1 = float(jnp.sum(U0[0] * vol)), float(jnp.sum(st.U[0] * vol))
        assert abs(m1 / m0 - 1) < 1e-12
        # it did move: the density changed by a few per cent
        assert float(jnp.max(jnp.abs(st.U[0] - U0[0]))) > 0.01 * RHO0
        drift.append(abs(L1 / L0 - 1))
    # measured 7.4e-4 and 2.0e-4; without the Coriolis term 5.9e-3 and 6.0e-3
    assert drift[1] < 5e-4, drift
    assert drift[0] / drift[1] > 2.5, drift
