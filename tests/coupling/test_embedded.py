"""The moving embedded boundary on its own: a body of revolution r < R_j(t) in water.

Checks that cannot pass by construction of the test: a uniform state at rest around an
arbitrary staircase body stays at rest (the pressure source, wall and step forces balance
exactly); a prescribed moving body in a closed box conserves mass exactly and changes the
energy by exactly the work its wall did (mixing and moving cut cells are conservative); a
body expanding at speed w drives p - p0 = rho c w (acoustic regime, within 2 %).
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode.coupling import embedded_geometry, mix
from jaximplode.coupling.coupled import advance_embedded
from jaximplode.coupling.embedded import ColumnBody

from .helpers import water_at, water_solver


def _advance(cs_fluid, U, R0, R1, dt, t=0.0):
    """One SSP-RK3 step of the embedded fluid between body radii R0 -> R1 (m)."""
    w = (R1 - R0) / dt
    return advance_embedded(cs_fluid, U, t, R0, R1, w, dt)


def _body(nz, rng, rmax):
    R = rng.uniform(0.2, 0.8, nz) * rmax
    R[: nz // 4] = 0.0
    R[-nz // 5 :] = 0.0
    return jnp.asarray(R)


def _at_rest_drift(fl, geo, step, p0, n=50):
    """Max fluid speed (m/s) and relative pressure change after `n` steps from rest at `p0`."""
    U, _ = mix(fl.grid, geo, water_at(fl, p0) * (fl.grid.volumes() * geo.phi)[None])
    for _ in range(n):
        U = step(U)
    q = fl.model.cons_to_prim(U)
    act = np.asarray(geo.phi) > 0
    du = float(np.max(np.abs(np.asarray(q[1:3]))[:, act]))
    dp = float(np.max(np.abs(np.asarray(q[3])[act] - p0))) / p0
    return du, dp


def _conservation(fl, body, step, dt, n, p0=1.0e6):
    """``(|dm|/m, dE, W, E0, U)`` over `n` steps of `step(U, t)` with the body `body(t)`: the
    relative mass change, the fluid's energy change, the work of its walls and its initial
    energy (J/rad), and the final state."""
    vol = fl.grid.volumes()

    def total(U, t):
        g = embedded_geometry(fl.grid, body(t))
        return jnp.sum(U * (vol * g.phi)[None], axis=(1, 2))

    geo0 = embedded_geometry(fl.grid, body(0.0))
    U, _ = mix(fl.grid, geo0, water_at(fl, p0) * (vol * geo0.phi)[None])
    m0 = total(U, 0.0)
    W = 0.0
    for i in range(n):
        U, _, _, (_, power) = step(U, i * dt)
        W += float(dt * power) / fl.grid.angular_factor
    m1 = total(U, n * dt)
    return abs(float(m1[0] - m0[0])) / float(m0[0]), float(m1[3] - m0[3]), W, float(m0[3]), U


def test_uniform_state_at_rest_stays_at_rest_around_a_staircase_body():
    fl = water_solver(24, 40, 0.05, 0.1)
    R = _body(40, np.random.default_rng(0), 0.05)
    geo = embedded_geometry(fl.grid, R)
    step = jax.jit(lambda U: _advance(fl, U, R, R, 1e-7)[0])
    du, dp = _at_rest_drift(fl, geo, step, 2.0e6)
    print(f"\nat rest around a staircase body, 50 steps: max |u| = {du:.2e} m/s, |dp|/p = {dp:.2e}")
    assert du < 1e-9
    assert dp < 1e-10  # round-off: the MG pressure of a 2 MPa state is ~1e-16 * rho c^2


def test_moving_body_conserves_mass_and_energy_equals_wall_work():
    fl = water_solver(20, 32, 0.04, 0.08)
    rng = np.random.default_rng(1)
    Rb = np.zeros(32)
    Rb[8:24] = 0.012 + 0.004 * rng.uniform(size=16)
    Rb = jnp.asarray(Rb)
    dt = 2e-7
    # the body breathes by +-40 % of a cell at up to 30 m/s: cells are uncovered and covered
    radius = lambda t: jnp.where(Rb > 0, Rb * (1.0 + 0.07 * jnp.sin(2 * np.pi * t / 8e-5)), 0.0)
    step = jax.jit(lambda U, t: _advance(fl, U, radius(t), radius(t + dt), dt, t))
    dm, dE, W, E0, U = _conservation(fl, radius, step, dt, 400)
    print(
        f"\nmoving body, 400 steps: |dm|/m = {dm:.1e}, energy change {dE:.6e} J/rad, "
        f"wall work {W:.6e} J/rad, relative mismatch {abs(dE - W) / abs(W):.1e}"
    )
    assert dm < 1e-12
    assert abs(dE - W) < 1e-9 * abs(E0) + 1e-8 * abs(W)
    assert np.all(np.isfinite(np.asarray(fl.model.cons_to_prim(U))))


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


# -- end caps as axially moving walls inside their columns ---------------------------------


def _cylinder(fl, Rc, zc):
    """The fluid's view of a cylinder of radius `Rc` (m) between caps at `zc` (m): every
    column it spans filled, the caps' columns over their part (a cap on a face lies at the
    start of the next column's gap)."""
    zf = fl.grid.nodes[1]
    zl, zr = zf[:-1], zf[1:]
    zc = jnp.asarray(zc, zf.dtype)
    j_lo = jnp.sum(zf[1:-1] < zc[0])
    j_hi = jnp.sum(zf[1:-1] <= zc[1])
    j = jnp.arange(zl.shape[0])
    has = (j >= j_lo) & (j <= j_hi)
    a = jnp.where(j == j_lo, zc[0], zl)
    b = jnp.where(j == j_hi, zc[1], zr)
    dz = zr - zl
    return ColumnBody(
        jnp.where(has, Rc, 0.0),
        jnp.where(has, (a - zl) / dz, 0.0),
        jnp.where(has, (zr - b) / dz, 0.0),
    )


def _advance_caps(fl, U, body, zc, t, dt):
    """One step of the embedded fluid with the body `body(t)` whose caps are at `zc(t)`."""
    b0, bh, b1 = body(t), body(t + 0.5 * dt), body(t + dt)
    w = jnp.where((b0.R > 0) & (b1.R > 0), (b1.R - b0.R) / dt, 0.0)
    w_cap = (zc(t + dt) - zc(t)) / dt
    return advance_embedded(fl, U, t, b0, b1, w, dt, w_cap, bh)


def test_cap_geometry_is_the_cylinder_and_a_state_at_rest_stays_at_rest():
    """Caps at arbitrary positions inside their columns: the excluded volume is the
    cylinder's exactly, and a uniform state at rest around it stays at rest (the cap walls'
    axial force balances the open and closed face fractions of their cells)."""
    fl = water_solver(24, 40, 0.05, 0.1)
    Rc, zc = 0.0213, (0.0311, 0.0687)
    b = _cylinder(fl, Rc, zc)
    geo = embedded_geometry(fl.grid, b)
    excl = float(jnp.sum(fl.grid.volumes() * (1.0 - geo.phi)) * 2 * np.pi)
    exact = np.pi * Rc**2 * (zc[1] - zc[0])
    print(f"\nexcluded volume {excl:.6e} m^3, cylinder {exact:.6e} m^3")
    assert abs(excl / exact - 1.0) < 1e-12
    assert int(jnp.sum(geo.cap_dir != 0)) == 2
    z = jnp.zeros(2)
    step = jax.jit(lambda U: _advance_caps(fl, U, lambda t: b, lambda t: z, 0.0, 1e-7)[0])
    du, dp = _at_rest_drift(fl, geo, step, 2.0e6)
    print(f"at rest around fractional caps, 50 steps: max |u| = {du:.2e} m/s, |dp|/p = {dp:.2e}")
    assert du < 1e-9
    assert dp < 1e-10


@pytest.mark.slow  # a minute or more of compile: kept out of CI for its time
def test_moving_caps_conserve_mass_and_energy_equals_wall_work():
    """Both caps of a cylinder oscillate axially by +-1.6 cells at up to 25 m/s, crossing
    column faces: mass is conserved to round-off and the fluid's energy changes by exactly
    the work its walls did."""
    fl = water_solver(20, 32, 0.04, 0.08)
    Rc, dt, amp, per = 0.0137, 2e-7, 0.004, 1e-3
    zc = lambda t: (
        jnp.asarray([0.0203, 0.0598])
        + amp * jnp.sin(2 * np.pi * t / per) * (jnp.asarray([1.0, -0.7]))
    )
    body = lambda t: _cylinder(fl, Rc, zc(t))
    step = jax.jit(lambda U, t: _advance_caps(fl, U, body, zc, t, dt))
    n = 1250  # a quarter period: the caps travel amp
    dm, dE, W, E0, U = _conservation(fl, body, step, dt, n)
    print(
        f"\nmoving caps, {n} steps: |dm|/m = {dm:.1e}, energy change {dE:.6e} J/rad, "
        f"wall work {W:.6e} J/rad, relative mismatch {abs(dE - W) / abs(W):.1e}"
    )
    assert dm < 1e-12
    assert abs(dE - W) < 1e-9 * abs(E0) + 1e-8 * abs(W)
    assert np.all(np.isfinite(np.asarray(fl.model.cons_to_prim(U))))


def test_cap_driven_into_water_gives_rho_c_w():
    """A body that fills the tube's section (R = the domain's radius, its columns closed)
    with its high cap pushed along +z at w = 1 m/s is a piston: p - p0 = rho c w (plane
    acoustic wave), within 2 %. (The cap stays in its column: a column the body closes
    completely has nowhere to pool the fluid a crossing cap leaves behind; the crossings are
    checked, with fluid all round the body, in the conservation test above.)"""
    nr, nz = 4, 200
    fl = water_solver(nr, nz, 0.01, 0.2)
    R1 = float(fl.grid.nodes[0][-1])
    w, dt, c = 1.0, 2e-7, 1490.0
    zc = lambda t: jnp.asarray([0.0, 0.0503 + w * t])
    body = lambda t: _cylinder(fl, R1, zc(t))
    U = water_at(fl, 1.0e5)
    geo = embedded_geometry(fl.grid, body(0.0))
    U, _ = mix(fl.grid, geo, U * (fl.grid.volumes() * geo.phi)[None])
    step = jax.jit(lambda U, t: _advance_caps(fl, U, body, zc, t, dt))
    n = 400  # 80 us: the wave has run 0.12 m (not yet back from the far wall), the cap 80 um
    for i in range(n):
        U = step(U, i * dt)[0]
    q = fl.model.cons_to_prim(U)
    g = embedded_geometry(fl.grid, body(n * dt))
    j = int(np.argmax(np.asarray(g.cap_dir)))
    p = np.asarray(q[3, :, j + 3])
    ratio = (float(np.mean(p)) - 1.0e5) / (1000.0 * c * w)
    print(f"\ncap piston: (p - p0)/(rho c w) = {ratio:.4f} three cells ahead of the cap")
    assert abs(ratio - 1.0) < 0.02


def test_compensated_mixing_is_the_pooled_average():
    """``mix_increment``'s compensated form (each mixing group about its destination's
    state) against :func:`mix` of ``U0 vol0 + D`` in float64: a body with caps, moved by
    about half a cell so that cells become covered and uncovered, pools change members and
    the caps' cells change hands, from a state that is not uniform in its pools. Equal to
    round-off, and the increment it returns is ``U vol - U0 vol0``."""
    from jaximplode.coupling.embedded import mix_increment

    fl = water_solver(24, 40, 0.05, 0.1)
    rng = np.random.default_rng(3)
    R = lambda s: 0.0213 + 0.0011 * s * np.sin(np.arange(40) / 3.0)
    b0 = _cylinder(fl, 0.0213, (0.0311, 0.0687))
    b0 = ColumnBody(jnp.where(b0.R > 0, jnp.asarray(R(0.0)), 0.0), b0.g_lo, b0.g_hi)
    b1 = _cylinder(fl, 0.0213, (0.0301, 0.0697))
    b1 = ColumnBody(jnp.where(b1.R > 0, jnp.asarray(R(1.0)), 0.0), b1.g_lo, b1.g_hi)
    g0, g1 = embedded_geometry(fl.grid, b0), embedded_geometry(fl.grid, b1)
    vol0 = fl.grid.volumes() * g0.phi
    U0 = water_at(fl, 2.0e6) * (1.0 + 0.01 * rng.standard_normal((4,) + vol0.shape))
    U0 = U0.at[1:3].set(U0[0] * rng.standard_normal((2,) + vol0.shape))  # about 1 m/s
    D = 1e-3 * U0 * vol0[None] * rng.standard_normal(U0.shape)
    U_ref, Q_ref = mix(fl.grid, g1, U0 * vol0[None] + D)
    U, D_out = mix_increment(fl.grid, g1, U0, vol0, D)
    moved = int(jnp.sum(g1.phi != g0.phi))
    err = float(jnp.max(jnp.abs(U - U_ref) / jnp.max(jnp.abs(U_ref), axis=(1, 2), keepdims=True)))
    Q_err = float(jnp.max(jnp.abs(U0 * vol0[None] + D_out - Q_ref)) / jnp.max(jnp.abs(Q_ref)))
    print(f"\ncompensated mixing, {moved} cells change: state {err:.1e}, amounts {Q_err:.1e}")
    assert moved > 10
    assert err < 1e-13
    assert Q_err < 1e-13


def test_covered_and_open_cells_are_exactly_so_under_jit():
    """Compiled, in float64 and float32: a cell wholly inside the body has a fluid fraction
    of exactly 0 (so it is a ghost) and one wholly outside exactly 1. The fused multiply-add
    of the cut-ring formula left one ulp in 16 of 40 covered cells of a polar test column
    (float64) and in all four of a column on the experiment's 3.81 mm grid (float32), and
    those skipped the ghost fill."""
    fl = water_solver(80, 12, 0.04, 0.05)
    rng = np.random.default_rng(5)
    for dtype in (jnp.float64, jnp.float32):
        r = jnp.asarray(fl.grid.nodes[0], dtype)
        grid = type(fl.grid)((r, jnp.asarray(fl.grid.nodes[1], dtype)), fl.grid.geometry)
        R = jnp.asarray(rng.uniform(0.005, 0.035, 12), dtype)
        phi = np.asarray(eqx.filter_jit(embedded_geometry)(grid, R).phi)
        rr = np.asarray(r)
        inside = rr[1:, None] <= np.asarray(R)[None, :]
        outside = rr[:-1, None] >= np.asarray(R)[None, :]
        print(f"\n{np.dtype(dtype).name}: {inside.sum()} covered, {outside.sum()} open cells")
        assert np.all(phi[inside] == 0.0)
        assert np.all(phi[outside] == 1.0)
