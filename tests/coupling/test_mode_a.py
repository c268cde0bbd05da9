"""Mode (a): the 3D shell coupled to the 3D polar fluid (issue 4).

- For an axisymmetric section the sectors' mean area is the station's.
- A lobed (mode-2) elastic tube vibrating in a closed box of water: the total energy (water,
  shell, air) is conserved, and the water moves around the tube (θ velocity), which mode (b)
  cannot represent.
- slow: the breathing frequency of ``test_breathing.py`` in mode (a), against the same
  analytical fluid-loaded value (within 5 %).
- slow: the mode-2 lobe vibration of the same tube (E = 70 GPa), whose added inertia the
  water carries in mode (a), against the in-vacuo frequency with the periodic lobe mode's
  added mass (within 5 %).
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
    R, t, L, Ro = IK.shell_geometry(case)
    x0 = model.X if x0_of is None else x0_of(model, L)
    cs, st, sens = IK.build_coupled(case, "float64", x0, hist0, 1.0e5)
    if closed:
        w = B.Wall()
        cs = eqx.tree_at(lambda c: c.fluid.boundaries, cs, ((B.Axis(), w), (w, w)))
    return case, cs, st, sens


@pytest.mark.slow  # 40 s; mode (a) keeps its moving-body checks in test_embedded_polar.py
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
    for _ in range(2):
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
        f"\nmode (a), lobed tube, 200 steps: energy drift {np.max(np.abs(total)):.2e} J, "
        f"{drift:.2e} of the lobe's {scale:.3e} J and "
        f"{np.max(np.abs(total)) / dE_fluid:.2e} of the water's energy change {dE_fluid:.3e} J; "
        f"max |u_θ| {u_theta:.3e}, |u_r| {u_r:.3e} m/s"
    )
    # measured 8.3e-4 and 2.3e-4 (1.3e-3 and 1.5e-4 over 400 steps)
    assert drift < 0.01
    assert np.max(np.abs(total)) < 1e-3 * dE_fluid
    assert u_theta > 0.2 * u_r > 0


@pytest.mark.slow
def test_breathing_frequency_in_mode_a():
    """``test_breathing.py``'s set-up on 8 sectors, about 10 minutes. Measured 1.0104 of
    the analytical value (with the caps' axial stretch in the sector columns; mode (b)
    0.992). With the fan cap load 1.0562, a strict xfail: the trace carries a second
    oscillation that does not decay, which biases the zero crossings over 2.2 periods (a
    damped-sine fit gives 0.998; ``docs/method/mode-a.md``, "The breathing trace")."""
    from .test_breathing import breathing, breathing_frequencies

    setup = breathing.__wrapped__()
    _, cs, st, sens = setup[:4]
    pcs, pst, psens = to_polar(cs, st, 8, sens)
    w0, w_an, w, n = breathing_frequencies(setup, pcs, pst, psens)
    print(f"\nmode (a) breathing: analytical {w_an:.0f} rad/s, coupled {w:.0f} ({n} crossings)")
    assert abs(w / w_an - 1.0) < 0.05


def _lobe_signal(x, X, k, n):
    """The mode-n part (m) of the radial displacement of node row `k`."""
    th = np.arctan2(X[:, k, 1], X[:, k, 0])
    r = np.hypot(x[:, k, 0], x[:, k, 1]) - np.hypot(X[:, k, 0], X[:, k, 1])
    return float(np.sum(r * np.cos(n * th)) / np.sum(np.cos(n * th) ** 2))


def _lobe_added_mass(n, omega, R, L, rho=1000.0, c=1490.0):
    """Added mass (kg/m^2) of the periodic lobe mode ``cos(nθ) sin(pi z / L)`` at `omega`:
    the decaying field ``K_n(q r)``, ``q^2 = (pi/L)^2 - omega^2/c^2``."""
    from scipy import special

    q = np.sqrt((np.pi / L) ** 2 - omega**2 / c**2)
    return -rho * special.kn(n, q * R) / (q * special.kvp(n, q * R))


def lobe_frequencies(n_sectors=16, E=7.0e10, n=2, periods=2.2, block=20):
    """``(w0, w_an, w_b, w_a)``: the tube of ``test_breathing.py`` (its water between two
    pressure-release planes, ends held) with modulus `E` (Pa), started from rest in the
    inextensional lobe shape n: its in-vacuo, analytical fluid-loaded, mode-(b) and
    mode-(a) lobe frequencies (rad/s), from the zero crossings of the mid-length ring's
    mode-n displacement about its mean. The analytical value solves ``m_s (1 + 1/n^2)
    (w0^2 - w^2) = m_a(w) w^2`` (the inextensional mode's kinetic energy has the factor
    ``1 + 1/n^2``; `m_a` from :func:`_lobe_added_mass`)."""
    from scipy import optimize

    from jaximplode.shell.dynamics import PressureRamp, init_state
    from jaximplode.shell.dynamics import step as shell_step

    from .test_breathing import _frequency, between_release_planes

    sets = tuple(s for s in SETS if not s.startswith("material.E=")) + (f"material.E={E}",)
    case = implosion_case("experiment", *sets)
    model = SC.build_model(case, contact=False)
    R, t, L, Ro = IK.shell_geometry(case)
    x0 = _lobed_start(model, L, n, 2e-5)
    hist0 = PlasticState.zeros(model.X.shape[:2] + (4, model.zeta.shape[0]), model.X.dtype)
    cs_b, st_b, sens = between_release_planes(case, x0, hist0)
    X = np.asarray(model.X)
    k = model.n_z // 2
    # in vacuo, the same start
    load = PressureRamp(1.0e5, 0.0, 1.0e5)
    dt_s = float(model.stable_dt(0.8))
    s = init_state(model, load, x0=x0, dt=dt_s)
    step = jax.jit(lambda s: shell_step(model, s, load, dt_s))
    ts, ys = [], []
    for _ in range(4000):
        s = step(s)
        ts.append(float(s.t))
        ys.append(_lobe_signal(np.asarray(s.x), X, k, n))
    ys = np.asarray(ys)
    w0, _ = _frequency(np.asarray(ts), ys - ys.mean())
    m_s = float(model.material.rho) * t
    f = lambda w: m_s * (1 + 1 / n**2) * (w0**2 - w**2) - _lobe_added_mass(n, w, Ro, L) * w**2
    w_an = optimize.brentq(f, 0.05 * w0, 0.999 * w0)

    def coupled(cs, st, sens):
        dt = float(cs.time_step(st.fluid.U, st.R)[0])
        run = jax.jit(lambda s: advance(cs, s, jnp.asarray(1.0), sens, block))
        ts, ys = [], []
        for _ in range(int(periods * 2 * np.pi / w_an / dt / block) + 1):
            st, _ = run(st)
            assert int(st.fluid.result) == 0
            ts.append(float(st.fluid.t))
            ys.append(_lobe_signal(np.asarray(st.shell.x), X, k, n))
        ys = np.asarray(ys)
        return _frequency(np.asarray(ts), ys - ys.mean())[0]

    w_b = coupled(cs_b, st_b, sens)
    pcs, pst, psens = to_polar(cs_b, st_b, n_sectors, sens)
    w_a = coupled(pcs, pst, psens)
    return w0, w_an, w_b, w_a


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="target missed: mode (a) gives 1.0655 of the analytical lobe frequency (8883 "
    "against 8337 rad/s, 16 sectors, 2.5 mm cells, the caps' stretch in the sector columns; "
    "mode (b) 0.9835; 1.077 with the fan cap load); the fluid alone meets its added mass "
    "within 3 %, so the rest is in the coupling: not found",
)
def test_lobe_frequency_in_mode_a():
    """The mode-2 lobe vibration of a submerged tube: mode (a), whose water carries the
    lobe's inertia itself, within 5 % of the analytical fluid-loaded frequency."""
    w0, w_an, w_b, w_a = lobe_frequencies()
    print(
        f"\nlobe n = 2: in vacuo {w0:.0f} rad/s, analytical {w_an:.0f}, mode (b) {w_b:.0f} "
        f"({w_b / w_an:.4f}), mode (a) {w_a:.0f} ({w_a / w_an:.4f})"
    )
    assert abs(w_a / w_an - 1.0) < 0.05


def test_mode_a_caps_take_the_full_end_load_and_the_water_sees_their_motion():
    """Mode (a) with ``coupling.cap_load = "columns"`` (the default, as mode (b)): the
    sector columns' areas carry the shell's axial stretch, so a uniform pressure p presses
    each cap with p A (the exact ``-p dV/dx``), an axial move of the caps or of the whole
    tube changes the volume the water sees as it changes the shell's enclosed volume, and
    the load is work-conjugate to it. With ``"fan"`` (``caps`` None) the caps take a third
    of p A and the water does not see the axial motion (``docs/method/mode-a.md``,
    "Method")."""
    import dataclasses

    from .test_collapse_coupled import _al_150_2_coupled

    cs, st, _ = _al_150_2_coupled()
    pcs, pst = to_polar(cs, st, 8)
    assert pcs.caps is not None
    x0 = pst.shell.x
    dz = pcs.fluid.grid.widths(2)
    p = 1.0e6
    V = lambda x: float(jnp.sum(dz[None, :] * pcs.sector_column_areas(x)))
    fe = -p * jax.grad(pcs.shell.volume)(x0)
    force = lambda solver: solver.station_load(jnp.full(pst.R.shape, p)).force(solver.shell, x0)
    f = force(pcs)
    for name, fk in (("columns", f), ("fan", force(dataclasses.replace(pcs, caps=None)))):
        for k in (0, -1):
            r = float(jnp.sum(fk[:, k, 2])) / float(jnp.sum(fe[:, k, 2]))
            print(f"\nmode (a), cap load {name}: cap {k} takes {r:.9f} of p A")
            if name == "columns":
                assert abs(r - 1.0) < 1e-6
            else:
                assert abs(r - 1.0 / 3.0) < 0.01
    z = x0[..., 2]
    zm = 0.5 * (float(jnp.min(z)) + float(jnp.max(z)))
    moves = [
        jnp.zeros_like(x0).at[:, 0, 2].set(7.3e-3).at[:, -1, 2].set(-4.1e-3),
        jnp.zeros_like(x0).at[..., 2].set(-0.1 * (z - zm)),
    ]
    for d in moves:
        dV, want = V(x0 + d) - V(x0), float(pcs.shell.volume(x0 + d) - pcs.shell.volume(x0))
        print(f"axial move: water's volume change {dV:.6e} m^3, shell's {want:.6e}")
        assert abs(dV / want - 1.0) < 1e-6
    # work-conjugate on a random small displacement, radial and axial (central difference)
    d = 1e-7 * jax.random.normal(jax.random.PRNGKey(3), x0.shape, x0.dtype) * pcs.shell.free
    dW = float(jnp.sum(f * d))
    dV = 0.5 * (V(x0 + d) - V(x0 - d))
    print(f"work {dW:.6e} J against -p dV {-p * dV:.6e} J")
    assert abs(dW + p * dV) < 1e-6 * abs(dW)
